"""``fuse --tile-size``: tiled, out-of-core, resumable fusion equal to the untiled one (issue 16).

The box scene (tests/support/scene.py): a building on gridded ground seen obliquely, so its
walls hide ground points of other tiles, and the grid ties every neighbour distance.
"""

import json
from pathlib import Path

import laspy
import numpy as np
import pytest
from click.testing import CliRunner

import thermogis
from support.peak import peak
from support.scene import make_box_scene
from thermogis import _fusion
from thermogis.cli import main
from thermogis.errors import InputError
from thermogis.fusion import frame_args
from thermogis.tiled_fusion import context_sizes, current_rss, fuse_tiled
from thermogis.tiling import Buckets, TileGrid, TileState, parse_memory

TILE = 5.0


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiled") / "scene"
    make_box_scene(d)
    cameras = thermogis.read_cameras(d / "cameras.json")
    reference = thermogis.fuse(thermogis.read_cloud(d / "cloud.laz"), cameras)
    return d, cameras, reference


def same(result, reference):
    assert np.array_equal(result.count, reference.count)
    seen = reference.count > 0
    for k in ("mean", "sd", "min", "max", "angle", "range"):
        a, b = getattr(result, k), getattr(reference, k)
        assert np.array_equal(np.isnan(a), np.isnan(b)), k
        assert np.max(np.abs(a[seen] - b[seen])) <= 1e-6, k
    assert result.summary() == reference.summary()


def test_tiled_fusion_equals_the_untiled_one_though_tiles_hide_each_other(box, tmp_path):
    d, cameras, reference = box
    state = tmp_path / "state"
    result = fuse_tiled(d / "cloud.laz", cameras, tile_size=TILE, state=state)
    assert reference.n_observed > 25_000 and reference.summary()["observations"] > 100_000
    same(result, reference)
    # Each tile's points fused without the other tiles' points see more than they do: the
    # occluders are in other tiles (the context), and the tiled result still equals the untiled.
    params = json.loads((state / "params.json").read_text())
    buckets = Buckets(state / "points", TileGrid(tuple(params["origin"]), TILE))
    assert len(buckets.tiles()) == 81 and sum(c for c, _ in context_sizes(state).values()) > 0
    tiles = TileState(state, params)
    extra = 0
    for key in buckets.tiles():
        own, geo = buckets.read(key), tiles.load("geometry", key)
        alone = _fusion.Fuser(np.ascontiguousarray(own["xyz"]), None, normals=geo["normal"],
                              spacing=geo["spacing"], max_incidence=70.0, thresholds=[0.3])
        alone.add_frames(*frame_args(cameras, cameras.images))
        extra += int(alone.result(0)["count"].sum()) - int(reference.count[own["index"]].sum())
    print(f"observations without the other tiles' occluders: {extra} more")
    assert extra > 1000


def test_an_interrupted_run_continues_from_its_finished_tiles(box, tmp_path):
    d, cameras, reference = box
    state = tmp_path / "state"
    with pytest.raises(KeyboardInterrupt):
        fuse_tiled(d / "cloud.laz", cameras, tile_size=TILE, state=state,
                   progress=_stop_at("fused tile 20/"))
    finished = {p.name: p.stat().st_mtime_ns for p in (state / "fused").glob("*.npz")}
    assert len(finished) == 20 and not list(state.rglob(".*part*"))
    messages = []
    result = fuse_tiled(d / "cloud.laz", cameras, tile_size=TILE, state=state,
                        progress=lambda f, m: messages.append(m))
    same(result, reference)
    assert {p.name: p.stat().st_mtime_ns for p in (state / "fused").glob("*.npz")
            if p.name in finished} == finished  # not fused again
    assert "splitting the cloud into tiles" in messages
    with pytest.raises(InputError, match=r"other parameters \(max_distance\)"):
        fuse_tiled(d / "cloud.laz", cameras, tile_size=TILE, state=state, max_distance=0.5)


def test_a_tile_too_large_for_the_memory_limit_is_fused_in_parts(box, tmp_path):
    import scipy.spatial  # noqa: F401 - loaded here, as fuse_tiled does, before the RSS is measured

    d, cameras, reference = box
    state = tmp_path / "state"
    # about 5 MB for the fusers beyond what the process holds: 4 000 points or so each
    limit = current_rss() + 36 * len(reference.count) + 8 * 10**6
    result = fuse_tiled(d / "cloud.laz", cameras, tile_size=2 * TILE, state=state,
                        memory_limit=limit)
    same(result, reference)
    parts = [p for _, p in context_sizes(state).values()]
    print(f"tiles fused in 1…{max(parts)} parts")
    assert max(parts) > 1


def test_a_resumed_memory_limited_run_keeps_the_tile_size_of_its_state(box, tmp_path):
    from thermogis.tiled_fusion import current_rss

    d, cameras, _ = box
    state = tmp_path / "state"
    base = current_rss()  # the limits are on top of what this (test) process holds already
    with pytest.raises(KeyboardInterrupt):
        fuse_tiled(d / "cloud.laz", cameras, tile_size=None,
                   memory_limit=base + parse_memory("200MB"), state=state,
                   progress=_stop_at("fused tile 1/"))
    size = json.loads((state / "params.json").read_text())["tile_size"]
    assert 10 < size < 40  # from the density and the limit
    # another limit would choose another size: the state's is kept, so the state resumes
    with pytest.raises(KeyboardInterrupt):
        fuse_tiled(d / "cloud.laz", cameras, tile_size=None,
                   memory_limit=base + parse_memory("300MB"), state=state,
                   progress=_stop_at("fused tile 2/"))
    assert len(list((state / "fused").glob("*.npz"))) == 2
    (state / "params.json").write_text("{")
    with pytest.raises(InputError, match="params.json is unreadable"):
        fuse_tiled(d / "cloud.laz", cameras, tile_size=TILE, state=state)


