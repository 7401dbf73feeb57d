"""Segmentation models run with ONNX Runtime: the shipped model on a simulated frame, the
loader's errors, the inputs' checks and normalisation and the thermal registration."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from support.damaged_model import DAMAGES, damaged_copy
from thermogis.classes import NO_SURFACE
from thermogis.classmetrics import confusion, scores
from thermogis.errors import FormatError, InputError
from thermogis.segment import SegmentationModel, register_thermal, shipped_model_dir
from thermogis.segment.data import load_frames
from thermogis.segment.inputs import normalise, normalise_thermal
from thermogis.segment.model import _resize, _resize_thermal

# Measured on the tiny survey (campus seed 3, 80 m, 18 frames of 128 × 96; not a training
# survey) with the shipped model (thermal normalised per image, 2026-12-24): pixel accuracy
# 0.935, mIoU 0.436. Asserted with a margin of 3 points.
SHIPPED_ACCURACY = 0.935
SHIPPED_MIOU = 0.436


@pytest.fixture(scope="module")
def frames(tiny_survey):
    return load_frames([tiny_survey])


@pytest.fixture(scope="module")
def shipped():
    return SegmentationModel.load()


def test_the_shipped_model_is_small_and_described(shipped):
    folder = shipped_model_dir()
    assert shipped.path == folder
    assert (folder / "model.onnx").stat().st_size <= 20e6
    assert shipped.channels == "rgbt" and shipped.input_size == (256, 192)
    assert shipped.thermal_norm == "image-median"
    assert shipped.classes[0] == NO_SURFACE and len(shipped.classes) == 9
    card = shipped.card
    assert card["metrics"]["miou"] > 0 and card["metrics"]["frames"] > 50
    text = (folder / "MODEL.md").read_text()
    for heading in ("Training data", "Held-out metrics", "RGB vs RGB + thermal", "Limits"):
        assert f"## {heading}" in text


def test_the_shipped_model_segments_an_unseen_simulated_survey(shipped, frames):
    k = len(shipped.classes)
    cm = np.zeros((k, k), np.int64)
    for i in range(len(frames)):
        p = shipped.predict(frames.rgb[i], frames.thermal[i])
        assert p.shape == (96, 128, k) and p.dtype == np.float32
        np.testing.assert_allclose(p.sum(axis=2), 1.0, atol=1e-5)
        cm += confusion(frames.labels[i], np.asarray(shipped.classes)[p.argmax(axis=2)],
                        shipped.classes)
    s = scores(cm, shipped.classes)
    assert s["accuracy"] >= SHIPPED_ACCURACY - 0.03, s["accuracy"]
    assert s["miou"] >= SHIPPED_MIOU - 0.03, s["miou"]


def test_an_rgbt_model_refuses_a_missing_or_misshaped_thermal_image(shipped, frames):
    with pytest.raises(InputError, match="no thermal image"):
        shipped.predict(frames.rgb[0], None)
    with pytest.raises(InputError, match="thermal image is"):
        shipped.predict(frames.rgb[0], frames.thermal[0][:, :100])


def test_wrong_channel_count_of_the_image_is_refused(shipped, frames):
    rgba = np.dstack([frames.rgb[0], frames.rgb[0][:, :, :1]])
    with pytest.raises(InputError, match=r"\(H, W, 3\)"):
        shipped.predict(rgba, frames.thermal[0])
    with pytest.raises(InputError, match="uint8"):
        shipped.predict(frames.rgb[0].astype(np.float32), frames.thermal[0])


def test_no_thermal_reading_anywhere_still_gives_probabilities(shipped, frames):
    p = shipped.predict(frames.rgb[0], np.full(frames.rgb[0].shape[:2], np.nan, np.float32))
    assert np.isfinite(p).all()
    np.testing.assert_allclose(p.sum(axis=2), 1.0, atol=1e-5)


def test_a_card_whose_channels_disagree_with_the_onnx_file_is_refused(tmp_path):
    m = tmp_path / "m"
    shutil.copytree(shipped_model_dir(), m)
    card = json.loads((m / "model.json").read_text())
    card["channels"] = "rgb"
    (m / "model.json").write_text(json.dumps(card))
    with pytest.raises(FormatError, match="takes 4 channels, its card says rgb"):
        SegmentationModel.load(m)


@pytest.mark.parametrize("damage, message", [*DAMAGES.items(),
                                            ("other-json", "not a thermogis.segmentation")])
def test_unknown_or_damaged_models_are_named(tmp_path, damage, message):
    m = damaged_copy(shipped_model_dir(), tmp_path / "m", damage, {"format": "thermogis.cameras"})
    with pytest.raises((InputError, FormatError), match=message) as e:
        SegmentationModel.load(m)
    assert str(m) in str(e.value)


def test_register_thermal_puts_the_thermal_view_inside_the_rgb_frame(tiny_survey):
    from thermogis.cameras import read_cameras
    from thermogis.images import read_temperature

    cams = read_cameras(tiny_survey / "cameras.json")
    rig = cams.rig["thermal"]
    t = read_temperature(tiny_survey / "thermal" / "0001.tiff")
    reg = register_thermal(t, cams.sensors["rgb"], cams.sensors["thermal"], rig)
    assert reg.shape == (96, 128) and reg.dtype == np.float32
    # the thermal camera's 45° × 37° view inside the RGB camera's 56° × 45°: a centred window
    assert np.isfinite(reg[48, 64]) and np.isnan(reg[0, 0]) and np.isnan(reg[95, 127])
    cols = np.flatnonzero(np.isfinite(reg[48]))
    assert 128 * 0.72 < len(cols) < 128 * 0.86  # tan(22.5°)/tan(28°) = 0.78
    assert abs((cols[0] + cols[-1]) / 2 - 63.5) < 2
    assert np.nanmin(reg) >= np.nanmin(t) - 1e-3 and np.nanmax(reg) <= np.nanmax(t) + 1e-3


def test_thermal_normalisations_give_known_values():
    t = np.array([[10.0, 12.0, np.nan], [14.0, 30.0, np.inf]], np.float32)
    # absolute: (T - 0 °C) / 10 K; no reading (NaN, inf) -> 0
    np.testing.assert_allclose(normalise_thermal(t, "absolute"),
                               [[1.0, 1.2, 0.0], [1.4, 3.0, 0.0]], atol=1e-6)
    # image-median: the readings 10, 12, 14, 30 have the median 13 °C
    np.testing.assert_allclose(normalise_thermal(t, "image-median"),
                               [[-0.3, -0.1, 0.0], [0.1, 1.7, 0.0]], atol=1e-6)
    # the same scene 25 K warmer (another season) gives the same relative channel
    np.testing.assert_allclose(normalise_thermal(t + 25, "image-median"),
                               normalise_thermal(t, "image-median"), atol=1e-6)
    assert not normalise_thermal(np.full((3, 4), np.nan, np.float32), "image-median").any()
    x = normalise(np.zeros((2, 3, 3), np.uint8), t, "rgbt", "image-median")
    assert x.shape == (4, 2, 3) and x.dtype == np.float32
    np.testing.assert_allclose(x[3], normalise_thermal(t, "image-median"))
    with pytest.raises(InputError, match="unknown thermal normalisation"):
        normalise_thermal(t, "per-survey")


def _card_copy(tmp_path, **changes):
    m = tmp_path / "m"
    shutil.copytree(shipped_model_dir(), m)
    card = json.loads((m / "model.json").read_text())
    card.pop("thermal_norm", None)
    card.update(changes)
    (m / "model.json").write_text(json.dumps(card))
    return m


def test_a_card_without_thermal_norm_loads_as_absolute(tmp_path, frames):
    m = SegmentationModel.load(_card_copy(tmp_path))
    assert m.thermal_norm == "absolute" and m.card["thermal_norm"] == "absolute"
    # a frame at the network's input size: predict resizes nothing
    rgb = _resize(frames.rgb[0], m.input_size)
    th = _resize_thermal(frames.thermal[0], m.input_size)
    x = (np.moveaxis(rgb, 2, 0) / 255 - 0.5) / 0.25
    x = np.concatenate([x, np.nan_to_num(th / 10.0)[None]]).astype(np.float32)
    z = m.logits(x)  # the ONNX path: predict's probabilities are the softmax of these logits
    p = np.exp(z - z.max(axis=0))
    p = np.moveaxis(p / p.sum(axis=0), 0, 2)
    np.testing.assert_allclose(m.predict(rgb, th), p, atol=1e-5)


def test_predict_normalises_the_thermal_channel_as_the_card_says(tmp_path, frames):
    rgb, th = frames.rgb[0], frames.thermal[0]
    ab = SegmentationModel.load(_card_copy(tmp_path / "a", thermal_norm="absolute"))
    med = SegmentationModel.load(_card_copy(tmp_path / "m", thermal_norm="image-median"))
    assert med.thermal_norm == "image-median"
    # the relative channel does not move with the scene's temperature level, the absolute does
    np.testing.assert_allclose(med.predict(rgb, th + 20), med.predict(rgb, th), atol=1e-5)
    assert np.abs(ab.predict(rgb, th + 20) - ab.predict(rgb, th)).max() > 1e-3
    with pytest.raises(FormatError, match="unknown thermal_norm 'kelvin'"):
        SegmentationModel.load(_card_copy(tmp_path / "k", thermal_norm="kelvin"))
