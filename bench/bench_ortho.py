"""Ortho of a dpa strip on its DTM: ours indirect, gdalwarp -geoloc, ours direct.

    PYTHONPATH=$P .venv/bin/python bench/bench_ortho.py [--lines 10000] [--section 8192]
        [--data build/bench_rectify] [--out build/bench_ortho] [--geoloc-step 16] [--direct-size 512]

The strip is bench_rectify's (``dpa`` geometry, synthetic 12000-detector nadir texture,
truth calibration), the DTM the simulation's truth DEM. The ortho grid is the
channel's north-up grid at the nadir GSD; ``--section`` N: its middle N x N cells
(0: all). Each method runs in its own process (peak RSS from getrusage):

* ours ``indirect`` end to end (:func:`threeline.core.products.ortho.ortho_model`: DTM
  heights per tile, node lattice, maps, visibility, cv2.remap, DEFLATE tiles, overviews);
* ``gdalwarp`` with geolocation arrays: every ``--geoloc-step``-th strip pixel projected
  onto the DTM with the same poses (the DTM-projected grid), warped into the same grid;
* ours ``direct`` (IDW of every strip pixel projected onto the DTM) on one
  ``--direct-size`` window, extrapolated.

Geolocation error against the exact solution (ground_to_image of the sensor model,
scan-line search, for the cell's ground point on the DTM): ours from the maps,
gdalwarp's and the IDW's from warping/gridding images whose values are the source line
and sample, 3000 random cells of the middle 512 x 512 window. Also ``cv2.remap``
bilinear alone, in the same run. Writes the section "Ortho" of bench/RESULTS.md.
``--accuracy``: only the maps against the exact solution at 20000 random cells of each of
three tiles of the section (middle at attitude kinks, swath edge, corner), printed.
The writer's share: the product's tiles written again by the GeoTiffWriter alone.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_rectify as BR  # noqa: E402  (the strip, geolocation VRTs, child runner, remap, sections)

SECTION = "## Ortho"
WIN = 512


def _context(data, section):
    from threeline.core.ins.orientation import strip_models
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products import ortho as O
    m = load_mission(data)
    model = strip_models(m, os.path.join(data, "truth", "calibration.json"))["strip01"]
    crs = m.mission_crs()
    dtm = os.path.join(data, "truth", "dem.tif")
    dem = O.open_dtm(dtm)
    surface = O.terrain_surface(dem, model, "nadir", crs)
    p = O.nadir_gsd(model, crs, float(np.nanmean(dem.array)))
    grid = O.ortho_grid(model, "nadir", crs, surface, p)
    if section and section < min(grid.cols, grid.rows):
        c0, r0 = (grid.cols - section) // 2, (grid.rows - section) // 2
        grid = O.OrthoGrid(grid.x0 + c0 * p, grid.y0 - r0 * p, p, section, section)
    return m, model, crs, dtm, surface, grid


def _window(grid):
    c0, r0 = max(0, grid.cols // 2 - WIN // 2), max(0, grid.rows // 2 - WIN // 2)
    return c0, min(grid.cols, c0 + WIN), r0, min(grid.rows, r0 + WIN)


def _cells(grid, n=3000, seed=5):
    c0, c1, r0, r1 = _window(grid)
    rng = np.random.default_rng(seed)
    return rng.integers(c0, c1, n), rng.integers(r0, r1, n)


def _heights(dtm, grid, crs, tmp):
    """The DTM heights of the middle window's cells, as the product gets them."""
    from threeline.core.products import ortho as O
    return O.DtmOnGrid(dtm, grid, crs, tmp).heights(*_window(grid))


def _errors(geom, model, grid, H, cols, rows, lines, samples):
    """RMS and max (px) of (lines, samples) against the exact solution at valid cells."""
    from threeline.core.geometry.projection import ground_to_image
    c0, _, r0, _ = _window(grid)
    h = H[rows - r0, cols - c0]
    el, es, fl = ground_to_image(model, "nadir", geom.points_m(cols, rows, h))
    n, det = model.n_lines, model.camera.channel("nadir").detectors
    ok = np.isfinite(el) & ((fl & ~1) == 0) & (el > 2) & (el < n - 3) & (es > 2) & (es < det - 3)
    ok &= np.isfinite(lines) & np.isfinite(samples) & np.isfinite(h)
    d = np.hypot(lines - el, samples - es)[ok]
    if not d.size:
        return {"rms_px": float("nan"), "max_px": float("nan"), "n": 0}
    return BR.error_stats(d)


