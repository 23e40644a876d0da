"""The analytic image Jacobian of the intersection (core/geometry/sensor_model.offset_jacobian,
core/geometry/camera.Camera.detector_jacobian, core/products/intersect.LinearizedImage.jacobian)
against finite differences on random ground points of the ``mini`` strip, and the one
Gauss-Newton loop shared by intersect_points and intersect_dense."""
import copy
import dataclasses

import numpy as np
import pytest
from geometry_fixtures import binned_dpa_camera
from sim_fixtures import make_mission

from threeline.core.geometry import projection as pj
from threeline.core.geometry.camera import Distortion
from threeline.core.geometry.terrain import EllipsoidalHeightSurface
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.io.measurements_io import Measurements, read_measurements
from threeline.core.products.intersect import LinearizedImage, Rays, intersect_dense, intersect_points
from threeline.core.simulation.measurements import noisy_measurements

DISTORTION = Distortion(k1=-2e-6, k2=3e-10, k3=1e-14, p1=4e-6, p2=-3e-6)


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    """The mini mission (geometry only, the key test_intersect uses), its truth models."""
    folder, _ = make_mission(tmp_path_factory, "intersect_geometry", render_images=False)
    mission = load_mission(folder / "mission.json")
    return {"mission": mission, "crs": mission.mission_crs(), "folder": folder,
            "models": strip_models(mission, folder / "truth" / "calibration.json"),
            "meas": read_measurements(folder / "truth" / "measurements.csv")}


def _ground_points(model, rng, n):
    """n random ground points (m frame) under random nadir pixels, 100..500 m high."""
    lines = rng.uniform(100, model.n_lines - 100, n)
    samples = rng.uniform(0, model.camera.channel("nadir").detectors - 1, n)
    heights = rng.uniform(100, 500, n)
    return np.concatenate([pj.image_to_ground(model, "nadir", lines[i:i + 1], samples[i:i + 1],
                                              EllipsoidalHeightSurface(heights[i], model.frame))[0]
                           for i in range(n)])


@pytest.mark.parametrize("distorted", [False, True])
def test_image_jacobian_matches_finite_differences(mini, distorted):
    model = mini["models"]["strip01"]
    if distorted:
        # principal point off the axis and a Brown distortion: the camera's whole derivative
        model = copy.copy(model)
        model.camera = dataclasses.replace(model.camera, distortion=DISTORTION, principal_point_mm=(0.01, -0.02))
    rng = np.random.default_rng(4)
    X = _ground_points(model, rng, 150)
    step = 1e-4                                      # m: forward difference
    for ch in ("forward", "nadir", "backward"):
        # the search grid projects the points from lines far away, outside the field of
        # view, where the distortion polynomial overflows (offsets NaN, left out by the search)
        with np.errstate(over="ignore", invalid="ignore"):
            lines, _, _ = pj.ground_to_image(model, ch, X)
        ok = np.isfinite(lines)
        assert ok.sum() > 100
        n = int(ok.sum())
        # linearized at the points' image lines (dx(l) = 0): the converged state of every pass
        lin = LinearizedImage({"strip01": model}, np.full(n, "strip01", object), np.full(n, ch, object), lines[ok])
        img, A = lin.jacobian(X[ok])
        np.testing.assert_array_equal(img, lin.image(X[ok]))
        F = np.stack([(lin.image(X[ok] + step * e) - img) / step for e in np.eye(3)], axis=2)
        rel = np.abs(A - F) / np.max(np.abs(A), axis=2, keepdims=True)
        assert rel.max() < 1e-6, (ch, rel.max())
        # about 1 / GSD px per m across track and along track, less in height
        assert 0.2 < np.median(np.abs(A[:, 1, :2]).max(axis=1)) < 0.5


@pytest.mark.parametrize("table", [False, True])
def test_detector_jacobian_matches_finite_differences(table):
    """Ideal focal plane -> (along-track offset, sample) with distortion, principal point
    and a detector table (butted arrays, bent line): the inverse distortion's derivative."""
    cam = binned_dpa_camera(table=table)
    cam.distortion = DISTORTION
    rng = np.random.default_rng(2)
    for ch in cam.channel_names:
        s = rng.uniform(5, 995, 200)
        s = s[np.abs(s - 500) > 0.01]                # not astride the butting joint (a kink)
        x, y = cam.focal_plane(ch, s)
        x = x + rng.uniform(-0.05, 0.05, s.size)      # off the line: dx != 0
        s0, dx0, J = cam.detector_jacobian(ch, x, y)
        s1, dx1 = cam.detector_from_focal_plane(ch, x, y)
        np.testing.assert_array_equal(s0, s1)
        np.testing.assert_array_equal(dx0, dx1)
        h = 1e-6
        for j, (ex, ey) in enumerate(((h, 0.0), (0.0, h))):
            s2, dx2 = cam.detector_from_focal_plane(ch, x + ex, y + ey)
            np.testing.assert_allclose(J[:, 0, j], (dx2 - dx1) / h, rtol=0, atol=1e-6)
            np.testing.assert_allclose(J[:, 1, j], (s2 - s1) / h, rtol=0, atol=1e-6 / cam.pixel_size_mm)
        # the sample moves 1 / pixel per mm across track (the distortion changes scale by < 2 %)
        assert np.allclose(J[:, 1, 1], 1 / cam.pixel_size_mm, rtol=2e-2)


