"""Issue 16: the block adjustment at scale on one machine.

    PYTHONPATH=build/qgis-config/profiles/default/python/plugins \
        .venv/bin/python bench/at_block_scaling.py [--strips 10 25 50] [--json OUT.json] [--results]

A geometry-only block per size (tests/core/adjustment_synthetic.make_grid_block:
parallel east-west lines 1.6 km apart with a 3 km swath, about one north-south cross
strip per 5 strips, one shared true boresight, true offset/drift per strip, about 6
points per km2 observed in every channel of every strip that sees them, 0.3 px noise,
one control point per 3 strips) solved with core/adjustment/bundle.py (offset-drift,
boresight free). Each size runs in a subprocess of its own, so that its peak memory
(``ru_maxrss``) is its own: the figures are the time to build the problem (simulation,
not the adjustment), the adjustment's wall time and iterations, the peak resident
memory after the problem was built and after the solution, the boresight error
against the truth, and the sparsity of the reduced normal matrix S of the calibration
unknowns (share of strip-by-strip blocks that are zero, and whether they are zero
exactly where two strips have no common point). ``--results`` writes the section of
bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests", "core"))


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def one(n_strips, seed=1):
    """The figures of one block size (run in its own process)."""
    import numpy as np
    from adjustment_synthetic import make_grid_block

    from threeline.core.adjustment.bundle import AdjustmentSettings, Bundle
    t = time.perf_counter()
    problem, truth = make_grid_block(n_strips, seed=seed)
    build_s = time.perf_counter() - t
    rss_built = _rss_mb()
    t = time.perf_counter()
    bundle = Bundle(problem, AdjustmentSettings())
    result = bundle.run()
    solve_s = time.perf_counter() - t
    rss_solved = _rss_mb()
    # sparsity of S at the solution
    S, *_ = bundle._reduce(bundle.normal_system(keep=False), 0.0)
    labels = bundle.params.labels_of_columns()
    names = list(problem.strips)
    cols = {n: [k for k, lab in enumerate(labels) if lab.startswith(n + ".")] for n in names}
    obs = problem.observations
    pts = {n: set(obs.point_id[obs.strip == n]) for n in names}
    zero = agree = 0
    for a in names:
        for b in names:
            z = not np.any(S[np.ix_(cols[a], cols[b])] != 0)
            zero += z
            agree += z == (not (pts[a] & pts[b]))
    bore_err = np.degrees(np.abs(result.params["boresight"].value - truth["boresight"])).max()
    return {"strips": n_strips, "observations": int(obs.line.size), "points": int(result.points.X.shape[0]),
            "unknowns": int(S.shape[0]), "build_s": build_s, "solve_s": solve_s, "iterations": result.iterations,
            "converged": bool(result.converged), "rss_built_mb": rss_built, "rss_peak_mb": rss_solved,
            "zero_blocks": zero / len(names) ** 2, "zero_exactly_without_common_points": agree == len(names) ** 2,
            "boresight_error_deg": float(bore_err)}


def table(rows):
    out = ["| strips | observations | points | unknowns | adjustment s | iterations | peak RSS MB (built / solved) "
           "| zero blocks of S | zero exactly where no common point | boresight error deg |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['strips']} | {r['observations']} | {r['points']} | {r['unknowns']} | {r['solve_s']:.1f} "
                   f"| {r['iterations']} | {r['rss_built_mb']:.0f} / {r['rss_peak_mb']:.0f} "
                   f"| {100 * r['zero_blocks']:.0f} % | {'yes' if r['zero_exactly_without_common_points'] else 'NO'} "
                   f"| {r['boresight_error_deg']:.5f} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--strips", type=int, nargs="+", default=[10, 25, 50])
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--json")
    ap.add_argument("--results", action="store_true", help="write the section of bench/RESULTS.md")
    ap.add_argument("--from-json", help="the rows of an earlier run (--json) instead of running")
    ap.add_argument("--note", default="2 cores shared with other jobs: absolute times are pessimistic, their growth "
                    "is the figure", help="the machine's state, for the RESULTS.md text")
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one)))
        return
    rows = []
    if a.from_json:
        with open(a.from_json) as f:
            rows = json.load(f)
    for n in [] if a.from_json else a.strips:
        p = subprocess.run([sys.executable, os.path.abspath(__file__), "--one", str(n)], capture_output=True,
                           text=True, check=True)
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]), flush=True)
    sizes = " ".join(str(r["strips"]) for r in rows)
    text = ("Command: `PYTHONPATH=build/qgis-config/profiles/default/python/plugins OPENBLAS_NUM_THREADS=1 nice -n 10 "
            f".venv/bin/python bench/at_block_scaling.py --strips {sizes} --results` ({a.note}).\n\n"
            "Geometry-only blocks (tests/core/adjustment_synthetic.make_grid_block): parallel east-west lines "
            "1.6 km apart (3 km swath, 47 % side overlap), one north-south cross strip per 5 strips, one "
            "shared true boresight, true offset/drift per strip, 6 points per km2 seen in every channel of every "
            "strip over them, 0.3 px noise, one control point per 3 strips; offset-drift model, boresight free "
            "(6 unknowns per strip + 3). The block grows in both directions (the lines get longer with the "
            "cross strips), so the observations grow faster than the strips. Adjustment = `Bundle(...).run()` "
            "(approximations, iterations, quality figures); peak RSS = the process's high-water mark after "
            "building the problem / after the adjustment (its own process per size).\n\n" + table(rows))
    if len(rows) > 1:
        import math
        steps = []
        for a0, a1 in zip(rows[:-1], rows[1:]):
            k = math.log(a1["solve_s"] / a0["solve_s"]) / math.log(a1["observations"] / a0["observations"])
            km = math.log(a1["rss_peak_mb"] / a0["rss_peak_mb"]) / math.log(a1["observations"] / a0["observations"])
            steps.append(f"{a0['strips']} -> {a1['strips']}: x{a1['observations'] / a0['observations']:.1f} "
                         f"observations, time x{a1['solve_s'] / a0['solve_s']:.1f} (exponent {k:.2f}), peak memory "
                         f"x{a1['rss_peak_mb'] / a0['rss_peak_mb']:.1f} (exponent {km:.2f})")
        text += "\n\nGrowth between sizes: " + "; ".join(steps) + "."
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    if a.results:
        from results_md import write_section
        title = "## Block adjustment at scale (issue 16, bench/at_block_scaling.py)"
        write_section(title, title + "\n\n" + text.strip() + "\n")


if __name__ == "__main__":
    main()
