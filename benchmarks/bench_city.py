"""City benchmark (issue 16): ``thermogis fuse`` on a generated district, stage by stage.

    python benchmarks/bench_city.py [--points 10000000] [--frames 1000] [--copies 1] [--cache DIR]

Scene: the simulator's campus district (:func:`thermogis.simulate.district.district`) sampled to
about ``--points`` points (LAZ, EPSG:25832, no normals: the fusion estimates them), seen by
``--frames`` small thermal frames (160×128, the FLIR Duo Pro R's optics at a quarter of its
resolution, float TIFF) from a grid of nadir-tilted cameras at 60 m over the survey area, each
rendered by ray casting the mesh and reading the simulator's temperature field. Every frame
covers the one campus, so the views per point grow with the frames (about 83 at 10 M / 1 000);
``--copies N`` sets N campuses side by side (10 m apart) and shares the points and the frames
out among them, for a survey's overlap at the same size (N = 7: about 12). The scene is
cached in ``--cache`` (default ``/tmp/thermogis-bench-city/<points>-<frames>``), not in the
repository; a later run reuses it.

Measured in this run, on this machine's cores (other work on the machine slows every figure;
the load average is printed):

* ``thermogis fuse --cloud cloud.laz --cameras cameras.json --out fused.laz`` as a command (a
  fresh Python process): wall time and peak memory (RSS);
* the same work stage by stage in a child process: Python imports, read (LAZ), set-up
  (neighbours, spacing, PCA normals, tiles), frames (read, decode, fuse), statistics, write
  (LAZ), each with its time and the peak RSS so far;
* the NumPy z-buffer of ``tests/support/reference.py`` (the same algorithm in NumPy and
  SciPy's cKDTree) on ``--ref-points`` randomly chosen points and ``--ref-frames`` frames,
  scaled linearly to the whole scene (its set-up by points, its frame loop by points × frames:
  both are linear in them); the ratio is that estimate over the command's wall time.

Goals (issue 16): the command ≥ 20× the NumPy z-buffer; at 10 M points / 1 000 frames ≤ 30 s
end to end on 2 cores, peak memory ≤ 100 B/point + one image batch.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# The NumPy oracle is test support, outside the installed package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

WIDTH, HEIGHT = 160, 128
ALTITUDE, TILT = 60.0, 30.0


def sensor():  # noqa: ANN201 - thermogis.cameras.Sensor, imported late
    """The thermal sensor of the frames: thermal_sensor()'s optics at a quarter resolution."""
    from thermogis.cameras import Sensor
    from thermogis.simulate.sensor import thermal_sensor

    th = thermal_sensor()
    s = WIDTH / th.width
    return Sensor(width=WIDTH, height=HEIGHT, fx=th.fx * s, fy=th.fy * s,
                  cx=(WIDTH - 1) / 2, cy=(HEIGHT - 1) / 2, k1=th.k1, k2=th.k2)


