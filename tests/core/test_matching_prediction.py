"""Prediction by direct georeferencing: maps between channels, cached poses, the
fast ray-terrain intersection, search radii and the boresight refinement."""
import numpy as np
import pytest

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.matching.prediction import (ChannelMap, cached_pose_model, intersect_surface, predict,
                                                refine_boresight, search_radius, with_boresight)
from threeline.core.geometry.projection import ground_to_image, image_to_ground
from threeline.core.geometry.terrain import Dem, HorizontalPlane, TerrainSurface
from threeline.core.simulation.presets import DEFAULT_DEM

from geometry_fixtures import make_model


@pytest.fixture(scope="module")
def model():
    return make_model(turbulent=True, n_lines=400, pitch_amp_deg=0.25)


PLANE = HorizontalPlane(1200.0)


def test_predict_reproduces_projection_of_ground_points(model):
    rng = np.random.default_rng(0)
    # ground points seen by the nadir and the forward channel (the end of the strip)
    X, _ = image_to_ground(model, "nadir", rng.uniform(330, 395, 50), rng.uniform(5, 995, 50), PLANE)
    ln, sn, fn = ground_to_image(model, "nadir", X)
    lf, sf, ff = ground_to_image(model, "forward", X)
    ok = (fn == 0) & (ff == 0)
    assert ok.sum() > 10
    p = predict(model, "nadir", ln[ok], sn[ok], model, "forward", PLANE)
    np.testing.assert_allclose(p.position, np.column_stack([lf[ok], sf[ok]]), atol=1e-6)
    # the local affine map is the forward difference of the prediction over ``delta``
    d = 4.0
    p2 = predict(model, "nadir", ln[ok], sn[ok] + d, model, "forward", PLANE)
    np.testing.assert_allclose((p2.position - p.position) / d, p.affine[:, :, 1], atol=1e-6)


def test_cached_pose_model_matches_the_exact_pose(model):
    c = cached_pose_model(model)
    lines = np.linspace(-10, 410, 777)
    X0a, Ra = model.pose(lines)
    X0b, Rb = c.pose(lines)
    assert np.abs(X0a - X0b).max() < 1e-3            # m
    # the fixture's 1.7 Hz roll: a dt^2 / 8 = 3e-6 rad, 0.002 px of its 1.5 mrad pixels
    assert np.abs(Ra - Rb).max() < 1e-5
    # the boresight stays live
    b = model.boresight + np.radians([0.1, 0.0, -0.2])
    np.testing.assert_allclose(with_boresight(c, b).pose(lines)[1], with_boresight(model, b).pose(lines)[1],
                               atol=1e-5)


def test_channel_map_exact_at_integer_lines(model):
    c = cached_pose_model(model)
    cm = ChannelMap(c, "nadir", c, "forward", PLANE, (400, 1000), line_step=2.0, sample_step=16.0)
    rng = np.random.default_rng(1)
    l = np.round(rng.uniform(320, 399, 200))
    s = np.round(rng.uniform(5, 995, 200))
    p = predict(model, "nadir", l, s, model, "forward", PLANE)
    el, es = cm.exact(l, s)
    ok = p.ok & np.isfinite(el)
    assert ok.sum() > 100
    # exact up to the cached poses (see above): 0.01 px
    np.testing.assert_allclose(np.column_stack([el, es])[ok], p.position[ok], atol=1e-2)
    il, is_ = cm(l, s)                                 # the interpolated map: for NCC windows
    # interpolated between nodes 2 lines apart: good to a pixel under this fixture's
    # strong motion -- enough to place the NCC search windows
    assert np.nanmax(np.abs(np.column_stack([il, is_])[ok] - p.position[ok])) < 1.0


def test_intersect_surface_agrees_with_the_marcher():
    frame = LocalFrame(np.radians(34.3), np.radians(-118.15), 800.0)
    dem = Dem.open(DEFAULT_DEM)
    surf = TerrainSurface(dem, frame, bounds_m=(-3000, -3000, 3000, 3000))
    rng = np.random.default_rng(2)
    n = 3000
    O = np.column_stack([rng.uniform(-2000, 2000, n), rng.uniform(-2000, 2000, n), np.full(n, 4000.0)])
    ang = np.radians(rng.uniform(-25, 25, n))
    D = np.column_stack([np.sin(ang), 0.3 * np.sin(ang), -np.cos(ang)])
    Xa, oka = surf.intersect(O, D)
    Xb, okb = intersect_surface(surf, O, D)
    # the marcher loses rays whose bracketing step leaves the grid next to its edge;
    # Newton still finds their hit inside: the only allowed difference
    diff = np.flatnonzero(oka != okb)
    assert diff.size <= 3 and np.all(okb[diff]) and np.all(np.abs(Xb[diff, :2]).max(axis=1) > 3000 - 2 * surf.spacing)
    both = oka & okb
    assert both.sum() > 2850
    assert np.nanmax(np.abs(Xa[both] - Xb[both])) < 1e-3


def test_search_radius_grows_with_the_uncertainty(model):
    l = np.array([350.0, 380.0])
    s = np.array([100.0, 900.0])
    p = predict(model, "nadir", l, s, model, "forward", PLANE)
    r1 = search_radius(model, "nadir", l, s, model, "forward", PLANE, p.position, np.radians(0.1), 0.0, minimum=0)
    r3 = search_radius(model, "nadir", l, s, model, "forward", PLANE, p.position, np.radians(0.3), 0.0, minimum=0)
    np.testing.assert_allclose(r3, 3 * r1, rtol=0.05)
    rh = search_radius(model, "nadir", l, s, model, "forward", PLANE, p.position, 0.0, 30.0, minimum=0)
    # 30 m of height: parallax about 30 m * tan(25 deg) / 3 m GSD
    assert 3.0 < rh.mean() < 7.0


