"""Rectification of one full DPA channel (12000 x 40000): ours indirect, gdalwarp -geoloc, ours direct.

    PYTHONPATH=$P .venv/bin/python bench/bench_rectify.py [--lines 40000] [--out build/bench_rectify]
        [--direct-cols 1024] [--geoloc-step 16] [--repeat N]

Simulates the ``dpa`` preset without rendering (the geometry is what matters) and
writes a synthetic 12000 x N uint8 texture as the nadir image. On the same grid
(flight-aligned, nadir GSD, mean ground-point height) and with bilinear resampling it
runs, each in its own process (peak RSS: the child's VmHWM):

* ours ``indirect`` end to end (geometry, maps, cv2.remap, DEFLATE tiles, overviews);
* ``gdalwarp`` with geolocation arrays (GDAL's backmap) built from the same poses on
  the plane, every ``--geoloc-step`` pixels and lines, into the same rotated grid:
  once with its own DEFLATE defaults and nodata 0, once writing the product ours
  writes (alpha band, 512 x 512 tiles, DEFLATE level 1, AVERAGE overviews; the alpha
  band also puts gdalwarp on its faster kernel without a destination nodata mask);
* ours ``direct`` (IDW) on ``--direct-cols`` output columns (extrapolated).

Geolocation error against the exact per-pixel solution (ground_to_image of the sensor
model): ours from the maps, gdalwarp's and the IDW's by warping images whose values are
the source line and sample. Also ``cv2.remap`` bilinear alone on this machine, and
ours' CPU by phase (the ``cpu_*`` stats of ``rectify_model``: thread CPU of each phase,
nested phases apart; the rest is GDAL's compression threads and the pool).
``--repeat N``: N - 1 more alternations of ours and gdalwarp's own output (timed
products only) and the N pairs' ratios (median, minimum): the host's speed drifts by
tens of percent between runs, the ratio of a pair run back to back much less.
Writes the section "Rectification" of bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SECTION = "## Rectification"


def _setup(out, lines):
    """(mission folder) of a geometry-only dpa mission with a synthetic nadir texture."""
    from osgeo import gdal
    from threeline.core.simulation.simulate import simulate_mission
    folder = os.path.join(out, f"dpa_{lines}")
    if not os.path.exists(os.path.join(folder, "mission.json")):
        simulate_mission("dpa", 1, folder, n_lines=lines, n_points=40, render_images=False)
    path = os.path.join(folder, "strips", "strip01", "nadir.tif")
    ds = gdal.Open(path)
    if ds.GetRasterBand(1).Checksum() == 0:           # blank: write the texture once
        ds = None
        det = 12000
        drv = gdal.GetDriverByName("GTiff")
        ds = drv.Create(path + ".tmp.tif", det, lines, 1, gdal.GDT_Byte, ["TILED=YES", "COMPRESS=NONE",
                                                                          "BIGTIFF=IF_SAFER"])
        s = np.arange(det, dtype=np.float32)
        rng = np.random.default_rng(0)
        for a in range(0, lines, 1024):
            b = min(lines, a + 1024)
            ll = np.arange(a, b, dtype=np.float32)[:, None]
            img = 128 + 50 * np.sin(0.05 * s + 0.031 * ll) * np.cos(0.013 * s - 0.07 * ll) \
                + rng.normal(0, 12, (b - a, det)).astype(np.float32)
            ds.GetRasterBand(1).WriteArray(np.clip(img, 0, 255).astype(np.uint8), 0, a)
        ds = None
        os.replace(path + ".tmp.tif", path)
    return folder


SECTION_COLS = int(os.environ.get("BENCH_SECTION_COLS", "0"))
# the --repeat runs' children: the timed product only, no geolocation check
TIME_ONLY = os.environ.get("BENCH_TIME_ONLY") == "1"


def _context(folder):
    from threeline.core.ins.orientation import strip_models
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products import rectify as R
    from threeline.core.products.rectified_grid import rectified_grid
    m = load_mission(folder)
    cal = os.path.join(folder, "truth", "calibration.json")
    model = strip_models(m, cal)["strip01"]
    crs = m.mission_crs()
    H = R.default_height(m)
    grid = rectified_grid(model, H, R.nadir_gsd(model, crs, H), crs)
    if SECTION_COLS and SECTION_COLS < grid.cols:
        # the middle SECTION_COLS columns of the strip's grid (same pixels, shorter run)
        import dataclasses
        c0 = (grid.cols - SECTION_COLS) // 2
        grid = dataclasses.replace(grid, cols=SECTION_COLS, origin=tuple(float(v) for v in grid.xy(c0, 0)))
    return m, cal, model, crs, grid


def _sample_pixels(grid, n=4000, seed=5):
    rng = np.random.default_rng(seed)
    return rng.integers(0, grid.cols, n), rng.integers(0, grid.rows, n)


def _errors(model, grid, crs, cols, rows, lines, samples):
    """RMS and max (px) of (lines, samples) against the exact solution, valid pixels."""
    from threeline.core.products import rectify as R
    el, es, fl = R.exact_map(model, "nadir", grid, crs, cols, rows, coarse_step=None)
    n, det = model.n_lines, model.camera.channel("nadir").detectors
    ok = np.isfinite(el) & ((fl & ~1) == 0) & (el > 2) & (el < n - 3) & (es > 2) & (es < det - 3)
    ok &= np.isfinite(lines) & np.isfinite(samples)
    d = np.hypot(lines - el, samples - es)[ok]
    if not d.size:
        return {"rms_px": float("nan"), "max_px": float("nan"), "n": 0}
    return error_stats(d)


PHASES = (("geometry", "set-up (pose table, footprint tracks, steps)"), ("nodes", "grid nodes (Newton)"),
          ("check", "cell-centre checks"), ("spline", "spline products"), ("finer", "finer level (rest)"),
          ("rows", "detector joint (pieces)"), ("pixels", "per-pixel Newton"), ("fold", "fold pixels (vectorized)"),
          ("search", "window search"), ("window", "masks, crops (rest of the windows)"), ("remap", "cv2.remap"),
          ("read", "source reads"), ("write", "writer calls"), ("finish", "last tiles + overviews"))


def phase_breakdown(s):
    """'name s (share)' of every CPU phase of ``rectify_model``'s stats (thread CPU,
    exclusive), and the rest (GDAL's compression threads, thread pool)."""
    total = s["cpu_total"]
    parts = [(label, s.get("cpu_" + k, 0.0)) for k, label in PHASES]
    parts.append(("rest (DEFLATE in GDAL's threads, pool)", total - sum(v for _, v in parts)))
    return ", ".join(f"{label} {v:.1f} s ({100 * v / total:.0f} %)" for label, v in parts)


def error_stats(d):
    """RMS, median, 99th percentile and max (px) of distances ``d``: a few outliers (a warp's
    holes) dominate the RMS, the percentiles show the bulk."""
    return {"rms_px": float(np.sqrt(np.mean(d ** 2))), "p50_px": float(np.median(d)),
            "p99_px": float(np.percentile(d, 99)), "max_px": float(d.max()), "n": int(d.size)}


# ------------------------------------------------------------------------ children
def child_indirect(folder, out):
    from threeline.core.products import rectify as R
    m, cal, model, crs, grid = _context(folder)
    t, c = time.perf_counter(), cpu_seconds()
    s = R.rectify_model(model, "nadir", m.strip("strip01").images["nadir"], grid, crs,
                        os.path.join(out, "ours_indirect.tif"))
    s["wall_s"], s["cpu_s"] = time.perf_counter() - t, cpu_seconds() - c
    # the peak so far is the product's (the check below holds maps of its own)
    s["product_rss_mb"] = peak_rss_mb()
    if TIME_ONLY:
        return s
    # geolocation error of the maps at random pixels
    geom = R.ChannelGeometry(model, "nadir", grid, crs)
    cols, rows = _sample_pixels(grid)
    L = np.full(cols.size, np.nan)
    S = np.full(cols.size, np.nan)
    band = 1024
    for c0 in range(0, grid.cols, band):
        k = np.flatnonzero((cols >= c0) & (cols < c0 + band))
        if k.size:
            r0, r1 = int(rows[k].min()), int(rows[k].max()) + 1
            ll, ss = R.indirect_map(geom, c0, min(grid.cols, c0 + band), r0, r1)
            L[k], S[k] = ll[rows[k] - r0, cols[k] - c0], ss[rows[k] - r0, cols[k] - c0]
    s["geolocation"] = _errors(model, grid, crs, cols, rows, L, S)
    return s


def geoloc_pixels(n, det, step):
    """(lines, samples) (pixel-index coordinates, centre of the first pixel = 0) of the
    geolocation array elements. GDAL 3.6 with GEOREFERENCING_CONVENTION=PIXEL_CENTER
    places element (i, j) at the centre of the step x step block it stands for, i.e.
    at index (i, j) * step + (step - 1) / 2 (measured: arrays computed at i * step gave
    a constant (step - 1) / 2 = 7.5 px error for step 16)."""
    c = (step - 1) / 2.0
    li = np.arange(0, n + step - 1, step, dtype=float) + c
    si = np.arange(0, det + step - 1, step, dtype=float) + c
    return np.meshgrid(li, si, indexing="ij")


def geoloc_vrt(src, geo, vrt, step, srs_wkt):
    """A VRT of ``src`` with GEOLOCATION metadata pointing at the 2-band (x, y) ``geo``."""
    from osgeo import gdal
    gdal.Translate(vrt, src, format="VRT")
    ds = gdal.Open(vrt, gdal.GA_Update)
    ds.SetMetadata({"X_DATASET": os.path.abspath(geo), "X_BAND": "1", "Y_DATASET": os.path.abspath(geo),
                    "Y_BAND": "2", "PIXEL_OFFSET": "0", "LINE_OFFSET": "0", "PIXEL_STEP": str(step),
                    "LINE_STEP": str(step), "SRS": srs_wkt, "GEOREFERENCING_CONVENTION": "PIXEL_CENTER"},
                   "GEOLOCATION")
    ds = None
    return vrt


def index_image(path, n, det):
    """A float32 image of n x det whose bands are the line and the sample index (to
    measure a warp's geolocation: warped, it holds the source position of every cell)."""
    from osgeo import gdal
    if os.path.exists(path):
        return path
    d = gdal.GetDriverByName("GTiff").Create(path + ".tmp.tif", det, n, 2, gdal.GDT_Float32,
                                            ["TILED=YES", "BIGTIFF=YES"])
    for a in range(0, n, 1024):
        b = min(n, a + 1024)
        d.GetRasterBand(1).WriteArray(np.repeat(np.arange(a, b, dtype=np.float32)[:, None], det, 1), 0, a)
        d.GetRasterBand(2).WriteArray(np.repeat(np.arange(det, dtype=np.float32)[None], b - a, 0), 0, a)
    d = None
    os.replace(path + ".tmp.tif", path)
    return path


def cpu_seconds():
    """User + system CPU seconds of this process (all its threads) so far."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def peak_rss_mb():
    """Peak resident memory (MB) of this process's own image: ``VmHWM`` of
    /proc/self/status. Not ``ru_maxrss``: a child inherits its parent's RSS at the fork
    through exec (Linux), so a bench child spawned after an in-process simulation of
    1.7 GB reported 1.7 GB whatever it used."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _geoloc_vrt(folder, out, step, value_image=None):
    """A VRT of the nadir image (or of ``value_image``) with GEOLOCATION metadata: the
    mission-CRS (x, y) on the plane of every ``step``-th pixel centre of every ``step``-th line."""
    from osgeo import gdal
    from threeline.core.geometry.projection import image_to_ground
    from threeline.core.geometry.terrain import EllipsoidalHeightSurface
    m, cal, model, crs, grid = _context(folder)
    n, det = model.n_lines, model.camera.channel("nadir").detectors
    geo = os.path.join(out, f"geoloc_{step}_centre.tif")
    if not os.path.exists(geo):
        LL, SS = geoloc_pixels(n, det, step)
        X, _ = image_to_ground(model, "nadir", LL.ravel(), SS.ravel(),
                               EllipsoidalHeightSurface(grid.plane_h, model.frame))
        xy = crs.m_to_crs(X)
        ds = gdal.GetDriverByName("GTiff").Create(geo, LL.shape[1], LL.shape[0], 2, gdal.GDT_Float64)
        ds.GetRasterBand(1).WriteArray(xy[:, 0].reshape(LL.shape))
        ds.GetRasterBand(2).WriteArray(xy[:, 1].reshape(LL.shape))
        ds = None
    src = value_image or os.path.join(folder, "strips", "strip01", "nadir.tif")
    vrt = geoloc_vrt(src, geo, os.path.join(out, f"geoloc_{step}_{os.path.basename(src)}.vrt"), step, crs.wkt())
    return vrt, grid, crs


def _warp_into(vrt, path, grid, crs, dtype, cols=None, bands=1, product=False, overviews=False):
    """Warp ``vrt`` onto ``grid`` (columns ``cols``) into ``path``; (dataset, (wall s, CPU s
    of the whole run, wall s, CPU s of the warp alone)).
    ``product``: the same GeoTIFF as ours (512 x 512 tiles, DEFLATE level 1, band
    interleaved, an alpha band instead of nodata, internal AVERAGE overviews down to one
    block, built inside the timing); otherwise gdalwarp's plain DEFLATE output (256 x 256
    tiles, level 6, nodata 0), with internal AVERAGE overviews after the warp when
    ``overviews``."""
    from osgeo import gdal

    from threeline.core.io.raster_io import BLOCK, ZLEVEL, overview_factors
    c0, c1 = cols or (0, grid.cols)
    gt = list(grid.geotransform)
    gt[0], gt[3] = gt[0] + c0 * gt[1], gt[3] + c0 * gt[4]
    opts = ["TILED=YES", "COMPRESS=DEFLATE", "NUM_THREADS=2", "BIGTIFF=IF_SAFER"]
    if product:
        opts += [f"BLOCKXSIZE={BLOCK}", f"BLOCKYSIZE={BLOCK}", f"ZLEVEL={ZLEVEL}", "INTERLEAVE=BAND"]
    ds = gdal.GetDriverByName("GTiff").Create(path, c1 - c0, grid.rows, bands + int(product), dtype, opts)
    ds.SetGeoTransform(gt)
    ds.SetProjection(crs.wkt())
    if product:
        ds.GetRasterBand(bands + 1).SetColorInterpretation(gdal.GCI_AlphaBand)
    t, c = time.perf_counter(), cpu_seconds()
    nodata = {} if product else {"dstNodata": 0 if bands == 1 else -1e9}
    gdal.Warp(ds, vrt, geoloc=True, resampleAlg="bilinear", multithread=True, dstAlpha=product,
              warpOptions=["NUM_THREADS=2"], warpMemoryLimit=512, **nodata)
    ds.FlushCache()
    warp = (time.perf_counter() - t, cpu_seconds() - c)
    if product or overviews:
        config = {"COMPRESS_OVERVIEW": "DEFLATE", "GDAL_NUM_THREADS": "2"}
        if product:
            config.update(ZLEVEL_OVERVIEW=str(ZLEVEL), INTERLEAVE_OVERVIEW="BAND",
                          GDAL_TIFF_OVR_BLOCKSIZE=str(BLOCK))
        for k, v in config.items():
            gdal.SetConfigOption(k, v)
        ds.BuildOverviews("AVERAGE", overview_factors(c1 - c0, grid.rows))
        ds.FlushCache()
    return ds, (time.perf_counter() - t, cpu_seconds() - c) + warp


def child_gdalwarp_product(folder, out, step):
    """gdalwarp writing the product ours writes (alpha band, 512 tiles, DEFLATE level 1,
    overviews): the like-for-like time; its geolocation is the plain run's."""
    from osgeo import gdal
    vrt, grid, crs = _geoloc_vrt(folder, out, step)
    ds, (dt, dc, wt, wc) = _warp_into(vrt, os.path.join(out, "gdalwarp_product.tif"), grid, crs, gdal.GDT_Byte,
                                      product=True)
    n_ovr = ds.GetRasterBand(1).GetOverviewCount()
    del ds
    return {"wall_s": dt, "cpu_s": dc, "warp_wall_s": wt, "warp_cpu_s": wc, "cols": grid.cols, "rows": grid.rows,
            "geoloc_step": step,
            "overviews": n_ovr, "geolocation": {"rms_px": float("nan"), "max_px": float("nan")}}


def child_gdalwarp(folder, out, step):
    from osgeo import gdal
    vrt, grid, crs = _geoloc_vrt(folder, out, step)
    ds, (tt, tc, dt, dc) = _warp_into(vrt, os.path.join(out, "gdalwarp.tif"), grid, crs, gdal.GDT_Byte,
                                      overviews=True)
    del ds                      # closes the file
    if TIME_ONLY:
        return {"wall_s": dt, "cpu_s": dc, "with_overviews_wall_s": tt, "with_overviews_cpu_s": tc}
    # its geolocation: warp the source line and sample indices over a band of columns
    m, cal, model, crs, grid = _context(folder)
    n, det = model.n_lines, model.camera.channel("nadir").detectors
    idx = index_image(os.path.join(out, "line_sample.tif"), n, det)
    vrt2, _, _ = _geoloc_vrt(folder, out, step, idx)
    c0 = max(0, grid.cols // 2 - 512)
    w, _ = _warp_into(vrt2, os.path.join(out, "gdalwarp_idx.tif"), grid, crs, gdal.GDT_Float32,
                      (c0, min(grid.cols, c0 + 1024)), 2)
    L, S = w.GetRasterBand(1).ReadAsArray().astype(float), w.GetRasterBand(2).ReadAsArray().astype(float)
    cols, rows = _sample_pixels(grid)
    cols = c0 + cols % min(1024, grid.cols - c0)
    ll, ss = L[rows, cols - c0], S[rows, cols - c0]
    bad = (ll < -1e8) | (ss < -1e8)
    ll[bad], ss[bad] = np.nan, np.nan
    return {"wall_s": dt, "cpu_s": dc, "with_overviews_wall_s": tt, "with_overviews_cpu_s": tc,
            "cols": grid.cols, "rows": grid.rows, "geoloc_step": step,
            "geolocation": _errors(model, grid, crs, cols, rows, ll, ss)}


def child_direct(folder, out, ncols):
    from threeline.core.products import rectify as R
    from threeline.core.products.rectify import SourceLines, _direct_window
    m, cal, model, crs, grid = _context(folder)
    geom = R.ChannelGeometry(model, "nadir", grid, crs)
    st = R.RectifySettings()
    src = SourceLines(m.strip("strip01").images["nadir"])
    ncols = min(ncols, grid.cols)
    c0 = grid.cols // 2 - ncols // 2
    lines = geom.predict_lines(np.repeat([c0, c0 + ncols], 5), np.tile(np.linspace(0, grid.rows - 1, 5), 2))
    crop = src.lines(np.nanmin(lines) - 200, np.nanmax(lines) + 200)
    t, c = time.perf_counter(), cpu_seconds()
    for a in range(c0, c0 + ncols, st.idw_tile):
        for r in range(0, grid.rows, st.idw_tile):
            _direct_window(geom, model, crop, a, min(a + st.idw_tile, c0 + ncols), r,
                           min(grid.rows, r + st.idw_tile), st, None)
    dt, dc = time.perf_counter() - t, cpu_seconds() - c
    # geolocation of the IDW: grid the source line / sample indices themselves
    cols, rows = _sample_pixels(grid, 600)
    cols = c0 + cols % min(ncols, 512)
    r0 = max(0, grid.rows // 2 - 256)
    rows = r0 + rows % 512
    la, n0 = crop[1], crop[0].shape[0]
    det = crop[0].shape[1]
    L = np.full(cols.size, np.nan)
    S = np.full(cols.size, np.nan)
    lines_img = (np.repeat(np.arange(la, la + n0, dtype=float)[:, None], det, 1), la)
    samp_img = (np.repeat(np.arange(det, dtype=float)[None], n0, 0), la)
    ol, vl = _direct_window(geom, model, lines_img, c0, c0 + 512, r0, r0 + 512, st, None)
    os_, _ = _direct_window(geom, model, samp_img, c0, c0 + 512, r0, r0 + 512, st, None)
    ok = vl[rows - r0, cols - c0]
    L[ok], S[ok] = ol[rows - r0, cols - c0][ok], os_[rows - r0, cols - c0][ok]
    n_px = ncols * grid.rows
    return {"wall_s": dt, "pixels": n_px, "mpixel_per_s": n_px / dt / 1e6,
            "full_channel_s_extrapolated": dt * grid.cols / ncols, "cpu_s": dc * grid.cols / ncols,
            "geolocation": _errors(model, grid, crs, cols, rows, L, S)}


def remap_throughput():
    import cv2
    rng = np.random.default_rng(1)
    src = rng.integers(0, 255, (2048, 12000), dtype=np.uint8)
    my, mx = np.mgrid[0:2000, 0:4096].astype(np.float32)
    mx = mx * 1.3 + 0.37 + 0.1 * my
    my = my * 0.9 + 3.21
    out = {}
    for threads in (1, 2):
        cv2.setNumThreads(threads)
        cv2.remap(src, mx, my, cv2.INTER_LINEAR)
        t = time.perf_counter()
        for _ in range(5):
            cv2.remap(src, mx, my, cv2.INTER_LINEAR)
        out[threads] = 5 * mx.size / (time.perf_counter() - t) / 1e6
    return out


# ------------------------------------------------------------------------ driver
def _run_child(args, extra=(), script=__file__):
    """Result dict of ``script --child args extra`` run in its own process, with its peak
    RSS, process seconds and the mean 1-minute load over the run."""
    t, load0 = time.perf_counter(), os.getloadavg()[0]
    proc = subprocess.run([sys.executable, os.path.abspath(script), "--child"] + list(args) + list(extra),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-3000:])
        raise SystemExit(f"child {args[0]} failed")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["peak_rss_mb"] = res.pop("_rss_mb")
    res["process_s"] = time.perf_counter() - t
    res["load"] = 0.5 * (load0 + res.pop("load_end"))
    return res


def write_section(text, section=SECTION):
    """Replace (or append) the ``section`` of bench/RESULTS.md by ``text``."""
    sys.path.insert(0, HERE)
    from results_md import write_section as write
    return write(section, text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=40000)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "build", "bench_rectify"))
    ap.add_argument("--direct-cols", type=int, default=1024)
    ap.add_argument("--geoloc-step", type=int, default=16)
    ap.add_argument("--skip", nargs="*", default=[], choices=["gdalwarp", "gdalwarp_product", "direct"])
    ap.add_argument("--section-cols", type=int, default=0,
                    help="only the middle N output columns of the grid (0: the whole strip)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="N: after the runs above, N - 1 more alternations of ours and gdalwarp's own output "
                         "(timed products only), the ratios of all N tabulated")
    ap.add_argument("--child", nargs="+")
    a = ap.parse_args(argv)
    global SECTION_COLS
    if a.section_cols:
        os.environ["BENCH_SECTION_COLS"] = str(a.section_cols)
        SECTION_COLS = a.section_cols
    os.makedirs(a.out, exist_ok=True)
    if a.child:
        kind, folder = a.child[0], a.child[1]
        res = {"indirect": lambda: child_indirect(folder, a.out),
               "gdalwarp": lambda: child_gdalwarp(folder, a.out, a.geoloc_step),
               "gdalwarp_product": lambda: child_gdalwarp_product(folder, a.out, a.geoloc_step),
               "direct": lambda: child_direct(folder, a.out, a.direct_cols)}[kind]()
        res["_rss_mb"] = peak_rss_mb()
        res["load_end"] = os.getloadavg()[0]
        print(json.dumps(res, default=float))
        return 0
    t = time.perf_counter()
    folder = _setup(a.out, a.lines)
    setup_s = time.perf_counter() - t
    rm0 = remap_throughput()
    common = ["--out", a.out, "--direct-cols", str(a.direct_cols), "--geoloc-step", str(a.geoloc_step),
              "--section-cols", str(a.section_cols)]
    res = {"indirect": _run_child(["indirect", folder], common)}
    for k in ("gdalwarp", "gdalwarp_product", "direct"):
        if k not in a.skip and not (k == "gdalwarp_product" and "gdalwarp" in a.skip):
            res[k] = _run_child([k, folder], common)
    pairs = [(res["indirect"], res["gdalwarp"])] if "gdalwarp" in res else []
    if pairs and a.repeat > 1:
        os.environ["BENCH_TIME_ONLY"] = "1"
        try:
            for _ in range(a.repeat - 1):
                pairs.append((_run_child(["indirect", folder], common), _run_child(["gdalwarp", folder], common)))
        finally:
            del os.environ["BENCH_TIME_ONLY"]
    rm1 = remap_throughput()
    ours = res["indirect"]
    npx = ours["cols"] * ours["rows"]
    rows = [("ours indirect (bilinear)", ours, ours["wall_s"], ours["cpu_s"])]
    if "gdalwarp" in res:
        g = res["gdalwarp"]
        rows.append((f"gdalwarp -geoloc (step {g['geoloc_step']}, bilinear)", g, g["wall_s"], g["cpu_s"]))
    if "gdalwarp_product" in res:
        g = res["gdalwarp_product"]
        rows.append((f"gdalwarp -geoloc, ours' product (alpha, 512 tiles, level 1, {g['overviews']} overviews)",
                     g, g["wall_s"], g["cpu_s"]))
    if "direct" in res:
        d = res["direct"]
        rows.append((f"ours direct IDW ({a.direct_cols} columns, extrapolated)", d,
                     d["full_channel_s_extrapolated"], d["cpu_s"]))
    lines = [SECTION, "", f"`bench/bench_rectify.py --lines {a.lines} --section-cols {a.section_cols}` on "
             f"{os.cpu_count()} cores shared with other jobs: "
             f"nadir channel 12000 x {a.lines} (synthetic texture, dpa geometry, truth calibration), output "
             f"{ours['cols']} x {ours['rows']} = {npx / 1e6:.0f} Mpixel of {ours['pixel_size_m']:.3f} m on "
             f"h = {ours['plane_h_m']:.1f} m, track {ours['track_deg']:.2f} deg. Geolocation error: (line, "
             "sample) used per output pixel against the exact per-pixel ground-to-image, "
             "4000 random pixels (600 for IDW). Load: the 1-minute load average during each run; "
             "CPU s: user + system of the process (all threads).", "",
             "| method | wall s | CPU s | Mpixel/s wall | Mpixel per CPU-s | load | peak RSS MB "
             "| geolocation RMS px | median px | 99 % px | max px |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r, wall, cpu in rows:
        geo = r["geolocation"]
        lines.append(f"| {name} | {wall:.1f} | {cpu:.1f} | {npx / wall / 1e6:.1f} | {npx / cpu / 1e6:.1f} "
                     f"| {r['load']:.1f} | {r['peak_rss_mb']:.0f} | {geo['rms_px']:.4f} "
                     f"| {geo.get('p50_px', float('nan')):.4f} | {geo.get('p99_px', float('nan')):.4f} "
                     f"| {geo['max_px']:.4f} |")
    lines += ["", f"cv2.remap bilinear alone in the same run (uint8, 8 Mpixel maps), before / after: "
              f"{rm0[1]:.0f} / {rm1[1]:.0f} Mpixel/s on 1 thread, {rm0[2]:.0f} / {rm1[2]:.0f} on 2. "
              f"Ours end to end: {npx / ours['wall_s'] / 1e6 / (0.5 * (rm0[2] + rm1[2])):.2f} of remap's "
              f"2-thread rate (wall), {npx / ours['cpu_s'] / 1e6 / (0.5 * (rm0[1] + rm1[1])):.2f} of its "
              f"1-thread rate per CPU-s. Ours: nodes {ours.get('nodes', 0)}, cells {ours.get('cells', 0)} "
              f"({ours.get('cells_edge_checked', 0)} also checked at their first and last rows, "
              f"{ours.get('cells_edge_failed', 0)} failing there), "
              f"of which {ours.get('cells_rows', 0)} at the detector joint taken from the detector table's pieces and "
              f"{ours.get('pixels_exact', 0)} pixels solved one by one, {ours.get('pixels_fold', 0)} of them "
              f"in the fold by the vectorized root search ({ours.get('pixels_fold_search', 0)} left to the "
              f"window search); peak RSS of the product alone (before the geolocation check) "
              f"{ours.get('product_rss_mb', float('nan')):.0f} MB; "
              f"setup (simulation + texture) {setup_s:.0f} s, not counted.", "",
              f"CPU by phase of ours ({ours['cpu_total']:.1f} CPU-s in rectify_model, thread CPU, nested "
              f"phases apart): {phase_breakdown(ours)}.", ""]
    if "gdalwarp" in res:
        g = res["gdalwarp"]
        speed = (f"ours / gdalwarp speed: {g['wall_s'] / ours['wall_s']:.1f}x wall, "
                 f"{g['cpu_s'] / ours['cpu_s']:.1f}x CPU (gdalwarp's own output: 256 x 256 tiles, DEFLATE "
                 "level 6, nodata, no overviews); with AVERAGE overviews built after the warp (a nodata "
                 f"product as SPEC allows it) {g['with_overviews_wall_s']:.1f} s wall, "
                 f"{g['with_overviews_cpu_s']:.1f} CPU-s: {g['with_overviews_wall_s'] / ours['wall_s']:.1f}x wall, "
                 f"{g['with_overviews_cpu_s'] / ours['cpu_s']:.1f}x CPU")
        if "gdalwarp_product" in res:
            p = res["gdalwarp_product"]
            speed += (f"; against gdalwarp writing ours' product (alpha band, 512 x 512 tiles, DEFLATE level 1, "
                      f"AVERAGE overviews built in the timing): {p['wall_s'] / ours['wall_s']:.1f}x wall, "
                      f"{p['cpu_s'] / ours['cpu_s']:.1f}x CPU; its warp alone (with the alpha band, before "
                      f"the overviews) {p['warp_wall_s']:.1f} s wall, {p['warp_cpu_s']:.1f} CPU-s: "
                      f"{p['warp_wall_s'] / ours['wall_s']:.1f}x wall, {p['warp_cpu_s'] / ours['cpu_s']:.1f}x CPU")
        lines.insert(-1, speed + ".")
    if len(pairs) > 1:
        lines += repeat_table(pairs)
    return publish(lines, res, SECTION)


def repeat_table(pairs):
    """Markdown lines: ours and gdalwarp's own output run alternately, each pair's ratios
    and their median and minimum (the host's speed drifts between runs; the ratio of a
    pair run back to back carries over)."""
    out = ["Ours and gdalwarp's own output run alternately (run 1: the runs above; the others "
           "time the products only). gdalwarp + overviews: the same run with its AVERAGE overviews "
           "built after the warp, the lightest product SPEC section 5 allows (nodata, overviews):", "",
           "| run | ours wall s | ours CPU s | gdalwarp wall s | gdalwarp CPU s | + overviews wall s "
           "| + overviews CPU s | load | wall ratio | CPU ratio | + overviews wall ratio | + overviews CPU ratio |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rw, rc, ow, oc = [], [], [], []
    for i, (o, g) in enumerate(pairs, 1):
        rw.append(g["wall_s"] / o["wall_s"])
        rc.append(g["cpu_s"] / o["cpu_s"])
        ow.append(g["with_overviews_wall_s"] / o["wall_s"])
        oc.append(g["with_overviews_cpu_s"] / o["cpu_s"])
        out.append(f"| {i} | {o['wall_s']:.1f} | {o['cpu_s']:.1f} | {g['wall_s']:.1f} | {g['cpu_s']:.1f} "
                   f"| {g['with_overviews_wall_s']:.1f} | {g['with_overviews_cpu_s']:.1f} "
                   f"| {0.5 * (o['load'] + g['load']):.1f} | {rw[-1]:.2f}x | {rc[-1]:.2f}x | {ow[-1]:.2f}x "
                   f"| {oc[-1]:.2f}x |")
    out += ["", f"Ours / gdalwarp over the {len(pairs)} pairs: wall median {np.median(rw):.2f}x, minimum "
            f"{min(rw):.2f}x; CPU median {np.median(rc):.2f}x, minimum {min(rc):.2f}x. Ours / gdalwarp + "
            f"overviews: wall median {np.median(ow):.2f}x, minimum {min(ow):.2f}x; CPU median "
            f"{np.median(oc):.2f}x, minimum {min(oc):.2f}x.", ""]
    return out


def publish(lines, res, section):
    """Write the section's lines to bench/RESULTS.md and print them with the raw results."""
    path = write_section("\n".join(lines) + "\n", section=section)
    print("\n".join(lines))
    print(json.dumps(res, indent=1, default=float))
    print("written", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
