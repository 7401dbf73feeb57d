"""``thermogis info``: what a point cloud holds (points, CRS, bounds, dimensions, thermal)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click
import numpy as np


def cloud_info(path: Path) -> dict[str, Any]:
    """The facts ``thermogis info`` prints, as a dict."""
    from ..cloud import NO_DATA, read_cloud

    cloud = read_cloud(path)
    lo, hi = cloud.bounds
    info: dict[str, Any] = {
        "file": str(path), "points": len(cloud),
        "crs": None if cloud.crs is None else cloud.crs.to_string(),
        "crs_name": None if cloud.crs is None else cloud.crs.name,
        "bounds": {"min": lo.tolist(), "max": hi.tolist()},
    }
    if cloud.las is not None:
        h = cloud.las.header
        info["las"] = {"version": str(h.version), "point_format": h.point_format.id,
                       "scales": h.scales.tolist(), "offsets": h.offsets.tolist()}
        info["dimensions"] = list(cloud.las.point_format.dimension_names)
        names = set(info["dimensions"])
        get = cloud.las.__getitem__
    else:
        info["dimensions"] = ["X", "Y", "Z"] + (["red", "green", "blue"] if cloud.rgb is not None
                                                 else []) + list(cloud.dims)
        names = set(cloud.dims)
        get = cloud.dims.__getitem__
    if "thermal_mean" in names:
        mean = np.asarray(get("thermal_mean"), dtype=np.float64)
        ok = mean != NO_DATA
        thermal: dict[str, Any] = {"observed": int(ok.sum()),
                                   "coverage": float(ok.mean()) if len(ok) else 0.0}
        if ok.any():
            thermal.update(mean_min=float(mean[ok].min()), mean_max=float(mean[ok].max()),
                           mean_mean=float(mean[ok].mean()))
            if "thermal_sd" in names and "thermal_count" in names:
                sd = np.asarray(get("thermal_sd"), dtype=np.float64)
                cnt = np.asarray(get("thermal_count"))
                two = ok & (cnt >= 2)
                thermal["sav"] = float(sd[two].mean()) if two.any() else None
                thermal["count_mean"] = float(cnt[ok].mean())
        info["thermal"] = thermal
    return info


@click.command("info")
@click.argument("path", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def info_command(path: Path, as_json: bool) -> None:
    """Show points, CRS, bounds, dimensions and thermal statistics of a cloud."""
    info = cloud_info(path)
    if as_json:
        click.echo(json.dumps(info, indent=1))
        return
    click.echo(f"file        {info['file']}")
    click.echo(f"points      {info['points']}")
    click.echo(f"crs         {info['crs'] or 'none'}" + (f" ({info['crs_name']})"
                                                          if info["crs_name"] else ""))
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    click.echo("bounds      " + "  ".join(f"{a:.3f}…{b:.3f}" for a, b in zip(lo, hi, strict=True)))
    if "las" in info:
        la = info["las"]
        click.echo(f"las         {la['version']}, point format {la['point_format']}")
    click.echo(f"dimensions  {', '.join(info['dimensions'])}")
    if "thermal" in info:
        t = info["thermal"]
        line = f"thermal     {t['observed']} observed ({100 * t['coverage']:.1f} %)"
        if "mean_min" in t:
            line += f", {t['mean_min']:.2f}…{t['mean_max']:.2f} °C, mean {t['mean_mean']:.2f} °C"
        if t.get("sav") is not None:
            line += f", SAV {t['sav']:.4f} K"
        click.echo(line)


commands = [info_command]
