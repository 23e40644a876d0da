"""True flights of the simulator: analytic derivatives, attitude rates, trajectory output."""
import numpy as np
import pytest

from threeline.core.geodesy.ellipsoid import ned_to_ecef_matrix
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.rotations import rph_to_matrix
from threeline.core.simulation.flight import (Manoeuvre, SineSum, Turbulence, euler_rates_to_body_rate,
                                              straight_line_flight)
from threeline.core.geometry.trajectory import TrajectoryInterpolator

FRAME = LocalFrame(np.radians(34.30), np.radians(-118.20), 1200.0)


@pytest.fixture(scope="module")
def flight():
    return straight_line_flight(FRAME, (-3000.0, 2000.0), 30.0, 6000.0, 3200.0, 70.0, Turbulence(), seed=7,
                                roll_manoeuvre=10.0)


def _richardson(fun, t, h):
    """4th-order central difference of fun at t (Richardson on steps h, 2h)."""
    d1 = (fun(t + h) - fun(t - h)) / (2 * h)
    d2 = (fun(t + 2 * h) - fun(t - 2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


def _sample_times(fl, n=400, seed=0):
    """Random times relative to fl.t_ref (absolute GPS times would cost 6e-11 s of
    resolution, too coarse for millisecond differences)."""
    return np.sort(np.random.default_rng(seed).uniform(fl.t_start + 1, fl.t_end - 1, n)) - fl.t_ref


def test_sine_sum_derivatives_match_differences():
    s = SineSum([1.0, 0.3], [2.0, 7.0], [0.1, 1.0])
    t = np.linspace(0, 3, 50)
    for k in range(3):
        num = _richardson(lambda x: s(x, k), t, 1e-3)
        assert np.max(np.abs(num - s(t, k + 1))) < 1e-8 * 7 ** (k + 1)


def _assert_m_frame_derivatives(fl, t, h=2e-3):
    """Velocity and acceleration in m are the Richardson derivatives of position and
    velocity (h = 2 ms: truncation h^4 |x^(5)| / 30 ~ 1e-9 for gusts up to 2 Hz,
    round-off 1e-11). Returns the state at t."""
    st = fl.state(t, relative=True)
    v_num = _richardson(lambda x: fl.state(x, relative=True, geodetic=False).pos_m, t, h)
    a_num = _richardson(lambda x: fl.state(x, relative=True, geodetic=False).vel_m, t, h)
    assert np.max(np.abs(v_num - st.vel_m)) < 1e-8
    assert np.max(np.abs(a_num - st.acc_m)) < 1e-8
    return st


def test_velocity_and_acceleration_are_derivatives_of_position(flight):
    t = _sample_times(flight)
    st = _assert_m_frame_derivatives(flight, t)
    h = 2e-3
    # e frame: ECEF coordinates of 6e6 m limit the difference to round-off eps*|r|/h ~ 3e-7
    v_num = _richardson(lambda x: flight.state(x, relative=True, geodetic=False).pos_e, t, h)
    a_num = _richardson(lambda x: flight.state(x, relative=True, geodetic=False).vel_e, t, h)
    assert np.max(np.abs(v_num - st.vel_e)) < 2e-6
    assert np.max(np.abs(a_num - st.acc_e)) < 1e-8
    # plain central differences converge at second order (error ratio ~4 when h halves)
    def err(h):
        d = (flight.state(t + h, relative=True, geodetic=False).vel_m
             - flight.state(t - h, relative=True, geodetic=False).vel_m) / (2 * h)
        return np.max(np.abs(d - st.acc_m))
    e1, e2 = err(0.2), err(0.1)
    assert 3.5 < e1 / e2 < 4.5


def test_body_rate_is_derivative_of_attitude(flight):
    t = _sample_times(flight, 300, 1)
    st = flight.state(t, relative=True)
    dR = _richardson(lambda x: flight.state(x, relative=True, geodetic=False).R_b_e, t, 2e-4)
    S = np.swapaxes(st.R_b_e, -1, -2) @ dR          # R_e^b dR_b^e/dt = [omega_eb^b x]
    assert np.max(np.abs(S + np.swapaxes(S, -1, -2))) < 1e-9       # skew
    w_num = np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=1)
    assert np.max(np.abs(w_num - st.omega_eb_b)) < 1e-10
    wd_num = _richardson(lambda x: flight.state(x, relative=True, geodetic=False).omega_eb_b, t, 2e-4)
    assert np.max(np.abs(wd_num - st.omega_dot_eb_b)) < 1e-10
    # the rates are not trivially small: the test could fail
    assert np.max(np.abs(st.omega_eb_b)) > np.radians(1.0)


def test_euler_rate_matrix_against_composed_rotation():
    rng = np.random.default_rng(3)
    ang = rng.uniform(-0.5, 0.5, (20, 3))
    rate = rng.uniform(-0.2, 0.2, (20, 3))
    h = 1e-5

    def R(a):
        return rph_to_matrix(a[:, 0], a[:, 1], a[:, 2])

    dR = (R(ang + h * rate) - R(ang - h * rate)) / (2 * h)
    S = np.swapaxes(R(ang), -1, -2) @ dR
    w, _ = euler_rates_to_body_rate(ang, rate)
    assert np.allclose(np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], 1), w, atol=1e-9)


