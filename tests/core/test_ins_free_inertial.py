"""The mechanization covers the whole IMU record (issue 15): epochs without GPS are
free inertial, flagged, with sigmas that grow as the filter predicts, and named in a
warning; backward mechanization of a leading span."""
import numpy as np
import pytest

from threeline.core.geodesy.ellipsoid import ned_to_ecef_matrix
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.rotations import matrix_to_quaternion, quaternion_to_matrix
from threeline.core.ins.integration import integrate_strip
from threeline.core.ins.mechanization import NavState, coning_sculling, propagate_backward
from threeline.core.simulation.flight import straight_line_flight
from threeline.core.simulation.gps import synthesize_gps
from threeline.core.simulation.imu import synthesize_imu

LEVER = np.array([0.1, 0.0, -1.2])
FRAME = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)


def test_backward_mechanization_retraces_a_turning_flight():
    """Error-free increments through a 180 deg turn, mechanized backward for 80 s from the
    true final state: the true states again (position 0.3 mm, attitude 1e-9 rad)."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 2000.0, 1500.0, 70.0, seed=3,
                              lead_turn_deg=180.0, run_in_s=5.0, lead_s=5.0)
    rec = synthesize_imu(fl, 200.0, "perfect", seed=1).to_record()
    k = rec.time <= rec.time[0] + 80.0
    t, dth, dv = rec.time[k], rec.gyro[k], rec.accel[k]
    st = fl.state(t)
    end = NavState(t[-1], st.pos_e[-1], st.vel_e[-1], matrix_to_quaternion(st.R_b_e[-1]))
    phi, dvc = coning_sculling(dth, dv)
    q, v, r = propagate_backward(end, t, phi[1:], dvc[1:])
    assert np.max(np.linalg.norm(r - st.pos_e, axis=1)) < 1e-3
    assert np.max(np.linalg.norm(v - st.vel_e, axis=1)) < 1e-4
    dR = np.swapaxes(quaternion_to_matrix(q), -1, -2) @ st.R_b_e
    assert np.max(np.abs(dR - np.eye(3))) < 1e-8
    # the turn happened inside the span: the check is not trivial
    assert np.ptp(fl.trajectory(t).rph[:, 2]) > np.radians(90)


@pytest.fixture(scope="module")
def gapped():
    """Navigation grade on a 4 km straight turbulent line; GPS only from 30 s after the IMU
    starts until 60 s before it ends."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 4000.0, 1500.0, 70.0, seed=3, lead_s=35.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=1).to_record()
    t0, t1 = imu.time[0], imu.time[-1]
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2,
                         outages=[(t0 - 1.0, t0 + 30.0), (t1 - 60.0, t1 + 1.0)]).to_record()
    res = integrate_strip(imu, gps, LEVER, "ekf", "navigation")
    return fl, imu, gps, res


def _ned_errors(res, fl):
    st = fl.state(res.solution.time)
    d = res.solution.r - st.pos_e
    R = ned_to_ecef_matrix(st.lat, st.lon)
    return np.einsum("nji,nj->ni", R, d)


def test_whole_record_with_flagged_free_inertial_spans(gapped):
    fl, imu, gps, res = gapped
    tr = res.trajectory
    assert tr.time[0] == imu.time[0] and tr.time[-1] == imu.time[-1] and tr.time.size == imu.time.size
    lead = tr.time < gps.time[0] - 1.0
    trail = tr.time > gps.time[-1] + 1.0
    assert not res.gps_aided[lead].any() and not res.gps_aided[trail].any()
    assert res.gps_aided[(tr.time >= gps.time[0]) & (tr.time <= gps.time[-1])].all()
    spans = res.summary["free_inertial_spans"]
    assert [s["kind"] for s in spans] == ["before the first GPS fix", "after the last GPS fix"]
    assert abs(spans[1]["to"] - imu.time[-1]) < 1e-9 and abs(spans[0]["from"] - imu.time[0]) < 1e-9
    text = " ".join(res.summary["warnings"])
    assert f"{spans[1]['from']:.3f}" in text and "after the last GPS fix" in text
    assert f"{spans[0]['to']:.3f}" in text and "before the first GPS fix" in text


