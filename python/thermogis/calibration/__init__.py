"""Camera calibration and thermal-to-RGB registration (OpenCV).

* :mod:`.boards` — pattern geometry, image loading, detection with thermal pre-processing;
* :mod:`.intrinsics` — one camera's intrinsics and distortion from board views;
* :mod:`.rig` — the thermal ⇐ RGB pose (stereo calibration) and the homography alternative;
* :mod:`.register` — warping thermal images onto their RGB images (RGB+T datasets);
* :mod:`.posing` — calibration results into cameras.json, thermal poses from RGB poses;
* :mod:`.report` — JSON / markdown / PNG reports;
* :mod:`.render` — synthetic board images seen by a known camera.
"""

from __future__ import annotations

from .boards import Board, Detection, detect, list_images, read_board_image, to_8bit
from .intrinsics import IntrinsicsResult, View, calibrate_folder, calibrate_views, detect_views
from .posing import derive_rig_poses, read_rig_file, read_sensor_file, update_cameras
from .register import register_pairs, registration_maps, warp_thermal
from .rig import Pair, RigResult, calibrate_rig, calibrate_rig_views, pair_images

__all__ = [
    "Board", "Detection", "IntrinsicsResult", "Pair", "RigResult", "View", "calibrate_folder",
    "calibrate_rig", "calibrate_rig_views", "calibrate_views", "derive_rig_poses", "detect",
    "detect_views", "list_images", "pair_images", "read_board_image", "read_rig_file",
    "read_sensor_file", "register_pairs", "registration_maps", "to_8bit", "update_cameras",
    "warp_thermal",
]
