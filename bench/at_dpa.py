"""Issue 5, first must-show: aerotriangulation of the ``dpa`` preset (navigation IMU,
6 control points, every other signalized point a check point).

Simulates ``dpa`` (seed 1) with ``render_images=False`` (the geometry, measurements and
navigation records are those of a rendered run; the images are blank sparse GeoTIFFs of
the right size), then runs :func:`core.adjustment.loop.aerotriangulate_mission` with the
default :class:`AdjustmentSettings` for each requested loop count (EKF mechanization)
and prints the check point figures of ``summary.json`` and the effective camera
attitude error along the strip: the angle of R_true^T R_adjusted of the camera-to-m
rotation (:meth:`PushbroomModel.pose`) at 200 lines over the whole strip.

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/at_dpa.py OUT [--loops 1 3] [--seed 1]
"""
import argparse
import json
import os
import time

import numpy as np


def attitude_error_deg(res, folder, lines_fraction=(0.0, 1.0), n=200):
    """Per-strip angle (deg) between the true and the adjusted camera attitude R_c^m at
    ``n`` lines spread over the strip: {strip: (lines, angles)}."""
    from threeline.core.adjustment.outputs import adjusted_model
    from threeline.core.io.calibration_io import read_calibration
    from threeline.core.io.trajectory_io import read_trajectory
    from threeline.core.sensor_model import PushbroomModel
    from threeline.core.trajectory import TrajectoryInterpolator
    truth = read_calibration(os.path.join(folder, "truth", "calibration.json"))
    out = {}
    for name, s in res.problem.strips.items():
        ttr = read_trajectory(os.path.join(folder, "truth", name, "trajectory.csv"))
        tm = PushbroomModel(s.camera, s.line_times, TrajectoryInterpolator(ttr, res.problem.frame),
                            truth.lever_arm_camera, truth.lever_arm_gps, truth.boresight, None, n_lines=s.n_lines)
        est = adjusted_model(res, name)
        lines = np.linspace(lines_fraction[0] * (s.n_lines - 1), lines_fraction[1] * (s.n_lines - 1), n)
        _, Rt = tm.pose(lines)
        _, Re = est.pose(lines)
        D = np.swapaxes(Rt, 1, 2) @ Re
        out[name] = (lines, np.degrees(np.arccos(np.clip((np.trace(D, axis1=1, axis2=2) - 1) / 2, -1, 1))))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--loops", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.simulation.simulate import simulate_mission
    sim_dir = os.path.join(a.out, "dpa")
    t = time.perf_counter()
    if os.path.exists(os.path.join(sim_dir, "mission.json")):
        mission = os.path.join(sim_dir, "mission.json")
        print(f"reusing {mission}")
    else:
        sim = simulate_mission("dpa", seed=a.seed, output_folder=sim_dir, render_images=False)
        mission = sim["mission"]
        print(f"simulated dpa seed {a.seed} in {time.perf_counter() - t:.0f} s: {sim['n_points']} points, "
              f"{sim['n_control']} control, {sim['n_measurements']} measurements")
    rows = []
    for loops in a.loops:
        t = time.perf_counter()
        res, paths = aerotriangulate_mission(mission, os.path.join(a.out, f"at_loops{loops}"),
                                             AdjustmentSettings(), loops=loops, ins_method="ekf")
        dt = time.perf_counter() - t
        with open(os.path.join(a.out, f"at_loops{loops}", "summary.json")) as f:
            summ = json.load(f)
        att = attitude_error_deg(res, sim_dir)
        row = {"loops": loops, "time_s": dt, "summary": summ,
               "attitude_error_max_deg": {k: float(v[1].max()) for k, v in att.items()},
               "attitude_error_rms_deg": {k: float(np.sqrt(np.mean(v[1] ** 2))) for k, v in att.items()}}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "summary"}, indent=1))
        print(json.dumps(summ, indent=1, default=str)[:4000])
    with open(os.path.join(a.out, "at_dpa.json"), "w") as f:
        json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
