"""Point-cloud conversion throughput and memory (``thermogis convert``).

    python benchmarks/bench_convert.py [--points 3000000] [--chunk-size 1000000]

Builds a LAS 1.2 format-3 file in a temporary folder and times, in the same run:

* the baseline: a plain laspy chunked read + LAZ write (``laspy.open`` → ``chunk_iterator`` →
  ``LasWriter.write_points``), what any conversion costs at least;
* ``convert_cloud`` LAS → LAZ (every record and VLR kept, through the guarded writer);
* ``convert_cloud`` LAS → LAZ reprojected (UTM 32N → 33N) and upgraded to LAS 1.4;
* ``convert_cloud`` with ``--thin 0.5``;

each the fastest of three runs, as points/s and as a ratio against the baseline; then the peak of numpy allocations
(tracemalloc) of a chunked reprojection against the file's size.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import laspy  # noqa: E402
import pyproj  # noqa: E402

from thermogis.conversion import convert_cloud  # noqa: E402


def make_las(path: Path, n: int) -> None:
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.array([500_000.0, 5_400_000.0, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(32632))
    rng = np.random.default_rng(0)
    with laspy.open(path, mode="w", header=header) as w:
        for start in range(0, n, 1_000_000):
            k = min(1_000_000, n - start)
            rec = laspy.ScaleAwarePointRecord.zeros(k, header=header)
            rec.x = 500_000 + rng.uniform(0, 2000, k)
            rec.y = 5_400_000 + rng.uniform(0, 2000, k)
            rec.z = rng.uniform(0, 60, k)
            rec.intensity = rng.integers(0, 65535, k)
            rec.red = rng.integers(0, 65535, k)
            w.write_points(rec)


def baseline(src: Path, dst: Path, *, chunk: int) -> None:
    with laspy.open(src) as r, laspy.open(dst, mode="w", header=r.header, do_compress=True) as w:
        for rec in r.chunk_iterator(chunk):
            w.write_points(rec)


REPEATS = 3


def timed(fn, src: Path, dst: Path, **kwargs) -> float:
    """The fastest of REPEATS runs (the machine is shared: the minimum is the least noisy)."""
    best = float("inf")
    for k in range(REPEATS):
        out = dst.with_name(f"{dst.stem}{k}{dst.suffix}")
        t0 = time.perf_counter()
        fn(src, out, **kwargs)
        best = min(best, time.perf_counter() - t0)
        out.unlink()
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=3_000_000)
    ap.add_argument("--chunk-size", type=int, default=1_000_000)
    a = ap.parse_args()
    n, chunk = a.points, a.chunk_size
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        src = d / "big.las"
        make_las(src, n)
        size = src.stat().st_size
        print(f"input: {n} points, LAS 1.2 format 3, {size / 1e6:.0f} MB; chunks of {chunk}")
        base = timed(baseline, src, d / "base.laz", chunk=chunk)
        rows = [("laspy read + LAZ write (baseline)", base)]
        rows.append(("convert LAS → LAZ", timed(convert_cloud, src, d / "a.laz",
                                                chunk_size=chunk)))
        rows.append(("convert LAS → LAZ, reproject 32632 → 32633, LAS 1.4",
                     timed(convert_cloud, src, d / "b.laz", reproject="EPSG:32633",
                           las_version="1.4", chunk_size=chunk)))
        rows.append(("convert LAS → LAZ, thin 0.5 m",
                     timed(convert_cloud, src, d / "c.laz", thin=0.5, chunk_size=chunk)))
        for label, dt in rows:
            print(f"{label:55s} {n / dt / 1e6:6.2f} M points/s  {dt:6.2f} s  "
                  f"ratio {base / dt:5.2f} of the baseline's speed")
        small = max(chunk // 10, 1000)
        tracemalloc.start()
        convert_cloud(src, d / "m.las", reproject="EPSG:32633", las_version="1.4",
                      chunk_size=small)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"peak numpy memory, chunks of {small}, reprojected: {peak / 1e6:.1f} MB for a "
              f"{size / 1e6:.0f} MB file ({peak / size:.3f} of its size)")


if __name__ == "__main__":
    main()
