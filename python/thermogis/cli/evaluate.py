"""``thermogis evaluate`` (a fused cloud's quality) and ``thermogis study`` (flight plans)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from .progressbar import progress_bar

if TYPE_CHECKING:
    from ..study.experiments import Experiment


@click.command("evaluate")
@click.argument("fused", type=click.Path(path_type=Path))
@click.option("--groups", "groups_field", default=None,
              help="Per-point field with a building id (< 0: not a building) for per-building "
                   "subgroups; default: from the truth, else classes only.")
@click.option("--truth", default=None,
              help="Simulated survey folder, its truth/points.npz, or a true-temperature field "
                   "of the cloud: adds bias, MAE, RMSE, error percentiles and coverage.")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Folder for report.md, report.json, groups.csv and the figures (new, or "
                   "one holding none of them).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def evaluate_command(fused: Path, groups_field: str | None, truth: str | None, out_dir: Path,
                     quiet: bool) -> None:
    """Hou 2021's fusion-quality metrics (SD histogram, SAV, EMD) per subgroup of FUSED.laz."""
    from ..evaluate import evaluate

    with progress_bar("evaluating", quiet=quiet) as cb:
        doc = evaluate(fused, out_dir, groups_field=groups_field, truth=truth, progress=cb)
    g = doc["groups"]["all buildings with surroundings"]
    click.echo(f"{g['points']} points, {g['multi']} seen at least twice, SAV {g['sav']:.3f} K, "
               f"EMD {g['emd']:.3f} K")
    click.echo(f"report: {out_dir / 'report.md'}")


def _thresholds(text: str) -> tuple[float | None, ...]:
    from ..errors import InputError
    from ..study.experiments import parse_thresholds

    try:
        return parse_thresholds(text)
    except InputError as e:
        raise click.BadParameter(e.what) from None


@click.command("study")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path),
              help="New or empty folder for the surveys, report.md, report.json and the "
                   "figures.")
@click.option("--quick", is_flag=True, help="Smaller surveys (the tests' setting).")
@click.option("--seed", type=int, default=0, show_default=True, help="Layout and noise seed.")
@click.option("--experiment", "experiments", multiple=True,
              help="STYLE:ANGLE:PATTERN:ALTITUDE[:FRONT:SIDE] (repeatable), e.g. "
                   "campus:45:grid:60:0.8:0.7; default: Hou 2021's five experiments.")
@click.option("--thresholds", default="0.1,0.2,0.3,0.4,0.5,none", show_default=True,
              help="Distance thresholds (m) to sweep, comma-separated; 'none' = no threshold.")
@click.option("--no-drift", is_flag=True, help="Switch the simulated sensor drift off.")
@click.option("--preset", type=click.Choice(["default", "ideal", "realistic"]),
              default="default", show_default=True,
              help="Error model of the simulated surveys: default, ideal (no errors) or "
                   "realistic (every error source of a real survey at published figures).")
@click.option("--offset-draws", type=click.IntRange(min=1), default=None,
              help="Also give all buildings' SAV, EMD and RMSE as the mean over this many draws "
                   "of the sensor's per-frame offsets, and Hou 2021's orderings on them "
                   "(1 = the single run only; with --budget, the plain figures of the rows "
                   "with offsets)  [default: 64 with --preset realistic or --budget, else 1]")
@click.option("--budget", is_flag=True,
              help="Instead of the study: the error budget (each source of the realistic "
                   "preset alone, none and all; budget.csv and report.md).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def study_command(out_dir: Path, quick: bool, seed: int, experiments: tuple[str, ...],
                  thresholds: str, no_drift: bool, preset: str, offset_draws: int | None,
                  budget: bool, quiet: bool) -> None:
    """Compare flight configurations on simulated districts (Hou 2021's study, with the truth)."""
    from ..study import SEED_EXPERIMENTS, parse_experiment, run_study
    from ..study.draws import default_offset_draws

    exps = tuple(parse_experiment(e) for e in experiments) or SEED_EXPERIMENTS
    if budget:
        if preset != "default" or no_drift:
            from ..errors import InputError

            raise InputError("--budget runs its own presets (ideal, each source, realistic)",
                             fix="leave out --preset and --no-drift with --budget")
        _budget(out_dir, exps, seed, quick, _thresholds(thresholds), quiet,
                offset_draws or default_offset_draws("realistic"))
        return
    with progress_bar("study", quiet=quiet) as cb:
        doc = run_study(out_dir, exps, seed=seed, quick=quick, thresholds=_thresholds(thresholds),
                        drift=not no_drift, preset=preset, progress=cb,
                        offset_draws=offset_draws or default_offset_draws(preset))
    for style, d in doc["recommendation"]["districts"].items():
        click.echo(f"{style}: lowest error {d['lowest_error']}; lowest error per flight minute "
                   f"{d['lowest_error_per_minute']}")
    click.echo(f"report: {out_dir / 'report.md'}")


def _budget(out_dir: Path, exps: tuple[Experiment, ...], seed: int, quick: bool,
            thresholds: tuple[float | None, ...], quiet: bool, offset_draws: int) -> None:
    """The error budget of ``exps`` (``study --budget``)."""
    from ..study.budget import run_budget

    with progress_bar("budget", quiet=quiet) as cb:
        run_budget(out_dir, exps, seed=seed, quick=quick, thresholds=thresholds, progress=cb,
                   offset_draws=offset_draws)
    click.echo(f"budget: {out_dir / 'budget.csv'}; report: {out_dir / 'report.md'}")


commands = [evaluate_command, study_command]
