"""Training (torch, the train extra that `make test` installs), ONNX export and the segment CLI
on a tiny simulated survey."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.segment.data import load_frames
from thermogis.segment.train import CLASSES, TrainConfig, export_onnx, fit, prepare


@pytest.fixture(scope="module")
def tiny_xy(tiny_survey):
    frames = load_frames([tiny_survey])
    return prepare(frames, "rgbt", (128, 96))


def test_a_few_steps_lower_the_loss(tiny_xy):
    x, y = tiny_xy
    assert x.shape == (18, 4, 96, 128) and y.shape == (18, 96, 128)
    res = fit(x, y, TrainConfig(arch="pspnet", channels="rgbt", steps=12, batch=4, crop=64,
                                lr=3e-3, seed=1))
    assert len(res.losses) == 12
    assert res.loss_end < 0.8 * res.loss_start, (res.loss_start, res.loss_end)


@pytest.mark.parametrize("arch, size, thermal_norm", [
    ("pspnet", (96, 96), None), ("deeplabv3plus", (128, 96), None),
    ("deeplabv3plus", (128, 96), "image-median"), ("deeplabv3plus", (128, 96), "absolute")])
def test_onnx_export_gives_the_torch_output(tmp_path, tiny_survey, arch, size, thermal_norm):
    """On random inputs, and (``thermal_norm``) on a frame prepared with that normalisation."""
    import onnxruntime as ort
    import torch

    from thermogis.segment.train import build_network

    torch.manual_seed(0)
    net = build_network(arch, "rgbt")
    net.train()
    with torch.no_grad():  # move the batch-norm statistics off their initial values
        net(torch.randn(4, 4, size[1], size[0]) * 2 + 0.5)
    net.eval()
    export_onnx(net, tmp_path / "m.onnx", "rgbt", size)
    x = np.random.default_rng(0).normal(size=(1, 4, size[1], size[0])).astype(np.float32)
    if thermal_norm is not None:
        frames = load_frames([tiny_survey])
        x = prepare(frames, "rgbt", size, thermal_norm)[0][:1]
        t = frames.thermal[0]  # 128 × 96 frames: no resizing
        ok = np.isfinite(t)
        assert ok.mean() > 0.5  # the thermal camera sees most of the RGB frame
        ref = np.median(t[ok]) if thermal_norm == "image-median" else 0.0
        np.testing.assert_allclose(x[0, 3][ok], (t[ok] - ref) / 10.0, atol=1e-5)
        assert not x[0, 3][~ok].any()
    with torch.no_grad():
        want = net(torch.from_numpy(x)).numpy()
    got = ort.InferenceSession(str(tmp_path / "m.onnx"),
                               providers=["CPUExecutionProvider"]).run(None, {"input": x})[0]
    assert got.shape == (1, len(CLASSES), size[1], size[0])
    np.testing.assert_allclose(got, want, atol=1e-4, rtol=0)


def test_cli_train_predict_evaluate_on_a_tiny_survey(tiny_survey, tmp_path):
    from thermogis.segment.model import SegmentationModel

    run = CliRunner()
    r = run.invoke(main, ["segment", "train", "--surveys", str(tiny_survey), "--arch", "pspnet",
                          "--channels", "rgbt", "--thermal-norm", "image-median", "--steps", "3",
                          "--batch", "2", "--size", "48", "--out", str(tmp_path / "m"),
                          "--quiet"])
    assert r.exit_code == 0, r.output
    assert {p.name for p in (tmp_path / "m").iterdir()} == {"model.onnx", "model.json",
                                                            "MODEL.md", "model.pt"}
    card = json.loads((tmp_path / "m" / "model.json").read_text())
    assert card["channels"] == "rgbt" and card["classes"] == list(CLASSES)
    assert card["thermal_norm"] == "image-median"
    assert card["normalisation"]["thermal"] == "(T_C - median(T_C)) / 10.0, NaN -> 0"
    assert sum("median reading" in x for x in card["limits"]) == 1
    assert card["input_size"] == [144, 96]  # 128 × 96 frames, PSPNet: multiples of 48
    assert card["training"]["frames"] == 18 and card["metrics"] is None  # nothing held out
    model = SegmentationModel.load(tmp_path / "m")
    assert model.channels == "rgbt" and model.input_size == (144, 96)
    assert model.thermal_norm == "image-median"

    images = sorted((tiny_survey / "rgb").glob("*.jpg"))[:2]
    thermal = [tiny_survey / "thermal" / f"{p.stem}.tiff" for p in images]
    argv = ["segment", "predict", "--model", str(tmp_path / "m"), "--out", str(tmp_path / "p"),
            "--rig", str(tiny_survey / "cameras.json"), "--quiet"]
    for p, t in zip(images, thermal, strict=True):
        argv += ["--images", str(p), "--thermal", str(t)]
    r = run.invoke(main, argv)
    assert r.exit_code == 0, r.output
    import cv2

    for p in images:
        cls = cv2.imread(str(tmp_path / "p" / f"{p.stem}.classes.png"), cv2.IMREAD_UNCHANGED)
        z = np.load(tmp_path / "p" / f"{p.stem}.probabilities.npz")
        prob = z["probabilities"]
        assert cls.shape == (96, 128) and prob.shape == (96, 128, len(CLASSES))
        assert prob.dtype == np.float16 and z["classes"].tolist() == list(CLASSES)
        np.testing.assert_allclose(prob.astype(np.float32).sum(axis=2), 1.0, atol=5e-3)
        np.testing.assert_array_equal(cls, np.asarray(CLASSES)[prob.argmax(axis=2)])

    r = run.invoke(main, ["segment", "evaluate", "--model", str(tmp_path / "m"), "--surveys",
                          str(tiny_survey), "--out", str(tmp_path / "e"), "--quiet"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "e" / "metrics.json").read_text())
    m = doc["models"][0]["metrics"]
    assert doc["frames"] == 18 and m["pixels"] == 18 * 96 * 128
    assert sum(c["support"] for c in m["classes"]) == m["pixels"]
    head = (tmp_path / "e" / "table5.csv").read_text().splitlines()[0].split(",")
    assert head[:3] == ["model", "arch", "channels"] and head[-2:] == ["mIoU", "accuracy"]
    assert "roof" in head and "glazing" in head


def test_training_without_torch_names_the_extra(monkeypatch, tiny_survey, tmp_path):
    from support.no_torch import hide_torch
    from thermogis.errors import InputError
    from thermogis.segment.train import train

    hide_torch(monkeypatch)
    with pytest.raises(InputError, match=r"thermogis\[train\]"):
        train([tiny_survey], tmp_path / "m", TrainConfig(steps=1))
    assert not (tmp_path / "m").exists()


def test_held_out_metrics_go_into_the_card(tiny_survey, tmp_path):
    from thermogis.segment.train import train

    doc = train([tiny_survey], tmp_path / "m", TrainConfig(arch="pspnet", channels="rgb",
                                                           steps=2, batch=2, crop=48),
                held_out=[tiny_survey])
    m = doc["metrics"]
    assert m["frames"] == 18 and 0.0 <= m["miou"] <= 1.0
    assert json.loads(Path(tmp_path / "m" / "model.json").read_text())["metrics"]["frames"] == 18
    assert "Held-out metrics" in (tmp_path / "m" / "MODEL.md").read_text()


def test_training_modules_load_after_off_screen_rendering_in_one_process(tmp_path):
    """Triton's own LLVM crashed a process whose VTK rendering had loaded Mesa's (SIGSEGV on
    ``import torchvision.ops`` after a pyvista screenshot); torch_modules keeps it out."""
    import subprocess
    import sys

    script = (
        "import pyvista as pv\n"
        "p = pv.Plotter(off_screen=True); p.add_mesh(pv.Sphere())\n"
        f"p.screenshot({str(tmp_path / 'x.png')!r}); p.close()\n"
        "from thermogis.segment.train import build_network\n"
        "net = build_network('deeplabv3plus', 'rgbt')\n"
        "import torchvision.ops  # noqa: the module whose import crashed\n"
        "print('classes', net.segmentation_head[0].out_channels)\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"classes {len(CLASSES)}" in r.stdout
