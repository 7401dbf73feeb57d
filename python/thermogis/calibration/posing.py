"""Calibration results in cameras.json, and thermal poses derived from RGB poses and the rig.

``sensor.json`` (from ``thermogis calibrate``) and ``rig.json`` (from ``thermogis
calibrate-rig``) are cameras.json documents without images, so
:func:`thermogis.cameras.read_cameras` reads them; ``rig.json`` also carries a
``registration`` object (the homography and the errors).
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path
from ..cameras import FORMAT, VERSION, CameraSet, ImageEntry, RigEntry, Sensor, read_cameras
from ..errors import FormatError, InputError
from .rig import pair_key


def sensor_doc(name: str, sensor: Sensor) -> dict[str, Any]:
    """A cameras.json document holding one sensor and nothing else."""
    return {"format": FORMAT, "version": VERSION, "crs": None, "offset": [0.0, 0.0, 0.0],
            "sensors": {name: sensor.to_dict()}, "rig": {}, "images": []}


def write_json(path: str | os.PathLike[str], doc: dict[str, Any]) -> None:
    """Write a JSON document atomically."""
    text = json.dumps(doc, indent=1, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_sensor_file(path: str | os.PathLike[str], name: str | None = None) -> tuple[str, Sensor]:
    """Read one sensor from a sensor.json / cameras.json (``name`` picks one of several).

    A bare sensor object (``{"width": …, "fx": …}``) is accepted too.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such file", path=path, fix="give the sensor.json from "
                                                        "`thermogis calibrate`") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise FormatError(f"not readable JSON ({e})", path=path) from None
    if isinstance(doc, dict) and "fx" in doc:
        try:
            return name or path.stem, Sensor.from_dict(doc)
        except FormatError as e:
            raise FormatError(e.what, path=path, fix=e.fix) from None
    sensors = read_cameras(path).sensors
    if name is not None:
        if name not in sensors:
            raise InputError(f"no sensor {name!r} (it holds {', '.join(sensors) or 'none'})",
                             path=path, fix="name one of its sensors")
        return name, sensors[name]
    if len(sensors) != 1:
        raise InputError(f"holds {len(sensors)} sensors, not one", path=path,
                         fix="name the sensor to use")
    return next(iter(sensors.items()))


def read_rig_file(path: str | os.PathLike[str]) -> tuple[CameraSet, dict[str, Any]]:
    """Read a rig.json: the camera set (sensors and rig) and its ``registration`` object."""
    cams = read_cameras(path)
    if not cams.rig:
        raise FormatError("holds no rig entry", path=path,
                          fix="give the rig.json written by `thermogis calibrate-rig`")
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    return cams, dict(doc.get("registration") or {})


def the_rig(cams: CameraSet, path: str | os.PathLike[str] | None = None,
            sensor: str | None = None) -> RigEntry:
    """The (only, or named) rig entry of a camera set, with both its sensors present."""
    if sensor is None:
        if len(cams.rig) != 1:
            raise InputError(f"{len(cams.rig)} rig entries", path=path,
                             fix="name the rig sensor to use")
        sensor = next(iter(cams.rig))
    if sensor not in cams.rig:
        raise InputError(f"no rig entry for {sensor!r}", path=path, fix="run calibrate-rig")
    rig = cams.rig[sensor]
    for s in (rig.sensor, rig.from_sensor):
        if s not in cams.sensors:
            raise FormatError(f"the rig names sensor {s!r}, which is not in \"sensors\"",
                              path=path, fix="add the sensor or recalibrate the rig")
    return rig


def update_cameras(cams: CameraSet, *, sensors: dict[str, Sensor] | None = None,
                   rig: Sequence[RigEntry] = ()) -> CameraSet:
    """A copy of ``cams`` with ``sensors`` and ``rig`` entries set (replacing same-named ones)."""
    out = copy.deepcopy(cams)
    for name, s in (sensors or {}).items():
        if name in out.sensors and (out.sensors[name].width, out.sensors[name].height) != (
                s.width, s.height) and any(im.sensor == name for im in out.images):
            raise InputError(f"sensor {name!r} is {out.sensors[name].width}×"
                             f"{out.sensors[name].height} in the cameras file but was calibrated "
                             f"at {s.width}×{s.height}", fix="calibrate with full-size images")
        out.sensors[name] = s
    for r in rig:
        out.rig[r.sensor] = r
    return out


