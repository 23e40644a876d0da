"""Ortho image of one channel of a strip on a DTM (reference paper, section 4; docs/formats.md, section 5).

The grid is north-up in the mission CRS (square pixels of ``pixel_size`` m, origin
snapped to whole pixels), covering the channel's footprint on the DTM. The DTM (any
GDAL raster of ellipsoidal heights, any CRS) is resampled bilinearly onto that grid as
``gdal.Warp`` does it (:class:`DtmOnGrid`: tile by tile from the DTM's array when it is
in the mission CRS, else one warp into a temporary file): each cell's ground point is
(x, y, h_DTM(x, y)) at the cell centre.

``indirect`` (default): the cells' ground points are brought back into the strip by
scan-line search (:func:`..geometry.projection.ground_to_image`, paper section 4.2) at a
coarse lattice of nodes in x, y (``OrthoGeometry.steps``: from rectify's along-track step,
4 .. 16 px, and its across-track step, 16 .. 128 px, projected on the grid's axes by
the track's azimuth; the detector arrays of a table with butt joints mapped apart) and
at height layers (spacing <= ``layer_m``, at
least three) spanning the tile's heights, every layer at every node; (line, sample) are
interpolated to every cell by not-a-knot bicubic splines in x, y (evaluated separably as
float32 matrix products) and in height by the polynomial through all layers (Horner),
checked at every lattice cell's centre and edge midpoints (cells off by
more than ``tolerance_px`` at any of the five interpolated again on a 4x finer lattice,
solved per pixel where that fails too), then the image is
resampled by ``cv2.remap`` from crops of the source lines (so strips longer than
OpenCV's 32767 rows work). The interpolation error in height is ~ 0.4 s dh^3 / D^3 for
an image offset s from the principal point at distance D from the terrain (linear
interpolation: s dh^2 / (4 D^2), 0.013 px at dpa's swath edge for dh = 10 m). Ground
points of cells come from :class:`OrthoLattice` (OSR on a coarse lattice, bilinear in x,
y, linear in h), not from a transformation per cell.

``direct`` (the paper's): every strip pixel the tile can see is projected with its scan
line's pose onto the DTM (:func:`..geometry.projection.image_to_ground` with
:class:`..geometry.terrain.TerrainSurface`) and the irregular points are gridded by
inverse-distance weighting (power 2, ``idw_neighbours`` within ``idw_radius_px``).

Visibility: a cell whose ray from the perspective centre of its scan line meets the DTM
before the cell's ground point (:func:`..geometry.projection.is_hidden`) is hidden:
alpha 0 (both methods), not smeared with the occluding slope's pixels. The rays are
traced at every ``visibility_step``-th cell and cell by cell only around hidden ones,
and not at all where the terrain provably cannot hide the cell (:class:`SlopeBound`:
the DTM is flatter than the ray within its reach).

Speed: the first height layer's nodes start from a plane through 16 of them (solved
from the footprint predictor), the other layers, the checks and the per-pixel cells from
the solution next to them (the layer below, the interpolated map), all by a Newton step
and secant steps (:meth:`OrthoGeometry.solve_near`, three or four evaluations per point);
the tiles run on :func:`..parallel.ordered_imap` (written in order while the next ones are
computed) with one BLAS thread; the product is DEFLATE level 1.

:func:`ortho_window` is the per-window entry point (the tile loop of
:func:`ortho_model` calls it; other executors can run windows as tasks).

For the mosaic each ortho carries ``THREELINE_NADIR_TRACK``: the strip's nadir track
(the perspective centres' mission-CRS x, y, about 64 vertices) as a WKT LINESTRING, from
which :mod:`.mosaic` computes every cell's distance to nadir.
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import os
import shutil
import tempfile
import time

import cv2
import numpy as np
from osgeo import gdal
from scipy import ndimage
from scipy.spatial import cKDTree

from ..errors import InputError
from ..geodesy.crs import MissionCrs
from ..geometry.pose_table import PoseTable
from ..geometry.projection import along_track_offset, ground_to_image, image_to_ground, is_hidden
from ..geometry.terrain import Dem, TerrainSurface, approx_height_range, dem_datum_warning
from ..blas_threads import blas_threads
from ..io.raster_io import GeoTiffWriter
from ..parallel import ordered_imap
from ..progress import Progress
from .rectify import (SourceLines, bands_first, check_method, detector_joints, idw_values, joint_piece_ranges,
                      lost_lines, product_inputs, _CameraView, _piece_camera, _crop_range,
                      _fill_rows, _remap, _mm, _spline_matrix, calibration_label, nadir_gsd)

gdal.UseExceptions()

METHODS = ("indirect", "direct")
_CV_INTERP = {"bilinear": cv2.INTER_LINEAR, "bicubic": cv2.INTER_CUBIC}
# a point farther than this beyond the strip's first or last line (on the ground, at
# least END_MARGIN_LINES lines) is taken to have no line in the strip: a fold brings a
# line's footprint back by metres (pitch swings of a few tenths of a degree), not 100 m
END_REACH_M = 100.0
END_MARGIN_LINES = 64.0
# cells next to a node without a solution are mapped again only where the spoiled map
# (the filled node's neighbours) puts them within this many lines and detectors of the strip
BAD_REACH = 8.0


@dataclasses.dataclass
class OrthoSettings:
    node_step: int | None = None  # lattice spacing in x and y (px); None: from the motion and the track
    tolerance_px: float = 0.01   # max interpolation error accepted at a lattice cell's centre
    layer_m: float = 10.0        # spacing of the height layers (m; at least three layers), up to 4x
    #                              wider where the channel's images follow the height smoothly
    tile: int = 512              # output tile (px), a multiple of the writer's 512 block
    idw_radius_px: float = 1.5
    idw_neighbours: int = 8
    hidden_tolerance_m: float = 0.5     # along the ray, at least ...
    hidden_tolerance_px: float = 2.0    # ... this many ortho pixels
    track_vertices: int = 64
    visibility_step: int = 4     # visibility traced every this many px, per pixel only near hidden cells
    lattice_step: int = 32       # m-frame points exact (OSR) every this many px (at least) ...
    lattice_m: float = 100.0     # ... or this many metres, bilinear in between (error ~ s^2 / 8R: 0.2 mm)
    zlevel: int = 1              # DEFLATE level of the product (1: ~5x faster than GDAL's 6, about the same size)


@dataclasses.dataclass(frozen=True)
class OrthoGrid:
    """North-up grid: pixel (row, col) covers x0 + p*(col .. col+1), y0 - p*(row .. row+1)."""

    x0: float
    y0: float
    pixel_size: float
    cols: int
    rows: int

    @property
    def geotransform(self):
        return (self.x0, self.pixel_size, 0.0, self.y0, 0.0, -self.pixel_size)

    def xy(self, cols, rows):
        """Mission-CRS (x, y) of pixel-index coordinates (centre of pixel (r, c) at (c, r))."""
        return (self.x0 + (np.asarray(cols, float) + 0.5) * self.pixel_size,
                self.y0 - (np.asarray(rows, float) + 0.5) * self.pixel_size)


# --------------------------------------------------------------------------- grid, DTM
def ortho_grid(model, channel, crs, surface, pixel_size, n_edge=200) -> OrthoGrid:
    """The north-up grid covering the outline of ``channel`` (pixel edges of its first
    and last lines and detectors) on the terrain ``surface``."""
    if not pixel_size > 0:
        raise InputError(f"PIXEL_SIZE must be > 0 m, got {pixel_size}")
    n, det = model.n_lines, model.camera.channel(channel).detectors
    el, es = np.linspace(-0.5, n - 0.5, n_edge), np.linspace(-0.5, det - 0.5, n_edge)
    lines = np.concatenate([el, el, np.full(n_edge, -0.5), np.full(n_edge, n - 0.5)])
    samples = np.concatenate([np.full(n_edge, -0.5), np.full(n_edge, det - 0.5), es, es])
    X, ok = image_to_ground(model, channel, lines, samples, surface)
    if ok.sum() >= 0.5 * ok.size:
        xy = crs.m_to_crs(X[ok])[:, :2]
        lo, hi = xy.min(axis=0), xy.max(axis=0)
    else:
        # a DTM inside the footprint (threeline:dtm covers the triple overlap): the
        # outline on the DTM's median height, cut to the DTM's valid cells
        lo, hi = _footprint_within_dtm(model, channel, crs, surface, lines, samples)
        if lo is None:
            raise InputError(f"DTM: it does not cover the footprint of strip {model.name}, channel {channel} "
                             f"({int(ok.sum())} of {ok.size} outline rays meet it)")
    p = float(pixel_size)
    c0, c1 = np.floor(lo[0] / p), np.ceil(hi[0] / p)
    r0, r1 = np.floor(-hi[1] / p), np.ceil(-lo[1] / p)
    cols, rows = int(c1 - c0), int(r1 - r0)
    if cols * rows > 4e9:
        raise InputError(f"PIXEL_SIZE {p} m gives a {cols} x {rows} grid; choose a larger pixel")
    return OrthoGrid(float(c0 * p), float(-r0 * p), p, cols, rows)


def _footprint_within_dtm(model, channel, crs, surface, lines, samples, max_nodes=200_000):
    """Mission-CRS (x, y) bounds of the channel's outline on a horizontal surface at the
    DTM's median height, intersected with the bounds of the DTM's valid cells; (None,
    None) when they do not overlap."""
    from ..geometry.terrain import EllipsoidalHeightSurface
    dem = surface.dem
    valid = np.isfinite(dem.array)
    if not valid.any():
        return None, None
    h = float(np.median(dem.array[valid]))
    X, ok = image_to_ground(model, channel, lines, samples, EllipsoidalHeightSurface(h, model.frame))
    if not ok.any():
        return None, None
    xy = crs.m_to_crs(X[ok])[:, :2]
    rows, cols = np.nonzero(valid)
    step = max(1, len(rows) // max_nodes)
    xs, ys = dem.node_coordinates()
    nodes = np.column_stack([xs[cols[::step]], ys[rows[::step]], dem.array[rows[::step], cols[::step]]])
    dxy = crs.m_to_crs(MissionCrs(dem.crs_wkt, model.frame).crs_to_m(nodes))[:, :2]
    lo = np.maximum(xy.min(axis=0), dxy.min(axis=0))
    hi = np.minimum(xy.max(axis=0), dxy.max(axis=0))
    return (lo, hi) if np.all(hi > lo) else (None, None)


# horizontal margin (m) of the DTM window read around a strip's footprint
DTM_MARGIN_M = 500.0


def dtm_region(path, model, channel, crs):
    """The region :meth:`..geometry.terrain.Dem.open` reads of the DTM ``path`` for an
    ortho of ``channel`` of the strip ``model``: the channel's footprint on horizontal
    planes at the DTM's (approximate) lowest and highest heights, 50 m beyond each,
    plus ``DTM_MARGIN_M``."""
    from .rectified_grid import footprint_xy
    lo, hi = approx_height_range(path)
    # a DTM of a whole country reaches above the aircraft: planes below its lowest centre
    X0, _ = model.pose(np.linspace(0, model.n_lines - 1, 64))
    top = float(np.min(crs.m_to_crs(X0)[:, 2])) - 100.0
    if not (np.isfinite(lo) and np.isfinite(hi)):
        lo, hi = -500.0, top            # no height in GDAL's sample: below sea level .. the aircraft
    hi = min(hi + 50.0, top)
    lo = min(lo - 50.0, hi - 1.0)
    xy = np.concatenate([footprint_xy(model, crs, h, [channel], n_edge=50) for h in (lo, hi)])
    return crs.crs_text, xy, DTM_MARGIN_M


def open_dtm(path, model=None, channel=None, crs=None, region=None):
    """The DTM of ``path`` as a :class:`..geometry.terrain.Dem`: with ``model``,
    ``channel`` and ``crs`` only the window under the channel's footprint
    (:func:`dtm_region`), with ``region`` that one, else whole."""
    try:
        if region is None and model is not None:
            region = dtm_region(path, model, channel, crs)
        return Dem.open(path, region=region)
    except (ValueError, RuntimeError) as exc:
        raise InputError(f"DTM {path}: {exc}") from None


def terrain_surface(dem, model, channel, crs, margin_m=200.0, grid=None):
    """The DTM as a TerrainSurface of the m frame, cut to the channel's footprint between
    the DTM's lowest and highest heights (plus ``margin_m``) and, with ``grid`` (an
    :class:`OrthoGrid`, a section of the footprint), to the grid plus ``margin_m`` and
    the DTM's relief (the reach of a ray up to 45 deg off nadir that can still meet
    the terrain: the visibility check follows rays that far)."""
    from .rectified_grid import footprint_xy
    lo, hi = float(np.nanmin(dem.array)), float(np.nanmax(dem.array))
    xy = np.concatenate([footprint_xy(model, crs, h, [channel], n_edge=50) for h in (lo, hi)])
    E = crs.crs_to_m(np.column_stack([xy, np.full(len(xy), 0.5 * (lo + hi))]))
    bounds = (E[:, 0].min() - margin_m, E[:, 1].min() - margin_m, E[:, 0].max() + margin_m, E[:, 1].max() + margin_m)
    # kept inside the DTM's own nodes (as TerrainSurface's default bounds)
    dcrs = MissionCrs(dem.crs_wkt, model.frame)
    xs, ys = dem.node_coordinates()
    X, Y = np.meshgrid(xs[[0, -1]], ys[[0, -1]])
    C = dcrs.crs_to_m(np.column_stack([X.ravel(), Y.ravel(), np.zeros(4)]))
    (e0, e1), (n0, n1) = np.sort(C[:, 0])[[1, 2]], np.sort(C[:, 1])[[1, 2]]
    bounds = (max(bounds[0], e0), max(bounds[1], n0), min(bounds[2], e1), min(bounds[3], n1))
    if bounds[2] <= bounds[0] or bounds[3] <= bounds[1]:
        raise InputError(f"DTM {dem.path}: it does not cover the footprint of strip {model.name}, channel {channel}")
    if grid is not None:
        t = np.linspace(0.0, 1.0, 9)
        gx = grid.x0 + grid.pixel_size * grid.cols * np.concatenate([t, t, np.zeros(9), np.ones(9)])
        gy = grid.y0 - grid.pixel_size * grid.rows * np.concatenate([np.zeros(9), np.ones(9), t, t])
        G = crs.crs_to_m(np.column_stack([gx, gy, np.full(gx.size, 0.5 * (lo + hi))]))
        m = margin_m + (hi - lo)
        # on the nodes of the whole footprint's surface: the same heights, so the same mask
        step = abs(dem.geotransform[1]) * (111320.0 * np.cos(model.frame.lat0) if dcrs.is_geographic else 1.0)
        e0 = bounds[0] + max(0.0, np.floor((G[:, 0].min() - m - bounds[0]) / step)) * step
        n0 = bounds[1] + max(0.0, np.floor((G[:, 1].min() - m - bounds[1]) / step)) * step
        bounds = (e0, n0, min(bounds[2], G[:, 0].max() + m), min(bounds[3], G[:, 1].max() + m))
        if bounds[2] <= bounds[0] or bounds[3] <= bounds[1]:
            raise InputError(f"DTM {dem.path}: it does not cover the ortho grid of strip {model.name}")
    return TerrainSurface(dem, model.frame, bounds_m=bounds)


def warp_dtm(path, grid: OrthoGrid, crs_wkt, folder):
    """The DTM reprojected (bilinear) onto ``grid`` as a float32 GeoTIFF in ``folder``
    (nodata NaN); returns its path."""
    out = os.path.join(folder, "dtm_on_ortho_grid.tif")
    x1, y1 = grid.x0 + grid.cols * grid.pixel_size, grid.y0 - grid.rows * grid.pixel_size
    try:
        gdal.Warp(out, os.fspath(path), format="GTiff", dstSRS=crs_wkt, outputBounds=(grid.x0, y1, x1, grid.y0),
                  width=grid.cols, height=grid.rows, resampleAlg="bilinear", outputType=gdal.GDT_Float32,
                  dstNodata=float("nan"), creationOptions=["TILED=YES", "BIGTIFF=IF_SAFER"], multithread=True)
    except RuntimeError as exc:
        raise InputError(f"DTM {path}: GDAL cannot reproject it onto the ortho grid: {str(exc).strip()}") from None
    return out


class DtmOnGrid:
    """The DTM's heights at the cells of ``grid`` (m, ellipsoidal, NaN = none), window by
    window: what ``gdal.Warp`` with bilinear resampling gives (:func:`warp_dtm`), computed
    per window from the DTM's own array when the DTM is in the mission CRS, north-up and
    at least as coarse as the grid (then the warp is plain bilinear between the four DTM
    nodes around the cell centre, with GDAL's renormalisation: nodes outside the DTM or
    without a height are left out and the weights of the others rescaled to a sum of 1;
    a cell centre outside the DTM's extent has no height), else from one warp of the
    whole grid into a temporary GeoTIFF in ``folder``. Heights are rounded to float32 as
    the warp's output. The per-window path is thread-safe (windows in the workers) and
    costs ~1 ms per 512 x 512 window against ~18 ms of the warp on the dpa bench."""

    def __init__(self, path, grid: OrthoGrid, crs, folder):
        self.path, self.grid = os.fspath(path), grid
        self.dem, self._band, self._ds = None, None, None
        self.warped = None          # the warped GeoTIFF in ``folder`` when not per window
        # only the DTM under the grid (a grid cell's bilinear nodes lie within a DTM pixel of it)
        x1, y1 = grid.x0 + grid.cols * grid.pixel_size, grid.y0 - grid.rows * grid.pixel_size
        dem = open_dtm(path, region=(crs.crs_text, [(grid.x0, grid.y0), (x1, y1)], 0.0))
        gt = dem.geotransform
        same = osr_same(dem.crs_wkt, crs.wkt())
        if same and gt[1] > 0 and gt[5] < 0 and grid.pixel_size <= min(gt[1], -gt[5]) * 1.0001:
            self.dem = dem
            self._valid = np.isfinite(dem.array)
            self._values = np.where(self._valid, dem.array, 0.0)
        else:
            self.warped = warp_dtm(path, grid, crs.wkt(), folder)
            self._ds = gdal.Open(self.warped)
            self._band = self._ds.GetRasterBand(1)

    @property
    def per_window(self):
        """True when :meth:`heights` may run in worker threads (no shared GDAL dataset)."""
        return self.dem is not None

    def heights(self, c0, c1, r0, r1):
        """(r1-r0, c1-c0) float64 heights of the window's cells."""
        if self.dem is None:
            return self._band.ReadAsArray(c0, r0, c1 - c0, r1 - r0).astype(np.float64)
        gt, g = self.dem.geotransform, self.grid
        x, y = g.xy(np.arange(c0, c1), np.arange(r0, r1))
        j, wj, cin = _bilinear_taps((x - gt[0]) / gt[1], self.dem.array.shape[1])
        i, wi, rin = _bilinear_taps((y - gt[3]) / gt[5], self.dem.array.shape[0])
        ra, rb, ja, jb = int(i.min()), int(i.max()) + 2, int(j.min()), int(j.max()) + 2
        V, M = self._values[ra:rb, ja:jb], self._valid[ra:rb, ja:jb]
        whole = M.all()
        if whole and (rb - ra) * (jb - ja) <= 4096:
            # every node valid and the DTM much coarser than the grid: the weights
            # renormalised per row and column, two small matrix products
            Wi, Wj = _tap_matrix(i - ra, wi, rb - ra), _tap_matrix(j - ja, wj, jb - ja)
            with np.errstate(invalid="ignore", divide="ignore"):
                Wi, Wj = Wi / Wi.sum(axis=1)[:, None], Wj / Wj.sum(axis=1)[:, None]
            h = cv2.gemm(Wi, cv2.gemm(V, Wj, 1.0, None, 0.0, flags=cv2.GEMM_2_T), 1.0, None, 0.0)
            h[~rin] = np.nan
            h[:, ~cin] = np.nan
            return h.astype(np.float32).astype(np.float64)
        else:
            # along x on the DTM rows the window needs, then along y
            i, j = i - ra, j - ja
            num = V[:, j] * wj[0] + V[:, j + 1] * wj[1]
            den = M[:, j] * wj[0] + M[:, j + 1] * wj[1]
            num = num[i] * wi[0][:, None] + num[i + 1] * wi[1][:, None]
            den = den[i] * wi[0][:, None] + den[i + 1] * wi[1][:, None]
        ok = (den > 1e-5) & rin[:, None] & cin[None, :]
        if not whole:
            # as GDAL: no height where the DTM pixel holding the cell centre has none
            own = self._valid[np.ix_(np.clip(np.floor((y - gt[3]) / gt[5]).astype(np.int64), 0,
                                             self._valid.shape[0] - 1),
                                     np.clip(np.floor((x - gt[0]) / gt[1]).astype(np.int64), 0,
                                             self._valid.shape[1] - 1))]
            ok &= own
        with np.errstate(invalid="ignore", divide="ignore"):
            h = np.where(ok, num / den, np.nan)
        return h.astype(np.float32).astype(np.float64)

    def close(self):
        self._band = self._ds = None


def _bilinear_taps(u, n):
    """For pixel-edge coordinates ``u`` (0 .. n: the raster's extent) of n nodes: the
    first of the two nodes around u - 0.5 (clipped to 0 .. n-2), their weights (2, N)
    (0 for a node outside 0 .. n-1) and whether u is inside the extent."""
    v = u - 0.5
    f = np.floor(v)
    w1 = v - f
    i = f.astype(np.int64)
    w = np.stack([1.0 - w1, w1])
    w[0][(i < 0) | (i > n - 1)] = 0.0
    w[1][(i + 1 < 0) | (i + 1 > n - 1)] = 0.0
    i0 = np.clip(i, 0, max(n - 2, 0))
    # a tap clipped onto the other node keeps its weight where that node is the real one
    w = np.where(i0 == i, w, np.where(i < 0, np.stack([w[1], np.zeros_like(w1)]), np.stack([np.zeros_like(w1), w[0]])))
    inside = (u >= 0) & (u <= n)
    return i0, w, inside


def _tap_matrix(i, w, n):
    """Dense (N, n) matrix of the two-tap weights ``w`` (2, N) at nodes i, i + 1."""
    W = np.zeros((i.size, n))
    k = np.arange(i.size)
    W[k, i] = w[0]
    W[k, i + 1] += w[1]
    return W


def osr_same(wkt_a, wkt_b):
    """True when two CRS texts define the same CRS (OSR, axis order ignored)."""
    from osgeo import osr
    a, b = osr.SpatialReference(), osr.SpatialReference()
    a.ImportFromWkt(wkt_a)
    b.ImportFromWkt(wkt_b)
    return bool(a.IsSame(b, ["IGNORE_DATA_AXIS_TO_SRS_AXIS_MAPPING=YES"]))


def nadir_track_wkt(model, crs, vertices=64):
    """WKT LINESTRING of the perspective centres' mission-CRS (x, y) (the nadir track)."""
    X0, _ = model.pose(np.linspace(0, model.n_lines - 1, max(2, vertices)))
    xy = crs.m_to_crs(X0)[:, :2]
    return "LINESTRING (" + ", ".join(f"{x:.3f} {y:.3f}" for x, y in xy) + ")"


# --------------------------------------------------------------------------- geometry
class OrthoGeometry:
    """Back-projection of ortho cells (x, y, h) into ``channel`` of the strip ``model``."""

    def __init__(self, model, channel, grid: OrthoGrid, crs, surface, settings: OrthoSettings):
        self.model, self.channel, self.grid, self.crs, self.surface = model, channel, grid, crs, surface
        self.st = settings
        self.table = PoseTable(model)
        self.n_lines = model.n_lines
        self.detectors = model.camera.channel(channel).detectors
        # line predictor: the channel's footprint on the terrain every few lines at a few detectors
        L = np.arange(0, self.n_lines, 4.0)
        S = np.linspace(0, self.detectors - 1, 9)
        LL, SS = np.meshgrid(L, S)
        X, ok = image_to_ground(self.table, channel, LL.ravel(), SS.ravel(), surface)
        xyz = crs.m_to_crs(X[ok])
        self._tree, self._tree_lines = cKDTree(xyz[:, :2]), LL.ravel()[ok]
        # the along-track offset's slope at points of known line: the start of the secant
        # steps of the first layer's nodes
        self.slope0 = self._slope(X[ok], LL.ravel()[ok], n=64) if ok.any() else np.nan
        # how far beyond the strip's first or last line a point may lie and still be seen
        # by a line of the strip (where the flight folds back): END_REACH_M on the ground
        X0, _ = model.pose(np.array([0.0, self.n_lines - 1.0]))
        advance = float(np.linalg.norm(X0[1] - X0[0])) / max(1.0, self.n_lines - 1.0)
        self.end_margin_lines = max(END_MARGIN_LINES, END_REACH_M / max(advance, 1e-3))
        self.terrain_h = float(np.mean(xyz[:, 2])) if ok.any() else 0.0
        self.lattice = OrthoLattice(grid, crs, self.terrain_h,
                                    max(settings.lattice_step, int(settings.lattice_m / grid.pixel_size)))
        # butt joints of the detector table: the pieces between them are mapped apart
        self.joints = detector_joints(model.camera.channel(channel))
        # (cols step, rows step): settings.node_step in both, else from the motion and the track
        self.steps = (settings.node_step,) * 2 if settings.node_step else self._motion_steps()
        self.node_step = min(self.steps)
        self.layer_m = self._layer_spacing()
        self.slopes = SlopeBound(surface)
        self.pieces = self._joint_pieces()     # (last: copies of this geometry)
        self._piece_hint = 0                   # the piece of the last window (a hint, shared by the threads)

    def _layer_spacing(self, n=300, factors=(4, 2), share=0.2):
        """The spacing (m) of the height layers: ``layer_m`` times the largest of
        ``factors`` for which the quadratic through three layers reproduces the exact
        (line, sample) between them within ``share`` of ``tolerance_px`` (99.9th
        percentile) at ``n`` random cells of the grid, heights around the terrain's; else
        ``layer_m``. A nadir channel's image moves with the height by the relief
        displacement, smooth in h (the turbulent mini strip's nadir over 100..420 m:
        0.0005 / 0.0008 / 0.0026 px at 10 / 20 / 40 m; around its terrain's height 40 m
        passes, a third of the nodes); a channel looking along
        track maps the height into lines through the attitude's turbulence (its forward
        channel: 0.25 px at 10 m, the cells' checks and finer lattices take it) and keeps
        ``layer_m``."""
        st = self.st
        rng = np.random.default_rng(0)
        cols, rows = rng.uniform(0, self.grid.cols, n), rng.uniform(0, self.grid.rows, n)
        step = 0.25 * st.layer_m
        reach = 2 * max(factors) * st.layer_m
        hs = self.terrain_h + np.arange(-reach, reach + 0.5 * step, step)
        L, S = np.full((hs.size, n), np.nan), np.full((hs.size, n), np.nan)
        for j, h in enumerate(hs):
            # each height from the one below (a fraction of a line away), the first from the predictor
            L[j], S[j] = self.solve(self.points_m(cols, rows, np.full(n, h)), None if j == 0 else L[j - 1],
                                    cols=cols, rows=rows)
        ok = np.isfinite(L).all(axis=0) & np.isfinite(S).all(axis=0)
        if ok.sum() < 50:
            return float(st.layer_m)
        L, S = L[:, ok], S[:, ok]
        for f in sorted(factors, reverse=True):
            k = 4 * f                                   # ladder steps per layer interval
            worst = []
            for a in range(0, hs.size - 2 * k, k):
                for j in range(a + 1, a + 2 * k):
                    if j == a + k:
                        continue
                    w = _lagrange3((j - a - k) / k)
                    e = [np.abs(w[0] * V[a] + w[1] * V[a + k] + w[2] * V[a + 2 * k] - V[j]) for V in (L, S)]
                    worst.append(np.maximum(*e))
            if worst and np.percentile(np.concatenate(worst), 99.9) <= share * st.tolerance_px:
                return float(f * st.layer_m)
        return float(st.layer_m)

    def _motion_steps(self):
        """Node spacings (cols, rows) in px from the motion and the track.

        Along track the spacing is the along-track step of rectify's analysis
        (:meth:`.rectify.ChannelGeometry.node_step`, the attitude motion) on a
        flight-aligned grid of the ortho's pixel size, clamped to 4 .. 16 px (finer
        lattices cost more than the cells they save); across track it is rectify's
        across-track step (:meth:`.rectify.ChannelGeometry.row_step`: the camera's
        distortion and the perspective only, 16 .. 128 px). On the north-up grid a
        function of the along-track coordinate alone varies along x at |sin t| of its
        rate (track azimuth t) and along y at |cos t|, so a spline with spacing s_a
        along track needs s_a / |sin t| along x; each axis takes the smaller of what the
        two directions allow, rounded down to the steps rectify tests (a strip flown due
        east: 16 along x, the across-track step along y; at 45 deg both ~ 1.4 s_a)."""
        from .rectified_grid import rectified_grid
        from .rectify import ChannelGeometry
        try:
            rg = rectified_grid(self.model, self.terrain_h, self.grid.pixel_size, self.crs, [self.channel])
            g = ChannelGeometry(self.model, self.channel, rg, self.crs, table=self.table)
            along = int(np.clip(g.node_step(self.st.tolerance_px), 4, 16))
            across = int(np.clip(g.row_step(self.st.tolerance_px, skip_joints=True), along, 128))
        except InputError:
            return 8, 8
        sin_t, cos_t = abs(np.sin(rg.track)), abs(np.cos(rg.track))
        with np.errstate(divide="ignore"):
            sx = min(along / sin_t, across / cos_t)
            sy = min(along / cos_t, across / sin_t)
        allowed = np.array([4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128])
        pick = [int(allowed[allowed <= max(v, along)].max()) for v in (sx, sy)]
        return pick[0], pick[1]

    def _joint_pieces(self, narrow=16):
        """``[(first, last, geometry)]``: the pieces of the channel's detector table between
        its butt joints (the arrays; the outer ones open-ended) of at least ``narrow``
        detectors, each as this geometry with the piece's table extended linearly beyond
        its ends (a smooth camera: :func:`.rectify._piece_camera`, as rectify's
        :meth:`.rectify.ChannelGeometry.joint_pieces`). Inside first .. last the piece's
        table is the channel's, so are its roots; the segments that bridge a joint (two
        detectors) are solved per pixel instead (a map of their own would cost a whole
        window's nodes for a sliver of cells)."""
        if not self.joints.size:
            return []
        ch = self.model.camera.channel(self.channel)
        pieces = []
        for first, last, a, b in joint_piece_ranges(self.joints, self.detectors):
            if b - a < narrow:
                continue
            g = copy.copy(self)
            g.joints, g.pieces = np.zeros(0), []
            g.table = _CameraView(self.table, _piece_camera(self.model.camera, ch, a, b))
            pieces.append((first, last, g))
        return pieces

    def piecewise_map(self, c0, c1, r0, r1, H, stats=None, steps=None, pad=16.0, refine=True):
        """:meth:`interpolated_map` of a channel whose detector table has butt joints: the
        map jumps at a joint and a spline through it rings by a factor ~0.27 per node
        interval (2 - sqrt 3, the cubic spline's decay), several intervals wide. Each
        piece of the table between the joints (:meth:`_joint_pieces`) is a smooth camera
        whose table is the channel's on its detector range, so the window takes the map
        of the piece its samples reach (one, away from the joints; tried first: the
        last window's, then those the maps' samples reach) or, cell by cell, of the
        piece its sample falls on; the cells no piece
        claims (the bridging segments, a piece without a solution) are solved per pixel
        (:meth:`solve_near`)."""
        maps = {}
        k = self._piece_hint if 0 <= self._piece_hint < len(self.pieces) else 0
        while k is not None:
            maps[k] = self.pieces[k][2].interpolated_map(c0, c1, r0, r1, H, stats, steps, refine)
            # the pieces the samples reach (a piece's samples beyond its range are the
            # channel's to within the joint's jump, a few detectors; ``pad`` covers it)
            a = min(np.nanmin(m[1], initial=np.inf) for m in maps.values()) - pad
            b = max(np.nanmax(m[1], initial=-np.inf) for m in maps.values()) + pad
            k = next((q for q, (lo, hi, _) in enumerate(self.pieces) if q not in maps and lo <= b and hi >= a), None)
        if len(maps) > 1:
            # a piece tried first (the hint) whose range none of the samples reach: not used
            with np.errstate(invalid="ignore"):
                maps = {q: m for q, m in maps.items()
                        if any(((v[1] >= self.pieces[q][0] - pad) & (v[1] <= self.pieces[q][1] + pad)).any()
                               for v in maps.values())}
        if len(maps) == 1:
            self._piece_hint = next(iter(maps))     # (the next window most likely lies on the same side)
            return next(iter(maps.values()))
        use = [(lo, hi, maps[q]) for q, (lo, hi, _) in enumerate(self.pieces) if q in maps]
        lines = samples = left = slope = None
        for lo, hi, (pl, ps, sl) in use:
            if lines is None:
                lines, samples, slope = np.full(pl.shape, np.nan), np.full(ps.shape, np.nan), sl
                left = np.isfinite(H)
            with np.errstate(invalid="ignore"):
                take = left & (ps >= lo) & (ps <= hi)
            lines[take], samples[take] = pl[take], ps[take]
            if not np.isfinite(slope):
                slope = sl
            left &= ~take
            # the unclaimed cells' start: the nearest piece's map (a fraction of a line off)
            fill = left & np.isfinite(pl) & ~np.isfinite(lines)
            lines[fill], samples[fill] = pl[fill], ps[fill]
        pr, pc = np.nonzero(left & np.isfinite(lines))
        if stats is not None:
            stats["windows_pieces"] = stats.get("windows_pieces", 0) + 1
            stats["pixels_exact"] = stats.get("pixels_exact", 0) + int(pr.size)
        if pr.size:
            X = self.points_m(pc + c0, pr + r0, H[pr, pc])
            lines[pr, pc], samples[pr, pc] = self.solve_near(X, lines[pr, pc], slope)
        return lines, samples, slope

    def points_m(self, cols, rows, h):
        """m-frame points (N,3) of cells (cols, rows) at heights h (:class:`OrthoLattice`)."""
        return self.lattice.points(cols, rows, h)

    def solve(self, X, guess=None, cols=None, rows=None):
        """Exact (lines, samples) of m-frame points X (N,3): Newton from ``guess`` (default
        the predictor, looked up at the grid cells ``cols``, ``rows`` when given), a
        scan-line search over the strip where that fails; NaN without a solution, and
        at once for points :meth:`beyond_ends` (the corners of a north-up grid around a
        strip not flown along a grid axis: a third of the nodes of a strip flown
        south-west; each cost Newton's 20 iterations and a scan-line search, ~55 us, as
        much as the map of five whole cells)."""
        guess = np.full(X.shape[0], np.nan) if guess is None else np.array(guess, float).ravel()
        lines, samples = np.full(X.shape[0], np.nan), np.full(X.shape[0], np.nan)
        keep = np.flatnonzero(~self.beyond_ends(X))
        if keep.size:
            cols, rows = (None if a is None else np.ravel(a)[keep] for a in (cols, rows))
            lines[keep], samples[keep] = self._solve_inside(X[keep], guess[keep], cols, rows)
        return lines, samples

    def _solve_inside(self, X, guess, cols, rows):
        miss = ~np.isfinite(guess)
        if miss.any():
            if cols is not None:
                x, y = self.grid.xy(cols[miss], rows[miss])
                _, i = self._tree.query(np.column_stack([x, y]))
            else:
                _, i = self._tree.query(self.crs.m_to_crs(X[miss])[:, :2])
            guess[miss] = self._tree_lines[i]
        lines, samples, flags = ground_to_image(self.table, self.channel, X, line_guess=guess, search=False,
                                                max_iter=20)
        bad = ~np.isfinite(lines) | ((flags & ~1) != 0)
        if bad.any():
            l2, s2, f2 = ground_to_image(self.table, self.channel, X[bad], line_guess=guess[bad], search=True)
            lines[bad], samples[bad] = l2, s2
            bad[bad] = ~np.isfinite(l2) | ((f2 & ~(1 | 8)) != 0)
        lines[bad], samples[bad] = np.nan, np.nan
        return lines, samples

    def beyond_ends(self, X):
        """True where the m-frame points X (N,3) lie more than ``end_margin_lines`` before
        the strip's first or after its last line: the along-track offset at that end
        line over the strip's slope (``slope0``, mm per line: the image scale, to ~30 %
        with relief and attitude) is the point's distance in lines beyond it (a local
        slope at the end is no better: turbulence doubles or halves it for a second)."""
        out = np.zeros(X.shape[0], bool)
        if not np.isfinite(self.slope0) or self.slope0 == 0.0 or X.shape[0] == 0:
            return out
        for end, sign in ((0.0, -1.0), (self.n_lines - 1.0, 1.0)):
            f0, _ = along_track_offset(self.table, self.channel, np.full(X.shape[0], end), X)
            # the root's line relative to the end line, linear in the strip's slope
            with np.errstate(invalid="ignore"):
                out |= sign * (-f0 / self.slope0) > self.end_margin_lines
        return out

    def _solve_layer(self, X, C, R, n=4):
        """Exact (lines, samples, slope, the nodes' slopes) of the nodes X (N,3) at the grid cells of the 2-D
        lattice (C, R) without a start: n x n of them solved from the footprint predictor
        (:meth:`solve_near`, six secant steps from the strip's slope), a plane in (col,
        row) through their lines as the start of :meth:`solve_near` (five steps, with
        their slope: at attitude kinks the plane is lines off and three left ~90 % of
        the nodes to the full solver) for all."""
        sub = np.ix_(*(np.unique(np.linspace(0, m - 1, n).astype(np.intp)) for m in C.shape))
        ii = np.arange(C.size).reshape(C.shape)[sub].ravel()
        cols, rows = C.ravel(), R.ravel()
        _, i = self._tree.query(np.column_stack(self.grid.xy(cols[ii], rows[ii])))
        la, _ = self.solve_near(X[ii], self._tree_lines[i], self.slope0, steps=6)
        slope = self._slope(X[ii], la)
        f = np.isfinite(la)
        if f.sum() < 3 or not np.isfinite(slope):
            a, b = self.solve(X, None, cols=cols, rows=rows)
            slope = self._slope(X, a)
            return a, b, slope, np.full(a.shape, slope)
        A = np.column_stack([np.ones(f.sum()), cols[ii][f], rows[ii][f]])
        coef = np.linalg.lstsq(A, la[f], rcond=None)[0]
        a, b, slopes = self.solve_near(X, coef[0] + coef[1] * cols + coef[2] * rows, slope, steps=5, with_slope=True)
        return a, b, slope, slopes

    def solve_near(self, X, guess, slope, steps=2, with_slope=False):
        """Exact (lines, samples) of m-frame points X (N,3) whose line is known to a
        fraction of a line (``guess``, the interpolated map) with the along-track offset's
        slope (mm per line, N; that of a nearby point): a Newton step with that slope,
        then ``steps - 1`` secant steps (the slope through the last two iterates: the
        slope of a neighbour is off by up to ~30 % where the attitude rates change, and
        fixed-slope steps then converge too slowly), accepted where the offset is then
        within ground_to_image's convergence bound (1e-6 mm, ~1e-4 px); :meth:`solve`
        for the others. steps + 1 evaluations per point instead of the seven of the
        damped secant search. ``with_slope``: also the last secant slope of each point
        (the start of the next height layer's solution: at attitude kinks the tile's
        one slope left ~40 % of those nodes to the full solver)."""
        lines = np.array(guess, float)
        dx, samples = along_track_offset(self.table, self.channel, lines, X)
        slope = np.array(np.broadcast_to(slope, lines.shape), float)
        # only the points not yet within the bound iterate on (after the Newton step
        # most of them are: a fifth to a third fewer evaluations)
        act = np.flatnonzero(~(np.abs(dx) <= 1e-6))
        for _ in range(steps):
            if not act.size:
                break
            la, fa, sa, Xa = lines[act], dx[act], slope[act], X[act]
            # a flat secant (beyond the strip's poses) gives no line: the full solver then
            with np.errstate(invalid="ignore", divide="ignore"):
                ln = la - fa / sa
            fn, sn = along_track_offset(self.table, self.channel, ln, Xa)
            with np.errstate(invalid="ignore", divide="ignore"):
                step = ln - la
                secant = (fn - fa) / step
            lines[act], dx[act], samples[act] = ln, fn, sn
            slope[act] = np.where(np.abs(step) > 1e-7, secant, sa)
            act = act[~(np.abs(fn) <= 1e-6)]
        bad = ~(np.abs(dx) <= 1e-6)
        if bad.any():
            lines[bad], samples[bad] = self.solve(X[bad], guess[bad])
        return (lines, samples, slope) if with_slope else (lines, samples)

    def _slope(self, X, lines, n=16):
        """The along-track offset's slope (mm per line): the median of central differences
        at up to ``n`` of the points X with finite ``lines`` (NaN without any)."""
        k = np.flatnonzero(np.isfinite(lines))
        if not k.size:
            return np.nan
        k = k[np.linspace(0, k.size - 1, min(n, k.size)).astype(int)]
        fp, _ = along_track_offset(self.table, self.channel, lines[k] + 0.5, X[k])
        fm, _ = along_track_offset(self.table, self.channel, lines[k] - 0.5, X[k])
        return float(np.median(fp - fm))

    def valid(self, lines, samples, gaps=True):
        """Cells whose (line, sample) falls on the image and (``gaps``) not on lines the
        recorder lost (:func:`.rectify.lost_lines`)."""
        ok = (np.isfinite(lines) & (lines >= -0.5) & (lines <= self.n_lines - 0.5)
              & (samples >= -0.5) & (samples <= self.detectors - 0.5))
        return lost_lines(self.model.line_times, lines, 0.0, ok) if gaps else ok

    def indirect_map(self, c0, c1, r0, r1, H, stats=None, steps=None, finer=True, refine=True):
        """(lines, samples) (r1-r0, c1-c0) of the cells of the window with DTM heights H:
        :meth:`interpolated_map` on the lattice of ``steps`` (default ``self.steps``; with
        butt joints in the detector table :meth:`piecewise_map`), then every lattice cell
        checked (:meth:`check_cells`): the cells that fail go to
        a finer lattice (``finer``) or are solved pixel by pixel."""
        steps = steps or self.steps
        if self.pieces and np.isfinite(H).any():
            lines, samples, slope = self.piecewise_map(c0, c1, r0, r1, H, stats, steps, refine=refine)
        else:
            lines, samples, slope = self.interpolated_map(c0, c1, r0, r1, H, stats, steps, refine)
        self.check_cells(lines, samples, slope, c0, r0, H, stats, steps, finer)
        return lines, samples

    def interpolated_map(self, c0, c1, r0, r1, H, stats=None, steps=None, refine=True):
        """(lines, samples, slope) of the cells of the window with DTM heights H, from
        nodes every node_step px at height layers (spacing <= ``self.layer_m``, at least
        three) spanning the window's heights: bicubic in x, y (the not-a-knot spline
        evaluated separably as a float32 matmul) and in h by the polynomial of degree
        n - 1 through the n layers: for a sample s px from the principal point at
        distance D from the terrain, s(h) ~ s D / (D - h), its error is ~ s (dh / D)^n
        (5e-7 px for dh = 10 m, n = 4, s = 6000 px, D ~ 3400 m; linear interpolation:
        s dh^2 / (4 D^2), 0.013 px). Every layer is solved
        at every node: a layer solved only near the cells that use it needs its other
        nodes filled, and the not-a-knot spline rings by tenths of a pixel next to filled
        nodes. ``slope``: the along-track offset's slope (mm per line) at the first layer.
        ``steps``: the lattice (default ``self.steps``); ``refine``: the cells next to a node
        without a solution mapped again on a 4x finer lattice (else dropped)."""
        st = self.st
        sx, sy = steps or self.steps
        ncol = np.arange(c0 - sx, c1 + 2 * sx, sx, dtype=float)
        nrow = np.arange(r0 - sy, r1 + 2 * sy, sy, dtype=float)
        ok = np.isfinite(H)
        lo, hi = float(H[ok].min()), float(H[ok].max())
        n_layers = max(3, int(np.ceil((hi - lo + 1.0) / self.layer_m)) + 1)
        layers = np.linspace(lo - 0.5, hi + 0.5, n_layers)
        C, R = np.meshgrid(ncol, nrow)
        # the nodes' m-frame points are linear in h: base + h * up, interpolated once
        base = self.points_m(C, R, 0.0)
        up = self.points_m(C, R, 1.0) - base
        nl, ns = np.empty((n_layers,) + C.shape), np.empty((n_layers,) + C.shape)
        # layer by layer: a node's solution on the previous layer is the Newton start of
        # the next one (a fraction of a line away); the first by _solve_layer
        for j in range(n_layers):
            X = base + layers[j] * up
            if j == 0:
                a, b, slope, slopes = self._solve_layer(X, C, R)
            else:
                a, b, slopes = self.solve_near(X, nl[j - 1].ravel(), slopes, with_slope=True)
            # a node's own slope unless it is off (a flat secant outside the strip, NaN)
            with np.errstate(invalid="ignore"):
                slopes = np.where((slopes / slope > 0.3) & (slopes / slope < 3.0), slopes, slope)
            nl[j], ns[j] = a.reshape(C.shape), b.reshape(C.shape)
        if stats is not None:
            stats["nodes"] = stats.get("nodes", 0) + nl.size
        Wr, Wc = _window_spline(sy, r1 - r0), _window_spline(sx, c1 - c0)
        offs = [float(np.round(np.median(v[np.isfinite(v)]))) if np.isfinite(v).any() else 0.0 for v in (nl, ns)]
        # in height the polynomial through all layers, in t = (h - h_mid) / half range
        # (Lagrange, as coefficients of 1, t, .. t^(n-1)): n grids per map to
        # interpolate, evaluated per cell by Horner, where it agrees with the piecewise
        # quadratic over the three layers around each height (Lagrange) within a tenth
        # of the tolerance at every node halfway between the layers (always with three
        # layers: the same quadratic); else that piecewise quadratic, its layers
        # gathered per cell (~20 ms of a 4-layer tile's ~40 against ~2 for Horner). On
        # dpa's smooth s(h) ~ s D / (D - h) the polynomial errs by ~ s (dh / D)^n (5e-7 px
        # for dh = 10 m, n = 4 at the swath edge); on the turbulent mini flight's forward
        # channel (7 layers over > 50 m) it rings by up to 0.04 px between the layers.
        h_mid, half = 0.5 * (layers[0] + layers[-1]), 0.5 * (layers[-1] - layers[0])
        tj = (layers - h_mid) / half
        inv = np.linalg.inv(np.vander(tj, n_layers, increasing=True))
        poly = [[sum(inv[r, c] * v[c] for c in range(n_layers)) for r in range(n_layers)] for v in (nl, ns)]
        one = n_layers == 3
        if not one:
            um = np.arange(n_layers - 1) + 0.5
            km = np.clip(np.rint(um).astype(np.intp), 1, n_layers - 2)
            tm = um - km
            err = 0.0
            with np.errstate(invalid="ignore"):
                for q, v in zip(poly, (nl, ns)):
                    for u, k, t in zip(um, km, tm):
                        w0, w1, w2 = _lagrange3(t)
                        pw = w0 * v[k - 1] + w1 * v[k] + w2 * v[k + 1]
                        err = max(err, np.nanmax(np.abs(_horner(q, tj[0] + u * (tj[1] - tj[0])) - pw),
                                                 initial=0.0))
            one = err <= 0.1 * st.tolerance_px
        Hc = np.where(ok, H, lo)
        nr_, w = nrow.size, c1 - c0
        if one:
            if stats is not None:
                stats["windows_one_polynomial"] = stats.get("windows_one_polynomial", 0) + 1
            F = [_fill_rows(g - off * (i == 0)) for q, off in zip(poly, offs) for i, g in enumerate(q)]
        else:
            F = [_fill_rows(v[j] - off) for v, off in zip((nl, ns), offs) for j in range(n_layers)]
        # all grids of both maps in two matrix products: the node grids (less their
        # median, so float32 keeps ~1e-4 px) stacked, W_c along x, then W_r along y on
        # all of them at once: V[row, grid, col]
        T1 = _mm(np.concatenate(F), Wc).reshape(len(F), nr_, w)
        V = cv2.gemm(Wr, np.ascontiguousarray(T1.transpose(1, 0, 2)).reshape(nr_, -1), 1.0, None, 0.0)
        out = []
        if one:
            V = V.reshape(r1 - r0, len(F), w)
            t = ((Hc - h_mid) / half).astype(np.float32)
            for m, off in enumerate(offs):
                res = _horner([V[:, n_layers * m + i] for i in range(n_layers)], t).astype(np.float64)
                res += off
                res[~ok] = np.nan
                out.append(res)
        else:
            u = (Hc - layers[0]) / (layers[1] - layers[0])
            k = np.clip(np.rint(u).astype(np.intp), 1, n_layers - 2)
            t = (u - k).astype(np.float32)
            weights = _lagrange3(t)
            at = (np.arange(r1 - r0, dtype=np.intp)[:, None] * (len(F) * w) + k * w
                  + np.arange(w, dtype=np.intp)[None, :]).ravel()      # the cell's middle layer, lines
            V = V.ravel()
            for m, off in enumerate(offs):
                res = np.zeros(H.size, np.float32)
                for d, wt in zip((-1, 0, 1), weights):
                    res += V.take(at + (m * n_layers + d) * w) * wt.ravel()
                out.append(np.where(ok, res.reshape(H.shape).astype(np.float64) + off, np.nan))
        # a node without a solution (beyond the strip's ends) spoils the cells within two
        # node intervals: those cells are mapped again on a 4x finer lattice (whose
        # spoiled band is 4x narrower: with 128 px across track, two intervals reached
        # 256 px into the image along a slanted strip end), and dropped at the finest
        unsolved = (~np.isfinite(nl)).any(axis=0)
        bad = ndimage.binary_dilation(unsolved, np.ones((5, 5), bool))
        if bad.any():
            bi = np.clip((np.arange(r0, r1) - nrow[0]) // sy, 0, nrow.size - 1).astype(np.intp)
            bj = np.clip((np.arange(c0, c1) - ncol[0]) // sx, 0, ncol.size - 1).astype(np.intp)
            m = bad[np.ix_(bi, bj)]
            # (only next to a solved node, where the spoiled map, a few lines off at most,
            # still falls near the strip; a window wholly beyond the strip's end has none)
            solved = ndimage.binary_dilation(~unsolved, np.ones((3, 3), bool))[np.ix_(bi, bj)]
            with np.errstate(invalid="ignore"):
                near = (m & ok & solved & (out[0] > -BAD_REACH) & (out[0] < self.n_lines - 1 + BAD_REACH)
                        & (out[1] > -BAD_REACH) & (out[1] < self.detectors - 1 + BAD_REACH))
            out[0][m], out[1][m] = np.nan, np.nan
            if refine and max(sx, sy) > 4 and near.any():
                fine = _finer((sx, sy))
                labels, _ = ndimage.label(near)
                for i, j in ndimage.find_objects(labels):
                    # (checked on the finer lattice's own cells: the caller's checks are too sparse)
                    fl, fs = self.indirect_map(c0 + j.start, c0 + j.stop, r0 + i.start, r0 + i.stop, H[i, j], stats,
                                               fine, finer=False, refine=False)
                    k = near[i, j]
                    out[0][i, j][k], out[1][i, j][k] = fl[k], fs[k]
                if stats is not None:
                    stats["cells_near_unsolved_nodes"] = stats.get("cells_near_unsolved_nodes", 0) + int(near.sum())
        return out[0], out[1], slope

    def check_cells(self, lines, samples, slope, c0, r0, H, stats=None, steps=None, finer=False):
        """In place: the maps (window origin c0, r0; cells with DTM heights H) checked
        against the exact solution (:meth:`solve_near`) at every lattice cell's centre
        and the midpoints of its four edges (shared with the neighbours: three points
        per cell); a cell off by more than ``tolerance_px`` at any of its five points
        (fast attitude changes, folds) is solved pixel by pixel. The centre alone lets
        0.03 px errors of the turbulent mini flight through (at 0.01 px tolerance), the
        five points 0.016 px."""
        st = self.st
        sx, sy = steps or self.steps
        h, w = lines.shape
        nr, nc = -(-h // sy), -(-w // sx)
        ci, cj = np.meshgrid(np.arange(nr) * sy, np.arange(nc) * sx, indexing="ij")
        mid_r, mid_c = np.minimum(ci + sy // 2, h - 1), np.minimum(cj + sx // 2, w - 1)
        # the three points of each cell: centre, top edge's and left edge's midpoints
        PR = np.stack([mid_r, ci, mid_r])
        PC = np.stack([mid_c, mid_c, cj])
        il, is_, hc = lines[PR, PC], samples[PR, PC], H[PR, PC]
        chk = np.isfinite(il) & np.isfinite(hc)
        el, es = np.full(il.shape, np.nan), np.full(il.shape, np.nan)
        if chk.any():
            el[chk], es[chk] = self.solve_near(self.points_m(PC[chk] + c0, PR[chk] + r0, hc[chk]), il[chk], slope)
        err = np.maximum(np.abs(el - il), np.abs(es - is_))
        # (cells on lost lines too: the map's kink at a gap spoils the cells beside it)
        off = chk & ~(err <= st.tolerance_px) & (self.valid(il, is_, False) | self.valid(el, es, False))
        redo = off.any(axis=0)
        redo[:-1] |= off[1, 1:]              # the bottom edge: the top edge of the cell below
        redo[:, :-1] |= off[2][:, 1:]        # the right edge: the left edge of the cell to the right
        if stats is not None:
            if finer:       # (the top level's cells; the finer levels' checks count too)
                stats["lattice_cells"] = stats.get("lattice_cells", 0) + int(chk[0].sum())
            stats["checks"] = stats.get("checks", 0) + int(chk.sum())
        if not redo.any():
            return lines, samples
        if finer and max(sx, sy) > 4:
            # each connected group of failing cells again on a lattice 4x finer in both
            # axes (its own joints, checks and per-pixel cells): rough motion needs more
            # nodes, not a solution per pixel (a 16 x 128 cell is 2048 of them)
            fine = _finer((sx, sy))
            labels, _ = ndimage.label(redo, np.ones((3, 3), bool))
            for i, j in ndimage.find_objects(labels):
                ra, rb, ca, cb = i.start * sy, min(h, i.stop * sy), j.start * sx, min(w, j.stop * sx)
                fl, fs = self.indirect_map(c0 + ca, c0 + cb, r0 + ra, r0 + rb, H[ra:rb, ca:cb], stats, fine, False)
                m = np.repeat(np.repeat(redo[i, j], sy, axis=0), sx, axis=1)[:rb - ra, :cb - ca]
                lines[ra:rb, ca:cb][m], samples[ra:rb, ca:cb][m] = fl[m], fs[m]
            if stats is not None:
                stats["cells_finer"] = stats.get("cells_finer", 0) + int(redo.sum())
            return lines, samples
        if stats is not None:
            stats["cells_exact"] = stats.get("cells_exact", 0) + int(redo.sum())
        # the along-track offset's slope (mm per line) at each failing cell's centre (the
        # tile's where the centre has no solution): attitude kinks change it
        ri, rj = np.nonzero(redo)
        Xc = self.points_m(PC[0, ri, rj] + c0, PR[0, ri, rj] + r0, np.where(np.isfinite(hc[0, ri, rj]),
                                                                            hc[0, ri, rj], 0.0))
        ec = el[0, ri, rj]
        fp, _ = along_track_offset(self.table, self.channel, ec + 0.5, Xc)
        fm, _ = along_track_offset(self.table, self.channel, ec - 0.5, Xc)
        d = np.where(np.isfinite(fp - fm), fp - fm, slope)
        cell_slope = np.full((nr, nc), np.nan)
        cell_slope[ri, rj] = d
        px_slope = np.repeat(np.repeat(cell_slope, sy, axis=0), sx, axis=1)[:h, :w]
        pr, pc = np.nonzero(np.isfinite(px_slope) & np.isfinite(H))
        if stats is not None:
            stats["pixels_exact"] = stats.get("pixels_exact", 0) + int(pr.size)
        lines[pr, pc], samples[pr, pc] = self.solve_near(self.points_m(pc + c0, pr + r0, H[pr, pc]),
                                                         lines[pr, pc], px_slope[pr, pc])
        return lines, samples

    def hidden(self, lines, samples, c0, c1, r0, r1, H, valid=None):
        """True where the terrain hides the cell from its scan line's perspective centre.

        Traced (:func:`..geometry.projection.is_hidden`) at every ``visibility_step``-th
        cell; blocks between traced cells that are all visible, and not next to a hidden
        one, are visible; the others are traced cell by cell (occlusions narrower than
        the step can be missed). ``valid``: :meth:`valid` of the maps when the caller
        has it (1.4 ms per 512 x 512 window)."""
        sel = self.valid(lines, samples) if valid is None else valid
        hid = np.zeros(lines.shape, bool)
        if not sel.any():
            return hid
        k = max(1, int(self.st.visibility_step))
        h, w = lines.shape
        ri, ci = np.arange(0, h + k - 1, k).clip(max=h - 1), np.arange(0, w + k - 1, k).clip(max=w - 1)
        ri, ci = np.unique(ri), np.unique(ci)
        coarse = np.zeros((ri.size, ci.size), bool)
        cs = sel[np.ix_(ri, ci)]
        CI, RI = np.meshgrid(ci, ri)
        if cs.any():
            coarse[cs] = self._trace(lines[RI[cs], CI[cs]], samples[RI[cs], CI[cs]], CI[cs] + c0, RI[cs] + r0,
                                     H[RI[cs], CI[cs]])
        hid[RI, CI] = coarse
        if k == 1 or not coarse.any():
            return hid
        # blocks touching a hidden traced cell (or an untraced valid one): traced cell by cell
        near = ndimage.binary_dilation(coarse, np.ones((3, 3), bool))
        bi = np.clip(np.searchsorted(ri, np.arange(h), side="right") - 1, 0, ri.size - 1)
        bj = np.clip(np.searchsorted(ci, np.arange(w), side="right") - 1, 0, ci.size - 1)
        full = near[np.ix_(bi, bj)] & sel
        if full.any():
            pr, pc = np.nonzero(full)
            hid[pr, pc] = self._trace(lines[pr, pc], samples[pr, pc], pc + c0, pr + r0, H[pr, pc])
        return hid

    def _trace(self, lines, samples, cols, rows, h):
        X = self.points_m(cols, rows, h)
        # the tolerance absorbs the difference between the two resamplings of the DTM
        # (TerrainSurface on the m grid, gdal.Warp on the ortho grid)
        tol = max(self.st.hidden_tolerance_m, self.st.hidden_tolerance_px * self.grid.pixel_size)
        hid = np.zeros(lines.shape, bool)
        todo = ~self._surely_visible(lines, samples, X, tol)
        if todo.any():
            hid[todo] = is_hidden(self.table, self.channel, lines[todo], samples[todo], X[todo], self.surface, tol)
        return hid

    def _surely_visible(self, lines, samples, X, tol):
        """True where ray tracing cannot find the cell hidden: the terrain near it is
        flatter than its ray (:class:`SlopeBound`). is_hidden follows the ray of (line,
        sample) from the perspective centre X0 and calls the cell hidden when it meets the
        surface more than tol before the distance |X - X0|; let Y be the ray's point at
        that distance (X itself for an exact map). Going back from Y towards X0, at
        distance t the ray is t sin(e) above Y and the surface (bilinear in its nodes) at
        most z_s(Y) + S t cos(e), S the slope bound within reach; so the ray stays above
        the surface for every t >= tol when sin(e) > S cos(e) and tol (sin(e) - S cos(e))
        > z_s(Y) - Y_u (+ 1 cm): no hit before the distance |X - X0| - tol."""
        X0, d = self.table.rays_m(self.channel, lines, samples)
        d = d / np.linalg.norm(d, axis=1)[:, None]
        Y = X0 + np.linalg.norm(X - X0, axis=1)[:, None] * d
        sin_e, cos_e = -d[:, 2], np.hypot(d[:, 0], d[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            # beyond this horizontal distance the ray is above the highest terrain
            reach = np.maximum(self.surface.u_max - Y[:, 2], 0.0) * cos_e / sin_e
        above = self.surface.height_m(Y[:, 0], Y[:, 1]) - Y[:, 2]
        margin = sin_e - self.slopes.at(Y[:, 0], Y[:, 1], np.where(np.isfinite(reach), reach, np.inf)) * cos_e
        return (sin_e > 0) & (margin > 1e-6) & (tol * margin > above + 0.01)


def _finer(steps):
    """The lattice 4x finer in both axes (at least 2 px) on which the cells a lattice of
    ``steps`` spoils or fails are mapped again."""
    return tuple(max(2, s // 4) for s in steps)


def _lagrange3(t):
    """Weights of the quadratic through three layers at -1, 0, +1 (layer spacings) at t."""
    return 0.5 * t * (t - 1), (1 - t) * (1 + t), 0.5 * t * (t + 1)


def _horner(coef, t):
    """sum_i coef[i] t^i."""
    res = coef[-1]
    for c in coef[-2::-1]:
        res = c + t * res
    return res


@functools.lru_cache(maxsize=64)
def _window_spline(step, n):
    """The spline matrix (:func:`.rectify._spline_matrix`) of a window's n cells from its
    nodes at -step, 0, step, ... (< n + 2 step) relative to the window's first cell: the
    same for every window of that size (built once instead of per window, ~5 ms)."""
    W = _spline_matrix(np.arange(-step, n + 2 * step, step, dtype=float), np.arange(n, dtype=float))
    W.flags.writeable = False
    return W


class SlopeBound:
    """Upper bounds of the slope |grad U| of a :class:`..geometry.terrain.TerrainSurface`
    (bilinear between its nodes: inside a cell each gradient component is at most the
    larger of the cell's two node differences along it, divided by the spacing) over
    discs around m-frame points: the cells' bounds, their maxima over blocks of
    ``block`` cells, and max filters of those over 1, 2, 4, ... blocks (the global
    maximum beyond). Cells with a NaN node have no surface (rays are lost there)."""

    def __init__(self, surface, block=8):
        g = surface.grid
        dx, dy = np.abs(np.diff(g, axis=1)), np.abs(np.diff(g, axis=0))
        with np.errstate(invalid="ignore"):
            cell = np.hypot(np.fmax(dx[1:], dx[:-1]), np.fmax(dy[:, 1:], dy[:, :-1])) / surface.spacing
        cell = np.where(np.isfinite(cell), cell, 0.0)
        nb = -(-np.array(cell.shape) // block)
        pad = np.zeros(nb * block)
        pad[:cell.shape[0], :cell.shape[1]] = cell
        blocks = pad.reshape(nb[0], block, nb[1], block).max(axis=(1, 3))
        self.levels = [ndimage.maximum_filter(blocks, size=2 * r + 1, mode="nearest")
                       for r in 2 ** np.arange(int(np.ceil(np.log2(max(nb.max(), 2)))) + 1)]
        self.levels.append(np.full(blocks.shape, blocks.max()))
        self.levels = np.stack(self.levels)
        self.e0, self.n0, self.size = surface.e0, surface.n0, block * surface.spacing

    def at(self, e, n, reach):
        """Slope bound (N,) within horizontal distance ``reach`` (m, N) of m-frame (e, n)."""
        bi = np.clip(np.floor((n - self.n0) / self.size), 0, self.levels.shape[1] - 1).astype(np.intp)
        bj = np.clip(np.floor((e - self.e0) / self.size), 0, self.levels.shape[2] - 1).astype(np.intp)
        r = np.ceil(np.minimum(reach, 1e12) / self.size) + 1.0       # blocks, + the point's own block
        level = np.clip(np.ceil(np.log2(np.maximum(r, 1.0))), 0, self.levels.shape[0] - 1).astype(np.intp)
        # (points outside the grid: no surface height, so never "surely visible")
        return self.levels[level, bi, bj]


class OrthoLattice:
    """m-frame points of ortho cells (x, y, h): exact (OSR) at two heights on a lattice of
    every ``step`` cells, bilinear in x, y and linear in h in between. Ellipsoidal
    height runs along the ellipsoid normal, so the map is exactly linear in h; in x, y
    its curvature is the Earth's and the projection's, so the bilinear error over a
    lattice cell of s metres is ~ s^2 / (8 R) (0.2 mm for s = 100 m)."""

    def __init__(self, grid: OrthoGrid, crs, h_mid=0.0, step=32, dh=1000.0):
        self.step = int(step)
        self.h = (float(h_mid) - 0.5 * dh, float(h_mid) + 0.5 * dh)
        cn = np.arange(0, grid.cols + 2 * self.step, self.step, dtype=float)
        rn = np.arange(0, grid.rows + 2 * self.step, self.step, dtype=float)
        C, R = np.meshgrid(cn, rn)
        x, y = grid.xy(C.ravel(), R.ravel())
        P = [crs.crs_to_m(np.column_stack([x, y, np.full(x.size, hh)])).reshape(rn.size, cn.size, 3)
             for hh in self.h]
        self.base, self.up = P[0], (P[1] - P[0]) / dh
        self.shape = (rn.size, cn.size)
        # per lattice cell the bilinear form a + b wc + c wr + d wc wr of base and up
        # (one gather of 8 rows per point instead of eight fancy-indexed corners)
        coef = []
        for n in (self.base, self.up):
            a, b, c, d = n[:-1, :-1], n[:-1, 1:], n[1:, :-1], n[1:, 1:]
            coef += [a, b - a, c - a, d - b - c + a]
        self._coef = np.stack(coef, axis=2).reshape(-1, 8, 3)

    def points(self, cols, rows, h):
        cols, rows = np.ravel(np.asarray(cols, float)), np.ravel(np.asarray(rows, float))
        h = np.broadcast_to(np.ravel(np.asarray(h, float)), cols.shape)
        fc, fr = cols / self.step, rows / self.step
        i = np.clip(np.floor(fr).astype(np.int64), 0, self.shape[0] - 2)
        j = np.clip(np.floor(fc).astype(np.int64), 0, self.shape[1] - 2)
        wr, wc = (fr - i)[:, None], (fc - j)[:, None]
        q = i * (self.shape[1] - 1) + j
        i0, i1, j0, j1 = (int(i.min()), int(i.max()), int(j.min()), int(j.max())) if q.size else (0, 9, 0, 9)
        if (i1 - i0 + 1) * (j1 - j0 + 1) <= 4:
            # a window's points lie in a few lattice cells: per cell one (N, 8) x (8, 3)
            # product of the bilinear basis (times 1 and h) and the cell's coefficients
            dh = (h - self.h[0])[:, None]
            Bm = np.hstack([np.ones_like(wc), wc, wr, wr * wc])
            Bm = np.hstack([Bm, Bm * dh])
            if i0 == i1 and j0 == j1:
                return cv2.gemm(Bm, self._coef[q[0]], 1.0, None, 0.0)
            out = np.empty((q.size, 3))
            for qq in {a * (self.shape[1] - 1) + b for a in range(i0, i1 + 1) for b in range(j0, j1 + 1)}:
                sel = np.flatnonzero(q == qq)
                if sel.size:
                    out[sel] = cv2.gemm(Bm[sel], self._coef[qq], 1.0, None, 0.0)
            return out
        K = np.take(self._coef, q, axis=0)
        wrc = wr * wc
        base = K[:, 0] + K[:, 1] * wc + K[:, 2] * wr + K[:, 3] * wrc
        up = K[:, 4] + K[:, 5] * wc + K[:, 6] * wr + K[:, 7] * wrc
        return base + (h - self.h[0])[:, None] * up


# --------------------------------------------------------------------------- methods
def _indirect_tile(geom, source, lines, samples, valid, interp):
    pad = 3
    a, b = _crop_range(lines, valid, geom.n_lines, pad)
    sa, sb = _crop_range(samples, valid, geom.detectors, pad)
    if b - a > 32000:
        raise InputError("an ortho tile needs more than 32000 source lines; reduce the tile size")
    crop = source.read(sa, a, sb - sa, b - a)
    return _remap(crop, sa, a, lines, samples, valid, interp)


def _direct_tile(geom, source, lines, samples, valid, c0, c1, r0, r1, dtype):
    """IDW gridding of every source pixel in the range of lines/samples the tile sees."""
    st = geom.st
    out = source.empty(lines.shape)
    got = np.zeros(lines.shape, bool)
    la, lb = _crop_range(lines, valid, geom.n_lines, 3)
    sa, sb = _crop_range(samples, valid, geom.detectors, 3)
    LL, SS = np.meshgrid(np.arange(la, lb, dtype=float), np.arange(sa, sb, dtype=float), indexing="ij")
    X, hit = image_to_ground(geom.table, geom.channel, LL.ravel(), SS.ravel(), geom.surface)
    values = source.read(sa, la, sb - sa, lb - la).reshape(LL.size, -1).astype(np.float64)[hit]   # (pixels, bands)
    xy = geom.crs.m_to_crs(X[hit])[:, :2]
    p = geom.grid.pixel_size
    pc = (xy[:, 0] - geom.grid.x0) / p - 0.5
    pr = (geom.grid.y0 - xy[:, 1]) / p - 0.5
    r = st.idw_radius_px
    keep = (pc > c0 - 1 - r) & (pc < c1 + r) & (pr > r0 - 1 - r) & (pr < r1 + r)
    if not keep.any():
        return out, got
    tree = cKDTree(np.column_stack([pc[keep], pr[keep]]))
    values = values[keep]
    qc, qr = np.meshgrid(np.arange(c0, c1, dtype=float), np.arange(r0, r1, dtype=float))
    k = min(st.idw_neighbours, values.shape[0])
    dist, idx = tree.query(np.column_stack([qc.ravel(), qr.ravel()]), k=k, distance_upper_bound=r)
    res, found = idw_values(dist.reshape(-1, k), idx.reshape(-1, k), values, dtype)
    out[:] = res.reshape(out.shape)
    got[:] = found.reshape(got.shape)
    return out, got


def _add(stats, key, value):
    stats[key] = stats.get(key, 0) + value


def ortho_window(geom, source, H, c0, c1, r0, r1, method="indirect", resampling="bilinear", stats=None):
    """The ortho pixels of the window [c0, c1) x [r0, r1) (grid columns, rows) and
    their alpha: ``(data (r1-r0, c1-c0) of the source dtype, alpha bool)``; alpha is
    False outside the strip, where the DTM has no height and where the terrain hides
    the cell (:meth:`OrthoGeometry.hidden`).

    ``geom``: the :class:`OrthoGeometry`; ``source``: the channel's
    :class:`.rectify.SourceLines` (read thread-safely); ``H``: the DTM heights of the
    window's cells (r1-r0, c1-c0) on the ortho grid (m, ellipsoidal, NaN = none);
    ``method`` in ``METHODS``, ``resampling`` bilinear/bicubic (indirect only);
    ``stats``: optional dict of counters (nodes, lattice_cells, checks, cells_exact,
    pixels_exact, hidden_cells, cells) and of this thread's CPU seconds (map_cpu_s,
    visibility_cpu_s, resample_cpu_s: crop, read and remap or IDW). Windows are
    independent: :func:`ortho_model` loops over them and any executor may run them as
    tasks."""
    data = source.empty((r1 - r0, c1 - c0))
    valid = np.zeros(data.shape[:2], bool)
    stats = {} if stats is None else stats
    if not np.isfinite(H).any():
        return data, valid
    t0 = time.thread_time()
    lines, samples = geom.indirect_map(c0, c1, r0, r1, H, stats)
    valid = geom.valid(lines, samples)
    t1 = time.thread_time()
    _add(stats, "map_cpu_s", t1 - t0)
    if not valid.any():
        return data, valid
    hid = geom.hidden(lines, samples, c0, c1, r0, r1, H, valid)
    t2 = time.thread_time()
    _add(stats, "visibility_cpu_s", t2 - t1)
    if method == "indirect":
        data = _indirect_tile(geom, source, lines, samples, valid, _CV_INTERP[resampling])
    else:
        data, got = _direct_tile(geom, source, lines, samples, valid, c0, c1, r0, r1, source.dtype)
        valid &= got
    _add(stats, "resample_cpu_s", time.thread_time() - t2)
    stats["hidden_cells"] = stats.get("hidden_cells", 0) + int((hid & valid).sum())
    valid &= ~hid
    stats["cells"] = stats.get("cells", 0) + int(valid.sum())
    data[~valid] = 0
    return data, valid


# --------------------------------------------------------------------------- product
def ortho_prechecks(mission, output, dtm, strip, channel, pixel_size, method, resampling):
    """The checks of threeline:ortho before any work (in-process and tiled runs): a DTM
    given and readable, the mission, strip, channel, output, PIXEL_SIZE, METHOD and
    RESAMPLING (:func:`.rectify.product_inputs`). Returns (mission, strip, strip definition)."""
    if not dtm:
        raise InputError("DTM: a raster of ellipsoidal heights is needed")
    m, strip, sdef = product_inputs(mission, output, strip, channel, pixel_size, method, METHODS, resampling)
    probe_dtm(dtm)
    return m, strip, sdef


def probe_dtm(path):
    """The DTM opens, has a CRS and a north-up or south-up geotransform (not rotated):
    the checks of :meth:`..geometry.terrain.Dem.open` without reading its pixels."""
    try:
        ds = gdal.Open(os.fspath(path))
    except RuntimeError as exc:
        raise InputError(f"DTM {path}: cannot open DEM: {str(exc).strip()}") from None
    if not ds.GetProjection():
        raise InputError(f"DTM {path}: DEM has no CRS")
    gt = ds.GetGeoTransform()
    if gt[2] != 0 or gt[4] != 0:
        raise InputError(f"DTM {path}: rotated geotransforms are not supported")


def ortho_setup(model, channel, dtm_path, crs, pixel_size=None, settings=None, grid=None):
    """The per-strip set-up of an ortho: ``(grid, geometry)``. The DTM must hold a valid
    height; ``pixel_size`` None: the nadir GSD at the DTM's mean height; ``grid`` None:
    the channel's footprint on the DTM (:func:`ortho_grid`)."""
    dem = open_dtm(dtm_path, model, channel, crs)
    if not np.isfinite(dem.array).any():
        raise InputError(f"DTM {dtm_path}: holds no valid height under strip {model.name}, channel {channel}")
    # a grid given (a section): the surface, and so the set-up, cut to it
    surface = terrain_surface(dem, model, channel, crs, grid=grid)
    if pixel_size is None:
        pixel_size = nadir_gsd(model, crs, float(np.nanmean(dem.array)))
    grid = grid or ortho_grid(model, channel, crs, surface, pixel_size)
    return grid, OrthoGeometry(model, channel, grid, crs, surface, settings or OrthoSettings())


def ortho_metadata(model, crs, grid, method, resampling, dtm_path, settings=None, strip=None, channel=None,
                   calibration=None):
    """The THREELINE_* metadata of an ortho (docs/formats.md, section 5, "Ortho image");
    the strip's items when ``strip`` is given."""
    st = settings or OrthoSettings()
    md = {"THREELINE_PRODUCT": "ortho", "THREELINE_METHOD": method, "THREELINE_PIXEL_SIZE": f"{grid.pixel_size:.6f}",
          "THREELINE_DTM": os.path.basename(os.fspath(dtm_path)),
          "THREELINE_NADIR_TRACK": nadir_track_wkt(model, crs, st.track_vertices)}
    if method == "indirect":
        md["THREELINE_RESAMPLING"] = resampling
    if strip is not None:
        md.update(_strip_metadata(strip, channel, calibration))
    return md


def _strip_metadata(strip, channel, calibration):
    return {"THREELINE_STRIP": strip, "THREELINE_CHANNEL": channel,
            "THREELINE_CALIBRATION": calibration_label(calibration)}


def ortho_model(model, channel, image_path, dtm_path, crs, output, pixel_size=None, method="indirect",
                resampling="bilinear", metadata=None, settings=None, progress=None, grid=None, bands="all"):
    """Write the ortho image of ``channel`` of the strip ``model`` on the DTM ``dtm_path``
    to ``output`` (GeoTIFF: the channel image's ``bands``, 1-based or "all", in its data
    type, then an alpha band; the tiles resample all of them at once). ``grid``: an
    :class:`OrthoGrid` to use instead of the channel's whole footprint (a section, the
    benchmark). The tiles run on :func:`..parallel.ordered_imap` (numpy, OpenCV and
    GDAL release the GIL) and are written in order as the workers go on. Returns a summary dict."""
    progress = Progress.wrap(progress)
    st = settings or OrthoSettings()
    check_method(method, METHODS, resampling)
    t_start, c_start = time.perf_counter(), time.process_time()
    source = SourceLines.of_channel(image_path, model, channel, bands)
    prep, work = progress.split(1, 20)
    prep.set(0.0, "ortho: DTM and geometry")
    grid, geom = ortho_setup(model, channel, dtm_path, crs, pixel_size, st, grid)
    md = ortho_metadata(model, crs, grid, method, resampling, dtm_path, st)
    md.update(metadata or {})
    stats = {"hidden_cells": 0, "cells": 0}
    tmp = tempfile.mkdtemp(prefix="threeline_ortho_")
    try:
        dtm_grid = DtmOnGrid(dtm_path, grid, crs, tmp)
        prep.set(1.0)
        stats["setup_s"], stats["setup_cpu_s"] = time.perf_counter() - t_start, time.process_time() - c_start
        T = max(512, st.tile // 512 * 512)
        tiles = [(c, min(grid.cols, c + T), r, min(grid.rows, r + T))
                 for r in range(0, grid.rows, T) for c in range(0, grid.cols, T)]

        def window(task):
            (c0, c1, r0, r1), H = task
            tile_stats = {}
            if H is None:
                t = time.thread_time()
                H = dtm_grid.heights(c0, c1, r0, r1)
                tile_stats["dtm_cpu_s"] = time.thread_time() - t
            return ortho_window(geom, source, H, c0, c1, r0, r1, method, resampling, tile_stats) + (tile_stats,)

        # a shared GDAL dataset is read in this thread (as the tiles are queued), the
        # per-window heights in the workers
        tasks = ((t, None if dtm_grid.per_window else dtm_grid.heights(*t)) for t in tiles)
        # one BLAS thread: the workers are the parallelism (OpenBLAS's own threads spun
        # on the small products of the lattice, ~20 % of the process CPU)
        with blas_threads(1), GeoTiffWriter(output, grid.cols, grid.rows, grid.geotransform, crs.wkt(),
                                            source.dtype, bands=len(source.bands), alpha=True, metadata=md,
                                            zlevel=st.zlevel, band_descriptions=source.descriptions()) as writer:
            results = ordered_imap(window, tasks)
            try:
                for ((c0, _, r0, _), (data, valid, tile_stats)), _ in work.steps(zip(tiles, results), "ortho tiles",
                                                                                  total=len(tiles)):
                    for k, v in tile_stats.items():
                        stats[k] = stats.get(k, 0) + v
                    if valid.any():
                        writer.write(bands_first(data), c0, r0, alpha=valid)
            finally:
                results.close()
            progress.text("ortho: overviews")
        dtm_grid.close()
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
    seconds = time.perf_counter() - t_start
    n = grid.cols * grid.rows
    return {"cols": grid.cols, "rows": grid.rows, "pixel_size_m": grid.pixel_size, "seconds": seconds,
            "mpixel_per_s": n / seconds / 1e6, "method": method, "bands": len(source.bands), **stats}


def ortho(mission, output, dtm, strip=None, channel="nadir", calibration=None, pixel_size=None, method="indirect",
          resampling="bilinear", trajectories=None, ins_grade="navigation", settings=None, progress=None):
    """threeline:ortho: ``channel`` of ``strip`` (default the first) of a mission (path or
    loaded Mission) on the DTM ``dtm`` with pixels of ``pixel_size`` m (default the
    nadir GSD at the DTM's mean height), written to ``output``."""
    from ..ins.orientation import strip_models
    progress = Progress.wrap(progress)
    m, strip, sdef = ortho_prechecks(mission, output, dtm, strip, channel, pixel_size, method, resampling)
    channel = sdef.camera.resolve_channel(channel)       # a view (nadir) names the camera's channel
    warning = dem_datum_warning(dtm, m.ground_points, m.crs, "DTM", "the ortho is computed on the DTM as given")
    if warning:
        progress.warning(warning)
    orient, rest = progress.split(1, 10)
    orient.set(0.0, "orientation of the strip")
    model = strip_models(m, calibration, trajectories, ins_grade=ins_grade, names=[strip], progress=orient)[strip]
    orient.set(1.0)
    summary = ortho_model(model, channel, sdef.images[channel], dtm, m.mission_crs(), output, pixel_size, method,
                          resampling, _strip_metadata(strip, channel, calibration), settings, rest)
    if summary["bands"] > 1:
        progress.info(f"{sdef.images[channel]}: its {summary['bands']} bands resampled (bands 1 .. "
                      f"{summary['bands']} of the ortho, then the alpha band)")
    summary.update(strip=strip, channel=channel, output=os.fspath(output))
    progress.info(f"ortho {summary['cols']} x {summary['rows']} px of {summary['pixel_size_m']:.3f} m, "
                  f"{summary['hidden_cells']} hidden cells masked, {summary['seconds']:.1f} s")
    return summary


__all__ = ["OrthoGrid", "OrthoSettings", "ortho", "ortho_grid", "ortho_metadata", "ortho_model",
           "ortho_prechecks", "ortho_setup", "ortho_window"]
