"""Simulator scene: terrain placement, texture mosaic, plates, ground points, CRS maps."""
import numpy as np
import pytest
from osgeo import gdal

from threeline.core.geodesy.crs import MissionCrs
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.simulation.presets import DATA_DIR, dpa_camera, resolve_options
from threeline.core.simulation.scene import (CrsToM, Radiance, choose_control, height_gradient, jittered_points,
                                             place_terrain, terrain_point_of_crs, thin_points)
from threeline.core.simulation.targets import TargetField, plate_centroids
from threeline.core.simulation.texture import TextureMosaic, _fold

DEM = f"{DATA_DIR}/dem/bigtujunga.tif"
PHOTOS = [f"{DATA_DIR}/texture/seneca_IMG_04{k}.jpg" for k in ("47", "50", "52")]


@pytest.fixture(scope="module")
def frame():
    crs = MissionCrs("EPSG:32611")
    lat, lon, _ = crs.crs_to_geodetic(394000.0, 3798000.0, 0.0)
    return LocalFrame(lat[0], lon[0], 300.0)


@pytest.fixture(scope="module")
def terrain(frame):
    return place_terrain(DEM, frame, (-3000, -2000, 3000, 2000), 300.0, 0.5)


def test_terrain_is_the_scaled_dem(frame, terrain):
    dem, surface, info = terrain
    ds = gdal.Open(DEM)
    src = ds.GetRasterBand(1).ReadAsArray().astype(float)
    # the transform h = base + scale (h_dem - h_ref) holds on every node
    np.testing.assert_allclose(dem.array, 300.0 + 0.5 * (src - info["h_ref_m"]))
    # h_ref is the mean DEM height of the mission area: the placed terrain's mean is the base
    assert abs(np.nanmean(surface.grid) - 0.0) < 60.0
    assert surface.u_max - surface.u_min > 100.0
    # the m-frame surface reproduces the placed DEM, read independently through OSR
    rng = np.random.default_rng(0)
    e, n = rng.uniform(-2500, 2500, 200), rng.uniform(-1500, 1500, 200)
    u = surface.height_m(e, n)
    mcrs = MissionCrs(dem.crs_wkt, frame)
    lat, lon, h = frame.m_to_geodetic(np.column_stack([e, n, u]))
    x, y, _ = mcrs.geodetic_to_crs(lat, lon, h)
    # resampling a bilinear 30 m DEM onto a rotated 30 m grid: differences of a few dm
    d = h - dem.height_at(x, y)
    assert np.sqrt(np.mean(d ** 2)) < 1.0 and np.max(np.abs(d)) < 5.0


def test_height_gradient_matches_finite_differences(terrain):
    _, surface, _ = terrain
    rng = np.random.default_rng(1)
    e, n = rng.uniform(-2000, 2000, 500), rng.uniform(-1500, 1500, 500)
    u, ge, gn = height_gradient(surface, e, n)
    np.testing.assert_allclose(u, surface.height_m(e, n), atol=1e-9)
    h = 1e-4
    fe = (surface.height_m(e + h, n) - surface.height_m(e - h, n)) / (2 * h)
    fn = (surface.height_m(e, n + h) - surface.height_m(e, n - h)) / (2 * h)
    np.testing.assert_allclose(ge, fe, atol=1e-6)
    np.testing.assert_allclose(gn, fn, atol=1e-6)
    assert np.isnan(height_gradient(surface, np.array([1e6]), np.array([0.0]))[0]).all()


def test_place_terrain_rejects_area_outside_dem(frame):
    with pytest.raises(ValueError, match="DEM"):
        place_terrain(DEM, frame, (50000, 0, 60000, 1000), 300.0)


def test_texture_mosaic_values_and_mirror_continuity():
    tex = TextureMosaic(PHOTOS, 0.5, rotation_deg=0.0)
    e = np.linspace(-500, 500, 2001)
    rho = tex.sample(e, np.full_like(e, 12.3))
    assert rho.dtype == np.float32 and rho.min() >= 0 and rho.max() <= 1
    assert 0.3 < rho.mean() < 0.55 and rho.std() > 0.02
    # deterministic
    np.testing.assert_array_equal(rho, tex.sample(e, np.full_like(e, 12.3)))
    # mirror folding: pixel coordinates are continuous across the super tile's edges
    for size in (7, tex.width_px):
        x = np.linspace(-3 * size, 3 * size, 100001)
        f = _fold(x, size)
        assert f.min() >= -0.5 and f.max() <= size - 0.5
        assert np.max(np.abs(np.diff(f))) <= np.max(np.diff(x)) + 1e-9
    # the texture is the photo: one photo pixel per 0.5 m, columns east, rows south
    col, row = tex.pixel_coordinates(np.array([0.25, 0.75]), np.array([-0.25, -0.75]))
    np.testing.assert_allclose(col, [0.5, 1.5], atol=1e-6)
    np.testing.assert_allclose(row, [0.5, 1.5], atol=1e-6)
    np.testing.assert_allclose(tex.sample(np.array([0.0, 1.0]), np.array([0.0, 0.0])),
                               tex.tile[0, [0, 2]] / 255.0, atol=1e-6)