def test_trajectory_round_trips_through_interpolator(flight):
    t = flight.epochs(200.0, flight.t_line_start, flight.t_line_start + 30.0)
    tr = flight.trajectory(t)
    interp = TrajectoryInterpolator(tr, FRAME)
    # at the samples and halfway between them
    tq = np.concatenate([t, 0.5 * (t[1:] + t[:-1])])
    s = interp.at(tq)
    st = flight.state(tq)
    dpos = np.linalg.norm(s.pos_m - st.pos_m, axis=1)
    assert dpos[:t.size].max() < 1e-6
    assert dpos.max() < 1e-4                                    # sub-mm between samples
    assert np.max(np.abs(s.v_m - st.vel_m)) < 1e-3
    R_b_m = s.R_n_m @ s.R_b_n
    dR = np.swapaxes(st.R_b_m, -1, -2) @ R_b_m
    ang = np.linalg.norm(np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], 1), axis=1)
    assert ang[:t.size].max() < 1e-10
    # slerp assumes a constant rate over 5 ms: error about h^2/8 |omega_dot|
    bound = 0.005 ** 2 / 8 * np.max(np.linalg.norm(st.omega_dot_eb_b, axis=1))
    assert ang.max() < 1.5 * bound and ang.max() < 1e-6


def test_long_trajectory_evaluated_in_blocks_is_seamless(flight):
    t = np.linspace(flight.t_start, flight.t_end, 40000)
    tr = flight.trajectory(t)
    part = flight.trajectory(t[32760:32780])                   # across the internal block edge
    for name in ("lat", "lon", "h", "v_ned", "rph"):
        assert np.allclose(getattr(tr, name)[32760:32780], getattr(part, name), rtol=0, atol=1e-12)


def test_trajectory_angles_are_relative_to_local_level(flight):
    tr = flight.trajectory(flight.epochs(1.0))
    st = flight.state(tr.time)
    # independent: R_b^e = R_n^e R_b^n with R_n^e from the geodetic position
    R_b_e = ned_to_ecef_matrix(tr.lat, tr.lon) @ rph_to_matrix(tr.rph[:, 0], tr.rph[:, 1], tr.rph[:, 2])
    assert np.max(np.abs(R_b_e - st.R_b_e)) < 1e-12
    v_e = np.einsum("nij,nj->ni", ned_to_ecef_matrix(tr.lat, tr.lon), tr.v_ned)
    assert np.max(np.abs(v_e - st.vel_e)) < 1e-9


