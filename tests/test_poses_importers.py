"""Importers and exporters: real OpenSfM data, and hand-written files with known projections."""

from __future__ import annotations

import re
from pathlib import Path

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


# --- Metashape georeferencing (issue 12, item 10) ---------------------------------------------
# A chunk in CH1903+/LV95 as Metashape writes it: the transform goes to the geocentric frame of
# the chunk datum (Bessel 1841), computed here by the closed formula, independently of pyproj.

BESSEL_A, BESSEL_INV_F = 6377397.155, 299.1528128
LV95_WKT = (
    'PROJCS["CH1903+ / LV95",GEOGCS["CH1903+",DATUM["CH1903+",SPHEROID["Bessel 1841",'
    '6377397.155,299.1528128,AUTHORITY["EPSG","7004"]],TOWGS84[674.374,15.056,405.346,0,0,0,0],'
    'AUTHORITY["EPSG","6150"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",'
    '0.01745329251994328,AUTHORITY["EPSG","9102"]],AUTHORITY["EPSG","4150"]],PROJECTION['
    '"Hotine_Oblique_Mercator_Azimuth_Center",AUTHORITY["EPSG","9815"]],PARAMETER['
    '"latitude_of_center",46.95240555555556],PARAMETER["longitude_of_center",7.439583333333333],'
    'PARAMETER["azimuth",90],PARAMETER["rectified_grid_angle",90],PARAMETER["scale_factor",1],'
    'PARAMETER["false_easting",2600000],PARAMETER["false_northing",1200000],UNIT["metre",1,'
    'AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","2056"]]')
# a vertical CRS whose geoid grid PROJ does not have: what made pyproj raise "Input is not a
# transformation" from inside the importer
LV95_LN02_GRID_WKT = (
    f'COMPD_CS["CH1903+ / LV95 + LN02 height",{LV95_WKT},VERT_CS["LN02 height",VERT_DATUM['
    '"Landesnivellement 1902",2005,EXTENSION["PROJ4_GRIDS","chgeo2004_htrans_LN02.gtx"],'
    'AUTHORITY["EPSG","5127"]],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","5728"]]]')
# the same without a grid: PROJ passes heights through as they are ("ballpark" vertical)
LV95_LN02_WKT = LV95_LN02_GRID_WKT.replace(
    'EXTENSION["PROJ4_GRIDS","chgeo2004_htrans_LN02.gtx"],', "")
E0, N0, H0 = 2683500.0, 1247800.0, 480.0  # LV95 origin of the synthetic survey (Zurich)
CAM_ENU = [(0.0, 0.0, 60.0), (50.0, 0.0, 60.0), (0.0, 70.0, 62.0), (40.0, 40.0, 61.0)]


def bessel_ecef(lon, lat, h):
    """Geocentric coordinates on Bessel 1841 (the standard closed formula)."""
    f = 1.0 / BESSEL_INV_F
    e2 = f * (2 - f)
    lo, la = np.radians(lon), np.radians(lat)
    n = BESSEL_A / np.sqrt(1 - e2 * np.sin(la) ** 2)
    return np.array([(n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo),
                     (n * (1 - e2) + h) * np.sin(la)])


def lv95_survey():
    """ENU → Bessel ECEF at (E0, N0, H0), and the cameras' ENU positions (cameras placed at
    the LV95 positions :func:`expected_lv95`: east, north and height offsets CAM_ENU)."""
    to_geog = Transformer.from_crs("EPSG:2056", "EPSG:4150", always_xy=True)
    lon, lat = to_geog.transform(E0, N0)
    lo, la = np.radians(lon), np.radians(lat)
    east = np.array([-np.sin(lo), np.cos(lo), 0.0])
    north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
    enu = np.column_stack([east, north, np.cross(east, north)])
    o = bessel_ecef(lon, lat, H0)
    cams = [enu.T @ (bessel_ecef(*to_geog.transform(E, N), h) - o) for E, N, h in expected_lv95()]
    return enu, o, cams


def sim_xml(R, t, s):
    return (f'<transform><rotation locked="true">{" ".join(repr(float(v)) for v in R.ravel())}'
            f'</rotation><translation locked="true">{" ".join(repr(float(v)) for v in t)}'
            f'</translation><scale locked="true">{float(s)!r}</scale></transform>')


