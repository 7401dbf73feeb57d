"""Train a segmentation model on simulated surveys (torch, the optional ``train`` extra), export
it to ONNX and write its model card.

Architectures (segmentation-models-pytorch, no pretrained weights: trained from scratch):

* ``deeplabv3plus``: DeepLabV3+ (Chen et al. 2018, arXiv:1802.02611) on a ResNet-18 encoder cut
  to depth 4 (its last stage dropped: output stride 16, 64 decoder channels);
* ``pspnet``: PSPNet (Zhao et al. 2017, arXiv:1612.01105) on a ResNet-18 encoder of depth 3
  (smp's default), 128 pyramid channels.

Training: random square crops of the frames (resized to the model's input size) with random
flips, AdamW with a cosine learning rate, class-weighted cross entropy (weights
``1/sqrt(class frequency)``, normalised to mean 1, clipped to 0.1 … 10) so that the small
classes (roof equipment, vehicles, glazing) count.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..classes import (
    FACADE,
    GLAZING,
    GROUND,
    GROUND_EQUIPMENT,
    HIGH_VEGETATION,
    NO_SURFACE,
    ROOF,
    ROOF_EQUIPMENT,
    VEHICLE,
)
from ..errors import InputError
from ..progress import ProgressCallback, report
from .card import CARD, CHECKPOINT, ONNX, README, write_card
from .inputs import (
    DEFAULT_THERMAL_NORM,
    RGB_MEAN,
    RGB_STD,
    TRAIN_THERMAL_NORM,
    channel_count,
    check_thermal_norm,
    normalise,
    thermal_description,
)

ARCHS = ("deeplabv3plus", "pspnet")
CLASSES: tuple[int, ...] = (NO_SURFACE, GROUND, HIGH_VEGETATION, ROOF, FACADE, ROOF_EQUIPMENT,
                            GLAZING, GROUND_EQUIPMENT, VEHICLE)
"""Output channels of the models trained here: the simulator's components and no surface."""
ENCODER = "resnet18"
OUTPUTS = (ONNX, CARD, README, CHECKPOINT)
"""The files ``train`` writes into its output folder."""
LIMITS = [
    "trained on simulated surveys only (two procedural district styles, a flat-shaded RGB "
    "renderer, a simulated uncooled thermal camera): expect a large domain gap on real photos",
    "small input (frames are resized to the input size): objects of a few pixels (windows, "
    "fans, cars at 80 m) are the weakest classes",
    "thermal is registered onto RGB through the rig in the far field; a rig error or "
    "a low flight shifts the thermal channel against the RGB one",
]
THERMAL_LIMITS = {
    "absolute": "thermal normalisation is fixed (°C statistics in the card): a survey far "
                "outside −15 … +35 °C surfaces is out of the training range",
    "image-median": "thermal normalisation is relative to each image's median reading (the "
                    "contrast within the image, not its level): a frame filled by one surface "
                    "(a close-up of a roof) moves its reference onto that surface",
}
"""The limit of each thermal normalisation, for the card of an RGB + thermal model."""


@dataclass
class TrainConfig:
    """How a model is trained (defaults: the shipped model's settings)."""

    arch: str = "deeplabv3plus"
    channels: str = "rgbt"
    steps: int = 400
    batch: int = 8
    crop: int = 96
    lr: float = 2e-3
    seed: int = 0
    thermal_norm: str = TRAIN_THERMAL_NORM  # "absolute" or "image-median" (inputs.py)
    threads: int = 0  # torch threads (0 = all cores)
    extra: dict[str, Any] = field(default_factory=dict)


def limits(cfg: TrainConfig) -> list[str]:
    """The model card's limits of a model trained with ``cfg``."""
    return LIMITS + ([THERMAL_LIMITS[cfg.thermal_norm]] if cfg.channels == "rgbt" else [])


def torch_module() -> Any:
    """``torch``, or an InputError naming the extra (triton kept out as :func:`torch_modules`
    says)."""
    if "triton" not in sys.modules and any(m.startswith("vtkmodules.vtkRendering")
                                           for m in sys.modules):
        sys.modules["triton"] = None  # type: ignore[assignment]  # import triton → ImportError
    try:
        import torch
    except ImportError:
        raise InputError("training needs torch", fix="pip install 'thermogis[train]'") from None
    return torch


