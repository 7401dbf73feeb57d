"""The two faces cannot drift apart: every CLI sub-command has its Processing algorithm and
every option its parameter, and the reverse (issue 13 item 11).

``PARITY`` is the declared mapping, sub-command → (algorithm, {option: parameter}); options are
named by their first flag as click declares it, arguments by their upper-case name. What one
side has and the other cannot have is listed, with the reason, in ``CLI_ONLY`` and
``PLUGIN_ONLY``; a whole sub-command without an algorithm, in ``CLI_ONLY_COMMANDS``. A new
option, argument, parameter or sub-command on either side fails
``test_every_cli_option_has_its_parameter`` or ``test_every_parameter_has_its_cli_option``
until it is mapped here.
"""

from __future__ import annotations

import click
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from qgis.core import QgsApplication  # noqa: E402

from conftest import run_alg  # noqa: E402
from thermogis.cli import main  # noqa: E402

BOARD = {"--pattern": "PATTERN", "--cols": "COLS", "--rows": "ROWS", "--square": "SQUARE"}
WRITES = {"--overwrite": "OVERWRITE"}
#: demo and simulate share their survey options; the algorithm simulates (Fuse fuses).
SURVEY = {"--style": "STYLE", "--seed": "SEED", "--quick": "QUICK", "--preset": "PRESET",
          "--pattern": "PATTERN", "--altitude": "ALTITUDE", "--camera-angle": "CAMERA_ANGLE",
          **WRITES}

