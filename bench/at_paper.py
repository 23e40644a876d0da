"""Issue 5, "beat the paper" with automatic tie points: the rendered ``dpa`` strip with
the paper's faulty Sagem IMU, tie points from ``core.matching`` on its images, then the
aerotriangulation with orientation fixes for the ``sagem-faulty`` IMU and (same images,
same tie points) the nominal ``sagem`` IMU.

    PYTHONPATH=/tmp/pp .venv/bin/python bench/at_paper.py RENDERED SAGEM_GEOMETRY OUT
        [--cell 110] [--fix-lines 50] [--loops 3] [--other sagem-noisy=FOLDER]

RENDERED: ``simulate_mission("dpa", seed=1, imu_grade="sagem-faulty",
store_trajectory=False)`` with images (about 25 min). SAGEM_GEOMETRY: the same seed
with ``imu_grade="sagem"``, ``render_images=False`` (bench/at_dpa.py --imu sagem): the
true flight and therefore the images are the same; only the IMU records differ, so the
tie points measured on the rendered images serve both. The tie points use the EKF
mechanization of the faulty IMU and truth/dem.tif for the prediction, no signalized
points (the mission's manual measurements are the control and check points). Writes
OUT/tie_points.csv, OUT/<grade>_<model>/ (adjustment outputs) and OUT/at_paper.json.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("rendered")
    ap.add_argument("sagem")
    ap.add_argument("out")
    ap.add_argument("--other", nargs="*", default=[],
                    help="GRADE=FOLDER: more geometry-only missions of the same seed (e.g. sagem-noisy)")
    ap.add_argument("--cell", type=int, default=110)
    ap.add_argument("--fix-lines", type=int, default=50)
    ap.add_argument("--loops", type=int, default=3)
    a = ap.parse_args()
    from at_dpa import attitude_error_deg
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.matching.tiepoints import TiePointSettings, run_tiepoints
    from threeline.core.progress import PrintFeedback
    os.makedirs(a.out, exist_ok=True)
    tp = os.path.join(a.out, "tie_points.csv")
    rows = {}
    if not os.path.exists(tp):
        t = time.perf_counter()
        summ = run_tiepoints(os.path.join(a.rendered, "mission.json"), tp,
                             dem=os.path.join(a.rendered, "truth", "dem.tif"),
                             settings=TiePointSettings(cell=a.cell), signalized=False, ins_grade="sagem-faulty",
                             progress=PrintFeedback())
        rows["tie_points"] = {"seconds": time.perf_counter() - t, "tie_points": summ["tie_points"],
                              "observations": summ["observations"], "rays": summ["rays"]}
        print(json.dumps(rows["tie_points"]), flush=True)
    runs = [("sagem-faulty", a.rendered, "offset-drift", False),
            ("sagem-faulty", a.rendered, "orientation-fixes", True),
            ("sagem", a.sagem, "offset-drift", False), ("sagem", a.sagem, "orientation-fixes", True)]
    for o in a.other:
        g, f = o.split("=", 1)
        runs += [(g, f, "offset-drift", False), (g, f, "orientation-fixes", True)]
    for grade, folder, model, with_tp in runs:
        tag = f"{grade}_{model}" + ("_tp" if with_tp else "")
        t = time.perf_counter()
        res, _ = aerotriangulate_mission(os.path.join(folder, "mission.json"), os.path.join(a.out, tag),
                                         AdjustmentSettings(attitude_model=model, fix_interval_lines=a.fix_lines),
                                         loops=a.loops, ins_method="ekf", ins_grade=grade,
                                         extra_measurements=[tp] if with_tp else [])
        with open(os.path.join(a.out, tag, "summary.json")) as f:
            s = json.load(f)
        att = attitude_error_deg(res, folder)
        rows[tag] = {"seconds": time.perf_counter() - t, "sigma0": s["sigma0"], "check": s["check"],
                     "model_test": s["model_test"], "loop": s["loop"]["history"],
                     "attitude_error_max_deg": {k: float(v[1].max()) for k, v in att.items()}}
        c = s["check"]
        print(tag, f"sigma0 {s['sigma0']:.2f}  check {c['rmse_image_px']:.3f} px  "
                   f"{c['rmse_planimetry_m']:.3f} m  {c['rmse_z_m']:.3f} m", flush=True)
    with open(os.path.join(a.out, "at_paper.json"), "w") as f:
        json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
