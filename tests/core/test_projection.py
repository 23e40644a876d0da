"""Round trips pixel -> ground -> pixel and the pose model against independent derivations."""
import os

import numpy as np
import pytest

from threeline.core.geometry import projection as pj
from threeline.core.geometry.rotations import rph_to_matrix, boresight_matrix
from threeline.core.geometry.terrain import Dem, HorizontalPlane, TerrainSurface
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.simulation.presets import DATA_DIR
from geometry_fixtures import make_model

DEM_PATH = os.path.join(DATA_DIR, "dem", "bigtujunga.tif")


def _shipped_dem():
    assert os.path.isfile(DEM_PATH), f"the shipped DEM {DEM_PATH} is missing"
    return Dem.open(DEM_PATH)


@pytest.fixture(scope="module")
def terrain():
    dem = _shipped_dem()
    # put the frame origin at the DEM's centre so the strip flies over it
    from threeline.core.geodesy.crs import MissionCrs
    xs, ys = dem.node_coordinates()
    crs = MissionCrs(dem.crs_wkt)
    lat, lon, _ = crs.crs_to_geodetic(xs.mean(), ys.mean(), 0.0)
    frame = LocalFrame(lat[0], lon[0], 1200.0)
    return frame, TerrainSurface(dem, frame)


def _pixels(model, n=400, seed=0):
    rng = np.random.default_rng(seed)
    lines = rng.uniform(0, model.n_lines - 1, n)
    samples = rng.uniform(0, model.camera.channel("nadir").detectors - 1, n)
    return lines, samples


def test_pose_matches_equation_3_by_hand():
    model = make_model(turbulent=True)
    t = model.line_times.time(np.array([1234.5]))
    s = model.interpolator.at(t)
    corr = model.correction
    rph = s.rph + corr.attitude_correction(t)
    R_b_m = s.R_n_m @ rph_to_matrix(*rph.T)
    X_gps = s.pos_m + R_b_m @ model.lever_arm_gps + corr.gps_correction(t)
    X0_ref = X_gps + R_b_m @ (model.lever_arm_camera - model.lever_arm_gps)
    X0, R = model.pose([1234.5])
    np.testing.assert_allclose(X0, X0_ref, atol=1e-9)
    np.testing.assert_allclose(R, R_b_m @ boresight_matrix(*model.boresight), atol=1e-14)


def test_nadir_ray_points_down_and_forward_ray_points_ahead():
    model = make_model(correction=False)
    X0, d = model.rays_m("nadir", [100.0], [499.5])
    assert d[0, 2] < 0
    _, df = model.rays_m("forward", [100.0], [499.5])
    heading = np.radians(30.0)
    ahead = df[0, 0] * np.sin(heading) + df[0, 1] * np.cos(heading)
    assert ahead > 0
    # about 25 deg ahead of the nadir direction
    ang = np.degrees(np.arccos(np.dot(d[0], df[0]) / np.linalg.norm(d[0]) / np.linalg.norm(df[0])))
    assert ang == pytest.approx(25.0, abs=1.0)


@pytest.mark.parametrize("turbulent", [False, True])
@pytest.mark.parametrize("table", [False, True])
def test_round_trip_plane(turbulent, table):
    model = make_model(turbulent=turbulent, table=table)
    plane = HorizontalPlane(-50.0)
    for ch in ("forward", "nadir", "backward"):
        lines, samples = _pixels(model)
        X, ok = pj.image_to_ground(model, ch, lines, samples, plane)
        assert ok.all()
        # a fine bracketing grid finds every crossing, also close double images
        l2, s2, flags = pj.ground_to_image(model, ch, X, coarse_step=1.0)
        inside = flags == 0
        assert inside.mean() > 0.8, pj.describe_flags(int(np.bitwise_or.reduce(flags)))
        assert np.max(np.abs(l2[inside] - lines[inside])) < 1e-6
        assert np.max(np.abs(s2[inside] - samples[inside])) < 1e-6
        # oblique channels at the swath edge can see a point twice under roll: flagged,
        # and the solution nearest a prediction is the original line
        double = (flags & pj.DOUBLE) != 0
        # the only other outcome: a double whose first image falls outside the detectors
        assert np.all((flags == 0) | (flags == pj.DOUBLE) | (flags == pj.DOUBLE | pj.OUTSIDE))
        if double.any():
            l4, s4, f4 = pj.ground_to_image(model, ch, X[double], line_guess=lines[double] + 0.3,
                                            search=True, coarse_step=1.0)
            _assert_true_images(model, ch, l4, X[double], lines[double])
        # Newton from a guess gives the same solution, or says it did not converge (a
        # local minimum of the offset under attitude motion); never a wrong one unflagged
        l3, s3, f3 = pj.ground_to_image(model, ch, X[inside], line_guess=lines[inside] + 2.0)
        assert (f3 == 0).mean() > 0.8
        assert np.max(np.abs(l3[f3 == 0] - lines[inside][f3 == 0])) < 1e-6


