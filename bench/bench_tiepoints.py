"""Throughput of the automatic tie points on a simulated strip.

    PYTHONPATH=/tmp/pp .venv/bin/python bench/bench_tiepoints.py MISSION [--cell 128] [--dem truth|none]

Reports tie points, observations, wall time of the whole step (reading the strips,
interest points, boresight refinement, prediction maps, NCC + LSM, back-matching,
closure), tie points per second, per Mpixel of the reference channel and per second
per Mpixel, and the peak memory (tracemalloc of the Python heap incl. numpy, and the
process's maximum resident set size).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import time
import tracemalloc

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("mission")
    ap.add_argument("--cell", type=int, default=128)
    ap.add_argument("--dem", choices=("truth", "none"), default="truth",
                    help="prediction surface: truth/dem.tif or the mean ground-point height")
    ap.add_argument("--map-steps", type=float, nargs=2, default=(None, None),
                    help="node spacing (lines, samples) of the prediction maps (default: from the strip)")
    ap.add_argument("--trace", action="store_true", help="tracemalloc peak (slows numpy code)")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    from threeline.core.io.mission_io import load_mission
    from threeline.core.matching.tiepoints import TiePointSettings, find_tie_points, prediction_surface
    from threeline.core.progress import PrintFeedback
    mission = load_mission(a.mission)
    if a.trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    dem = os.path.join(mission.folder, "truth", "dem.tif") if a.dem == "truth" else None
    surface = prediction_surface(mission, dem=dem)
    images = {}
    st = TiePointSettings(cell=a.cell, map_line_step=a.map_steps[0], map_sample_step=a.map_steps[1])
    res = find_tie_points(mission, st, surface=surface, images=images, progress=PrintFeedback())
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] if a.trace else float("nan")
    if a.trace:
        tracemalloc.stop()
    ref = [v for k, v in images.items() if len(k) == 2 and k[1] == "nadir"]
    mpix = sum(v.size for v in ref) / 1e6
    out = {"mission": mission.path, "strips": mission.strip_names,
           "reference_shape": [list(v.shape) for v in ref], "reference_mpix": mpix, "cell_px": a.cell,
           "tie_points": int(len(res.ids)), "observations": int(len(res.measurements)),
           "rays": {str(k): int(v) for k, v in enumerate(np.bincount(res.rays)) if v},
           "wall_s": wall, "tie_points_per_s": len(res.ids) / wall, "tie_points_per_mpix": len(res.ids) / mpix,
           "mpix_per_s": mpix / wall, "peak_traced_mib": peak / 2 ** 20,
           "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "stage_seconds": {k: v.get("seconds") for k, v in res.stats.items() if "seconds" in v}}
    print(json.dumps(out, indent=1))
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1)
    return out


if __name__ == "__main__":
    main()