PARITY: dict[str, tuple[str, dict[str, str]]] = {
    "demo": ("demosurvey", {"--out": "OUTPUT", **SURVEY}),
    "simulate": ("demosurvey", {"--out": "OUTPUT", **SURVEY}),
    "thermal info": ("thermalinfo", {"FILES": "INPUTS", "--json": "OUTPUT"}),
    "thermal convert": ("convertthermal", {
        "INPUTS": "INPUTS", "--out": "OUTPUT", "--emissivity": "EMISSIVITY",
        "--distance": "DISTANCE", "--reflected-temperature": "REFLECTED_TEMPERATURE",
        "--air-temperature": "AIR_TEMPERATURE", "--humidity": "HUMIDITY", "--params": "PARAMS",
        "--model": "MODEL", "--tiff-scale": "TIFF_SCALE", "--tiff-offset": "TIFF_OFFSET",
        **WRITES}),
    "calibrate": ("calibrate", {
        "--images": "IMAGES", **BOARD, "--out": "OUTPUT", "--name": "SENSOR_NAME",
        "--thermal": "KIND", "--min-views": "MIN_VIEWS", "--fix-k3": "FIX_K3", "--size": "SIZE",
        "--report": "REPORT_DIR", "--cameras": "CAMERAS", **WRITES}),
    "calibrate-rig": ("calibraterig", {
        "--rgb": "RGB", "--thermal": "THERMAL", **BOARD, "--rgb-sensor": "RGB_SENSOR",
        "--thermal-sensor": "THERMAL_SENSOR", "--rgb-name": "RGB_NAME",
        "--thermal-name": "THERMAL_NAME", "--min-pairs": "MIN_PAIRS", "--out": "OUTPUT",
        "--report": "REPORT_DIR", "--cameras": "CAMERAS", "--from-survey": "FROM_SURVEY",
        "--poses": "POSES", "--cloud": "CLOUD", "--thermal-fov": "THERMAL_FOV",
        "--search-deg": "SEARCH_DEG", "--search-focal": "SEARCH_FOCAL",
        "--max-pairs": "MAX_PAIRS", "--translation": "TRANSLATION", **WRITES}),
    "synth generate": ("synthgenerate", {"--model": "MODEL", "--images": "IMAGES",
                                         "--out": "OUTPUT", **WRITES}),
    "register-images": ("registerimages", {
        "--rig": "RIG", "--rgb": "RGB", "--thermal": "THERMAL", "--out": "OUTPUT",
        "--method": "METHOD", "--distance": "DISTANCE", "--no-overlay": "OVERLAY", **WRITES}),
    "sfm": ("sfm", {
        "--images": "IMAGES", "--out": "OUTPUT", "--matcher": "MATCHER",
        "--camera-model": "CAMERA_MODEL", "--max-image-size": "MAX_IMAGE_SIZE",
        "--max-features": "MAX_FEATURES", "--crs": "CRS", "--no-georef": "GEOREF", **WRITES}),
    "poses import": ("importposes", {
        "PATH": "INPUT", "--format": "FORMAT", "--images": "IMAGES", "--list": "LIST",
        "--tracks": "TRACKS", "--crs": "CRS", "--out": "OUTPUT", "--points": "POINTS",
        **WRITES}),
    "georef": ("georef", {
        "--cameras": "CAMERAS", "--gps-from": "GPS_FROM", "--gcp": "GCP", "--crs": "CRS",
        "--threshold": "THRESHOLD", "--out": "OUTPUT", "--cloud": "CLOUD",
        "--cloud-out": "CLOUD_OUT", "--residuals": "RESIDUALS", "--scale-from": "SCALE_FROM",
        "--length": "LENGTHS", "--scale": "SCALE_FACTOR", "--level": "LEVEL",
        "--level-from": "LEVEL_FROM", "--vertical": "VERTICALS", **WRITES}),
    "dense": ("dense", {
        "--sfm": "SFM", "--out": "OUTPUT", "--resolution": "RESOLUTION",
        "--max-image-size": "MAX_IMAGE_SIZE", "--neighbours": "NEIGHBOURS",
        "--min-views": "MIN_VIEWS", "--points": "POINTS", "--sensor": "SENSOR", **WRITES}),
    # one algorithm for the thermal-poses step: the rig entry of cameras.json, or a rig.json
    "poses thermal": ("thermalposes", {
        "--cameras": "CAMERAS", "--rig": "RIG", "--sensor": "SENSOR", "--pairs": "PAIRS",
        "--thermal-images": "THERMAL_IMAGES", "--out": "OUTPUT", **WRITES}),
    # the deprecated former name of `poses thermal`
    "rig-poses": ("thermalposes", {
        "--cameras": "CAMERAS", "--rig": "RIG", "--sensor": "SENSOR", "--pairs": "PAIRS",
        "--thermal": "THERMAL_IMAGES", "--out": "OUTPUT", **WRITES}),
    "poses check": ("checkposes", {
        "PATH": "INPUT", "--format": "FORMAT", "--cloud": "CLOUD", "--images": "IMAGES",
        "--list": "LIST", "--tracks": "TRACKS", "--csv": "TABLE", **WRITES}),
    "poses export": ("exportposes", {
        "CAMERAS": "CAMERAS", "--format": "FORMAT", "--out": "OUTPUT", **WRITES}),
    "fuse": ("fuse", {
        "--cloud": "CLOUD", "--cameras": "CAMERAS", "--out": "OUTPUT", "--method": "METHOD",
        "--max-distance": "MAX_DISTANCE", "--mesh": "MESH", "--max-incidence": "MAX_INCIDENCE",
        "--max-range": "MAX_RANGE", "--splat-scale": "SPLAT_SCALE", "--correct": "CORRECTIONS",
        "--reflected-temperature": "REFLECTED_TEMPERATURE",
        "--refractive-index": "REFRACTIVE_INDEX", "--tile-size": "TILE_SIZE",
        "--memory-limit": "MEMORY_LIMIT", "--state": "STATE", "--scheduler": "SCHEDULER",
        **WRITES}),
    "evaluate": ("evaluate", {"FUSED": "INPUT", "--groups": "GROUPS", "--truth": "TRUTH",
                              "--out": "OUTPUT", **WRITES}),
    "study": ("study", {
        "--out": "OUTPUT", "--quick": "QUICK", "--seed": "SEED", "--experiment": "EXPERIMENTS",
        "--thresholds": "THRESHOLDS", "--no-drift": "DRIFT", "--preset": "PRESET",
        "--offset-draws": "OFFSET_DRAWS", "--budget": "BUDGET", **WRITES}),
    "export-ept": ("exportept", {"CLOUD": "INPUT", "--out": "OUTPUT",
                                 "--max-points": "MAX_POINTS", **WRITES}),
    "info": ("cloudinfo", {"PATH": "INPUT", "--quick": "QUICK"}),
    "classify": ("classify", {
        "CLOUD_PATH": "INPUT", "--out": "OUTPUT", "--method": "METHOD", "--asprs": "ASPRS",
        "--model": "MODEL", "--cameras": "CAMERAS", "--visibility": "VISIBILITY",
        "--max-distance": "MAX_DISTANCE",
        "--ground-threshold": "GROUND_THRESHOLD", "--max-window": "MAX_WINDOW",
        "--link-distance": "LINK_DISTANCE", "--min-building-height": "MIN_BUILDING_HEIGHT",
        "--min-building-area": "MIN_BUILDING_AREA", "--protrusion-height": "PROTRUSION_HEIGHT",
        "--max-equipment-area": "MAX_EQUIPMENT_AREA", "--roof-max-slope": "ROOF_MAX_SLOPE",
        "--min-glazing-area": "MIN_GLAZING_AREA", "--footprints": "FOOTPRINTS",
        "--tile-size": "TILE_SIZE", "--memory-limit": "MEMORY_LIMIT", "--state": "STATE",
        **WRITES}),
    "export energyplus": ("exportenergyplus", {
        "AUDIT_DIR": "INPUT", "--out": "OUTPUT", "--weather": "WEATHER",
        "--simulate": "SIMULATE", **WRITES}),
    "audit": ("audit", {
        "CLOUD_PATH": "INPUT", "--out": "OUTPUT", "--footprints": "FOOTPRINTS",
        "--indoor-temperature": "INDOOR_TEMPERATURE",
        "--outdoor-temperature": "OUTDOOR_TEMPERATURE", "--wind": "WIND",
        "--sky-temperature": "SKY_TEMPERATURE", "--emissivity": "EMISSIVITY",
        "--anomaly-k": "ANOMALY_K", "--anomaly-min-area": "ANOMALY_MIN_AREA",
        "--edge-margin": "EDGE_MARGIN", "--method": "METHOD", "--tile-size": "TILE_SIZE",
        "--memory-limit": "MEMORY_LIMIT", "--state": "STATE", **WRITES}),
    "convert": ("convertcloud", {
        "IN_PATH": "INPUT", "OUT_PATH": "OUTPUT", "--crs": "CRS", "--reproject": "REPROJECT",
        "--crop": "CROP", "--crop-polygon": "CROP_POLYGON", "--thin": "THIN",
        "--las-version": "LAS_VERSION", "--chunk-size": "CHUNK_SIZE", **WRITES}),
    "export cityjson": ("exportcityjson", {"AUDIT_DIR": "INPUT", "--out": "OUTPUT", **WRITES}),
}

