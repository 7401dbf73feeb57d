"""Importers and exporters: real OpenSfM data, and hand-written files with known projections."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from pyproj import Transformer

from thermogis.camera import conventions as cv
from thermogis.cameras import CameraSet, ImageEntry, Sensor, rotation_angle_deg
from thermogis.errors import FormatError
from thermogis.poses import bundler, colmap, contextcapture, metashape, opensfm
from thermogis.poses.check import check_model, reprojection_errors
from thermogis.poses.model import PoseModel


def look_at(C, target, up=(0, 0, 1)):
    """World→camera rotation of a camera at C looking at target (OpenCV frame)."""
    z = np.asarray(target, float) - C
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.vstack([x, y, z])


def synthetic(sensor: Sensor | None = None, n_points=60, seed=3) -> PoseModel:
    """Three cameras around a block of points; observations projected with OpenCV."""
    rng = np.random.default_rng(seed)
    s = sensor or Sensor(1000, 750, 880.0, 882.0, 501.3, 372.9, -0.08, 0.02, 0.001, -0.0007, 0.004)
    pts = rng.uniform([-3, -3, 0], [3, 3, 4], (n_points, 3))
    images = []
    for k, C in enumerate([(10, 1, 5), (-8, 6, 6), (2, -11, 7)]):
        C = np.array(C, float)
        R = look_at(C, (0, 0, 2))
        images.append(ImageEntry(f"img{k}.jpg", "cam", f"img{k}.jpg", R, -R @ C))
    cams = CameraSet(sensors={"cam": s}, images=images)
    obs, uv = [], []
    for i, im in enumerate(images):
        p, _ = cv2.projectPoints(pts, cv2.Rodrigues(im.R)[0], im.t, s.K, s.dist)
        for j, q in enumerate(p.reshape(-1, 2)):
            obs.append((j, i))
            uv.append(q)
    return PoseModel(cams, pts, rng.integers(0, 255, (n_points, 3)).astype(np.uint8),
                     np.array(obs), np.array(uv))


def same_cameras(a: CameraSet, b: CameraSet, tol_px=1e-6):
    assert [im.id for im in a.images] == [im.id for im in b.images]
    for ia, ib in zip(a.images, b.images, strict=True):
        assert rotation_angle_deg(ia.R, ib.R) < 1e-6
        assert np.allclose(ia.center + a.offset, ib.center + b.offset, atol=1e-6)
        sa, sb = a.sensor_of(ia), b.sensor_of(ib)
        for f in ("width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"):
            assert getattr(sa, f) == pytest.approx(getattr(sb, f), abs=1e-9), f


# --- OpenSfM: the real Berlin reconstruction ---------------------------------------------------

def test_opensfm_berlin_reprojects_with_stated_median(shared_data):
    d = shared_data / "sfm" / "opensfm-berlin"
    m = opensfm.import_opensfm(d / "reconstruction_example.json",
                               tracks=d / "tracks_example.csv")
    assert [im.id for im in m.cameras.images] == ["01.jpg", "02.jpg", "03.jpg"]
    assert len(m.points) == 1430 and len(m.observations) == 3082
    s = next(iter(m.cameras.sensors.values()))
    assert s.fx == pytest.approx(0.8696658484855359 * 3264)
    assert (s.cx, s.cy) == (1631.5, 1223.5)
    err = reprojection_errors(m)  # through the Rust core
    assert np.median(err) == pytest.approx(0.80, abs=0.01)
    # the same with OpenCV, independently of the core
    e2 = []
    for i, im in enumerate(m.cameras.images):
        sel = m.observations[:, 1] == i
        p, _ = cv2.projectPoints(m.points[m.observations[sel, 0]], cv2.Rodrigues(im.R)[0], im.t,
                                 s.K, s.dist)
        e2.append(np.linalg.norm(p.reshape(-1, 2) - m.uv[sel], axis=1))
    assert np.median(np.concatenate(e2)) == pytest.approx(np.median(err), abs=1e-6)
    checks = check_model(m)
    assert [c.observations for c in checks] == [1070, 1406, 606]
    assert all(c.behind == 0 for c in checks)


def test_opensfm_through_colmap_text_round_trip(shared_data, tmp_path):
    d = shared_data / "sfm" / "opensfm-berlin"
    m = opensfm.import_opensfm(d / "reconstruction_example.json",
                               tracks=d / "tracks_example.csv")
    colmap.write_text(tmp_path / "sparse", m)
    back = colmap.import_colmap(tmp_path / "sparse")
    same_cameras(m.cameras, back.cameras)
    assert np.median(reprojection_errors(back)) == pytest.approx(np.median(reprojection_errors(m)),
                                                                 abs=1e-9)


# --- COLMAP ----------------------------------------------------------------------------------

def test_colmap_text_round_trip_and_pycolmap_binary(tmp_path):
    m = synthetic()
    colmap.write_text(tmp_path / "txt", m)
    back = colmap.import_colmap(tmp_path / "txt")
    same_cameras(m.cameras, back.cameras)
    assert np.abs(reprojection_errors(back)).max() < 1e-6
    assert colmap.read_model(tmp_path / "txt").cameras[1].model == "FULL_OPENCV"
    pycolmap = pytest.importorskip("pycolmap")
    rec = pycolmap.Reconstruction()
    rec.read_text(str(tmp_path / "txt"))
    assert rec.num_reg_images() == 3 and rec.num_points3D() == 60
    # COLMAP's own projection (pixel corner at 0) vs ours
    im = rec.images[1]
    X = m.points[5]
    ours, _ = cv2.projectPoints(X[None], cv2.Rodrigues(m.cameras.images[0].R)[0],
                                m.cameras.images[0].t, m.cameras.sensors["cam"].K,
                                m.cameras.sensors["cam"].dist)
    assert np.allclose(np.asarray(rec.cameras[im.camera_id].img_from_cam(
        im.cam_from_world() * X)) - 0.5, ours.ravel(), atol=1e-6)
    (tmp_path / "bin").mkdir()
    rec.write_binary(str(tmp_path / "bin"))
    b = colmap.import_colmap(tmp_path / "bin")
    same_cameras(m.cameras, b.cameras)
    assert len(b.points) == 60 and len(b.observations) == 180
    assert np.abs(reprojection_errors(b)).max() < 1e-6


def test_colmap_unsupported_model_is_named(tmp_path):
    (tmp_path / "cameras.txt").write_text("1 OPENCV_FISHEYE 100 100 50 50 50 50 0 0 0 0\n")
    (tmp_path / "images.txt").write_text("1 1 0 0 0 0 0 0 1 a.jpg\n\n")
    with pytest.raises(FormatError, match="OPENCV_FISHEYE"):
        colmap.import_colmap(tmp_path)


# --- Bundler ---------------------------------------------------------------------------------

BUNDLE = """# Bundle file v0.3
2 2
1000 0 0
1 0 0
0 1 0
0 0 1
0 0 0
0 0 0
1 0 0
0 1 0
0 0 1
0 0 0
0 0 -10
255 0 0
1 0 7 0 0
1 0.5 -10
0 255 0
1 0 8 100 50
"""


def test_bundler_hand_written_known_projection(tmp_path):
    (tmp_path / "bundle.out").write_text(BUNDLE)
    (tmp_path / "list.txt").write_text("images/a.jpg 0 1000\nimages/b.jpg\n")
    m = bundler.import_bundler(tmp_path / "bundle.out", sizes={"a.jpg": (640, 480)})
    assert m.skipped == ["b.jpg"]  # f = 0: not registered, not written
    assert [im.id for im in m.cameras.images] == ["a.jpg"]
    s = m.cameras.sensors["a.jpg"]
    assert (s.fx, s.cx, s.cy) == (1000.0, 319.5, 239.5)
    # (0, 0, −10) is on the optical axis; (1, 0.5, −10) is 100 px right and 50 px UP
    assert np.allclose(m.uv, [[319.5, 239.5], [419.5, 189.5]])
    assert np.abs(reprojection_errors(m)).max() < 1e-9


def test_bundler_round_trip(tmp_path):
    s = Sensor(800, 600, 700.0, 700.0, 399.5, 299.5, -0.05, 0.01)
    m = synthetic(s)
    m.cameras.sensors = {im.id: s for im in m.cameras.images}
    for im in m.cameras.images:
        im.sensor = im.id
    bundler.write_bundler(tmp_path / "bundle.out", tmp_path / "list.txt", m)
    back = bundler.import_bundler(tmp_path / "bundle.out",
                                  sizes={im.id: (800, 600) for im in m.cameras.images})
    same_cameras(m.cameras, back.cameras)
    assert np.abs(reprojection_errors(back)).max() < 1e-6


# --- ContextCapture --------------------------------------------------------------------------

def cc_project(X, C, M, f, ppx, ppy, k1, k2, k3, P1, P2):
    """ContextCapture's model: photogrammetric tangential order, corner pixel origin."""
    xc = M @ (np.asarray(X, float) - C)
    x, y = xc[0] / xc[2], xc[1] / xc[2]
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * rad + P1 * (r2 + 2 * x * x) + 2 * P2 * x * y
    yd = y * rad + P2 * (r2 + 2 * y * y) + 2 * P1 * x * y
    return f * xd + ppx, f * yd + ppy


