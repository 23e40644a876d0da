"""Analytic Jacobians of the collinearity residuals against central finite differences."""
import numpy as np
import pytest

from threeline.core.adjustment.bundle import AdjustmentSettings, Bundle

from adjustment_synthetic import make_block


def _fd_check(bundle, rel_tol=2e-5):
    geom, params, pts = bundle.geom, bundle.params, bundle.points
    # move away from the a priori values so that every term is exercised
    rng = np.random.default_rng(3)
    for b in params.blocks.values():
        f = b.free
        scale = np.array([1e-3 / 30.0 ** (int(u.split("^")[1]) if "^" in u else 0) if u.startswith("rad")
                          else (1e-2 if u in ("mm", "m") else 1e-6) for u in b.unit])
        b.value[f] += rng.normal(0, 1, f.sum()) * scale[f]
    ev = geom.evaluate(params, pts.X, pts.pidx, jac=True)
    J = ev.J.toarray()
    x0 = params.free_vector()
    for j in range(params.n_free):
        lab = params.free_labels[j]
        u = [b.unit[i] for b in params.blocks.values() for i in range(b.size) if b.free[i]][j]
        h = 1e-7 if u.startswith("rad") else (1e-6 if u in ("mm", "m", "m/s") else 1e-9)
        if u.startswith("rad/s"):
            k = int(u.split("^")[1]) if "^" in u else 1
            h = 1e-7 / 30.0 ** k              # |t - t_ref| reaches ~30 s
        d = np.zeros(params.n_free)
        d[j] = h
        params.apply_step(d)
        rp = geom.evaluate(params, pts.X, pts.pidx, jac=False).res.ravel()
        params.apply_step(-2 * d)
        rm = geom.evaluate(params, pts.X, pts.pidx, jac=False).res.ravel()
        params.apply_step(d)
        fd = (rp - rm) / (2 * h)
        err = np.max(np.abs(fd - J[:, j]))
        assert err <= rel_tol * max(np.max(np.abs(fd)), 1e-9) + 1e-9, (lab, err, np.max(np.abs(fd)))
    np.testing.assert_allclose(params.free_vector(), x0)
    # object points
    for k in range(3):
        X = pts.X.copy()
        X[:, k] += 1e-3
        rp = geom.evaluate(params, X, pts.pidx, jac=False).res
        X[:, k] -= 2e-3
        rm = geom.evaluate(params, X, pts.pidx, jac=False).res
        fd = (rp - rm) / 2e-3
        np.testing.assert_allclose(ev.JX[:, :, k], fd, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("model", ["offset-drift", "orientation-fixes", "polynomial"])
def test_analytic_jacobian_matches_finite_differences(model):
    prob, _ = make_block(seed=0, n_points=25, strips=(("a", 30.0, 0.0), ("b", 210.0, 400.0)))
    st = AdjustmentSettings(attitude_model=model, fix_interval_lines=300, poly_degree=3, gps="offset-drift",
                            estimate_lever_arm=True, self_calibration="full")
    b = Bundle(prob, st)
    assert b.params.n_free > 30
    _fd_check(b)


def test_residuals_vanish_at_the_truth_and_are_line_sample_differences():
    """At the true calibration the noise-free residuals are 0; a shifted point gives the
    (line, sample) differences that ground_to_image gives (first order)."""
    from threeline.core.geometry import projection as pj
    prob, truth = make_block(seed=4, n_points=30, noise_px=0.0, turbulent=False)
    b = Bundle(prob, AdjustmentSettings())
    p = b.params
    p["boresight"].value[:] = truth["boresight"]
    corr = truth["corrections"]["s1"]
    ins, dt = corr.ins, b.models["s1"].t_ref - corr.t_ref
    p["s1.attitude"].value[:] = [ins[a + "0"] + ins[a + "1"] * dt if k == 0 else ins[a + "1"]
                                 for a in "rph" for k in (0, 1)]
    X = np.array([truth["points"][i] for i in b.points.ids])
    ev = b.geom.evaluate(p, X, b.points.pidx, jac=False)
    assert np.max(np.abs(ev.res)) < 1e-5
    # move the points by 2 m: residuals = computed - observed image coordinates
    Xs = X + np.array([2.0, -1.5, 3.0])
    ev = b.geom.evaluate(p, Xs, b.points.pidx, jac=False)
    obs = prob.observations
    model = truth["models"]["s1"]
    for ch in ("forward", "nadir", "backward"):
        m = obs.channel == ch
        lines, samples, fl = pj.ground_to_image(model, ch, Xs[b.points.pidx[m]], line_guess=obs.line[m])
        ok = fl == 0
        dl = lines[ok] - obs.line[m][ok]
        ds = samples[ok] - obs.sample[m][ok]
        assert max(np.max(np.abs(dl)), np.max(np.abs(ds))) > 0.3
        # first order in the shift: most agree to a few per cent (under turbulence the
        # image motion is not constant over a fraction of a line)
        el = np.abs(ev.res[m][ok, 0] - dl)
        es = np.abs(ev.res[m][ok, 1] - ds)
        assert np.mean(el < 0.03 * np.abs(dl) + 0.01) > 0.9
        assert np.mean(es < 0.03 * np.abs(ds) + 0.01) > 0.9
        assert np.median(el) < 0.02 * np.median(np.abs(dl)) + 0.005