# Sub-commands without an algorithm: the reason, and their options (kept in step with the
# CLI by test_cli_only_commands_list_their_options, so an algorithm to come knows them all).
CLI_ONLY_COMMANDS: dict[str, tuple[str, set[str]]] = {
    "view": ("a desktop viewer of its own (pyvista window, or --screenshot PNG); QGIS has its "
             "own 3-D map view for the point-cloud layers the algorithms add",
             {"CLOUD", "--color", "--range", "--cameras", "--screenshot", "--size",
              "--point-size", "--overwrite"}),
    "segment train": ("trains with torch (the train extra), which QGIS' Python does not have",
                      {"--surveys", "--held-out", "--arch", "--channels", "--thermal-norm",
                       "--out", "--steps", "--batch", "--size", "--seed", "--quiet",
                       "--overwrite"}),
    "segment evaluate": ("scores models on simulated surveys with class truth: a developer's "
                         "benchmark, no map layer to show",
                         {"--model", "--surveys", "--out", "--quiet", "--overwrite"}),
    "segment predict": ("per-image class maps; the plugin reaches the segmentation models "
                        "through classify --method model (points, issue 14 item 4)",
                        {"--model", "--images", "--thermal", "--rig", "--distance", "--out",
                         "--quiet", "--overwrite"}),
}

