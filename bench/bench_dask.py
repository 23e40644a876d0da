"""Issue 16: ortho of a 3-strip block on the local executor and on 1 and 2 local Dask workers.

    PYTHONPATH=build/qgis-config/profiles/default/python/plugins \
        .venv/bin/python bench/bench_dask.py [--out build/bench_dask] [--n-lines 1500] [--binning 8] [--results]

The simulator's ``block`` preset (3 strips, truth DEM, calibration and images;
``--n-lines`` per strip, ``--binning`` detectors binned into one) is made once in OUT.
Then the nadir ortho of every strip (indirect, bilinear, on the truth DEM with the truth
calibration) is made four ways: in this process (core/products/ortho.py: the run
without a SCHEDULER) on 2 threads and on 1 (``THREELINE_THREADS``), and per tile
(core/products/tiled.py) on a ``dask.distributed.LocalCluster`` of 1 and 2 worker
processes of one thread each (``THREELINE_THREADS=1`` in the workers). The figures:
wall and CPU seconds (this process and the worker processes, psutil) per run, the load
average during each strip, Dask's overhead on one machine (1 worker against the local
run on 1 thread), the speed-up with 2 workers, the tiles and the per-tile cost (task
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


def _cpu_s():
    """CPU seconds (user + system) of this process and of its live child processes (the
    LocalCluster's workers)."""
    import psutil
    me = psutil.Process()
    total = sum(me.cpu_times()[:2])
    for c in me.children(recursive=True):
        try:
            total += sum(c.cpu_times()[:2])
        except psutil.NoSuchProcess:
            pass
    return total


def _ortho_all(folder, out, scheduler=None):
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products import tiled
    m = load_mission(folder)
    rows = []
    for s in m.strip_names:
        t, cpu, load = time.perf_counter(), _cpu_s(), os.getloadavg()[0]
        summ = tiled.ortho(folder, os.path.join(out, f"{s}.tif"), os.path.join(folder, "truth", "dem.tif"), strip=s,
                           calibration=os.path.join(folder, "truth", "calibration.json"), scheduler=scheduler)
        rows.append({"strip": s, "seconds": time.perf_counter() - t, "cpu_s": _cpu_s() - cpu,
                     "load": (load + os.getloadavg()[0]) / 2, "tiles": summ.get("tiles"),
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


def report(runs, a):
    """The RESULTS.md text of the runs and its figures."""
    wall = {k: sum(r["seconds"] for r in v) for k, v in runs.items()}
    cpu = {k: sum(r["cpu_s"] for r in v) for k, v in runs.items()}
    load = {k: sum(r["load"] for r in v) / len(v) for k, v in runs.items()}
    l1, l2, d1, d2 = "local, 1 thread", "local, 2 threads", "dask 1 worker", "dask 2 workers"
    tiles = sum(r["tiles"] for r in runs[d1])
    per_tile = sum(r["task_s"] for r in runs[d1]) / tiles
    ctx = sum(r["context_s"] for r in runs[d1]) / tiles
    assemble = sum(r["assemble_s"] for r in runs[d1]) / tiles
    names = [r["strip"] for r in runs[l2]]
    lines = ["| run | " + " | ".join(f"{n} wall s" for n in names) + " | wall s | CPU s | load average |",
             "|---|" + "---|" * (len(names) + 3)]
    for k, v in runs.items():
        lines.append(f"| {k} | " + " | ".join(f"{r['seconds']:.1f}" for r in v)
                     + f" | {wall[k]:.1f} | {cpu[k]:.1f} | {load[k]:.1f} |")
    summary = {"tiles": tiles, "per_tile_s": per_tile, "context_per_tile_s": ctx, "assemble_per_tile_s": assemble,
               "overhead_wall": wall[d1] / wall[l1], "overhead_cpu": cpu[d1] / cpu[l1],
               "speedup_dask": wall[d1] / wall[d2], "speedup_local": wall[l1] / wall[l2],
               "max_diff_dn": max(r["max_diff_dn"] for r in runs[d1] + runs[d2])}
    text = "\n".join([
        f"Command: `PYTHONPATH=build/qgis-config/profiles/default/python/plugins nice -n 10 .venv/bin/python "
        f"bench/bench_dask.py --n-lines {a.n_lines} --binning {a.binning} --results` (2 cores shared with the "
        "other helpers' jobs; the load average of each run is in the table).",
        "",
        f"Simulated `block` preset (3 strips), {a.n_lines} lines per strip, binning {a.binning} "
        f"({12000 // a.binning} detectors), nadir ortho of every strip on the truth DEM (indirect, bilinear, "
        "GSD cells) with the truth calibration. CPU s = user + system seconds of this process and of the "
        "LocalCluster's worker processes (what the run costs whatever the other jobs take).",
        "", *lines, "",
        f"- Dask's overhead on one machine, 1 worker against the local run on 1 thread: "
        f"x{summary['overhead_wall']:.2f} wall, x{summary['overhead_cpu']:.2f} CPU",
        f"- speed-up with 2 workers: x{summary['speedup_dask']:.2f} (local threads 1 -> 2: "
        f"x{summary['speedup_local']:.2f}); with 2 cores shared by 4 helpers a run gets about "
        "2 / load-average cores, so the wall figures scale with the load, the CPU figures do not",
        f"- {tiles} tiles of 512 x 512 cells; per-tile task cost {per_tile:.2f} s wall on a worker (of which "
        f"{ctx:.2f} s for the strip's geometry, built once per worker and strip, amortized over the tiles); "
        f"assembly of the product in the driver {assemble:.3f} s per tile",
        f"- largest difference of the Dask orthos from the local ones: {summary['max_diff_dn']} DN"])
    return text, summary


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "build", "bench_dask"))
    ap.add_argument("--n-lines", type=int, default=1500)
    ap.add_argument("--binning", type=int, default=8)
    ap.add_argument("--results", action="store_true")
    ap.add_argument("--per-tile", action="store_true", help="only the per-tile CPU costs (one thread)")
    a = ap.parse_args()

    from threeline.core.simulation.simulate import simulate_mission
    folder = os.path.join(a.out, f"block_{a.n_lines}_b{a.binning}")
    if not os.path.exists(os.path.join(folder, "mission.json")):
        t = time.perf_counter()
        simulate_mission("block", seed=1, output_folder=folder, n_lines=a.n_lines, binning=a.binning)
        print(f"simulated in {time.perf_counter() - t:.0f} s", flush=True)
    if a.per_tile:
        os.environ["THREELINE_THREADS"] = "1"
        print(json.dumps(tile_costs(folder)))
        return
    import distributed
    runs = {}
    for threads in (2, 1):       # the run without SCHEDULER, on both cores and on one
        key = f"local, {threads} thread" + ("s" if threads > 1 else "")
        os.environ["THREELINE_THREADS"] = str(threads)
        out = os.path.join(a.out, f"local{threads}")
        os.makedirs(out, exist_ok=True)
        runs[key] = _ortho_all(folder, out)
        print(key, json.dumps(runs[key]), flush=True)
    out = os.path.join(a.out, "local2")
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
    text, summary = report(runs, a)
    print(text)
    with open(os.path.join(a.out, "bench_dask.json"), "w") as f:
        json.dump({"runs": runs, **summary}, f, indent=1)
    if a.results:
        from results_md import write_section
        title = "## Ortho on Dask (issue 16, bench/bench_dask.py)"
        write_section(title, title + "\n\n" + text.strip() + "\n")


if __name__ == "__main__":
    main()
