"""A trained segmentation model run with ONNX Runtime (no torch needed)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError
from .card import CARD, ONNX, read_card
from .inputs import DEFAULT_THERMAL_NORM, channel_count, check_rgb, normalise

SHIPPED = "sim-deeplabv3plus-rgbt"
"""The model shipped inside the package (``segment/models/<SHIPPED>``)."""

_FIX = "give a model folder written by `thermogis segment train` (model.onnx + model.json)"


def shipped_model_dir() -> Path:
    """Folder of the model that ships with thermogis."""
    return Path(__file__).with_name("models") / SHIPPED


def _resize(a: np.ndarray, size: tuple[int, int], *, nearest: bool = False) -> np.ndarray:
    import cv2

    if (a.shape[1], a.shape[0]) == size:
        return a
    return cv2.resize(a, size, interpolation=cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR)


def _resize_thermal(t: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """NaN-aware resize: NaN where most of the source pixels had no reading."""
    t = np.asarray(t, np.float32)
    ok = np.isfinite(t)
    val = _resize(np.where(ok, t, 0.0).astype(np.float32), size)
    w = _resize(ok.astype(np.float32), size)
    return np.where(w > 0.5, val / np.maximum(w, 1e-6), np.nan).astype(np.float32)


def model_folder(folder: Path, fix: str) -> Path:
    """A model folder holding ``model.onnx`` and ``model.json`` (a path to either names its
    folder), or an InputError saying what is missing."""
    if folder.is_file() and folder.name in (ONNX, CARD):
        folder = folder.parent
    if not folder.exists():
        raise InputError("no such model folder", path=folder, fix=fix)
    if not folder.is_dir():
        raise InputError("is a file, not a model folder", path=folder, fix=fix)
    for name in (ONNX, CARD):
        if not (folder / name).is_file():
            raise InputError(f"the model folder holds no {name}", path=folder, fix=fix)
    return folder


class SegmentationModel:
    """A model folder: ``model.onnx`` and its card ``model.json``.

    Attributes: ``classes`` (thermogis.classes codes of the output channels, in order; 0 = no
    surface), ``channels`` ("rgb" or "rgbt"), ``thermal_norm`` (how the thermal channel is
    normalised: "absolute" or "image-median", :mod:`.inputs`), ``input_size`` (width, height
    the network runs at), ``card`` (the whole model card), ``path`` (the folder).
    """

    def __init__(self, path: Path, card: dict[str, Any], session: Any) -> None:
        self.path = path
        self.card = card
        self.classes: tuple[int, ...] = tuple(card["classes"])
        self.channels: str = card["channels"]
        self.thermal_norm: str = card.get("thermal_norm", DEFAULT_THERMAL_NORM)
        self.input_size: tuple[int, int] = (int(card["input_size"][0]),
                                            int(card["input_size"][1]))
        self._session = session
        self._input = session.get_inputs()[0].name

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None = None) -> SegmentationModel:
        """Load a model folder (None = the shipped model); a path to its ``model.onnx`` or
        ``model.json`` names the folder too."""
        folder = model_folder(shipped_model_dir() if path is None else Path(path), _FIX)
        card = read_card(folder / CARD)
        session = onnx_session(folder / ONNX)
        shape = session.get_inputs()[0].shape
        n_out = session.get_outputs()[0].shape
        want = channel_count(card["channels"])
        if len(shape) != 4 or shape[1] != want:
            raise FormatError(f"the ONNX model takes {shape[1] if len(shape) == 4 else '?'} "
                              f"channels, its card says {card['channels']} ({want})",
                              path=folder / ONNX, fix="give the card the model was trained with")
        if len(n_out) != 4 or n_out[1] != len(card["classes"]):
            raise FormatError("the ONNX model's outputs do not match the card's classes",
                              path=folder / ONNX, fix="give the card the model was trained with")
        return cls(folder, card, session)

    def logits(self, x: np.ndarray) -> np.ndarray:
        """Raw network output (C, h, w) of a normalised input (channels, h, w) at input_size."""
        out = self._session.run(None, {self._input: x[None].astype(np.float32)})[0]
        return np.asarray(out[0], np.float32)

    def predict(self, rgb: np.ndarray, thermal: np.ndarray | None = None) -> np.ndarray:
        """Softmax class probabilities (H, W, C) float32 at the input's resolution.

        ``rgb``: (H, W, 3) uint8; ``thermal``: (H, W) float32 °C registered onto the RGB frame
        (NaN = no reading), required for an ``rgbt`` model and ignored by an ``rgb`` one.
        """
        rgb = check_rgb(rgb)
        h, w = rgb.shape[:2]
        if self.channels == "rgbt" and thermal is None:
            raise InputError("the model takes RGB + thermal, but no thermal image was given",
                             path=self.path,
                             fix="give the registered thermal image (CLI: --thermal and --rig)")
        if thermal is not None and np.asarray(thermal).shape != (h, w):
            raise InputError(f"the thermal image is {np.asarray(thermal).shape}, the RGB image "
                             f"{(h, w)}", fix="register the thermal image onto the RGB frame")
        small_t = None
        if self.channels == "rgbt" and thermal is not None:
            small_t = _resize_thermal(thermal, self.input_size)
        x = normalise(_resize(rgb, self.input_size), small_t, self.channels, self.thermal_norm)
        z = self.logits(x)
        z = z - z.max(axis=0, keepdims=True)
        p = np.exp(z)
        p /= p.sum(axis=0, keepdims=True)
        full = _resize(np.ascontiguousarray(np.moveaxis(p, 0, 2)), (w, h))
        if full.ndim == 2:
            full = full[:, :, None]
        full = np.clip(full, 0.0, None)
        full /= np.maximum(full.sum(axis=2, keepdims=True), 1e-12)
        return full.astype(np.float32)

    def classify(self, rgb: np.ndarray, thermal: np.ndarray | None = None) -> np.ndarray:
        """The most probable class code per pixel (H, W) uint8."""
        p = self.predict(rgb, thermal)
        return np.asarray(self.classes, np.uint8)[p.argmax(axis=2)]


def onnx_session(path: Path, fix: str = _FIX) -> Any:
    """An ONNX Runtime CPU session of ``path`` (FormatError naming ``fix`` for a bad file)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), sess_options=opts,
                                    providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own exception types for a bad file
        raise FormatError(f"not a readable ONNX model ({str(e).splitlines()[0][:80]})",
                          path=path, fix=fix) from None
