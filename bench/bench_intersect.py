#!/usr/bin/env python3
"""threeline:intersect benchmark and accuracy figures on a ``mini`` mission (geometry
only, truth calibration):

* the interactive path: one point (its three plane measurements) back-projected and
  intersected with a warm BackProjector, median over many points, beside the time of
  one pose evaluation (``PushbroomModel.pose`` of 3 lines) measured in the same run, so
  that a loaded machine can be told from a slow path;
* the batch: all points of the mission;
* accuracy: noise-free plane points against truth, error/sigma with 0.3 px noise, and
  the blunder test (5 px in sample or in line on one ray of 3-ray points).

Usage: OPENBLAS_NUM_THREADS=1 bench_intersect.py [--mission DIR] [--points 60]
(without --mission a mini mission is simulated into a temporary folder, ~25 s).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "scripts"))
from threeline_path import import_threeline  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mission", help="a simulated mission folder (with truth/)")
    ap.add_argument("--points", type=int, default=60, help="points timed one by one")
    args = ap.parse_args(argv)
    import_threeline()
    from threeline.core.ins.orientation import strip_models
    from threeline.core.io.ground_points_io import read_ground_points
    from threeline.core.io.measurements_io import read_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products.intersect import BackProjector, Rays, back_project, intersect_points
    from threeline.core.simulation.measurements import noisy_measurements, rectified_measurements, truth_models
    from threeline.core.simulation.simulate import simulate_mission

    folder = args.mission
    if folder is None:
        folder = os.path.join(tempfile.mkdtemp(prefix="bench_intersect_"), "mission")
        simulate_mission("mini", 7, folder, render_images=False)
    truth = os.path.join(folder, "truth")
    mission = load_mission(folder)
    crs = mission.mission_crs()
    gp = read_ground_points(os.path.join(truth, "ground_points.csv"))
    meas = read_measurements(os.path.join(truth, "measurements.csv"))
    models = strip_models(mission, os.path.join(truth, "calibration.json"))
    height = float(np.mean(gp.xyz[:, 2]))
    rect, _ = rectified_measurements(truth_models(mission, truth), crs, meas, height, sigma_px=0.3,
                                     rng=np.random.default_rng(1))
    idx = {p: k for k, p in enumerate(gp.ids)}

    def errors(res):
        return res.xyz - gp.xyz[[idx[p] for p in res.ids]]

    # --- interactive path -------------------------------------------------------------
    proj = BackProjector(models, crs)
    model = next(iter(models.values()))
    ids = [p for p in dict.fromkeys(rect.ids) if np.count_nonzero(rect.ids == p) == 3][:args.points]
    one = [rect.subset(rect.ids == p) for p in ids]
    back_project(models, crs, one[0], projector=proj)            # the grid is made once
    for clock, what in ((time.perf_counter, "wall"), (time.process_time, "CPU")):
        t_bp, t_int, t_pose = [], [], []
        for sub in one:
            t0 = clock()
            rays, _ = back_project(models, crs, sub, projector=proj)
            t1 = clock()
            intersect_points(models, rays, crs)
            t2 = clock()
            for _ in range(10):
                model.pose(rays.line)
            t3 = clock()
            t_bp.append(t1 - t0), t_int.append(t2 - t1), t_pose.append((t3 - t2) / 10)
        bp, it, pose = (1e3 * np.mean(t) for t in (t_bp, t_int, t_pose))
        print(f"single point, {what} time ({len(one)} points, 3 rays each, mean): back-projection {bp:.1f} ms + "
              f"intersection {it:.1f} ms = {bp + it:.1f} ms; one pose evaluation (3 lines) {pose:.2f} ms, i.e. "
              f"{(bp + it) / pose:.0f} pose-equivalents; load average {os.getloadavg()[0]:.1f}")

    # --- batch ------------------------------------------------------------------------
    t0 = time.perf_counter()
    rays, left = back_project(models, crs, rect)
    t1 = time.perf_counter()
    res = intersect_points(models, rays, crs)
    t2 = time.perf_counter()
    print(f"batch: {len(rect)} plane measurements back-projected in {t1 - t0:.2f} s, {len(res.ids)} points "
          f"intersected in {t2 - t1:.2f} s; {len(left)} rays left out, {len(res.rejections)} rays rejected")

    # --- accuracy ---------------------------------------------------------------------
    clean, _ = rectified_measurements(truth_models(mission, truth), crs, meas, height)
    r0 = intersect_points(models, back_project(models, crs, clean)[0], crs)
    print(f"noise-free plane points: max |error| {np.max(np.abs(errors(r0))) * 1e3:.3f} mm over {len(r0.ids)} points")
    ratio = np.sqrt(np.mean((errors(res) / res.sigma) ** 2, axis=0))
    rms = np.sqrt(np.mean(errors(res) ** 2, axis=0))
    print("0.3 px on the plane: RMS error x/y/z {:.3f}/{:.3f}/{:.3f} m, error/sigma RMS {:.2f}/{:.2f}/{:.2f}"
          .format(*rms, *ratio))
    for coord, name in ((1, "sample"), (0, "line")):
        outcome = {"right ray rejected": 0, "wrong ray rejected": 0, "point left out": 0, "undetected": 0}
        noisy = noisy_measurements(meas, 0.3, np.random.default_rng(3))
        full = [p for p in dict.fromkeys(noisy.ids) if np.count_nonzero(noisy.ids == p) == 3]
        chans = ("forward", "nadir", "backward")
        bad = {}
        for k, p in enumerate(full):
            i = int(np.flatnonzero((noisy.ids == p) & (noisy.channel == chans[k % 3]))[0])
            (noisy.sample if coord else noisy.line)[i] += 5.0
            bad[p] = chans[k % 3]
        rb = intersect_points(models, Rays.from_measurements(noisy), crs)
        rej = {}
        for r in rb.rejections:
            rej.setdefault(r["id"], []).append(r["channel"])
        left = {r["id"] for r in rb.left_out}
        for p, ch in bad.items():
            if p in left:
                outcome["point left out"] += 1
            elif ch in rej.get(p, []):
                outcome["right ray rejected"] += 1
            elif p in rej:
                outcome["wrong ray rejected"] += 1
            else:
                outcome["undetected"] += 1
        print(f"5 px {name} blunder on one ray of each of {len(bad)} 3-ray points: {outcome}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