def _geometry(model, crs, surface, grid):
    from threeline.core.products import ortho as O
    return O.OrthoGeometry(model, "nadir", grid, crs, surface, O.OrthoSettings())


# ------------------------------------------------------------------------ children
def child_indirect(data, out, section):
    from threeline.core.products import ortho as O
    m, model, crs, dtm, surface, grid = _context(data, section)
    t, c = time.perf_counter(), BR.cpu_seconds()
    s = O.ortho_model(model, "nadir", m.strip("strip01").images["nadir"], dtm, crs,
                      os.path.join(out, "ours_indirect.tif"), grid.pixel_size, grid=grid)
    s["wall_s"], s["cpu_s"] = time.perf_counter() - t, BR.cpu_seconds() - c
    s["writer_cpu_s"] = _writer_cpu(os.path.join(out, "ours_indirect.tif"))
    geom = _geometry(model, crs, surface, grid)
    with tempfile.TemporaryDirectory() as tmp:
        H = _heights(dtm, grid, crs, tmp)
    c0, c1, r0, r1 = _window(grid)
    lines, samples = geom.indirect_map(c0, c1, r0, r1, H)
    cols, rows = _cells(grid)
    s["node_step"] = geom.node_step
    s["steps"] = list(geom.steps)
    s["geolocation"] = _errors(geom, model, grid, H, cols, rows, lines[rows - r0, cols - c0],
                               samples[rows - r0, cols - c0])
    return s


def _writer_cpu(path):
    """CPU seconds of the GeoTiffWriter alone on the product at ``path``: its 512 x 512
    tiles (data + alpha) read back and written again as the ortho writes them (DEFLATE
    at the ortho's level, overviews, atomic rename), into a scratch file."""
    from osgeo import gdal
    from threeline.core.io.raster_io import GeoTiffWriter
    from threeline.core.products.ortho import OrthoSettings
    src = gdal.Open(path)
    cols, rows = src.RasterXSize, src.RasterYSize
    tiles = [(c, r, src.GetRasterBand(1).ReadAsArray(c, r, min(WIN, cols - c), min(WIN, rows - r)),
              src.GetRasterBand(2).ReadAsArray(c, r, min(WIN, cols - c), min(WIN, rows - r)) > 0)
             for r in range(0, rows, WIN) for c in range(0, cols, WIN)]
    scratch = path + ".writer.tif"
    c = BR.cpu_seconds()
    with GeoTiffWriter(scratch, cols, rows, src.GetGeoTransform(), src.GetProjection(), tiles[0][2].dtype,
                       alpha=True, zlevel=OrthoSettings().zlevel) as writer:
        for c0, r0, data, alpha in tiles:
            writer.write(data, c0, r0, alpha=alpha)
    cpu = BR.cpu_seconds() - c
    os.remove(scratch)
    return cpu


def _geoloc_on_dtm(model, crs, surface, out, step):
    """2-band GeoTIFF of the mission-CRS (x, y) of every ``step``-th strip pixel on the DTM."""
    from osgeo import gdal
    from threeline.core.geometry.projection import image_to_ground
    geo = os.path.join(out, f"geoloc_dtm_{step}.tif")
    if not os.path.exists(geo):
        LL, SS = BR.geoloc_pixels(model.n_lines, model.camera.channel("nadir").detectors, step)
        X, ok = image_to_ground(model, "nadir", LL.ravel(), SS.ravel(), surface)
        xy = crs.m_to_crs(X)[:, :2]
        xy[~ok] = np.nan
        ds = _create(geo + ".tmp.tif", LL.shape[1], LL.shape[0], 2, gdal.GDT_Float64)
        for b in range(2):
            ds.GetRasterBand(b + 1).WriteArray(xy[:, b].reshape(LL.shape))
            ds.GetRasterBand(b + 1).SetNoDataValue(float("nan"))
        ds = None
        os.replace(geo + ".tmp.tif", geo)       # a killed run leaves no half-written cache
    return geo


