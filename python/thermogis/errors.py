"""One exception family for user-facing failures.

The CLI prints ``error: <file>: <what> — <how to fix>`` for any :class:`ThermogisError` and
exits with status 2; anything else is a programming error and may raise freely.
"""

from __future__ import annotations

from os import PathLike


class ThermogisError(Exception):
    """A failure caused by the user's input or environment, with a hint on how to fix it."""

    def __init__(
        self, what: str, *, path: str | PathLike[str] | None = None, fix: str | None = None
    ) -> None:
        self.what = what
        self.path = None if path is None else str(path)
        self.fix = fix
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The message as the CLI prints it (without the ``error:`` prefix)."""
        parts = []
        if self.path:
            parts.append(f"{self.path}: ")
        parts.append(self.what)
        if self.fix:
            parts.append(f" — {self.fix}")
        return "".join(parts)


class InputError(ThermogisError, ValueError):
    """An input file or parameter is missing, unreadable or inconsistent."""


class FormatError(InputError):
    """A file exists but its content is not what the reader expects."""


class OutputError(ThermogisError, OSError):
    """An output cannot be written (refused overwrite of an input, no permission, …)."""


def require_file(path: str | PathLike[str], *, what: str, fix: str) -> None:
    """Refuse a missing ``path`` or a folder given where the file ``what`` is expected."""
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        raise InputError(f"is a folder, not {what}", path=p, fix=fix)
    if not p.is_file():
        raise InputError("no such file", path=p, fix=fix)


def article(word: str) -> str:
    """``word`` with its indefinite article ("an emissivity", "a distance")."""
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


class DependencyError(ThermogisError):
    """An optional package (or the system library it needs) is missing."""


class BatchFailed(ThermogisError):
    """Some inputs of a batch failed; the good ones were processed (their outputs are kept)."""

    def __init__(self, errors: list[ThermogisError]) -> None:
        self.errors = list(errors)
        super().__init__(f"{len(self.errors)} input(s) failed",
                         fix="see the error lines above each")


class Cancelled(ThermogisError):
    """The progress callback asked to stop."""

    def __init__(self, what: str = "cancelled by the user") -> None:
        super().__init__(what)