CLI_ONLY_COMMANDS.update({
    "synth train": ("trains with torch (the train extra), which QGIS' Python does not have",
                    {"--pairs", "--held-out", "--out", "--steps", "--batch", "--size", "--ngf",
                     "--ndf", "--lr", "--l1-weight", "--seed", "--quiet", "--overwrite"}),
    "synth evaluate": ("scores generators against captured thermal images (MSE, SSIM, the "
                       "cross-domain matrix): a developer's benchmark, no map layer to show",
                       {"--model", "--pairs", "--out", "--quiet", "--overwrite"}),
})

CLI_ONLY = {
    "--quiet": "the progress bar on the terminal; the dialog shows its own progress",
    "-q": "export-ept's --quiet",
    "--verbose": "sfm: COLMAP's log on the terminal; the algorithm keeps it in OUT/sfm.log",
    "--json": "info: JSON instead of text on the terminal; the algorithm returns its figures "
              "as outputs",
    "--workers": "fuse: a local Dask cluster spawns its worker processes with sys.executable, "
                 "which inside QGIS is the QGIS program; the algorithm takes a running "
                 "cluster's scheduler address (docs/distributed.md)",
}
CLI_ONLY_IN = {"--json": {"info"}, "--verbose": {"sfm"}, "--workers": {"fuse"}}  # elsewhere --json is mapped (thermal info: the JSON file)

PLUGIN_ONLY = {
    "LOAD": "add the result to the project (no project on the command line)",
    "POSITIONS": "a GeoPackage layer of the camera centres, for the map",
    "CRS": "fuse: override the cloud's CRS (the CLI reads it from the file)",
    "EPT": "fuse, classify, dense: the EPT copy QGIS without PDAL needs to show the result",
    "OVERWRITE": "thermal info: its JSON file replaces the terminal's --json output",
    "SOURCE": "georef: GPS, control points or none (scale and level), which the CLI reads "
              "off --gcp or the no-GPS options being given",
}
PLUGIN_ONLY_IN = {"LOAD": {"demosurvey", "fuse", "exportept", "classify", "convertcloud", "dense",
                           "exportenergyplus",
                           "audit"},
                  "POSITIONS": {"importposes", "sfm", "georef", "checkposes"},
                  "CRS": {"fuse"}, "EPT": {"fuse", "classify", "dense"}, "OVERWRITE": {"thermalinfo"},
                  "SOURCE": {"georef"}}


def cli_commands() -> dict[str, click.Command]:
    """Every leaf sub-command, by its space-joined path."""
    out: dict[str, click.Command] = {}

    def walk(cmd: click.Command, path: str) -> None:
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk(sub, f"{path} {name}".strip())
        else:
            out[path] = cmd

    walk(main, "")
    return out


def cli_options(cmd: click.Command) -> list[str]:
    """An option's first flag, an argument's upper-case name (help flags aside)."""
    return [p.opts[0] if isinstance(p, click.Option) else p.name.upper()
            for p in cmd.params if p.name != "help"]


def algorithms() -> dict[str, object]:
    provider = QgsApplication.processingRegistry().providerById("thermogis")
    return {a.name(): a for a in provider.algorithms()}


def test_every_sub_command_is_mapped_to_an_existing_algorithm():
    assert set(cli_commands()) == set(PARITY) | set(CLI_ONLY_COMMANDS)
    assert not set(PARITY) & set(CLI_ONLY_COMMANDS)
    assert {alg for alg, _ in PARITY.values()} == set(algorithms())


