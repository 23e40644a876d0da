"""IMU synthesis: physics against independent derivations, reference integration of the
increments against the true flight, and the statistics of the error models."""
import numpy as np
import pytest

from threeline.core.geodesy.ellipsoid import OMEGA_E
from threeline.core.geodesy.gravity import gravity_ecef, normal_gravity
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.rotations import rz
from threeline.core.simulation import reference_integration as ri
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.imu import body_kinematics, synthesize_imu, true_increments
from threeline.core.simulation.imu_errors import (DEG_H, DEG_SQRT_H, IMU_GRADES, MICRO_G, ImuGrade,
                                                  apply_imu_errors, quantize)

FRAME = LocalFrame(np.radians(48.93), np.radians(8.95), 250.0)
WZ = np.array([0.0, 0.0, OMEGA_E])


@pytest.fixture(scope="module")
def line10km():
    """10 km line at 70 m/s, 2000 m above ground, turbulence and a +-10 deg roll swing."""
    return straight_line_flight(FRAME, (-5000.0, 1000.0), 62.0, 10000.0, 2300.0, 70.0, Turbulence(), seed=21,
                                roll_manoeuvre=10.0)


@pytest.fixture(scope="module")
def perfect10km(line10km):
    return synthesize_imu(line10km, 200.0, "perfect")


@pytest.fixture(scope="module")
def short_flight():
    return straight_line_flight(FRAME, (0.0, 0.0), 200.0, 3000.0, 2300.0, 70.0, Turbulence(), seed=4)