def _create(path, width, height, bands, dtype, options=()):
    """A new GeoTIFF at ``path`` (a stale one from an earlier run removed first); a
    failure names the path, GDAL's last message and the free disk (the last full run's
    gdalwarp child once failed here with an empty RuntimeError, not reproduced since)."""
    from osgeo import gdal
    if os.path.exists(path):
        gdal.GetDriverByName("GTiff").Delete(path)
    try:
        ds = gdal.GetDriverByName("GTiff").Create(path, width, height, bands, dtype, list(options))
    except RuntimeError as exc:
        ds, msg = None, str(exc)
    else:
        msg = gdal.GetLastErrorMsg()
    if ds is None:
        free = shutil.disk_usage(os.path.dirname(os.path.abspath(path))).free / 2 ** 30
        raise SystemExit(f"GDAL cannot create {path} ({width} x {height} x {bands}): {msg!r}; {free:.1f} GiB free")
    return ds


def _warp(vrt, path, grid, crs, dtype, window=None, bands=1):
    from osgeo import gdal
    c0, c1, r0, r1 = window or (0, grid.cols, 0, grid.rows)
    p = grid.pixel_size
    ds = _create(path, c1 - c0, r1 - r0, bands, dtype,
                 ["TILED=YES", "COMPRESS=DEFLATE", "NUM_THREADS=2", "BIGTIFF=IF_SAFER"])
    ds.SetGeoTransform((grid.x0 + c0 * p, p, 0.0, grid.y0 - r0 * p, 0.0, -p))
    ds.SetProjection(crs.wkt())
    t, c = time.perf_counter(), BR.cpu_seconds()
    gdal.Warp(ds, vrt, geoloc=True, resampleAlg="bilinear", multithread=True, warpOptions=["NUM_THREADS=2"],
              warpMemoryLimit=512, dstNodata=0 if bands == 1 else -1e9)
    ds.FlushCache()
    return ds, time.perf_counter() - t, BR.cpu_seconds() - c


def child_gdalwarp(data, out, section, step):
    from osgeo import gdal
    m, model, crs, dtm, surface, grid = _context(data, section)
    geo = _geoloc_on_dtm(model, crs, surface, out, step)
    src = m.strip("strip01").images["nadir"]
    vrt = BR.geoloc_vrt(src, geo, os.path.join(out, "geoloc_nadir.vrt"), step, crs.wkt())
    ds, wall, cpu = _warp(vrt, os.path.join(out, "gdalwarp.tif"), grid, crs, gdal.GDT_Byte)
    del ds
    idx = BR.index_image(os.path.join(out, "line_sample.tif"), model.n_lines, model.camera.channel("nadir").detectors)
    vrt2 = BR.geoloc_vrt(idx, geo, os.path.join(out, "geoloc_index.vrt"), step, crs.wkt())
    win = _window(grid)
    w, _, _ = _warp(vrt2, os.path.join(out, "gdalwarp_index.tif"), grid, crs, gdal.GDT_Float32, win, 2)
    L, S = w.GetRasterBand(1).ReadAsArray().astype(float), w.GetRasterBand(2).ReadAsArray().astype(float)
    L[L < -1e8], S[S < -1e8] = np.nan, np.nan
    geom = _geometry(model, crs, surface, grid)
    with tempfile.TemporaryDirectory() as tmp:
        H = _heights(dtm, grid, crs, tmp)
    cols, rows = _cells(grid)
    c0, _, r0, _ = win
    return {"wall_s": wall, "cpu_s": cpu, "geoloc_step": step,
            "geolocation": _errors(geom, model, grid, H, cols, rows, L[rows - r0, cols - c0], S[rows - r0, cols - c0])}


class _IndexSource:
    """A source whose pixels are their own line (band 0) or sample (band 1) index."""

    dtype = np.dtype(np.float64)

    def __init__(self, which):
        self.which = which

    def read(self, s0, l0, width, height):
        ll, ss = np.mgrid[l0:l0 + height, s0:s0 + width].astype(float)
        return ll if self.which == 0 else ss

    def empty(self, shape):
        """A window of one band, as :meth:`threeline.core.products.rectify.SourceLines.empty`."""
        return np.zeros(shape, self.dtype)