def _partner_index(cams: CameraSet, rig: RigEntry) -> tuple[dict[str, ImageEntry],
                                                            dict[str, ImageEntry]]:
    """The rig's RGB images by pair key, and by file name or id (for explicit pairs)."""
    by_key: dict[str, ImageEntry] = {}
    by_name: dict[str, ImageEntry] = {}
    for im in cams.images:
        if im.sensor == rig.from_sensor:
            by_key.setdefault(pair_key(im.path), im)
            by_name.setdefault(Path(im.path).name.lower(), im)
            by_name.setdefault(im.id.lower(), im)
    return by_key, by_name


def derive_rig_poses(
    cams: CameraSet, rig: RigEntry, paths: Sequence[str | os.PathLike[str]] = (),
    pairs: Mapping[str, str] | None = None,
) -> tuple[CameraSet, list[str]]:
    """Give every image of the rig's sensor the pose of its RGB partner through the rig.

    The pairing rule (the one ``calibrate-rig`` uses): a thermal image's partner is the RGB
    image whose file name is the same once the band suffix is removed
    (:func:`thermogis.calibration.rig.pair_key`: DJI ``_T``/``_W``, WIRIS
    ``-radiometric``/``-visible``, ``_thermal``/``_rgb``, …). ``pairs`` (thermal file name →
    RGB file name or image id) overrides it for the names it holds.

    Parameters
    ----------
    cams : CameraSet
        Posed RGB images of ``rig.from_sensor``, both sensors defined.
    rig : RigEntry
        ``x_thermal_cam = R · x_rgb_cam + t``.
    paths : sequence of paths
        Thermal files to add; those already listed (under ``rig.sensor``) are re-posed.
    pairs : mapping, optional
        Explicit partners by file name.

    Returns
    -------
    (CameraSet, list of str)
        The new set (the input is left alone; added images take the id ``<rgb id>_<sensor>``,
        the partner's time, and ``pose_from``/``paired_rgb`` fields) and the file names that
        found no partner (left unchanged, or not added).

    Examples
    --------
    >>> import numpy as np
    >>> from thermogis.calibration.posing import derive_rig_poses
    >>> from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor
    >>> s = Sensor(640, 512, 1000.0, 1000.0, 319.5, 255.5)
    >>> rgb = ImageEntry("1", "rgb", "DJI_0001_W.JPG", np.eye(3), np.zeros(3))
    >>> rig = RigEntry("thermal", "rgb", np.eye(3), np.array([0.02, 0.0, 0.0]))
    >>> new, missing = derive_rig_poses(CameraSet({"rgb": s, "thermal": s}, [rgb]), rig,
    ...                                 ["DJI_0001_T.JPG", "DJI_0002_T.JPG"])
    >>> [im.id for im in new.images], missing
    (['1', '1_thermal'], ['DJI_0002_T.JPG'])
    >>> new.images[1].t.tolist()
    [0.02, 0.0, 0.0]
    """
    from ..camera import apply_rig

    if rig.sensor not in cams.sensors or rig.from_sensor not in cams.sensors:
        raise InputError(f"the cameras file needs sensors {rig.from_sensor!r} and "
                         f"{rig.sensor!r} for this rig",
                         fix="write the rig's sensors into it (calibrate-rig --cameras)")
    out = copy.deepcopy(cams)
    by_key, by_name = _partner_index(out, rig)
    explicit = {Path(k).name.lower(): v.lower() for k, v in (pairs or {}).items()}

    def partner(path: str | os.PathLike[str]) -> ImageEntry | None:
        name = Path(path).name.lower()
        if name in explicit:
            return by_name.get(explicit[name])
        return by_key.get(pair_key(path))

    def posed(im: ImageEntry, p: ImageEntry) -> None:
        im.R, im.t = (np.asarray(a) for a in apply_rig(p.R, p.t, rig))
        im.extra.update({"pose_from": "rig", "paired_rgb": p.id})

    unmatched = []
    listed = set()
    for im in out.images:
        if im.sensor != rig.sensor:
            continue
        listed.add(Path(out.image_path(im)).resolve())
        p = partner(im.path)
        if p is None:
            unmatched.append(Path(im.path).name)
            continue
        posed(im, p)
    ids = {im.id for im in out.images}
    for path in paths:
        path = Path(path)
        if path.resolve() in listed:
            continue
        listed.add(path.resolve())
        p = partner(path)
        if p is None:
            unmatched.append(path.name)
            continue
        try:
            rel = os.path.relpath(path.resolve(), out.root.resolve())
        except ValueError:  # another drive (Windows)
            rel = str(path.resolve())
        new_id = f"{p.id}_{rig.sensor}"
        while new_id in ids:
            new_id += "_"
        ids.add(new_id)
        im = ImageEntry(id=new_id, sensor=rig.sensor, path=Path(rel).as_posix(),
                        R=np.eye(3), t=np.zeros(3), time=p.time)
        posed(im, p)
        out.images.append(im)
    return out, unmatched
