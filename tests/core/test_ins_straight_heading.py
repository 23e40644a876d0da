"""Heading on a straight line (issue 15): the observability bound of core/ins/observability
against analytic limits, and the filter on the issue's record (a calm run-in into a 150 s
turbulent straight line, navigation grade, 2 Hz 1 cm GPS) against that bound and the
simulator's truth."""
import numpy as np
import pytest

from threeline.core.geodesy.ellipsoid import OMEGA_E, meridian_radius, prime_vertical_radius
from threeline.core.ins.imu_models import ImuErrorModel
from threeline.core.ins.integration import integrate_strip
from threeline.core.ins.observability import record_heading_sigma, straight_heading_sigma
from threeline.core.simulation.flight import Turbulence
from threeline.core.simulation.ins_scenarios import quiet_run_in_line

LAT = np.radians(48.9)
NAV = ImuErrorModel.preset("navigation")
TARGET = np.radians(0.008)


def _line(t, lateral=None, heading=np.radians(60.0), speed=70.0):
    """Horizontal positions (N, 2) north/east of a straight line, plus ``lateral`` (m)
    to the right of it."""
    u, c = np.array([np.cos(heading), np.sin(heading)]), np.array([-np.sin(heading), np.cos(heading)])
    p = speed * t[:, None] * u
    return p if lateral is None else p + lateral[:, None] * c


def test_motionless_bound_is_the_gyrocompass_limit():
    t = np.arange(0.0, 180.0, 0.5)
    s, gc = straight_heading_sigma(t, _line(t), 0.01, LAT, NAV.gyro_bias_sigma, 1500.0)
    # sigma_eps / (Omega_e cos lat + v_E / R) and the small w_E term of the east axis
    v = 70.0 * np.array([np.cos(np.radians(60.0)), np.sin(np.radians(60.0))])
    w_n = OMEGA_E * np.cos(LAT) + v[1] / (prime_vertical_radius(LAT) + 1500.0)
    w_e = -v[0] / (meridian_radius(LAT) + 1500.0)
    assert gc == pytest.approx(NAV.gyro_bias_sigma / w_n, rel=1e-12)
    assert s == pytest.approx(NAV.gyro_bias_sigma / np.hypot(w_n, w_e), rel=0.01)
    assert np.degrees(s) > 0.05          # the navigation grade's limit at 48.9 N: far from 0.008 deg


def test_wander_information_grows_with_its_square():
    # with the gyro biases free (no gyrocompassing) the model is linear in the motion:
    # the heading information 1/sigma^2 is proportional to the square of the excursion
    t = np.arange(0.0, 180.0, 0.5)
    wave = np.sin(2 * np.pi * 0.05 * t) + 0.5 * np.sin(2 * np.pi * 0.013 * t + 1.0)
    free = 1.0                                       # rad/s: no prior on the gyro biases
    s1, s3 = (straight_heading_sigma(t, _line(t, a * wave), 0.01, LAT, free, 1500.0)[0] for a in (1.0, 3.0))
    assert s1 / s3 == pytest.approx(3.0, rel=1e-6)
    # without motion nothing but the (now absent) gyrocompassing is left
    assert straight_heading_sigma(t, _line(t), 0.01, LAT, free, 1500.0)[0] > 100 * s1
    # the grade's bias prior adds the gyrocompass information, its sensor noise between
    # the GPS epochs takes information away
    s_prior, _ = straight_heading_sigma(t, _line(t, 3.0 * wave), 0.01, LAT, NAV.gyro_bias_sigma, 1500.0)
    s_noise, _ = straight_heading_sigma(t, _line(t, 3.0 * wave), 0.01, LAT, NAV.gyro_bias_sigma, 1500.0,
                                        NAV.vrw, NAV.arw)
    assert s_prior < s3 and s_prior < s_noise


