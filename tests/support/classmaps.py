"""Class-probability maps from the simulator's rendered truth, as a segmentation model would
give them: per pixel the component of the face it sees (RenderScene, district truth), one-hot,
blurred and mixed with noise; NaN where a pixel sees no surface. For the label-projection test
and benchmark."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from thermogis.cameras import Sensor


class TruthMaps:
    """Renders the probability maps of one simulated district."""

    def __init__(self, district, blur: float = 1.0, noise: float = 0.3) -> None:
        from thermogis import _fusion

        self.district, self.blur, self.noise = district, blur, noise
        self.scene = _fusion.RenderScene(district.vertices, district.triangles)
        self.classes = tuple(int(c) for c in np.unique(district.component))
        self.channel = np.full(256, -1)
        self.channel[list(self.classes)] = np.arange(len(self.classes))

    def render(self, sensor: Sensor, R: np.ndarray, t: np.ndarray, seed: int) -> np.ndarray:
        """H×W×C float32 probabilities of the view ``(R, t)`` (true pose) of ``sensor``."""
        from thermogis.camera import sensor_array

        _, face, _, _ = self.scene.render(sensor_array(sensor), np.ascontiguousarray(R),
                                          np.ascontiguousarray(t))
        hit = face >= 0
        p = np.zeros(face.shape + (len(self.classes),), np.float32)
        p[hit, self.channel[self.district.component[face[hit]]]] = 1.0
        p = ndimage.gaussian_filter(p, (self.blur, self.blur, 0.0))
        p += np.random.default_rng([7, seed]).uniform(0.0, self.noise, p.shape).astype(np.float32)
        p /= p.sum(axis=-1, keepdims=True)
        p[~hit] = np.nan  # sky: no probabilities
        return p
