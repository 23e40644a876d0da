"""DTM of a strip by dense matching of its rectified channels (threeline:dtm; reference
paper, section 4; docs/formats.md, section 5 "DTM"; method and figures: docs/dtm.md).

1. The forward, nadir and backward channels are rectified onto one plane (the surface
   of constant ellipsoidal height at the mean height of the ground points) and one
   flight-aligned grid at the nadir GSD (:func:`.rectify.rectify_model`,
   :mod:`.rectified_grid`): quasi-epipolar, parallax along the columns.
2. Tiles of ``tile`` x ``tile`` pixels, with collars wider than the largest parallax,
   are matched by SGBM (:mod:`..matching.dense`) forward-backward (the base of the
   strip), forward-nadir and nadir-backward, each with its left-right check; the
   disparity ranges come from the geometry: per tile, the height range of the ground
   points (and an adjustment's points.csv) near it plus a margin, else the strip's range
   (:func:`tile_height_range`), projected into the channels at the tile
   (:func:`disparity_bounds`).
3. A forward-backward match is validated by the chain forward -> nadir -> backward:
   where the chain exists it must land within ``validation_px`` of the backward pixel,
   and the match gets the nadir ray as a third ray; where the nadir pair has no match
   (occlusion, low contrast) the forward-backward match stands alone (2 rays).
4. Every surviving match is brought back into the original strips (plane point ->
   ground-to-image per channel, paper section 4.2: from the rectification's own line map,
   :class:`MapStart`, one secant step, :meth:`.rectify.ChannelGeometry.check`, else
   :meth:`.rectify.ChannelGeometry.solve`) and intersected rigorously by least squares with the calibrated orientation
   (:func:`.intersect.intersect_dense`, the Gauss-Newton of :func:`.intersect.intersect_points`:
   image-space, covariance
   ``(A^T W A)^-1`` from ``sigma_px`` per image coordinate), giving each 3-D point its
   height and ``sigma_z``; points whose ray residuals exceed ``max_rmse_px`` are
   rejected (mismatches the chain did not catch).
5. The points are gridded into the north-up DTM grid (mission CRS, origin at whole
   multiples of PIXEL_SIZE): band 1 the **median** height of the points in a cell,
   band 2 the median ``sigma_z`` of those points (the precision of one intersected
   point; docs/conventions.md). Cells are finished in blocks as soon as no later tile can
   reach them, so memory stays bounded along the strip.
6. ``FILL_HOLES``: empty cells inside the triple overlap are filled by GDAL's inverse-
   distance ``FillNodata`` (up to ``fill_max_px`` cells away) and carry band 2 = -1.
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import tempfile
import threading
import time

import numpy as np
from osgeo import gdal, ogr
from scipy import ndimage

from ..blas_threads import blas_threads
from ..errors import InputError, OutputError
from ..executor import open_executor, scheduler_address
from ..geometry.pose_table import PoseTable
from ..geometry.projection import ground_to_image, image_to_ground
from ..geometry.terrain import EllipsoidalHeightSurface
from ..io.raster_io import GeoTiffWriter
from ..parallel import slices, thread_map, workers
from ..matching.dense import SgbmSettings, chain_disparity, disparity_window, match_pair, to_uint8
from ..progress import Progress
from .dtm_spikes import remove_spikes
from .intersect import intersect_dense
from .ortho import OrthoGrid
from .rectified_grid import PlaneLattice, rectified_grid
from .tiled import _plain, _run_folder
from .rectify import (METHODS, ChannelGeometry, calibration_label, indirect_map32, nadir_gsd, product_inputs,
                      rectify_model)

gdal.UseExceptions()
ogr.UseExceptions()

NODATA = -9999.0
FILLED = -1.0
CHANNELS = ("forward", "nadir", "backward")
BLOCK = 512
# per tile and summed over the tiles: counts, wall seconds, CPU seconds (of the intersection
# the threads' own; of the matching the process's while it runs, OpenCV's threads included)
TILE_COUNTS = {"matches": 0, "intersected": 0, "validated": 0, "rejected_rmse": 0, "points": 0,
               "seconds_matching": 0.0, "seconds_intersection": 0.0, "cpu_seconds_matching": 0.0,
               "cpu_seconds_back_projection": 0.0, "cpu_seconds_intersection": 0.0}


@dataclasses.dataclass
class DtmSettings:
    """Tuning of threeline:dtm (docs/dtm.md)."""

    tile: int = 1024                 # rectified pixels per tile side (core, without collars)
    collar_rows: int = 32            # context across track (px)
    collar_cols_min: int = 48        # along track: at least, else the largest parallax + block
    height_margin_m: float = 50.0    # the ground points' height range widened by this ...
    height_margin_rel: float = 0.25  # ... and this share of the range, each side
    tile_margin_m: float = 30.0      # per tile: the heights of the points near it widened by this
    tile_min_points: int = 3         # ... when at least this many points are near it
    tile_near: float = 0.5           # "near": within this share of the tile's extent of its footprint
    disparity_margin_px: float = 4.0
    validation_px: float = 1.0       # forward -> nadir -> backward chain vs forward-backward
    sigma_px: float = 0.3            # a match's standard deviation per image coordinate (px)
    max_rmse_px: float = 1.0         # ray residual RMS above which a point is a mismatch
    secant_lines: float = 0.005      # back-projection: one secant step from the map's start line
    #                                  where it moves at most this (lines), else Newton (docs/dtm.md)
    require_validation: bool = True  # forward-backward matches without a nadir chain are dropped
    max_iter: int = 5                # Gauss-Newton of the intersection: iterations, tolerance (m)
    tol_m: float = 1e-3
    chunk: int = 10000               # matches intersected at once: arrays that stay in the CPU's
    #                                  caches (50000: 1.3-1.7x the CPU per match, docs/dtm.md)
    fill_max_px: int = 100           # FILL_HOLES: search distance (DTM cells)
    spike_cells: int = 16            # blobs of fewer cells off the surface are removed (dtm_spikes; < 2: none)
    intersect_stride: int | None = 1      # 1: intersect every match; k > 1: the median match of
    #                                       every k x k/2 block (None: k = PIXEL_SIZE / rectified pixel)
    section: tuple | None = None     # (c0, c1, r0, r1) of the rectified grid: only this window
    #                                  (benchmarks of a part of a long strip)
    sgbm: SgbmSettings = dataclasses.field(default_factory=SgbmSettings)


# --------------------------------------------------------------------------- geometry
def height_range(mission, margin_m=50.0, margin_rel=0.25):
    """(h_lo, h_hi) m: the heights of the mission's ground points widened by ``margin_m``
    and ``margin_rel`` of their range on each side (the search range of the matching)."""
    gp = mission.ground_points
    if gp is None or not len(gp.ids):
        raise InputError(f"{mission.path}: threeline:dtm needs the mission's ground points (ground_points.csv) "
                         "for the height range of the matching; the mission has none")
    z = gp.xyz[:, 2]
    lo, hi = float(np.min(z)), float(np.max(z))
    pad = margin_m + margin_rel * (hi - lo)
    return lo - pad, hi + pad


def reference_points(mission, calibration=None):
    """(N,3) mission-CRS points whose heights sample the terrain: the mission's ground
    points and, with a CALIBRATION that is an adjustment output folder, its points.csv
    (the adjusted tie and ground points; docs/formats.md, section 6)."""
    from ..io.ground_points_io import read_ground_points
    parts = []
    gp = mission.ground_points
    if gp is not None and len(gp.ids):
        parts.append(gp.xyz)
    if calibration and os.path.isdir(os.fspath(calibration)):
        path = os.path.join(os.fspath(calibration), "points.csv")
        if os.path.isfile(path):
            parts.append(read_ground_points(path, roles=None, extra_columns=("rays",)).xyz)
    xyz = np.concatenate(parts) if parts else np.zeros((0, 3))
    return xyz[np.all(np.isfinite(xyz), axis=1)]


def tile_height_range(grid, tile, points, h_range, st: DtmSettings):
    """(h_lo, h_hi, source) m: the search range of the heights of the tile ``(c0, c1, r0,
    r1)`` of the rectified grid: the heights of the reference ``points`` (N,3, mission
    CRS, :func:`reference_points`) within ``st.tile_near`` of the tile's extent of its
    footprint, widened by ``st.tile_margin_m`` and ``st.height_margin_rel`` of their
    range each side and cut to the strip's range ``h_range``; the strip's range itself
    when fewer than ``st.tile_min_points`` points are near (``source`` says which)."""
    c0, c1, r0, r1 = tile
    x, y = grid.xy(np.array([c0, c1, c1, c0], float), np.array([r0, r0, r1, r1], float))
    near = st.tile_near * max(np.ptp(x), np.ptp(y))
    p = np.asarray(points, float).reshape(-1, 3)
    k = (p[:, 0] >= x.min() - near) & (p[:, 0] <= x.max() + near) & \
        (p[:, 1] >= y.min() - near) & (p[:, 1] <= y.max() + near)
    if int(k.sum()) < st.tile_min_points:
        return float(h_range[0]), float(h_range[1]), f"the strip's range ({int(k.sum())} points near the tile)"
    z = p[k, 2]
    pad = st.tile_margin_m + st.height_margin_rel * float(np.ptp(z))
    lo, hi = max(float(h_range[0]), float(z.min()) - pad), min(float(h_range[1]), float(z.max()) + pad)
    if hi <= lo:
        return float(h_range[0]), float(h_range[1]), "the strip's range (the points near the tile are outside it)"
    return lo, hi, f"{int(k.sum())} ground/tie points near the tile"


def plane_columns(tables, grid, crs, x, y, h, surface):
    """{channel: grid column (pixel index coordinates) where the ground point (x, y, h)
    (mission CRS) appears in the channel's rectified image}: ground-to-image into the
    strip (section 4.2), then the pixel's ray onto the plane. NaN outside the channel."""
    X = crs.crs_to_m(np.column_stack([np.ravel(x), np.ravel(y), np.broadcast_to(h, np.size(x))]))
    out = {}
    for ch, table in tables.items():
        lines, samples, flags = ground_to_image(table, ch, X)
        det = table.camera.channel(ch).detectors
        good = ((flags & ~1) == 0) & (lines >= -0.5) & (lines <= table.n_lines - 0.5) & \
            (samples >= -0.5) & (samples <= det - 0.5)
        cols = np.full(X.shape[0], np.nan)
        if good.any():
            P, hit = image_to_ground(table, ch, lines[good], samples[good], surface)
            a, _ = grid.pixel(*crs.m_to_crs(P)[:, :2].T)
            cols[np.flatnonzero(good)[hit]] = a[hit] - 0.5
        out[ch] = cols
    return out


def disparity_bounds(tables, grid, crs, surface, c0, c1, r0, r1, h_lo, h_hi, n=5):
    """{(left, right): (d_min, d_max)} px of the pairs over the window [c0, c1) x [r0, r1):
    the columns of ground points of the heights h_lo and h_hi below an n x n lattice of
    the window, projected into the channels (:func:`plane_columns`); None when no
    point of the window is seen by both channels."""
    C, R = np.meshgrid(np.linspace(c0, c1, n), np.linspace(r0, r1, n))
    x, y = grid.xy(C.ravel() + 0.5, R.ravel() + 0.5)
    cols = [plane_columns(tables, grid, crs, x, y, h, surface) for h in (h_lo, h_hi)]
    out = {}
    for a, b in (("forward", "backward"), ("forward", "nadir"), ("nadir", "backward")):
        d = np.concatenate([c[a] - c[b] for c in cols])
        d = d[np.isfinite(d)]
        out[(a, b)] = (float(d.min()), float(d.max())) if d.size else None
    return out


def channel_outline(model, channel, crs, h, n_edge=100):
    """ogr Polygon (mission CRS x, y) of the channel's footprint on the surface h = const."""
    n, det = model.n_lines, model.camera.channel(channel).detectors
    el, es = np.linspace(-0.5, n - 0.5, n_edge), np.linspace(-0.5, det - 0.5, n_edge)
    lines = np.concatenate([el, np.full(n_edge, n - 0.5), el[::-1], np.full(n_edge, -0.5)])
    samples = np.concatenate([np.full(n_edge, -0.5), es, np.full(n_edge, det - 0.5), es[::-1]])
    X, ok = image_to_ground(model, channel, lines, samples, EllipsoidalHeightSurface(h, model.frame))
    xy = crs.m_to_crs(X[ok])[:, :2]
    ring = ogr.Geometry(ogr.wkbLinearRing)
    for px, py in np.vstack([xy, xy[:1]]):
        ring.AddPoint_2D(float(px), float(py))
    poly = ogr.Geometry(ogr.wkbPolygon)
    poly.AddGeometry(ring)
    return poly.Buffer(0)


def triple_overlap(model, crs, heights):
    """ogr Polygon seen by all three channels on every surface h = const of ``heights``
    (the conservative triple overlap for terrain inside that height range)."""
    area = None
    for h in heights:
        for ch in CHANNELS:
            p = channel_outline(model, ch, crs, h)
            area = p if area is None else area.Intersection(p)
    return area


def _section(grid, overlap, section):
    """(the rectified grid cut to the window (c0, c1, r0, r1), the triple overlap cut to it
    or None without one)."""
    c0, c1, r0, r1 = (int(v) for v in section)
    c0, r0, c1, r1 = max(0, c0), max(0, r0), min(grid.cols, c1), min(grid.rows, r1)
    if c1 <= c0 or r1 <= r0:
        raise InputError(f"section {section}: outside the rectified grid of {grid.cols} x {grid.rows} px")
    x, y = grid.xy(np.array([c0, c1, c1, c0, c0], float), np.array([r0, r0, r1, r1, r0], float))
    ring = ogr.Geometry(ogr.wkbLinearRing)
    for px, py in zip(x, y):
        ring.AddPoint_2D(float(px), float(py))
    window = ogr.Geometry(ogr.wkbPolygon)
    window.AddGeometry(ring)
    ox, oy = grid.xy(np.array([float(c0)]), np.array([float(r0)]))
    return (dataclasses.replace(grid, cols=c1 - c0, rows=r1 - r0, origin=(float(ox[0]), float(oy[0]))),
            overlap.Intersection(window) if overlap is not None else None)


def dtm_grid(polygon, pixel_size) -> OrthoGrid:
    """North-up grid (origin at whole multiples of ``pixel_size``) covering ``polygon``."""
    x0, x1, y0, y1 = polygon.GetEnvelope()
    p = float(pixel_size)
    c0, c1 = np.floor(x0 / p), np.ceil(x1 / p)
    r0, r1 = np.floor(-y1 / p), np.ceil(-y0 / p)
    cols, rows = int(c1 - c0), int(r1 - r0)
    if cols < 1 or rows < 1 or cols * rows > 4e9:
        raise InputError(f"PIXEL_SIZE {p} m gives a {cols} x {rows} DTM grid")
    return OrthoGrid(float(c0 * p), float(-r0 * p), p, cols, rows)


def polygon_mask(polygon, grid: OrthoGrid, c0, r0, cols, rows):
    """bool (rows, cols) of the cells of the window whose centres lie inside ``polygon``."""
    ds = gdal.GetDriverByName("MEM").Create("", cols, rows, 1, gdal.GDT_Byte)
    p = grid.pixel_size
    ds.SetGeoTransform((grid.x0 + c0 * p, p, 0.0, grid.y0 - r0 * p, 0.0, -p))
    src = ogr.GetDriverByName("Memory").CreateDataSource("")
    lyr = src.CreateLayer("p", None, ogr.wkbPolygon)
    f = ogr.Feature(lyr.GetLayerDefn())
    f.SetGeometry(polygon)
    lyr.CreateFeature(f)
    gdal.PushErrorHandler("CPLQuietErrorHandler")     # neither side has a CRS: same coordinates
    try:
        gdal.RasterizeLayer(ds, [1], lyr, burn_values=[1])
    finally:
        gdal.PopErrorHandler()
    return ds.ReadAsArray().astype(bool)


# --------------------------------------------------------------------------- matching
class _Rectified:
    """Windows (image, valid) of a rectified channel written by rectify_model."""

    def __init__(self, path):
        self.ds = gdal.Open(path)
        self.img, self.alpha = self.ds.GetRasterBand(1), self.ds.GetRasterBand(2)

    def window(self, c0, r0, cols, rows):
        return self.img.ReadAsArray(c0, r0, cols, rows), self.alpha.ReadAsArray(c0, r0, cols, rows) > 0


def match_tile(images, bounds, st: DtmSettings):
    """Disparities of one tile window: {"fb", "fn", "nb"} (float32, NaN: none), and the
    validated forward -> nadir disparity ("fn_valid": NaN where the fb match is not
    confirmed by a chain through the nadir image)."""
    (F, vf), (N, vn), (B, vb) = images
    f8, n8, b8 = to_uint8([F, N, B], [vf, vn, vb])
    out = {}
    for key, (L, VL, R, VR), pair in (("fb", (f8, vf, b8, vb), ("forward", "backward")),
                                      ("fn", (f8, vf, n8, vn), ("forward", "nadir")),
                                      ("nb", (n8, vn, b8, vb), ("nadir", "backward"))):
        b = bounds[pair]
        if b is None:
            out[key] = np.full(F.shape, np.nan, np.float32)
            continue
        m = st.disparity_margin_px
        out[key] = match_pair(L, R, VL, VR, b[0] - m, b[1] + m, st.sgbm)
    chain = chain_disparity(out["fn"], out["nb"])
    agree = np.abs(chain - out["fb"]) <= st.validation_px
    refuted = np.isfinite(chain) & ~agree
    out["fb"] = np.where(refuted, np.float32(np.nan), out["fb"])
    out["fn_valid"] = np.where(agree, out["fn"], np.float32(np.nan))
    return out


class MapStart:
    """Start lines of the back-projection of plane points of one channel (the rectified
    grid's pixel index coordinates ``cols``, ``rows``): the rectification's own float32
    line map (:func:`.rectify.indirect_map32`: the spline of the exact solutions at its
    nodes, checked at every cell, rough motion and the butt joint of the detector arrays
    solved apart; ~0.002 px) over the pixels the points lie between, interpolated
    bilinearly at their sub-pixel positions (``scipy.ndimage.map_coordinates``). Not in
    the channel's fold intervals (``ChannelGeometry.folds``): the back-projection runs the
    fold search there whatever the start, and the map would solve every pixel of them
    (most of its cost on the turbulent mini strip). NaN (the solver's predictor) there,
    where a neighbouring pixel of the map has no line and outside the points' window. On
    the bench's DPA window the start is ~1e-3 lines from the root, the predictor's 1.5
    (docs/dtm.md)."""

    def __init__(self, geom, cols, rows, settings=None):
        fin = np.isfinite(cols) & np.isfinite(rows)
        self.maps = []                    # (first col, first row, lines, line offset) per column piece
        if not fin.any():
            return
        g = geom.grid
        # the pixels around the points (bilinear interpolation needs the next one too),
        # cut into the pieces between the folds
        c0 = max(0, int(np.floor(np.min(cols[fin]))))
        r0 = max(0, int(np.floor(np.min(rows[fin]))))
        c1 = min(g.cols, int(np.floor(np.max(cols[fin]))) + 2)
        r1 = min(g.rows, int(np.floor(np.max(rows[fin]))) + 2)
        edges = [c0]
        for lo, hi in geom.folds:
            edges += [int(np.clip(np.floor(lo), c0, c1)), int(np.clip(np.ceil(hi) + 1, c0, c1))]
        edges.append(c1)
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a >= 2 and r1 - r0 >= 2:
                lines, _, l_off, _ = indirect_map32(geom, a, b, r0, r1, settings)
                self.maps.append((a, r0, lines, l_off))

    def __call__(self, cols, rows):
        """Start lines (N,) of the plane points (cols, rows); NaN: none."""
        cols, rows = np.ravel(cols).astype(float), np.ravel(rows).astype(float)
        out = np.full(cols.size, np.nan)
        for a, r0, lines, l_off in self.maps:
            k = np.flatnonzero((cols >= a) & (cols <= a + lines.shape[1] - 1))
            if k.size:
                out[k] = ndimage.map_coordinates(lines, [rows[k] - r0, cols[k] - a], output=np.float64, order=1,
                                                 mode="constant", cval=np.nan, prefilter=False) + l_off
        return out


def fold_rays(geom, cols, rows):
    """The rays of one channel (plane points (cols, rows), NaN: none) whose points lie in
    the channel's fold intervals, solved for a whole tile at once by the vectorized fold
    search (:meth:`.rectify.ChannelGeometry.solve`: its offsets at every
    line of the fold window, at the nodes of the cells the points fill, shared by the
    tile's points instead of a piece's). Returns {"fold": (N,) bool, "lines", "samples"
    (N,) NaN outside it or without a root, "double" (N,) bool}, the ``folds`` of
    :func:`intersect_matches`."""
    cols, rows = np.asarray(cols, float), np.asarray(rows, float)
    fold = np.isfinite(cols) & geom.in_fold(cols)
    out = {"fold": fold, "lines": np.full(cols.size, np.nan), "samples": np.full(cols.size, np.nan),
           "double": np.zeros(cols.size, bool)}
    k = np.flatnonzero(fold)
    if k.size:
        out["lines"][k], out["samples"][k], out["double"][k] = geom.solve(cols[k], rows[k])
    return out


def intersect_matches(models, strip, geoms, fcols, rows, bcols, ncols, st: DtmSettings, crs, cpu=None,
                      guesses=None, folds=None):
    """Mission-CRS points (P,3), sigma_z (P,) and ray residual RMS (P,) of the matches
    (forward pixel (fcols, rows), backward (bcols, rows), nadir (ncols, rows) or NaN):
    each pixel brought back into its original strip (``guesses``: {channel:
    :class:`MapStart`}, the start lines: one secant step, :meth:`.rectify.ChannelGeometry.check`,
    where it moves at most ``st.secant_lines``, else Newton to 1e-6 line; without: Newton
    from the line predictor; ``folds``: {channel: :func:`fold_rays` of these points},
    the rays in its fold intervals already solved), the rays of a match intersected
    by least squares (:func:`.intersect.intersect_dense`: the Gauss-Newton of
    :func:`.intersect.intersect_points` for equal weights ``sigma_px``, no blunder test).
    ``cpu``: a dict that gets this thread's CPU seconds of the back-projection and of the
    intersection ("back_projection", "intersection")."""
    t0 = time.thread_time()
    n = fcols.size
    ids, chans, lines, samples = [], [], [], []
    for ch, cols in (("forward", fcols), ("backward", bcols), ("nadir", ncols)):
        k = np.flatnonzero(np.isfinite(cols))
        if not k.size:
            continue
        geom = geoms[ch]
        ln, sm, dbl = np.full(k.size, np.nan), np.full(k.size, np.nan), np.zeros(k.size, bool)
        if folds and ch in folds:
            f = folds[ch]["fold"][k]
            kf = k[f]
            ln[f], sm[f], dbl[f] = folds[ch]["lines"][kf], folds[ch]["samples"][kf], folds[ch]["double"][kf]
        else:
            f = np.zeros(k.size, bool)
        r = ~f
        kr = k[r]
        if kr.size and guesses and ch in guesses:
            # from the map's line (~1e-3 off) one secant step of the along-track offset lands
            # within ~1e-5 line of the root (two evaluations instead of Newton's four); longer
            # steps and points without a start by Newton, folds by the fold search
            ln[r], sm[r], dbl[r] = geom.check(cols[kr], rows[kr], guesses[ch](cols[kr], rows[kr]),
                                              max_step=st.secant_lines)
        elif kr.size:
            ln[r], sm[r], dbl[r] = geom.solve(cols[kr], rows[kr])
        good = geom.valid(ln, sm) & ~dbl
        ids.append(k[good])
        chans.append(np.full(int(good.sum()), ch, dtype=object))
        lines.append(ln[good])
        samples.append(sm[good])
    ids = np.concatenate(ids)
    # only matches with 2+ rays are intersected; the others stay NaN
    two = (np.bincount(ids, minlength=n) >= 2)[ids]
    ids = ids[two]
    matches, pidx = np.unique(ids, return_inverse=True)
    xyz = np.full((n, 3), np.nan)
    sz = np.full(n, np.nan)
    rmse = np.full(n, np.nan)
    t1 = time.thread_time()
    if matches.size:
        # 1 mm is ample for a DTM point (the default 1e-5 m costs twice the iterations)
        p, sig, r, _ = intersect_dense(models, strip, np.concatenate(chans)[two], np.concatenate(lines)[two],
                                       np.concatenate(samples)[two], pidx, matches.size, st.sigma_px, crs,
                                       max_iter=st.max_iter, tol_m=st.tol_m)
        xyz[matches], sz[matches], rmse[matches] = p, sig[:, 2], r
    if cpu is not None:
        cpu.update(back_projection=t1 - t0, intersection=time.thread_time() - t1)
    return xyz, sz, rmse


def block_medians(d, kr, kc=None):
    """(rows, cols) of one match per kr x kc block of the disparity map ``d`` (NaN: no
    match): the one whose disparity is the block's median (the lower of the two middle
    ones for an even count). Height is monotonic in the disparity at a place, so this
    match's intersected height is the block's median height (1 x 1: every match)."""
    kc = kr if kc is None else kc
    if kr <= 1 and kc <= 1:
        return np.nonzero(np.isfinite(d))
    R, C = d.shape
    pr, pc = -R % kr, -C % kc
    a = np.pad(d, ((0, pr), (0, pc)), constant_values=np.nan)
    nr, nc = (R + pr) // kr, (C + pc) // kc
    b = a.reshape(nr, kr, nc, kc).transpose(0, 2, 1, 3).reshape(nr, nc, kr * kc)
    n = np.isfinite(b).sum(axis=2)
    order = np.argsort(np.where(np.isfinite(b), b, np.inf), axis=2)
    bi, bj = np.nonzero(n > 0)
    pick = order[bi, bj, (n[bi, bj] - 1) // 2]
    return bi * kr + pick // kc, bj * kc + pick % kc


# --------------------------------------------------------------------------- gridding
class _Gridder:
    """Points binned into blocks of the DTM grid; a block is reduced (median height and
    median sigma per cell) and written when no later tile can reach it."""

    def __init__(self, grid: OrthoGrid, path, crs_wkt):
        self.grid = grid
        self.nbc, self.nbr = -(-grid.cols // BLOCK), -(-grid.rows // BLOCK)
        self.parts = {}
        self.last = np.full((self.nbr, self.nbc), -1, np.int64)
        self.done = np.zeros((self.nbr, self.nbc), bool)
        self.ds = gdal.GetDriverByName("GTiff").Create(path, grid.cols, grid.rows, 2, gdal.GDT_Float32,
                                                       ["TILED=YES", "BIGTIFF=IF_SAFER"])
        self.ds.SetGeoTransform(grid.geotransform)
        self.ds.SetProjection(crs_wkt)
        for b in (1, 2):
            self.ds.GetRasterBand(b).SetNoDataValue(NODATA)
        self.cells = 0

    def blocks_of(self, x, y):
        """(block row, block col) ranges covering the mission-CRS points x, y (arrays)."""
        g = self.grid
        c = (np.asarray(x) - g.x0) / g.pixel_size
        r = (g.y0 - np.asarray(y)) / g.pixel_size
        bc = np.clip(np.floor(np.array([c.min(), c.max()]) / BLOCK).astype(int), 0, self.nbc - 1)
        br = np.clip(np.floor(np.array([r.min(), r.max()]) / BLOCK).astype(int), 0, self.nbr - 1)
        return br, bc

    def reserve(self, tile_index, x, y):
        br, bc = self.blocks_of(x, y)
        self.last[br[0]:br[1] + 1, bc[0]:bc[1] + 1] = tile_index

    def add(self, xyz, sz):
        g = self.grid
        c = np.floor((xyz[:, 0] - g.x0) / g.pixel_size).astype(np.int64)
        r = np.floor((g.y0 - xyz[:, 1]) / g.pixel_size).astype(np.int64)
        inside = (c >= 0) & (c < g.cols) & (r >= 0) & (r < g.rows)
        if not inside.any():
            return
        c, r, z, s = c[inside], r[inside], xyz[inside, 2], sz[inside]
        block = (r // BLOCK) * self.nbc + (c // BLOCK)
        order = np.argsort(block, kind="stable")
        block, c, r, z, s = block[order], c[order], r[order], z[order], s[order]
        starts = np.flatnonzero(np.r_[True, np.diff(block) != 0])
        for a, b in zip(starts, np.r_[starts[1:], block.size]):
            self.parts.setdefault(int(block[a]), []).append((r[a:b], c[a:b], z[a:b], s[a:b]))

    def flush(self, tile_index=None):
        """Reduce and write every block no tile after ``tile_index`` reaches (all: None)."""
        ready = ~self.done & ((self.last <= tile_index) if tile_index is not None else True)
        for br, bc in zip(*np.nonzero(ready)):
            self._write_block(int(br), int(bc))
            self.done[br, bc] = True

    def _write_block(self, br, bc):
        g = self.grid
        r0, c0 = br * BLOCK, bc * BLOCK
        rows, cols = min(BLOCK, g.rows - r0), min(BLOCK, g.cols - c0)
        H = np.full(rows * cols, NODATA, np.float32)
        S = np.full(rows * cols, NODATA, np.float32)
        parts = self.parts.pop(br * self.nbc + bc, [])
        if parts:
            r, c, z, s = (np.concatenate(v) for v in zip(*parts))
            cell = (r - r0) * cols + (c - c0)
            H[:], S[:] = cell_medians(cell, z, s, rows * cols)
            self.cells += int((H != NODATA).sum())
        self.ds.GetRasterBand(1).WriteArray(H.reshape(rows, cols), c0, r0)
        self.ds.GetRasterBand(2).WriteArray(S.reshape(rows, cols), c0, r0)

    def close(self):
        self.ds.FlushCache()
        self.ds = None


def cell_medians(cell, z, s, n_cells):
    """(median z, median s) per cell index 0 .. n_cells-1 (NODATA where a cell has none);
    the median of an even count is the mean of the two middle values."""
    H = np.full(n_cells, NODATA, np.float32)
    S = np.full(n_cells, NODATA, np.float32)
    if not cell.size:
        return H, S
    for values, out in ((z, H), (s, S)):
        order = np.lexsort((values, cell))
        cs, vs = cell[order], values[order]
        starts = np.flatnonzero(np.r_[True, np.diff(cs) != 0])
        counts = np.diff(np.r_[starts, cs.size])
        lo = starts + (counts - 1) // 2
        hi = starts + counts // 2
        out[cs[starts]] = 0.5 * (vs[lo] + vs[hi])
    return H, S


# --------------------------------------------------------------------------- product
def dtm_model(model, images, crs, output, h_range, pixel_size=None, fill_holes=False, points=None,
              metadata=None, settings=None, progress=None, job=None, scheduler=None, ref_points=None):
    """Write the DTM of the strip ``model`` (its channel images {channel: path}) to
    ``output``; ``h_range`` (lo, hi) m the search range of the heights. Returns a
    summary dict (grid, matches, points, coverage of the triple overlap, seconds).
    ``job`` (:class:`DtmJob`, the files the strip's orientation comes from) and
    ``scheduler``: the tiles as tasks on that executor (:func:`dtm_tile`); without a
    scheduler they run here, in order. ``ref_points`` (N,3) mission CRS: each tile's
    height range from those near it (:func:`tile_height_range`; None: ``h_range``). Runs with one BLAS thread
    (:mod:`..blas_threads`: batched small solves)."""
    with blas_threads(1):
        return _dtm_model(model, images, crs, output, h_range, pixel_size, fill_holes, points, metadata,
                          settings, progress, job, scheduler, ref_points)


@dataclasses.dataclass(frozen=True)
class DtmJob:
    """What a tile task needs to rebuild the strip's geometry (plain values: it is
    pickled to the workers): the mission's files and the run's resolved rectified grid."""

    mission: str
    strip: str
    calibration: str | None
    trajectories: str | None
    ins_grade: str
    plane_h: float = 0.0
    rect_px: float = 0.0
    section: tuple | None = None
    rectified: tuple = ()        # the forward, nadir, backward rectified images of the run


class _TileContext:
    """The geometry the tiles of a run share: the rectified grid, the channels' plane
    -> strip solvers, the rectified images (opened per tile: GDAL handles are not shared
    between threads)."""

    def __init__(self, model, crs, grid, paths):
        self.model, self.crs, self.grid, self.paths = model, crs, grid, dict(paths)
        lattice = PlaneLattice(grid, crs)
        table = PoseTable(model)          # the strip's poses: one table for the three channels
        self.geoms = {ch: ChannelGeometry(model, ch, grid, crs, lattice, table=table) for ch in CHANNELS}
        self.tables = {ch: self.geoms[ch].table for ch in CHANNELS}
        self.models = {model.name: self.tables["nadir"]}


_CONTEXTS = {}
_CONTEXT_LOCK = threading.Lock()


def _job_context(job: DtmJob):
    """The :class:`_TileContext` of ``job``, built once per process from its files."""
    with _CONTEXT_LOCK:
        if job not in _CONTEXTS:
            from ..ins.orientation import strip_models
            from ..io.mission_io import load_mission
            m = load_mission(job.mission)
            model = strip_models(m, job.calibration, job.trajectories, ins_grade=job.ins_grade,
                                 names=[job.strip])[job.strip]
            crs = m.mission_crs()
            grid = rectified_grid(model, job.plane_h, job.rect_px, crs)
            if job.section is not None:
                grid, _ = _section(grid, None, job.section)
            _CONTEXTS.clear()
            _CONTEXTS[job] = _TileContext(model, crs, grid, zip(CHANNELS, job.rectified))
        return _CONTEXTS[job]


def tile_points(ctx: _TileContext, tile, bounds, st: DtmSettings, stride=1, check=None):
    """The 3-D points of one tile ``(c0, c1, r0, r1)`` of the rectified grid (its
    disparity ``bounds``, :func:`disparity_bounds`): the window with its collars
    matched (:func:`match_tile`), every validated match (or the block medians of
    ``stride``) intersected (:func:`intersect_matches`, pieces on threads), mismatches
    (ray RMS > ``max_rmse_px``) dropped. Returns (xyz (P,3) mission CRS, sigma_z (P,),
    counts (the keys of ``TILE_COUNTS``))."""
    check = check or (lambda: None)
    c0, c1, r0, r1 = tile
    grid = ctx.grid
    counts = dict(TILE_COUNTS)
    none = (np.zeros((0, 3)), np.zeros(0), counts)
    if bounds[("forward", "backward")] is None:
        return none
    # OpenCV leaves the first minDisparity + numDisparities columns of the left image
    # (and of the mirrored pass) unmatched: the collar covers them and the parallax
    windows = [disparity_window(v[0] - st.disparity_margin_px, v[1] + st.disparity_margin_px)
               for v in bounds.values() if v is not None]
    cc = max(st.collar_cols_min, max(n + abs(lo) for lo, n in windows) + st.sgbm.block_size + 8)
    wc0, wc1 = max(0, c0 - cc), min(grid.cols, c1 + cc)
    wr0, wr1 = max(0, r0 - st.collar_rows), min(grid.rows, r1 + st.collar_rows)
    images_w = [_Rectified(ctx.paths[ch]).window(wc0, wr0, wc1 - wc0, wr1 - wr0) for ch in CHANNELS]
    if not all(v.any() for _, v in images_w):
        return none
    t_m, c_m = time.perf_counter(), time.process_time()
    d = match_tile(images_w, bounds, st)
    counts["seconds_matching"] = time.perf_counter() - t_m
    counts["cpu_seconds_matching"] = time.process_time() - c_m
    check()
    core = (slice(r0 - wr0, r1 - wr0), slice(c0 - wc0, c1 - wc0))
    dfb, dfn = d["fb"][core], d["fn_valid"][core]
    if st.require_validation:
        dfb = np.where(np.isfinite(dfn), dfb, np.float32(np.nan))
    counts["matches"] = int(np.isfinite(dfb).sum())
    # blocks half as long along track: about 2 points per cell
    rr, cc_ = block_medians(dfb, stride, max(1, stride // 2))
    if not rr.size:
        return none
    fcols = (cc_ + c0).astype(float)
    rows = (rr + r0).astype(float)
    bcols = fcols - dfb[rr, cc_]
    ncols = fcols - dfn[rr, cc_]
    t_i = time.perf_counter()
    # the back-projection's start lines: the rectification's map of each channel over its matches

    def start(item):
        t = time.thread_time()
        return MapStart(ctx.geoms[item[0]], item[1], rows), time.thread_time() - t

    chan_cols = [(ch, cols) for ch, cols in (("forward", fcols), ("backward", bcols), ("nadir", ncols))
                 if np.isfinite(cols).any()]
    made = thread_map(start, chan_cols)
    guesses = {ch: g for (ch, _), (g, _) in zip(chan_cols, made)}
    c_g = sum(c for _, c in made)

    def fold(item):
        t = time.thread_time()
        return fold_rays(ctx.geoms[item[0]], item[1], rows), time.thread_time() - t

    # the rays in folds for the whole tile at once (per piece the fold search's offsets
    # at every line of the window would be computed again for a few of its points)
    made = thread_map(fold, chan_cols)
    folds = {ch: f for (ch, _), (f, _) in zip(chan_cols, made)}
    c_g += sum(c for _, c in made)
    # pieces of at most st.chunk matches on the threads
    pieces = slices(fcols.size, max(workers(), -(-fcols.size // st.chunk)), minimum=1000)
    cpu = [{} for _ in pieces]
    parts = thread_map(lambda i: intersect_matches(
        ctx.models, ctx.model.name, ctx.geoms, fcols[pieces[i]], rows[pieces[i]], bcols[pieces[i]], ncols[pieces[i]],
        st, ctx.crs, cpu[i], guesses, {ch: {key: v[pieces[i]] for key, v in f.items()} for ch, f in folds.items()}),
        range(len(pieces)))
    xyz, sz, rmse = (np.concatenate(v) for v in zip(*parts))
    counts["seconds_intersection"] = time.perf_counter() - t_i
    for k in ("back_projection", "intersection"):
        counts["cpu_seconds_" + k] = sum(c.get(k, 0.0) for c in cpu)
    counts["cpu_seconds_back_projection"] += c_g
    good = np.isfinite(sz) & (rmse <= st.max_rmse_px)
    counts.update(intersected=int(rr.size), validated=int(np.isfinite(ncols).sum()),
                  rejected_rmse=int((np.isfinite(sz) & ~good).sum()), points=int(good.sum()))
    return xyz[good], sz[good], counts


def dtm_tile(job: DtmJob, settings: DtmSettings, index, tile, bounds, stride, folder):
    """Task: the points of tile ``index`` (:func:`tile_points`) written atomically to
    ``folder``/points_<index>.npy (x, y, z, sigma_z per row). Returns (path, counts)."""
    ctx = _job_context(job)
    xyz, sz, counts = tile_points(ctx, tile, bounds, settings, stride)
    path = os.path.join(folder, f"points_{int(index):05d}.npy")
    tmp = f"{path}.tmp-{os.getpid()}-{threading.get_ident()}.npy"
    try:
        np.save(tmp, np.column_stack([xyz, sz]))
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            os.remove(tmp)
    return path, counts


def _dtm_model(model, images, crs, output, h_range, pixel_size, fill_holes, points, metadata, settings,
               progress, job, scheduler, ref_points=None):
    progress = Progress.wrap(progress)
    st = settings or DtmSettings()
    t_start = time.perf_counter()
    h_lo, h_hi = map(float, h_range)
    plane_h = 0.5 * (h_lo + h_hi)
    rect_px = nadir_gsd(model, crs, plane_h)
    pixel_size = float(pixel_size) if pixel_size else 2.0 * rect_px
    p_rect, p_match, p_write = progress.split(3, 12, 1)
    grid = rectified_grid(model, plane_h, rect_px, crs)
    overlap = triple_overlap(model, crs, (h_lo, h_hi))
    if st.section is not None:
        grid, overlap = _section(grid, overlap, st.section)
    if overlap is None or overlap.IsEmpty() or overlap.GetArea() <= 0:
        raise InputError(f"strip {model.name}: the forward, nadir and backward channels share no ground "
                         f"between heights {h_lo:.0f} and {h_hi:.0f} m (no triple overlap to match)")
    dgrid = dtm_grid(overlap, pixel_size)
    # the matches intersected: every one, or the median one of each k x k/2 block
    stride = st.intersect_stride or max(1, int(round(pixel_size / rect_px)))
    distributed = scheduler_address(scheduler) is not None
    if distributed and job is None:
        raise InputError("a SCHEDULER needs the strip's orientation as files (the tasks rebuild it on the workers)")
    folder = contextlib.ExitStack()
    if distributed:
        # the workers read the rectified images and write their points: a folder beside the output
        tmp = folder.enter_context(_run_folder(output))
    else:
        tmp = tempfile.mkdtemp(prefix="threeline_dtm_")
        folder.callback(shutil.rmtree, tmp, ignore_errors=True)
    summary = dict(TILE_COUNTS)
    pts_out = []
    try:
        paths = {ch: os.path.join(tmp, f"{ch}.tif") for ch in CHANNELS}
        c_geom = time.process_time()
        ctx = _TileContext(model, crs, grid, paths)     # its geometries serve the rectification too
        c_rect = time.process_time()
        for ch, p in zip(CHANNELS, p_rect.split(1, 1, 1)):
            p.text(f"DTM: rectifying {ch}")
            rectify_model(model, ch, images[ch], grid, crs, paths[ch], progress=p, geometry=ctx.geoms[ch],
                          bands=(1,))
        c_tiles = time.process_time()
        surface = EllipsoidalHeightSurface(plane_h, model.frame)
        gridder = _Gridder(dgrid, os.path.join(tmp, "raw.tif"), crs.wkt())
        T = int(st.tile)
        tiles = [(c, min(grid.cols, c + T), r, min(grid.rows, r + T))
                 for c in range(0, grid.cols, T) for r in range(0, grid.rows, T)]
        ranges = [tile_height_range(grid, t, ref_points, (h_lo, h_hi), st) if ref_points is not None
                  else (h_lo, h_hi, "the given range") for t in tiles]
        bounds = [disparity_bounds(ctx.tables, grid, crs, surface, *t, lo, hi) for t, (lo, hi, _) in zip(tiles, ranges)]
        for (c0, c1, r0, r1), (lo, hi, src), b in zip(tiles, ranges, bounds):
            fb = b[("forward", "backward")]
            progress.info(f"DTM tile {c0}..{c1} x {r0}..{r1}: heights {lo:.0f}..{hi:.0f} m from {src}"
                          + (f", forward-backward disparities {fb[0]:.0f}..{fb[1]:.0f} px" if fb else ""))
        # the blocks each tile can reach: its corners widened by the largest parallax
        for i, ((c0, c1, r0, r1), b) in enumerate(zip(tiles, bounds)):
            dmax = max([max(abs(v[0]), abs(v[1])) for v in b.values() if v is not None] or [0.0])
            pad = dmax + st.disparity_margin_px + 2
            x, y = grid.xy(np.array([c0 - pad, c1 + pad, c0 - pad, c1 + pad]), np.array([r0, r0, r1, r1]))
            gridder.reserve(i, x, y)
        gridder.flush(-1)           # blocks no tile reaches

        def take(i, xyz, sz, counts):
            for k, v in counts.items():
                summary[k] += v
            gridder.add(xyz, sz)
            if points:
                pts_out.append(np.column_stack([xyz, sz]))
            gridder.flush(i)

        if distributed:
            job = dataclasses.replace(job, plane_h=plane_h, rect_px=rect_px, section=st.section,
                                      rectified=tuple(paths[ch] for ch in CHANNELS))
            labels = [f"{model.name} tile {c0}..{c1} x {r0}..{r1}" for c0, c1, r0, r1 in tiles]
            with open_executor(scheduler) as ex:
                progress.info(f"DTM: {len(tiles)} tiles on {ex.name}")
                results = ex.map(dtm_tile, [(job, st, i, t, b, stride, tmp) for i, (t, b)
                                            in enumerate(zip(tiles, bounds))], labels, p_match, what="DTM matching")
            # every tile exists: the points gridded in tile order (the local run's order)
            for i, (path, counts) in enumerate(results):
                progress.check()
                a = np.load(path)
                take(i, a[:, :3], a[:, 3], counts)
        else:
            for i, (t, p) in enumerate(p_match.steps(tiles, "DTM: matching tile")):
                p.check()
                take(i, *tile_points(ctx, t, bounds[i], st, stride, p.check))
                p.check()
        c_write = time.process_time()
        gridder.flush(None)
        gridder.close()
        p_write.text("DTM: writing")
        md = {"THREELINE_PRODUCT": "dtm", "THREELINE_PIXEL_SIZE": f"{dgrid.pixel_size:.6f}",
              "THREELINE_GRIDDING": "median", "THREELINE_TRIPLE_OVERLAP": overlap.ExportToWkt(),
              "THREELINE_FILL_HOLES": "true" if fill_holes else "false"}
        md.update(metadata or {})
        filled, covered, inside, spikes = _publish(os.path.join(tmp, "raw.tif"), dgrid, crs.wkt(), output, overlap,
                                           fill_holes, md, st, p_write)
        if points:
            _write_points(points, pts_out, crs)
        summary.update(cpu_seconds_rectification=c_tiles - c_rect, cpu_seconds_geometry=c_rect - c_geom,
                       cpu_seconds_writing=time.process_time() - c_write)
    finally:
        folder.close()
    seconds = time.perf_counter() - t_start
    summary.update(cols=dgrid.cols, rows=dgrid.rows, pixel_size_m=dgrid.pixel_size, rectified_pixel_m=rect_px,
                   plane_h_m=plane_h, height_range_m=[h_lo, h_hi],
                   tile_height_ranges_m=[[lo, hi] for lo, hi, _ in ranges],
                   tile_disparities_fb=[b[("forward", "backward")] for b in bounds], cells=covered, filled_cells=filled,
                   spike_cells=spikes,
                   overlap_cells=inside, coverage=covered / max(inside, 1), seconds=seconds,
                   mpixel_per_s=grid.cols * grid.rows / seconds / 1e6, tiles=len(tiles))
    return summary


def _publish(raw, grid, wkt, output, overlap, fill_holes, md, st, progress):
    """Copy the gridded raw DTM through GeoTiffWriter, its spikes removed first
    (:func:`.dtm_spikes.remove_spikes`), FILL_HOLES applied inside the triple overlap;
    returns (filled cells, matched cells inside the overlap, overlap cells, spike cells
    removed)."""
    progress = Progress.wrap(progress)
    ds = gdal.Open(raw, gdal.GA_Update)
    b1, b2 = ds.GetRasterBand(1), ds.GetRasterBand(2)
    spikes = remove_spikes(ds, NODATA, grid.pixel_size, st.spike_cells, BLOCK, progress) if st.spike_cells > 1 else 0
    if fill_holes:
        gdal.FillNodata(b1, None, maxSearchDist=st.fill_max_px, smoothingIterations=0)
        ds.FlushCache()
    filled = covered = inside = 0
    with GeoTiffWriter(output, grid.cols, grid.rows, grid.geotransform, wkt, np.float32, bands=2,
                       nodata=NODATA, metadata=md, band_descriptions=["height", "sigma"]) as w:
        for r0 in range(0, grid.rows, BLOCK):
            for c0 in range(0, grid.cols, BLOCK):
                progress.check()
                cols, rows = min(BLOCK, grid.cols - c0), min(BLOCK, grid.rows - r0)
                H = b1.ReadAsArray(c0, r0, cols, rows)
                S = b2.ReadAsArray(c0, r0, cols, rows)
                mask = polygon_mask(overlap, grid, c0, r0, cols, rows)
                matched = S != NODATA
                if fill_holes:
                    new = ~matched & (H != NODATA) & mask
                    H = np.where(matched | new, H, np.float32(NODATA))
                    S = np.where(new, np.float32(FILLED), S)
                    filled += int(new.sum())
                covered += int((matched & mask).sum())
                inside += int(mask.sum())
                w.write(np.stack([H, S]), c0, r0)
    ds = None
    return filled, covered, inside, spikes


def _write_points(path, parts, crs):
    from osgeo import osr
    from ..io.gpkg import write_layer
    a = np.concatenate(parts) if parts else np.zeros((0, 4))
    srs = osr.SpatialReference()
    srs.ImportFromWkt(crs.wkt())
    srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    write_layer(os.fspath(path), "points", srs, ogr.wkbPoint25D, a[:, None, :3],
                [("z", "real", a[:, 2]), ("sigma_z", "real", a[:, 3])])


def dtm(mission, output, strip=None, calibration=None, pixel_size=None, fill_holes=False, points=None,
        trajectories=None, ins_grade="navigation", h_range=None, settings=None, progress=None, scheduler=None):
    """threeline:dtm: the DTM of ``strip`` (default the first) of a mission (path or
    loaded Mission) with the orientation of ``calibration`` (None: direct
    georeferencing), cells of ``pixel_size`` m (default 2x the nadir GSD), written to
    ``output``; ``points``: optional GeoPackage of the matched 3-D points (z, sigma_z).
    ``h_range``: (lo, hi) m search range of the heights of every tile (default: per
    tile from the ground points near it, :func:`tile_height_range`, within the strip's
    range of the ground points).
    ``scheduler``: the tiles as tasks on a Dask scheduler (:mod:`..executor`; empty: here)."""
    from ..ins.orientation import strip_models
    from ..io.output_guard import check_output
    progress = Progress.wrap(progress)
    st = settings or DtmSettings()
    m, strip, sdef = product_inputs(mission, output, strip, "nadir", pixel_size, "indirect", METHODS, "bilinear")
    # the three views by the camera's channels (:meth:`..geometry.camera.Camera.roles`);
    # inside, the channels go by their views (Camera.channel resolves them)
    views = sdef.camera.roles()
    for ch in CHANNELS:
        if ch not in views or views[ch] not in sdef.images:
            raise InputError(f"{sdef.path}: strip {strip} has no image of a {ch} channel "
                             f"(the DTM matches forward, nadir and backward; camera channels: "
                             f"{', '.join(sdef.camera.channels)})")
    if points:
        if not os.fspath(points).lower().endswith(".gpkg"):
            raise OutputError(f"POINTS {points}: a GeoPackage (.gpkg) is written")
        check_output(points, m, name="POINTS", folder=False)
        if os.path.abspath(os.fspath(points)) == os.path.abspath(os.fspath(output)):
            raise OutputError(f"POINTS {points}: the same file as OUTPUT")
    ref = None
    if h_range is None:
        h_range = height_range(m, st.height_margin_m, st.height_margin_rel)
        ref = reference_points(m, calibration)
    elif not (np.all(np.isfinite(h_range)) and h_range[1] > h_range[0]):
        raise InputError(f"height range {h_range}: two heights, the lower first")
    orient, rest = progress.split(1, 20)
    orient.set(0.0, "orientation of the strip")
    model = strip_models(m, calibration, trajectories, ins_grade=ins_grade, names=[strip], progress=orient)[strip]
    orient.set(1.0)
    md = {"THREELINE_STRIP": strip, "THREELINE_CALIBRATION": calibration_label(calibration)}
    job = None
    if scheduler_address(scheduler) is not None:
        job = DtmJob(os.path.abspath(os.fspath(m.path)), strip, _plain(calibration), _plain(trajectories), ins_grade)
    summary = dtm_model(model, {ch: sdef.images[views[ch]] for ch in CHANNELS}, m.mission_crs(), output, h_range,
                        pixel_size, fill_holes, points, md, st, rest, job=job, scheduler=scheduler,
                        ref_points=ref)
    summary.update(strip=strip, output=os.fspath(output))
    progress.info(f"DTM {summary['cols']} x {summary['rows']} cells of {summary['pixel_size_m']:.3f} m: "
                  f"{summary['points']} points from {summary['matches']} matches "
                  f"({summary['validated']} confirmed by the nadir image), {summary['spike_cells']} spike cells "
                  f"removed, coverage of the triple overlap {100 * summary['coverage']:.1f} %, "
                  f"{summary['seconds']:.1f} s")
    return summary


__all__ = ["DtmJob", "DtmSettings", "dtm", "dtm_model", "dtm_tile", "tile_points", "NODATA", "FILLED"]
