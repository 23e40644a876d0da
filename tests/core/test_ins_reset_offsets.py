"""METHOD=reset (the paper's scheme) turns the line's mean pitch into accelerometer
offsets: they are reported and warned about beyond the IMU grade's sigmas (issue 15)."""
import dataclasses
import re

import numpy as np

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.ins.integration import integrate_strip
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.gps import synthesize_gps
from threeline.core.simulation.imu import synthesize_imu

LEVER = np.array([0.1, 0.0, -1.2])
FRAME = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)


def _reset(grade, turbulence):
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 3000.0, 1500.0, 70.0, seed=3, turbulence=turbulence)
    imu = synthesize_imu(fl, 100.0, grade, seed=1).to_record()
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
    return integrate_strip(imu, gps, LEVER, "reset", grade)


def _offset_warnings(res):
    return [w for w in res.summary["warnings"] if "accelerometer offsets" in w]


def test_mean_pitch_read_as_accelerometer_offset_is_warned_about():
    """A quiet line flown 0.66 deg nose-up against the same line level: the paper's
    alignment reads the pitch as an 11.5 mg forward accelerometer offset, and warns."""
    quiet = Turbulence.none()
    level = _reset("sagem", quiet)
    nose_up = _reset("sagem", dataclasses.replace(quiet, pitch_offset_deg=0.66))
    ba0 = np.asarray(level.summary["initial_accel_bias_ug"])
    ba = np.asarray(nose_up.summary["initial_accel_bias_ug"])
    expected = np.sin(np.radians(0.66)) * 1e6                    # g sin(pitch) in micro-g
    assert abs((ba[0] - ba0[0]) - expected) < 0.02 * expected
    assert not _offset_warnings(level)                            # the sagem's own bias: inside 3 sigma
    warn = _offset_warnings(nose_up)
    assert len(warn) == 1 and "'sagem'" in warn[0] and f"{ba[0]:.0f}" in warn[0]
    pitch = float(re.search(r"about (-?[0-9.]+) deg pitch", warn[0]).group(1))
    assert abs(pitch - 0.66) < 0.03                               # the equivalent mean pitch


def test_turbulence_turning_into_gyro_drift_is_warned_about():
    """On a short turbulent line the zero-mean-rate assumption reads the net attitude
    change as a gyro drift of tens of deg/h: far beyond the grade, warned."""
    res = _reset("tactical", Turbulence())
    assert np.max(np.abs(res.summary["initial_gyro_bias_deg_h"])) > 10.0
    assert [w for w in res.summary["warnings"] if "gyro drifts" in w and "'tactical'" in w]