def torch_modules() -> tuple[Any, Any]:
    """``torch`` and ``segmentation_models_pytorch``, or an InputError naming the extra.

    Triton (which torch's compiler pulls in through torchvision) links its own LLVM; loaded
    into a process where VTK's off-screen rendering has loaded Mesa's llvmpipe (and its LLVM),
    it crashes the process (SIGSEGV in ``triton._C.libtriton``). Training compiles no kernels,
    so in such a process triton is kept out (torch then reports it absent).
    """
    torch = torch_module()
    try:
        import segmentation_models_pytorch as smp
    except ImportError:
        raise InputError("training needs torch and segmentation-models-pytorch",
                         fix="pip install 'thermogis[train]'") from None
    return torch, smp


def build_network(arch: str, channels: str, n_classes: int = len(CLASSES)) -> Any:
    """The untrained torch network of ``arch`` for ``channels`` input."""
    _, smp = torch_modules()
    n_in = channel_count(channels)
    if arch == "deeplabv3plus":
        return smp.DeepLabV3Plus(ENCODER, encoder_weights=None, encoder_depth=4,
                                 decoder_channels=64, in_channels=n_in, classes=n_classes)
    if arch == "pspnet":
        return smp.PSPNet(ENCODER, encoder_weights=None, encoder_depth=3, psp_out_channels=128,
                          in_channels=n_in, classes=n_classes)
    raise InputError(f"unknown architecture {arch!r}", fix=f"use {' or '.join(ARCHS)}")


def input_size_of(arch: str, width: int, height: int) -> tuple[int, int]:
    """The network input size for frames of ``width`` × ``height``: multiples of 32 for
    DeepLabV3+ (its stride), of 48 for PSPNet (stride 8 × its 6-bin pyramid, which ONNX's
    fixed pooling needs to divide the feature map)."""
    k = 48 if arch == "pspnet" else 32
    return (max(k, int(round(width / k)) * k), max(k, int(round(height / k)) * k))


def prepare(frames: Any, channels: str, size: tuple[int, int],
            thermal_norm: str = DEFAULT_THERMAL_NORM) -> tuple[np.ndarray, np.ndarray]:
    """Network inputs (N, C, H, W) float32 and class indices (N, H, W) int64 of ``frames``
    (thermal normalised per ``thermal_norm`` on the whole resized frame, as predict does)."""
    import cv2

    from .model import _resize_thermal

    lut = np.full(256, 0, np.int64)  # an unknown code counts as no surface
    lut[np.asarray(CLASSES)] = np.arange(len(CLASSES))
    xs, ys = [], []
    for i in range(len(frames)):
        rgb = cv2.resize(frames.rgb[i], size, interpolation=cv2.INTER_AREA)
        th = _resize_thermal(frames.thermal[i], size) if channels == "rgbt" else None
        xs.append(normalise(rgb, th, channels, thermal_norm))
        ys.append(lut[cv2.resize(frames.labels[i], size, interpolation=cv2.INTER_NEAREST)])
    return np.stack(xs), np.stack(ys)


def class_weights(y: np.ndarray, n: int) -> np.ndarray:
    """``1/sqrt(frequency)`` per class, mean 1 over the classes present, clipped 0.1 … 10."""
    freq = np.bincount(y.ravel(), minlength=n).astype(np.float64)
    w = np.where(freq > 0, 1.0 / np.sqrt(np.maximum(freq, 1) / freq.sum()), 0.0)
    w /= w[freq > 0].mean()
    return np.clip(w, 0.1, 10.0) * (freq > 0)


@dataclass
class TrainResult:
    """What :func:`fit` gives back."""

    network: Any
    loss_start: float
    loss_end: float
    seconds: float
    losses: list[float]


