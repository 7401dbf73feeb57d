"""``thermogis fuse`` and LAS specifics: outputs refused before any work, what is not kept said."""

from click.testing import CliRunner

from thermogis.cli import main


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_copc_output_is_refused_before_reading_anything(shared_data, tmp_path):
    # Before: the whole fusion ran, then laspy raised "Writing COPC is not supported".
    # The cameras file does not exist: the output check must come first.
    out = tmp_path / "fused.copc.laz"
    r = run("fuse", "--cloud", shared_data / "las" / "simple.copc.laz",
            "--cameras", tmp_path / "missing.json", "--out", out, "--quiet")
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines == [f"error: {out}: writing COPC is not supported (laspy, thermogis's LAS "
                     "library, has no COPC writer) — write .laz, then index it with PDAL "
                     "writers.copc or untwine"]
    assert list(tmp_path.iterdir()) == []
