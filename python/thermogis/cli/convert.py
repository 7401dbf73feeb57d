"""``thermogis convert``: LAS / LAZ / PLY / EPT conversion, CRS, crop, thinning, LAS 1.4."""

from __future__ import annotations

from pathlib import Path

import click

from .progressbar import progress_bar


def parse_box(value: str | None) -> tuple[float, float, float, float] | None:
    """``--crop xmin,ymin,xmax,ymax``: four numbers, the smaller ones first."""
    if value is None:
        return None
    try:
        box = tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"{value!r} is not four numbers xmin,ymin,xmax,ymax",
                                 param_hint="--crop") from None
    if len(box) != 4:
        raise click.BadParameter(f"{value!r} is not four numbers xmin,ymin,xmax,ymax",
                                 param_hint="--crop")
    if not (box[0] < box[2] and box[1] < box[3]):
        raise click.BadParameter(f"{value} is inverted or empty (needs xmin < xmax and "
                                 "ymin < ymax)", param_hint="--crop")
    return box  # type: ignore[return-value]


@click.command("convert")
@click.argument("in_path", metavar="IN", type=click.Path(path_type=Path))
@click.argument("out_path", metavar="OUT", type=click.Path(path_type=Path))
@click.option("--crs", default=None, metavar="CRS",
              help="The CRS IN's coordinates are in (e.g. EPSG:2992): assigned to a cloud "
                   "without one, or replacing a wrong one (coordinates unchanged).")
@click.option("--reproject", default=None, metavar="CRS",
              help="Transform the coordinates to this CRS with pyproj; a compound CRS (e.g. "
                   "EPSG:32610+5703) converts heights too. Refused when PROJ lacks the grid.")
@click.option("--crop", default=None, metavar="XMIN,YMIN,XMAX,YMAX",
              help="Keep the points inside this box of the output CRS, in metres (divided by "
                   "the metres per foot in a feet CRS; degrees in a geographic CRS).")
@click.option("--crop-polygon", type=click.Path(path_type=Path), default=None,
              help="Keep the points inside the polygons of this GeoPackage/Shapefile layer "
                   "(reprojected into the output CRS).")
@click.option("--thin", type=float, default=None, metavar="SPACING",
              help="Keep the first point of every cube of SPACING metres (converted to the "
                   "CRS's unit); exact across chunks.")
@click.option("--las-version", type=click.Choice(["1.4"]), default=None,
              help="Upgrade LAS 1.0–1.3 / formats 0–5 to LAS 1.4 formats 6–10, every "
                   "dimension, VLR and EVLR kept.")
@click.option("--chunk-size", type=click.IntRange(min=1), default=1_000_000,
              show_default=True, help="Points read and written at a time (memory).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def convert_command(in_path: Path, out_path: Path, crs: str | None, reproject: str | None,
                    crop: str | None, crop_polygon: Path | None, thin: float | None,
                    las_version: str | None, chunk_size: int, quiet: bool) -> None:
    """Convert a point cloud between LAS, LAZ, PLY and EPT (OUT's name decides: .las, .laz,
    .ply, or an EPT folder: a name without extension, NAME.ept or .../ept.json), streamed in
    chunks.

    COPC (.copc.laz) is read but not written. PLY input and EPT output hold the cloud in
    memory; the others stream.
    """
    from ..conversion import convert_cloud

    if crop is not None and crop_polygon is not None:
        raise click.BadParameter("give --crop or --crop-polygon, not both",
                                 param_hint="--crop")
    box = parse_box(crop)
    if thin is not None and not thin > 0:
        raise click.BadParameter(f"{thin} is not a positive number of metres",
                                 param_hint="--thin")
    with progress_bar("converting", quiet=quiet) as cb:
        s = convert_cloud(in_path, out_path, crs=crs, reproject=reproject, crop=box,
                          crop_polygon=crop_polygon, thin=thin, las_version=las_version,
                          chunk_size=chunk_size, progress=cb)
    for note in s.notes:
        click.echo(f"warning: {in_path}: {note}", err=True)
    click.echo(f"{s.path}: {s.points_out} of {s.points_in} points in {s.chunks} chunks, "
               f"CRS {s.crs or 'none'}")


commands = [convert_command]