def test_trailing_60s_outage_bridged_within_3_sigma(gapped):
    """The 60 s after the last fix: position error inside its 3 sigma at every epoch, the
    sigma growing monotonically from the last fix (the smoother adds nothing after it)."""
    fl, imu, gps, res = gapped
    tr = res.trajectory
    trail = tr.time > gps.time[-1]
    e = _ned_errors(res, fl)[trail]
    s = np.column_stack([tr.sigmas[k][trail] for k in ("sigma_n", "sigma_e", "sigma_u")])
    assert np.all(np.abs(e) <= 3 * s)
    sh = np.hypot(s[:, 0], s[:, 1])
    assert np.all(np.diff(sh) >= -1e-9) and sh[-1] > 5 * sh[0]
    # the forward prediction: sigma at the end of the outage is that of the filter alone
    fwd = res.ekf.P[-1]
    assert np.isclose(np.sqrt(np.trace(fwd[:2, :2]) + fwd[2, 2]), np.sqrt(np.sum(s[-1] ** 2)), rtol=1e-6)
    err_end = np.linalg.norm(e[-1, :2])
    assert 0.01 < err_end < 3 * sh[-1]        # really free inertial: errors grew


def test_leading_gap_mechanized_backward_within_3_sigma(gapped):
    fl, imu, gps, res = gapped
    tr = res.trajectory
    lead = tr.time < gps.time[0]
    e = _ned_errors(res, fl)[lead]
    s = np.column_stack([tr.sigmas[k][lead] for k in ("sigma_n", "sigma_e", "sigma_u")])
    assert np.all(np.abs(e) <= 3 * s)
    sh = np.hypot(s[:, 0], s[:, 1])
    assert np.all(np.diff(sh) <= 1e-9) and sh[0] > 5 * sh[-1]     # grows away from the first fix
    da = (tr.rph - fl.trajectory(tr.time).rph + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(da[lead, :2]) < 3 * np.column_stack([tr.sigmas["sigma_roll"][lead],
                                                               tr.sigmas["sigma_pitch"][lead]]))


def test_reset_covers_the_whole_record_too(gapped):
    fl, imu, gps, _ = gapped
    res = integrate_strip(imu, gps, LEVER, "reset", "navigation")
    assert res.trajectory.time.size == imu.time.size and not res.gps_aided[-10:].any()
    assert "METHOD=reset has no covariance" in " ".join(res.summary["warnings"])


def test_smoother_leaves_the_trailing_span_at_the_forward_prediction(gapped):
    """After the last fix no measurement follows: the smoothed sigmas there are the
    forward filter's prediction, not shrunk (same run with the smoother off)."""
    from threeline.core.ins.ekf import FilterOptions
    fl, imu, gps, _ = gapped
    sm = integrate_strip(imu, gps, LEVER, "ekf", "navigation", alignment="level")
    fw = integrate_strip(imu, gps, LEVER, "ekf", "navigation", alignment="level",
                         options=FilterOptions(smoother=False))
    trail = sm.trajectory.time > gps.time[-1]
    for k in ("sigma_n", "sigma_e", "sigma_u"):
        assert np.allclose(sm.trajectory.sigmas[k][trail], fw.trajectory.sigmas[k][trail], rtol=1e-6)
    # (attitude sigmas through the Euler Jacobian at the slightly different attitudes)
    assert np.allclose(sm.trajectory.sigmas["sigma_heading"][trail], fw.trajectory.sigmas["sigma_heading"][trail],
                       rtol=1e-3)
    # ... while inside the GPS span the smoother does improve on the forward filter
    mid = (sm.trajectory.time > gps.time[0] + 10) & (sm.trajectory.time < gps.time[-1] - 10)
    sig_sm, sig_fw = sm.trajectory.sigmas["sigma_heading"][mid], fw.trajectory.sigmas["sigma_heading"][mid]
    assert np.median(sig_sm) < 0.9 * np.median(sig_fw)
