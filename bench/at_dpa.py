"""Issue 5, first must-show: aerotriangulation of the ``dpa`` preset (navigation IMU,
6 control points, every other signalized point a check point).

Simulates ``dpa`` (seed 1) with ``render_images=False`` (the geometry, measurements and
navigation records are those of a rendered run; the images are blank sparse GeoTIFFs of
the right size), then runs :func:`core.adjustment.loop.aerotriangulate_mission` with the
default :class:`AdjustmentSettings` for each requested loop count (EKF mechanization)
and prints the check point figures of ``summary.json`` and the effective camera
attitude error along the strip: the angle of R_true^T R_adjusted of the camera-to-m
rotation (:meth:`PushbroomModel.pose`) at 200 lines over the whole strip.

With ``--tie-points N`` the adjustment also gets N tie points drawn uniformly over the
area of the signalized points and measured at the truth projections (true trajectory,
calibration and terrain) plus N(0, ``--tie-sigma``^2) px noise in every channel that sees
them: the stand-in for the automatic tie points of ``threeline:tiepoints`` (0.1-0.15 px
RMS against truth on rendered missions, bench/eval_tiepoints.py) on this geometry-only
mission. ``--model`` picks the attitude model (orientation fixes every ``--fix-lines``).

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/at_dpa.py OUT [--loops 1 3] [--seed 1]
           [--tie-points 2000 --tie-sigma 0.15] [--model orientation-fixes --fix-lines 500]
"""
import argparse
import json
import os
import time

import numpy as np


def attitude_error_deg(res, folder, lines_fraction=(0.0, 1.0), n=200):
    """Per-strip angle (deg) between the true and the adjusted camera attitude R_c^m at
    ``n`` lines spread over the strip: {strip: (lines, angles)}."""
    from eval_tiepoints import truth_models
    from threeline.core.adjustment.outputs import adjusted_model
    from threeline.core.io.mission_io import load_mission
    from threeline.core.geometry.rotations import rotation_angle
    truth = truth_models(load_mission(os.path.join(folder, "mission.json")))
    out = {}
    for name, s in res.problem.strips.items():
        est = adjusted_model(res, name)
        lines = np.linspace(lines_fraction[0] * (s.n_lines - 1), lines_fraction[1] * (s.n_lines - 1), n)
        _, Rt = truth[name].pose(lines)
        _, Re = est.pose(lines)
        out[name] = (lines, np.degrees(rotation_angle(Rt, Re)))
    return out


def synthetic_tie_points(folder, n, sigma_px, seed, path):
    """Write ``n`` synthetic tie points (see module doc) to ``path``; returns the count
    of observations."""
    from eval_tiepoints import truth_models, truth_surface
    from threeline.core.io.measurements_io import write_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.simulation.measurements import noisy_measurements, truth_measurements
    mission = load_mission(os.path.join(folder, "mission.json"))
    models, surface = truth_models(mission), truth_surface(mission, exact=False)     # truth/dem.tif
    X = mission.mission_crs().crs_to_m(mission.ground_points.xyz)
    rng = np.random.default_rng(1000 + seed)
    lo, hi = X[:, :2].min(axis=0), X[:, :2].max(axis=0)
    en = lo + rng.random((n, 2)) * (hi - lo)
    Xt = np.column_stack([en, surface.height_m(en[:, 0], en[:, 1])])
    ids = np.array([f"S{k + 1:06d}" for k in range(n)], dtype=object)
    tm, _ = truth_measurements(models, ids, Xt, surface, sigma_px)
    m = noisy_measurements(tm, sigma_px, rng, source="tie")
    counts = np.unique(m.ids, return_counts=True)[1]
    keep = np.isin(m.ids, np.unique(m.ids)[counts >= 2])
    m = m.subset(keep)
    write_measurements(path, m)
    return len(m.ids)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--loops", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tie-points", type=int, default=0)
    ap.add_argument("--tie-sigma", type=float, default=0.15)
    ap.add_argument("--model", default="offset-drift")
    ap.add_argument("--fix-lines", type=int, default=500)
    ap.add_argument("--tag", default="")
    ap.add_argument("--fix-sigma-trajectory", action="store_true",
                    help="orientation fixes weighted by the trajectory's own sigmas")
    ap.add_argument("--ins-method", default="ekf", choices=["ekf", "reset"],
                    help="mechanization of the loops (reset: the paper's scheme)")
    ap.add_argument("--imu", default=None,
                    help="IMU grade (e.g. sagem-faulty): simulated without a stored trajectory, so "
                         "every loop mechanizes the raw IMU/GPS (the paper's set-up)")
    a = ap.parse_args()
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.simulation.simulate import simulate_mission
    sim_dir = os.path.join(a.out, "dpa" if a.imu is None else f"dpa_{a.imu}")
    sim_options = {} if a.imu is None else {"imu_grade": a.imu, "store_trajectory": False}
    t = time.perf_counter()
    if os.path.exists(os.path.join(sim_dir, "mission.json")):
        mission = os.path.join(sim_dir, "mission.json")
        print(f"reusing {mission}")
    else:
        sim = simulate_mission("dpa", seed=a.seed, output_folder=sim_dir, render_images=False, **sim_options)
        mission = sim["mission"]
        print(f"simulated dpa seed {a.seed} in {time.perf_counter() - t:.0f} s: {sim['n_points']} points, "
              f"{sim['n_control']} control, {sim['n_measurements']} measurements")
    extra = []
    if a.tie_points:
        tp = os.path.join(a.out, f"synthetic_tie_points_{a.tie_points}.csv")
        n_obs = synthetic_tie_points(sim_dir, a.tie_points, a.tie_sigma, a.seed, tp)
        print(f"{a.tie_points} synthetic tie points, {n_obs} observations at {a.tie_sigma} px")
        extra = [tp]
    settings = AdjustmentSettings(attitude_model=a.model, fix_interval_lines=a.fix_lines,
                                  fix_sigma_from_trajectory=a.fix_sigma_trajectory)
    rows = []
    for loops in a.loops:
        t = time.perf_counter()
        out = os.path.join(a.out, f"at_loops{loops}{'' if a.imu is None else '_' + a.imu}{a.tag}")
        res, paths = aerotriangulate_mission(mission, out, settings, loops=loops, ins_method=a.ins_method,
                                             ins_grade=a.imu or "navigation", extra_measurements=extra)
        dt = time.perf_counter() - t
        with open(os.path.join(out, "summary.json")) as f:
            summ = json.load(f)
        att = attitude_error_deg(res, sim_dir)
        row = {"loops": loops, "time_s": dt, "model": a.model, "ins_method": a.ins_method,
               "tie_points": a.tie_points, "imu": a.imu,
               "tie_sigma_px": a.tie_sigma, "summary": summ,
               "attitude_error_max_deg": {k: float(v[1].max()) for k, v in att.items()},
               "attitude_error_rms_deg": {k: float(np.sqrt(np.mean(v[1] ** 2))) for k, v in att.items()}}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "summary"}, indent=1))
        print(json.dumps(summ, indent=1, default=str)[:4000])
    with open(os.path.join(a.out, f"at_dpa{'' if a.imu is None else '_' + a.imu}{a.tag}.json"), "w") as f:
        json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