def fit(x: np.ndarray, y: np.ndarray, cfg: TrainConfig,
        progress: ProgressCallback | None = None) -> TrainResult:
    """Train a fresh network on inputs ``x`` (N, C, H, W) and class indices ``y`` (N, H, W).

    ``loss_start``/``loss_end``: the loss on one fixed batch before and after training.
    """
    torch, _ = torch_modules()
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    net = build_network(cfg.arch, cfg.channels)
    n, _, h, w = x.shape
    c = min(cfg.crop, h, w)
    weight = torch.tensor(class_weights(y, len(CLASSES)), dtype=torch.float32)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=max(cfg.steps, 1),
                                                pct_start=0.15)

    def batch(r: np.random.Generator) -> tuple[Any, Any]:
        idx = r.integers(0, n, cfg.batch)
        oy, ox = r.integers(0, h - c + 1, cfg.batch), r.integers(0, w - c + 1, cfg.batch)
        xb = np.stack([x[i, :, a:a + c, b:b + c] for i, a, b in zip(idx, oy, ox, strict=True)])
        yb = np.stack([y[i, a:a + c, b:b + c] for i, a, b in zip(idx, oy, ox, strict=True)])
        if r.random() < 0.5:
            xb, yb = xb[..., ::-1], yb[..., ::-1]
        if r.random() < 0.5:
            xb, yb = xb[..., ::-1, :], yb[..., ::-1, :]
        return (torch.from_numpy(np.ascontiguousarray(xb)),
                torch.from_numpy(np.ascontiguousarray(yb)))

    fixed = batch(np.random.default_rng(cfg.seed + 1))

    def fixed_loss() -> float:
        net.train()
        with torch.no_grad():
            return float(loss_fn(net(fixed[0]), fixed[1]))

    loss_start = fixed_loss()
    t0 = time.perf_counter()
    losses = []
    net.train()
    for step in range(cfg.steps):
        xb, yb = batch(rng)
        loss = loss_fn(net(xb), yb)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
        if step % 10 == 0 or step == cfg.steps - 1:
            report(progress, (step + 1) / cfg.steps,
                   f"step {step + 1}/{cfg.steps}, loss {np.mean(losses[-10:]):.3f}")
    seconds = time.perf_counter() - t0
    loss_end = fixed_loss()
    net.eval()
    return TrainResult(net, loss_start, loss_end, seconds, losses)


