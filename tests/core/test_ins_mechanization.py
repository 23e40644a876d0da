"""Strapdown mechanization in e (core/ins/mechanization.py): prefix products, analytic
stationary increments, Schuler oscillation, error-free simulated flight."""
import numpy as np
import pytest

from threeline.core.geodesy.ellipsoid import meridian_radius, prime_vertical_radius
from threeline.core.geodesy.gravity import gravity_ecef, normal_gravity
from threeline.core.ins import mechanization as M
from threeline.core.io.imu_io import ImuRecord
from threeline.core.geometry.rotations import (matrix_to_quaternion, quaternion_multiply,
                                      quaternion_to_rotation_vector, rotation_vector_to_quaternion)

LAT, LON, H = np.radians(48.9), np.radians(8.9), 400.0


def _sequential_product(q):
    out = np.empty_like(q)
    acc = np.array([1.0, 0.0, 0.0, 0.0])
    for i in range(len(q)):
        acc = quaternion_multiply(acc, q[i])
        out[i] = acc
    return out


@pytest.mark.parametrize("n", [1, 7, 300, 2500])
def test_prefix_product_matches_sequential_loop(n):
    rng = np.random.default_rng(n)
    q = rotation_vector_to_quaternion(rng.normal(0, 0.3, (n, 3)))
    ref = _sequential_product(q)
    got = M.cumulative_quaternion_product(q)
    # same rotation (q and -q are one rotation)
    dot = np.abs(np.sum(got * ref, axis=1))
    assert np.max(1.0 - dot) < 1e-13


def _stationary(rph_deg=(1.0, -2.0, 30.0), rate=10.0, duration=7200.0, v0_ned=(0, 0, 0)):
    """Exact increments of a body at rest on the rotating Earth: w_ib^b = C_e^b w_ie,
    f^b = -C_e^b g^e (normal gravity includes the centrifugal term)."""
    s0 = M.NavState.from_geodetic(0.0, LAT, LON, H, v0_ned, np.radians(rph_deg))
    C = s0.R_b_e
    w = C.T @ M.OMEGA_IE
    f = -C.T @ gravity_ecef(LAT, LON, H)
    n = int(duration * rate)
    t = np.arange(n + 1) / rate
    dth = np.tile(w / rate, (n + 1, 1))
    dv = np.tile(f / rate, (n + 1, 1))
    dth[0] = dv[0] = 0.0
    return t, dth, dv, s0


def test_stationary_body_stays_at_rest():
    t, dth, dv, s0 = _stationary(duration=1200.0, rate=50.0)
    sol = M.mechanize(t, dth, dv, s0)
    assert np.max(np.linalg.norm(sol.r - s0.r, axis=1)) < 1e-4
    assert np.max(np.abs(sol.v)) < 1e-6
    dq = quaternion_multiply(sol.q, s0.q * np.array([1, -1, -1, -1]))
    assert np.max(np.linalg.norm(quaternion_to_rotation_vector(dq), axis=1)) < 1e-12


def test_schuler_oscillation_period_and_amplitude():
    """Free inertial for 2 h with an initial north velocity error dv0: the north position
    error oscillates with the Schuler period 2 pi sqrt(R/g) (84.4 min) and amplitude
    dv0 / omega_s (Earth rate adds a slow Foucault modulation, negligible over 2 h)."""
    dv0 = 0.1
    t, dth, dv, s0 = _stationary(rate=10.0, duration=7200.0, v0_ned=(dv0, 0.0, 0.0))
    sol = M.mechanize(t, dth, dv, s0)
    tr = sol.to_trajectory()
    R = np.sqrt(meridian_radius(LAT) * prime_vertical_radius(LAT)) + H
    g = float(normal_gravity(LAT, H))
    w_s = np.sqrt(g / R)
    north = (tr.lat - LAT) * (meridian_radius(LAT) + H)
    # period from the zero crossings of the north error (after t = 0)
    s = np.sign(north[1:])
    cross = np.flatnonzero(np.diff(s) != 0)
    tc = t[1:][cross]
    period = 2.0 * np.mean(np.diff(tc))
    assert abs(period / 60.0 - 84.4) < 0.3
    assert abs(period - 2 * np.pi / w_s) / (2 * np.pi / w_s) < 3e-3
    east = (tr.lon - LON) * (prime_vertical_radius(LAT) + H) * np.cos(LAT)
    # amplitude over the first period: later the unaided vertical channel (unstable,
    # time constant sqrt(R / 2g) = 9.5 min) has diverged by tens of metres and couples in
    first = t < 70 * 60
    amp = np.max(np.hypot(north, east)[first])    # the Foucault rotation moves it to east
    assert abs(amp - dv0 / w_s) / (dv0 / w_s) < 0.01
    # first maximum a quarter period after the start
    assert abs(t[np.argmax(north[: int(60 * 50 * 10)])] - 0.25 * period) < 30.0


