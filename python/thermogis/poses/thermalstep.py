"""The thermal-poses step as one API call: ``thermogis poses thermal`` and ``rig-poses``.

Both pose thermal images from their paired RGB images through a rig (thermal ⇐ RGB pose):
:func:`pose_from_pairs` takes the rig entry stored in cameras.json and a pairing (a CSV of
``thermal,rgb`` file names, or two folders paired in sorted order); :func:`pose_from_rig_file`
takes a rig.json from ``calibrate-rig`` and pairs by :func:`thermogis.calibration.posing.
derive_rig_poses`' rules. The Processing plugin calls these; the CLI commands hold the same
steps (to be switched over when ``rig-poses`` is merged into ``poses thermal``).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

from ..atomic import check_file
from ..cameras import CameraSet, read_cameras
from ..errors import InputError

PathLike = str | os.PathLike[str]


@dataclass
class ThermalPoses:
    """The cameras to write, how many thermal images were posed, and those left unposed."""

    cameras: CameraSet
    posed: int
    unposed: list[str]


def pose_from_pairs(cameras: PathLike, out: PathLike, *, sensor: str = "thermal",
                    pairs: PathLike | None = None,
                    thermal_images: PathLike | None = None) -> ThermalPoses:
    """Pose ``sensor``'s images through cameras.json's rig entry; paths relative to ``out``.

    ``pairs`` is a CSV with the columns ``thermal,rgb``; without it the images of
    ``thermal_images`` pair with the posed RGB images in sorted order (equal counts needed).
    """
    from .exif import list_images
    from .thermal import thermal_from_rig

    cameras, out = Path(cameras), Path(out)
    check_file(out, [p for p in (cameras, pairs, thermal_images) if p], suffixes=(".json",))
    cams = read_cameras(cameras)
    rgb = [im for im in cams.images if sensor not in cams.rig or
           im.sensor == cams.rig[sensor].from_sensor]
    if pairs is not None:
        with open(pairs, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        if not rows or "thermal" not in rows[0] or "rgb" not in rows[0]:
            raise InputError("pairs CSV needs the columns thermal,rgb", path=pairs,
                             fix="one row per thermal image and its RGB partner")
        mapping = {r["thermal"]: r["rgb"] for r in rows}
    elif thermal_images is not None:
        names = list_images(thermal_images)
        ids = sorted(im.id for im in rgb)
        if len(names) != len(ids):
            raise InputError(f"{len(names)} thermal images but {len(ids)} posed RGB images",
                             path=thermal_images, fix="give the pairs as a CSV")
        mapping = dict(zip(names, ids, strict=True))
    else:
        raise InputError("give a pairs CSV or a thermal image folder",
                         fix="say which images pair up")
    root = out.resolve().parent
    paths = {t: os.path.relpath((Path(thermal_images) / t).resolve(), root)
             if thermal_images else t for t in mapping}
    result = thermal_from_rig(cams, mapping, sensor, paths)
    for im in result.images:  # RGB paths stay valid beside the new file
        if im.extra.get("pose_from") != "rig":
            im.path = os.path.relpath(cams.image_path(im), root)
    posed = {im.id for im in result.images} - {im.id for im in cams.images}
    return ThermalPoses(result, len(posed), sorted(set(mapping) - posed))


def pose_from_rig_file(cameras: PathLike, rig: PathLike, out: PathLike, *,
                       thermal_images: PathLike | None = None) -> ThermalPoses:
    """Pose the rig sensor's images from rig.json (added from ``thermal_images`` if given).

    ``out`` must lie beside ``cameras`` (image paths are relative to the json file).
    """
    from ..calibration.boards import list_images
    from ..calibration.posing import derive_rig_poses, read_rig_file, the_rig, update_cameras

    cameras, rig, out = Path(cameras), Path(rig), Path(out)
    if out.resolve().parent != cameras.resolve().parent:
        raise InputError("the output must lie in the folder of the input cameras.json", path=out,
                         fix="image paths are relative to the json file: write it beside "
                             "the input")
    check_file(out, [p for p in (cameras, rig, thermal_images) if p is not None],
               suffixes=(".json",))
    rc, _ = read_rig_file(rig)
    entry = the_rig(rc, rig)
    cams = read_cameras(cameras)
    sensors = {k: rc.sensors[k] for k in (entry.sensor, entry.from_sensor)
               if k == entry.sensor or k not in cams.sensors}
    cams = update_cameras(cams, sensors=sensors, rig=[entry])
    paths = list_images(thermal_images) if thermal_images else []
    new, unmatched = derive_rig_poses(cams, entry, paths)
    posed = sum(1 for im in new.images if im.sensor == entry.sensor)
    return ThermalPoses(new, posed, list(unmatched))
