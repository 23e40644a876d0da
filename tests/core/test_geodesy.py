import numpy as np
import pytest
from osgeo import osr

from threeline.core.geodesy import ellipsoid as el
from threeline.core.geodesy.crs import MissionCrs
from threeline.core.geodesy.gravity import normal_gravity
from threeline.core.geodesy.local_frame import LocalFrame


def _osr(src, dst):
    a, b = osr.SpatialReference(), osr.SpatialReference()
    a.ImportFromEPSG(src)
    b.ImportFromEPSG(dst)
    for s in (a, b):
        s.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    return osr.CoordinateTransformation(a, b)


def test_geodetic_to_ecef_agrees_with_osr_to_1mm():
    rng = np.random.default_rng(0)
    lat = rng.uniform(-89, 89, 200)
    lon = rng.uniform(-180, 180, 200)
    h = rng.uniform(-500, 12000, 200)
    ref = np.array(_osr(4979, 4978).TransformPoints(np.column_stack([lon, lat, h]).tolist()))
    ours = el.geodetic_to_ecef(np.radians(lat), np.radians(lon), h)
    assert np.max(np.abs(ours - ref)) < 1e-3
    la, lo, hh = el.ecef_to_geodetic(ref)
    assert np.max(np.abs(np.degrees(la) - lat)) * 111e3 < 1e-3
    assert np.max(np.abs(hh - h)) < 1e-3


def test_ecef_round_trip_micrometre():
    lat, lon = np.radians([0.0, 45.0, 89.999, -60.0]), np.radians([0.0, 10, -170, 100])
    h = np.array([0, 2000, 100, -300.0])
    la, lo, hh = el.ecef_to_geodetic(el.geodetic_to_ecef(lat, lon, h))
    assert np.max(np.abs(hh - h)) < 1e-6
    assert np.max(np.abs(la - lat)) < 1e-12


def test_ned_matrix_hand_derived():
    # at lat 0, lon 0: north = +z, east = +y, down = -x
    R = el.ned_to_ecef_matrix(0.0, 0.0)
    np.testing.assert_allclose(R, [[0, 0, -1], [0, 1, 0], [1, 0, 0]], atol=1e-15)
    # at the north pole (lon 0): down = -z
    np.testing.assert_allclose(el.ned_to_ecef_matrix(np.pi / 2, 0.0)[:, 2], [0, 0, -1], atol=1e-15)


def test_local_frame_enu_axes():
    f = LocalFrame(np.radians(48.93), np.radians(8.95), 250.0)
    np.testing.assert_allclose(f.geodetic_to_m(f.lat0, f.lon0, f.h0), [0, 0, 0], atol=1e-8)
    up = f.geodetic_to_m(f.lat0, f.lon0, f.h0 + 100.0)
    np.testing.assert_allclose(up, [0, 0, 100.0], atol=1e-8)
    east = f.geodetic_to_m(f.lat0, f.lon0 + 1e-5, f.h0)
    assert east[0] > 0 and abs(east[1]) < 1e-3
    # R_n^m at the origin maps north to +y, east to +x, down to -z
    np.testing.assert_allclose(f.R_n_m(f.lat0, f.lon0), [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-15)
    # away from the origin the level frame tilts: down in m gains a horizontal part
    R = f.R_n_m(f.lat0 + np.radians(0.1), f.lon0)
    assert R[1, 2] < -1e-3


def test_mission_crs_to_m_against_osr_utm():
    frame = LocalFrame(np.radians(34.3), np.radians(-118.2), 1000.0)
    crs = MissionCrs("EPSG:32611", frame)
    pts = np.array([[380000.0, 3795000.0, 1500.0], [390000.0, 3800000.0, 300.0]])
    ll = np.array(_osr(32611, 4326).TransformPoints(pts[:, :2].tolist()))
    ref = frame.geodetic_to_m(np.radians(ll[:, 1]), np.radians(ll[:, 0]), pts[:, 2])
    m = crs.crs_to_m(pts)
    assert np.max(np.abs(m - ref)) < 1e-3
    np.testing.assert_allclose(crs.m_to_crs(m), pts, atol=1e-4)


def test_bad_crs_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown CRS"):
        MissionCrs("EPSG:999999")


def test_normal_gravity_values():
    # WGS84 normal gravity: 9.7803253359 at the equator, 9.8321849378 at the pole (h = 0)
    assert normal_gravity(0.0) == pytest.approx(9.7803253359, abs=1e-9)
    assert normal_gravity(np.pi / 2) == pytest.approx(9.8321849378, abs=1e-9)
    # free-air gradient about 3.086e-6 s^-2
    g0, g1 = normal_gravity(np.radians(45), 0.0), normal_gravity(np.radians(45), 1000.0)
    assert (g0 - g1) / 1000.0 == pytest.approx(3.086e-6, rel=2e-3)