@pytest.mark.parametrize("turbulent", [False, True])
def test_round_trip_real_dem(terrain, turbulent):
    frame, surface = terrain
    model = make_model(turbulent=turbulent, frame=frame, height=3600.0)
    for ch in ("forward", "nadir", "backward"):
        lines, samples = _pixels(model, 300, seed=3)
        X, ok = pj.image_to_ground(model, ch, lines, samples, surface)
        assert ok.mean() > 0.95
        # the hit lies on the terrain
        assert np.max(np.abs(X[ok, 2] - surface.height_m(X[ok, 0], X[ok, 1]))) < 1e-4
        l2, s2, flags = pj.ground_to_image(model, ch, X[ok], surface=surface, coarse_step=1.0)
        good = flags == 0
        assert good.mean() > 0.7
        assert np.all(good | ((flags & pj.DOUBLE) != 0))
        assert np.max(np.abs(l2[good] - lines[ok][good])) < 1e-6
        assert np.max(np.abs(s2[good] - samples[ok][good])) < 1e-6
        double = ~good
        if double.any():
            l4, _, _ = pj.ground_to_image(model, ch, X[ok][double], line_guess=lines[ok][double] + 0.3,
                                          search=True, coarse_step=1.0)
            _assert_true_images(model, ch, l4, X[ok][double], lines[ok][double])


def test_dem_surface_is_rigorous_against_crs_round_trip(terrain):
    frame, surface = terrain
    from threeline.core.geodesy.crs import MissionCrs
    crs = MissionCrs(surface.dem.crs_wkt, frame)
    rng = np.random.default_rng(5)
    rows = rng.integers(0, surface.shape[0], 200)
    cols = rng.integers(0, surface.shape[1], 200)
    e = surface.e0 + cols * surface.spacing
    n = surface.n0 + rows * surface.spacing
    u = surface.grid[rows, cols]
    xyz = crs.m_to_crs(np.column_stack([e, n, u]))
    # at the grid's nodes the surface point lies on the DEM: its ellipsoidal height is the DEM's
    assert np.max(np.abs(surface.dem.height_at(xyz[:, 0], xyz[:, 1]) - xyz[:, 2])) < 1e-3


def test_points_outside_or_hidden_are_flagged(terrain):
    frame, surface = terrain
    model = make_model(frame=frame, height=3600.0)
    X0, _ = model.pose([model.n_lines / 2])
    far = X0 + np.array([[20000.0, 0, -3000]])               # far to the side: outside the swath
    _, _, fl = pj.ground_to_image(model, "nadir", far)
    assert fl[0] & (pj.OUTSIDE | pj.NO_SOLUTION)
    # a point inside a mountain is hidden from the forward view
    lines, samples = np.array([350.0]), np.array([500.0])
    X, ok = pj.image_to_ground(model, "forward", lines, samples, surface)
    buried = X - np.array([[0, 0, 200.0]])
    _, _, fl = pj.ground_to_image(model, "forward", buried, surface=surface)
    assert fl[0] & pj.HIDDEN


def test_rays_missing_the_dem_are_reported_not_lost(terrain):
    frame, surface = terrain
    model = make_model(frame=frame, height=3600.0)
    X0, d = model.rays_m("nadir", [100.0, 100.0], [500.0, 500.0])
    d[1] = [1.0, 0.0, 0.01]                                     # upwards: never hits
    X, ok = surface.intersect(X0, d)
    assert ok[0] and not ok[1] and np.isnan(X[1]).all()