def child_direct(data, out, section, size):
    from threeline.core.products import ortho as O
    from threeline.core.products.rectify import SourceLines
    m, model, crs, dtm, surface, grid = _context(data, section)
    geom = _geometry(model, crs, surface, grid)
    src = SourceLines(m.strip("strip01").images["nadir"])
    global WIN
    WIN = min(WIN, size)
    with tempfile.TemporaryDirectory() as tmp:
        H = _heights(dtm, grid, crs, tmp)
    c0, c1, r0, r1 = _window(grid)
    t, c = time.perf_counter(), BR.cpu_seconds()
    O.ortho_window(geom, src, H, c0, c1, r0, r1, method="direct")
    wall, cpu = time.perf_counter() - t, BR.cpu_seconds() - c
    n = (c1 - c0) * (r1 - r0)
    lines, samples = geom.indirect_map(c0, c1, r0, r1, H)
    valid = geom.valid(lines, samples)
    got = []
    for which in (0, 1):
        v, ok = O._direct_tile(geom, _IndexSource(which), lines, samples, valid, c0, c1, r0, r1, np.float64)
        got.append(np.where(ok, v, np.nan))
    cols, rows = _cells(grid, 600)
    scale = grid.cols * grid.rows / n
    return {"wall_s": wall * scale, "cpu_s": cpu * scale, "window_px": n, "mpixel_per_s": n / wall / 1e6,
            "geolocation": _errors(geom, model, grid, H, cols, rows, got[0][rows - r0, cols - c0],
                                   got[1][rows - r0, cols - c0])}


def accuracy(data, section, tiles=((3072, 6144), (7680, 0), (0, 0), (6144, 4096), (6144, 7168)), n=20000, seed=11):
    """Max and RMS (px) of our maps against the exact solution (ground_to_image with
    scan-line search) at ``n`` random cells of each 512 x 512 tile (c0, r0) of the
    section, with the tile's sample range and map CPU seconds; printed, not published."""
    from threeline.core.geometry.projection import ground_to_image
    from threeline.core.products import ortho as O
    m, model, crs, dtm, surface, grid = _context(data, section)
    geom = _geometry(model, crs, surface, grid)
    n_lines, det = model.n_lines, model.camera.channel("nadir").detectors
    with tempfile.TemporaryDirectory() as tmp:
        heights = O.DtmOnGrid(dtm, grid, crs, tmp)
        for c0, r0 in tiles:
            H = heights.heights(c0, c0 + WIN, r0, r0 + WIN)
            t = time.thread_time()
            lines, samples = geom.indirect_map(c0, c0 + WIN, r0, r0 + WIN, H)
            cpu = time.thread_time() - t
            rng = np.random.default_rng(seed)
            rr, cc = rng.integers(0, WIN, n), rng.integers(0, WIN, n)
            el, es, fl = ground_to_image(model, "nadir", geom.points_m(cc + c0, rr + r0, H[rr, cc]))
            ok = (np.isfinite(el) & ((fl & ~1) == 0) & (el > 2) & (el < n_lines - 3) & (es > 2) & (es < det - 3)
                  & np.isfinite(lines[rr, cc]))
            d = np.hypot(lines[rr, cc] - el, samples[rr, cc] - es)[ok]
            print(f"tile ({c0}, {r0}): {ok.sum()} cells, max {d.max():.4f} px, RMS {np.sqrt(np.mean(d ** 2)):.4f} px, "
                  f"samples {np.nanmin(samples):.0f} .. {np.nanmax(samples):.0f}, map {cpu:.3f} CPU-s")


