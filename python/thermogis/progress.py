"""Progress reporting and cooperative cancellation.

Long API calls take ``progress: ProgressCallback | None``: a callable receiving the fraction done
(0…1) and a short message. Returning ``False`` asks the call to stop; it then raises
:class:`thermogis.errors.Cancelled` and leaves no partial output behind.
"""

from __future__ import annotations

from collections.abc import Callable

from .errors import Cancelled

ProgressCallback = Callable[[float, str], "bool | None"]


def report(progress: ProgressCallback | None, fraction: float, message: str) -> None:
    """Call ``progress`` (if any) and raise :class:`Cancelled` when it returns ``False``."""
    if progress is None:
        return
    if progress(min(max(fraction, 0.0), 1.0), message) is False:
        raise Cancelled()


def scaled(
    progress: ProgressCallback | None, start: float, stop: float
) -> ProgressCallback | None:
    """A callback mapping 0…1 onto ``start…stop`` of ``progress``, for nested steps."""
    if progress is None:
        return None

    def inner(fraction: float, message: str) -> bool | None:
        return progress(start + (stop - start) * fraction, message)

    return inner