def test_every_cli_option_has_its_parameter():
    algs = algorithms()
    missing = []
    for path, cmd in cli_commands().items():
        if path in CLI_ONLY_COMMANDS:
            continue
        alg_name, mapping = PARITY[path]
        params = {p.name() for p in algs[alg_name].parameterDefinitions()}
        for option in cli_options(cmd):
            if option in CLI_ONLY and path in CLI_ONLY_IN.get(option, {path}):
                continue
            if mapping.get(option) not in params:
                missing.append(f"{path} {option} → {alg_name}:{mapping.get(option)}")
        stale = set(mapping) - set(cli_options(cmd))
        missing += [f"{path}: mapped {o}, which the CLI no longer has" for o in sorted(stale)]
    assert missing == []


def test_cli_only_commands_list_their_options():
    commands = cli_commands()
    for path, (_, options) in CLI_ONLY_COMMANDS.items():
        assert set(cli_options(commands[path])) == options, path


def test_every_parameter_has_its_cli_option():
    algs = algorithms()
    mapped: dict[str, set[str]] = {}
    for alg_name, mapping in PARITY.values():
        mapped.setdefault(alg_name, set()).update(mapping.values())
    extra = []
    for name, alg in algs.items():
        for p in alg.parameterDefinitions():
            if p.name() in mapped[name]:
                continue
            if p.name() in PLUGIN_ONLY and name in PLUGIN_ONLY_IN[p.name()]:
                continue
            extra.append(f"{name}:{p.name()}")
    assert extra == []


def test_the_matrix_fails_when_one_side_gains_an_option(monkeypatch):
    """The check itself: a new CLI option without a parameter is reported."""
    fuse = cli_commands()["fuse"]
    monkeypatch.setattr(fuse, "params", [*fuse.params, click.Option(["--batch-size"])])
    with pytest.raises(AssertionError, match="fuse --batch-size"):
        test_every_cli_option_has_its_parameter()


def test_demo_seed_and_quick_reach_the_survey_config(monkeypatch, tmp_path):
    import thermogis.simulate.survey as survey

    configs = []
    monkeypatch.setattr(survey, "simulate_survey",
                        lambda out, config, progress=None: configs.append(config))
    run_alg("thermogis:demosurvey", {"STYLE": 1, "SEED": 7, "QUICK": True, "LOAD": False,
                                     "OUTPUT": str(tmp_path / "q")})
    run_alg("thermogis:demosurvey", {"SEED": 3, "LOAD": False, "OUTPUT": str(tmp_path / "f")})
    # as `thermogis demo --style city --seed 7 --quick` and `thermogis demo --seed 3`
    assert configs == [survey.quick_config("city", 7), survey.SurveyConfig(style="campus",
                                                                           seed=3)]
    assert configs[0].spacing == 0.5 and configs[0].write_rgb is False


def test_flight_options_reach_the_survey_config_as_on_the_command_line(monkeypatch, tmp_path):
    import thermogis.simulate.survey as survey
    from thermogis.cli.simulate import survey_config

    configs = []
    monkeypatch.setattr(survey, "simulate_survey",
                        lambda out, config, progress=None: configs.append(config))
    run_alg("thermogis:demosurvey", {"PATTERN": 1, "ALTITUDE": 35.0, "CAMERA_ANGLE": 45.0,
                                     "PRESET": 2, "QUICK": True, "LOAD": False,
                                     "OUTPUT": str(tmp_path / "y")})
    # as `thermogis simulate --pattern y --altitude 35 --camera-angle 45 --preset realistic
    # --quick`
    assert configs == [survey_config("campus", 0, True, "realistic", "y", 35.0, 45.0)]


def test_cloud_info_header_only_reads_a_truncated_file(shared_data, tmp_path):
    from qgis.core import QgsProcessingException

    data = (shared_data / "las" / "autzen_trim.laz").read_bytes()
    bad = tmp_path / "autzen_trim.laz"
    bad.write_bytes(data[:len(data) // 2])
    with pytest.raises(QgsProcessingException, match="damaged"):
        run_alg("thermogis:cloudinfo", {"INPUT": str(bad)})
    results, _ = run_alg("thermogis:cloudinfo", {"INPUT": str(bad), "QUICK": True})
    assert results["POINTS"] == 110000  # the header's count, as `thermogis info --quick`
