"""A terminal progress bar that speaks the API's progress-callback protocol."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import click

from ..progress import ProgressCallback


@contextlib.contextmanager
def progress_bar(label: str, *, quiet: bool = False) -> Iterator[ProgressCallback | None]:
    """Yield a progress callback drawing a click progress bar on stderr (none when ``quiet``)."""
    if quiet or not sys.stderr.isatty():  # no bar (nor its label line) into a log or pipe
        yield None
        return
    with click.progressbar(length=1000, label=label, file=sys.stderr,
                           show_eta=True, show_percent=True) as bar:
        state = {"done": 0}

        def callback(fraction: float, message: str) -> bool:
            target = int(round(fraction * 1000))
            if target > state["done"]:
                bar.update(target - state["done"])
                state["done"] = target
            return True

        yield callback
