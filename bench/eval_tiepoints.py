"""Tie points and target detection of a simulated mission against its truth.

    PYTHONPATH=/tmp/pp .venv/bin/python bench/eval_tiepoints.py MISSION_FOLDER [--cell 64]
        [--json out.json] [--output folder] [--results]

Truth model of each strip: truth/<strip>/trajectory.csv with the boresight and lever
arms of truth/calibration.json (the truth trajectory is the true one: no INS terms),
the mission's camera; truth surface: truth/dem.tif. Tie points: the error of every
non-reference observation against the truth projection of the ground point of its
reference observation (core.matching.evaluation). Heights: every tie point's rays
intersected with the truth models, its height above the truth surface (percentiles
of |dh|, share within GSD/3, by slope class, channel combination and number of rays;
`evaluation.tie_point_heights`). Targets: detections against truth/measurements.csv
(noise-free projections of the plate centres).

``--results`` writes the run as one row of the section "Tie points against the
truth (bench/eval_tiepoints.py)" of bench/RESULTS.md: the image-space figures beside
the height-error distribution; a run of the same mission folder, cell and surface
replaces its row.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tracemalloc

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SECTION = "## Tie points against the truth (bench/eval_tiepoints.py)"
HEADER = ("| mission | cell px | surface | tie points (2 / 3+ rays) | wrong > 1 px | image RMS line / sample "
          "(radial) px | within GSD/3: all / 2 rays / 3 rays | abs dh p50 / p95 / p99 / max (m) | mean dh (m) "
          "| within GSD/3 by slope 0-10 / 10-20 / 20-30 / 30+ deg | restart-rejected | s |")



def truth_models(mission):
    from threeline.core.io.calibration_io import read_calibration
    from threeline.core.io.trajectory_io import read_trajectory
    from threeline.core.ins.orientation import strip_models
    folder = mission.folder
    cal = read_calibration(os.path.join(folder, "truth", "calibration.json"))
    cal.strips = {}          # the truth trajectory needs no INS correction
    trajs = {s: read_trajectory(os.path.join(folder, "truth", s, "trajectory.csv")) for s in mission.strip_names}
    return strip_models(mission, calibration=cal, trajectories=trajs)


def truth_surface(mission, exact=True):
    """The simulator's terrain surface, rebuilt exactly from simulation.json (the
    same `place_terrain` call), or truth/dem.tif (a 10 m resampling of it, whose
    height errors of a few dm at the 30 m grid's kinks would show as parallax)."""
    from threeline.core.geometry.terrain import Dem, TerrainSurface
    sim = os.path.join(mission.folder, "simulation.json")
    if exact and os.path.exists(sim):
        from threeline.core.simulation.scene import place_terrain
        t = json.load(open(sim))["terrain"]
        _, surface, _ = place_terrain(t["dem"], mission.frame(), t["surface_bounds_m"], t["base_height_m"],
                                      t["relief_scale"], t["surface_spacing_m"])
        return surface
    return TerrainSurface(Dem.open(os.path.join(mission.folder, "truth", "dem.tif")), mission.frame())


def results_row(out):
    """One table row of ``out`` (main's result) for bench/RESULTS.md."""
    h = out["heights"]

    def pct(d):
        return f"{100 * d['within_gsd_3']:.1f} % of {d['n']}" if d.get("n") else "-"
    rays = {int(k): v for k, v in out["rays"].items()}
    a, hr = out["all"], h["all"]
    three = [v for k, v in h["by_rays"].items() if int(k) >= 3]
    n3 = sum(v["n"] for v in three)
    w3 = sum(v["n"] * v["within_gsd_3"] for v in three) / n3 if n3 else float("nan")
    restart = sum(v.get("restart_failed", 0) for v in out["stats"].values())
    tested = sum(v.get("restart_tested", 0) for v in out["stats"].values())
    return (f"| {os.path.basename(os.path.normpath(out['mission_folder']))} | {out['cell']} | {out['dem']} | "
            f"{out['tie_points']} ({rays.get(2, 0)} / {sum(v for k, v in rays.items() if k >= 3)}) | "
            f"{a['wrong']} of {a['n']} | {a['rms_line_px']:.3f} / {a['rms_sample_px']:.3f} ({a['rms_px']:.3f}) | "
            f"**{100 * hr['within_gsd_3']:.1f} %** / {pct(h['by_rays'].get('2', {}))} / "
            f"{100 * w3:.1f} % of {n3} | {hr['abs_p50_m']:.2f} / {hr['abs_p95_m']:.2f} / {hr['abs_p99_m']:.2f} / "
            f"{hr['abs_max_m']:.2f} | {hr['mean_m']:+.3f} | "
            + " / ".join(pct(v) for v in h["by_slope_deg"].values())
            + f" | {restart} of {tested} | {out['seconds']:.0f} |")


def write_results(out, path=os.path.join(HERE, "RESULTS.md")):
    """Put ``out``'s row into the section SECTION of ``path`` (created at the end if
    missing), replacing the row of the same mission, cell and surface."""
    text = open(path, encoding="utf-8").read() if os.path.exists(path) else "# Benchmarks\n"
    row = results_row(out)
    key = row.split(" | ")[:3]
    intro = ("Written by `bench/eval_tiepoints.py MISSION --cell C --dem SURFACE --results` (`none`: "
             "run_tiepoints' default, the spline surface of the ground points; cell 96 is its default "
             "density). Heights: every tie point's rays intersected with the truth models, its height "
             "above the truth terrain (`evaluation.tie_point_heights`); GSD/3 is 1 m on `mini`. "
             "restart-rejected: two-ray matches rejected by `consistency.restart` of those tested.")
    if SECTION in text:
        head, rest = text.split(SECTION, 1)
        nxt = rest.find("\n## ")
        body, tail = (rest[:nxt], rest[nxt:]) if nxt >= 0 else (rest, "")
        rows = [r for r in body.splitlines() if r.startswith("| ") and r != HEADER
                and r.split(" | ")[:3] != key]
    else:
        head, tail, rows = text.rstrip("\n") + "\n\n", "", []
    rows.append(row)
    section = "\n".join([SECTION, "", intro, "", HEADER, "|" + "---|" * HEADER.count(" | ") + "---|"] + rows)
    with open(path, "w", encoding="utf-8") as f:
        f.write(head + section + "\n" + tail)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("mission")
    ap.add_argument("--cell", type=int, default=64)
    ap.add_argument("--dem", choices=("truth", "dem.tif", "none"), default="dem.tif",
                    help="prediction surface: the exact truth terrain, truth/dem.tif or the mean "
                         "height of the ground points")
    ap.add_argument("--json")
    ap.add_argument("--output")
    ap.add_argument("--no-targets", action="store_true")
    ap.add_argument("--results", action="store_true", help="write the run's row into bench/RESULTS.md")
    a = ap.parse_args(argv)
    from threeline.core.io.measurements_io import read_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.matching.evaluation import (summarize, summarize_heights, tie_point_errors,
                                                    tie_point_heights)
    from threeline.core.matching.tiepoints import TiePointSettings, find_tie_points, prediction_surface
    from threeline.core.progress import PrintFeedback
    mission = load_mission(a.mission)
    tmodels = truth_models(mission)
    tsurf = truth_surface(mission)
    surface = {"truth": tsurf, "dem.tif": None, "none": None}[a.dem]
    if a.dem == "dem.tif":
        surface = prediction_surface(mission, dem=os.path.join(mission.folder, "truth", "dem.tif"))
    elif a.dem == "none":
        surface = prediction_surface(mission)
    out = {"mission": mission.path, "mission_folder": mission.folder, "cell": a.cell, "dem": a.dem}
    t = time.time()
    tracemalloc.start()
    res = find_tie_points(mission, TiePointSettings(cell=a.cell), surface=surface, progress=PrintFeedback())
    out["seconds"] = time.time() - t
    out["peak_traced_mb"] = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    out["tie_points"] = int(len(res.ids))
    out["rays"] = {str(k): int(v) for k, v in enumerate(np.bincount(res.rays)) if v}
    out["stats"] = res.stats
    ids, st, ch, err, ok = tie_point_errors(res.measurements, tmodels, tsurf)
    out["all"] = summarize(err, ok)
    for c in np.unique(ch):
        for s in np.unique(st):
            sel = (ch == c) & (st == s)
            out[f"{s}/{c}"] = summarize(err[sel], ok[sel])
    sim = json.load(open(os.path.join(mission.folder, "simulation.json")))
    gsd = float(sim.get("parameters", {}).get("gsd_m", np.nan))
    out["heights"] = summarize_heights(tie_point_heights(res.measurements, tmodels, tsurf), gsd)
    cov = {s: np.bincount(v.ravel(), minlength=4).tolist() for s, v in res.coverage.items()}
    out["coverage_cells[no texture, not matched, 2 rays, 3+ rays]"] = cov
    if a.output:
        from threeline.core.matching.output import write_tie_point_outputs
        write_tie_point_outputs(res, mission, a.output)
    if not a.no_targets:
        from threeline.core.matching.targets import TargetSettings, detect_targets
        sim = json.load(open(os.path.join(mission.folder, "simulation.json")))
        plate = sim.get("parameters", {}).get("plate_size_m", 1.0)
        psf = sim.get("parameters", {}).get("psf_sigma_px", 0.5)
        # the simulator integrates the footprint with n_sub x n_sub point samples: render
        # the plate model the same way (a real detector integrates: larger render_sub)
        n_sub = int(sim.get("parameters", {}).get("n_sub", 4))
        gp = mission.ground_points
        X = mission.mission_crs().crs_to_m(gp.xyz)
        imgs = {}

        def image(s, c):
            from threeline.core.matching.tiepoints import _load
            return _load(mission, s, c, imgs)
        t = time.time()
        meas, report = detect_targets(res.models, image, gp.ids, X,
                                      TargetSettings(plate_size_m=plate, psf_sigma_px=psf, boresight_sigma_deg=0.05,
                                                     render_sub=n_sub),
                                      surface=surface)
        out["targets_seconds"] = time.time() - t
        truth = read_measurements(os.path.join(mission.folder, "truth", "measurements.csv"))
        key = {(i, s, c): (l, p)
               for i, s, c, l, p in zip(truth.ids, truth.strip, truth.channel, truth.line, truth.sample)}
        # visible targets: in the truth measurements (they list the points the simulator saw)
        found = {(i, s, c): (l, p) for i, s, c, l, p in zip(meas.ids, meas.strip, meas.channel, meas.line, meas.sample)}
        e = np.array([np.subtract(found[k], key[k]) for k in found if k in key])
        out["targets"] = {"visible": len(key), "found": int(sum(k in found for k in key)),
                          "found_fraction": float(np.mean([k in found for k in key])) if key else float("nan"),
                          "false": int(sum(k not in key for k in found)),
                          "rms_px": float(np.sqrt(np.mean(np.sum(e ** 2, axis=1)))) if e.size else float("nan"),
                          "rms_line_px": float(np.sqrt(np.mean(e[:, 0] ** 2))) if e.size else float("nan"),
                          "rms_sample_px": float(np.sqrt(np.mean(e[:, 1] ** 2))) if e.size else float("nan"),
                          "max_px": float(np.max(np.hypot(*e.T))) if e.size else float("nan")}
    print(json.dumps(out, indent=1, default=float))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1, default=float)
    if a.results:
        print("wrote", write_results(out))
    return out


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
