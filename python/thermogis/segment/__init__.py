"""2-D semantic segmentation of drone frames (RGB, or RGB + registered thermal) into the
building components of thermogis.classes: models trained on simulated surveys (torch, the
optional ``train`` extra), run everywhere with ONNX Runtime.

    model = SegmentationModel.load()            # the shipped model (or a model folder)
    prob = model.predict(rgb, thermal)          # (H, W, C) softmax, channels = model.classes
    thermal_on_rgb = register_thermal(t, rgb_sensor, thermal_sensor, rig)
"""

from __future__ import annotations

from ..classmetrics import confusion, scores
from .inputs import THERMAL_MEAN_C, THERMAL_STD_K, register_thermal
from .model import SegmentationModel, shipped_model_dir

__all__ = ["THERMAL_MEAN_C", "THERMAL_STD_K", "SegmentationModel", "confusion",
           "register_thermal", "scores", "shipped_model_dir"]