def test_contextcapture_hand_written_block(tmp_path):
    C = np.array([456100.0, 5428200.0, 350.0])  # a UTM-sized position
    ang = np.radians(20)
    M = np.array([[1, 0, 0], [0, np.cos(ang), -np.sin(ang)], [0, np.sin(ang), np.cos(ang)]])
    M = M @ np.diag([1.0, -1.0, -1.0])  # looking down, tilted
    dist = dict(k1=-0.05, k2=0.01, k3=0.0, P1=0.002, P2=-0.001)
    X = C + np.array([3.0, 40.0, -95.0])
    u, v = cc_project(X, C, M, 3000.0, 2000.0, 1500.0, **dist)
    rot = "".join(f"<M_{i}{j}>{float(M[i, j])!r}</M_{i}{j}>" for i in range(3) for j in range(3))
    xml = f"""<?xml version="1.0" encoding="utf-8"?>
<BlocksExchange version="2.1">
 <SpatialReferenceSystems><SRS><Id>0</Id><Name>UTM 32N</Name><Definition>EPSG:32632</Definition>
 </SRS></SpatialReferenceSystems>
 <Block><Name>b</Name><SRSId>0</SRSId><Photogroups><Photogroup><Name>RGB</Name>
  <ImageDimensions><Width>4000</Width><Height>3000</Height></ImageDimensions>
  <CameraModelType>Perspective</CameraModelType><FocalLength>24</FocalLength>
  <SensorSize>32</SensorSize><CameraOrientation>XRightYDown</CameraOrientation>
  <PrincipalPoint><x>2000</x><y>1500</y></PrincipalPoint>
  <Distortion><K1>-0.05</K1><K2>0.01</K2><K3>0</K3><P1>0.002</P1><P2>-0.001</P2></Distortion>
  <AspectRatio>1</AspectRatio><Skew>0</Skew>
  <Photo><Id>0</Id><ImagePath>D:/survey/DSC0001.JPG</ImagePath><Pose><Rotation>{rot}</Rotation>
   <Center><x>{float(C[0])!r}</x><y>{float(C[1])!r}</y><z>{float(C[2])!r}</z></Center></Pose></Photo>
  <Photo><Id>1</Id><ImagePath>D:\\survey\\DSC0002.JPG</ImagePath></Photo>
 </Photogroup></Photogroups>
 <TiePoints><TiePoint><Position><x>{float(X[0])!r}</x><y>{float(X[1])!r}</y><z>{float(X[2])!r}</z></Position>
  <Color><Red>1</Red><Green>0.5</Green><Blue>0</Blue></Color>
  <Measurement><PhotoId>0</PhotoId><x>{float(u)!r}</x><y>{float(v)!r}</y></Measurement></TiePoint></TiePoints>
 </Block></BlocksExchange>"""
    p = tmp_path / "block.xml"
    p.write_text(xml)
    m = contextcapture.import_contextcapture(p, images=tmp_path / "rgb")
    assert m.skipped == ["DSC0002.JPG"]
    im = m.cameras.images[0]
    assert im.id == "DSC0001.JPG" and im.path == str(tmp_path / "rgb" / "DSC0001.JPG")
    assert m.cameras.crs == "EPSG:32632"
    assert np.allclose(m.cameras.offset, [456100.0, 5428200.0, 0.0])
    assert np.allclose(im.center + m.cameras.offset, C)
    s = m.cameras.sensors["RGB"]
    assert s.fx == pytest.approx(3000.0) and (s.cx, s.cy) == (1999.5, 1499.5)
    assert (s.p1, s.p2) == (-0.001, 0.002)  # OpenCV p1 = ContextCapture P2
    assert np.abs(reprojection_errors(m)).max() < 1e-6
    assert m.colors.tolist() == [[255, 128, 0]]
    # round trip through our writer
    contextcapture.write_contextcapture(tmp_path / "out.xml", m.cameras)
    back = contextcapture.import_contextcapture(tmp_path / "out.xml")
    same_cameras(m.cameras, back.cameras)


