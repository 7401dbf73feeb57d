"""``thermogis view``: the cloud in a 3-D window, or off-screen into a PNG (``--screenshot``)."""

from __future__ import annotations

from pathlib import Path

import click

from ..view.layers import COLOURS


def _size(text: str) -> tuple[int, int]:
    from ..errors import InputError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        w = h = 0
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"{text!r} is not WIDTHxHEIGHT in pixels (16 … 8192)", path="--size",
                         fix="give e.g. 1280x960")
    return w, h


@click.command("view")
@click.argument("cloud", type=click.Path(path_type=Path))
@click.option("--color", "colour", type=click.Choice(COLOURS), default=None,
              help="Colour the points by thermal_mean (°C), thermal_sd (K), classification "
                   "(the class colours) or rgb; default: thermal_mean for a fused cloud, else "
                   "rgb, else classification.")
@click.option("--range", "colour_range", default=None, metavar="LOW,HIGH",
              help="Colour range: percentiles (P2,P98, the default) or values in the unit "
                   "(5,25).")
@click.option("--cameras", type=click.Path(path_type=Path), default=None,
              help="cameras.json: draw each image's camera as a frustum.")
@click.option("--screenshot", type=click.Path(path_type=Path), default=None,
              help="Render off-screen into this PNG instead of opening a window (no display "
                   "needed); colours exactly as the colour bar (no eye-dome lighting).")
@click.option("--size", "size_text", default="1280x960", show_default=True,
              metavar="WIDTHxHEIGHT", help="Window or picture size in pixels.")
@click.option("--point-size", type=click.FloatRange(min=1.0, max=64.0), default=None,
              help="Point size in pixels; default: from the point spacing, so that surfaces "
                   "look closed.")
def view_command(cloud: Path, colour: str | None, colour_range: str | None,
                 cameras: Path | None, screenshot: Path | None, size_text: str,
                 point_size: float | None) -> None:
    """Show CLOUD (LAS/LAZ, PLY or an EPT folder) in 3-D: oblique, with a colour bar, scale bar,
    grid-north arrow and CRS; click a point to see its attributes (eye-dome lighting in the
    window). Needs pyvista (the `view` extra)."""
    from ..atomic import check_file
    from ..cameras import read_cameras
    from ..errors import DependencyError
    from ..view import render
    from ..view.layers import build_scene, parse_range, read_view_cloud

    size = _size(size_text)
    bounds = parse_range(colour_range)
    inputs = [cloud] + ([cameras] if cameras is not None else [])
    if screenshot is not None:
        check_file(screenshot, inputs, suffixes=(".png",))
    elif not render.has_display():
        raise DependencyError("no display to open a window on", path="view",
                              fix="give --screenshot out.png, or run it on a desktop")
    vc = read_view_cloud(cloud)
    cams = read_cameras(cameras) if cameras is not None else None
    scene = build_scene(vc, colour, bounds, cams)
    render.pyvista()
    if screenshot is not None:
        info = render.screenshot(scene, screenshot, size=size, point_size=point_size)
        click.echo(f"{screenshot}: {size[0]}×{size[1]} px, {len(vc)} points coloured by "
                   f"{scene.colour}, point size {info['point_size_px']:g} px, rendered in "
                   f"{info['render_s']:.1f} s")
        return
    render.show(scene, size=size, point_size=point_size, on_pick=click.echo)


commands = [view_command]