def chunk_xml(cams_internal, component=None, chunk=None, reference=None, labels=None):
    """A Metashape camera export (<document><chunk>) of nadir cameras at internal positions."""
    cams = []
    for k, c in enumerate(cams_internal):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = np.diag([1.0, -1.0, -1.0]), c
        label = labels[k] if labels else f"DJI_{k:04d}.JPG"
        cams.append(f'<camera id="{k}" sensor_id="0" component_id="0" label="{label}"><transform>'
                    f'{" ".join(repr(float(v)) for v in T.ravel())}</transform></camera>')
    comp = sim_xml(*component) if component is not None else ""
    chk = sim_xml(*chunk) if chunk is not None else ""
    ref = f"<reference>{reference}</reference>" if reference is not None else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<document version="1.4.0"><chunk label="Chunk 1" enabled="true">
 <sensors next_id="1"><sensor id="0" label="XT2 (19mm)" type="frame">
  <resolution width="640" height="512"/><calibration type="frame" class="adjusted">
  <resolution width="640" height="512"/><f>1130.5</f><cx>2.5</cx><cy>-1.25</cy></calibration>
 </sensor></sensors>
 <components next_id="1" active_id="0"><component id="0" label="Component 1">{comp}</component>
 </components>
 <cameras next_id="{len(cams)}" next_group_id="0">{"".join(cams)}</cameras>
 {chk}{ref}
</chunk></document>"""


def expected_lv95(h_offset=0.0):
    return np.array([(E0 + e, N0 + n, H0 + u + h_offset) for e, n, u in CAM_ENU])


def centres(m):
    return np.array([im.center + m.cameras.offset for im in m.cameras.images])


def test_metashape_chunk_transform_is_geocentric_on_chunk_datum_not_wgs84(tmp_path):
    """(c): the chunk transform's geocentric frame is the chunk datum's (Bessel), not WGS 84."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, chunk=(enu, o, 1.0),
                           reference=LV95_WKT))
    m = metashape.import_metashape(p)
    assert m.cameras.crs == "EPSG:2056" and m.warnings == []
    assert np.abs(centres(m) - expected_lv95()).max() < 0.005
    # read as WGS 84 geocentric the same numbers land hundreds of metres away (the defect)
    wgs = np.array(Transformer.from_crs("EPSG:4978", "EPSG:2056", always_xy=True).transform(*o))
    print("WGS 84 reading off by", wgs - [E0, N0, H0])
    assert np.linalg.norm(wgs - [E0, N0, H0]) > 500
    view = m.cameras.images[0].R.T @ [0, 0, 1]
    assert np.degrees(np.arccos(-view[2])) < 0.05  # nadir stays nadir in LV95


def test_metashape_component_transform_equal_to_chunk_is_not_applied_twice(tmp_path):
    """(b): Metashape ≥ 1.7 repeats the component transform as the chunk transform."""
    enu, o, cam_enu = lv95_survey()
    s = 2.5  # internal units: 2.5 m each
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml([c / s for c in cam_enu], component=(enu, o, s),
                           chunk=(enu, o, s), reference=LV95_WKT))
    m = metashape.import_metashape(p)
    assert np.abs(centres(m) - expected_lv95()).max() < 0.01


def test_metashape_component_transform_relative_to_chunk(tmp_path):
    """(b): a component transform relative to the chunk (world = chunk · component · camera)."""
    enu, o, cam_enu = lv95_survey()
    a = np.radians(30.0)
    Rk = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    tk, sk = np.array([5.0, -6.0, 7.0]), 2.0
    internal = [Rk.T @ (c - tk) / sk for c in cam_enu]  # component⁻¹ · ENU
    cams = chunk_xml(internal, component=(Rk, tk, sk), chunk=(enu, o, 1.0), reference=LV95_WKT)
    # the camera rotations must go through the component too: rotate them back
    p = tmp_path / "cams.xml"
    p.write_text(cams)
    m = metashape.import_metashape(p)
    assert np.abs(centres(m) - expected_lv95()).max() < 0.01
    view = m.cameras.images[0].R.T @ [0, 0, 1]  # nadir rotated about the vertical: still nadir
    assert np.degrees(np.arccos(-view[2])) < 0.05