def test_plates_are_painted_squares():
    tf = TargetField([[0.0, 0.0], [100.0, 50.0]], 1.0, reflectance=0.95, margin_m=0.5)
    e = np.array([0.0, 0.49, 0.51, -0.49, 100.3, 100.6, 1.2, 40.0])
    n = np.array([0.0, 0.49, 0.0, -0.49, 50.2, 50.0, 0.0, 40.0])
    assert list(tf.plate_index(e, n)) == [0, 0, -1, 0, 1, -1, -1, -1]
    # the surround square (4 x 1 m) of reflectance 0.22 around the plate
    vals = np.full(e.shape, 0.5, np.float32)
    tf.paint(e, n, vals)
    np.testing.assert_allclose(vals, [0.95, 0.95, 0.22, 0.95, 0.95, 0.22, 0.22, 0.5])
    # candidates are a superset of everything painted (with the margin)
    rng = np.random.default_rng(2)
    ee, nn = rng.uniform(-5, 5, 20000), rng.uniform(-5, 5, 20000)
    inside = tf.plate_index(ee, nn, surround=True) >= 0
    assert np.all(tf.candidates(ee, nn)[inside])
    with pytest.raises(ValueError, match="too close"):
        TargetField([[0.0, 0.0], [4.0, 0.0]], 1.0)


def test_radiance_shading_is_one_on_level_ground_and_darker_away_from_the_sun():
    tex = TextureMosaic(PHOTOS, 0.5)
    rad = Radiance(tex, None, sun_azimuth_deg=135.0, sun_elevation_deg=45.0, ambient=0.5)
    s = rad.shading(np.array([0.0, 0.3, -0.3]), np.array([0.0, -0.3, 0.3]))
    assert s[0] == pytest.approx(1.0)
    # a slope facing south-east (towards the sun: terrain falls to the SE) is brighter
    assert s[1] < 1.0 < s[2] or s[2] < 1.0 < s[1]
    e = np.array([np.nan, 0.0])
    assert rad.reflectance(e, np.array([0.0, 0.0]))[0] == 0.0


def test_ground_points_and_control_distribution():
    rng = np.random.default_rng(3)
    rect = ((0.0, 0.0), np.array([1.0, 0.0]), np.array([0.0, -1.0]), (0.0, 4000.0), (-1000.0, 1000.0))
    en, (A, C), box = jittered_points(rng, [rect], 200)
    assert 150 <= len(en) <= 250
    assert np.all((A >= 0) & (A <= 4000) & (C >= -1000) & (C <= 1000))
    d = np.linalg.norm(en[:, None] - en[None], axis=2) + np.eye(len(en)) * 1e9
    assert d.min() > 50.0                      # jittered grid: no two points close together
    ctrl = choose_control((A, C), 6, box)
    assert len(set(ctrl)) == 6
    P = np.column_stack([A, C])[ctrl]
    # four near the corners, two near the middles of the long sides
    corners = np.array([[0, -1000], [4000, 1000], [0, 1000], [4000, -1000], [2000, -1000], [2000, 1000]])
    assert np.all(np.linalg.norm(P - corners, axis=1) < 600)
    with pytest.raises(ValueError):
        choose_control((A, C), len(A) + 1, box)


def test_crs_map_is_exact_and_terrain_points_lie_on_the_surface(frame, terrain):
    dem, surface, _ = terrain
    mcrs = MissionCrs("EPSG:32611", frame)
    box = (391500.0, 3796500.0, 396500.0, 3799500.0)
    cmap = CrsToM(mcrs, box, (0.0, 700.0))
    assert cmap.max_residual_m < 1e-3
    rng = np.random.default_rng(4)
    x, y, h = rng.uniform(box[0], box[2], 300), rng.uniform(box[1], box[3], 300), rng.uniform(0, 700, 300)
    exact = mcrs.crs_to_m(np.column_stack([x, y, h]))
    assert np.max(np.abs(cmap(x, y, h) - exact)) < 2e-3
    P, hh = terrain_point_of_crs(surface, cmap, x, y)
    np.testing.assert_allclose(P[:, 2], surface.height_m(P[:, 0], P[:, 1]), atol=1e-4)
    np.testing.assert_allclose(mcrs.m_to_crs(P)[:, :2], np.column_stack([x, y]), atol=3e-3)


