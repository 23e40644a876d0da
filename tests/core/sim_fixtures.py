"""Session-wide simulated missions for the simulator tests (import the fixtures from
here: ``from sim_fixtures import mini_mission``). Each mission is made once per test
session (module-level cache), whatever the number of modules that use it."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from threeline.core.simulation.simulate import simulate_mission

_CACHE = {}

SMOOTH = {"roll_deg": 0.0, "pitch_deg": 0.0, "yaw_deg": 0.0, "wander_m": 0.0, "vertical_m": 0.0,
          "along_m": 0.0, "gust_m_s2": 0.0}


def make_mission(tmp_path_factory, key, preset="mini", seed=7, **options):
    """(folder Path, summary dict) of a mission made once per session."""
    if key not in _CACHE:
        folder = tmp_path_factory.mktemp("sim_" + key) / "mission"
        summary = simulate_mission(preset, seed, folder, **options)
        _CACHE[key] = (Path(folder), summary)
    return _CACHE[key]


@pytest.fixture(scope="session")
def mini_mission(tmp_path_factory):
    """The standard ``mini`` mission (seed 7, turbulent flight): (folder, summary)."""
    return make_mission(tmp_path_factory, "mini")


@pytest.fixture(scope="session")
def mini_smooth_mission(tmp_path_factory):
    """A short ``mini`` mission flown without turbulence (every plate's image is the
    undistorted perspective image of the square): (folder, summary)."""
    return make_mission(tmp_path_factory, "smooth", n_lines=1100, n_points=60, turbulence=SMOOTH)


def simulation_json(folder):
    return json.loads((Path(folder) / "simulation.json").read_text(encoding="utf-8"))
