"""One entry point for every suite's importer: :func:`import_poses` (used by the CLI and QGIS)."""

from __future__ import annotations

import os

from ..errors import InputError
from .model import PoseModel

FORMATS = ("colmap", "contextcapture", "metashape", "bundler", "opensfm")

PathLike = str | os.PathLike[str]


def import_poses(path: PathLike, format: str, images: PathLike | None = None,  # noqa: A002
                 list_file: PathLike | None = None, tracks: PathLike | None = None,
                 crs: str | None = None) -> PoseModel:
    """Read a suite's poses (``format`` one of :data:`FORMATS`) in our conventions.

    ``list_file`` is Bundler's image list (default ``list.txt`` beside ``bundle.out``),
    ``tracks`` OpenSfM's tracks.csv, ``crs`` the projected CRS for georeferenced Metashape
    chunks (default: the chunk's if projected, else UTM; also taken as the chunk's CRS for a
    file that names none); each is ignored by the other formats. Warnings for the user are in
    the returned model's ``warnings``.
    """
    from . import bundler, colmap, contextcapture, metashape, opensfm

    if format == "colmap":
        return colmap.import_colmap(path, images)
    if format == "contextcapture":
        return contextcapture.import_contextcapture(path, images)
    if format == "metashape":
        return metashape.import_metashape(path, images, crs=crs)
    if format == "bundler":
        return bundler.import_bundler(path, list_file, images)
    if format == "opensfm":
        return opensfm.import_opensfm(path, images, tracks=tracks)
    raise InputError(f"unknown pose format {format!r}", path=path,
                     fix=f"use one of {', '.join(FORMATS)}")
