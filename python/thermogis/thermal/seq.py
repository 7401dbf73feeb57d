"""FLIR SEQ sequences: FFF frames one after another, indexed once so any frame reads alone.

A SEQ (or multi-frame ``.fff``) file is a run of FFF containers (:mod:`.fff`), each a whole
frame with its own CameraInfo (so its own time stamp, CameraInfo 0x384) and RawData; ExifTool
reads the frames the same way (``FLIR.pm``, SEQ with ``-ee``). Where a writer leaves bytes
between frames, the next frame is the next FFF magic after the last record of the previous one.

:func:`index` scans only each frame's header and record directory (through ``mmap``) and
remembers the offsets per file (size and modification time checked on every call), so reading
frame *k* is one read of that frame's own bytes, never of the whole sequence.
"""

from __future__ import annotations

import mmap
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..errors import FormatError, InputError
from . import fff

SUFFIXES = (".seq", ".fff")
_FIX = "give a FLIR .seq or .fff file; if it is one, copy it again from the camera"


def is_seq(path: str | os.PathLike[str]) -> bool:
    """A FLIR SEQ/FFF file: by its suffix, or by the FFF magic at its start."""
    p = Path(path)
    if p.suffix.lower() in SUFFIXES:
        return True
    try:
        with open(p, "rb") as fh:
            return fh.read(4) in fff.MAGICS
    except OSError:
        return False   # the reader that follows reports the missing or unreadable file


@dataclass(frozen=True)
class SeqIndex:
    """Where each frame of a sequence lies in its file (byte offset and length)."""

    path: Path
    offsets: tuple[int, ...]
    lengths: tuple[int, ...]

    def __len__(self) -> int:
        return len(self.offsets)

    def check(self, frame: object) -> int:
        """``frame`` as a valid frame number, else :class:`InputError`."""
        n = len(self)
        if isinstance(frame, bool) or not isinstance(frame, int) or not 0 <= frame < n:
            raise InputError(f"frame {frame!r} is not in the sequence of {n} frame(s)",
                             path=self.path, fix=f"give a frame number 0…{n - 1}")
        return frame

    def frame(self, i: int) -> fff.FFF:
        """The parsed FFF container of frame ``i`` (reads only its bytes)."""
        i = self.check(i)
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offsets[i])
                buf = fh.read(self.lengths[i])
        except OSError as e:
            raise InputError(f"cannot read the file ({e.strerror})", path=self.path,
                             fix="check permissions") from None
        if len(buf) < self.lengths[i]:
            raise FormatError(f"frame {i} is cut short (the file changed while read?)",
                              path=self.path, fix=_FIX)
        return fff.parse_fff(buf, self.path)


def scan(data: bytes | mmap.mmap, path: Path | None = None) -> list[tuple[int, int]]:
    """(offset, length) of every FFF frame in ``data``; reads headers and directories only."""
    frames: list[tuple[int, int]] = []
    pos = 0
    while pos + 0x40 <= len(data):
        if data[pos:pos + 4] in fff.MAGICS:
            _, _, _, _, length = fff.read_directory(data, path, start=pos)
            if pos + length > len(data):
                raise FormatError(f"frame {len(frames)} runs past the end of the file "
                                  "(truncated?)", path=path, fix=_FIX)
            frames.append((pos, length))
            pos += length
            continue
        found = [i for i in (data.find(m, pos) for m in fff.MAGICS) if i >= 0]
        if not found:
            break
        nxt = min(found)
        try:   # a magic found by search (not where a frame ends) may be chance bytes
            fff.read_directory(data, path, start=nxt)
        except FormatError:
            pos = nxt + 1
            continue
        pos = nxt
    if not frames:
        raise FormatError("no FLIR FFF frame found", path=path, fix=_FIX)
    return frames


def index(path: str | os.PathLike[str]) -> SeqIndex:
    """The frame index of a SEQ/FFF file (scanned once per file version, then cached)."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError("thermal image not found", path=p, fix="check the path") from None
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", path=p,
                         fix="check permissions") from None
    return _index(str(p.resolve()), st.st_size, st.st_mtime_ns, p)


@lru_cache(maxsize=64)
def _index(resolved: str, size: int, mtime_ns: int, shown: Path) -> SeqIndex:
    if size < 0x40:
        raise FormatError("no FLIR FFF frame found (file too short)", path=shown, fix=_FIX)
    try:
        with open(resolved, "rb") as fh, \
                mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            frames = scan(mm, shown)
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", path=shown,
                         fix="check permissions") from None
    return SeqIndex(shown, tuple(o for o, _ in frames), tuple(n for _, n in frames))
