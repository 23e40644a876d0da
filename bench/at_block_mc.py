"""Issue 5, separability must-show on the simulator's ``block`` preset: is the shared
boresight recovered within 3 of its reported sigmas, and are those sigmas realistic?

    PYTHONPATH=/tmp/pp .venv/bin/python bench/at_block_mc.py OUT [--seeds 1 2 ... ] [--tie-points 3000]

For every seed: ``simulate_mission("block", seed, render_images=False)`` (3 strips,
alternating directions, a +-10 deg roll swing in strip 2, navigation IMU, eq. 2 INS errors
on the stored trajectories, 6 control points), synthetic tie points as in
bench/at_dpa.py (truth projections + 0.15 px, in every channel of every strip that
sees them), then ``aerotriangulate_mission`` (loops=1, offset-drift with the default a
priori offset sigma 0.05 deg, boresight free). Per seed and axis: the boresight error
against truth/calibration.json and the reported sigma (calibration.json
``boresight_sigma_deg``). Monte Carlo: the RMS of error / sigma over the seeds (1 for
realistic sigmas; the must-show allows 0.7-1.3) and the empirical standard deviation
of the errors against the RMS of the reported sigmas. Writes OUT/at_block_mc.json.
The roll boresight and the strips' roll offsets are rotations about the same body axis
in every strip, whatever the flight direction: only their a priori sigmas split them,
so the roll sigma is realistic only when the prior matches how the offsets scatter
(``--offset-sigma-deg 0.01 0.01 0.03``, the simulator's).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--tie-points", type=int, default=3000)
    ap.add_argument("--offset-sigma-deg", type=float, nargs=3, default=None,
                    help="a priori sigmas of the per-strip INS offsets r0 p0 h0 (default: the "
                         "adjustment's 0.05 deg; the simulator draws them with 0.01 0.01 0.03)")
    ap.add_argument("--tag", default="")
    a = ap.parse_args()
    from at_dpa import synthetic_tie_points
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.simulation.simulate import simulate_mission
    rows = []
    for seed in a.seeds:
        t = time.perf_counter()
        sim_dir = os.path.join(a.out, f"block_s{seed}")
        if not os.path.exists(os.path.join(sim_dir, "mission.json")):
            simulate_mission("block", seed=seed, output_folder=sim_dir, render_images=False)
        extra = []
        if a.tie_points:
            tp = os.path.join(a.out, f"tie_points_s{seed}.csv")
            synthetic_tie_points(sim_dir, a.tie_points, 0.15, seed, tp)
            extra = [tp]
        out = os.path.join(a.out, f"at_s{seed}{a.tag}")
        settings = AdjustmentSettings()
        if a.offset_sigma_deg:
            settings.offset_sigma = tuple(np.radians(a.offset_sigma_deg))
        aerotriangulate_mission(os.path.join(sim_dir, "mission.json"), out, settings, loops=1,
                                extra_measurements=extra)
        with open(os.path.join(out, "calibration.json")) as f:
            est = json.load(f)
        with open(os.path.join(sim_dir, "truth", "calibration.json")) as f:
            truth = json.load(f)
        with open(os.path.join(out, "summary.json")) as f:
            summ = json.load(f)
        err = np.subtract(est["boresight_deg"], truth["boresight_deg"])
        sig = np.asarray(est["boresight_sigma_deg"], float)
        row = {"seed": seed, "error_deg": err.tolist(), "sigma_deg": sig.tolist(),
               "normalized": (err / sig).tolist(), "check_image_px": summ["check"]["rmse_image_px"],
               "sigma0": summ["sigma0"], "seconds": time.perf_counter() - t}
        rows.append(row)
        print(json.dumps(row), flush=True)
    E = np.array([r["error_deg"] for r in rows])
    S = np.array([r["sigma_deg"] for r in rows])
    Z = E / S
    mc = {"seeds": len(rows),
          "rms_normalized": np.sqrt(np.mean(Z ** 2, axis=0)).tolist(),
          "max_abs_normalized": np.abs(Z).max(axis=0).tolist(),
          "empirical_std_deg": E.std(axis=0, ddof=1).tolist() if len(rows) > 1 else None,
          "rms_error_deg": np.sqrt(np.mean(E ** 2, axis=0)).tolist(),
          "rms_reported_sigma_deg": np.sqrt(np.mean(S ** 2, axis=0)).tolist()}
    print(json.dumps(mc, indent=1))
    with open(os.path.join(a.out, f"at_block_mc{a.tag}.json"), "w") as f:
        json.dump({"rows": rows, "monte_carlo": mc}, f, indent=1)


if __name__ == "__main__":
    main()