def test_metashape_compound_crs_with_missing_geoid_grid_is_one_line_error(tmp_path):
    """(a): the chunk CRS text that crashed with pyproj's ProjError is refused in one line."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, component=(enu, o, 1.0),
                           chunk=(enu, o, 1.0), reference=LV95_LN02_GRID_WKT))
    with pytest.raises(FormatError, match="PROJ cannot transform") as e:
        metashape.import_metashape(p)
    assert "\n" not in str(e.value) and "--crs" in str(e.value)
    # with a horizontal --crs it is accepted: heights stay ellipsoidal (Bessel)
    m = metashape.import_metashape(p, crs="EPSG:2056")
    assert m.cameras.crs == "EPSG:2056"
    assert np.abs(centres(m) - expected_lv95()).max() < 0.01
    # the same refusal through the CLI: exit 2, one line, nothing written
    from click.testing import CliRunner

    from thermogis.cli import main

    out = tmp_path / "cameras.json"
    r = CliRunner().invoke(main, ["poses", "import", str(p), "--format", "metashape",
                                  "--out", str(out)])
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {p}: PROJ cannot transform")
    assert "Traceback" not in r.output and not out.exists()


def test_metashape_unreadable_crs_text_is_one_line_error(tmp_path):
    """(a): a reference PROJ cannot parse at all is refused as a FormatError, not a CRSError."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, chunk=(enu, o, 1.0),
                           reference='PROJCS["nonsense",GEOGCS[]]'))
    with pytest.raises(FormatError, match="coordinate system cannot be read"):
        metashape.import_metashape(p)


def test_metashape_geocentric_component_without_chunk_transform_or_crs_is_refused(tmp_path):
    """(d): a component transform but no chunk transform nor CRS no longer imports silently."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, component=(enu, o, 1.0)))
    with pytest.raises(FormatError, match="geocentric .* names no coordinate system"):
        metashape.import_metashape(p)
    m = metashape.import_metashape(p, crs="EPSG:2056")  # the user says which CRS it is
    assert m.cameras.crs == "EPSG:2056"
    assert np.abs(centres(m) - expected_lv95()).max() < 0.01
    assert len(m.warnings) == 1 and "datum of --crs" in m.warnings[0]
    from click.testing import CliRunner

    from thermogis.cli import main

    out = tmp_path / "cameras.json"
    r = CliRunner().invoke(main, ["poses", "import", str(p), "--format", "metashape",
                                  "--out", str(out), "--crs", "EPSG:2056"])
    assert r.exit_code == 0 and out.exists()
    assert f"warning: {p}: the file names no coordinate system" in r.output


def test_metashape_geographic_chunk_not_georeferenced_stays_local_with_warning(tmp_path):
    """A chunk naming WGS 84 whose transform is not geocentric (photos aligned, no GPS)."""
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml([np.array(c) for c in CAM_ENU], chunk=(np.eye(3), np.zeros(3), 1.0),
                           reference="EPSG:4326"))
    m = metashape.import_metashape(p)
    assert m.cameras.crs is None and "not georeferenced" in m.warnings[0]
    assert np.allclose(centres(m), CAM_ENU)


def test_metashape_labels_with_folders_and_repeated_file_names_stay_distinct(tmp_path):
    """Real exports label cameras nadir/102MEDIA/DJI_0002.JPG and oblique/202MEDIA/DJI_0002.JPG."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    labels = ["nadir/101MEDIA/DJI_0002.JPG", "oblique/202MEDIA/DJI_0002.JPG", "a/DJI_0003.JPG",
              "a/DJI_0004.JPG"]
    p.write_text(chunk_xml(cam_enu, chunk=(enu, o, 1.0),
                           reference=LV95_WKT, labels=labels))
    m = metashape.import_metashape(p, images=tmp_path / "img")
    assert [im.id for im in m.cameras.images] == labels
    assert m.cameras.images[1].path == str(tmp_path / "img" / labels[1])


# --- real exports in tests/data ---------------------------------------------------------------

DATA = Path(__file__).resolve().parent / "data"