def _richardson(fun, t, h):
    d1 = (fun(t + h) - fun(t - h)) / (2 * h)
    d2 = (fun(t + 2 * h) - fun(t - 2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


def _vee(S):
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


def test_sensed_quantities_from_inertial_frame_differentiation(short_flight):
    """Independent of the e-frame equation: r_i = Rz(W tau) r_e, v_i = Rz(W tau)(v_e + W x r_e)
    differentiated numerically gives f_i = dv_i/dt - gravitation; R_b^i = Rz(W tau) R_b^e
    differentiated numerically gives omega_ib^b."""
    fl = short_flight
    tau = np.linspace(1.0, fl.duration - 1.0, 200) + (fl.t_start - fl.t_ref)

    def v_i(x):
        st = fl.state(x, relative=True)
        return np.einsum("nij,nj->ni", rz(OMEGA_E * x), st.vel_e + np.cross(WZ, st.pos_e))

    def R_b_i(x):
        return rz(OMEGA_E * x) @ fl.state(x, relative=True, geodetic=False).R_b_e

    st = fl.state(tau, relative=True)
    gravitation_e = gravity_ecef(st.lat, st.lon, st.h) + np.cross(WZ, np.cross(WZ, st.pos_e))
    f_i = _richardson(v_i, tau, 2e-3) - np.einsum("nij,nj->ni", rz(OMEGA_E * tau), gravitation_e)
    Rbi = R_b_i(tau)
    f_b_ref = np.einsum("nji,nj->ni", Rbi, f_i)
    w_b_ref = _vee(np.swapaxes(Rbi, -1, -2) @ _richardson(R_b_i, tau, 2e-4))
    w_b, f_b = body_kinematics(fl, tau, relative=True)
    assert np.max(np.abs(f_b - f_b_ref)) < 1e-8
    assert np.max(np.abs(w_b - w_b_ref)) < 1e-11
    # and the terms matter: Coriolis 2 W v ~ 1e-2 m/s^2, Earth rate 7e-5 rad/s
    assert np.max(np.linalg.norm(2 * np.cross(WZ, st.vel_e), axis=1)) > 5e-3
    assert np.max(np.abs(w_b - st.omega_eb_b)) > 5e-5


def test_calm_level_flight_senses_gravity_and_earth_rate():
    fl = straight_line_flight(FRAME, (0.0, 0.0), 90.0, 2000.0, 2300.0, 70.0, Turbulence.none(), seed=0)
    t = fl.epochs(1.0)
    w, f = body_kinematics(fl, t)
    st = fl.state(t)
    g = normal_gravity(st.lat, st.h)
    # f = -g up plus Coriolis / curvature terms of order 2 W v and v^2 / R (1e-2 m/s^2)
    assert np.max(np.abs(np.linalg.norm(f, axis=1) - g)) < 0.02
    assert np.all(f[:, 2] < -9.7)
    assert np.max(np.abs(np.linalg.norm(w, axis=1) - OMEGA_E)) < 2e-5   # + transport rate v/R


def test_quadrature_converged_and_not_trivial(short_flight):
    t = short_flight.epochs(200.0, short_flight.t_start, short_flight.t_start + 20.0)
    g7, a7 = true_increments(short_flight, t, nodes=7)
    g12, a12 = true_increments(short_flight, t, nodes=12, chunk=777)
    g1, a1 = true_increments(short_flight, t, nodes=1)
    assert np.all(g7[0] == 0) and np.all(a7[0] == 0)
    assert np.max(np.abs(g7 - g12)) < 1e-17 and np.max(np.abs(a7 - a12)) < 1e-14
    # the midpoint rule differs by dt^3/24 |x''|: visible, so the comparison could fail
    assert np.max(np.abs(g1 - g7)) > 1e-12 and np.max(np.abs(a1 - a7)) > 1e-9


def test_reference_integration_reproduces_true_flight(line10km, perfect10km):
    """Error-free increments integrated independently (inertial frame) reproduce the true
    trajectory over a 10 km line (183 s): high-order spline method and a classical
    200 Hz second-order strapdown algorithm."""
    imu = perfect10km
    assert imu.time.size == 36572
    st0 = line10km.state(imu.time[:1])
    sol_hi = ri.integrate_spline(imu.time, imu.dtheta, imu.dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
    sol_lo = ri.integrate_increments(imu.time, imu.dtheta, imu.dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
    hi, lo = ri.compare(sol_hi, line10km), ri.compare(sol_lo, line10km)
    # measured: hi 1.0e-7 m, 1.3e-9 m/s, 2e-12 rad; lo 0.78 mm, 8.4e-6 m/s, 3e-11 rad. The
    # classical figure is that algorithm's own truncation (the third-order rotation term
    # |dtheta|^2 |dv| / 6 ~ 2e-10 m/s per step, systematic), not an inconsistency of the data
    assert hi["pos_max_m"] < 1e-5 and hi["vel_max_m_s"] < 1e-7 and hi["att_max_rad"] < 1e-10
    assert lo["pos_max_m"] < 2e-3 and lo["vel_max_m_s"] < 2e-5 and lo["att_max_rad"] < 1e-9
    assert sol_hi.last_change_m < 1e-7


def test_reference_integration_detects_small_inconsistencies(line10km, perfect10km):
    """Negative control: 1 micro-g on one accelerometer or a forgotten Earth rate are seen."""
    imu = perfect10km
    st0 = line10km.state(imu.time[:1])
    dt = 1.0 / 200.0
    dv = imu.dv.copy()
    dv[1:, 0] += 1e-6 * 9.80665 * dt
    sol = ri.integrate_increments(imu.time, imu.dtheta, dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
    err = ri.compare(sol, line10km)["pos_final_m"]
    assert 0.05 < err < 1.0                         # 0.5 * 1e-5 * 183^2 = 0.16 m
    st = line10km.state(imu.time)
    w_ie_b = np.einsum("nji,j->ni", st.R_b_e, WZ)
    sol = ri.integrate_increments(imu.time, imu.dtheta - w_ie_b * dt, imu.dv, st0.pos_e[0], st0.vel_e[0],
                                  st0.R_b_e[0])
    assert ri.compare(sol, line10km)["att_final_rad"] > 5e-3   # 7.3e-5 rad/s * 183 s


def test_rates_form_matches_kinematics_and_increments(short_flight):
    a, b = short_flight.t_start, short_flight.t_start + 10.0
    r = synthesize_imu(short_flight, 200.0, "perfect", t_start=a, t_end=b, kind="rates")
    inc = synthesize_imu(short_flight, 200.0, "perfect", t_start=a, t_end=b)
    w, f = body_kinematics(short_flight, r.time)
    assert np.allclose(r.w, w, rtol=0, atol=1e-15) and np.allclose(r.f, f, rtol=0, atol=1e-12)
    # interval mean of the rate = increment / dt, vs the trapezoid of the samples: O(dt^2)
    mean_w = 0.5 * (r.w[1:] + r.w[:-1])
    assert np.max(np.abs(inc.dtheta[1:] / 0.005 - mean_w)) < 1e-5
    assert np.max(np.abs(inc.dv[1:] / 0.005 - 0.5 * (r.f[1:] + r.f[:-1]))) < 1e-3
    with pytest.raises(AttributeError):
        r.dtheta


def _allan(x_cum, m, tau):
    """Overlapping Allan deviation of a rate from its cumulative integral sampled every
    tau/m (units of x per second)."""
    d = x_cum[2 * m:] - 2 * x_cum[m:-m] + x_cum[:-2 * m]
    return np.sqrt(0.5 * np.mean(d ** 2, axis=0)) / tau


@pytest.mark.parametrize("name", ["navigation", "sagem", "tactical"])
def test_white_noise_gives_the_grade_random_walks(name):
    g = IMU_GRADES[name]
    dt, n = 0.005, 720000                           # one hour at 200 Hz
    zeros = np.zeros((n, 3))
    dth, dv, _ = apply_imu_errors(zeros, zeros, dt, g, np.random.default_rng(1))
    tau = 2.0
    m = int(tau / dt)
    th_cum = np.vstack([np.zeros(3), np.cumsum(dth, axis=0)])
    v_cum = np.vstack([np.zeros(3), np.cumsum(dv, axis=0)])
    # white noise: sigma_A(tau) = N / sqrt(tau) (IEEE Std 952); biases cancel
    arw = _allan(th_cum, m, tau) * np.sqrt(tau) / DEG_SQRT_H
    vrw = _allan(v_cum, m, tau) * np.sqrt(tau) * 60.0
    assert np.all(np.abs(arw / g.gyro_arw_deg_sqrt_h - 1) < 0.10), arw
    assert np.all(np.abs(vrw / g.accel_vrw_m_s_sqrt_h - 1) < 0.10), vrw


def test_sagem_rate_noise_is_005_deg_s_at_200_hz():
    g = IMU_GRADES["sagem"]
    assert abs(g.gyro_arw_deg_sqrt_h - 0.2121) < 1e-4     # 0.05 deg/s / sqrt(200 Hz) in deg/sqrt(h)
    zeros = np.zeros((200000, 3))
    dth, _, r = apply_imu_errors(zeros, zeros, 0.005, g, np.random.default_rng(2))
    rate = dth / 0.005 - r["gyro_bias"] - r["gyro_bias_gm"]
    assert np.all(np.abs(np.degrees(rate.std(axis=0)) / 0.05 - 1) < 0.02)


def test_constant_biases_as_specified():
    g = ImuGrade("bias only", gyro_bias_deg_h=0.5, accel_bias_ug=100.0)
    draws_g, draws_a = [], []
    for seed in range(300):
        dth, dv, r = apply_imu_errors(np.zeros((4, 3)), np.zeros((4, 3)), 0.005, g, np.random.default_rng(seed))
        assert np.allclose(dth, r["gyro_bias"] * 0.005, rtol=0, atol=1e-20)
        assert np.allclose(dv, r["accel_bias"] * 0.005, rtol=0, atol=1e-20)
        draws_g.append(r["gyro_bias"])
        draws_a.append(r["accel_bias"])
    sg = np.std(np.concatenate(draws_g)) / DEG_H
    sa = np.std(np.concatenate(draws_a)) / MICRO_G
    assert abs(sg / 0.5 - 1) < 0.1 and abs(sa / 100.0 - 1) < 0.1
    # the sagem grade: realized biases of the stated order (0.1-1 deg/h, ~100 ug)
    _, _, r = apply_imu_errors(np.zeros((10, 3)), np.zeros((10, 3)), 0.005, "sagem", np.random.default_rng(0))
    assert np.all(np.abs(r["gyro_bias"]) / DEG_H < 2.0) and np.all(np.abs(r["accel_bias"]) / MICRO_G < 400)


def test_bias_instability_is_gauss_markov():
    g = ImuGrade("gm", gyro_bias_instability_deg_h=0.1, gyro_bias_corr_time_s=5.0,
                 accel_bias_instability_ug=10.0)
    n, dt = 400000, 0.005                            # 2000 s = 400 correlation times
    dth, dv, r = apply_imu_errors(np.zeros((n, 3)), np.zeros((n, 3)), dt, g, np.random.default_rng(3))
    b = r["gyro_bias_gm"]
    assert np.allclose(dth, b * dt, atol=1e-20, rtol=0)
    assert np.all(np.abs(b.std(axis=0) / (0.1 * DEG_H) - 1) < 0.15)
    lag = int(5.0 / dt)                              # autocorrelation exp(-1) at one tau
    rho = np.mean(b[lag:] * b[:-lag], axis=0) / np.mean(b * b, axis=0)
    assert np.all(np.abs(rho - np.exp(-1)) < 0.12)
    assert np.all(np.abs(r["accel_bias_gm"].std(axis=0) / (10 * MICRO_G) - 1) < 0.15)


def test_scale_factor_and_misalignment():
    g = ImuGrade("sf", scale_factor_ppm=100.0, misalignment_urad=200.0)
    rng = np.random.default_rng(5)
    x = rng.normal(size=(1000, 3)) * 1e-3
    dth, dv, r = apply_imu_errors(x, x, 0.005, g, np.random.default_rng(6))
    T = np.linalg.lstsq(x, dth, rcond=None)[0].T      # recover the applied transform
    assert np.allclose(T, r["gyro_transform"], atol=1e-12)
    assert np.allclose(np.diag(T) - 1, r["gyro_scale"], atol=1e-7)
    off = T - np.diag(np.diag(T))
    assert 50e-6 < np.std(off[off != 0]) < 400e-6
    assert np.allclose(dv, x @ r["accel_transform"].T, atol=1e-18)


def test_quantization_carry_keeps_the_sum_drop_loses_it():
    q = 1e-5
    rng = np.random.default_rng(7)
    x = np.full((20000, 3), 0.3 * q) + rng.normal(size=(20000, 3)) * 0.05 * q
    yc, r0 = quantize(x, q, carry=True, rng=rng)
    yd, _ = quantize(x, q, carry=False)
    for y in (yc, yd):
        assert np.allclose(y / q, np.round(y / q), atol=1e-9)
    err_c = np.abs(np.cumsum(yc, axis=0) - np.cumsum(x, axis=0))
    assert err_c.max() <= q * (1 + 1e-9)
    err_d = np.abs(np.cumsum(yd, axis=0) - np.cumsum(x, axis=0))
    assert err_d[-1].min() > 1000 * q                 # 0.3 q lost per sample: 6000 q
    # random sub-quantum increments: drop loses ~ q sqrt(n / 12)
    x = rng.uniform(-2 * q, 2 * q, (20000, 3))
    yd, _ = quantize(x, q, carry=False)
    yc, _ = quantize(x, q, carry=True, rng=rng)
    assert np.abs(np.sum(yc - x, axis=0)).max() <= q * (1 + 1e-9)
    assert np.abs(np.sum(yd - x, axis=0)).max() > 3 * q


def test_sagem_faulty_noise_about_three_times_nominal(short_flight):
    """Measured on a turbulent flight: increment error rms ratio faulty / nominal per axis."""
    a, b = short_flight.t_start, short_flight.t_start + 40.0
    nom = synthesize_imu(short_flight, 200.0, "sagem", seed=9, t_start=a, t_end=b)

    def rms(imu, gyro):
        e = (imu.dtheta - imu.dtheta_true) if gyro else (imu.dv - imu.dv_true)
        e = e[1:] - np.mean(e[1:], axis=0)
        return np.sqrt(np.mean(e ** 2, axis=0))
    for name, lo, hi in (("sagem-faulty", 2.7, 3.3), ("sagem-noisy", 2.7, 3.3), ("sagem-faulty-undithered", 2.5, 3.5)):
        bad = synthesize_imu(short_flight, 200.0, name, seed=9, t_start=a, t_end=b)
        rg, ra = rms(bad, True) / rms(nom, True), rms(bad, False) / rms(nom, False)
        assert np.all((rg > lo) & (rg < hi)), (name, rg)
        assert np.all((ra > lo) & (ra < hi)), (name, ra)
        assert bad.grade.quantization_carry == (name == "sagem-noisy")


def _random_walk_per_sqrt_s(x, dt, m):
    """Overlapping Allan-type random-walk coefficient of increments x (n,3) at lag m."""
    c = np.vstack([np.zeros(3), np.cumsum(x, axis=0)])
    d = c[2 * m:] - 2 * c[m:-m] + c[:-2 * m]
    return np.sqrt(np.mean(d ** 2, axis=0) / (2 * m * dt))


def test_dithered_faulty_adc_is_white_undithered_follows_the_signal():
    """The faulty A/D's rounding error, dithered by the zero-sum out-of-band signal, is
    white: on a still signal its random walk is 3x nominal (the 5 ms and 2 s lags
    agree) and its sum follows the truth; undithered it rounds a still signal to
    zero and a slow constant rate is lost entirely."""
    dt, n = 0.005, 120000
    z = np.zeros((n, 3))
    sig = IMU_GRADES["sagem"].gyro_arw
    still, _, _ = apply_imu_errors(z, z, dt, "sagem-faulty", np.random.default_rng(2))
    # remove the bias terms: the rounding and noise are what is measured
    for m in (1, 400):
        rw = _random_walk_per_sqrt_s(still - still.mean(axis=0), dt, m)
        assert np.all(np.abs(rw / (3 * sig) - 1) < 0.1), (m, rw / sig)
    q = IMU_GRADES["sagem-faulty"].gyro_quantum_rad
    slow = np.full((n, 3), 0.2 * q)                   # a steady rate of 0.2 quanta per sample
    y, _ = quantize(slow, q, carry=False, rng=np.random.default_rng(3), oversampling=8, dither=1.0)
    assert np.all(np.abs(y.sum(axis=0) - slow.sum(axis=0)) < 5 * q * np.sqrt(8 * n / 12.0))
    assert np.allclose(y.sum(axis=0) / slow.sum(axis=0), 1.0, atol=0.02)
    yu, _ = quantize(slow, IMU_GRADES["sagem-faulty-undithered"].gyro_quantum_rad, carry=False)
    assert np.all(yu == 0)
    undith, _, _ = apply_imu_errors(z, z, dt, "sagem-faulty-undithered", np.random.default_rng(2))
    assert np.all(_random_walk_per_sqrt_s(undith - undith.mean(axis=0), dt, 400) < 0.05 * sig)


def test_deterministic_and_errors_reported(short_flight):
    a, b = short_flight.t_start, short_flight.t_start + 5.0
    x = synthesize_imu(short_flight, 200.0, "tactical", seed=3, t_start=a, t_end=b)
    y = synthesize_imu(short_flight, 200.0, "tactical", seed=3, t_start=a, t_end=b)
    z = synthesize_imu(short_flight, 200.0, "tactical", seed=4, t_start=a, t_end=b)
    np.testing.assert_allclose(x.dtheta, y.dtheta, rtol=0, atol=1e-15)   # to rounding
    np.testing.assert_allclose(x.dv, y.dv, rtol=0, atol=1e-12)
    assert np.max(np.abs(x.dtheta - z.dtheta)) > 1e-9
    assert np.all(x.dtheta[0] == 0) and np.all(x.dv[0] == 0)
    td = x.truth_dict()
    assert np.allclose(td["gyro_bias_deg_h"], np.asarray(x.errors["gyro_bias"]) / DEG_H)
    with pytest.raises(ValueError, match="unknown IMU grade"):
        synthesize_imu(short_flight, 200.0, "consumer")
    with pytest.raises(ValueError, match=">= 0"):
        ImuGrade("bad", gyro_arw_deg_sqrt_h=-1.0)


def test_written_imu_csv_reads_back(short_flight, tmp_path):
    from threeline.core.io.imu_io import read_imu, write_imu
    a = short_flight.t_start
    imu = synthesize_imu(short_flight, 200.0, "sagem", seed=1, t_start=a, t_end=a + 2.0)
    write_imu(tmp_path / "imu.csv", imu.to_record())
    back = read_imu(tmp_path / "imu.csv")
    assert back.kind == "increments" and not [p for p in back.problems if p.severity == "error"]
    assert np.array_equal(back.time, imu.time) and np.array_equal(back.gyro, imu.dtheta)
    assert np.array_equal(back.accel, imu.dv)


def test_reference_integration_reproduces_turning_flight():
    """The lead-in / lead-out turns (180 deg procedure turn, 25 deg bank, racetrack turn
    out) keep the error-free increments consistent with their true flight: the
    independent high-order inertial-frame integration reproduces it through both turns
    (4.6 m/s^2 centripetal, 3.7 deg/s yaw rate)."""
    fl = straight_line_flight(FRAME, (-1000.0, 0.0), 62.0, 2000.0, 2300.0, 70.0, Turbulence(), seed=21,
                              lead_s=5.0, run_in_s=5.0, lead_turn_deg=180.0)
    imu = synthesize_imu(fl, 200.0, "perfect")
    st0 = fl.state(imu.time[:1])
    sol = ri.integrate_spline(imu.time, imu.dtheta, imu.dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
    err = ri.compare(sol, fl)
    assert err["pos_max_m"] < 1e-5 and err["vel_max_m_s"] < 1e-7 and err["att_max_rad"] < 1e-10
    # negative control: a 1 micro-g accelerometer offset is seen over the same record
    dv = imu.dv.copy()
    dv[1:, 1] += 1e-6 * 9.80665 / 200.0
    bad = ri.compare(ri.integrate_spline(imu.time, imu.dtheta, dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0]), fl)
    assert bad["pos_max_m"] > 100 * err["pos_max_m"]
    st = fl.state(imu.time)
    assert np.max(np.hypot(st.acc_m[:, 0], st.acc_m[:, 1])) > 4.0
