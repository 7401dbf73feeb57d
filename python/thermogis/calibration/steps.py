"""The calibration steps as one call each: compute, then write the result file, the report and,
when asked, the sensors/rig into a cameras.json. The CLI and the QGIS plugin both call these.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import check_file, check_folder, output_run
from ..errors import FormatError, InputError
from ..progress import ProgressCallback
from .boards import Board
from .intrinsics import IntrinsicsResult
from .report import REPORT_FILES
from .rig import RigResult

PathLike = str | os.PathLike[str]


@dataclass
class StepOutput:
    """What a step wrote: the result file, its report folder, and the warnings to show."""

    out: Path
    report: Path | None
    warnings: list[str] = field(default_factory=list)


def _update_cameras(path: PathLike, sensors: dict, rig: list) -> None:  # noqa: ANN001
    from ..cameras import read_cameras, write_cameras
    from .posing import update_cameras

    write_cameras(path, update_cameras(read_cameras(path), sensors=sensors, rig=rig))


def calibrate_camera(images: PathLike, board: Board, out: PathLike, *, name: str | None = None,
                     thermal: bool | None = None, min_views: int = 5, fix_k3: bool = False,
                     size: tuple[int, int] | None = None, report_dir: PathLike | None = None,
                     cameras: PathLike | None = None, progress: ProgressCallback | None = None
                     ) -> tuple[IntrinsicsResult, StepOutput]:
    """Calibrate one camera from a folder of board images; write ``out`` (a sensor.json).

    The sensor is named ``name`` (default ``thermal`` or ``rgb``); the report goes to
    ``report_dir`` (default ``<out>.report``); ``cameras`` is a cameras.json updated in place.
    """
    from .intrinsics import calibrate_folder
    from .posing import sensor_doc, write_json
    from .report import write_intrinsics_report

    out = Path(out)
    name = name or ("thermal" if thermal else "rgb")
    with output_run():
        report_dir = _declare(out, report_dir, cameras, [images])
        res = calibrate_folder(images, board, thermal=thermal, min_views=min_views,
                               fix_k3=fix_k3, size=size, progress=progress)
        write_json(out, sensor_doc(name, res.sensor))
        rep = write_intrinsics_report(report_dir, res, thermal=bool(thermal))
        if cameras is not None:
            _update_cameras(cameras, {name: res.sensor}, [])
    return res, StepOutput(out, Path(rep), list(res.warnings))


def _declare(out: Path, report_dir: PathLike | None, cameras: PathLike | None,
             inputs: list[PathLike]) -> Path:
    """Check a calibration's outputs before it starts; returns the report folder."""
    rep = Path(report_dir) if report_dir is not None else out.with_suffix(".report")
    inputs = [Path(p) for p in inputs] + ([Path(cameras)] if cameras is not None else [])
    check_file(out, inputs, suffixes=(".json",))
    check_folder(rep, inputs, names=REPORT_FILES)
    if cameras is not None:
        check_file(cameras, suffixes=(".json",), update=True)
    return rep


def calibrate_dual_camera(rgb: PathLike, thermal: PathLike, board: Board, out: PathLike, *,
                          rgb_sensor: PathLike | None = None,
                          thermal_sensor: PathLike | None = None, rgb_name: str = "rgb",
                          thermal_name: str = "thermal", min_pairs: int = 3,
                          report_dir: PathLike | None = None, cameras: PathLike | None = None,
                          progress: ProgressCallback | None = None
                          ) -> tuple[RigResult, StepOutput]:
    """Calibrate the thermal ⇐ RGB rig from paired board images; write ``out`` (a rig.json).

    ``rgb_sensor`` / ``thermal_sensor`` are sensor.json files (calibrated from the folders when
    not given); the report goes to ``report_dir`` (default ``<out>.report``).
    """
    from .posing import read_sensor_file, write_json
    from .report import write_rig_report
    from .rig import calibrate_rig

    out = Path(out)
    with output_run():
        report_dir = _declare(out, report_dir, cameras,
                              [p for p in (rgb, thermal, rgb_sensor, thermal_sensor) if p])
        rs = read_sensor_file(rgb_sensor)[1] if rgb_sensor else None
        ts = read_sensor_file(thermal_sensor)[1] if thermal_sensor else None
        res = calibrate_rig(rgb, thermal, board, rgb_sensor=rs, thermal_sensor=ts,
                            rgb_name=rgb_name, thermal_name=thermal_name, min_pairs=min_pairs,
                            progress=progress)
        write_json(out, res.to_cameras_doc())
        rep = write_rig_report(report_dir, res)
        if cameras is not None:
            _update_cameras(cameras, {rgb_name: res.rgb, thermal_name: res.thermal}, [res.rig])
    return res, StepOutput(out, Path(rep), list(res.warnings))


def register_images(rig_path: PathLike, rgb: PathLike, thermal: PathLike, out: PathLike, *,
                    method: str = "rig", distance: float | None = None, overlay: bool = True,
                    progress: ProgressCallback | None = None) -> tuple[list[Path], list[str]]:
    """Warp thermal images (file or folder) onto their RGB partners with a rig.json.

    ``method`` is ``rig`` (through the rig pose, exact at ``distance`` metres, default far
    field) or ``homography`` (the rig.json's board-distance homography). Returns the files
    written and the warnings.
    """
    from .boards import list_images
    from .posing import read_rig_file, the_rig
    from .register import register_pairs

    rgb, thermal = Path(rgb), Path(thermal)
    rgb_files = [rgb] if rgb.is_file() else list_images(rgb)
    names = [f"{p.stem}.{kind}" for p in rgb_files for kind in ("rgbt.tif", "overlay.png")]
    check_folder(out, [rgb, thermal, rig_path], names=names)
    cams, reg = read_rig_file(rig_path)
    rig = the_rig(cams, rig_path)
    H = None
    if method == "homography":
        if "homography" not in reg:
            raise FormatError("has no homography", path=rig_path, fix="use --method rig")
        H = np.asarray(reg["homography"], dtype=np.float64)
    written, warnings = register_pairs(
        [rgb] if rgb.is_file() else rgb, [thermal] if thermal.is_file() else thermal, out,
        cams.sensors[rig.from_sensor], cams.sensors[rig.sensor],
        rig=rig if H is None else None, distance=distance, homography=H,
        write_overlay=overlay, progress=progress)
    if not written:  # every pair skipped: say why instead of a silent success
        raise InputError(f"no image pair could be registered ({'; '.join(warnings[:2]) or 'none'}"
                         f"{' …' if len(warnings) > 2 else ''})", path=thermal,
                         fix="give RGB/thermal pairs named alike and of the rig's sensor sizes")
    return written, warnings
