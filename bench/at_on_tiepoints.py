"""Aerotriangulation on automatic tie points against the same on perfect tie points.

    PYTHONPATH=/tmp/pp .venv/bin/python bench/at_on_tiepoints.py SIMULATED_MISSION [--cell 64]
        [--work folder] [--json out.json]

1. tie points of the mission (core.matching, a priori model, truth/dem.tif for the
   prediction);
2. "perfect" tie points: the same points and observations, each replaced by the truth
   projection of the point's ground point (truth ray of the reference observation on
   the exact truth terrain, bench/eval_tiepoints.py);
3. two copies of mission.json naming the mission's own measurements (control / check,
   manual) plus either tie point set; core.adjustment.loop.aerotriangulate_mission on
   both; the check-point figures of summary.json side by side, with their ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import sys


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def mission_copy(mission, folder, measurement_paths, keep_own=True):
    """A mission.json in ``folder`` naming the mission's files by absolute path, with
    ``measurement_paths`` added to (``keep_own``) or instead of its measurement files."""
    os.makedirs(folder, exist_ok=True)
    d = json.load(open(mission.path))
    base = mission.folder

    def ab(p):
        return os.path.normpath(os.path.join(base, p))

    d["camera"] = ab(d["camera"]) if "camera" in d else d.get("camera")
    d["strips"] = [ab(p) for p in d["strips"]]
    if d.get("ground_points"):
        d["ground_points"] = ab(d["ground_points"])
    own = [ab(p) for p in d.get("measurements", [])] if keep_own else []
    d["measurements"] = own + [os.path.abspath(p) for p in measurement_paths]
    d.pop("simulation", None)
    path = os.path.join(folder, "mission.json")
    json.dump(d, open(path, "w"), indent=1)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("mission")
    ap.add_argument("--cell", type=int, default=64)
    ap.add_argument("--work", default="/tmp/threeline_at_on_tiepoints")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    from eval_tiepoints import truth_models, truth_surface
    from threeline.core.adjustment.loop import aerotriangulate_mission
    from threeline.core.io.measurements_io import Measurements, write_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.matching.evaluation import summarize, tie_point_errors
    from threeline.core.matching.tiepoints import TiePointSettings, find_tie_points, free_id_start, prediction_surface
    mission = load_mission(a.mission)
    surface = prediction_surface(mission, dem=os.path.join(mission.folder, "truth", "dem.tif"))
    st = TiePointSettings(cell=a.cell, first_id=free_id_start(mission))
    res = find_tie_points(mission, st, surface=surface)
    tm, ts = truth_models(mission), truth_surface(mission)
    ids, strip, channel, err, ok = tie_point_errors(res.measurements, tm, ts)
    m = res.measurements
    perfect = Measurements(m.ids.copy(), m.strip.copy(), m.channel.copy(), m.line.copy(), m.sample.copy(),
                           m.sigma_px.copy(), m.source.copy())
    index = {(i, s, c): k for k, (i, s, c) in enumerate(zip(m.ids, m.strip, m.channel))}
    for i, s, c, e, o in zip(ids, strip, channel, err, ok):
        k = index[(i, s, c)]
        if o:
            perfect.line[k] -= e[0]
            perfect.sample[k] -= e[1]
    os.makedirs(a.work, exist_ok=True)
    out = {"tie_points": int(len(res.ids)), "tie_accuracy": summarize(err, ok)}
    for name, meas in (("matched", m), ("perfect", perfect)):
        mp = os.path.join(a.work, name, "tie_measurements.csv")
        os.makedirs(os.path.dirname(mp), exist_ok=True)
        write_measurements(mp, meas)
        mj = mission_copy(mission, os.path.join(a.work, name), [mp])
        result, paths = aerotriangulate_mission(mj, os.path.join(a.work, name, "at"))
        out[name] = json.load(open(os.path.join(a.work, name, "at", "summary.json")))
    keys = ("rmse_x_m", "rmse_y_m", "rmse_z_m", "rmse_image_px")
    out["ratio_matched_over_perfect"] = {k: out["matched"]["check"][k] / out["perfect"]["check"][k]
                                         for k in keys if out["perfect"]["check"].get(k)}
    print(json.dumps({k: out[k] for k in ("tie_points", "tie_accuracy", "ratio_matched_over_perfect")}, indent=1))
    for name in ("matched", "perfect"):
        print(name, {k: out[name].get(k) for k in ("converged", "sigma0", "image_rmse_px")}, out[name]["check"])
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1, default=float)
    return out


if __name__ == "__main__":
    main()