def test_double_imaging_is_flagged_and_nearest_solution_returned():
    # pitch oscillation of 3 deg at 0.2 Hz: pitch rate 0.066 rad/s > V/H = 0.035 rad/s
    model = make_model(turbulent=True, pitch_amp_deg=3.0, correction=False)
    lines, samples = _pixels(model, 300, seed=9)
    X, ok = pj.image_to_ground(model, "nadir", lines, samples, HorizontalPlane(0.0))
    l2, s2, flags = pj.ground_to_image(model, "nadir", X, line_guess=lines + 0.3, search=True,
                                       coarse_step=1.0)
    double = (flags & pj.DOUBLE) != 0
    assert double.mean() > 0.2
    good = (flags & ~pj.DOUBLE) == 0
    _assert_true_images(model, "nadir", l2[good], X[good], lines[good])


def _assert_true_images(model, ch, found, X, original):
    """Every solution is an image of its point; most are the one nearest the guess.

    (A touching double image, two roots closer than the bracketing grid, has no sign
    change; the nearest bracketed root is then another true image of the point.)
    """
    dx, _ = pj.along_track_offset(model, ch, found, X)
    assert np.max(np.abs(dx)) < 1e-6
    assert (np.abs(found - original) < 1e-6).mean() > 0.8


def test_the_one_root_solver_against_brentq():
    """illinois (core/geometry/roots.py) on many brackets at once: the roots of
    x^3 - k x - 1 to 1e-12, as scipy's brentq finds them one by one."""
    from scipy.optimize import brentq

    from threeline.core.geometry.roots import illinois

    k = np.linspace(-2.0, 5.0, 40)
    f = lambda x: x ** 3 - k * x - 1.0          # noqa: E731
    a, b = np.full(k.size, 0.5), np.full(k.size, 3.0)
    a = np.where(f(a) * f(b) < 0, a, -3.0)      # a bracket with a sign change for every k
    got = illinois(f, a, f(a), b, f(b), 1e-13, 100)
    want = [brentq(lambda x, kk=kk: x ** 3 - kk * x - 1.0, lo, 3.0, xtol=1e-14) for kk, lo in zip(k, a)]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_the_root_solver_on_the_brackets_not_done_finds_the_same_roots():
    """illinois with ``subset`` (f evaluated only at the brackets still iterating, each
    stopping at its own width): the roots of the full iteration and of brentq, with far
    fewer evaluations where one bracket is slow (a steep cubic among gentle ones)."""
    from scipy.optimize import brentq

    from threeline.core.geometry.roots import illinois

    k = np.concatenate([np.linspace(-2.0, 5.0, 39), [60.0]])
    fk = lambda x, kk: x ** 3 - kk * x - 1.0          # noqa: E731
    a, b = np.full(k.size, -3.0), np.full(k.size, 9.0)
    a = np.where(fk(a, k) * fk(b, k) < 0, a, 0.5)
    evaluated = []

    def f_sub(x, idx):
        evaluated.append(idx.size)
        return fk(x, k[idx])

    got = illinois(f_sub, a, fk(a, k), b, fk(b, k), 1e-12, 100, subset=True)
    full = illinois(lambda x: fk(x, k), a, fk(a, k), b, fk(b, k), 1e-12, 100)
    want = [brentq(lambda x, kk=kk: fk(x, kk), lo, hi, xtol=1e-14) for kk, lo, hi in zip(k, a, b)]
    np.testing.assert_allclose(got, want, atol=1e-10)
    np.testing.assert_allclose(got, full, atol=1e-10)
    assert evaluated[0] == k.size and sum(evaluated) < 0.7 * len(evaluated) * k.size, evaluated


def test_illinois_stops_on_the_secant_step_when_asked():
    """``step_tol``: a bracket of a nearly linear function is done once the secant step
    from its new point is below the tolerance, though its far end never moved: fewer
    evaluations, the root as close."""
    from threeline.core.geometry.roots import illinois
    c = np.linspace(0.1, 0.9, 50)

    def run(step_tol):
        calls = []

        def f(x, k):
            calls.append(k.size)
            return x - c[k] + 1e-3 * x ** 2
        r = illinois(f, np.zeros(50), -c, np.ones(50), 1 - c + 1e-3, 1e-9, 30, subset=True, step_tol=step_tol)
        return r, sum(calls)

    root = (-1 + np.sqrt(1 + 4e-3 * c)) / 2e-3
    r0, n0 = run(False)
    r1, n1 = run(True)
    assert np.abs(r0 - root).max() < 1e-9 and np.abs(r1 - root).max() < 1e-9
    assert n1 < n0, (n1, n0)