def test_metashape_real_m3m_export_refuses_b2_k4_in_one_line():
    p = DATA / "metashape-geograypher" / "m3m_portion.xml"
    with pytest.raises(FormatError, match="uses b2, k4") as e:
        metashape.import_metashape(p)
    assert "\n" not in str(e.value)


def test_metashape_real_m3m_component_transform_alone_lands_on_its_rtk_reference(tmp_path):
    """The real Metashape 2.0 export: component transform, no chunk transform, no CRS (d)."""
    text = (DATA / "metashape-geograypher" / "m3m_portion.xml").read_text()
    # b2 (skew) and k4 have no Brown–Conrady counterpart: drop them, nothing else changed
    text = re.sub(r"<b2>[^<]*</b2>|<k4>[^<]*</k4>", "", text)
    p = tmp_path / "m3m.xml"
    p.write_text(text)
    with pytest.raises(FormatError, match="geocentric .* names no coordinate system"):
        metashape.import_metashape(p)
    m = metashape.import_metashape(p, crs="EPSG:32610")
    assert m.cameras.crs == "EPSG:32610" and len(m.cameras.images) == 1
    im = m.cameras.images[0]
    assert im.id == "000001-01_00001.JPG"
    s = m.cameras.sensors["M3M (12.29mm)"]
    assert s.fx == pytest.approx(3705.4728792737214 + 0.5262024073)
    assert s.cx == pytest.approx(2640 + 11.6738523909 - 0.5)
    assert (s.k1, s.p1, s.p2) == (-0.0919367147, 0.0001164035, -0.0003134847)
    # the camera's own reference (lon, lat, ellipsoidal height), from the same file
    ref = Transformer.from_crs("EPSG:4979", "EPSG:32610", always_xy=True).transform(
        -120.417985477, 39.411917469999999, 2420.1089999999999)
    d = np.array(ref) - (im.center + m.cameras.offset)
    print("M3M camera − its reference:", d)
    assert np.linalg.norm(d[:2]) < 0.1 and abs(d[2]) < 0.1
    # nadir (the file's camera z axis points down within 1°)
    assert np.degrees(np.arccos(-(im.R.T @ [0, 0, 1])[2])) < 1.0


def test_colmap_real_binary_model_reprojects_to_colmaps_own_point_errors(shared_data):
    """A real COLMAP model (tests/data/colmap-berlin): our errors equal COLMAP's stored ones."""
    d = DATA / "colmap-berlin" / "sparse" / "0"
    m = colmap.import_colmap(d, images=shared_data / "sfm" / "opensfm-berlin" / "images")
    assert [im.id for im in m.cameras.images] == ["01.jpg", "02.jpg", "03.jpg"]
    assert len(m.points) == 149 and len(m.observations) == 415
    s = m.cameras.sensors[next(iter(m.cameras.sensors))]
    assert (s.width, s.height, s.fx, s.cx, s.cy) == (3264, 2448, 3075.8421777965627, 1631.5,
                                                     1223.5)
    assert s.k1 == 0.1534069997344003
    err = reprojection_errors(m)  # through the Rust core
    per_point = np.bincount(m.observations[:, 0], err) / np.bincount(m.observations[:, 0])
    stored = colmap.read_model(d).points.error  # COLMAP's own per-point mean errors
    assert np.abs(per_point - stored).max() < 1e-9
    assert per_point.mean() == pytest.approx(0.943325, abs=1e-6)  # COLMAP's summary
    # gauge-free cross-check against OpenSfM's own reconstruction of the same images
    o = opensfm.import_opensfm(shared_data / "sfm" / "opensfm-berlin" /
                               "reconstruction_example.json")
    oc = {im.id: im for im in o.cameras.images}
    cc = {im.id: im for im in m.cameras.images}
    for a, b in (("01.jpg", "02.jpg"), ("02.jpg", "03.jpg"), ("01.jpg", "03.jpg")):
        assert rotation_angle_deg(oc[a].R @ oc[b].R.T, cc[a].R @ cc[b].R.T) < 1.0