def test_calm_flight_is_straight_level_at_constant_ellipsoidal_height():
    fl = straight_line_flight(FRAME, (-5000.0, -1000.0), 75.0, 10000.0, 2500.0, 60.0, Turbulence.none(), seed=1)
    t = fl.epochs(5.0)
    st = fl.state(t)
    assert np.max(np.abs(st.h - 2500.0)) < 1e-4               # tangent plane drops 7.8 m at 10 km
    assert np.ptp(st.pos_m[:, 2]) > 1.0
    hd = np.radians(75.0)
    cross = st.pos_m[:, 0] * np.cos(hd) - st.pos_m[:, 1] * np.sin(hd)
    assert np.ptp(cross) < 1e-9
    assert np.allclose(np.hypot(st.vel_m[:, 0], st.vel_m[:, 1]), 60.0, atol=1e-9)
    assert np.max(np.abs(st.omega_eb_b)) == 0.0
    # positions: imaged line starts at start_en_m at t_line_start
    p = fl.state([fl.t_line_start, fl.t_line_end]).pos_m
    assert np.allclose(p[0, :2], (-5000.0, -1000.0), atol=1e-9)
    assert np.isclose(np.linalg.norm(p[1, :2] - p[0, :2]), 10000.0, atol=1e-6)
    assert np.isclose(fl.t_end - fl.t_start, 10000.0 / 60.0 + 40.0)
    # heading vs n follows the track (velocity direction) at every epoch
    tr = fl.trajectory(t)
    assert np.allclose(np.arctan2(tr.v_ned[:, 1], tr.v_ned[:, 0]), tr.rph[:, 2], atol=1e-9)


def test_turbulence_statistics_and_rates(flight):
    fl = straight_line_flight(FRAME, (0.0, 0.0), 0.0, 20000.0, 2000.0, 70.0, Turbulence(), seed=11)
    t = fl.epochs(20.0)
    st = fl.state(t)
    ang = np.degrees(st.euler)
    assert 0.7 < np.std(ang[:, 0]) / 1.5 < 1.4
    assert 0.6 < np.std(ang[:, 1]) / 0.5 < 1.5
    assert abs(np.mean(ang[:, 2]) - 3.0) < 1.0                  # crab angle
    pitch_rate = np.abs(np.degrees(st.omega_eb_b[:, 1]))
    v_over_h = np.degrees(70.0 / 2000.0)
    # pitch rate << V/H most of the time (a point is imaged twice only if it exceeds V/H)
    assert np.sqrt(np.mean(pitch_rate ** 2)) < 0.25 * v_over_h
    assert np.mean(pitch_rate > 0.5 * v_over_h) < 0.05
    assert pitch_rate.max() < v_over_h
    cross = st.pos_m[:, 0]
    assert 0.5 < np.std(cross) < 10.0
    assert np.max(np.linalg.norm(st.acc_m, axis=1)) < 3.0      # no unrealistic accelerations


def test_manoeuvre_inside_line_only(flight):
    calm = straight_line_flight(FRAME, (0.0, 0.0), 30.0, 6000.0, 3200.0, 70.0, Turbulence.none(), seed=2,
                                roll_manoeuvre=Manoeuvre("roll", 10.0, 20.0))
    t = calm.epochs(50.0)
    st = calm.state(t)
    roll = np.degrees(st.euler[:, 0])
    mid = calm.t_line_start + 0.5 * (calm.t_line_end - calm.t_line_start)
    assert np.isclose(roll.max(), 10.0, atol=0.01) and np.isclose(roll.min(), -10.0, atol=0.01)
    assert np.all(roll[np.abs(t - mid) >= 10.0] == 0.0)
    assert np.all(np.abs(t[np.abs(roll) > 9.9] - mid) < 10.0)
    hold = straight_line_flight(FRAME, (0.0, 0.0), 30.0, 6000.0, 3200.0, 70.0, Turbulence.none(), seed=2,
                                manoeuvres=[Manoeuvre("pitch", 3.0, 10.0, centre_s=20.0, shape="hold")])
    p = np.degrees(hold.state(t).euler[:, 1])
    assert np.isclose(p.max(), 3.0, atol=0.01) and p.min() >= 0.0


def test_deterministic_per_seed():
    a = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=5)
    b = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=5)
    c = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=6)
    t = a.epochs(10.0)
    # same seed, same flight to rounding (BLAS may differ in the last bit)
    np.testing.assert_allclose(a.state(t).pos_e, b.state(t).pos_e, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.state(t).R_b_e, b.state(t).R_b_e, rtol=0, atol=1e-14)
    assert np.max(np.abs(a.state(t).pos_m - c.state(t).pos_m)) > 0.1


