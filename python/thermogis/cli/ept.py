"""``thermogis export-ept``: an EPT copy of a cloud for QGIS builds without PDAL."""

from __future__ import annotations

from pathlib import Path

import click

from ..ept import DEFAULT_MAX_POINTS, write_ept
from .progressbar import progress_bar


@click.command("export-ept")
@click.argument("cloud", type=click.Path(path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(path_type=Path),
              help="EPT folder to write (new or empty; will hold ept.json).")
@click.option("--max-points", default=DEFAULT_MAX_POINTS, show_default=True, type=int,
              help="Largest number of points per octree node (tile).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def export_ept(cloud: Path, out: Path, max_points: int, quiet: bool) -> None:
    """Write an Entwine Point Tile (EPT) copy of CLOUD (LAS/LAZ), every dimension kept.

    QGIS opens OUT/ept.json in every build, also those without PDAL (Debian 12's QGIS 3.22).
    """
    with progress_bar("export-ept", quiet=quiet) as progress:
        summary = write_ept(cloud, out, max_points=max_points, progress=progress)
    click.echo(f"{summary.path}: {summary.points} points in {summary.nodes} tiles "
               f"(largest {summary.max_node_points}), {len(summary.dimensions)} dimensions")


commands = [export_ept]
