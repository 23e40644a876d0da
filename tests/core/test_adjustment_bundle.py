"""Bundle adjustment on synthetic strips: recovery of the truth, separability, datum
defects, agreement with scipy.optimize.least_squares, sigma realism (Monte Carlo)."""
import numpy as np
import pytest

from threeline.core.adjustment.bundle import AdjustmentSettings, Bundle, DatumDefectError

from adjustment_synthetic import effective_attitude_error_deg, make_block

BLOCK = (("n1", 30.0, 0.0), ("s1", 210.0, 0.0), ("n2", 30.0, 900.0))


def _drift_truth(truth, strip):
    return np.array([truth["corrections"][strip].ins[k] for k in ("r1", "p1", "h1")])


def test_noise_free_recovers_the_truth_exactly():
    prob, truth = make_block(seed=1, noise_px=0.0, control_sigma=1e-4)
    # loose offset priors: the a priori pull on p0/h0 (which separate from bp/bk only
    # slightly) would leave residuals at the 1e-3 px level
    res = Bundle(prob, AdjustmentSettings(offset_sigma=(np.radians(10.0),) * 3)).run()
    assert res.converged
    assert res.quality["image_rmse_px"] < 1e-4
    # the effective camera attitude (boresight and INS corrections combined) along the strip
    assert effective_attitude_error_deg(res, truth, "s1") < 2e-5
    pts = res.points
    err = np.array([pts.X[i] - truth["points"][p] for i, p in enumerate(pts.ids)])
    assert np.max(np.abs(err)) < 0.01
    # drifts are determined by the data alone
    v = res.params["s1.attitude"].value
    np.testing.assert_allclose(v[[1, 3, 5]], _drift_truth(truth, "s1"), atol=1e-8)
    # only bw + r0 is observable: the combination is recovered, the split is the prior's
    corr = truth["corrections"]["s1"]
    r0_true = corr.ins["r0"] + corr.ins["r1"] * (res.models["s1"].t_ref - corr.t_ref)
    bw = res.params["boresight"].value[0]
    assert abs((bw + v[0]) - (truth["boresight"][0] + r0_true)) < 1e-7
    und = res.quality["determinability"]["undetermined"]
    assert any(set(d["combination"]) == {"s1.r0", "boresight.bw"} for d in und)


def test_noisy_strip_check_points_and_attitude_within_expectation():
    prob, truth = make_block(seed=2, n_points=200)
    res = Bundle(prob, AdjustmentSettings()).run()
    q = res.quality
    assert 0.8 < q["sigma0"] < 1.2
    gsd = 3.0
    chk = q["check"]
    assert chk["n"] > 150
    # 0.3 px measurements, 3-ray points: object errors about one pixel, image ~ sigma
    assert chk["rmse_image_px"] < 0.5
    assert chk["rmse_planimetry_m"] < 1.0 * gsd and chk["rmse_z_m"] < 1.5 * gsd
    # one binned pixel subtends 0.086 deg: the effective attitude within 0.25 px
    assert effective_attitude_error_deg(res, truth, "s1") < 0.25 * np.degrees(0.12 / 80.0)
    # control point coordinates keep their 2 cm sigma
    assert q["control"]["rmse_x_m"] < 0.05


def test_block_with_attitude_variation_recovers_the_boresight():
    prob, truth = make_block(seed=3, strips=BLOCK, n_points=250, offset_sigma=np.radians(0.01))
    res = Bundle(prob, AdjustmentSettings(offset_sigma=np.radians([0.01, 0.01, 0.01]))).run()
    b = res.params["boresight"]
    err = b.value - truth["boresight"]
    assert np.all(np.abs(err) < 3 * b.posterior_sigma), (np.degrees(err), np.degrees(b.posterior_sigma))
    for s in ("n1", "s1", "n2"):
        assert effective_attitude_error_deg(res, truth, s) < 0.25 * np.degrees(0.12 / 80.0)


def test_datum_defect_is_a_clear_error():
    prob, _ = make_block(seed=4, n_points=40)
    with pytest.raises(DatumDefectError) as exc:
        Bundle(prob, AdjustmentSettings(offset_sigma=(np.inf, np.inf, np.inf))).run()
    assert "boresight.bw" in str(exc.value) and "s1.r0" in str(exc.value)
    # GPS offsets without control: translation defect
    prob.ground.role[:] = "check"
    with pytest.raises(DatumDefectError) as exc:
        Bundle(prob, AdjustmentSettings(gps="offset")).run()
    assert "gps.d0" in str(exc.value)