def test_epochs_are_integer_multiples_and_bad_input():
    fl = straight_line_flight(FRAME, (0, 0), 10.0, 1000.0, 2000.0, 70.0, Turbulence.none(), seed=0,
                              t0=302400.0037)
    e = fl.epochs(200.0)
    assert np.allclose(e * 200.0, np.round(e * 200.0), atol=1e-6, rtol=0)
    assert e[0] >= fl.t_start and e[-1] <= fl.t_end
    with pytest.raises(ValueError, match="outside the flight"):
        fl.epochs(200.0, fl.t_start - 1.0)
    with pytest.raises(ValueError):
        straight_line_flight(FRAME, (0, 0), 10.0, 1000.0, 2000.0, -70.0)
    with pytest.raises(ValueError, match="axis"):
        Manoeuvre("heave")
    with pytest.raises(ValueError, match="roll_deg"):
        Turbulence(roll_deg=-1.0)
    with pytest.raises(ValueError, match="band"):
        Turbulence(f_min_hz=3.0)


# --------------------------------------------------------------------------- lead-in / lead-out turns
@pytest.fixture(scope="module")
def turning():
    """2 km line with a 180 deg right procedure turn before and a racetrack turn after,
    default turbulence and a roll swing inside the line."""
    return straight_line_flight(FRAME, (-3000.0, 2000.0), 30.0, 2000.0, 3200.0, 70.0, Turbulence(), seed=7,
                                roll_manoeuvre=10.0, lead_turn_deg=180.0, turn_bank_deg=25.0, run_in_s=15.0)


def _turn_sample_times(fl, n=400, seed=0):
    """Random times plus times inside every roll-in / roll-out (where the profile's
    higher derivatives live), relative to t_ref."""
    t = list(np.random.default_rng(seed).uniform(fl.t_start + 1, fl.t_end - 1, n))
    for a, b in fl.metadata["turns"]["intervals"]:
        r = fl.metadata["turns"]["roll_s"]
        for lo in (a, b - r):
            t.extend(np.linspace(lo + 0.01, lo + r - 0.01, 25))
    return np.sort(np.asarray(t)) - fl.t_ref


def test_turn_derivatives_match_differences(turning):
    fl = turning
    t = _turn_sample_times(fl)
    st = _assert_m_frame_derivatives(fl, t)
    dR = _richardson(lambda x: fl.state(x, relative=True, geodetic=False).R_b_e, t, 2e-4)
    S = np.swapaxes(st.R_b_e, -1, -2) @ dR
    w_num = np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=1)
    assert np.max(np.abs(w_num - st.omega_eb_b)) < 1e-10
    wd_num = _richardson(lambda x: fl.state(x, relative=True, geodetic=False).omega_eb_b, t, 2e-4)
    assert np.max(np.abs(wd_num - st.omega_dot_eb_b)) < 1e-10
    # the turn is really there: yaw rate of 3.7 deg/s, centripetal 4.6 m/s^2
    assert np.max(np.abs(st.omega_eb_b[:, 2])) > np.radians(3.0)
    assert np.max(np.hypot(st.acc_m[:, 0], st.acc_m[:, 1])) > 4.0


