import numpy as np
import pytest

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.trajectory import Trajectory
from threeline.core.ins.trajectory_comparison import compare_trajectories
from geometry_fixtures import ORIGIN, flight


def test_known_offsets_are_measured():
    frame = LocalFrame(*ORIGIN)
    ref = flight(frame, duration=20.0, turbulent=True)
    # shift the estimate 0.1 m up and add 0.01 deg of heading, sample it at other epochs
    est = ref.subset(slice(3, None, 7))
    est = Trajectory(est.time, est.lat, est.lon, est.h + 0.1, est.v_ned,
                     est.rph + np.radians([0.0, 0.0, 0.01]))
    d = compare_trajectories(est, ref, frame)
    assert d["position_rms_enu_m"][2] == pytest.approx(0.1, abs=1e-6)
    assert d["position_rms_enu_m"][0] < 1e-4   # the local up tilts against m away from the origin
    assert np.degrees(d["attitude_rms_rad"][2]) == pytest.approx(0.01, abs=1e-7)
    assert np.degrees(d["attitude_rms_rad"][0]) < 1e-7


def test_heading_wrap_and_no_overlap():
    frame = LocalFrame(*ORIGIN)
    ref = flight(frame, duration=5.0, heading_deg=179.999)
    est = Trajectory(ref.time, ref.lat, ref.lon, ref.h, ref.v_ned, ref.rph + np.radians([0, 0, 0.002]))
    d = compare_trajectories(est, ref, frame)
    assert np.degrees(d["attitude_max_rad"][2]) == pytest.approx(0.002, abs=1e-6)
    later = Trajectory(ref.time + 100.0, ref.lat, ref.lon, ref.h, ref.v_ned, ref.rph)
    with pytest.raises(ValueError, match="do not overlap"):
        compare_trajectories(later, ref, frame)
