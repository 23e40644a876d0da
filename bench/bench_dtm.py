"""DTM of a section of one DPA strip: our whole threeline:dtm pipeline against raw cv2.StereoSGBM.

    PYTHONPATH=$P .venv/bin/python bench/bench_dtm.py [--lines 8800] [--cols 1024] [--rows 2048]
        [--out build/bench_dtm] [--local-range 30 | --ranges 30,tile] [--lr-check mirrored|sgbm]

Simulates the ``dpa`` preset (12000 detectors, 25 cm GSD, rendered from the shipped DEM
and texture) with ``--lines`` lines: the triple overlap of a DPA strip starts about
7500 lines (the forward-backward base, 0.93 x 2000 m) after its first line, so a few
thousand lines more give a section of it. Each run is a child process (peak RSS from
its getrusage; CPU = user + system of all its threads; the 1-minute load average):

* ours: :func:`threeline.core.products.dtm.dtm` with the truth calibration on the
  ``--cols`` x ``--rows`` window of the rectified grid in the middle of the triple
  overlap (``DtmSettings.section``): rectification of the three channels, SGBM of
  forward-backward, forward-nadir and nadir-backward with the left-right check,
  sub-pixel refinement, chain validation, rigorous intersection of every match,
  gridding, GeoTIFF;
* raw SGBM: the same rectified windows (written by the same ``rectify_model``, not
  timed), one ``StereoSGBM.compute`` (same block, P1/P2 and disparity range) of forward /
  backward on the whole window, left image only (the issue's reference), and, side by
  side, the raw SGBM of the same three pairs as ours runs them (3 ``compute`` calls with
  OpenCV's left-right check, or 6 with ``lr_check="mirrored"``: what ours runs before
  any work of its own), so the overhead of everything else is visible.

Mpixel/s are window pixels (one forward-backward pair) per second; the full strip is
extrapolated from the rate; the CPU of the rigorous intersection (back-projection and least
squares, the threads' own CPU seconds) per match. ``--ranges`` runs several height
ranges into the one section. Writes the section "DTM" of bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_rectify import _run_child, cpu_seconds, peak_rss_mb, publish  # noqa: E402

SECTION = "## DTM"
FULL_LINES = 40000
LOCAL_RANGE_M = float(os.environ["BENCH_DTM_LOCAL_RANGE_M"]) if os.environ.get("BENCH_DTM_LOCAL_RANGE_M") else None
LR_CHECK = None            # --lr-check: SgbmSettings.lr_check of both children (None: its default)


def _sgbm_settings():
    from threeline.core.matching.dense import SgbmSettings
    return SgbmSettings() if LR_CHECK is None else SgbmSettings(lr_check=LR_CHECK)


def _setup(out, lines):
    from threeline.core.simulation.simulate import simulate_mission
    folder = os.path.join(out, f"dpa_{lines}")
    if not os.path.exists(os.path.join(folder, "mission.json")):
        simulate_mission("dpa", 1, folder, n_lines=lines, n_points=40)
    return folder


def _context(folder, cols, rows):
    """(mission, calibration, model, crs, settings with the section, h_range, disparity ranges
    {(left, right): (lo, hi) or None} of the three pairs, the window's grid, overlap columns)."""
    from threeline.core.geometry.terrain import EllipsoidalHeightSurface
    from threeline.core.ins.orientation import strip_models
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products import dtm as D
    from threeline.core.products.rectified_grid import rectified_grid
    from threeline.core.products.rectify import nadir_gsd
    m = load_mission(folder)
    cal = os.path.join(folder, "truth", "calibration.json")
    model = strip_models(m, cal)["strip01"]
    crs = m.mission_crs()
    h_lo, h_hi = D.height_range(m)
    plane_h = 0.5 * (h_lo + h_hi)
    grid = rectified_grid(model, plane_h, nadir_gsd(model, crs, plane_h), crs)
    overlap = D.triple_overlap(model, crs, (h_lo, h_hi))
    pts = np.array(overlap.GetGeometryRef(0).GetPoints())      # the ring lives only with its polygon
    a, b = grid.pixel(pts[:, 0], pts[:, 1])
    # the middle of the overlap's columns, the middle of the grid's rows
    c_mid, r_mid = int(0.5 * (a.min() + a.max())), grid.rows // 2
    section = (c_mid - cols // 2, c_mid + cols - cols // 2, r_mid - rows // 2, r_mid + rows - rows // 2)
    st = D.DtmSettings(section=section, sgbm=_sgbm_settings())
    grid_s, _ = D._section(grid, overlap, section)
    if LOCAL_RANGE_M is not None:
        # the heights of the truth terrain under the window +- LOCAL_RANGE_M (what a coarse
        # DTM would give): the ground points' range of the whole strip is far wider
        from threeline.core.products.dtm_check import _on_grid
        from threeline.core.products.ortho import OrthoGrid
        x, y = grid_s.xy(np.array([0, grid_s.cols, 0, grid_s.cols]), np.array([0, 0, grid_s.rows, grid_s.rows]))
        z = _on_grid(os.path.join(folder, "truth", "dem.tif"),
                     OrthoGrid(float(x.min()), float(y.max()), 5.0, int(np.ptp(x) / 5) + 1, int(np.ptp(y) / 5) + 1),
                     crs.wkt())
        h_lo, h_hi = float(np.nanmin(z)) - LOCAL_RANGE_M, float(np.nanmax(z)) + LOCAL_RANGE_M
    else:
        # the window is one tile: the range threeline:dtm gives it (the ground points near it)
        h_lo, h_hi, _ = D.tile_height_range(grid_s, (0, grid_s.cols, 0, grid_s.rows), D.reference_points(m, cal),
                                            (h_lo, h_hi), st)
    from threeline.core.products.rectify import ChannelGeometry
    tables = {ch: ChannelGeometry(model, ch, grid_s, crs).table for ch in D.CHANNELS}
    bounds = D.disparity_bounds(tables, grid_s, crs, EllipsoidalHeightSurface(plane_h, model.frame),
                                0, grid_s.cols, 0, grid_s.rows, h_lo, h_hi)
    overlap_cols = float(a.max() - a.min())
    return m, cal, model, crs, st, (h_lo, h_hi), bounds, grid_s, overlap_cols


def child_ours(folder, out, cols, rows):
    from threeline.core.products import dtm as D
    m, cal, model, crs, st, h_range, _bounds, grid, overlap_cols = _context(folder, cols, rows)
    t, c = time.perf_counter(), cpu_seconds()
    # without --local-range: each tile's range from the ground points near it (the default)
    s = D.dtm(m, os.path.join(out, "ours_dtm.tif"), calibration=cal,
              h_range=h_range if LOCAL_RANGE_M is not None else None, settings=st)
    s["wall_s"], s["cpu_s"] = time.perf_counter() - t, cpu_seconds() - c
    s["window_px"] = grid.cols * grid.rows
    s["h_lo"], s["h_hi"] = h_range
    s["overlap_cols"] = overlap_cols
    s["tile_heights"] = "; ".join(f"{lo:.0f}..{hi:.0f}" for lo, hi in s["tile_height_ranges_m"])
    s["tile_disparities"] = "; ".join(f"{lo:.0f}..{hi:.0f}" for lo, hi in filter(None, s["tile_disparities_fb"]))
    s["rows_full"] = D.rectified_grid(model, s["plane_h_m"], s["rectified_pixel_m"], crs).rows
    return {k: v for k, v in s.items() if isinstance(v, (int, float, str))}


def child_sgbm(folder, out, cols, rows):
    """Raw SGBM on the rectified window: forward-backward one way (the issue's reference),
    and the same three pairs threeline:dtm matches, as :func:`..matching.dense.match_pair`
    runs them: with OpenCV's left-right check (``disp12MaxDiff``, 3 compute() calls; the
    default ``lr_check="sgbm"``) or each both ways (6, the right image's pass on the
    mirrored pair, ``lr_check="mirrored"``)."""
    import cv2
    from threeline.core.matching.dense import disparity_window, to_uint8
    from threeline.core.products import dtm as D
    from threeline.core.products.rectify import rectify_model
    m, cal, model, crs, st, h_range, bounds, grid, _ = _context(folder, cols, rows)
    images = {}
    with tempfile.TemporaryDirectory(dir=out) as tmp:
        for ch in D.CHANNELS:
            path = os.path.join(tmp, f"{ch}.tif")
            rectify_model(model, ch, m.strip("strip01").images[ch], grid, crs, path)
            images[ch] = D._Rectified(path).window(0, 0, grid.cols, grid.rows)
    u8 = dict(zip(D.CHANNELS, to_uint8([images[ch][0] for ch in D.CHANNELS], [images[ch][1] for ch in D.CHANNELS])))
    sg = _sgbm_settings()
    b = sg.block_size

    mirrored = sg.lr_check == "mirrored"

    def matcher(pair, disp12=-1):
        lo, n = disparity_window(bounds[pair][0] - st.disparity_margin_px, bounds[pair][1] + st.disparity_margin_px)
        return lo, n, cv2.StereoSGBM_create(minDisparity=lo, numDisparities=n, blockSize=b, P1=sg.p1_factor * b * b,
                                            P2=sg.p2_factor * b * b, disp12MaxDiff=disp12,
                                            uniquenessRatio=sg.uniqueness,
                                            speckleWindowSize=sg.speckle_window, speckleRange=sg.speckle_range,
                                            mode=sg.mode)
    fb = ("forward", "backward")
    lo, n, mt = matcher(fb)
    t, c = time.perf_counter(), cpu_seconds()
    d = mt.compute(u8["forward"], u8["backward"])
    wall, cpu = time.perf_counter() - t, cpu_seconds() - c
    # the three pairs as threeline:dtm's matching runs them before its own work
    pairs = [p for p in (fb, ("forward", "nadir"), ("nadir", "backward")) if bounds[p] is not None]
    disp12 = -1 if mirrored else max(1, int(np.ceil(sg.lr_tolerance_px)))
    mts = [(p, matcher(p, disp12)[2]) for p in pairs]
    t6, c6 = time.perf_counter(), cpu_seconds()
    for (left, right), mp in mts:
        mp.compute(u8[left], u8[right])
        if mirrored:
            mp.compute(np.ascontiguousarray(u8[right][:, ::-1]), np.ascontiguousarray(u8[left][:, ::-1]))
    wall6, cpu6 = time.perf_counter() - t6, cpu_seconds() - c6
    return {"wall_s": wall, "cpu_s": cpu, "window_px": grid.cols * grid.rows, "num_disparities": n,
            "min_disparity": lo, "valid": float(np.mean(d >= 16 * lo)), "threads": cv2.getNumThreads(),
            "six_wall_s": wall6, "six_cpu_s": cpu6, "six_runs": (2 if mirrored else 1) * len(mts),
            "lr_check": sg.lr_check}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=8800)
    ap.add_argument("--cols", type=int, default=1024, help="window along track (rectified px)")
    ap.add_argument("--rows", type=int, default=2048, help="window across track (rectified px)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "build", "bench_dtm"))
    ap.add_argument("--local-range", type=float, default=None,
                    help="height range: the truth terrain under the window +- this (m) instead of the ground "
                         "points' range of the strip")
    ap.add_argument("--ranges", default=None,
                    help="several runs into the one section, comma-separated: 'tile' (threeline:dtm's own "
                         "per-tile range) or a --local-range value, e.g. 30,tile")
    ap.add_argument("--lr-check", choices=("mirrored", "sgbm"), default=None,
                    help="the left-right check of the matching (SgbmSettings.lr_check; default: its default)")
    ap.add_argument("--child", nargs="+")
    a = ap.parse_args(argv)
    global LOCAL_RANGE_M, LR_CHECK
    LR_CHECK = a.lr_check
    if a.local_range is not None:
        os.environ["BENCH_DTM_LOCAL_RANGE_M"] = str(a.local_range)
        LOCAL_RANGE_M = a.local_range
    os.makedirs(a.out, exist_ok=True)
    if a.child:
        kind, folder = a.child
        fn = {"ours": child_ours, "sgbm": child_sgbm}[kind]
        res = fn(folder, a.out, a.cols, a.rows)
        res["_rss_mb"] = peak_rss_mb()
        res["load_end"] = os.getloadavg()[0]
        print(json.dumps(res, default=float))
        return 0
    t = time.perf_counter()
    folder = _setup(a.out, a.lines)
    setup_s = time.perf_counter() - t
    variants = ([None if v.strip() == "tile" else float(v) for v in a.ranges.split(",")] if a.ranges
                else [a.local_range])
    lines, results = [SECTION, ""], {}
    for i, local in enumerate(variants):
        # the children read the range from the environment
        if local is None:
            os.environ.pop("BENCH_DTM_LOCAL_RANGE_M", None)
        else:
            os.environ["BENCH_DTM_LOCAL_RANGE_M"] = str(local)
        common = ["--out", a.out, "--cols", str(a.cols), "--rows", str(a.rows)]
        if a.lr_check:
            common += ["--lr-check", a.lr_check]
        if local is not None:
            common += ["--local-range", str(local)]
        script = os.path.abspath(__file__)
        res = {"sgbm": _run_child(["sgbm", folder], common, script=script),
               "ours": _run_child(["ours", folder], common, script=script)}
        results["tile" if local is None else f"local_{local:g}"] = res
        if i:
            lines += ["The same bench with "
                      + ("threeline:dtm's own per-tile height range (no `--local-range`): the matching plane is "
                         "then the middle of the strip's range and the conservative triple overlap of the strip's "
                         "range covers only part of the window, so it grids fewer cells and points; compare the "
                         "costs per match." if local is None else f"`--local-range {local:g}`."), ""]
        lines += _report(a, local, res, setup_s if i == 0 else None)
    return publish(lines, results, SECTION)


def _report(a, local, res, setup_s):
    """The lines of one run: what was run, the table, ours / raw and the costs per match."""
    o, g = res["ours"], res["sgbm"]
    npx = o["window_px"] / 1e6
    full_px = (o["overlap_cols"] + FULL_LINES - a.lines) * o["rows_full"] / 1e6
    rate = npx / o["wall_s"]
    runs = (f"{g['six_runs']} compute() calls with OpenCV's left-right check, disp12MaxDiff"
            if g.get("lr_check") == "sgbm" else f"{g['six_runs']} compute() calls, the second of each on the "
            "mirrored pair")
    lines = [f"`bench/bench_dtm.py --lines {a.lines} --cols {a.cols} --rows {a.rows}"
             + (f" --local-range {local:g}" if local is not None else "")
             + (f" --lr-check {a.lr_check}" if a.lr_check else "")
             + f"` on {os.cpu_count()} cores "
             "shared with other jobs (load: the 1-minute load average during each run; CPU s: user + system of "
             "the process, all threads): the `dpa` preset (12000 detectors, 25 cm GSD, rendered from the "
             f"shipped DEM and texture, seed 1) of {a.lines} lines, the window of {a.cols} x {a.rows} rectified "
             f"pixels ({npx:.1f} Mpixel, {o['rectified_pixel_m']:.3f} m) in the middle of its triple overlap, "
             f"truth calibration, heights {o['tile_heights']} m"
             + (f" (the truth terrain under the window +- {local:g} m)" if local is not None else
                " (threeline:dtm's own range for the tile: the ground points near it + 30 m + 25 %)")
             + f", forward-backward disparities {o['tile_disparities']} px"
             + ". Raw SGBM: one StereoSGBM.compute (3-way, block 5, "
             f"{g['num_disparities']} disparities from {g['min_disparity']}) of the same rectified forward / "
             f"backward window, and beside it the same three pairs as threeline:dtm runs them ({runs}); ours: "
             "threeline:dtm on that window (rectification of the three channels, SGBM of the three pairs with "
             "the left-right check, sub-pixel refinement, chain validation, intersection of every match, "
             "gridding, GeoTIFF).", "",
             "| run | wall s | CPU s | Mpixel/s per pair (wall) | Mpixel per CPU-s | load | peak RSS MB |",
             "|---|---|---|---|---|---|---|"]
    six = {"wall_s": g["six_wall_s"], "cpu_s": g["six_cpu_s"], "load": g["load"], "peak_rss_mb": g["peak_rss_mb"]}
    for name, r in (("raw cv2.StereoSGBM (fb, one direction)", g),
                    (f"raw cv2.StereoSGBM, the same three pairs as ours ({g['six_runs']} runs)", six),
                    ("ours, whole pipeline", o)):
        lines.append(f"| {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {npx / r['wall_s']:.2f} "
                     f"| {npx / r['cpu_s']:.2f} | {r['load']:.1f} | {r['peak_rss_mb']:.0f} |")
    parts = ", ".join(f"{k.replace('seconds_', '')} {o[k]:.1f} s" for k in ("seconds_matching",
                                                                          "seconds_intersection") if k in o)
    per = ""
    if o.get("matches") and "cpu_seconds_intersection" in o:
        bp, it = o["cpu_seconds_back_projection"], o["cpu_seconds_intersection"]
        per = (f" CPU of the rigorous intersection: back-projection into the strips {bp:.1f} s + least squares "
               f"{it:.1f} s = {1e3 * (bp + it) / o['matches']:.4f} ms per match ({1e3 * bp / o['matches']:.4f} + "
               f"{1e3 * it / o['matches']:.4f}), {100 * (bp + it) / o['cpu_s']:.0f} % of ours.")
    phases = [("rectification of the three channels", "cpu_seconds_rectification"),
              ("tile geometry", "cpu_seconds_geometry"), ("matching (SGBM, refinement, validation)",
                                                          "cpu_seconds_matching"),
              ("back-projection", "cpu_seconds_back_projection"), ("least squares", "cpu_seconds_intersection"),
              ("gridding and writing", "cpu_seconds_writing")]
    known = [(name, o[k]) for name, k in phases if k in o]
    if known:
        rest = o["cpu_s"] - sum(v for _, v in known)
        per += (" CPU by phase: " + ", ".join(f"{name} {v:.1f} s" for name, v in known)
                + f", the rest (orientation, ranges, triple overlap) {rest:.1f} s.")
    lines += ["", f"Ours / raw SGBM (fb, one direction): {o['wall_s'] / g['wall_s']:.1f}x wall, "
              f"{o['cpu_s'] / g['cpu_s']:.1f}x CPU; ours / raw SGBM of the same three pairs as ours: "
              f"{o['wall_s'] / six['wall_s']:.1f}x wall, {o['cpu_s'] / six['cpu_s']:.1f}x CPU "
              f"(inside ours, wall: {parts}; {o['points']} points from {o['matches']} validated matches, "
              f"{o['cols']} x {o['rows']} cells of {o['pixel_size_m']:.2f} m).{per} "
              f"Full strip ({FULL_LINES} lines: triple overlap about {full_px:.0f} Mpixel per pair) at this rate: "
              f"{full_px / rate / 60:.0f} min wall, {full_px / npx * o['cpu_s'] / 3600:.1f} CPU-h (extrapolated)."
              + (f" Setup (simulation) {setup_s:.0f} s, not counted." if setup_s is not None else ""), ""]
    return lines


if __name__ == "__main__":
    sys.exit(main())
