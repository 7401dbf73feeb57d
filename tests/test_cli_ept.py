"""`thermogis export-ept`: the CLI writes the EPT dataset and reports user errors in one line."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from thermogis.cli import main


def test_export_ept_cli(shared_data: Path, tmp_path: Path):
    out = tmp_path / "ept"
    result = CliRunner().invoke(main, ["export-ept", str(shared_data / "las" / "autzen_trim.laz"),
                                       "--out", str(out), "--max-points", "30000", "-q"])
    assert result.exit_code == 0, result.output
    info = json.loads((out / "ept.json").read_text())
    hierarchy = json.loads((out / "ept-hierarchy" / "0-0-0-0.json").read_text())
    assert info["points"] == sum(hierarchy.values()) == 110_000
    assert max(hierarchy.values()) <= 30_000
    assert "110000 points" in result.output


def test_export_ept_cli_error(tmp_path: Path):
    result = CliRunner().invoke(main, ["export-ept", str(tmp_path / "missing.laz"),
                                       "--out", str(tmp_path / "ept")])
    assert result.exit_code == 2
    assert "missing.laz: no such file — give an existing .las or .laz file" in result.output
    assert "Traceback" not in result.output