def test_refine_boresight_recovers_a_known_error(model):
    rng = np.random.default_rng(3)
    l = rng.uniform(330, 399, 150).round()
    s = rng.uniform(10, 990, 150).round()
    matches = {}
    for c in ("forward",):
        p = predict(model, "nadir", l, s, model, c, PLANE)
        matches[c] = (p.ok, p.position + rng.normal(0, 0.1, p.position.shape))
    wrong = with_boresight(model, model.boresight + np.radians([0.15, -0.2, 0.3]))
    delta, rms0, rms1, n = refine_boresight(wrong, "nadir", np.column_stack([l, s]), matches, PLANE)
    assert rms0 > 1.0 and rms1 < 0.2 and n > 100
    # on flat ground only the heading error is well determined from one channel pair
    assert abs(np.degrees(wrong.boresight[2] + delta[2] - model.boresight[2])) < 0.02


def test_point_surface_interpolates_ground_points():
    """PointSurface: exact on a tilted plane (the spline's affine part; the
    triangulation inside the points' hull), held within the points' height range
    beyond them (nearest point for the triangulation), and rays hit it where the plane
    says."""
    from threeline.core.matching.prediction import PointSurface
    rng = np.random.default_rng(2)
    en = rng.uniform(-1000, 1000, (60, 2))

    def plane(e, n):
        return 300.0 + 0.05 * e - 0.02 * n

    P = np.column_stack([en, plane(en[:, 0], en[:, 1])])
    e, n = rng.uniform(-500, 500, (2, 200))
    for method in ("tps", "linear"):
        surf = PointSurface(P, spacing=25.0, margin_m=500.0, method=method)
        np.testing.assert_allclose(surf.height_m(e, n), plane(e, n), atol=1e-6)
        O = np.column_stack([e[:20], n[:20], np.full(20, 2500.0)])
        D = np.tile([0.1, 0.05, -1.0], (20, 1))
        X, ok = surf.intersect(O, D)
        assert ok.all()
        np.testing.assert_allclose(X[:, 2], plane(X[:, 0], X[:, 1]), atol=1e-4)
    far = np.array([1400.0]), np.array([-1400.0])             # beyond the hull, above every point
    assert PointSurface(P, spacing=25.0, margin_m=500.0).height_m(*far)[0] == pytest.approx(P[:, 2].max())
    near = PointSurface(P, spacing=25.0, margin_m=500.0, method="linear").height_m(*far)[0]
    assert np.min(np.abs(near - P[:, 2])) < 1e-6
    with pytest.raises(ValueError, match="at least 3"):
        PointSurface(np.zeros((2, 3)))


def test_point_surface_spline_is_smooth_inside_a_matching_window():
    """Scattered heights of smooth terrain: over a 60 m matching window the spline
    surface departs from a quadratic by 2 mm RMS, the triangulation by 5 cm (twenty
    times more: its kinks, which the LSM's curvature terms cannot absorb and which
    become the height bias of tie points without a DEM, bench/eval_tiepoints.py)."""
    from threeline.core.matching.prediction import PointSurface
    rng = np.random.default_rng(5)
    en = rng.uniform(-1500, 1500, (150, 2))

    def terrain(e, n):
        return 80.0 * np.sin(e / 700.0) * np.cos(n / 500.0)

    P = np.column_stack([en, terrain(en[:, 0], en[:, 1])])
    o = np.arange(-30.0, 31.0, 3.0)
    dE, dN = (a.ravel() for a in np.meshgrid(o, o))
    A = np.column_stack([np.ones_like(dE), dE, dN, dE * dE, dE * dN, dN * dN])
    centres = rng.uniform(-1000, 1000, (80, 2))
    out = {}
    for method in ("tps", "linear"):
        surf = PointSurface(P, method=method)
        H = surf.height_m(centres[:, 0, None] + dE, centres[:, 1, None] + dN)       # (80, n)
        coef = np.linalg.lstsq(A, H.T, rcond=None)[0]
        out[method] = np.sqrt(np.mean((A @ coef - H.T) ** 2))
    assert out["tps"] < 0.03, out
    assert out["linear"] > 5 * out["tps"], out


def test_channel_map_on_grid_equals_pointwise_bicubic():
    from threeline.core.matching.prediction import ChannelMap
    cm = ChannelMap.__new__(ChannelMap)                  # a map with analytic node values
    cm.line_step, cm.sample_step = 4.0, 64.0
    cm.node_lines = np.arange(-8, 600, 4.0)
    cm.node_samples = np.arange(-128, 1500, 64.0)
    L, S = np.meshgrid(cm.node_lines, cm.node_samples, indexing="ij")
    cm.tl = L * 1.01 + 3 * np.sin(L / 30) + 0.001 * S
    cm.ts = S * 0.99 + 0.5 * np.cos(L / 17)
    cm.tl[40, 10] = np.nan                               # a failed node
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(-20, 620, 60), rng.uniform(-200, 1600, 60)])
    o = np.arange(-30, 31.0)
    grid = cm.on_grid(p[:, 0, None] + o, p[:, 1, None] + o)
    point = cm(p[:, 0, None, None] + o[:, None], p[:, 1, None, None] + o[None, :])
    for g, q in zip(grid, point):
        assert g.shape == (60, 61, 61)
        np.testing.assert_array_equal(np.isnan(g), np.isnan(q))
        assert np.isnan(g).any() and np.isfinite(g).any()
        np.testing.assert_allclose(g[np.isfinite(g)], q[np.isfinite(q)], rtol=0, atol=1e-9)
