"""cameras.json: round trip and clear errors."""

import json

import numpy as np
import pytest

from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor, read_cameras, write_cameras
from thermogis.errors import FormatError, InputError


def sample(tmp_path):
    s = Sensor(640, 512, 1090, 1090, 319.5, 255.5, k1=-0.1)
    rig = {"thermal": RigEntry("thermal", "rgb", np.eye(3), np.array([0.02, 0, 0]))}
    R = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    ims = [ImageEntry("0001", "thermal", "thermal/0001.tiff", R, np.array([1.0, 2, 60]),
                      time="2021-01-20T07:12:03Z", extra={"gps": [49.0, 8.4]})]
    return CameraSet({"thermal": s, "rgb": s}, ims, rig, "EPSG:25832",
                     np.array([456000.0, 5428000.0, 0.0]), tmp_path)


def test_round_trip_keeps_everything(tmp_path):
    cams = sample(tmp_path)
    write_cameras(tmp_path / "cameras.json", cams)
    back = read_cameras(tmp_path / "cameras.json")
    assert back.to_dict() == cams.to_dict()
    assert back.root == tmp_path.resolve()
    assert back.image_path(back.images[0]) == tmp_path.resolve() / "thermal/0001.tiff"
    # centre = −Rᵀ t with R = diag(1, −1, −1)
    np.testing.assert_allclose(back.images[0].center, [-1.0, 2.0, 60.0])
    assert back.images[0].extra == {"gps": [49.0, 8.4]}


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(format="other"), "not a thermogis.cameras file"),
    (lambda d: d["images"][0].update(sensor="nope"), "unknown sensor"),
    (lambda d: d["images"][0].update(R=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]), "not a rotation"),
    (lambda d: d["images"][0].update(t=[1, 2]), "shape (3,)"),
    (lambda d: d["sensors"]["thermal"].pop("fx"), "lacks the field 'fx'"),
])
def test_bad_files_name_the_problem(tmp_path, mutate, message):
    doc = sample(tmp_path).to_dict()
    mutate(doc)
    p = tmp_path / "cameras.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="cameras.json") as e:
        read_cameras(p)
    assert message in str(e.value)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_cameras(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(FormatError, match="not valid JSON"):
        read_cameras(tmp_path / "bad.json")