def _stop_at(prefix):
    """A progress callback interrupting the run at the message starting with ``prefix``."""
    def stop(fraction, message):
        if message.startswith(prefix):
            raise KeyboardInterrupt
    return stop


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_cli_writes_what_untiled_fuse_writes(box, tmp_path):
    d, _, _ = box
    common = ("fuse", "--cloud", d / "cloud.laz", "--cameras", d / "cameras.json", "--quiet")
    assert run(*common, "--out", tmp_path / "plain.laz").exit_code == 0
    r = run(*common, "--out", tmp_path / "tiled.laz", "--tile-size", TILE)
    assert r.exit_code == 0, r.output
    a, b = laspy.read(tmp_path / "plain.laz"), laspy.read(tmp_path / "tiled.laz")
    assert list(a.point_format.dimension_names) == list(b.point_format.dimension_names)
    for name in a.point_format.dimension_names:
        assert np.array_equal(np.asarray(a[name]), np.asarray(b[name])), name
    assert [(v.user_id, v.record_id, v.record_data_bytes()) for v in a.vlrs] == \
        [(v.user_id, v.record_id, v.record_data_bytes()) for v in b.vlrs]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain.laz", "tiled.laz"]


@pytest.mark.parametrize("extra, message", [
    (("--tile-size", "0"), "--tile-size must be a positive length in the cloud's CRS units, "
                           "got 0.0"),
    (("--tile-size", "-5"), "--tile-size must be a positive length in the cloud's CRS units, "
                            "got -5.0"),
    (("--tile-size", "5", "--method", "ray"), "--tile-size needs --method zbuffer"),
    (("--tile-size", "5", "--correct", "drift"), "--correct needs every image's observations"),
    (("--memory-limit", "lots"), "--memory-limit 'lots' is not an amount of memory"),
    (("--memory-limit", "1MB"), "is below one image batch"),
    (("--state", "s"), "--state, --workers and --scheduler are for a tiled run"),
])
def test_bad_tiled_options_are_one_line_and_exit_2(box, tmp_path, extra, message):
    d, _, _ = box
    out = tmp_path / "out.laz"
    r = run("fuse", "--cloud", d / "cloud.laz", "--cameras", d / "cameras.json", "--out", out,
            "--quiet", *extra)
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert message in lines[0]
    assert not out.exists()


def test_a_ply_cloud_is_refused_with_tiles(box, tmp_path):
    d, _, _ = box
    (tmp_path / "cloud.ply").write_bytes(b"ply\n")
    r = run("fuse", "--cloud", tmp_path / "cloud.ply", "--cameras", d / "cameras.json",
            "--out", tmp_path / "out.laz", "--quiet", "--tile-size", TILE)
    assert r.exit_code == 2
    assert r.output.strip() == (f"error: {tmp_path / 'cloud.ply'}: tiled fusion reads LAS/LAZ, "
                                "COPC (.copc.laz) or EPT (ept.json) clouds — convert the cloud "
                                "to LAZ (e.g. thermogis convert) or leave out --tile-size")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cloud.ply"]


def test_a_state_of_other_parameters_is_refused_and_nothing_is_written(box, tmp_path):
    d, cameras, _ = box
    state = tmp_path / "out.laz.tiles"
    TileState(state, {"other": 1})
    r = run("fuse", "--cloud", d / "cloud.laz", "--cameras", d / "cameras.json", "--quiet",
            "--out", tmp_path / "out.laz", "--tile-size", TILE)
    assert r.exit_code == 2
    assert "the tile state is of a run with other parameters" in r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.laz.tiles"]


def test_memory_sizes_parse():
    assert parse_memory("4GB") == 4 * 10**9
    assert parse_memory("500MB") == 500 * 10**6
    assert parse_memory("1.5 GiB") == 3 * 2**29
    assert parse_memory("2048") == 2048
    for bad in ("", "0GB", "4 parsecs", "-1MB"):
        with pytest.raises(InputError):
            parse_memory(bad)


def test_memory_limit_bounds_the_peak_of_a_cloud_too_large_for_it(tmp_path):
    d = tmp_path / "dense"
    make_box_scene(d, spacing=0.08)  # 277 000 points
    common = ("fuse", "--cloud", d / "cloud.laz", "--cameras", d / "cameras.json", "--quiet")
    untiled = peak(*common, "--out", tmp_path / "plain.laz")
    limit = int(0.8 * untiled)  # the tiles chosen from the limit and the point density
    tiled = peak(*common, "--out", tmp_path / "tiled.laz", "--memory-limit", limit)
    print(f"peak RSS: untiled {untiled / 1e6:.0f} MB, tiled {tiled / 1e6:.0f} MB "
          f"under --memory-limit {limit / 1e6:.0f} MB")
    assert tiled <= limit < untiled, (tiled, limit, untiled)
    a, b = laspy.read(tmp_path / "plain.laz"), laspy.read(tmp_path / "tiled.laz")
    assert np.array_equal(a["thermal_count"], b["thermal_count"])
    assert Path(tmp_path / "tiled.laz.tiles").exists() is False
