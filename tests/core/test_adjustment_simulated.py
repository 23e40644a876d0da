"""The adjustment on a mission of the simulator (core/simulation, issue 3): the
conventions of both sides agree (stored = true - correction, boresight, lever arms)."""
import numpy as np
import pytest

pytestmark = pytest.mark.slow


def test_mini_mission_navigation_imu(tmp_path):
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.adjustment.outputs import adjusted_model
    from threeline.core.io.calibration_io import read_calibration
    from threeline.core.io.trajectory_io import read_trajectory
    from threeline.core.geometry.sensor_model import PushbroomModel
    from threeline.core.geometry.rotations import rotation_angle
    from threeline.core.simulation.simulate import simulate_mission
    from threeline.core.geometry.trajectory import TrajectoryInterpolator
    sim = simulate_mission("mini", seed=0, output_folder=str(tmp_path / "mini"))
    folder = tmp_path / "mini"
    res, paths = aerotriangulate_mission(sim["mission"], str(tmp_path / "at"),
                                         AdjustmentSettings(blunders="data-snooping"))
    q = res.quality
    assert 0.8 < q["sigma0"] < 1.2
    assert q["check"]["n"] > 150
    assert q["check"]["rmse_image_px"] < 0.5
    gsd = 3.0
    assert q["check"]["rmse_planimetry_m"] < 0.5 * gsd and q["check"]["rmse_z_m"] < gsd
    truth = read_calibration(str(folder / "truth" / "calibration.json"))
    name = next(iter(res.problem.strips))
    s = res.problem.strips[name]
    ttr = read_trajectory(str(folder / "truth" / name / "trajectory.csv"))
    tm = PushbroomModel(s.camera, s.line_times, TrajectoryInterpolator(ttr, res.problem.frame),
                        truth.lever_arm_camera, truth.lever_arm_gps, truth.boresight, None, n_lines=s.n_lines)
    est = adjusted_model(res, name)
    lines = np.linspace(0.2 * s.n_lines, 0.8 * s.n_lines, 50)
    _, Rt = tm.pose(lines)
    _, Re = est.pose(lines)
    ang = np.degrees(rotation_angle(Rt, Re))
    # the effective camera attitude within a quarter of a (binned) pixel
    assert ang.max() < 0.25 * np.degrees(0.12 / 80.0)