def export_onnx(network: Any, path: Path, channels: str, size: tuple[int, int]) -> None:
    """Export ``network`` (eval mode) to ONNX with a fixed (1, C, H, W) input ``input``."""
    import warnings

    torch, _ = torch_modules()
    network.eval()
    dummy = torch.zeros(1, channel_count(channels), size[1], size[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(network, (dummy,), str(path), input_names=["input"],
                          output_names=["logits"], opset_version=17, dynamo=False)


def train(surveys: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
          cfg: TrainConfig | None = None, *, held_out: Sequence[str | os.PathLike[str]] = (),
          name: str | None = None, progress: ProgressCallback | None = None) -> dict[str, Any]:
    """Train on ``surveys``, write ``model.onnx``, ``model.json``, ``MODEL.md`` and
    ``model.pt`` into ``out`` (new or empty; or holding none of them); returns the card.

    ``held_out``: surveys for the card's metrics (default: the last of ``surveys`` when there
    are two or more, else none).
    """
    from ..atomic import output_run

    with output_run():
        return _train(surveys, out, cfg or TrainConfig(), held_out, name, progress)


def _train(surveys: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
           cfg: TrainConfig, held_out: Sequence[str | os.PathLike[str]], name: str | None,
           progress: ProgressCallback | None) -> dict[str, Any]:
    from ..atomic import atomic_path, check_folder, ensure_folder
    from .data import load_frames

    channel_count(cfg.channels)
    check_thermal_norm(cfg.thermal_norm)
    if cfg.arch not in ARCHS:
        raise InputError(f"unknown architecture {cfg.arch!r}", fix=f"use {' or '.join(ARCHS)}")
    if not surveys:
        raise InputError("no training survey given", fix="give --surveys DIR…")
    surveys = [Path(s) for s in surveys]
    held = [Path(s) for s in held_out]
    if not held and len(surveys) >= 2:
        surveys, held = surveys[:-1], surveys[-1:]
    out = check_folder(out, surveys + held, names=OUTPUTS)
    torch, _ = torch_modules()
    report(progress, 0.0, "reading the surveys")
    frames = load_frames(surveys)
    size = input_size_of(cfg.arch, frames.rgb.shape[2], frames.rgb.shape[1])
    held_frames = load_frames(held) if held else None
    x, y = prepare(frames, cfg.channels, size, cfg.thermal_norm)
    res = fit(x, y, cfg, progress=_part(progress, 0.05, 0.9))
    ensure_folder(out)
    with atomic_path(out / ONNX) as tmp:
        export_onnx(res.network, tmp, cfg.channels, size)
    with atomic_path(out / CHECKPOINT) as tmp:
        torch.save({"state_dict": res.network.state_dict(), "arch": cfg.arch,
                    "channels": cfg.channels, "thermal_norm": cfg.thermal_norm,
                    "classes": list(CLASSES), "input_size": list(size)}, tmp)
    n_params = _onnx_parameters(out / ONNX)
    doc = _card(name or out.name, cfg, size, surveys, len(frames), res, n_params,
                (out / ONNX).stat().st_size)
    write_card(out, doc)  # a first card: the model loads from it for the held-out metrics
    if held_frames is not None:
        from .evaluate import evaluate_frames
        from .model import SegmentationModel

        report(progress, 0.92, "held-out metrics")
        m = evaluate_frames(SegmentationModel.load(out), held_frames)
        m["data"] = "held-out simulated surveys " + ", ".join(f"{p.parent.name}/{p.name}"
                                                              for p in held)
        doc["metrics"] = m
        doc["training"]["held_out"] = [str(p) for p in held]
        write_card(out, doc)
    report(progress, 1.0, "model written")
    return doc


def _onnx_parameters(path: Path) -> int:
    """Number of weights in the exported graph (the encoder stages the model uses, batch
    normalisation folded into the convolutions)."""
    import onnx

    graph = onnx.load(str(path)).graph
    return int(sum(int(np.prod(t.dims)) for t in graph.initializer))


def _part(progress: ProgressCallback | None, a: float, b: float) -> ProgressCallback | None:
    from ..progress import scaled

    return scaled(progress, a, b)


def _card(name: str, cfg: TrainConfig, size: tuple[int, int], surveys: list[Path], frames: int,
          res: TrainResult, n_params: int, onnx_bytes: int) -> dict[str, Any]:
    from .card import FORMAT, VERSION, label_name

    return {
        "format": FORMAT, "version": VERSION, "name": name, "arch": cfg.arch,
        "encoder": ENCODER, "encoder_depth": 4 if cfg.arch == "deeplabv3plus" else 3,
        "channels": cfg.channels, "thermal_norm": cfg.thermal_norm,
        "classes": list(CLASSES), "class_names": [label_name(c) for c in CLASSES],
        "input_size": list(size),
        "input_name": "input", "output": "logits (1, classes, H, W); softmax gives probabilities",
        "normalisation": {"rgb": f"(v/255 - {RGB_MEAN}) / {RGB_STD}",
                          "thermal": thermal_description(cfg.thermal_norm)},
        "parameters": n_params, "onnx_bytes": onnx_bytes,
        "training": {
            "data": "simulated surveys (thermogis.segment.surveys: campus and city districts, "
                    "outdoor air -10…+12 °C, sun direction, altitude 40–80 m, camera angle "
                    "0–45°), per-pixel truth from the renderer's hit faces",
            "surveys": [str(p) for p in surveys], "frames": frames, "steps": cfg.steps,
            "batch": cfg.batch, "crop": cfg.crop, "lr": cfg.lr, "seed": cfg.seed,
            "time_s": round(res.seconds, 1), "device": "cpu",
            "loss_start": res.loss_start, "loss_end": res.loss_end, **cfg.extra},
        "metrics": None, "limits": limits(cfg),
    }


def loss_of(network: Any, x: np.ndarray, y: np.ndarray) -> float:
    """Unweighted cross entropy of ``network`` (eval mode) on inputs ``x`` and indices ``y``."""
    torch, _ = torch_modules()
    network.eval()
    with torch.no_grad():
        return float(torch.nn.functional.cross_entropy(network(torch.from_numpy(x)),
                                                       torch.from_numpy(y)))