def test_schur_solution_equals_scipy_least_squares():
    from scipy.optimize import least_squares
    prob, truth = make_block(seed=5, n_points=40)
    b = Bundle(prob, AdjustmentSettings())
    x0 = np.concatenate([b.params.free_vector(), b.points.X.ravel()])
    res = b.run()
    b2 = Bundle(prob, AdjustmentSettings())
    geom, params, pts = b2.geom, b2.params, b2.points
    cols, psig, prior, _ = params.prior_terms()
    ctrl = np.all(np.isfinite(pts.ctrl_sigma), axis=1)
    sig = np.repeat(prob.observations.sigma_px, 2)
    nf = params.n_free

    def fun(x):
        params.apply_step(x[:nf] - params.free_vector())
        X = x[nf:].reshape(-1, 3)
        r = geom.evaluate(params, X, pts.pidx, jac=False).res.ravel() / sig
        rc = ((X[ctrl] - pts.ctrl_xyz[ctrl]) / pts.ctrl_sigma[ctrl]).ravel()
        rp = (x[:nf][cols] - prior) / psig
        return np.concatenate([r, rc, rp])

    sol = least_squares(fun, x0, method="trf", x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    mine = np.concatenate([res.params.free_vector(), res.points.X.ravel()])
    sd = np.concatenate([res.quality["param_sigma"], res.quality["point_sigma"].ravel()])
    # same solution: differences far below the standard deviations
    assert np.max(np.abs(sol.x - mine) / sd) < 1e-4


def test_monte_carlo_sigmas_are_realistic():
    """Normalized errors (estimate - truth) / sigma of the drifts over seeds: std ~ 1."""
    z = []
    for seed in range(12):
        prob, truth = make_block(seed=100 + seed, n_points=80)
        res = Bundle(prob, AdjustmentSettings()).run()
        blk = res.params["s1.attitude"]
        idx = [1, 3, 5]
        z += list((blk.value[idx] - _drift_truth(truth, "s1")) / blk.posterior_sigma[idx])
    s = float(np.sqrt(np.mean(np.square(z))))
    assert 0.7 < s < 1.3, s


def test_monte_carlo_boresight_sigmas_in_a_block():
    """Block with opposite directions and attitude variation, per-strip offsets drawn
    with the a priori sigma: boresight errors / reported sigmas have RMS ~ 1 (30 %)."""
    z = []
    for seed in range(10):
        prob, truth = make_block(seed=200 + seed, strips=BLOCK, n_points=90, offset_sigma=np.radians(0.01))
        res = Bundle(prob, AdjustmentSettings(offset_sigma=(np.radians(0.01),) * 3)).run()
        b = res.params["boresight"]
        z += list((b.value - truth["boresight"]) / b.posterior_sigma)
    z = np.asarray(z)
    assert np.all(np.abs(z) < 4.0)
    s = float(np.sqrt(np.mean(z ** 2)))
    assert 0.7 < s < 1.3, (s, z)


@pytest.mark.parametrize("model", ["offset-drift", "orientation-fixes"])
def test_dense_and_sparse_normal_equations_agree(monkeypatch, model):
    import threeline.core.adjustment.bundle as bundle_mod
    prob, _ = make_block(seed=12, n_points=60)
    st = dict(attitude_model=model, fix_interval_lines=300)
    a = Bundle(prob, AdjustmentSettings(**st)).run()
    monkeypatch.setattr(bundle_mod, "DENSE_LIMIT", 0)
    b = Bundle(prob, AdjustmentSettings(**st)).run()
    np.testing.assert_allclose(a.params.free_vector(), b.params.free_vector(), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.points.X, b.points.X, atol=1e-7)
    np.testing.assert_allclose(a.quality["param_sigma"], b.quality["param_sigma"], rtol=1e-7)
    assert a.quality["sigma0"] == pytest.approx(b.quality["sigma0"], rel=1e-9)


def test_orientation_fixes_weighted_by_the_trajectory_sigmas():
    """fix_sigma_from_trajectory: each fix's a priori sigma is the trajectory's own
    sigma_roll/pitch/heading at the fix's time (floored); without sigma columns the
    default fix_sigma stays. The adjusted fixes are no less certain than their priors,
    and tighter priors give tighter fixes."""
    prob, _ = make_block(seed=12, n_points=60)
    s = prob.strips["s1"]
    tr = s.trajectory
    ramp = np.radians(np.linspace(0.001, 0.004, tr.time.size))
    tr.sigmas = {"sigma_roll": ramp, "sigma_pitch": np.full(tr.time.size, np.radians(0.002)),
                 "sigma_heading": np.full(tr.time.size, np.radians(1e-6))}
    st = AdjustmentSettings(attitude_model="orientation-fixes", fix_interval_lines=300,
                            fix_sigma_from_trajectory=True)
    b = Bundle(prob, st)
    m = b.models["s1"]
    K = m.n_coef
    prior = b.params[b.blocks["attitude"]["s1"]].sigma.reshape(3, K)
    tk = m.coefficient_times()
    np.testing.assert_allclose(prior[0], np.interp(tk, tr.time, ramp), rtol=1e-12)
    np.testing.assert_allclose(prior[1], np.radians(0.002))
    np.testing.assert_allclose(prior[2], st.fix_sigma_floor)            # floored
    tight = b.run()
    sd_t = tight.quality["param_sigma"]
    loose = Bundle(prob, AdjustmentSettings(attitude_model="orientation-fixes", fix_interval_lines=300)).run()
    assert np.allclose(loose.params[loose.blocks["attitude"]["s1"]].sigma, st.fix_sigma)
    labels = tight.params.labels_of_columns()
    fix_cols = [i for i, lab in enumerate(labels) if ".fix" in lab]
    assert len(fix_cols) == 3 * K
    sig_t = np.array([sd_t[i] for i in fix_cols]).reshape(3, K)
    assert np.all(sig_t <= prior * (1 + 1e-9))
    sd_l = loose.quality["param_sigma"]
    sig_l = np.array([sd_l[i] for i in fix_cols]).reshape(3, K)
    assert np.median(sig_t[0]) < 0.5 * np.median(sig_l[0])
    # no sigma columns: the default prior
    tr.sigmas = {}
    b2 = Bundle(prob, st)
    assert np.allclose(b2.params[b2.blocks["attitude"]["s1"]].sigma, st.fix_sigma)
