"""The roll's sign against the turns: a coordinated right turn banks the right wing down
(positive roll, FRD body frame, docs/formats.md section 2). A trajectory whose roll is
mirrored (exported from another body frame) is an error naming the column."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.io.trajectory_io import read_trajectory, write_trajectory_csv
from threeline.core.simulation.flight import straight_line_flight

FRAME = LocalFrame(np.radians(48.9), np.radians(8.9), 250.0)


_FLIGHTS = {}


def _turning(side):
    """A line with a 180 deg procedure turn onto it and one off it (25 deg bank, to the
    right for ``side`` 1, to the left for -1), 20 Hz."""
    if side not in _FLIGHTS:
        fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 2000.0, 1500.0, 70.0, seed=2, lead_s=10.0,
                                  lead_turn_deg=180.0, turn_side=side)
        _FLIGHTS[side] = fl.trajectory(rate_hz=20.0)
    return _FLIGHTS[side]


@pytest.mark.parametrize("side", [1, -1])
def test_a_simulated_turn_reads_without_a_problem(tmp_path, side):
    traj = _turning(side)
    path = tmp_path / "ok.csv"
    write_trajectory_csv(path, traj)
    problems = []
    read_trajectory(str(path), problems)
    assert not [p for p in problems if "roll" in str(p)]
    # the turns are what the check looks at: bank up to 25 deg, to the side of the turn
    r = np.degrees(traj.rph[:, 0])
    assert (np.max(r) > 20.0) if side > 0 else (np.min(r) < -20.0)


@pytest.mark.parametrize("side", [1, -1])
def test_a_mirrored_roll_is_an_error(tmp_path, side):
    traj = _turning(side)
    rph = traj.rph.copy()
    rph[:, 0] *= -1.0
    path = tmp_path / "mirrored.csv"
    write_trajectory_csv(path, dataclasses.replace(traj, rph=rph))
    problems = []
    read_trajectory(str(path), problems)
    hits = [p for p in problems if "roll looks mirrored" in str(p)]
    assert len(hits) == 1 and hits[0].severity == "error" and hits[0].column == "roll"
    assert "right wing down" in str(hits[0]) and hits[0].line > 1


def test_swapped_velocity_components_are_an_error(tmp_path):
    """v_n and v_e swapped keep the speed (the unit check passes) but not the direction."""
    traj = _turning(1)
    v = traj.v_ned[:, [1, 0, 2]]
    path = tmp_path / "swapped.csv"
    write_trajectory_csv(path, dataclasses.replace(traj, v_ned=v))
    problems = []
    read_trajectory(str(path), problems)
    hits = [p for p in problems if "velocities point" in str(p)]
    assert len(hits) == 1 and hits[0].severity == "error" and "v_n, v_e swapped" in str(hits[0])
    ok = tmp_path / "ok.csv"
    write_trajectory_csv(ok, traj)
    problems = []
    read_trajectory(str(ok), problems)
    assert not [p for p in problems if "velocities point" in str(p)]