def test_quiet_run_in_joins_calm_and_turbulent_flight():
    from threeline.core.geodesy.local_frame import LocalFrame
    from threeline.core.simulation.flight import quiet_run_in, straight_line_flight
    frame = LocalFrame(LAT, np.radians(8.9), 300.0)
    args = (frame, (0.0, 0.0), 60.0, 2000.0, 1500.0, 70.0)
    rough = straight_line_flight(*args, seed=3, lead_s=30.0)
    calm = straight_line_flight(*args, turbulence=Turbulence(0, 0, 0, 0, 0, 3.0, 0, 0), seed=3, lead_s=30.0)
    fl = quiet_run_in(rough, calm, rough.t_line_start, 10.0)
    t = np.arange(rough.t_start, rough.t_line_start + 20.0, 0.01)
    pos, vel, acc, ang, dang, ddang = fl.kinematics_m(t)
    before, after = t < rough.t_line_start - 10.0, t > rough.t_line_start
    kc, kr = calm.kinematics_m(t), rough.kinematics_m(t)
    for i, x in enumerate((pos, vel, acc, ang, dang, ddang)):
        np.testing.assert_allclose(x[before], kc[i][before], atol=1e-9)
        np.testing.assert_allclose(x[after], kr[i][after], atol=1e-9)
    # the derivatives are those of the joined motion (central differences through the ramp)
    tr = np.arange(rough.t_line_start - 10.5, rough.t_line_start + 0.5, 0.001)
    k = fl.kinematics_m(tr)
    for i, tol in ((0, 1e-5), (1, 1e-5), (3, 1e-6), (4, 1e-5)):
        np.testing.assert_allclose(np.gradient(k[i], tr, axis=0)[1:-1], k[i + 1][1:-1], atol=tol)
    assert np.ptp(ang[before, 0]) < 1e-12 < np.ptp(ang[after, 0])       # calm, then rolling


def _run(wander_m, **kw):
    rec = quiet_run_in_line(30.0, turbulence=Turbulence(wander_m=wander_m, along_m=wander_m / 3.0), **kw)
    res = integrate_strip(rec.imu, rec.gps, rec.lever_arm, "ekf", "navigation")
    tr = res.trajectory
    sel = (tr.time >= rec.t_line_start) & (tr.time <= rec.t_line_end)
    err = ((tr.rph - rec.flight.trajectory(tr.time).rph + np.pi) % (2 * np.pi) - np.pi)[sel]
    pos = np.linalg.norm(res.solution.r - rec.flight.state(tr.time).pos_e, axis=1)[sel]
    return rec, err, tr.sigmas["sigma_heading"][sel], pos


@pytest.mark.slow
def test_issue_record_heading_is_at_the_bound():
    """The issue's record class (calm 30 s run-in, 150 s line, 10 m lateral wander:
    0.010 deg measured outside): the smoother's heading sigma is the independent bound,
    no estimator with the grade's model does better, and 0.008 deg is out of reach."""
    rec, err, sig, pos = _run(10.0)
    bound, _ = record_heading_sigma(rec.gps, NAV)
    assert np.median(sig) == pytest.approx(bound, rel=0.1)
    assert bound > TARGET
    assert np.sqrt(np.mean(err[:, 2] ** 2)) < 3 * np.median(sig)
    assert np.sqrt(np.mean(err[:, :2] ** 2, axis=0)).max() < np.radians(0.003)
    assert np.sqrt(np.mean(pos ** 2)) < 0.005


@pytest.mark.slow
def test_straight_line_meets_the_target_with_enough_lateral_motion():
    """What to fly (docs/ins.md): 30 m of lateral wander on the same straight record give
    a bound below 0.008 deg and a heading within it."""
    rec, err, sig, _ = _run(30.0)
    bound, _ = record_heading_sigma(rec.gps, NAV)
    assert bound < TARGET
    assert np.median(sig) == pytest.approx(bound, rel=0.1)
    assert np.sqrt(np.mean(err[:, 2] ** 2)) <= TARGET