def cc_block(srs_definition: str) -> str:
    return f"""<?xml version="1.0" encoding="utf-8"?>
<BlocksExchange version="3.2"><SpatialReferenceSystems><SRS><Id>2</Id><Name>s</Name>
 <Definition>{srs_definition}</Definition></SRS></SpatialReferenceSystems>
 <Block><Name>Block_1 - AT</Name><SRSId>2</SRSId><Photogroups><Photogroup><Name>Photogroup 1</Name>
  <ImageDimensions><Width>4856</Width><Height>3640</Height></ImageDimensions>
  <CameraModelType>Perspective</CameraModelType><FocalLength>9.9</FocalLength>
  <SensorSize>13.2</SensorSize><CameraOrientation>XRightYDown</CameraOrientation>
  <PrincipalPoint><x>2406.36</x><y>1856.42</y></PrincipalPoint>
  <Photo><Id>0</Id><ImagePath>D:/CC/DJI_0001.jpg</ImagePath><Pose><Rotation><M_00>1</M_00>
   <M_01>0</M_01><M_02>0</M_02><M_10>0</M_10><M_11>-1</M_11><M_12>0</M_12><M_20>0</M_20>
   <M_21>0</M_21><M_22>-1</M_22></Rotation><Center><x>29.935</x><y>4.364</y><z>127.39</z>
   </Center></Pose></Photo></Photogroup></Photogroups></Block></BlocksExchange>"""


def test_contextcapture_enu_block_is_local_not_a_bogus_crs(tmp_path):
    """ContextCapture writes ENU blocks as ``ENU:lat,lon``, which is no CRS a reader accepts."""
    p = tmp_path / "block.xml"
    p.write_text(cc_block("ENU:39.97523,-83.00678"))
    m = contextcapture.import_contextcapture(p)
    assert m.cameras.crs is None
    assert len(m.warnings) == 1 and "East-North-Up" in m.warnings[0]
    assert np.allclose(m.cameras.images[0].center, [29.935, 4.364, 127.39])


def test_contextcapture_geographic_block_is_refused_not_read_as_metres(tmp_path):
    p = tmp_path / "block.xml"
    p.write_text(cc_block("EPSG:4326+5773"))
    with pytest.raises(FormatError, match="not projected") as e:
        contextcapture.import_contextcapture(p)
    assert str(e.value).startswith(f"{p}: ")
    p.write_text(cc_block("EPSG:32617+5773"))  # projected + a vertical datum: kept as written
    assert contextcapture.import_contextcapture(p).cameras.crs == "EPSG:32617+5773"


def test_metashape_chunk_transform_off_the_earth_is_refused(tmp_path):
    """Composing two geocentric transforms put cameras 7.2e7 m out: such a file is refused."""
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, chunk=(enu, 12.0 * o, 1.0), reference=LV95_WKT))
    with pytest.raises(FormatError, match="km from the Earth's surface"):
        metashape.import_metashape(p)


def test_colmap_real_model_written_as_text_by_colmap_reads_the_same(tmp_path):
    """COLMAP's own text writer (pycolmap) on the real model: text and binary readers agree."""
    pycolmap = pytest.importorskip("pycolmap")
    d = DATA / "colmap-berlin" / "sparse" / "0"
    rec = pycolmap.Reconstruction(str(d))
    (tmp_path / "txt").mkdir()
    rec.write_text(str(tmp_path / "txt"))
    a, b = colmap.import_colmap(d), colmap.import_colmap(tmp_path / "txt")
    same_cameras(a.cameras, b.cameras)
    def rows(m):  # each observation: its point, image and pixel (point order may differ)
        r = np.column_stack([m.points[m.observations[:, 0]], m.observations[:, 1], m.uv])
        return r[np.lexsort(r.T[::-1])]

    assert len(a.observations) == len(b.observations) == 415
    assert np.abs(rows(a) - rows(b)).max() < 1e-9


def test_metashape_compound_crs_without_geoid_model_warns_heights_are_ellipsoidal(tmp_path):
    enu, o, cam_enu = lv95_survey()
    p = tmp_path / "cams.xml"
    p.write_text(chunk_xml(cam_enu, chunk=(enu, o, 1.0), reference=LV95_LN02_WKT))
    m = metashape.import_metashape(p)
    assert np.abs(centres(m) - expected_lv95()).max() < 0.005
    assert m.cameras.crs == "EPSG:2056"  # not labelled LN02: the heights are not LN02
    assert len(m.warnings) == 1 and "heights written are ellipsoidal" in m.warnings[0]
