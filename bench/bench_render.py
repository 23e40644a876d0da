#!/usr/bin/env python3
"""Simulator render benchmark: throughput (Mpixel/s) and peak memory of rendering a
partial ``dpa`` strip (12000 detectors, 25 cm GSD, the full 10 km flight and terrain),
all three channels, written block-wise to GeoTIFF; and the time to make a whole
``mini`` mission.

Usage: bench_render.py [--lines 1500] [--threads 2] [--out DIR] [--no-mini]
Writes/updates the section "Simulator render" of bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import tempfile
import time
import tracemalloc

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SECTION = "## Simulator render"


sys.path.insert(0, os.path.join(REPO, "scripts"))
from threeline_path import import_threeline  # noqa: E402


def bench_dpa(lines, threads, out):
    import numpy as np

    from threeline.core.simulation.presets import CHANNELS, resolve_options
    from threeline.core.simulation.render import SensorRadiometry, StripRenderer
    from threeline.core.simulation.scene import Radiance
    from threeline.core.simulation.simulate import prepare_scene, true_strip
    from threeline.core.simulation.targets import TargetField

    cfg = resolve_options("dpa")
    cfg["seed"] = 1
    t = time.perf_counter()
    sc = prepare_scene(cfg)
    s = true_strip(cfg, sc, 0, np.radians([0.2, -0.15, 0.3]), np.array(cfg["lever_arm_camera_m"]),
                   np.array(cfg["lever_arm_gps_m"]))
    setup_s = time.perf_counter() - t
    # plates along the rendered part so their fine quadrature is part of the cost
    model = s["model"]
    X0, _ = model.pose(np.linspace(0, lines - 1, 8))
    targets = TargetField(X0[:, :2] + [0.0, 300.0], cfg["plate_size_m"], margin_m=3 * cfg["gsd_m"])
    rad = Radiance(sc["texture"], targets)
    rs = SensorRadiometry(n_sub=cfg["n_sub"], psf_sigma_px=cfg["psf_sigma_px"])
    r = StripRenderer(model, sc["surface"], rad, rs, seed=1, block_lines=cfg["block_lines"], threads=threads)
    paths = {ch: os.path.join(out, f"dpa_{ch}.tif") for ch in CHANNELS}
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    tracemalloc.start()
    t = time.perf_counter()
    cpu0 = time.process_time()
    stats = r.render(paths, n_lines=lines)
    wall = time.perf_counter() - t
    cpu = time.process_time() - cpu0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    mpix = 3 * cfg["detectors"] * lines / 1e6
    size = sum(os.path.getsize(p) for p in paths.values()) / 1e6
    return {"lines": lines, "detectors": cfg["detectors"], "mpix": mpix, "wall_s": wall, "cpu_s": cpu,
            "mpix_s": mpix / wall, "setup_s": setup_s, "peak_alloc_mb": peak / 1e6, "maxrss_mb": rss,
            "maxrss_before_mb": rss0, "block_lines": cfg["block_lines"], "threads": threads, "files_mb": size,
            "robust_fraction": stats["robust"] / max(stats["rays"], 1),
            "full_strip_estimate_min": 3 * 12000 * 40000 / 1e6 / (mpix / wall) / 60.0}


def bench_mini(out):
    from threeline.core.simulation.simulate import simulate_mission

    t = time.perf_counter()
    s = simulate_mission("mini", 1, os.path.join(out, "mini"), overwrite=True)
    return {"total_s": time.perf_counter() - t, **{k: v for k, v in s["timings"].items()}}


def write_results(text):
    """Replace (or append) the SECTION of bench/RESULTS.md by ``text``."""
    sys.path.insert(0, HERE)
    from results_md import write_section
    return write_section(SECTION, text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1500)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-mini", action="store_true")
    a = ap.parse_args(argv)
    import_threeline()
    out = a.out or tempfile.mkdtemp(prefix="bench_render_")
    os.makedirs(out, exist_ok=True)
    d = bench_dpa(a.lines, a.threads, out)
    m = None if a.no_mini else bench_mini(out)
    load = os.getloadavg()
    lines = [SECTION, "",
             f"`bench/bench_render.py --lines {a.lines} --threads {a.threads}` "
             f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
             f"{os.cpu_count()} cores, load average {load[0]:.1f} at the end: other jobs shared the cores).", "",
             "| quantity | value |", "|---|---|",
             f"| dpa partial strip | {d['lines']} lines x {d['detectors']} detectors x 3 channels = "
             f"{d['mpix']:.1f} Mpixel |",
             f"| render wall time | {d['wall_s']:.1f} s (CPU {d['cpu_s']:.1f} s, {d['threads']} threads) |",
             f"| **throughput** | **{d['mpix_s']:.2f} Mpixel/s** (wall clock) |",
             f"| throughput per CPU second | {d['mpix'] / max(d['cpu_s'], 1e-9):.2f} Mpixel per CPU-s "
             "(what an unloaded core gives; 2 free cores about twice that) |",
             f"| full dpa strip (3 x 12000 x 40000) at that rate | {d['full_strip_estimate_min']:.0f} min |",
             f"| peak traced allocation while rendering | {d['peak_alloc_mb']:.0f} MB "
             f"(block of {d['block_lines']} lines) |",
             f"| peak RSS of the process | {d['maxrss_mb']:.0f} MB (before rendering: {d['maxrss_before_mb']:.0f} MB: "
             "texture super tile, terrain, 10 km flight) |",
             f"| rays cast by the robust DDA (lattice + irregular cells) | {100 * d['robust_fraction']:.2f} % |",
             f"| GeoTIFF output (DEFLATE) | {d['files_mb']:.0f} MB |",
             f"| scene + flight setup | {d['setup_s']:.1f} s |"]
    if m:
        lines.append(f"| whole `mini` mission (3 x 1000 x 2000 px, IMU, GPS, truth rasters) | {m['total_s']:.1f} s "
                     f"(render {m['render_s']:.1f} s = {m['render_mpix_s']:.2f} Mpixel/s) |")
    text = "\n".join(lines) + "\n"
    print(text)
    print("results:", write_results(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
