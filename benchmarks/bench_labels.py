"""Label projection benchmark (issue 14 item 4): accuracy and speed on simulated surveys.

    python benchmarks/bench_labels.py [--styles campus,city] [--spacing 0.3] [--blur 1.0]

Per district: the demo's flight (grid, 60 m, 30°, overlaps 70 % / 60 %), the cloud at
``--spacing``, and per thermal frame (640×512) class probabilities made from the simulator's
rendered truth (face per pixel → component), blurred by ``--blur`` px and mixed with uniform
noise ``--noise`` per channel, seen from the reported (perturbed) poses. Prints per method
(zbuffer, ray) the point accuracy, mean IoU, recall and precision per class (glazing: the class
geometry cannot see) and the time, with the ratio to the core's plain fusion pass over the same
frames measured in the same run (the visibility both share).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

# The truth maps are test support, outside the installed package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def survey(style: str, spacing: float, blur: float, noise: float):
    from support.classmaps import TruthMaps
    from thermogis.camera import apply_rig
    from thermogis.cameras import CameraSet, ImageEntry
    from thermogis.simulate.cloud import sample_cloud
    from thermogis.simulate.district import district
    from thermogis.simulate.flight import flight
    from thermogis.simulate.sensor import SensorModel, duo_pro_rig, thermal_sensor
    from thermogis.simulate.survey import SurveyConfig

    cfg = SurveyConfig(style=style)
    d = district(style, cfg.seed)
    pc = sample_cloud(d, spacing, cfg.cloud_noise, cfg.seed)
    th = thermal_sensor()
    plan = flight(d.extent, cfg.pattern, cfg.altitude, cfg.camera_angle, cfg.front_overlap,
                  cfg.side_overlap, sensor=th)
    truth = TruthMaps(d, blur=blur, noise=noise)
    model, rig = SensorModel(), duo_pro_rig()
    images, maps = [], {}
    for i in range(len(plan)):
        R, t = model.perturb_pose(plan.R[i], plan.t[i], np.random.default_rng([cfg.seed, 1, i]))
        Rr, tr = apply_rig(R, t, rig)
        images.append(ImageEntry(f"{i:04d}", "thermal", f"thermal/{i:04d}.tiff", Rr, tr))
        maps[f"{i:04d}"] = truth.render(th, *apply_rig(plan.R[i], plan.t[i], rig), i)
    return pc, CameraSet({"thermal": th}, images), maps, truth.classes


def core_fusion_s(xyz: np.ndarray, cameras, maps, method: str) -> float:
    """The core's plain fusion pass over the same frames (images: the maps' no-data masks)."""
    from thermogis import _fusion
    from thermogis.camera import sensor_array

    t0 = time.perf_counter()
    fu = _fusion.Fuser(np.ascontiguousarray(xyz), 0.3, method=method, max_incidence=70.0)
    ims = cameras.images
    for s in range(0, len(ims), 8):
        b = ims[s:s + 8]
        fu.add_frames([np.where(np.isnan(maps[im.id][..., 0]), np.nan, 0).astype(np.float32)
                       for im in b], [sensor_array(cameras.sensor_of(im)) for im in b],
                      [np.ascontiguousarray(im.R) for im in b], [im.t for im in b])
    return time.perf_counter() - t0


def lookup(maps: dict[str, np.ndarray]):
    """The probability maps by image id."""
    return lambda im: maps[im.id]


def main() -> None:
    from thermogis.classify.labels import project_labels
    from thermogis.evaluate.classification import classification_accuracy

    ap = argparse.ArgumentParser()
    ap.add_argument("--styles", default="campus,city")
    ap.add_argument("--spacing", type=float, default=0.3)
    ap.add_argument("--blur", type=float, default=1.0)
    ap.add_argument("--noise", type=float, default=0.3)
    a = ap.parse_args()
    out = {}
    for style in a.styles.split(","):
        pc, cameras, maps, classes = survey(style, a.spacing, a.blur, a.noise)
        row = {"points": len(pc), "frames": len(maps)}
        for method in ("zbuffer", "ray"):
            base = core_fusion_s(pc.xyz, cameras, maps, method)
            t0 = time.perf_counter()
            v = project_labels(pc.xyz, cameras, lookup(maps), classes, method=method)
            dt = time.perf_counter() - t0
            seen = ~v.unseen
            acc = classification_accuracy(v.classification, pc.component, classes, mask=seen)
            per = {k: {"recall": c["recall"], "precision": c["precision"]}
                   for k, c in acc["per_class"].items()}
            row[method] = {"seen": float(seen.mean()), "accuracy": acc["accuracy"],
                           "mean_iou": acc["mean_iou"], "glazing": per.get("glazing"),
                           "per_class": per, "time_s": dt, "core_fusion_s": base,
                           "time_ratio_to_fusion": dt / base}
            print(f"{style} {method}: {len(pc)} points, {len(maps)} frames, seen "
                  f"{seen.mean():.3f}, accuracy {acc['accuracy']:.4f}, mIoU "
                  f"{acc['mean_iou']:.3f}, glazing recall {per['glazing']['recall']:.3f} "
                  f"precision {per['glazing']['precision']:.3f}; {dt:.1f} s = "
                  f"{dt / base:.2f}× the core's fusion pass ({base:.1f} s)", flush=True)
        out[style] = row
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