# ------------------------------------------------------------------------ driver
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=10000)
    ap.add_argument("--section", type=int, default=8192, help="the middle N x N cells of the grid (0: all)")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(HERE), "build", "bench_rectify"))
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "build", "bench_ortho"))
    ap.add_argument("--geoloc-step", type=int, default=16)
    ap.add_argument("--direct-size", type=int, default=512)
    ap.add_argument("--skip", nargs="*", default=[], choices=["gdalwarp", "direct"])
    ap.add_argument("--child", nargs="+")
    ap.add_argument("--accuracy", action="store_true",
                    help="only the maps against the exact solution on three tiles of the section (printed)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    if a.accuracy:
        accuracy(BR._setup(a.data, a.lines), a.section)
        return 0
    if a.child:
        kind, data = a.child[0], a.child[1]
        res = {"indirect": lambda: child_indirect(data, a.out, a.section),
               "gdalwarp": lambda: child_gdalwarp(data, a.out, a.section, a.geoloc_step),
               "direct": lambda: child_direct(data, a.out, a.section, a.direct_size)}[kind]()
        res["_rss_mb"] = BR.peak_rss_mb()
        res["load_end"] = os.getloadavg()[0]
        print(json.dumps(res, default=float))
        return 0
    data = BR._setup(a.data, a.lines)
    common = ["--out", a.out, "--section", str(a.section), "--geoloc-step", str(a.geoloc_step),
              "--direct-size", str(a.direct_size)]
    rm0 = BR.remap_throughput()
    res = {"indirect": BR._run_child(["indirect", data], common, __file__)}
    for k in ("gdalwarp", "direct"):
        if k not in a.skip:
            res[k] = BR._run_child([k, data], common, __file__)
    rm1 = BR.remap_throughput()
    ours = res["indirect"]
    npx = ours["cols"] * ours["rows"]
    lines = [SECTION, "", f"`bench/bench_ortho.py --lines {a.lines} --section {a.section} --direct-size "
             f"{a.direct_size}` on {os.cpu_count()} "
             f"cores shared with other jobs: nadir channel 12000 x {a.lines} of bench_rectify's strip on its "
             f"truth DEM, ortho {ours['cols']} x {ours['rows']} = {npx / 1e6:.1f} Mpixel of "
             f"{ours['pixel_size_m']:.3f} m, bilinear; ours: node steps {' x '.join(map(str, ours.get('steps', [])))} "
             f"px (x, y), {ours.get('nodes', 0)} nodes, {ours.get('checks', 0)} check points, "
             f"{ours.get('cells_finer', 0)} of {ours.get('lattice_cells', 0)} lattice cells interpolated again on "
             f"a 4x finer lattice, {ours.get('windows_pieces', 0)} windows across the detector arrays' butt joint "
             f"from the arrays' own maps, {ours.get('pixels_exact', 0)} cells "
             f"({ours.get('pixels_exact', 0) / max(npx, 1):.2%}) solved per pixel, "
             f"{ours.get('hidden_cells', 0)} hidden "
             f"cells; its set-up cut to the section (DTM surface, footprint predictor, motion step) "
             f"{ours.get('setup_s', 0):.1f} s wall, {ours.get('setup_cpu_s', 0):.1f} CPU-s; per-thread CPU-s of the "
             f"tiles: DTM heights {ours.get('dtm_cpu_s', 0):.1f}, map {ours.get('map_cpu_s', 0):.1f}, "
             f"visibility {ours.get('visibility_cpu_s', 0):.1f}, "
             f"crop + remap {ours.get('resample_cpu_s', 0):.1f} (the rest: DEFLATE, overviews, threads; the "
             f"GeoTiffWriter alone, the product's tiles written again: {ours.get('writer_cpu_s', 0):.1f} CPU-s). "
             "Geolocation error against the exact "
             "ground-to-image of the cell's DTM point, 3000 random cells of the middle 512 x 512 window "
             "(600 for the IDW). Load: 1-minute load average during the run; CPU s: user + system, all threads.",
             "", "| method | wall s | CPU s | Mpixel/s wall | Mpixel per CPU-s | load | peak RSS MB "
             "| geolocation RMS px | median px | 99 % px | max px |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    names = {"indirect": "ours indirect (bilinear)", "gdalwarp": f"gdalwarp -geoloc on the DTM (step {a.geoloc_step})",
             "direct": f"ours direct IDW ({a.direct_size} x {a.direct_size} window, extrapolated)"}
    for k, r in res.items():
        geo = r["geolocation"]
        lines.append(f"| {names[k]} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {npx / r['wall_s'] / 1e6:.1f} "
                     f"| {npx / r['cpu_s'] / 1e6:.1f} | {r['load']:.1f} | {r['peak_rss_mb']:.0f} "
                     f"| {geo['rms_px']:.4f} "
                     f"| {geo.get('p50_px', float('nan')):.4f} | {geo.get('p99_px', float('nan')):.4f} "
                     f"| {geo['max_px']:.4f} |")
    lines += ["", f"cv2.remap bilinear alone in the same run, before / after: {rm0[1]:.0f} / {rm1[1]:.0f} "
              f"Mpixel/s on 1 thread, {rm0[2]:.0f} / {rm1[2]:.0f} on 2."]
    if "gdalwarp" in res:
        g = res["gdalwarp"]
        lines.append(f"ours / gdalwarp speed: {g['wall_s'] / ours['wall_s']:.1f}x wall, "
                     f"{g['cpu_s'] / ours['cpu_s']:.1f}x CPU.")
    return BR.publish(lines, res, SECTION)


if __name__ == "__main__":
    sys.exit(main())
