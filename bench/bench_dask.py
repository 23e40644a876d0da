"""Issue 16: ortho of a 3-strip block on the local executor and on 1 and 2 local Dask workers.

    PYTHONPATH=build/qgis-config/profiles/default/python/plugins \
        .venv/bin/python bench/bench_dask.py [--out build/bench_dask] [--n-lines 6000] [--results]

The simulator's ``block`` preset (3 strips, binning 4, truth DEM, calibration and
images; ``--n-lines`` per strip) is made once in OUT. Then the nadir ortho of every
strip (indirect, bilinear, on the truth DEM with the truth calibration) is made three
ways: in this process (core/products/ortho.py, threads: the run without a SCHEDULER),
and per tile (core/products/tiled.py) on a ``dask.distributed.LocalCluster`` of 1 and
2 worker processes of one thread each (``THREELINE_THREADS=1`` in the workers). The
figures: wall time per strip and in total, Dask's overhead on one machine (1 worker
against the local run), the speed-up from 1 to 2 workers (on a machine shared with
other jobs it is bounded by the free cores), the tiles and the per-tile cost (task
seconds summed over the tiles / tiles: the measured cost behind docs/scaling.md), and
the largest difference of the Dask products from the local ones (DN). ``--results``
writes the section of bench/RESULTS.md. ``--per-tile`` only measures, in this process
and one thread, the CPU seconds of the strip geometry and of 4 ortho tiles inside
strip01 (``core/products/tiled.ortho_tile``): the costs docs/scaling.md starts from.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def _ortho_all(folder, out, scheduler=None):
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products import tiled
    m = load_mission(folder)
    rows = []
    for s in m.strip_names:
        t = time.perf_counter()
        summ = tiled.ortho(folder, os.path.join(out, f"{s}.tif"), os.path.join(folder, "truth", "dem.tif"), strip=s,
                           calibration=os.path.join(folder, "truth", "calibration.json"), scheduler=scheduler)
        rows.append({"strip": s, "seconds": time.perf_counter() - t, "tiles": summ.get("tiles"),
                     "task_s": summ.get("task_s"), "context_s": summ.get("context_s"),
                     "assemble_s": summ.get("assemble_s"),
                     "cells": summ["cols"] * summ["rows"]})
    return rows


def tile_costs(folder):
    """CPU seconds of the geometry of strip01 (nadir) and of 4 of its ortho tiles."""
    import dataclasses
    import tempfile

    from threeline.core.products import ortho as O
    from threeline.core.products import tiled
    cal, dem = os.path.join(folder, "truth", "calibration.json"), os.path.join(folder, "truth", "dem.tif")
    job = tiled.ProductJob("ortho", os.path.join(folder, "mission.json"), "strip01", "nadir", cal, None, "navigation",
                           "indirect", "bilinear", None, dtm=dem,
                           settings=tuple(dataclasses.asdict(O.OrthoSettings()).items()))
    t = time.process_time()
    ctx = tiled._context(job)
    geometry = time.process_time() - t
    g = ctx["grid"]
    with tempfile.TemporaryDirectory() as d:
        warp = O.warp_dtm(dem, g, ctx["crs"].wkt(), d)
        wins = [(c, min(g.cols, c + 512), r, min(g.rows, r + 512)) for r in range(0, g.rows, 512)
                for c in range(0, g.cols, 512)]
        cpu = []
        for w in wins[len(wins) // 2 - 2:len(wins) // 2 + 2]:
            t = time.process_time()
            tiled.ortho_tile(job, w, warp, d)
            cpu.append(time.process_time() - t)
    return {"geometry_cpu_s": geometry, "tile_cpu_s": cpu, "tiles": len(wins), "grid": [g.cols, g.rows],
            "load": os.getloadavg()[0]}


def _max_diff(a, b):
    import numpy as np
    from osgeo import gdal
    da, db = gdal.Open(a).ReadAsArray().astype(int), gdal.Open(b).ReadAsArray().astype(int)
    return int(np.abs(da - db).max()) if da.shape == db.shape else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "build", "bench_dask"))
    ap.add_argument("--n-lines", type=int, default=6000)
    ap.add_argument("--results", action="store_true")
    ap.add_argument("--per-tile", action="store_true", help="only the per-tile CPU costs (one thread)")
    a = ap.parse_args()

    from threeline.core.simulation.simulate import simulate_mission
    folder = os.path.join(a.out, f"block_{a.n_lines}")
    if not os.path.exists(os.path.join(folder, "mission.json")):
        t = time.perf_counter()
        simulate_mission("block", seed=1, output_folder=folder, n_lines=a.n_lines)
        print(f"simulated in {time.perf_counter() - t:.0f} s", flush=True)
    if a.per_tile:
        os.environ["THREELINE_THREADS"] = "1"
        print(json.dumps(tile_costs(folder)))
        return
    import distributed
    runs = {}
    out = os.path.join(a.out, "local")
    os.makedirs(out, exist_ok=True)
    runs["local"] = _ortho_all(folder, out)
    print("local", json.dumps(runs["local"]), flush=True)
    os.environ["THREELINE_THREADS"] = "1"          # inherited by the worker processes
    for n in (1, 2):
        with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit="2GiB",
                                      dashboard_address=None) as cluster:
            key = f"dask {n} worker" + ("s" if n > 1 else "")
            out_n = os.path.join(a.out, f"dask{n}")
            os.makedirs(out_n, exist_ok=True)
            runs[key] = _ortho_all(folder, out_n, cluster.scheduler_address)
            for r in runs[key]:
                r["max_diff_dn"] = _max_diff(os.path.join(out, f"{r['strip']}.tif"),
                                             os.path.join(out_n, f"{r['strip']}.tif"))
            print(key, json.dumps(runs[key]), flush=True)
    os.environ.pop("THREELINE_THREADS")
    total = {k: sum(r["seconds"] for r in v) for k, v in runs.items()}
    d1, d2 = runs["dask 1 worker"], runs["dask 2 workers"]
    tiles = sum(r["tiles"] for r in d1)
    per_tile = sum(r["task_s"] for r in d1) / tiles
    ctx = sum(r["context_s"] for r in d1) / tiles
    assemble = sum(r["assemble_s"] for r in d1) / tiles
    lines = ["| run | " + " | ".join(r["strip"] for r in runs["local"]) + " | total s |",
             "|---|" + "---|" * (len(runs["local"]) + 1)]
    for k, v in runs.items():
        lines.append(f"| {k} | " + " | ".join(f"{r['seconds']:.1f}" for r in v) + f" | {total[k]:.1f} |")
    text = "\n".join([
        f"Command: `PYTHONPATH=build/qgis-config/profiles/default/python/plugins .venv/bin/python "
        f"bench/bench_dask.py --n-lines {a.n_lines} --results` (2 cores shared with other jobs).",
        "",
        f"Simulated `block` preset, {a.n_lines} lines per strip (binning 4: 3000 detectors), nadir ortho on "
        "the truth DEM (indirect, bilinear), wall seconds per strip:",
        "", *lines, "",
        f"- Dask overhead on one machine (1 worker / local threads): x{total['dask 1 worker'] / total['local']:.2f}",
        f"- speed-up 1 -> 2 workers: x{total['dask 1 worker'] / total['dask 2 workers']:.2f}",
        f"- {tiles} tiles of 512 x 512 cells; per-tile task cost {per_tile:.2f} s (of which {ctx:.2f} s "
        "for the geometry, built once per worker and strip, amortized over the tiles); assembly of the "
        f"product in the driver {assemble:.3f} s per tile",
        f"- largest difference of the Dask orthos from the local ones: "
        f"{max(r['max_diff_dn'] for r in d1 + d2)} DN"])
    print(text)
    with open(os.path.join(a.out, "bench_dask.json"), "w") as f:
        json.dump({"runs": runs, "per_tile_s": per_tile, "context_per_tile_s": ctx, "assemble_per_tile_s": assemble,
                   "tiles": tiles}, f, indent=1)
    if a.results:
        from results_md import write_section
        title = "## Ortho on Dask (issue 16, bench/bench_dask.py)"
        write_section(title, title + "\n\n" + text.strip() + "\n")


if __name__ == "__main__":
    main()
