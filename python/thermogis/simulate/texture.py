"""Procedural surface texture of the RGB rendering: brightness from 3-D value noise.

Real surfaces carry texture (joints, stains, gravel, leaves) that feature matchers rely on; flat
material colours give SIFT nothing to find. The texture is a function of the surface point's
position and material only, so a point looks the same from every view and features are stable
across images. Value noise (Perlin, *An image synthesizer*, SIGGRAPH 1985: random values on an
integer lattice, smoothly interpolated) summed over octaves of halving cell size ("fractal"
noise); the lattice values come from an integer hash into a fixed table, deterministic across
platforms.
"""

from __future__ import annotations

import numpy as np

CELLS_M = (4.0, 2.0, 1.0, 0.5, 0.25)  # octave cell sizes, metres
WEIGHTS = (0.30, 0.25, 0.20, 0.15, 0.10)
CONTRAST = 0.9  # brightness factor spans about 1 ± CONTRAST / 2


_TABLE = np.random.default_rng(20261213).random(1 << 16)  # lattice values, fixed once


def _hash(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray, salt: np.ndarray) -> np.ndarray:
    """Uniform values in [0, 1) per integer lattice point (spatial hash of Teschner et al.,
    *Optimized spatial hashing*, VMV 2003, into a fixed table of random values)."""
    with np.errstate(over="ignore"):
        h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791) ^ (salt * 2654435761)
        h ^= h >> 15
    return _TABLE[h & 0xFFFF]


def value_noise(xyz: np.ndarray, cell: float, salt: np.ndarray | int = 0) -> np.ndarray:
    """Smooth noise in [0, 1] at points ``xyz`` (N, 3) on a lattice of ``cell`` metres."""
    q = np.asarray(xyz, np.float64) / cell
    i0 = np.floor(q)
    f = q - i0
    f = f * f * (3.0 - 2.0 * f)  # smoothstep: continuous gradient across cells
    i0 = i0.astype(np.int64)
    s = np.broadcast_to(np.asarray(salt, np.int64), (len(q),))
    out = np.zeros(len(q))
    for dx in (0, 1):
        wx = f[:, 0] if dx else 1.0 - f[:, 0]
        for dy in (0, 1):
            wy = f[:, 1] if dy else 1.0 - f[:, 1]
            for dz in (0, 1):
                wz = f[:, 2] if dz else 1.0 - f[:, 2]
                out += wx * wy * wz * _hash(i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz, s)
    return out


def brightness(xyz: np.ndarray, material: np.ndarray) -> np.ndarray:
    """Multiplicative brightness (N,) of surface points of the given materials, mean ≈ 1."""
    xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
    if not len(xyz):
        return np.ones(0)
    m = np.asarray(material, np.int64).reshape(-1)
    n = np.zeros(len(xyz))
    for k, (c, w) in enumerate(zip(CELLS_M, WEIGHTS, strict=True)):
        n += w * value_noise(xyz, c, m * 7 + k)
    return 1.0 + CONTRAST * (n / sum(WEIGHTS) - 0.5) * 2.0