def test_plate_centroid_of_a_synthetic_plate():
    import cv2
    rng = np.random.default_rng(5)
    errs = []
    for _ in range(40):
        l0, s0 = rng.uniform(20, 30, 2)
        # a 3 x 3 px plate on a uniform surround, box-integrated at 1/16 px and blurred
        f = 16
        big = np.full((50 * f, 50 * f), 60.0)
        r = np.arange(50 * f) / f - 0.5 + 0.5 / f
        inside_l = np.abs(r - l0) <= 1.5
        inside_s = np.abs(r - s0) <= 1.5
        big[np.ix_(inside_l, inside_s)] = 230.0
        img = big.reshape(50, f, 50, f).mean(axis=(1, 3))
        img = cv2.GaussianBlur(img, (0, 0), 0.5) + rng.normal(0, 1.0, img.shape)
        cl, cs, ok = plate_centroids(img, [l0 + rng.uniform(-0.4, 0.4)], [s0 + rng.uniform(-0.4, 0.4)], plate_px=3)
        assert ok[0]
        errs.append((cl[0] - l0, cs[0] - s0))
    assert np.max(np.abs(errs)) < 0.05


def test_presets_resolve_every_parameter():
    cfg = resolve_options("mini")
    assert cfg["detectors"] == 1000 and cfg["pixel_mm"] == pytest.approx(0.12)
    assert cfg["gsd_m"] == pytest.approx(3.0) and cfg["plate_size_m"] == pytest.approx(9.0)
    assert cfg["dt_line_s"] == pytest.approx(3.0 / 70.0)
    dpa = resolve_options("dpa")
    assert dpa["detectors"] == 12000 and dpa["n_lines"] == 40000 and dpa["gsd_m"] == pytest.approx(0.25)
    assert dpa["strip_length_m"] == pytest.approx(10000.0) and dpa["swath_m"] == pytest.approx(3000.0)
    assert dpa["n_control"] == 6 and dpa["plate_size_m"] == pytest.approx(1.0)
    block = resolve_options("block", imu_grade="tactical")
    assert block["n_strips"] == 3 and block["roll_manoeuvre_deg"] and block["imu_grade"] == "tactical"
    with pytest.raises(ValueError, match="unknown simulator option"):
        resolve_options("mini", no_such_option=1)
    with pytest.raises(ValueError, match="IMU grade"):
        resolve_options("mini", imu_grade="consumer")
    with pytest.raises(ValueError, match="preset"):
        resolve_options("huge")


def test_dpa_camera_geometry():
    cam = dpa_camera()
    fwd, nad, bwd = (cam.channel(c) for c in ("forward", "nadir", "backward"))
    assert fwd.detectors == 12000 and cam.focal_length_mm == 80.0
    # +-25 deg views: x = f tan 25 deg
    assert fwd.x_mm == pytest.approx(37.305, abs=1e-3) and bwd.x_mm == pytest.approx(-37.305, abs=1e-3)
    x, y = cam.focal_plane("nadir", np.array([0.0, 5999.0, 6000.0, 11999.0]))
    # two butted arrays: the second half shifted by 3 um along and 2 um across
    np.testing.assert_allclose(x, [0, 0, 0.003, 0.003], atol=1e-12)
    np.testing.assert_allclose(y, [-59.995, -0.005, 0.005 + 0.002, 59.995 + 0.002], atol=1e-9)
    mini = dpa_camera(12)
    assert mini.channel("nadir").detectors == 1000
    # same field of view as the full camera
    assert mini.focal_plane("nadir", np.array([999.0]))[1][0] == pytest.approx(59.94 + 0.002, abs=1e-9)


def test_thin_points_keeps_plates_apart():
    rng = np.random.default_rng(6)
    en = rng.uniform(0, 500, (400, 2))
    dmin = TargetField.min_spacing(9.0, 9.0)
    keep = thin_points(en, dmin)
    d = np.linalg.norm(en[keep][:, None] - en[keep][None], axis=2) + np.eye(len(keep)) * 1e9
    assert d.min() >= dmin and len(keep) > 10
    # every dropped point is near a kept one (greedy cover)
    dropped = np.setdiff1d(np.arange(len(en)), keep)
    assert np.all(np.min(np.linalg.norm(en[dropped][:, None] - en[keep][None], axis=2), axis=1) < dmin)
    TargetField(en[keep], 9.0, margin_m=9.0)          # no hash-cell conflict
