"""PLY reading and writing (ASCII and binary little/big endian): vertices with any
properties, and triangle faces. Reference: Greg Turk's PLY format description (1994)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .atomic import atomic_path
from .errors import FormatError, InputError

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def _header(f: BinaryIO, path: Path) -> tuple[str, list[tuple[str, int, list[tuple]]]]:
    if f.readline().strip() != b"ply":
        raise FormatError("not a PLY file (no 'ply' magic)", path=path,
                          fix="give a .ply, .las or .laz cloud")
    fmt = None
    elements: list[tuple[str, int, list[tuple]]] = []
    while True:
        line = f.readline()
        if not line:
            raise FormatError("PLY header has no end_header", path=path, fix="re-export the file")
        words = line.decode("ascii", "replace").split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            if not elements:
                raise FormatError("PLY property before any element", path=path,
                                  fix="re-export the file")
            if words[1] == "list":
                elements[-1][2].append(("list", words[4], _TYPES[words[2]], _TYPES[words[3]]))
            else:
                elements[-1][2].append(("scalar", words[2], _TYPES[words[1]]))
        elif words[0] == "end_header":
            break
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise FormatError(f"unknown PLY format {fmt!r}", path=path, fix="re-export the file")
    return fmt, elements


def read_ply(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """Read a PLY file: ``(vertex properties by name, triangles (M, 3) or None)``.

    Polygons with more than three corners are fanned into triangles.
    """
    path = Path(path)
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below
    except FileNotFoundError:
        raise InputError("no such file", path=path, fix="check the path") from None
    with f:
        try:
            fmt, elements = _header(f, path)
        except (KeyError, IndexError, ValueError):
            raise FormatError("malformed PLY header", path=path, fix="re-export the file") from None
        vertices: dict[str, np.ndarray] = {}
        faces: list[np.ndarray] = []
        endian = ">" if fmt == "binary_big_endian" else "<"
        data = f.read()
    pos = 0
    text = data.decode("ascii", "replace").split() if fmt == "ascii" else None
    tpos = 0
    for name, count, props in elements:
        scalar_only = all(p[0] == "scalar" for p in props)
        if text is not None:
            if scalar_only:
                n = len(props)
                vals = np.array(text[tpos:tpos + n * count], dtype=np.float64)
                if vals.size != n * count:
                    raise FormatError(f"PLY {name} data is truncated", path=path,
                                      fix="re-export the file")
                vals = vals.reshape(count, n)
                tpos += n * count
                cols = {p[1]: vals[:, k].astype(p[2]) for k, p in enumerate(props)}
            else:
                cols = {}
                rows = []
                for _ in range(count):
                    k = int(text[tpos])
                    rows.append([int(v) for v in text[tpos + 1:tpos + 1 + k]])
                    tpos += 1 + k
                if name == "face":
                    faces.extend(_fan(r) for r in rows)
        elif scalar_only:
            dt = np.dtype([(p[1], endian + p[2]) for p in props])
            nbytes = dt.itemsize * count
            if pos + nbytes > len(data):
                raise FormatError(f"PLY {name} data is truncated", path=path,
                                  fix="re-export the file")
            rec = np.frombuffer(data, dtype=dt, count=count, offset=pos)
            pos += nbytes
            cols = {p[1]: rec[p[1]].astype(p[2]) for p in props}
        else:
            cols = {}
            pos = _read_binary_lists(data, pos, count, props, endian, faces if name == "face"
                                     else None, path)
        if name == "vertex":
            vertices = cols
    tris = np.concatenate(faces).astype(np.uint32) if faces else None
    return vertices, tris


def _fan(r: list[int] | np.ndarray) -> np.ndarray:
    r = np.asarray(r)
    if len(r) < 3:
        return np.zeros((0, 3), dtype=np.int64)
    return np.column_stack([np.full(len(r) - 2, r[0]), r[1:-1], r[2:]])


def _read_binary_lists(data: bytes, pos: int, count: int, props: list[tuple], endian: str,
                       faces: list[np.ndarray] | None, path: Path) -> int:
    # Fast path: a face element whose only property is a list of triangles.
    if len(props) == 1 and count:
        _, _, ctype, itype = props[0]
        cs, isz = np.dtype(ctype).itemsize, np.dtype(itype).itemsize
        first = np.frombuffer(data, dtype=endian + ctype, count=1, offset=pos)
        if first.size and int(first[0]) == 3:
            dt = np.dtype([("n", endian + ctype), ("v", endian + itype, (3,))])
            if pos + dt.itemsize * count <= len(data):
                rec = np.frombuffer(data, dtype=dt, count=count, offset=pos)
                if np.all(rec["n"] == 3):
                    if faces is not None:
                        faces.append(rec["v"].astype(np.int64))
                    return pos + dt.itemsize * count
        del cs, isz
    for _ in range(count):
        for p in props:
            if p[0] == "scalar":
                pos += np.dtype(p[2]).itemsize
                continue
            _, _, ctype, itype = p
            n = int(np.frombuffer(data, dtype=endian + ctype, count=1, offset=pos)[0])
            pos += np.dtype(ctype).itemsize
            idx = np.frombuffer(data, dtype=endian + itype, count=n, offset=pos)
            pos += n * np.dtype(itype).itemsize
            if faces is not None and p[1] in ("vertex_indices", "vertex_index"):
                faces.append(_fan(idx.astype(np.int64)))
        if pos > len(data):
            raise FormatError("PLY face data is truncated", path=path, fix="re-export the file")
    return pos


def write_ply(path: str | os.PathLike[str], vertices: dict[str, np.ndarray],
              triangles: np.ndarray | None = None) -> None:
    """Write a binary little-endian PLY with the given vertex properties (and triangles)."""
    names = list(vertices)
    n = len(vertices[names[0]])
    inverse = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int",
               "u4": "uint", "f4": "float", "f8": "double"}
    dt = np.dtype([(k, "<" + np.asarray(vertices[k]).dtype.str[1:]) for k in names])
    rec = np.empty(n, dtype=dt)
    for k in names:
        rec[k] = vertices[k]
    lines = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    lines += [f"property {inverse[dt[k].str[1:]]} {k}" for k in names]
    if triangles is not None:
        lines += [f"element face {len(triangles)}", "property list uchar int vertex_indices"]
    lines.append("end_header")
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(lines) + "\n").encode("ascii"))
        f.write(rec.tobytes())
        if triangles is not None:
            ft = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
            frec = np.empty(len(triangles), dtype=ft)
            frec["n"] = 3
            frec["v"] = triangles
            f.write(frec.tobytes())