def test_dense_and_point_intersection_share_one_loop(mini):
    """intersect_dense (the DTM's) and intersect_points without blunder test, equal
    weights: the same points and sigmas, and both at the converged least-squares point."""
    m = noisy_measurements(mini["meas"], 0.3, np.random.default_rng(3))
    ids, pidx, count = np.unique(m.ids.astype(str), return_inverse=True, return_counts=True)
    two = count[pidx] >= 2
    m = Measurements(m.ids[two], m.strip[two], m.channel[two], m.line[two], m.sample[two], m.sigma_px[two])
    ids, pidx = np.unique(m.ids.astype(str), return_inverse=True)
    order = np.argsort(pidx, kind="stable")
    res = intersect_points(mini["models"], Rays.from_measurements(m), mini["crs"], blunder_test=False,
                           max_iter=30, tol_m=1e-9)
    assert len(res.ids) == ids.size > 100
    xyz, sigma, rmse, ok = intersect_dense(mini["models"], "strip01", m.channel[order], m.line[order],
                                           m.sample[order], pidx[order], ids.size, 0.3, mini["crs"])
    assert ok.all()
    at = {p: k for k, p in enumerate(res.ids)}
    k = [at[p] for p in ids]
    # the DTM's tolerance (1 mm steps, 5 iterations) against the converged point
    assert np.max(np.abs(xyz - res.xyz[k])) < 1e-4
    # sigma through one m -> CRS Jacobian at the centroid of points 4 km apart (the frames
    # turn by 4e-4 rad): within 1e-3 of intersect_points' per-point propagation
    np.testing.assert_allclose(sigma, res.sigma[k], rtol=1e-3)
    np.testing.assert_allclose(rmse, res.rmse_px[k], rtol=0, atol=1e-5)
    assert 0.05 < np.median(rmse) < 0.35


def test_dense_intersection_takes_one_step_in_its_first_pass(mini, monkeypatch):
    """The DTM's intersection (:func:`intersect_dense`) steps once from the linear
    intersection in its first pass (no convergence check there) and then converges in
    the second: one image evaluation per ray fewer (the mini rays with 0.3 px noise: 2.9
    per ray instead of 3.9; the DTM bench's 2.0 instead of 3.0), and every point
    within 1e-4 m of the point the full first pass gives."""
    m = noisy_measurements(mini["meas"], 0.3, np.random.default_rng(5))
    ids, pidx, count = np.unique(m.ids.astype(str), return_inverse=True, return_counts=True)
    two = count[pidx] >= 2
    ids, pidx = np.unique(m.ids.astype(str)[two], return_inverse=True)
    order = np.argsort(pidx, kind="stable")
    ch, ln, sm = m.channel[two][order], m.line[two][order], m.sample[two][order]
    evaluated = []
    jacobian = LinearizedImage.jacobian

    def counting(self, X, rays=None):
        evaluated.append(self.n if rays is None else rays.size)
        return jacobian(self, X, rays)

    monkeypatch.setattr(LinearizedImage, "jacobian", counting)
    args = (mini["models"], "strip01", ch, ln, sm, pidx[order], ids.size, 0.3, mini["crs"])
    xyz, sigma, rmse, ok = intersect_dense(*args)
    per_ray = sum(evaluated) / ln.size
    evaluated.clear()
    xyz_full, sigma_full, rmse_full, ok_full = intersect_dense(*args, first_pass_steps=None)
    per_ray_full = sum(evaluated) / ln.size
    assert ok.all() and ok_full.all() and ids.size > 100
    assert per_ray_full - per_ray > 0.9, (per_ray, per_ray_full)
    assert np.max(np.abs(xyz - xyz_full)) < 1e-4
    np.testing.assert_allclose(sigma, sigma_full, rtol=1e-4)
    np.testing.assert_allclose(rmse, rmse_full, rtol=0, atol=1e-5)
