"""Fusion benchmark: Rust core vs the NumPy reference, both methods, in one run.

    python benchmarks/bench_fusion.py [--points 1000000] [--images 50] [--ref-images 4]

Scene: the analytic box scene (DESIGN-style local frame, EPSG:25832 offsets) sampled to about
``--points`` points, seen by ``--images`` 640×512 thermal cameras on a ring at 60 m looking at the
centre (each sees nearly the whole scene). Throughput is reported as point–image pairs per
second (N × M over the time), rays per second for ``ray`` (M × 640 × 512 over the time). The
reference runs on the first ``--ref-images`` images only (its per-pair throughput does not
depend on their number). The Rust zbuffer kernel runs ``--passes`` times and its median pass
counts. Peak memory of the Rust zbuffer fusion is measured in a child
process. Targets (issue 2): zbuffer ≥ 1e8 pairs/s, ≥ 30× the reference, peak < 1.5 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# The analytic scene and the NumPy oracle are test support, outside the installed package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def build(out: Path, n_points: int, n_images: int) -> None:
    from support.scene import GROUND_HALF, make_box_scene

    area = (2 * GROUND_HALF) ** 2 + 2 * 8 * 6 + 2 * 6 * 6 + 8 * 6
    spacing = float(np.sqrt(area / n_points))
    make_box_scene(out, spacing=spacing, n_cameras=n_images, radius=20.0, height=60.0)


def child(out: Path) -> None:
    """Fuse once with the Rust core and print timing and peak memory as JSON."""
    import thermogis

    cloud = thermogis.read_cloud(out / "cloud.laz")
    cams = thermogis.read_cameras(out / "cameras.json")
    t0 = time.perf_counter()
    r = thermogis.fuse(cloud, cams, method="zbuffer", max_distance=0.3)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"seconds": dt, "peak_bytes": peak, "observed": r.n_observed}))


def time_rust(out: Path, method: str, passes: int) -> dict:
    """Time setup (neighbours, normals) and the per-image kernel separately.

    The kernel runs ``passes`` times over all images (the same fuser accumulating); its time is
    the median pass, and every pass is reported.
    """
    import thermogis
    from thermogis import _fusion
    from thermogis.camera import sensor_array
    from thermogis.images import read_temperature

    cloud = thermogis.read_cloud(out / "cloud.laz")
    cams = thermogis.read_cameras(out / "cameras.json")
    local = np.ascontiguousarray(cloud.xyz - cams.offset)
    images = [read_temperature(cams.image_path(im)) for im in cams.images]
    t0, c0 = time.perf_counter(), time.process_time()
    fuser = _fusion.Fuser(local, 0.3, method=method)
    setup, setup_cpu = time.perf_counter() - t0, time.process_time() - c0
    walls, cpus = [], []
    for _ in range(passes):
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(0, len(images), 8):
            batch = cams.images[k:k + 8]
            fuser.add_frames(images[k:k + 8], [sensor_array(cams.sensor_of(im)) for im in batch],
                             [im.R for im in batch], [im.t for im in batch])
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    count = fuser.result()["count"]
    mid = int(np.argsort(walls)[len(walls) // 2])
    return {"setup": setup, "setup_cpu": setup_cpu, "kernel": walls[mid], "kernel_cpu": cpus[mid],
            "passes": walls, "observations": int(count.sum()) // passes}


def time_reference(out: Path, method: str, n_images: int) -> dict:
    import thermogis
    from support.reference import fuse_reference
    from thermogis.cameras import CameraSet

    cloud = thermogis.read_cloud(out / "cloud.laz")
    cams = thermogis.read_cameras(out / "cameras.json")
    sub = CameraSet(cams.sensors, cams.images[:n_images], crs=cams.crs, offset=cams.offset,
                    root=cams.root)
    t0, c0 = time.perf_counter(), time.process_time()
    fuse_reference(cloud.xyz - cams.offset, sub, method, 0.3)
    return {"seconds": time.perf_counter() - t0, "cpu": time.process_time() - c0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--images", type=int, default=50)
    ap.add_argument("--ref-images", type=int, default=4)
    ap.add_argument("--passes", type=int, default=3,
                    help="kernel passes of the Rust zbuffer fusion (the median is reported)")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child)
        return
    with tempfile.TemporaryDirectory(prefix="thermogis-bench-") as tmp:
        out = Path(tmp)
        t0 = time.perf_counter()
        build(out, args.points, args.images)
        import thermogis

        n = len(thermogis.read_cloud(out / "cloud.laz"))
        m = args.images
        pixels = 640 * 512
        print(f"scene: {n} points, {m} images 640×512 (built in {time.perf_counter() - t0:.1f} s)"
              f"; {os.cpu_count()} cores")
        res = json.loads(subprocess.run([sys.executable, __file__, "--child", str(out)],
                                        check=True, capture_output=True, text=True).stdout)
        rows = []
        for method in ("zbuffer", "ray"):
            rust = time_rust(out, method, args.passes if method == "zbuffer" else 1)
            ref = time_reference(out, method, args.ref_images)
            rust_pairs = n * m / rust["kernel"]
            ref_pairs = n * args.ref_images / ref["seconds"]
            rows.append((method, rust, ref, rust_pairs, ref_pairs))
            print(f"\n[{method}]")
            print(f"  rust setup (spacing, normals, tiles): {rust['setup']:.2f} s "
                  f"({rust['setup_cpu']:.2f} CPU-s)")
            if len(rust["passes"]) > 1:
                print("  rust kernel passes: " + ", ".join(f"{t:.3f} s" for t in rust["passes"])
                      + " (median below)")
            print(f"  rust kernel: {rust['kernel']:.3f} s for {m} images → "
                  f"{rust_pairs:.3g} point-image pairs/s"
                  + (f", {m * pixels / rust['kernel']:.3g} rays/s" if method == "ray" else "")
                  + f" ({rust['observations']} observations)")
            print(f"  rust kernel CPU time: {rust['kernel_cpu']:.2f} CPU-s → "
                  f"{n * m / rust['kernel_cpu']:.3g} pairs per CPU-second")
            print(f"  rust incl. setup: {n * m / (rust['kernel'] + rust['setup']):.3g} pairs/s")
            print(f"  reference: {ref['seconds']:.2f} s ({ref['cpu']:.2f} CPU-s) for "
                  f"{args.ref_images} images → {ref_pairs:.3g} pairs/s"
                  + (f", {args.ref_images * pixels / ref['seconds']:.3g} rays/s"
                     if method == "ray" else ""))
            print(f"  ratio rust / reference: {rust_pairs / ref_pairs:.1f}× (wall), "
                  f"{(n * m / rust['kernel_cpu']) / (n * args.ref_images / ref['cpu']):.1f}× "
                  "(CPU time)")
        print(f"\nend-to-end thermogis.fuse (zbuffer, image I/O included): {res['seconds']:.2f} s,"
              f" {n * m / res['seconds']:.3g} pairs/s; peak memory "
              f"{res['peak_bytes'] / 2**30:.2f} GiB")
        z = rows[0]
        print("\ntargets (wall clock, this machine's cores): zbuffer ≥ 1e8 pairs/s: "
              f"{'met' if z[3] >= 1e8 else 'MISSED'} ({z[3]:.3g}); ≥ 30× reference: "
              f"{'met' if z[3] / z[4] >= 30 else 'MISSED'} ({z[3] / z[4]:.0f}×); peak < 1.5 GB: "
              f"{'met' if res['peak_bytes'] < 1.5e9 else 'MISSED'} "
              f"({res['peak_bytes'] / 1e9:.2f} GB)")


if __name__ == "__main__":
    main()
