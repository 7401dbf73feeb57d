"""Train and compare the segmentation models; reproduces the shipped model.

    python benchmarks/train_segmentation.py --out seg_out            # the full run (~35 min)
    python benchmarks/train_segmentation.py --out seg_out --quick    # `make bench`: a minute
    python benchmarks/train_segmentation.py --out seg_out --ship     # also replace the shipped model
    python benchmarks/train_segmentation.py --out seg_out --reuse    # resume: keep trained models

Simulates the training surveys (10, series 0) and the held-out surveys (2, series 1: a campus
and a city) with thermogis.segment.surveys, trains DeepLabV3+ and PSPNet on RGB and on RGB +
thermal with the same steps, batches and seed, scores all four on the held-out surveys
(`thermogis segment evaluate`: metrics.md, table5.md) and prints the RGB+T / RGB mIoU ratio of
each architecture (the baseline is the RGB model of the same run). ``--ship`` copies the
DeepLabV3+ RGB+T model's ONNX file and card into python/thermogis/segment/models/.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from thermogis.segment.evaluate import evaluate  # noqa: E402
from thermogis.segment.inputs import THERMAL_NORMS  # noqa: E402
from thermogis.segment.model import SHIPPED, shipped_model_dir  # noqa: E402
from thermogis.segment.surveys import write_training_surveys  # noqa: E402
from thermogis.segment.train import TrainConfig, _onnx_parameters, train  # noqa: E402


def surveys(data: Path, quick: bool) -> tuple[list[Path], list[Path]]:
    n_train, n_held = (2, 2) if quick else (10, 2)
    tr, he = data / "train", data / "held"
    if not tr.exists():
        data.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        write_training_surveys(tr, n_train, seed=0)
        write_training_surveys(he, n_held, seed=1)
        print(f"simulated {n_train} + {n_held} surveys in {time.perf_counter() - t:.0f} s")
    return sorted(tr.iterdir()), sorted(he.iterdir())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--data", type=Path, default=None, help="survey folder (default OUT/data)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--archs", default="deeplabv3plus,pspnet")
    ap.add_argument("--channels", default="rgb,rgbt", help="channel sets to train, in order")
    ap.add_argument("--thermal-norm", default=TrainConfig.thermal_norm,
                    choices=THERMAL_NORMS, help="thermal normalisation of the models trained")
    ap.add_argument("--seed", type=int, default=0, help="training seed (the data stay)")
    ap.add_argument("--ship", action="store_true")
    ap.add_argument("--reuse", action="store_true",
                    help="keep models already trained in OUT (resume an interrupted run)")
    a = ap.parse_args()
    if a.quick and a.out.exists():  # `make bench` reruns from scratch
        shutil.rmtree(a.out)
    a.out.mkdir(parents=True, exist_ok=True)
    train_s, held_s = surveys(a.data or a.out / "data", a.quick)
    steps = a.steps or (20 if a.quick else 400)
    models = []
    for arch in a.archs.split(","):
        for channels in a.channels.split(","):
            name = f"sim-{arch}-{channels}"
            cfg = TrainConfig(arch=arch, channels=channels, steps=steps,
                              crop=64 if a.quick else 96, seed=a.seed,
                              thermal_norm=a.thermal_norm)
            t = time.perf_counter()
            if a.reuse and (a.out / name / "model.json").is_file():
                doc = json.loads((a.out / name / "model.json").read_text())
                print(f"{name}: reused ({doc['training']['steps']} steps, thermal_norm "
                      f"{doc.get('thermal_norm', 'absolute')})")
                models.append(a.out / name)
                continue
            doc = train(train_s, a.out / name, cfg, held_out=held_s, name=name)
            m = doc["metrics"]
            print(f"{name}: {time.perf_counter() - t:.0f} s, loss {doc['training']['loss_start']:.3f}"
                  f" -> {doc['training']['loss_end']:.3f}, held-out mIoU {m['miou']:.3f}, "
                  f"accuracy {m['accuracy']:.3f}, onnx {doc['onnx_bytes'] / 1e6:.1f} MB", flush=True)
            models.append(a.out / name)
    doc = evaluate(models, held_s, a.out / "evaluation")
    by = {(r["arch"], r["channels"]): r["metrics"]["miou"] for r in doc["models"]}
    ratios = []
    for arch in a.archs.split(","):
        if (arch, "rgb") not in by or (arch, "rgbt") not in by:
            continue
        ratios.append(f"{arch}: mIoU RGB {by[(arch, 'rgb')]:.3f}, RGB+T {by[(arch, 'rgbt')]:.3f}, "
                      f"ratio RGB+T / RGB {by[(arch, 'rgbt')] / by[(arch, 'rgb')]:.3f}")
        print(ratios[-1])
    print((a.out / "evaluation" / "table5.md").read_text())
    if a.ship:
        src, dst = a.out / SHIPPED, shipped_model_dir()
        dst.mkdir(parents=True, exist_ok=True)
        card = json.loads((src / "model.json").read_text())
        card["comparison"] = ((a.out / "evaluation" / "table5.md").read_text().split("\n", 2)[2]
                              + f"\nAll trained alike ({steps} steps, seed {a.seed}, thermal "
                              f"normalisation {a.thermal_norm}) on the same "
                              "surveys; "
                              + "; ".join(ratios) + ".\n")
        card["training"]["script"] = "benchmarks/train_segmentation.py --out OUT --ship"
        card["training"]["surveys"] = [p.name for p in train_s]
        card["training"]["held_out"] = [p.name for p in held_s]
        card["parameters"] = _onnx_parameters(src / "model.onnx")
        for f in ("model.onnx", "model.json", "MODEL.md"):
            (dst / f).unlink(missing_ok=True)
        shutil.copy(src / "model.onnx", dst / "model.onnx")
        from thermogis.segment.card import write_card

        write_card(dst, card)
        print(f"shipped {SHIPPED} ({(dst / 'model.onnx').stat().st_size / 1e6:.1f} MB) -> {dst}")


if __name__ == "__main__":
    main()
