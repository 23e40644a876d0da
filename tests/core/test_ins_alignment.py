"""Alignment (core/ins/alignment.py): the paper's initialisation, levelling, and the
feedback of aerotriangulation INS terms (paper figure 1 loop)."""
import numpy as np
import pytest

from threeline.core.geometry.calibration import StripCorrection
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.ins.alignment import align_level, align_paper
from threeline.core.ins.integration import integrate_strip
from threeline.core.ins.mechanization import increments_from_imu
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.gps import synthesize_gps
from threeline.core.simulation.imu import synthesize_imu

LEVER = np.array([0.1, 0.0, -1.2])
FRAME = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_paper_alignment_on_an_unaccelerated_line():
    """Straight, unaccelerated flight without turbulence: the paper's assumptions hold,
    the initial yaw is the heading, and the attitude of the reset scheme carries only a
    small offset + drift (the simulated body keeps its attitude in the Earth-fixed m frame,
    so relative to the local level its pitch changes by d/R along the line, 0.04 deg
    here, which the 'zero mean' offsets absorb as drift)."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 30.0, 4000.0, 1200.0, 60.0,
                              turbulence=Turbulence.none(), seed=1, lead_s=5.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=4)
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
    t, dth, dv = increments_from_imu(imu.to_record())
    al = align_paper(t, dth, dv, gps, LEVER)
    true_rph = fl.trajectory(t[:2]).rph[0]
    assert abs(_wrap(al.rph[2] - true_rph[2])) < np.radians(0.1)       # 1 cm GPS noise
    assert np.all(al.rph[:2] == 0.0)
    # the alignment position is the IMU centre (antenna minus the lever arm)
    assert np.linalg.norm(al.state.r - fl.state(t[:1]).pos_e[0]) < 0.05
    res = integrate_strip(imu.to_record(), gps, LEVER, "reset")
    d = _wrap(fl.trajectory(res.trajectory.time).rph - res.trajectory.rph)
    tt = res.trajectory.time - res.trajectory.time[0]
    for i in range(3):
        resid = d[:, i] - np.polyval(np.polyfit(tt, d[:, i], 1), tt)
        assert np.sqrt(np.mean(d[:, i] ** 2)) < np.radians(0.1)
        assert np.sqrt(np.mean(resid ** 2)) < np.radians(0.005)


def test_levelling_in_motion():
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 2000.0, 1500.0, 70.0, seed=3, lead_s=10.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=1)
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
    t, dth, dv = increments_from_imu(imu.to_record())
    al = align_level(t, dth, dv, gps, LEVER)
    true_rph = fl.trajectory(t[:2]).rph[0]
    assert np.max(np.abs(al.rph[:2] - true_rph[:2])) < np.radians(0.1)
    # heading from the track: off by the crab angle (3 deg), covered by the a priori sigma
    assert np.radians(1.0) < abs(_wrap(al.rph[2] - true_rph[2])) < al.sigma["heading"]


def test_fed_back_ins_terms_remove_offsets_and_drifts():
    """The paper's loop: mechanize (reset scheme), let an 'aerotriangulation' estimate the
    per-strip offsets and drifts (here fitted to the truth), feed them back: the second
    mechanization's attitude errors drop by more than an order of magnitude."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 3000.0, 1500.0, 70.0, seed=4, lead_s=10.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=1)
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
    res = integrate_strip(imu.to_record(), gps, LEVER, "reset")
    tr = res.trajectory
    d = _wrap(fl.trajectory(tr.time).rph - tr.rph)          # correction = true - measured
    t_ref = float(tr.time.mean())
    ins = {}
    for i, n in enumerate("rph"):
        c1, c0 = np.polyfit(tr.time - t_ref, d[:, i], 1)
        ins[n + "0"], ins[n + "1"] = c0, c1
    corr = StripCorrection(t_ref=t_ref, ins=ins)
    res2 = integrate_strip(imu.to_record(), gps, LEVER, "reset", correction=corr)
    assert res2.alignment.method == "paper+corrections"
    d2 = _wrap(fl.trajectory(res2.trajectory.time).rph - res2.trajectory.rph)
    rms, rms2 = np.sqrt(np.mean(d ** 2, axis=0)), np.sqrt(np.mean(d2 ** 2, axis=0))
    assert np.all(rms2 < rms / 20)
    assert np.all(rms2 < np.radians(0.03))


def test_alignment_needs_gps():
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 500.0, 1500.0, 70.0, seed=4, lead_s=2.0)
    imu = synthesize_imu(fl, 50.0, "perfect", seed=1)
    gps = synthesize_gps(fl, LEVER, 2.0, seed=2).to_record()
    from threeline.core.io.gps_io import GpsRecord
    few = GpsRecord.from_ecef(gps.time[:3], gps.ecef[:3])
    with pytest.raises(ValueError, match="at least 5"):
        integrate_strip(imu.to_record(), few, LEVER, "reset")
