"""OpenCV calls whose Python signature differs between the versions thermogis runs with.

``cv2.undistortPoints`` takes ``criteria`` as a keyword only from OpenCV 4.12 on (and 5.x); the
4.x wheels that work with Debian 12's NumPy 1.24 (QGIS' Python, opencv-python-headless < 4.12)
offer the same iteration as ``cv2.undistortPointsIter`` instead.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np


def undistort_points(pts: np.ndarray, K: np.ndarray, dist: np.ndarray,  # noqa: N803
                     P: np.ndarray | None = None, criteria: Any = None) -> np.ndarray:  # noqa: N803
    """``cv2.undistortPoints(pts, K, dist, R=None, P=P, criteria=criteria)`` on any OpenCV."""
    if criteria is None:
        return cv2.undistortPoints(pts, K, dist, R=None, P=P)
    iterate = getattr(cv2, "undistortPointsIter", None)
    if iterate is not None:
        return iterate(pts, K, dist, None, P, criteria)
    return cv2.undistortPoints(pts, K, dist, R=None, P=P, criteria=criteria)
