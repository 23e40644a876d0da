"""One strip -> sensor-model constructor (core/ins/orientation.py): with the truth
calibration the models reproduce the simulator's noise-free measurements."""
import numpy as np
import pytest
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.errors import InputError
from threeline.core.geometry.projection import ground_to_image
from threeline.core.ins.orientation import strip_models
from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.mission_io import load_mission
from threeline.core.io.ground_points_io import read_ground_points


def _truth_residuals(folder, models):
    mission = load_mission(folder / "mission.json")
    gp = read_ground_points(folder / "truth" / "ground_points.csv")
    meas = read_measurements(folder / "truth" / "measurements.csv")
    X = mission.mission_crs().crs_to_m(gp.xyz)
    index = {i: k for k, i in enumerate(gp.ids)}
    errors = []
    for ch in ("forward", "nadir", "backward"):
        sel = np.flatnonzero(meas.channel == ch)
        assert sel.size > 20
        pts = X[[index[i] for i in meas.ids[sel]]]
        m = models[meas.strip[sel[0]]]
        lines, samples, flags = ground_to_image(m, ch, pts, line_guess=meas.line[sel])
        errors.append(np.hypot(lines - meas.line[sel], samples - meas.sample[sel]))
    return np.concatenate(errors)


def test_truth_calibration_reproduces_truth_measurements(mini_mission):
    folder, _ = mini_mission
    mission = load_mission(folder / "mission.json")
    truth = strip_models(mission, calibration=folder / "truth" / "calibration.json")
    err = _truth_residuals(folder, truth)
    assert np.max(err) < 0.01
    direct = strip_models(mission)
    err_direct = _truth_residuals(folder, direct)
    # the a priori values differ from the truth: direct georeferencing is visibly off
    assert np.sqrt(np.mean(err_direct ** 2)) > 10 * np.sqrt(np.mean(err ** 2)) + 0.05


def test_missing_trajectory_folder_names_the_file(mini_mission, tmp_path):
    folder, _ = mini_mission
    mission = load_mission(folder / "mission.json")
    with pytest.raises(InputError, match="trajectory.csv"):
        strip_models(mission, trajectories=str(tmp_path))