# --- Metashape -------------------------------------------------------------------------------

def metashape_xml(T_cam, chunk_R, chunk_t, chunk_s, reference):
    t16 = " ".join(repr(float(v)) for v in T_cam.ravel())
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<document version="1.5.0"><chunk label="Chunk 1" enabled="true">
 <sensors next_id="1"><sensor id="0" label="FC6310 (8.8mm)" type="frame">
  <resolution width="5472" height="3648"/>
  <calibration type="frame" class="initial"><resolution width="5472" height="3648"/><f>3600</f>
  </calibration>
  <calibration type="frame" class="adjusted"><resolution width="5472" height="3648"/>
   <f>3650.5</f><cx>12.5</cx><cy>-8.25</cy><b1>1.5</b1><k1>-0.02</k1><k2>0.01</k2>
   <k3>-0.001</k3><p1>0.0004</p1><p2>-0.0002</p2></calibration></sensor></sensors>
 <components next_id="1" active_id="0"><component id="0" label="Component 1"/></components>
 <cameras next_id="2" next_group_id="0">
  <camera id="0" sensor_id="0" component_id="0" label="DJI_0001"><transform>{t16}</transform>
  </camera>
  <camera id="1" sensor_id="0" component_id="0" label="DJI_0002"/>
 </cameras>
 <transform><rotation locked="false">{" ".join(repr(float(v)) for v in chunk_R.ravel())}</rotation>
  <translation locked="false">{" ".join(repr(float(v)) for v in chunk_t)}</translation>
  <scale locked="false">{chunk_s!r}</scale></transform>
 <reference>{reference}</reference>
