"""Issue 5, blunder must-show on a simulated mission: 5 % of the image observations get
errors of 3-50 px, and the adjustment must find them.

    PYTHONPATH=/tmp/pp .venv/bin/python bench/at_blunders.py SIM_FOLDER OUT [--tie-points 4000]
        [--fraction 0.05] [--modes data-snooping robust] [--seed 1]

SIM_FOLDER: a simulated mission (e.g. ``dpa`` from bench/at_dpa.py, geometry only).
Synthetic tie points (bench/at_dpa.py: truth projections plus 0.15 px noise) are added
to the mission's signalized-point measurements; then ``--fraction`` of all image
observations are picked at random and moved by U(3, 50) px with a random sign, in the
line or the sample coordinate (half each). Copies of the measurement files and of
mission.json are written to OUT; the mission is adjusted (stored trajectory, one loop,
offset-drift) without blunders on the clean files and with each ``--modes`` on the
contaminated ones.

Reported per mode (and written to OUT/at_blunders.json):
- found: blunders rejected as observations or with their point (whole-point
  rejections, too few rays left), over all blunders and over the testable ones
  (points with more than two rays: a 2-ray point has no redundancy in the line
  coordinate of the pair that could isolate it);
- good observations rejected: pinned to the observation (the issue's <= 1 %), and
  inside points rejected whole (along-track blunders of points seen once per channel:
  the single line redundancy pins the point, not the channel);
- check-point figures (image, planimetry, height) against the clean run.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sim")
    ap.add_argument("out")
    ap.add_argument("--tie-points", type=int, default=4000)
    ap.add_argument("--fraction", type=float, default=0.05)
    ap.add_argument("--modes", nargs="+", default=["data-snooping", "robust"])
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    from at_dpa import synthetic_tie_points
    from at_on_tiepoints import mission_copy
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.io.measurements_io import Measurements, read_measurements, write_measurements
    from threeline.core.io.mission_io import load_mission
    os.makedirs(a.out, exist_ok=True)
    mission = load_mission(os.path.join(a.sim, "mission.json"))
    tp = os.path.join(a.out, "tie_points.csv")
    synthetic_tie_points(a.sim, a.tie_points, 0.15, a.seed, tp)
    clean = Measurements.concatenate([mission.measurements, read_measurements(tp)])
    clean_csv = os.path.join(a.out, "clean.csv")
    write_measurements(clean_csv, clean)
    rng = np.random.default_rng(500 + a.seed)
    n = len(clean.ids)
    bad = rng.choice(n, int(round(a.fraction * n)), replace=False)
    mag = rng.uniform(3.0, 50.0, bad.size) * rng.choice([-1.0, 1.0], bad.size)
    along = rng.random(bad.size) < 0.5
    dirty = clean.subset(np.ones(n, bool))
    dirty.line = dirty.line.copy()
    dirty.sample = dirty.sample.copy()
    dirty.line[bad[along]] += mag[along]
    dirty.sample[bad[~along]] += mag[~along]
    dirty_csv = os.path.join(a.out, "contaminated.csv")
    write_measurements(dirty_csv, dirty)
    keys = [f"{s}/{p}/{c}" for s, p, c in zip(clean.strip, clean.ids, clean.channel)]
    bad_keys = {keys[i] for i in bad}
    rays = {}
    for p in clean.ids:
        rays[p] = rays.get(p, 0) + 1
    testable = np.array([rays[clean.ids[i]] > 2 for i in bad])

    def run(mission_path, mode, tag):
        res, _ = aerotriangulate_mission(mission_path, os.path.join(a.out, tag),
                                         AdjustmentSettings(blunders=mode), loops=1)
        with open(os.path.join(a.out, tag, "summary.json")) as f:
            return res, json.load(f)

    _, base = run(mission_copy(mission, os.path.join(a.out, "m_clean"), [clean_csv], keep_own=False), "none", "clean")
    rows = {"observations": n, "blunders": int(bad.size), "testable_blunders": int(testable.sum()),
            "clean": {k: base["check"][k] for k in ("rmse_image_px", "rmse_planimetry_m", "rmse_z_m")}}
    dirty_mission = mission_copy(mission, os.path.join(a.out, "m_dirty"), [dirty_csv], keep_own=False)
    for mode in a.modes:
        res, summ = run(dirty_mission, mode, mode)
        rej = {r["key"]: r for r in res.rejected}
        active = dict(zip(res.problem.observations.keys(), res.active))
        found = np.array([keys[i] in rej or not active.get(keys[i], False) for i in bad])
        good = [k for k in rej if k not in bad_keys]
        pinned = [k for k in good if not rej[k]["whole_point"]]
        whole = [k for k in good if rej[k]["whole_point"]]
        n_good = n - bad.size
        row = {"found_all": float(found.mean()), "found_testable": float(found[testable].mean()),
               "good_rejected_pinned": len(pinned), "good_rejected_pinned_fraction": len(pinned) / n_good,
               "good_rejected_in_whole_points": len(whole), "good_in_whole_points_fraction": len(whole) / n_good,
               "points_rejected_whole": int(sum(1 for r in res.rejected if r["whole_point"])),
               "sigma0": summ["sigma0"],
               "check": {k: summ["check"][k] for k in ("rmse_image_px", "rmse_planimetry_m", "rmse_z_m")}}
        rows[mode] = row
        print(mode, json.dumps(row, indent=1))
    print(json.dumps(rows["clean"]))
    with open(os.path.join(a.out, "at_blunders.json"), "w") as f:
        json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