def poses(extent: tuple[float, float, float, float], n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` world→camera poses on a grid over ``extent``, headings turning by 90° frame to
    frame (every side of every building is seen), tilted ``TILT`` from nadir."""
    from thermogis.simulate.flight import camera_rotation

    x0, y0, x1, y1 = extent
    cols = max(1, round(math.sqrt(n * (x1 - x0) / (y1 - y0))))
    rows = math.ceil(n / cols)
    out = []
    for i in range(n):
        r, c = divmod(i, cols)
        centre = np.array([x0 + (c + 0.5) * (x1 - x0) / cols,
                           y0 + (r + 0.5) * (y1 - y0) / rows, ALTITUDE])
        R = camera_rotation(90.0 * (i % 4), TILT)
        out.append((R, -R @ centre))
    return out


def build(root: Path, n_points: int, n_frames: int, copies: int = 1) -> None:
    """Write the scene (cloud.laz, cameras.json, thermal/*.tiff) into ``root`` (new):
    ``copies`` campuses side by side along x (10 m apart), the points and the frames shared
    out among them."""
    import pyproj
    import tifffile

    from thermogis import _fusion
    from thermogis.atomic import atomic_dir
    from thermogis.camera import sensor_array
    from thermogis.cameras import CameraSet, ImageEntry, write_cameras
    from thermogis.cloud import Cloud, write_cloud
    from thermogis.simulate.cloud import sample_cloud
    from thermogis.simulate.district import district
    from thermogis.simulate.survey import CRS, OFFSET
    from thermogis.simulate.temperature import TemperatureField

    dist = district("campus", 0)
    x0, y0, x1, y1 = dist.extent
    centroid = dist.vertices[dist.triangles].mean(axis=1)
    inside = ((centroid[:, 0] >= x0) & (centroid[:, 0] <= x1) & (centroid[:, 1] >= y0)
              & (centroid[:, 1] <= y1))
    spacing = math.sqrt(float(dist.areas[inside].sum()) * copies / n_points)
    pc = sample_cloud(dist, spacing=spacing, seed=0)
    offset = np.array(OFFSET)
    fld = TemperatureField(dist, seed=0)
    width = float(np.ptp(dist.vertices[:, 0])) + 10.0
    shifts = np.array([[k * width, 0.0, 0.0] for k in range(copies)])
    n_tri = len(dist.triangles)
    scene = _fusion.RenderScene(
        np.vstack([dist.vertices + d for d in shifts]),
        np.vstack([dist.triangles + k * len(dist.vertices) for k in range(copies)]).astype(np.uint32))
    th = sensor()
    views = []  # (copy, pose): the frames shared out among the copies, each over its extent
    for k, d in enumerate(shifts):
        x0, y0, x1, y1 = dist.extent
        m = n_frames // copies + (k < n_frames % copies)
        views += [(k, pose) for pose in poses((x0 + d[0], y0, x1 + d[0], y1), m)]
    with atomic_dir(root) as tmp:
        (tmp / "thermal").mkdir()
        write_cloud(tmp / "cloud.laz", Cloud(
            xyz=np.vstack([pc.xyz + d for d in shifts]) + offset,
            crs=pyproj.CRS.from_user_input(CRS),
            rgb=np.tile(pc.rgb.astype(np.uint16) * 257, (copies, 1)),
            classification=np.tile(pc.component, copies)))
        images = []
        for i, (_, (R, t)) in enumerate(views):
            p, f, _, _ = scene.render(sensor_array(th), np.ascontiguousarray(R), t)
            img = np.full(f.shape, np.nan, np.float32)
            hit = f >= 0
            # the temperature of the original campus's face under the hit
            copy = f[hit] // n_tri
            img[hit] = fld.at(p[hit] - shifts[copy], f[hit] % n_tri)
            name = f"thermal/{i:05d}.tiff"
            tifffile.imwrite(tmp / name, img, photometric="minisblack")
            images.append(ImageEntry(f"{i:05d}", "thermal", name, R, t))
        write_cameras(tmp / "cameras.json", CameraSet(sensors={"thermal": th}, images=images,
                                                      crs=CRS, offset=offset, root=tmp))


def peak_rss() -> int:
    """Peak resident memory of this process so far, bytes."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def stages(root: Path, out: Path) -> None:
    """Child: the command's work stage by stage; prints the stages as JSON."""
    t0 = time.perf_counter()
    import warnings

    from thermogis.cameras import read_cameras
    from thermogis.cli.fusion import fuse_command  # noqa: F401 - the command's imports
    from thermogis.cloud import read_cloud, write_cloud
    from thermogis.fusion import _prepare, _stream, metrics
    from thermogis.runsummary import fuse_summary

    rows: list[dict] = []

    def done(name: str, start: float) -> float:
        now = time.perf_counter()
        rows.append({"stage": name, "seconds": now - start, "peak_rss": peak_rss()})
        return now

    t = done("imports", t0)
    cameras = read_cameras(root / "cameras.json")
    cloud = read_cloud(root / "cloud.laz")
    t = done("read", t)
    fuser, images, units = _prepare(cloud, cameras, "zbuffer", [0.3], mesh=None, sensors=None,
                                    splat_scale=2.0, max_incidence=70.0, max_range=None,
                                    progress=None)
    t = done("set-up", t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cameras at the edge that see nothing
        for _ in _stream(fuser, cameras, images, 8, None, keep=False):
            pass
    t = done("frames", t)
    r = fuser.result(0)
    from thermogis.fusion import FusionResult

    result = FusionResult(mean=r["mean"], sd=r["sd"], count=r["count"], min=r["min"],
                          max=r["max"], angle=r["angle"], range=r["range"],
                          sav=metrics.sav(r["sd"], r["count"]),
                          emd=metrics.emd(r["sd"], r["count"]), method="zbuffer",
                          max_distance=0.3, units=units)
    summary = fuse_summary(result, cloud=root / "cloud.laz", cameras=root / "cameras.json",
                           mesh=None, max_incidence=70.0, max_range=None, splat_scale=None,
                           model_scale=cameras.scale)
    t = done("statistics", t)
    write_cloud(out, cloud, result, summary=summary)
    done("write", t)
    print(json.dumps({"rows": rows, "observed": result.n_observed,
                      "observations": int(np.asarray(r["count"], np.int64).sum())}))


def reference(root: Path, n_ref: int, m_ref: int) -> dict:
    """Child: the NumPy z-buffer on ``n_ref`` random points and the first ``m_ref`` frames: its
    set-up (cKDTree, spacing, normals) and its whole run, seconds."""
    from scipy.spatial import cKDTree

    from support.reference import fuse_reference, spacing_normals
    from thermogis.cameras import CameraSet, read_cameras
    from thermogis.cloud import read_cloud

    cloud = read_cloud(root / "cloud.laz")
    cams = read_cameras(root / "cameras.json")
    local = cloud.xyz - cams.offset
    pick = np.random.default_rng(0).choice(len(local), min(n_ref, len(local)), replace=False)
    pts = np.ascontiguousarray(local[np.sort(pick)])
    t0 = time.perf_counter()
    spacing_normals(pts, cKDTree(pts))
    setup = time.perf_counter() - t0
    sub = CameraSet(cams.sensors, cams.images[:m_ref], crs=cams.crs, offset=cams.offset,
                    root=cams.root)
    t0 = time.perf_counter()
    fuse_reference(pts, sub, "zbuffer", 0.3)
    return {"setup": setup, "whole": time.perf_counter() - t0, "points": len(pts),
            "frames": len(sub.images)}


def command(root: Path, out: Path) -> dict:
    """``thermogis fuse`` in a fresh process: wall seconds and peak RSS (bytes)."""
    code = ("import resource, sys\nfrom thermogis.cli import main\nsys.argv = ['thermogis'] + "
            "sys.argv[1:]\ntry:\n    main()\nfinally:\n    print('PEAK', resource.getrusage("
            "resource.RUSAGE_SELF).ru_maxrss * 1024, file=sys.stderr)")
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", code, "fuse", "--cloud", str(root / "cloud.laz"),
                          "--cameras", str(root / "cameras.json"), "--out", str(out), "--quiet"],
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode != 0:
        sys.exit(f"thermogis fuse failed:\n{run.stderr}")
    peak = int(next(line.split()[1] for line in run.stderr.splitlines()
                    if line.startswith("PEAK")))
    return {"seconds": wall, "peak_rss": peak, "line": run.stdout.strip()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=10_000_000)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--copies", type=int, default=1,
                    help="campuses side by side sharing the points and frames (1: every frame "
                         "over the one campus, about 83 views per point at 10 M / 1 000; 7: "
                         "about 12, a survey's overlap)")
    ap.add_argument("--cache", type=Path, default=None,
                    help="scene folder (default /tmp/thermogis-bench-city/POINTS-FRAMES[-xCOPIES])")
    ap.add_argument("--ref-points", type=int, default=1_000_000,
                    help="points the NumPy z-buffer runs on (scaled to the scene)")
    ap.add_argument("--ref-frames", type=int, default=20,
                    help="frames the NumPy z-buffer runs on (scaled to the scene)")
    ap.add_argument("--stages", nargs=2, type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--reference", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--build", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.build:
        build(args.build, args.points, args.frames, args.copies)
        return
    if args.stages:
        stages(*args.stages)
        return
    if args.reference:
        print(json.dumps(reference(Path(args.reference[0]), int(args.reference[1]),
                                   int(args.reference[2]))))
        return
    if args.copies < 1:
        sys.exit("--copies: give 1 or more")
    name = f"{args.points}-{args.frames}" + (f"-x{args.copies}" if args.copies > 1 else "")
    root = args.cache or Path("/tmp/thermogis-bench-city") / name
    if not (root / "cameras.json").is_file():
        root.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        # in a child: Linux keeps a process's peak RSS across fork and exec, so a scene built
        # here would stand in every measuring child's peak
        subprocess.run([sys.executable, __file__, "--build", str(root), "--points",
                        str(args.points), "--frames", str(args.frames), "--copies",
                        str(args.copies)], check=True)
        print(f"scene built in {time.perf_counter() - t0:.0f} s: {root}")
    import laspy

    from thermogis.cameras import read_cameras

    # the header's count: this process stays small (its children inherit its peak RSS)
    with laspy.open(root / "cloud.laz") as reader:
        n = int(reader.header.point_count)
    m = len(read_cameras(root / "cameras.json").images)
    print(f"scene: {n} points (LAZ), {m} frames {WIDTH}×{HEIGHT}; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} at the start")
    with tempfile.TemporaryDirectory(prefix="bench-city-out-", dir=root.parent) as tmp:
        report(root, Path(tmp), n, m, args.ref_points, args.ref_frames)


def report(root: Path, tmp: Path, n: int, m: int, ref_points: int, ref_frames: int) -> None:
    """Run the command, the stages and the reference; print the figures."""
    cmd = command(root, tmp / "fused.laz")
    print(f"\nthermogis fuse (command, fresh process): {cmd['seconds']:.2f} s, peak RSS "
          f"{cmd['peak_rss'] / 2**20:.0f} MiB = {cmd['peak_rss'] / n:.0f} B/point\n  "
          f"{cmd['line']}")
    child = subprocess.run([sys.executable, __file__, "--stages", str(root),
                            str(tmp / "fused-stages.laz")],
                           check=True, capture_output=True, text=True)
    res = json.loads(child.stdout.splitlines()[-1])
    total = sum(r["seconds"] for r in res["rows"])
    print(f"\nobservations (0.3 m): {res['observations']}, {res['observations'] / n:.1f} per point")
    print(f"\nstages (in one process, {total:.2f} s in all; the load average now "
          f"{os.getloadavg()[0]:.1f}):")
    print(f"  {'stage':<11} {'s':>7} {'share':>6} {'peak RSS MiB':>13} {'B/point':>8}")
    for r in res["rows"]:
        print(f"  {r['stage']:<11} {r['seconds']:7.2f} {100 * r['seconds'] / total:5.1f}% "
              f"{r['peak_rss'] / 2**20:13.0f} {r['peak_rss'] / n:8.0f}")
    ref = json.loads(subprocess.run([sys.executable, __file__, "--reference", str(root),
                                     str(ref_points), str(ref_frames)], check=True,
                                    capture_output=True, text=True).stdout.splitlines()[-1])
    scale_n = n / ref["points"]
    est = ref["setup"] * scale_n + (ref["whole"] - ref["setup"]) * scale_n * m / ref["frames"]
    print(f"\nNumPy z-buffer: {ref['whole']:.2f} s on {ref['points']} points × {ref['frames']} "
          f"frames (set-up {ref['setup']:.2f} s) → {est:.0f} s estimated for the scene")
    print(f"ratio NumPy z-buffer / thermogis fuse: {est / cmd['seconds']:.1f}× "
          f"(goal ≥ 20×)")
    batch = 8 * WIDTH * HEIGHT * 4
    print(f"goals at 10 M / 1 000: ≤ 30 s: {cmd['seconds']:.1f} s; ≤ 100 B/point + a batch "
          f"({batch / 2**20:.1f} MiB): {(cmd['peak_rss'] - batch) / n:.0f} B/point; load "
          f"average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
