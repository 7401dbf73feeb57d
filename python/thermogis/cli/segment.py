"""``thermogis segment``: train, run and score 2-D segmentation models (RGB or RGB + thermal)."""

from __future__ import annotations

from pathlib import Path

import click

from ..segment.inputs import THERMAL_NORMS, TRAIN_THERMAL_NORM
from .progressbar import progress_bar


@click.group("segment")
def segment() -> None:
    """2-D semantic segmentation of drone frames into building components."""


@segment.command("train")
@click.option("--surveys", "surveys", required=True, multiple=True,
              type=click.Path(path_type=Path),
              help="Simulated survey folder with truth/labels (repeat or list several); the "
                   "last is held out for the card's metrics unless --held-out is given.")
@click.option("--held-out", "held_out", multiple=True, type=click.Path(path_type=Path),
              help="Survey folders for the held-out metrics in the model card (repeatable).")
@click.option("--arch", type=click.Choice(["deeplabv3plus", "pspnet"]), default="deeplabv3plus",
              show_default=True, help="Network: DeepLabV3+ or PSPNet, ResNet-18 encoder.")
@click.option("--channels", type=click.Choice(["rgb", "rgbt"]), default="rgbt",
              show_default=True, help="Input: RGB, or RGB + thermal registered with the rig.")
@click.option("--thermal-norm", "thermal_norm", type=click.Choice(list(THERMAL_NORMS)),
              default=TRAIN_THERMAL_NORM, show_default=True,
              help="Thermal channel: (T - 0 °C) / 10 K (absolute), or (T - the image's median "
                   "reading) / 10 K (image-median: the contrast within the image).")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Model folder to create: model.onnx, model.json, MODEL.md, model.pt.")
@click.option("--steps", type=click.IntRange(1), default=400, show_default=True,
              help="Optimiser steps.")
@click.option("--batch", type=click.IntRange(1), default=8, show_default=True,
              help="Crops per step.")
@click.option("--size", type=click.IntRange(32), default=96, show_default=True,
              help="Training crop size, pixels (square).")
@click.option("--seed", type=int, default=0, show_default=True, help="Initialisation and "
              "sampling seed.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def train_command(surveys: tuple[Path, ...], held_out: tuple[Path, ...], arch: str,
                  channels: str, thermal_norm: str, out_dir: Path, steps: int, batch: int,
                  size: int, seed: int, quiet: bool) -> None:
    """Train a model on simulated surveys (needs the train extra: torch)."""
    from ..segment.train import TrainConfig, train

    cfg = TrainConfig(arch=arch, channels=channels, steps=steps, batch=batch, crop=size,
                      seed=seed, thermal_norm=thermal_norm)
    with progress_bar("training", quiet=quiet) as cb:
        doc = train(list(surveys), out_dir, cfg, held_out=list(held_out), progress=cb)
    tr = doc["training"]
    click.echo(f"{tr['frames']} frames, {tr['steps']} steps in {tr['time_s']:.0f} s, loss "
               f"{tr['loss_start']:.3f} -> {tr['loss_end']:.3f}")
    if doc["metrics"]:
        m = doc["metrics"]
        click.echo(f"held-out: pixel accuracy {100 * m['accuracy']:.1f} %, "
                   f"mIoU {100 * m['miou']:.1f} %")
    click.echo(f"model: {out_dir}")


@segment.command("predict")
@click.option("--model", "model", default=None, type=click.Path(path_type=Path),
              help="Model folder (model.onnx + model.json); default: the shipped model.")
@click.option("--images", "images", required=True, multiple=True,
              type=click.Path(path_type=Path), help="RGB image files or folders (repeatable).")
@click.option("--thermal", "thermal", multiple=True, type=click.Path(path_type=Path),
              help="Thermal partners (files or folders, paired by name), for an RGB+T model.")
@click.option("--rig", "rig", default=None, type=click.Path(path_type=Path),
              help="rig.json or cameras.json whose rig registers thermal onto RGB.")
@click.option("--distance", type=float, default=None,
              help="Scene distance for the registration, m (default: far field).")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Folder for <image>.classes.png and <image>.probabilities.npz.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def predict_command(model: Path | None, images: tuple[Path, ...], thermal: tuple[Path, ...],
                    rig: Path | None, distance: float | None, out_dir: Path,
                    quiet: bool) -> None:
    """Segment RGB (+ thermal) images: class map and class probabilities per image."""
    from ..segment.predict import predict_images

    with progress_bar("segmenting", quiet=quiet) as cb:
        written = predict_images(model, list(images), out_dir, thermal=list(thermal), rig=rig,
                                 distance=distance, progress=cb)
    click.echo(f"{len(written) // 2} images segmented into {out_dir}")


@segment.command("evaluate")
@click.option("--model", "models", required=True, multiple=True,
              type=click.Path(path_type=Path), help="Model folder (repeatable).")
@click.option("--surveys", "surveys", required=True, multiple=True,
              type=click.Path(path_type=Path), help="Simulated survey folders with class "
              "truth (repeatable).")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Folder for metrics.json, metrics.md, table5.csv and table5.md.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def evaluate_command(models: tuple[Path, ...], surveys: tuple[Path, ...], out_dir: Path,
                     quiet: bool) -> None:
    """Per-class precision, recall, IoU, F1, accuracy and mIoU; the RGB vs RGB+T table."""
    from ..segment.evaluate import evaluate

    with progress_bar("evaluating", quiet=quiet) as cb:
        doc = evaluate(list(models), list(surveys), out_dir, progress=cb)
    for r in doc["models"]:
        m = r["metrics"]
        click.echo(f"{r['name']}: mIoU {100 * m['miou']:.1f} %, pixel accuracy "
                   f"{100 * m['accuracy']:.1f} %")
    click.echo(f"report: {out_dir / 'metrics.md'}")


commands = [segment]