</chunk></document>"""


def test_metashape_local_chunk_known_projection(tmp_path):
    Rcw = cv.quaternion_to_rotation([0.9, 0.1, -0.3, 0.2])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rcw, [1.0, 2.0, 3.0]
    chunk_R = cv.quaternion_to_rotation([0.7, 0.0, 0.0, 0.7])
    p = tmp_path / "cams.xml"
    p.write_text(metashape_xml(T, chunk_R, np.array([10.0, 20.0, 30.0]), 2.0,
                               'LOCAL_CS["Local Coordinates (m)",LOCAL_DATUM["Local Datum",0],'
                               'UNIT["metre",1]]'))
    (tmp_path / "img").mkdir()
    (tmp_path / "img" / "DJI_0001.JPG").write_bytes(b"")
    m = metashape.import_metashape(p, images=tmp_path / "img")
    assert m.skipped == ["DJI_0002"]
    im = m.cameras.images[0]
    assert im.id == "DJI_0001.JPG"
    s = m.cameras.sensors["FC6310 (8.8mm)"]
    assert (s.fx, s.fy) == (3652.0, 3650.5)  # f + b1, f
    assert (s.cx, s.cy) == (2736 + 12.5 - 0.5, 1824 - 8.25 - 0.5)
    assert (s.p1, s.p2) == (-0.0002, 0.0004)
    # a point 4 m in front of the camera, in Metashape's chunk frame, mapped to the world
    x_chunk = Rcw @ np.array([0.3, -0.2, 4.0]) + [1.0, 2.0, 3.0]
    X = 2.0 * chunk_R @ x_chunk + [10.0, 20.0, 30.0]
    x, y = 0.3 / 4.0, -0.2 / 4.0
    r2 = x * x + y * y
    rad = 1 - 0.02 * r2 + 0.01 * r2 ** 2 - 0.001 * r2 ** 3
    xd = x * rad + 0.0004 * (r2 + 2 * x * x) + 2 * -0.0002 * x * y
    yd = y * rad + -0.0002 * (r2 + 2 * y * y) + 2 * 0.0004 * x * y
    expect = [2736 + 12.5 + xd * 3650.5 + xd * 1.5 - 0.5, 1824 - 8.25 + yd * 3650.5 - 0.5]
    got, _ = cv2.projectPoints(X[None], cv2.Rodrigues(im.R)[0], im.t, s.K, s.dist)
    assert np.allclose(got.ravel(), expect, atol=1e-6)


def test_metashape_geocentric_chunk_goes_to_utm(tmp_path):
    # cameras laid out in a local east-north-up frame at Lund, chunk → ECEF
    lat, lon, h = 55.6983, 13.1953, 60.0
    to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    o = np.array(to_ecef.transform(lon, lat, h))
    la, lo = np.radians(lat), np.radians(lon)
    east = np.array([-np.sin(lo), np.cos(lo), 0])
    north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
    up = np.cross(east, north)
    enu_to_ecef = np.column_stack([east, north, up])
    xml_cams = []
    centres = [(0, 0, 50), (40, 0, 50), (0, 60, 55), (30, 30, 52)]
    nadir = np.diag([1.0, -1.0, -1.0])  # camera → ENU: looking down, x east, y south
    for k, c in enumerate(centres):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = nadir, c
        t16 = " ".join(repr(float(v)) for v in T.ravel())
        xml_cams.append(f'<camera id="{k}" sensor_id="0" label="IMG_{k}.jpg">'
                        f'<transform>{t16}</transform></camera>')
    base = metashape_xml(np.eye(4), enu_to_ecef, o, 1.0,
                         'GEOGCS["WGS 84",DATUM["World Geodetic System 1984",SPHEROID["WGS 84",'
                         '6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",'
                         '0.0174532925199433],AUTHORITY["EPSG","4326"]]')
    start = base.index("<cameras")
    end = base.index("</cameras>")
    xml = base[:start] + "<cameras>" + "".join(xml_cams) + base[end:]
    p = tmp_path / "cams.xml"
    p.write_text(xml)
    m = metashape.import_metashape(p)
    assert m.cameras.crs == "EPSG:32633"
    to_utm = Transformer.from_crs("EPSG:4978", "EPSG:32633", always_xy=True)
    for im, c in zip(m.cameras.images, centres, strict=True):
        ecef = enu_to_ecef @ np.array(c, float) + o
        expect = np.array(to_utm.transform(*ecef))
        assert np.allclose(im.center + m.cameras.offset, expect, atol=0.02)
        # looking straight down in the projected frame, within the grid convergence
        view = im.R.T @ [0, 0, 1]
        assert np.degrees(np.arccos(-view[2])) < 0.05


def test_check_cloud_share_in_frame():
    from thermogis.poses.check import check_cloud

    m = synthetic()
    rng = np.random.default_rng(0)
    behind = m.cameras.images[0].center + (m.cameras.images[0].center - [0, 0, 2]) * 3
    pts = np.vstack([m.points, behind + rng.normal(size=(60, 3))])  # half of them far behind cam 0
    rows = check_cloud(m.cameras, pts)
    assert rows[0].in_frame == pytest.approx(0.5)
    assert all(r.in_frame >= 0.5 for r in rows)
