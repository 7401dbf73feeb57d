"""Temperature images for fusion: f32 °C, NaN where there is no valid value.

Readers are pluggable: :func:`register_reader` adds one for a set of file suffixes, tried in
registration order. :mod:`thermogis.thermal` registers the radiometric readers (FLIR/DJI
R-JPEG, SEQ, radiometric and float TIFF) when this module first reads an image.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .errors import FormatError, InputError

Reader = Callable[[Path], np.ndarray]
_READERS: list[tuple[tuple[str, ...], Reader]] = []


def register_reader(suffixes: tuple[str, ...], reader: Reader, *, first: bool = False) -> None:
    """Register ``reader(path) -> float32 °C array`` for files ending in ``suffixes``."""
    entry = (tuple(s.lower() for s in suffixes), reader)
    if first:
        _READERS.insert(0, entry)
    else:
        _READERS.append(entry)


_READER_MODULES = ("thermogis.thermal",)
_loaded = False


def _load_readers() -> None:
    """Import the modules that register readers (once)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    import importlib
    import importlib.util

    for name in _READER_MODULES:
        if importlib.util.find_spec(name) is not None:
            importlib.import_module(name)


def read_temperature(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a temperature image (H×W float32 °C, NaN = no data) with the first fitting reader."""
    _load_readers()
    path = Path(path)
    if not path.is_file():
        raise InputError("image file not found", path=path,
                         fix="check the image paths in cameras.json (relative to the json file)")
    suffix = path.suffix.lower()
    for suffixes, reader in _READERS:
        if suffix in suffixes:
            return reader(path)
    known = sorted({s for sfx, _ in _READERS for s in sfx})
    raise FormatError(f"no temperature reader for {suffix!r} files", path=path,
                      fix=f"use one of {', '.join(known)}")