def test_rates_form_is_integrated_like_increments():
    t = np.linspace(0, 1, 11)
    w = np.column_stack([t, 2 * t, np.ones_like(t)])
    f = np.column_stack([np.zeros_like(t), t ** 0, -9.8 * np.ones_like(t)])
    tt, dth, dv = M.increments_from_imu(ImuRecord(t, w, f, "rates"))
    assert np.allclose(dth[1:, 0], 0.5 * (t[1:] ** 2 - t[:-1] ** 2))
    assert np.allclose(dth[1:, 2], 0.1) and np.allclose(dv[1:, 2], -0.98)
    assert np.all(dth[0] == 0)


def test_coning_correction_beats_plain_increments():
    """Classical coning: body rate w = (0, a W cos Wt, a W sin Wt), non-commuting rotations;
    reference: the same motion mechanized at 20x the rate."""
    a, W = 0.02, 2 * np.pi * 2.0
    rate, dur = 100.0, 20.0

    def incs(rate):
        t = np.arange(int(dur * rate) + 1) / rate
        t0, t1 = t[:-1], t[1:]
        dth = np.zeros((t.size, 3))
        dth[1:, 1] = a * (np.sin(W * t1) - np.sin(W * t0))
        dth[1:, 2] = -a * (np.cos(W * t1) - np.cos(W * t0))
        return t, dth

    s0 = M.NavState.from_geodetic(0.0, LAT, LON, H, (0, 0, 0), (0, 0, 0))
    errs = {}
    t_f, dth_f = incs(rate * 20)
    q_fine, _ = M.attitude(s0.q, t_f, dth_f[1:])
    for name, use in (("plain", False), ("coning", True)):
        t, dth = incs(rate)
        phi = M.coning_sculling(dth, np.zeros_like(dth))[0] if use else dth
        q, _ = M.attitude(s0.q, t, phi[1:])
        dq = quaternion_multiply(q, q_fine[::20] * np.array([1, -1, -1, -1]))
        errs[name] = np.max(np.linalg.norm(quaternion_to_rotation_vector(dq), axis=1))
    assert errs["coning"] < errs["plain"] / 20


@pytest.fixture(scope="module")
def flight10km():
    from threeline.core.geodesy.local_frame import LocalFrame
    from threeline.core.simulation.flight import straight_line_flight
    from threeline.core.simulation.imu import synthesize_imu
    frame = LocalFrame(LAT, LON, 300.0)
    fl = straight_line_flight(frame, (0.0, 0.0), 60.0, 10000.0, 1500.0, 70.0, seed=3)
    imu = synthesize_imu(fl, 200.0, "perfect", seed=1)
    return fl, imu


def test_error_free_free_inertial_reproduces_10km_flight(flight10km):
    """Perfect increments (exact integrals, coning and sculling not pre-applied) from the
    true initial state: the whole 10 km line within 1 mm and 1e-6 rad, free inertial."""
    fl, imu = flight10km
    st = fl.state(imu.time)
    s0 = M.NavState(imu.time[0], st.pos_e[0], st.vel_e[0], matrix_to_quaternion(st.R_b_e[0]))
    sol = M.mechanize(imu.time, imu.dtheta, imu.dv, s0)
    assert np.max(np.linalg.norm(sol.r - st.pos_e, axis=1)) < 1e-3
    dq = quaternion_multiply(sol.q, matrix_to_quaternion(st.R_b_e) * np.array([1, -1, -1, -1]))
    assert np.max(np.linalg.norm(quaternion_to_rotation_vector(dq), axis=1)) < 1e-6
    # the trajectory conversion: roll/pitch/heading and NED velocity of the truth
    tr = sol.to_trajectory()
    truth = fl.trajectory(imu.time)
    d = (tr.rph - truth.rph + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(d)) < 1e-6
    assert np.max(np.abs(tr.v_ned - truth.v_ned)) < 1e-4
    # without sculling/rotation compensation the error is far larger (the test can fail)
    phi = M.coning_sculling(imu.dtheta, imu.dv)[0]
    q, P = M.attitude(s0.q, imu.time - imu.time[0], phi[1:])
    dvf = M.specific_force_increments(s0.q, imu.time - imu.time[0], P, imu.dv[1:])
    v, r, _ = M.velocity_position(s0.r, s0.v, imu.time - imu.time[0], dvf)
    assert np.max(np.linalg.norm(r - st.pos_e, axis=1)) > 10 * np.max(np.linalg.norm(sol.r - st.pos_e, axis=1))


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="increase"):
        M.increments_from_imu(ImuRecord(np.array([0.0, 0.0, 1.0]), np.zeros((3, 3)), np.zeros((3, 3))))
    s0 = M.NavState.from_geodetic(5.0, LAT, LON, H, (0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="first IMU time"):
        M.mechanize(np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 3)), s0)
