"""OpenSfM / OpenDroneMap ``reconstruction.json`` (and OpenSfM ``tracks.csv``) importer.

Format: OpenSfM docs "Dataset structure" / "Reconstruction file format". A file holds a list of
reconstructions (partial models); each has ``cameras``, ``shots`` (world→camera axis-angle
``rotation`` and ``translation``), ``points`` keyed by track id, and ``reference_lla`` (the
topocentric origin). Conversions are in :mod:`thermogis.camera.conventions`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .model import PoseModel, image_path_for


def _load(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such file", path=path, fix="give reconstruction.json") from None
    except json.JSONDecodeError as e:
        raise FormatError(f"not valid JSON (line {e.lineno}: {e.msg})", path=path,
                          fix="give an OpenSfM reconstruction.json") from None


def read_tracks(path: str | os.PathLike[str]) -> list[tuple[str, str, float, float]]:
    """``(image, track id, x, y)`` rows of an OpenSfM tracks.csv (normalised coordinates)."""
    p = Path(path)
    rows = []
    try:
        text = p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("no such file", path=p,
                         fix="give the tracks.csv beside the model") from None
    for n, ln in enumerate(text):
        if not ln.strip() or ln.startswith("OPENSFM_TRACKS_VERSION"):
            continue
        f = ln.split("\t")
        try:
            rows.append((f[0], f[1], float(f[3]), float(f[4])))
        except (IndexError, ValueError):
            raise FormatError(f"bad track line {n + 1}", path=p,
                              fix="image, track_id, feature_id, x, y, … tab-separated") from None
    return rows


def import_opensfm(path: str | os.PathLike[str], images: str | os.PathLike[str] | None = None,
                   tracks: str | os.PathLike[str] | None = None, which: int = 0) -> PoseModel:
    """Read reconstruction ``which`` (default the first, OpenSfM's largest) of a file.

    ``tracks`` (default ``tracks.csv`` beside the file, when present) gives the observations;
    coordinates stay in OpenSfM's topocentric frame around ``reference_lla``, recorded in the
    images' ``extra`` is not needed: the reference is kept on the returned model's cameras as
    ``crs = None`` and each image's ``extra["opensfm_reference_lla"]``.
    """
    p = Path(path)
    doc = _load(p)
    if not isinstance(doc, list) or not doc:
        raise FormatError("not an OpenSfM reconstruction list", path=p,
                          fix="give reconstruction.json from OpenSfM or ODM (opensfm/)")
    if which >= len(doc):
        raise InputError(f"the file holds {len(doc)} reconstructions, not {which + 1}", path=p)
    rec = doc[which]
    try:
        sensors: dict[str, Sensor] = {}
        for name, cam in rec["cameras"].items():
            try:
                sensors[name] = cv.opensfm_sensor(cam, name)
            except FormatError as e:
                raise FormatError(e.what, path=p, fix=e.fix) from None
        entries: list[ImageEntry] = []
        index: dict[str, int] = {}
        ref = rec.get("reference_lla")
        for shot_name in sorted(rec["shots"]):
            shot = rec["shots"][shot_name]
            R, t = cv.opensfm_pose(shot["rotation"], shot["translation"])
            extra: dict[str, Any] = {}
            if ref:
                extra["opensfm_reference_lla"] = [ref.get("latitude"), ref.get("longitude"),
                                                  ref.get("altitude", 0.0)]
            if "gps_position" in shot:
                extra["gps_local"] = [float(v) for v in shot["gps_position"]]
            index[shot_name] = len(entries)
            entries.append(ImageEntry(id=Path(shot_name).name, sensor=shot["camera"],
                                      path=image_path_for(shot_name, images), R=R, t=t,
                                      extra=extra))
        pid = list(rec.get("points", {}).keys())
        pts = np.array([rec["points"][k]["coordinates"] for k in pid], dtype=np.float64)
        cols = np.array([rec["points"][k].get("color", [128, 128, 128]) for k in pid])
    except (KeyError, TypeError, ValueError) as e:
        raise FormatError(f"malformed reconstruction ({e})", path=p,
                          fix="give reconstruction.json from OpenSfM or ODM") from None
    cams = CameraSet(sensors=sensors, images=entries)
    model = PoseModel(cameras=cams, points=pts.reshape(-1, 3),
                      colors=np.clip(cols, 0, 255).astype(np.uint8).reshape(-1, 3))
    tpath = Path(tracks) if tracks is not None else p.parent / "tracks.csv"
    if tracks is not None or tpath.exists():
        pindex = {k: i for i, k in enumerate(pid)}
        obs, uv = [], []
        for image, track, x, y in read_tracks(tpath):
            k, i = pindex.get(track), index.get(image)
            if k is None or i is None:
                continue
            s = sensors[entries[i].sensor]
            obs.append((k, i))
            uv.append(cv.opensfm_to_pixel(np.array([[x, y]]), s.width, s.height)[0])
        model.observations = np.array(obs, dtype=np.int64).reshape(-1, 2)
        model.uv = np.array(uv, dtype=np.float64).reshape(-1, 2)
    return model