def test_turn_geometry_is_a_coordinated_turn_onto_the_line():
    """Calm air: the track turns by 180 deg at the rate g tan(bank) / V, the bank
    satisfies tan(phi) = V chi' / g at every epoch (no lateral specific force: the
    body y axis is perpendicular to a - g), the imaged line starts at start_en_m with
    the line's heading after run_in_s of straight flight, the smooth roll-in keeps
    the rates continuous, and the height stays at the constant ellipsoidal height."""
    from threeline.core.geodesy.gravity import gravity_ecef, normal_gravity
    fl = straight_line_flight(FRAME, (-5000.0, -1000.0), 75.0, 5000.0, 2500.0, 60.0, Turbulence.none(), seed=1,
                              lead_turn_deg=180.0, turn_bank_deg=30.0, turn_roll_s=6.0, run_in_s=25.0,
                              turn_side=-1)
    meta = fl.metadata["turns"]
    g = normal_gravity(FRAME.lat0, 2500.0)
    assert np.isclose(np.radians(meta["turn_rate_deg_s"]), g * np.tan(np.radians(30.0)) / 60.0)
    t = fl.epochs(20.0)
    st = fl.state(t)
    tr = fl.trajectory(t)
    track = np.arctan2(tr.v_ned[:, 1], tr.v_ned[:, 0])
    hd = np.radians(75.0)
    # before the turn: the reciprocal track; line: the line's direction (left turn)
    before = t < meta["intervals"][0][0]
    on_line = (t >= fl.t_line_start - 25.0) & (t <= fl.t_line_end + 25.0)
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi      # noqa: E731
    assert np.max(np.abs(wrap(track[before] - hd - np.pi))) < 2e-3       # convergence ~1e-3 rad
    assert np.max(np.abs(wrap(track[on_line] - hd))) < 2e-3
    p = fl.state([fl.t_line_start, fl.t_line_end]).pos_m
    assert np.allclose(p[0, :2], (-5000.0, -1000.0), atol=1e-6)
    assert np.isclose(np.linalg.norm(p[1, :2] - p[0, :2]), 5000.0, atol=1e-6)
    # coordinated: specific force has no component along the body y axis
    lat, lon, h = st.lat, st.lon, st.h
    # specific force relative to the rotating Earth (normal gravity holds the centrifugal
    # term; the Coriolis term 2 w_ie x v, 1e-3 of g, is below the tolerance)
    f_e = st.acc_e - gravity_ecef(lat, lon, h)
    f_b = np.einsum("nji,nj->ni", st.R_b_e, f_e)
    in_turn = np.abs(np.degrees(st.euler[:, 0])) > 1.0
    assert in_turn.sum() > 100
    assert np.max(np.abs(f_b[in_turn, 1]) / np.linalg.norm(f_b[in_turn], axis=1)) < 2e-3
    bank = np.degrees(np.abs(st.euler[:, 0]))
    assert np.isclose(bank.max(), 30.0, atol=1e-6) and bank[before].max() == 0.0
    assert np.all(st.euler[in_turn, 0] < 0)                               # left turn: left wing down
    assert np.max(np.abs(st.h - 2500.0)) < 1e-4
    assert fl.height_fit_residual_m < 1e-4
    # smooth roll-in: roll rate continuous and bounded (2.7 bank / roll_s peak)
    tt = fl.epochs(200.0)
    w = fl.state(tt, geodetic=False).omega_eb_b
    assert np.max(np.abs(np.diff(w, axis=0))) < 0.002
    assert np.degrees(np.max(np.abs(w[:, 0]))) < 2.7 * 30.0 / 6.0 * 1.05
    # flight record: lead_s straight + turn + run-in + line + run-out + turn + lead_s
    turn_s = meta["intervals"][0][1] - meta["intervals"][0][0]
    assert np.isclose(turn_s, np.pi / np.radians(meta["turn_rate_deg_s"]) + 6.0)
    assert np.isclose(fl.t_end - fl.t_start, 2 * 20.0 + 2 * 25.0 + 2 * turn_s + 5000.0 / 60.0)


def test_turn_default_off_and_bad_turn_input():
    a = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=5)
    b = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=5, lead_turn_deg=0.0)
    t = a.epochs(10.0)
    np.testing.assert_allclose(a.state(t).pos_e, b.state(t).pos_e, rtol=0, atol=1e-8)
    assert "turns" not in a.metadata
    # only a lead-out turn
    c = straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, Turbulence(), seed=5, lead_turn_deg=0.0,
                             lead_out_turn_deg=90.0)
    assert np.isclose(c.t_line_start - c.t_start, 20.0 + 20.0)
    assert c.t_end - c.t_line_end > 40.0
    with pytest.raises(ValueError, match="turn_roll_s"):
        straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, lead_turn_deg=10.0, turn_roll_s=8.0)
    with pytest.raises(ValueError, match="turn_bank_deg"):
        straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, lead_turn_deg=180.0, turn_bank_deg=75.0)
    with pytest.raises(ValueError, match="turn_side"):
        straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, lead_turn_deg=180.0, turn_side=0)
    with pytest.raises(ValueError, match="turn angles"):
        straight_line_flight(FRAME, (0, 0), 10.0, 3000.0, 2000.0, 70.0, lead_turn_deg=-5.0)
