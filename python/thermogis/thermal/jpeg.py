"""JPEG marker segments: the APPn payloads that carry EXIF, XMP and radiometric data.

Source: ITU-T T.81 (JPEG) Annex B — a marker is ``FF xx``; every marker between SOI and SOS
except the stand-alone ones (RSTn, TEM) is followed by a big-endian u16 length that counts
itself. Only the segments before the first SOS (start of scan) are returned: the radiometric
payloads (FLIR APP1, DJI APP3/APP4) and EXIF/XMP all sit there.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..errors import FormatError

SOI = 0xD8
SOS = 0xDA
EOI = 0xD9
PathArg = str | os.PathLike[str] | None   # a file named in error messages
_STANDALONE = {0x01, *range(0xD0, 0xD8)}


@dataclass(frozen=True)
class Segment:
    """One marker segment: ``marker`` (0xE0 + n for APPn), its file ``offset`` and ``payload``."""

    marker: int
    offset: int
    payload: bytes


def is_jpeg(data: bytes) -> bool:
    """True when ``data`` starts with a JPEG SOI marker."""
    return data[:3] == b"\xff\xd8\xff"


def segments(data: bytes, path: PathArg = None) -> list[Segment]:
    """The marker segments of a JPEG up to its first SOS.

    Raises
    ------
    FormatError
        When the data is not a JPEG or a segment runs past the end of the file.
    """
    if not is_jpeg(data):
        raise FormatError("not a JPEG file (no SOI marker)", path=path,
                          fix="give a radiometric JPEG straight from the camera")
    out: list[Segment] = []
    pos = 2
    n = len(data)
    while pos < n:
        if data[pos] != 0xFF:
            raise FormatError(f"corrupt JPEG: no marker at byte {pos}", path=path,
                              fix="the file is damaged; copy it again from the camera")
        while pos < n and data[pos] == 0xFF:  # fill bytes
            pos += 1
        if pos >= n:
            break
        marker = data[pos]
        pos += 1
        if marker in _STANDALONE:
            continue
        if marker == EOI:
            break
        if pos + 2 > n:
            raise FormatError("truncated JPEG (segment header cut off)", path=path,
                              fix="the file is incomplete; copy it again from the camera")
        length = int.from_bytes(data[pos:pos + 2], "big")
        if length < 2 or pos + length > n:
            raise FormatError(f"truncated or corrupt JPEG segment at byte {pos - 2}", path=path,
                              fix="the file is incomplete or damaged; copy it again")
        out.append(Segment(marker, pos - 2, data[pos + 2:pos + length]))
        pos += length
        if marker == SOS:
            break
    return out


def app_payloads(segs: list[Segment], n: int, prefix: bytes) -> list[bytes]:
    """Payloads of the APPn segments (``n`` = 0…15) that start with ``prefix``."""
    marker = 0xE0 + n
    return [s.payload for s in segs if s.marker == marker and s.payload.startswith(prefix)]
