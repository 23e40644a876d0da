"""Rectification of one channel of a strip onto a horizontal plane (reference paper, 4.1).

The plane is the surface of constant ellipsoidal height ``h = HEIGHT`` (docs/formats.md, section 5,
docs/conventions.md), the grid the strip's flight-aligned grid
(:mod:`.rectified_grid`). Two methods:

``indirect`` (default): every output pixel's plane point is brought back into the strip
by ground-to-image (paper section 4.2, :func:`..geometry.projection.ground_to_image`)
on a coarse lattice of nodes (``step_cols`` along track, ``step_rows`` across), the
node solutions are interpolated to every pixel by tensor-product cubic B-splines, and
the image is resampled by ``cv2.remap`` (bilinear or bicubic). The interpolation is
checked against the exact solution at the centre of every lattice cell, and at the
centre column of its first and last rows where the centre's error or the along-track
spline's estimated error is not small (``EDGE_CENTRE``, ``EDGE_SPLINE``); a cell off
by more than ``tolerance_px`` at a check, or that touches a node without a clean
solution (a strip end, a fold), is solved exactly pixel by pixel; a group of failing
cells with clean nodes away from folds (motion rougher than the step) is interpolated
again on a 4x finer along-track lattice instead; cells near a butt joint of the
detector arrays (the map jumps there) take, pixel by pixel, the interpolated map of
the piece of the detector table their detectors lie on (docs/rectify.md). Where the scan lines
fold back (pitch rate > V/H, docs/formats.md, section 4), detected from the channel's footprint
moving backwards, the points are searched for in the window of lines around the fold
and the first image in time is taken (flag DOUBLE), like ground_to_image without a
prediction; the pixels of the fold cells all at once by the same search vectorized
over lattice cells (:meth:`ChannelGeometry.fold_pixels`).

``direct`` (the paper's): every pixel of the channel is projected with its scan line's
pose onto the plane (:func:`..geometry.projection.image_to_ground` with
:class:`..geometry.terrain.EllipsoidalHeightSurface`) and the irregular points are
gridded by inverse-distance weighting (power 2) of the ``idw_neighbours`` nearest
within ``idw_radius_px`` output pixels (scipy cKDTree); several scan lines imaging one
cell (folds) all contribute.

Both work in bands of output columns (along track) written block-wise by
:class:`..io.raster_io.GeoTiffWriter`; the source lines a band needs are read once
through a sliding line cache, so memory stays bounded whatever the strip length and
OpenCV's 32767-row limit is never reached (remap works on crops of the source).
The geometry uses the sensor model only through :func:`..ins.orientation.strip_models`
and :mod:`..geometry.projection`; line poses are tabulated once (:class:`..geometry.pose_table.PoseTable`).
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import hashlib
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
from osgeo import gdal
from scipy import ndimage
from scipy.interpolate import BSpline, make_interp_spline
from scipy.spatial import cKDTree

from ..errors import InputError, OutputError
from ..geometry.pose_table import PoseTable
from ..geometry.projection import DOUBLE, along_track_offset, ground_to_image, image_to_ground, is_touch
from ..geometry.roots import illinois
from ..geometry.terrain import EllipsoidalHeightSurface
from ..io.raster_io import GeoTiffWriter
from ..parallel import workers
from ..progress import Progress
from .rectified_grid import PlaneLattice, RectifiedGrid, rectified_grid, strip_track

gdal.UseExceptions()

METHODS = ("indirect", "direct")
RESAMPLINGS = ("bilinear", "bicubic")
_CV_INTERP = {"bilinear": cv2.INTER_LINEAR, "bicubic": cv2.INTER_CUBIC}
# the cells also checked at their first and last rows (indirect_map32): those whose
# centre is off by more than EDGE_CENTRE of the tolerance, or whose along-track spline
# errs by an estimated EDGE_SPLINE of it at their node rows (the mini and dpa strips:
# a quarter of the cells, every cell whose row edges exceed the tolerance but 1 %
# of them, off by at most 0.015 px at 0.02, docs/rectify.md)
EDGE_CENTRE = 0.05
EDGE_SPLINE = 0.25


@dataclasses.dataclass
class RectifySettings:
    """Tuning of the rectification (defaults meet 0.02 px RMS / 0.05 px max)."""

    step_cols: int | None = None  # node spacing along track (px); None: from the motion (smoothness of the footprint)
    step_rows: int | None = None  # node spacing across track (px); None: from the camera/plane geometry
    tolerance_px: float = 0.02    # max interpolation error accepted at a cell's checks
    band_cols: int = 1024         # output columns per band (multiple of 512)
    window_rows: int = 2048       # output rows per piece of work inside a band
    idw_radius_px: float = 1.5
    idw_neighbours: int = 8
    idw_tile: int = 512


# --------------------------------------------------------------------------- CPU phases
_PHASE = threading.local()
_PHASE_LOCK = threading.Lock()


@contextlib.contextmanager
def _phase(stats, name):
    """Charge this thread's CPU time (``time.thread_time``) inside the block to
    ``stats["cpu_<name>"]``, exclusive of nested phases (a phase inside another is
    subtracted from it): the per-phase breakdown of the bench. No-op without ``stats``."""
    if stats is None:
        yield
        return
    stack = _PHASE.__dict__.setdefault("stack", [])

    def charge(now):
        if stack:
            with _PHASE_LOCK:
                key = "cpu_" + stack[-1]
                stats[key] = stats.get(key, 0.0) + now - _PHASE.mark
        _PHASE.mark = now

    charge(time.thread_time())
    stack.append(name)
    try:
        yield
    finally:
        charge(time.thread_time())
        stack.pop()


def _count(stats, **counts):
    """Add ``counts`` to the counters of ``stats`` (shared by the window threads)."""
    if stats is not None:
        with _PHASE_LOCK:
            for k, v in counts.items():
                stats[k] = stats.get(k, 0) + v


# --------------------------------------------------------------------------- geometry
class _Window:
    """Lines l0 .. l1 of a pose table as a strip of their own (for a local search)."""

    def __init__(self, table, l0, l1):
        self.table, self.l0 = table, float(l0)
        self.camera, self.frame = table.camera, table.frame
        self.n_lines = int(l1 - l0 + 1)

    def pose(self, lines):
        return self.table.pose(np.asarray(lines, float) + self.l0)


class _CameraView:
    """A pose table seen through another camera (the same poses and lines)."""

    def __init__(self, table, camera):
        self.table, self.camera = table, camera
        self.frame, self.n_lines = table.frame, table.n_lines

    def pose(self, lines):
        return self.table.pose(lines)


def _piece_camera(camera, channel, a, b):
    """``camera`` whose ``channel`` has the rows a .. b of its detector table, extended
    linearly beyond them (the end segments) to all its detectors."""
    t = channel.table
    k = np.arange(channel.detectors, dtype=float)[:, None]
    ext = np.where(k < a, t[a] + (k - a) * (t[a + 1] - t[a]), np.where(k > b, t[b] + (k - b) * (t[b] - t[b - 1]), t))
    chans = dict(camera.channels)
    chans[channel.name] = dataclasses.replace(channel, table=ext)
    return dataclasses.replace(camera, channels=chans)


def detector_joints(channel, jump=0.01):
    """Fractional detector positions (k + 0.5) where the channel's detector table jumps
    (the butt joint of two arrays): the focal-plane step between neighbours differs
    from the median step by more than ``jump`` pixels, so the map is discontinuous."""
    if channel.table is None:
        return np.zeros(0)
    d = np.diff(channel.table, axis=0)
    med = np.median(d, axis=0)
    pix = max(abs(float(med[1])), 1e-9)
    return np.flatnonzero(np.abs(d - med).max(axis=1) > jump * pix) + 0.5


def joint_piece_ranges(joints, detectors):
    """``[(first, last, a, b)]`` of the pieces of a detector table between its butt
    ``joints`` (:func:`detector_joints`): the arrays and the two-detector segments that
    bridge each joint, rows a .. b of the table; first .. last the detector range the
    piece's table is the channel's on (the outer pieces open-ended: -inf, inf)."""
    k = np.floor(joints).astype(int)
    breaks = np.unique(np.concatenate([[0, detectors - 1], k, k + 1]))
    n = breaks.size - 1
    return [(-np.inf if i == 0 else float(a), np.inf if i == n - 1 else float(b), int(a), int(b))
            for i, (a, b) in enumerate(zip(breaks[:-1], breaks[1:]))]


def lattice_step(grid, cell_m=100.0):
    """Pixels between the exact (OSR) nodes of the :class:`PlaneLattice` of ``grid``: cells of
    at most ``cell_m`` (bilinear error ~ s^2 / (8 R) = 2e-4 m at 100 m), 8 to 128 px (dpa's
    0.25 m pixels: 128 px = 32 m, 2e-5 m; a 32-px lattice cost 650 000 OSR points there)."""
    return int(np.clip(np.floor(cell_m / grid.pixel_size), 8, 128))


class ChannelGeometry:
    """Back-projection of plane points of ``grid`` into ``channel`` of a strip.

    Holds the pose table, the plane lattice, a line predictor (the channel's footprint
    on the plane, line by line, at a few detectors) and the fold intervals.
    """

    def __init__(self, model, channel, grid: RectifiedGrid, crs, lattice=None, n_tracks=5, table=None):
        self.model, self.channel, self.grid = model, channel, grid
        self.n_lines = model.n_lines
        self.margin_lines = 48.0
        self.detectors = model.camera.channel(channel).detectors
        self.table = table or PoseTable(model)
        self.lattice = lattice or PlaneLattice(grid, crs, step=lattice_step(grid))
        self.surface = EllipsoidalHeightSurface(grid.plane_h, model.frame)
        self.joints = detector_joints(model.camera.channel(channel))
        self._footprint_tracks(crs, n_tracks)
        self._step = {}

    def joint_pieces(self):
        """``[(first, last, geometry)]``: the pieces of the channel's detector table
        between its butt joints (the arrays, and the segment of two detectors that bridges
        each joint), each as this geometry with the table of that piece extended linearly
        beyond its ends (a smooth camera: no joint, the same lattice, tracks and folds).
        Inside ``first`` .. ``last`` (detectors; the outer pieces open-ended) a piece's
        table is the channel's, so are its roots. Built once."""
        if getattr(self, "_pieces", None) is None:
            ch = self.model.camera.channel(self.channel)
            self._pieces = []
            for first, last, a, b in joint_piece_ranges(self.joints, self.detectors):
                g = copy.copy(self)
                g.joints, g._pieces, g._step = np.zeros(0), [], self._step
                g.table = _CameraView(self.table, _piece_camera(self.model.camera, ch, a, b))
                self._pieces.append((first, last, g))
        return self._pieces

    def step_cols(self, tolerance_px):
        if tolerance_px not in self._step:
            self._step[tolerance_px] = self.node_step(tolerance_px)
        return self._step[tolerance_px]

    def step_rows(self, tolerance_px):
        key = ("rows", tolerance_px)
        if key not in self._step:
            self._step[key] = self.row_step(tolerance_px)
        return self._step[key]

    def row_step(self, tolerance_px, steps=(128, 96, 64, 48, 32, 24, 16), skip_joints=False):
        """The largest across-track node spacing (px) at which a cubic spline through the
        exact solutions of every row of a few grid columns (away from folds) reproduces
        them to ``tolerance_px`` / 2 (99th percentile, as :meth:`node_step`): across
        track the map follows only the camera's distortion and the perspective of the
        plane, far smoother than the motion. Discontinuities (the butt joint of two
        arrays in a detector table) are left to the cell check. The steps between the
        powers of two: the error grows as the step^4, so 64 can fail where 48 passes
        (dpa: 0.0077 px at 48 where 64 gives 0.018, 32 0.005; 48 has 2/3 of 32's nodes and
        cells for the same map error, bench/RESULTS.md). ``skip_joints``: the rows whose
        sample lies within three steps (in samples) of a joint are left out of the error
        (for a caller that maps the pieces between the joints apart, as the ortho does)."""
        cand = [c for c in np.linspace(0.2, 0.8, 7) * (self.grid.cols - 1) if not self.in_fold([c])[0]][::2]
        rows = np.arange(self.grid.rows, dtype=float)
        runs = []
        for c in cand[:3]:
            lines, samples, double = self.solve(np.full(rows.size, c), rows)
            ok = self.valid(lines, samples) & ~double
            if ok.sum() > 64:
                k = np.flatnonzero(ok)
                runs.append((k[0], k[-1], lines, samples))
        for s in steps:
            worst = 0.0
            for ia, ib, lines, samples in runs:
                if ib - ia < 8 * s:
                    worst = np.inf
                    break
                idx = np.arange(ia, ib + 1, s)
                seg = np.arange(idx[0], idx[-1] + 1)
                keep = np.ones(seg.size, bool)
                if skip_joints and self.joints.size:
                    reach = 3.0 * s * np.nanmedian(np.abs(np.diff(samples[seg]))) + 4.0
                    keep = ~(np.abs(samples[seg][:, None] - self.joints[None, :]) <= reach).any(axis=1)
                for v in (lines, samples):
                    fit = make_interp_spline(rows[idx], v[idx], k=3)(rows[seg])
                    worst = max(worst, float(np.nanpercentile(np.abs(fit - v[seg])[keep], 99)))
            if runs and worst <= 0.5 * tolerance_px:
                return s
        return 16            # rough across track too (turbulent flights): the cell check decides

    def _footprint_tracks(self, crs, n_tracks, fold_min_px=0.05, fold_pad_px=20.0):
        """(col, row) on the grid of every line at ``n_tracks`` detectors: the line
        predictor and the folds (lines whose footprint moves backwards by more than
        ``fold_min_px``; smaller ones are left to the cell check)."""
        step = 1 if self.n_lines <= 20000 else 2
        L = np.arange(-16, self.n_lines + 16, step, dtype=float)
        S = np.linspace(0, self.detectors - 1, n_tracks)
        LL, SS = np.meshgrid(L, S)
        X, ok = image_to_ground(self.table, self.channel, LL.ravel(), SS.ravel(), self.surface)
        x = crs.m_to_crs(X)
        a, b = self.grid.pixel(x[:, 0], x[:, 1])
        self.track_lines = L
        self.track_a = a.reshape(LL.shape) - 0.5          # pixel index coordinates
        self.track_b = b.reshape(LL.shape) - 0.5
        self.track_a_mono = np.maximum.accumulate(self.track_a, axis=1)
        folds = []
        for k in range(n_tracks):
            back = self.track_a[k] < self.track_a_mono[k] - 1e-6
            if not back.any():
                continue
            idx = np.flatnonzero(back)
            runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
            for r in runs:
                i0, i1 = r[0] - 1, r[-1]
                a_lo, a_hi = self.track_a[k, i0:i1 + 1].min(), self.track_a_mono[k, i1]
                if a_hi - a_lo > fold_min_px:
                    folds.append((a_lo, a_hi))
        # merged along-track intervals (grid columns) imaged more than once, widened
        # for the across-track variation of the fold and the lattice
        self.fold_extents = folds
        self.folds = _merge([(lo - fold_pad_px, hi + fold_pad_px) for lo, hi in folds])
        self.fold_windows = []
        for lo, hi in self.folds:
            inside = (self.track_a >= lo - 8) & (self.track_a <= hi + 8)
            ls = self.track_lines[inside.any(axis=0)]
            self.fold_windows.append((lo, hi, ls.min() - 8, ls.max() + 8))

    def node_step(self, tolerance_px, steps=(32, 16, 8, 4, 2, 1)):
        """The largest along-track node spacing (px) at which a cubic spline through the
        footprint tracks (grid position of every line, at a few detectors) reproduces
        them to ``tolerance_px`` / 2 (99th percentile; folds are solved apart): the
        attitude motion, not the strip's size, sets how fine the lattice must be. The
        steps are grid pixels (~lines); strips of more than 20000 lines are tracked
        every 2 lines, so the index stride is the step over the tracks' spacing (it was
        the step itself there: half the spacing the motion allows on a full dpa strip)."""
        L = self.track_lines
        dl = float(L[1] - L[0]) if L.size > 1 else 1.0
        for s in steps:
            stride = max(1, int(round(s / dl)))
            if L.size < 8 * stride:
                continue
            idx = np.arange(0, L.size, stride)
            inner = (L >= L[idx[0]]) & (L <= L[idx[-1]])
            err = []
            for tr in (self.track_a, self.track_b):
                fit = make_interp_spline(L[idx], tr[:, idx], k=3, axis=1)(L[inner])
                err.append(np.abs(fit - tr[:, inner]))
            e = np.max(err, axis=0)
            e = e[:, ~self.in_fold(self.track_a_mono[0, inner] + 0.0)] if self.folds else e
            if e.size == 0 or np.percentile(e, 99) <= 0.5 * tolerance_px:
                return s
        return 1

    def predict_lines(self, cols, rows):
        """Approximate line (a few lines off at most) of pixel centres (cols, rows).
        The tracks' lines and rows at each distinct column once (a lattice has a few
        node columns for thousands of nodes)."""
        cols, rows = np.ravel(cols).astype(float), np.ravel(rows).astype(float)
        uc, inv = np.unique(cols, return_inverse=True)
        G, B = self._tracks_at(uc)
        G, B = G[inv.ravel()], B[inv.ravel()]
        K = G.shape[1]
        if B[0, -1] < B[0, 0]:
            G, B = G[:, ::-1], B[:, ::-1]
        j = np.clip(np.sum(B < rows[:, None], axis=1) - 1, 0, K - 2)
        n = np.arange(cols.size)
        b0, b1 = B[n, j], B[n, j + 1]
        w = np.where(b1 != b0, (rows - b0) / np.where(b1 != b0, b1 - b0, 1.0), 0.0)
        return G[n, j] + w * (G[n, j + 1] - G[n, j])

    def _tracks_at(self, cols):
        """(G, B) (cols, tracks): the line at which each footprint track reaches the
        grid columns ``cols`` (monotonic envelope, extrapolated beyond the strip's
        ends) and the track's grid row there."""
        K = self.track_a.shape[0]
        G = np.empty((cols.size, K))
        B = np.empty((cols.size, K))
        L = self.track_lines
        for k in range(K):
            a = self.track_a_mono[k]
            G[:, k] = np.interp(cols, a, L)
            # beyond the strip's ends: linear extrapolation (the mean rate of the first /
            # last 16 lines), so that points far outside are recognised as such
            lo, hi = cols < a[0], cols > a[-1]
            if lo.any():
                G[lo, k] = L[0] + (cols[lo] - a[0]) * (L[16] - L[0]) / max(a[16] - a[0], 1e-6)
            if hi.any():
                G[hi, k] = L[-1] + (cols[hi] - a[-1]) * (L[-1] - L[-17]) / max(a[-1] - a[-17], 1e-6)
            B[:, k] = np.interp(G[:, k], self.track_lines, self.track_b[k])
        return G, B

    def in_fold(self, cols, pad=0.0):
        """True at the grid columns inside a fold interval widened by ``pad`` px."""
        cols = np.ravel(cols).astype(float)
        m = np.zeros(cols.size, bool)
        for lo, hi in self.folds:
            m |= (cols >= lo - pad) & (cols <= hi + pad)
        return m

    def solve(self, cols, rows, guess=None, pixels=True, stats=None):
        """Exact (lines, samples, double) of pixel centres (cols, rows) (flattened):
        Newton from ``guess`` (default the predictor), in folds the vectorized fold
        search (:meth:`fold_pixels`: the window search's roots and double images) and
        the window search for what it leaves (``pixels`` False: the window search for
        all of them; ``stats``: counts them as pixels_fold, those left to the window
        search as pixels_fold_search, all points of the window search as points_search; CPU
        of the searches as cpu_fold, cpu_search). NaN where there is no solution."""
        cols, rows = np.ravel(cols), np.ravel(rows)
        X = self.lattice.points(cols, rows)
        guess = np.full(cols.size, np.nan) if guess is None else np.ravel(guess).astype(float)
        unknown = ~np.isfinite(guess)
        if unknown.any():
            guess[unknown] = self.predict_lines(cols[unknown], rows[unknown])
        lines = np.full(cols.size, np.nan)
        samples = np.full(cols.size, np.nan)
        double = np.zeros(cols.size, bool)
        fold = self.in_fold(cols)
        # points predicted far outside the strip's lines need no solution (their pixels
        # are empty; the lattice extrapolates there) and would only stall the iteration
        hopeless = self.hopeless(guess)
        plain = np.flatnonzero(~fold & np.isfinite(guess) & ~hopeless)
        def newton(k, start):
            # Newton stops after a step below 1e-6 line: superlinear, the error left is far
            # smaller (the maps are float32, ~1e-4 px); returns the points not converged
            l, s, f = ground_to_image(self.table, self.channel, X[k], line_guess=start, search=False,
                                      max_iter=15, tol_lines=1e-6)
            good = (f & ~1) == 0                  # OUTSIDE is fine: the mask comes later
            lines[k[good]], samples[k[good]] = l[good], s[good]
            return k[~good]

        if plain.size:
            # a caller's guess far off (an interpolated map where the lines crowd without
            # folding: 8 lines off on the mini strip) can leave Newton unconverged where
            # the predictor's start converges: those again from the predictor
            again = newton(plain, guess[plain])
            again = again[~unknown[again]]
            if again.size:
                newton(again, self.predict_lines(cols[again], rows[again]))
                _count(stats, points_guess_failed=int(again.size))
        for lo, hi, l0, l1 in self.fold_windows:
            k = np.flatnonzero(fold & (cols >= lo) & (cols <= hi))
            if not k.size:
                continue
            if pixels:
                with _phase(stats, "fold"):
                    fl, fs, fd, done = self.fold_pixels(cols[k], rows[k], X[k], l0, l1)
                lines[k], samples[k], double[k] = fl, fs, fd
                _count(stats, pixels_fold=k.size, pixels_fold_search=int((~done).sum()))
                k = k[~done]
                if not k.size:
                    continue
            with _phase(stats, "search"):
                lines[k], samples[k], double[k] = self.window_search(X[k], l0, l1, cols[k], rows[k])
            _count(stats, points_search=k.size)
        return lines, samples, double

    def check(self, cols, rows, lines, stats=None, h=0.01, max_step=0.25):
        """(lines, samples, double) of pixel centres (cols, rows) (flattened) near their
        interpolated ``lines``, for the checks of an interpolation (only the error of the
        interpolation is taken from them): away from folds one secant step of the
        along-track offset from the interpolated line (its values there and ``h`` lines
        on; the sample moved with it), kept where the step is at most ``max_step`` lines.
        Two evaluations instead of a Newton solution's six or more; the offset is linear
        in the line to a few percent over a line (the pose table's slope changes at each
        tabulated line), so the error found is the interpolation's to a few percent of
        it (dpa: 5e-4 px at 0.02 px). The others (folds, where the first root in time is
        needed; longer steps; no value) by :meth:`solve`."""
        cols, rows = np.ravel(cols).astype(float), np.ravel(rows).astype(float)
        g = np.ravel(lines).astype(float)
        out_l, out_s, out_d = np.full(cols.size, np.nan), np.full(cols.size, np.nan), np.zeros(cols.size, bool)
        done = np.zeros(cols.size, bool)
        k = np.flatnonzero(np.isfinite(g) & ~self.in_fold(cols) & ~self.hopeless(g))
        if k.size:
            X = self.lattice.points(cols[k], rows[k])
            f0, s0 = along_track_offset(self.table, self.channel, g[k], X)
            f1, s1 = along_track_offset(self.table, self.channel, g[k] + h, X)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = f0 * h / (f0 - f1)
            ok = np.isfinite(t) & (np.abs(t) <= max_step) & np.isfinite(s0) & np.isfinite(s1)
            out_l[k[ok]] = g[k[ok]] + t[ok]
            out_s[k[ok]] = s0[ok] + t[ok] * (s1[ok] - s0[ok]) / h
            done[k[ok]] = True
        rest = np.flatnonzero(~done)
        if rest.size:
            out_l[rest], out_s[rest], out_d[rest] = self.solve(cols[rest], rows[rest], guess=g[rest], stats=stats)
        return out_l, out_s, out_d

    def window_search(self, X, l0, l1, cols=None, rows=None, group_lines=64):
        """(lines, samples, double) of the plane points X (N,3) by ground_to_image over
        the lines l0 .. l1 of a fold window, bracketed at every line (a coarser search
        misses close pairs of roots and takes a later image for the first one): the
        first root in time, DOUBLE where there are several. NaN where none.

        With the points' pixel centres (``cols``, ``rows``) each point is searched only
        in the lines of the window whose footprint passes near it
        (:meth:`crossing_lines`: every root lies there), the points grouped by their
        line range (to ``group_lines``), so a point costs the lines that can image it
        rather than the whole window (944 lines on dpa: its columns are crossed by
        different detectors at different lines)."""
        if cols is None:
            return self._search_lines(X, l0, l1)
        la, lb = self.crossing_lines(cols, rows, l0, l1)
        n = X.shape[0]
        lines, samples, double = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, bool)
        some = np.flatnonzero(lb >= la)                  # the others: no line comes near
        key = np.stack([np.floor(la[some] / group_lines), np.ceil(lb[some] / group_lines)], 1)
        groups, inv = np.unique(key, axis=0, return_inverse=True)
        for g, (ga, gb) in enumerate(groups):
            k = some[inv.ravel() == g]
            lines[k], samples[k], double[k] = self._search_lines(X[k], max(l0, ga * group_lines),
                                                                 min(l1, gb * group_lines))
        return lines, samples, double

    def _search_lines(self, X, l0, l1):
        win = _Window(self.table, l0, l1)
        l, s, f = ground_to_image(win, self.channel, X, coarse_step=1.0)
        good = np.isfinite(l) & ((f & ~(1 | DOUBLE)) == 0)
        return (np.where(good, l + win.l0, np.nan), np.where(good, s, np.nan), (f & DOUBLE) != 0)

    def crossing_lines(self, cols, rows, l0, l1, margin_px=32.0, chunk=2_000_000):
        """First and last line (``la``, ``lb``; la > lb: none) of l0 .. l1 between which
        lie all the lines whose footprint on the plane passes within ``margin_px`` of the
        pixel centres (cols, rows). The footprint's column at each row comes from the
        footprint tracks (:meth:`_footprint_tracks`, linear across track between the
        tracked detectors, the end segments extended); per row its running maximum
        (from the first line) and running minimum (from the last) are monotonic, so
        the first line that can reach ``col - margin`` and the last that can reach
        ``col + margin`` are binary searches. A root of the along-track offset needs the
        footprint at the point, so all roots of l0 .. l1 lie in [la, lb]; the margin
        covers the footprint's curvature between the tracked detectors (a fraction of a
        pixel for a line's image on a plane; the camera's distortion) and the motion
        between tabulated lines."""
        L = self.track_lines
        j = np.flatnonzero((L >= l0 - 2) & (L <= l1 + 2))
        A, B = self.track_a[:, j], self.track_b[:, j]            # (tracks, lines)
        if B[0].mean() > B[-1].mean():
            A, B = A[::-1], B[::-1]
        # rows to 4-px bins: across 2 rows the footprint's column moves < 1 px (its skew
        # to the grid columns is the crab angle), far inside the margin
        ru, inv = np.unique(np.round(rows / 4.0) * 4.0, return_inverse=True)
        inv = inv.ravel()
        lo_env, hi_env = np.empty((ru.size, j.size)), np.empty((ru.size, j.size))
        step = max(1, chunk // max(j.size * B.shape[0], 1))
        for a in range(0, ru.size, step):
            r = ru[a:a + step, None]
            # the track segment (pair of tracked detectors) of each row, per line
            k = np.clip((B[None] < r[:, :, None]).sum(axis=1) - 1, 0, B.shape[0] - 2)   # (rows, lines)
            li = np.arange(j.size)[None]
            b0, b1, a0, a1 = B[k, li], B[k + 1, li], A[k, li], A[k + 1, li]
            with np.errstate(divide="ignore", invalid="ignore"):
                col = a0 + (r - b0) * np.where(b1 != b0, (a1 - a0) / (b1 - b0), 0.0)
            lo_env[a:a + step] = np.maximum.accumulate(col, axis=1)
            hi_env[a:a + step] = np.minimum.accumulate(col[:, ::-1], axis=1)[:, ::-1]
        # the rows' envelopes one after the other in one sorted array (offset per row)
        span = 4.0 * (np.abs(np.concatenate([lo_env.ravel(), hi_env.ravel(), cols])).max() + margin_px + 1.0)
        off = np.arange(ru.size)[:, None] * span
        first = np.searchsorted((lo_env + off).ravel(), cols - margin_px + inv * span) - inv * j.size
        last = np.searchsorted((hi_env + off).ravel(), cols + margin_px + inv * span, side="right") - 1 \
            - inv * j.size
        none = (first >= j.size) | (last < 0) | (first > last)
        la = L[j[np.clip(first, 0, j.size - 1)]]
        lb = L[j[np.clip(last, 0, j.size - 1)]]
        dl = float(L[1] - L[0]) if L.size > 1 else 1.0
        la, lb = np.maximum(l0, la - 2 * dl - 2), np.minimum(l1, lb + 2 * dl + 2)
        return np.where(none, np.inf, la), np.where(none, -np.inf, lb)

    def fold_pixels(self, cols, rows, X, l0, l1, cell_px=None, eps_px=0.1, chunk=400_000):
        """The roots of :meth:`window_search` for many pixels (cols, rows) of one fold
        window (plane points X (N,3)), vectorized: ``(lines, samples, double, done)``,
        ``done`` False where the caller must run the window search itself.

        The along-track offset dx(l; X) (:func:`..geometry.projection.along_track_offset`,
        mm in the detector plane) is computed exactly at every line l of the window
        (the window search's bracketing lines) at the nodes of a ``cell_px`` lattice
        of the grid (``cell_px`` = (columns, rows); default 16 x 16 px, 16 x 128 in
        windows of more than 400 lines: the nodes cost lines / (columns x rows) per
        pixel, the intervals to test grow with the columns); at a pixel
        it is the bilinear interpolation of its cell's four nodes (the map of the plane
        into the focal plane is smooth: on the turbulent mini strip 0.0015 px off in a
        16 px cell, 0.006 px in a 32 px cell, ~0.02 px across the butt joint of the
        detector arrays), checked
        against the exact offset at every cell's centre. A line interval can bracket a
        root for a pixel of the cell only where the nodes' range, widened by
        ``eps_px``, holds 0 (a bilinear function takes its extremes at the corners);
        in those intervals the pixel's own signs are taken from the interpolation, or
        from the exact offset where |dx| < ``eps_px``, so every sign change of the
        window search is found: the first in time is the root taken (the others set
        DOUBLE, as does a touch, :meth:`_touches`), refined on the exact offset inside its
        bracket (:meth:`_root_in`).
        Cells whose centre check is off by more than eps_px / 2 are done again in
        cells a quarter as wide and high (down to 8 x 8 px); not done (the window search's):
        those that still fail, roots not converged to 1e-5 line inside their bracket."""
        n = cols.size
        lines, samples = np.full(n, np.nan), np.full(n, np.nan)
        double, done = np.zeros(n, bool), np.zeros(n, bool)
        L = np.arange(np.floor(l0) - 1, np.ceil(l1) + 2)     # the window search's lines
        X0, Rm = self.table.pose(L)
        eps = eps_px * self.model.camera.pixel_size_mm
        gc, gr = (float(v) for v in (cell_px or ((16, 16) if L.size <= 400 else (16, 128))))
        ic, ir = np.floor(cols / gc).astype(np.int64), np.floor(rows / gr).astype(np.int64)
        # cells and their corner nodes by an integer key (row-major over the pixels' range)
        i0, j0 = ic.min(), ir.min()
        nr = int(ir.max() - j0) + 2
        key, cell_of = np.unique((ic - i0) * nr + (ir - j0), return_inverse=True)
        cell = np.stack([key // nr + i0, key % nr + j0], 1)
        ckey = key[:, None] + np.array([0, nr, 1, nr + 1])[None]     # (0,0) (1,0) (0,1) (1,1)
        nkey, node_of = np.unique(ckey.ravel(), return_inverse=True)
        node, node_of = np.stack([nkey // nr + i0, nkey % nr + j0], 1), node_of.reshape(-1, 4)
        D = self._dx_all_lines(self.lattice.points(node[:, 0] * gc, node[:, 1] * gr), X0, Rm)
        Dc = D[node_of]                                        # (cells, 4, lines)
        lo, hi = Dc.min(axis=1), Dc.max(axis=1)
        cand = (np.minimum(lo[:, :-1], lo[:, 1:]) <= eps) & (np.maximum(hi[:, :-1], hi[:, 1:]) >= -eps)
        cand &= np.isfinite(lo[:, :-1]) & np.isfinite(lo[:, 1:])
        # the interpolation checked at every cell's centre, at the ends of its candidate intervals
        kc, jc = np.nonzero(cand)
        ok_cell = np.ones(cell.shape[0], bool)
        if kc.size:
            kc, jc = np.concatenate([kc, kc]), np.concatenate([jc, jc + 1])
            Xc = self.lattice.points((cell[kc, 0] + 0.5) * gc, (cell[kc, 1] + 0.5) * gr)
            ex, _ = along_track_offset(self.table, self.channel, None, Xc, pose=(X0[jc], Rm[jc]))
            err = np.abs(ex - Dc[kc, :, jc].mean(axis=1))
            bad = np.zeros(cell.shape[0])
            np.maximum.at(bad, kc, np.where(np.isfinite(err), err, np.inf))
            ok_cell = bad <= 0.5 * eps
        ok_cell &= np.isfinite(Dc).all(axis=(1, 2))
        # per cell: the lines that end a candidate interval, in time order (padded to
        # the most any cell of the chunk has), and the bilinear coefficients there
        need = np.zeros((cell.shape[0], L.size), bool)
        need[:, :-1] |= cand
        need[:, 1:] |= cand
        # and the lines where the window search may find a touch (:func:`..geometry.
        # projection._bracket`: |dx| at a local minimum below half a pixel), with their
        # neighbours: |dx| may come below half a pixel there, and the offset is not
        # monotonic at all four nodes alike (a bilinear mix of offsets that all rise or
        # all fall from line j - 1 to j + 1 has no extremum at j)
        half = 0.5 * self.model.camera.pixel_size_mm
        rise = np.diff(Dc, axis=2) > 0                                 # (cells, 4, lines - 1)
        up, down = rise.all(axis=1), (~rise).all(axis=1)
        band = (lo[:, 1:-1] <= half + eps) & (hi[:, 1:-1] >= -(half + eps)) \
            & ~((up[:, :-1] & up[:, 1:]) | (down[:, :-1] & down[:, 1:]))
        need[:, 1:-1] |= band
        need[:, :-2] |= band
        need[:, 2:] |= band
        touch_cell = band.any(axis=1)
        todo = np.flatnonzero(ok_cell[cell_of])
        done[todo] = True
        per_cell = need.sum(axis=1)
        todo = todo[np.argsort(per_cell[cell_of[todo]], kind="stable")]   # similar widths together
        width = per_cell[cell_of[todo]]
        u, v = cols / gc - ic, rows / gr - ir
        a = 0
        while a < todo.size:
            b = min(todo.size, a + max(1, chunk // max(int(width[a]), 1)))
            if (b - a) * width[b - 1] > chunk:        # at most ``chunk`` (pixel, line) values
                b = a + max(1, chunk // int(width[b - 1]))
            kmax = int(width[b - 1])
            p, a = todo[a:b], b
            if kmax < 2:
                continue                              # no candidate interval: no root
            cells, inv = np.unique(cell_of[p], return_inverse=True)
            order = np.argsort(~need[cells], axis=1, kind="stable")[:, :kmax]
            nk = np.take_along_axis(need[cells], order, axis=1)          # real entries
            f = Dc[cells[:, None], :, order]                              # (cells, kmax, 4)
            c00, c10, c01, c11 = f[..., 0], f[..., 1], f[..., 2], f[..., 3]
            pu, pv = u[p][:, None], v[p][:, None]
            F = (c00[inv] + pu * (c10 - c00)[inv] + pv * (c01 - c00)[inv]
                 + (pu * pv) * (c11 - c10 - c01 + c00)[inv])             # (pixels, kmax)
            jl = order[inv]
            near = np.nonzero(~(np.abs(F) >= eps) & nk[inv])    # near zero the interpolation may err
            if near[0].size:
                F[near], _ = along_track_offset(self.table, self.channel, None, X[p[near[0]]],
                                                pose=(X0[jl[near]], Rm[jl[near]]))
            interval = nk[:, 1:] & (order[:, 1:] == order[:, :-1] + 1)
            interval &= np.take_along_axis(np.pad(cand[cells], ((0, 0), (0, 1))), order[:, :-1], axis=1)
            sg = np.sign(F)
            change = (sg[:, :-1] * sg[:, 1:] <= 0) & (sg[:, :-1] != 0) & interval[inv]
            change &= np.isfinite(F[:, :-1]) & np.isfinite(F[:, 1:])
            nroot = change.sum(axis=1)
            double[p] = nroot > 1
            t = np.flatnonzero((nroot == 1) & touch_cell[cell_of[p]])
            if t.size:
                double[p[t]] = self._touches(X[p[t]], F[t], sg[t], jl[t], nk[inv[t]], eps, half, X0, Rm)
            h = np.flatnonzero(nroot > 0)
            first = np.argmax(change[h], axis=1)                          # first in time
            q = p[h]
            t, smp, conv = self._root_in(X[q], L[jl[h, first]], F[h, first], F[h, first + 1])
            lines[q[conv]], samples[q[conv]] = t[conv], smp[conv]
            done[q[~conv]] = False
        left = np.flatnonzero(~done)
        if left.size and max(gc, gr) > 8:
            # cells that failed the check (a butt joint of the detector arrays: the offset
            # jumps there): again in cells of a quarter of the size, the rest to the caller
            lines[left], samples[left], double[left], done[left] = self.fold_pixels(
                cols[left], rows[left], X[left], l0, l1, (max(8, gc // 4), max(8, gr // 4)), eps_px, chunk)
        return lines, samples, double, done

    def _touches(self, X, F, sg, jl, real, eps, half, X0, Rm):
        """True (pixels,) where the along-track offset of a pixel has a touch at one of
        its lines ``jl`` (pixels, k; values F interpolated, exact where |F| < eps; signs
        ``sg`` exact): a local minimum of |dx| below ``half`` (half a pixel, mm) with no
        sign change on either side, the close double image that
        :func:`..geometry.projection._bracket` flags for the window search (the point
        comes back into a line's pixel footprint without crossing it). Candidates from
        the interpolated values (error below eps / 2, the cells' check), decided on the
        exact offsets at the three lines."""
        n = F.shape[0]
        out = np.zeros(n, bool)
        if F.shape[1] < 3:
            return out
        a = np.abs(F)
        err = 0.5 * eps
        # three consecutive lines, all of them this pixel's, no sign change between them
        tri = real[:, :-2] & real[:, 1:-1] & real[:, 2:] & (jl[:, 1:-1] == jl[:, :-2] + 1) \
            & (jl[:, 2:] == jl[:, 1:-1] + 1) & (sg[:, :-2] == sg[:, 1:-1]) & (sg[:, 2:] == sg[:, 1:-1]) \
            & (sg[:, 1:-1] != 0)
        maybe = tri & (a[:, 1:-1] < half + err) & (a[:, 1:-1] < a[:, :-2] + 2 * err) & (a[:, 1:-1] < a[:, 2:] + 2 * err)
        q, k = np.nonzero(maybe)
        if not q.size:
            return out
        j = np.concatenate([jl[q, k], jl[q, k + 1], jl[q, k + 2]])
        ex, _ = along_track_offset(self.table, self.channel, None, np.tile(X[q], (3, 1)), pose=(X0[j], Rm[j]))
        out[q[is_touch(*np.abs(ex.reshape(3, q.size)), half)]] = True
        return out

    def _dx_all_lines(self, X, X0, Rm, chunk=250_000):
        """Along-track offsets (N, M) of the points X (N,3) from the M poses (X0, Rm)."""
        n, m = X.shape[0], X0.shape[0]
        out = np.empty((n, m))
        step = max(1, chunk // max(m, 1))
        for a in range(0, n, step):
            b = min(n, a + step)
            k = b - a
            out[a:b] = along_track_offset(self.table, self.channel, None, np.repeat(X[a:b], m, axis=0),
                                          pose=(np.tile(X0, (k, 1)), np.tile(Rm, (k, 1, 1))))[0].reshape(k, m)
        return out

    def _root_in(self, X, a, fa, fb, tol=1e-5, max_iter=12):
        """Root line of the exact along-track offset of X (N,3) in the brackets
        [a, a + 1] (end values fa, fb of opposite signs, interpolated or exact: their
        signs are right, module docstring of :meth:`fold_pixels`) by the geometry
        layer's bracketing solver (:func:`..geometry.roots.illinois`). (lines, samples,
        converged: the offset there within ``tol`` line of zero by the bracket's slope)."""
        t = illinois(lambda c, k: along_track_offset(self.table, self.channel, c, X[k])[0], a, fa, a + 1.0, fb,
                     tol, max_iter, subset=True, step_tol=True)
        f, smp = along_track_offset(self.table, self.channel, t, X)
        with np.errstate(divide="ignore", invalid="ignore"):
            conv = np.abs(f / (fb - fa)) <= tol
        return t, smp, conv & np.isfinite(smp)

    def hopeless(self, lines):
        """True where a (predicted) line lies more than ``margin_lines`` before the first
        or after the last line of the strip: no pixel there, nothing to solve."""
        return (lines < -self.margin_lines) | (lines > self.n_lines - 1 + self.margin_lines)

    def valid(self, lines, samples, margin=0.0):
        return (np.isfinite(lines) & (lines >= -0.5 - margin) & (lines <= self.n_lines - 0.5 + margin)
                & (samples >= -0.5 - margin) & (samples <= self.detectors - 0.5 + margin))


def exact_map(model, channel, grid, crs, cols, rows, coarse_step=1.0):
    """(lines, samples, flags) of the pixel centres (cols, rows) by the exact route: plane
    points through OSR, ground_to_image of the sensor model itself with a search over
    the whole strip every ``coarse_step`` lines (the first image in time where it
    folds; a line step resolves the folds). The reference of the tests."""
    X = grid.plane_points_m(crs, np.ravel(cols) + 0.5, np.ravel(rows) + 0.5)
    return ground_to_image(model, channel, X, coarse_step=coarse_step)


def _merge(intervals):
    out = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _fill_rows(a):
    """NaNs of each row of ``a`` filled: linear extrapolation at the ends, linear
    interpolation inside (keeps the splines smooth at strip ends); all-NaN rows take
    the nearest filled row."""
    a = a.copy()
    x = np.arange(a.shape[1], dtype=float)
    ok_rows = []
    for i in range(a.shape[0]):
        f = np.isfinite(a[i])
        n = int(f.sum())
        if n == a.shape[1]:
            ok_rows.append(i)
            continue
        if n < 2:
            continue
        xi, yi = x[f], a[i, f]
        v = np.interp(x, xi, yi)
        lo, hi = x < xi[0], x > xi[-1]
        v[lo] = yi[0] + (x[lo] - xi[0]) * (yi[1] - yi[0]) / (xi[1] - xi[0])
        v[hi] = yi[-1] + (x[hi] - xi[-1]) * (yi[-1] - yi[-2]) / (xi[-1] - xi[-2])
        a[i] = v
        ok_rows.append(i)
    if len(ok_rows) < a.shape[0]:
        if not ok_rows:
            return np.zeros_like(a)
        ok = np.array(ok_rows)
        for i in range(a.shape[0]):
            if i not in ok_rows:
                a[i] = a[ok[np.argmin(np.abs(ok - i))]]
    return a


def indirect_map(geom: ChannelGeometry, c0, c1, r0, r1, st: RectifySettings | None = None, stats=None):
    """(lines, samples) (r1-r0, c1-c0) float64 of the pixel centres of the window
    [c0, c1) x [r0, r1): node solutions interpolated by cubic B-splines, cells whose
    centre fails the check (or touching an unsolved/double node) solved per pixel
    (:func:`indirect_map32` in absolute line/sample units)."""
    lines, samples, l_off, s_off = indirect_map32(geom, c0, c1, r0, r1, st, stats)
    return lines.astype(np.float64) + l_off, samples.astype(np.float64) + s_off


def _mm(a, b_t):
    """a @ b_t.T for float32 matrices by cv2.gemm: the windows run in a thread pool and
    OpenCV's gemm is safe there (concurrent OpenBLAS calls from several Python threads
    are not, in some builds)."""
    return cv2.gemm(np.ascontiguousarray(a, np.float32), np.ascontiguousarray(b_t, np.float32), 1.0, None, 0.0,
                    flags=cv2.GEMM_2_T)


def _spline_matrix(nodes, at):
    """Dense float32 matrix (at.size, nodes.size) that maps values at ``nodes`` to the
    not-a-knot cubic interpolating spline's values at ``at``: B-spline design matrix
    times the inverse collocation matrix (both tiny), so evaluation is one matmul."""
    b = make_interp_spline(nodes, np.eye(nodes.size), k=3, axis=0)
    return (BSpline.design_matrix(at, b.t, 3) @ b.c).astype(np.float32)


class _SplineRows:
    """The same spline as :func:`_spline_matrix` in its two factors: ``coef`` (coefficients,
    nodes) float32, the inverse collocation matrix, and the B-spline design matrix kept
    as its 4 non-zero taps per point, grouped by knot interval (points of one interval
    share their 4 coefficients). :meth:`expand` evaluates at every point from the
    coefficients by one (points, 4) x (4, n) product per interval: 4 multiply-adds per
    output value instead of one per node (the dense matrix)."""

    def __init__(self, nodes, at):
        b = make_interp_spline(nodes, np.eye(nodes.size), k=3, axis=0)
        self.coef = np.ascontiguousarray(b.c, np.float32)
        D = BSpline.design_matrix(at, b.t, 3).toarray()
        first = np.minimum(np.argmax(D != 0, axis=1), D.shape[1] - 4)
        self.taps = np.ascontiguousarray(D[np.arange(at.size)[:, None], first[:, None] + np.arange(4)], np.float32)
        cut = np.flatnonzero(np.diff(first)) + 1
        self.groups = [(int(a), int(b_), int(first[a])) for a, b_ in zip(np.r_[0, cut], np.r_[cut, at.size])]
        self.size = at.size
        # the run of interior intervals (uniform knots, points at the same offsets in
        # each: their taps are the same numbers) evaluated as one block by :meth:`expand`
        self.run = None
        if len(self.groups) >= 8:
            a, b, j = self.groups[len(self.groups) // 2]
            same = [g for g in self.groups if g[1] - g[0] == b - a and g[2] - j == (g[0] - a) // (b - a)
                    and (g[0] - a) % (b - a) == 0 and np.array_equal(self.taps[g[0]:g[1]], self.taps[a:b])]
            k = [g[2] for g in same]
            if len(same) >= 4 and k == list(range(k[0], k[0] + len(k))):
                self.run = (same[0][0], b - a, same[0][2], len(same), self.taps[a:b].copy())

    def expand(self, T):
        """(points, n) float32 values of the spline whose coefficients are the rows of T (coefficients, n).
        The run of interior intervals (``run``: n_run intervals of m points) by point
        offset inside the interval: the m rows at that offset of all n_run intervals
        are T's rows j0 + q .. j0 + q + 3 weighted by that offset's 4 taps, for q = 0 ..
        n_run - 1: one 4 x 1 cv2.filter2D of T's rows (SIMD over n_run x n values; the
        per-interval 4 x n products were ~30 % slower, bench/RESULTS.md)."""
        out = np.empty((self.size, T.shape[1]), np.float32)
        lo = hi = 0
        if self.run is not None:
            a0, m, j0, nr, w = self.run
            lo, hi = a0, a0 + m * nr
            blocks = out[lo:hi].reshape(nr, m, T.shape[1])
            src = np.ascontiguousarray(T[j0:j0 + nr + 3])
            tmp = np.empty(src.shape, np.float32)
            for i in range(m):
                # anchor 0: row q of the result is sum_k w[i, k] src[q + k] (rows < nr: no border)
                cv2.filter2D(src, cv2.CV_32F, w[i].reshape(4, 1), dst=tmp, anchor=(0, 0),
                             borderType=cv2.BORDER_CONSTANT)
                blocks[:, i, :] = tmp[:nr]
        for a, b, j in self.groups:
            if not (lo <= a and b <= hi):
                cv2.gemm(self.taps[a:b], T[j:j + 4], 1.0, None, 0.0, dst=out[a:b])
        return out

    def expand_right(self, T):
        """(n, points) float32 values of the splines whose coefficients are the columns of
        T (n, coefficients): the same taps applied from the right (into column blocks)."""
        out = np.empty((T.shape[0], self.size), np.float32)
        for a, b, j in self.groups:
            cv2.gemm(T[:, j:j + 4], self.taps[a:b], 1.0, None, 0.0, dst=out[:, a:b], flags=cv2.GEMM_2_T)
        return out


@functools.lru_cache(maxsize=32)
def _window_splines(width, sc, height, sr, by_rows):
    """``(Sc, Sr)`` (:class:`_SplineRows` along the columns and the rows) with ``by_rows``,
    else the dense ``(Wc, Wr)`` (:func:`_spline_matrix`), of a window of ``width`` x
    ``height`` pixels with node steps ``sc``, ``sr`` (nodes from -2 steps before its first
    pixel, as in :func:`indirect_map32`): the spline is translation invariant, so every
    window of one shape shares them (read-only)."""
    ncol = np.arange(-2 * sc, width - 1 + 3 * sc, sc, dtype=float)
    nrow = np.arange(-2 * sr, height - 1 + 3 * sr, sr, dtype=float)
    cols, rows = np.arange(width, dtype=float), np.arange(height, dtype=float)
    if by_rows:
        return _SplineRows(ncol, cols), _SplineRows(nrow, rows)
    return _spline_matrix(ncol, cols), _spline_matrix(nrow, rows)


def indirect_map32(geom: ChannelGeometry, c0, c1, r0, r1, st: RectifySettings | None = None, stats=None):
    """``(lines, samples, line_offset, sample_offset)`` of the pixel centres of the
    window [c0, c1) x [r0, r1): float32 maps relative to the two offsets (so float32
    keeps ~1e-4 px whatever the strip length), the form ``cv2.remap`` takes.

    The tensor-product cubic spline through the node solutions is evaluated separably
    as ``W_rows @ V @ W_cols^T`` (float32 BLAS, ~10x faster than evaluating B-splines
    per pixel in float64); the cell check and per-pixel fallback as in the module doc."""
    st = st or RectifySettings()
    sc = st.step_cols or geom.step_cols(st.tolerance_px)
    sr = st.step_rows or geom.step_rows(st.tolerance_px)
    ncol = np.arange(c0 - 2 * sc, c1 - 1 + 3 * sc, sc, dtype=float)
    nrow = np.arange(r0 - 2 * sr, r1 - 1 + 3 * sr, sr, dtype=float)
    C, R = np.meshgrid(ncol, nrow)
    with _phase(stats, "nodes"):
        pl = geom.predict_lines(C, R).reshape(C.shape)
        nl, ns, nd = geom.solve(C, R, guess=pl, stats=stats)
    nl, ns, nd = nl.reshape(C.shape), ns.reshape(C.shape), nd.reshape(C.shape)
    # nodes predicted far before the strip's first or after its last line (the grid
    # covers the footprint of all channels): a cell with four of them holds no pixel
    outside = geom.hopeless(pl)
    if outside.all():
        empty = np.full((r1 - r0, c1 - c0), np.nan, np.float32)
        return empty, empty.copy(), 0.0, 0.0
    bad_node = ~np.isfinite(nl) | nd
    fin = np.isfinite(nl)
    l_off = float(np.round(np.median(nl[fin]))) if fin.any() else 0.0
    s_off = float(np.round(np.median(ns[fin]))) if fin.any() else 0.0
    # the cheaper association: (nr x nc) is tiny, the output (rows x cols) large; with
    # fewer node rows than columns (the usual case) the product onto the output rows
    # by their 4 taps (a quarter of the cost of the dense matrix; the transposed case
    # stays dense: there the transposition costs what the taps save)
    by_rows = nrow.size <= ncol.size
    Sc, Sr = _window_splines(c1 - c0, sc, r1 - r0, sr, by_rows)

    def interp(values, off):
        V = _fill_rows(values - off).astype(np.float32)
        if by_rows:     # coefficients (tiny products), then the taps along columns and rows
            return Sr.expand(Sc.expand_right(_mm(_mm(Sr.coef, V.T), Sc.coef)))
        return _mm(_mm(Sr, V.T), Sc)

    with _phase(stats, "spline"):
        lines = interp(nl, l_off)
        samples = interp(ns, s_off)
    # check at the cell centres
    # every cell that holds pixels of the window, checked at its centre or, where that
    # lies outside the window, at the window's nearest pixel (cells at the window's end)
    ci = np.flatnonzero((ncol[1:] > c0) & (ncol[:-1] < c1))
    ri = np.flatnonzero((nrow[1:] > r0) & (nrow[:-1] < r1))
    cc = ncol[:-1] + sc // 2
    rc = nrow[:-1] + sr // 2
    CC, RR = np.meshgrid(np.clip(cc[ci], c0, c1 - 1), np.clip(rc[ri], r0, r1 - 1))
    # (those go to the per-pixel solution when they fail: the other levels need the centre)
    rim = np.add.outer((rc[ri] < r0) | (rc[ri] >= r1), (cc[ci] < c0) | (cc[ci] >= c1))
    il = lines[(RR - r0).astype(int), (CC - c0).astype(int)] + l_off
    is_ = samples[(RR - r0).astype(int), (CC - c0).astype(int)] + s_off
    with _phase(stats, "check"):
        el, es, ed = geom.check(CC, RR, il, stats=stats)
    el, es, ed = el.reshape(CC.shape), es.reshape(CC.shape), ed.reshape(CC.shape)
    # cells wholly outside the image need no check (the map scale is ~1 px/px)
    reach = 0.6 * max(sc, sr) + 2.0
    near = geom.valid(il, is_, margin=reach) | geom.valid(el, es, margin=reach)
    near &= ~(outside[:-1, :-1] & outside[1:, :-1] & outside[:-1, 1:] & outside[1:, 1:])[np.ix_(ri, ci)]
    err = np.maximum(np.abs(el - il), np.abs(es - is_))
    corners = (bad_node[:-1, :-1] | bad_node[1:, :-1] | bad_node[:-1, 1:] | bad_node[1:, 1:])[np.ix_(ri, ci)]
    # around folds the map is irregular between the checks: a 4x stricter check in the
    # cells that reach into one
    in_fold = geom.in_fold(CC, pad=0.5 * sc).reshape(CC.shape)
    tol = np.where(in_fold, 0.25 * st.tolerance_px, st.tolerance_px)
    redo = near & (corners | ed | ~(err <= tol))
    # where the motion is rough the error can grow from the centre towards the cell's
    # first or last row (mini: 0.003 px at a centre, 0.15 px at its row edge; dpa: 19
    # cells over 0.05 px in 10 000 lines): the cells screened by the centre's error and
    # by the along-track spline's estimated error at their node rows are checked there too
    edge = near & ~redo & ((err > EDGE_CENTRE * tol) | (_spline_error_rows(nl, ns)[np.ix_(ri, ci)] > EDGE_SPLINE * tol))
    if edge.any():
        i, j = np.nonzero(edge)
        pc = np.tile(CC[i, j], 2)
        pr = np.concatenate([np.clip(nrow[ri[i]], r0, r1 - 1), np.clip(nrow[ri[i] + 1] - 1, r0, r1 - 1)])
        at = ((pr - r0).astype(int), (pc - c0).astype(int))
        il_e, is_e = lines[at] + l_off, samples[at] + s_off
        with _phase(stats, "check"):
            el_e, es_e, ed_e = geom.check(pc, pr, il_e, stats=stats)
        err_e = np.maximum(np.abs(el_e - il_e), np.abs(es_e - is_e)).reshape(2, -1)
        fail = (~(err_e <= tol[i, j]) | ed_e.reshape(2, -1)).any(axis=0)
        redo[i[fail], j[fail]] = True
        _count(stats, cells_edge_checked=int(i.size), cells_edge_failed=int(fail.sum()))
    # a cell of a fold with clean nodes and centre can still hold a sliver imaged two or
    # three times (the first image is then far from the interpolated one): every cell
    # inside a fold interval is solved per pixel (even where the centre's first image
    # lies outside the image: a neighbour's can lie inside)
    lines_exist = ~(outside[:-1, :-1] & outside[1:, :-1] & outside[:-1, 1:] & outside[1:, 1:])[np.ix_(ri, ci)]
    # ... but not the cells beside the swath across track: no detector reaches them in any
    # image (the sample is monotonic across track, the corners bound the cell's, and the
    # images of one point in a fold differ by a few detectors at most)
    cs = np.stack([ns[:-1, :-1], ns[1:, :-1], ns[:-1, 1:], ns[1:, 1:]])[:, ri][:, :, ci]
    cs = np.concatenate([cs, es[None], is_[None]])
    with np.errstate(invalid="ignore"):
        beside = np.all(~np.isfinite(cs) | (cs < -16) | (cs > geom.detectors + 16), axis=0)
        beside &= np.isfinite(cs).any(axis=0)
    redo |= lines_exist & ~beside & geom.in_fold(CC).reshape(CC.shape)
    # the spline rings across a joint of the detector arrays: the cells near one take
    # the maps of the detector table's pieces (_refine_joint)
    joint = np.zeros(redo.shape, bool)
    for j in geom.joints:
        joint |= near & (np.abs(is_ - j) <= 3 * sr + 4)
    redo |= joint
    _count(stats, nodes=C.size + CC.size, cells=CC.size, cells_exact=int(redo.sum()))
    seg_r = seg_c = np.zeros(0, int)
    # cells where the motion is rougher than the step (clean nodes, no fold, no joint):
    # the same interpolation on a 4x finer along-track lattice over each group of them
    # (not beside a fold: a finer lattice ending there rings, those go per pixel)
    finer = redo & ~(corners | ed | joint | rim) & ~geom.in_fold(CC, pad=2.5 * sc).reshape(CC.shape)
    if finer.any() and sc >= 8:
        redo &= ~finer
        with _phase(stats, "finer"):
            _refine_finer(geom, lines, samples, l_off, s_off, finer, cc[ci], rc[ri], c0, c1, r0, r1, sc, sr, st,
                          stats)
    if redo.any():
        # fold cells go straight to the per-pixel window search
        direct = corners | ed | in_fold | ~joint | rim
        with _phase(stats, "rows"):
            still, seg_r, seg_c = _refine_joint(geom, lines, samples, l_off, s_off, redo & ~direct, cc[ci], rc[ri],
                                                c0, c1, r0, r1, sc, sr, st, stats)
        redo = still | (redo & direct)
    if redo.any() or seg_r.size:
        # the pixels of the cells to redo: cell (i, j) holds the window's pixels
        # [ncol[ci[j]], + sc) x [nrow[ri[i]], + sr)
        j_of = (np.arange(c0, c1) - int(ncol[0])) // int(sc) - ci[0]
        i_of = (np.arange(r0, r1) - int(nrow[0])) // int(sr) - ri[0]
        pr, pc = np.nonzero(redo[np.ix_(i_of, j_of)])
        pc, pr = np.concatenate([seg_c + c0, pc + c0]), np.concatenate([seg_r + r0, pr + r0])
        ir, ic = pr - r0, pc - c0
        g = lines[ir, ic] + l_off
        with _phase(stats, "pixels"):
            xl, xs, _ = geom.solve(pc.astype(float), pr.astype(float), guess=np.where(np.isfinite(g), g, np.nan),
                                   stats=stats)
        lines[ir, ic], samples[ir, ic] = xl - l_off, xs - s_off
        _count(stats, pixels_exact=pc.size, pixels_rows=int(seg_r.size))
    return lines, samples, l_off, s_off


def _spline_error_rows(nl, ns):
    """(node rows - 1, node columns - 1): the estimated error (px) of the along-track
    cubic spline between two node columns on the two node rows of each lattice cell,
    the larger of lines and samples: 5/384 of the 4th difference of the node values
    (the mid-interval error of cubic interpolation, 5/384 h^4 times the 4th
    derivative) at the cell's four corner nodes; infinite where the difference reaches
    the lattice's ends or a node without a solution."""
    def d4(a):
        out = np.full(a.shape, np.inf)
        with np.errstate(invalid="ignore"):
            out[:, 2:-2] = np.abs(a[:, :-4] - 4 * a[:, 1:-3] + 6 * a[:, 2:-2] - 4 * a[:, 3:-1] + a[:, 4:])
        return np.where(np.isnan(out), np.inf, out)
    D = np.maximum(d4(nl), d4(ns)) * (5.0 / 384.0)
    return np.maximum(np.maximum(D[:-1, :-1], D[1:, :-1]), np.maximum(D[:-1, 1:], D[1:, 1:]))


def _cell_groups(cells, cell_c, cell_r, c0, c1, r0, r1, sc, sr):
    """``(slice, c_a, c_b, r_a, r_b)`` of every connected group of the ``cells`` (bool, cell
    rows x cell columns; centres ``cell_c``, ``cell_r``): its cells and its bounding box
    of pixels [c_a, c_b) x [r_a, r_b), clipped to the window [c0, c1) x [r0, r1)."""
    labels, _ = ndimage.label(cells, np.ones((3, 3), bool))
    for sl in ndimage.find_objects(labels):
        i, j = sl
        yield (sl, int(max(c0, cell_c[j.start] - sc // 2)), int(min(c1, cell_c[j.stop - 1] - sc // 2 + sc)),
               int(max(r0, cell_r[i.start] - sr // 2)), int(min(r1, cell_r[i.stop - 1] - sr // 2 + sr)))


def _refine_finer(geom, lines, samples, l_off, s_off, cells, cell_c, cell_r, c0, c1, r0, r1, sc, sr, st, stats):
    """Finer level for the ``cells`` (bool, cell rows x cell columns) whose centre failed
    the check with clean nodes away from folds and joints: the attitude motion is
    rougher there than the window's along-track step ``sc`` allows. Each connected group
    of them (bounding box) is interpolated again by :func:`indirect_map32` with the
    step ``sc // 4`` (its own checks and fallbacks), which costs a quarter node column
    per ``sc // 4`` pixels instead of a solution per pixel; the result is written into
    ``lines``/``samples`` (relative to ``l_off``/``s_off``) in place."""
    fine = dataclasses.replace(st, step_cols=max(2, sc // 4), step_rows=sr)
    for _, ca, cb, ra, rb in _cell_groups(cells, cell_c, cell_r, c0, c1, r0, r1, sc, sr):
        fl, fs, fl_off, fs_off = indirect_map32(geom, ca, cb, ra, rb, fine, stats)
        lines[ra - r0:rb - r0, ca - c0:cb - c0] = fl + np.float32(fl_off - l_off)
        samples[ra - r0:rb - r0, ca - c0:cb - c0] = fs + np.float32(fs_off - s_off)
    _count(stats, cells_finer=int(cells.sum()))


def _refine_joint(geom, lines, samples, l_off, s_off, cells, cell_c, cell_r, c0, c1, r0, r1, sc, sr, st, stats):
    """Level for the ``cells`` (bool, cell rows x cell columns) near a butt joint of the
    detector arrays whose nodes are clean. The map is discontinuous there, but each
    piece of the detector table between the joints (an array, or the segment that
    bridges a joint) extended linearly beyond its ends is a smooth camera of its own
    (:meth:`ChannelGeometry.joint_pieces`). Over each connected group of the cells
    (bounding box) every piece's map is interpolated by :func:`indirect_map32` on the
    same lattice (its own checks and fallbacks); a pixel takes the piece whose
    interpolated sample lies inside the piece's detector range: there the piece's
    table is the channel's, so its root is a root of the channel. Returns ``(cells,
    rows, cols)``: the cells left to the caller (none) and the window pixels (row, col
    index arrays) that no piece claims (rounding at a piece's end), to be solved per pixel."""
    # a 4x stricter check (as in folds): a piece's cells are checked at their centres only,
    # where the row-wise level this replaces checked every pixel row
    fixed = dataclasses.replace(st, step_cols=sc, step_rows=sr, tolerance_px=0.25 * st.tolerance_px)
    pieces = geom.joint_pieces()
    pr, pc = [], []
    for sl, ca, cb, ra, rb in _cell_groups(cells, cell_c, cell_r, c0, c1, r0, r1, sc, sr):
        # the group's own pixels (the box may hold cells of other kinds; cells begin at
        # the window's first pixel, whole steps apart)
        left = np.repeat(np.repeat(cells[sl], sr, axis=0), sc, axis=1)[:rb - ra, :cb - ca].copy()
        L, S = lines[ra - r0:rb - r0, ca - c0:cb - c0], samples[ra - r0:rb - r0, ca - c0:cb - c0]
        for lo, hi, g in pieces:
            pl, ps, pl_off, ps_off = indirect_map32(g, ca, cb, ra, rb, fixed, stats)
            with np.errstate(invalid="ignore"):
                take = left & (ps >= np.float32(lo - ps_off)) & (ps <= np.float32(hi - ps_off))
            L[take] = pl[take] + np.float32(pl_off - l_off)
            S[take] = ps[take] + np.float32(ps_off - s_off)
            left &= ~take
        k = np.nonzero(left)
        pr.append(k[0] + ra - r0), pc.append(k[1] + ca - c0)
    _count(stats, cells_rows=int(cells.sum()))
    none = np.zeros(0, int)
    return np.zeros_like(cells), (np.concatenate(pr) if pr else none), (np.concatenate(pc) if pc else none)


# --------------------------------------------------------------------------- source
class SourceLines:
    """Read-only access to consecutive lines of a strip raster with a sliding cache:
    lines requested in increasing order are read once (bounded memory).

    ``bands``: the raster's bands read (1-based), ``"all"`` for every band. One band
    gives (lines, samples) arrays; several give (lines, samples, bands), pixel
    interleaved (cv2.remap resamples up to 4 such channels at once), so every crop and
    mask of the (lines, samples) plane applies unchanged."""

    def __init__(self, path, bands=(1,)):
        try:
            self.ds = gdal.Open(os.fspath(path), gdal.GA_ReadOnly)
        except RuntimeError as exc:
            raise InputError(f"{path}: GDAL cannot open the image: {str(exc).strip()}") from None
        self.path = os.fspath(path)
        n = self.ds.RasterCount
        self.bands = list(range(1, n + 1)) if bands == "all" else [int(b) for b in bands]
        if not self.bands or min(self.bands) < 1 or max(self.bands) > n:
            raise InputError(f"{path}: has {n} band(s), bands {self.bands} asked")
        self._bands = [self.ds.GetRasterBand(b) for b in self.bands]
        self.band = self._bands[0]
        types = {b.DataType for b in self._bands}
        if len(types) > 1:
            raise InputError(f"{path}: its bands have different data types "
                             f"({', '.join(gdal.GetDataTypeName(t) for t in sorted(types))})")
        self.n_lines, self.detectors = self.ds.RasterYSize, self.ds.RasterXSize
        self.dtype = np.dtype(gdal.GetDataTypeName(self.band.DataType).lower().replace("byte", "uint8"))
        self.band_shape = () if len(self.bands) == 1 else (len(self.bands),)
        self.l0, self.data = 0, self.empty((0, self.detectors))
        self._lock = threading.Lock()        # one GDAL dataset handle: one reader at a time

    @classmethod
    def of_channel(cls, path, model, channel, bands=(1,)):
        """The strip image of ``channel``, checked against the model's lines and detectors."""
        det = model.camera.channel(channel).detectors       # an unknown channel before the file
        source = cls(path, bands)
        if (source.n_lines, source.detectors) != (model.n_lines, det):
            raise InputError(f"{path}: {source.n_lines} x {source.detectors} pixels, the strip has "
                             f"{model.n_lines} lines of {det} detectors")
        return source

    def with_bands(self, bands):
        """The same raster read through other bands (1-based)."""
        return SourceLines(self.path, bands)

    def descriptions(self):
        """The bands' descriptions (e.g. a scanner's wavelengths) where there are several
        bands (None for one band: a plain grey product, as before)."""
        if len(self._bands) == 1:
            return None
        return [b.GetDescription() or f"band {n}" for b, n in zip(self._bands, self.bands)]

    def empty(self, shape):
        """Zeros of the plane ``shape`` (+ the band axis) in the source's data type."""
        return np.zeros(tuple(shape) + self.band_shape, self.dtype)

    def _read(self, s0, l0, width, height):
        if len(self._bands) == 1:
            return self.band.ReadAsArray(int(s0), int(l0), int(width), int(height))
        out = np.empty((int(height), int(width), len(self._bands)), self.dtype)
        for k, b in enumerate(self._bands):
            out[:, :, k] = b.ReadAsArray(int(s0), int(l0), int(width), int(height))
        return out

    def read(self, s0, l0, width, height):
        """Samples s0 .. s0+width-1 of lines l0 .. l0+height-1 (inside the raster),
        straight from the file; thread-safe."""
        with self._lock:
            return self._read(s0, l0, width, height)

    def lines(self, l0, l1):
        """Rows l0 .. l1-1 (clipped to the raster) and the first row's index."""
        l0, l1 = max(0, int(l0)), min(self.n_lines, int(l1))
        if l1 <= l0:
            return self.empty((0, self.detectors)), l0
        c0, c1 = self.l0, self.l0 + self.data.shape[0]
        if not (c0 <= l0 and l1 <= c1):
            keep = self.data[max(0, l0 - c0):max(0, l1 - c0)] if c0 <= l0 < c1 else None
            start = c1 if keep is not None else l0
            new = self._read(0, start, self.detectors, l1 - start) if l1 > start else None
            parts = [p for p in (keep, new) if p is not None and p.size]
            self.data = np.concatenate(parts) if len(parts) > 1 else parts[0].copy()
            self.l0 = l0
        return self.data[l0 - self.l0:l1 - self.l0], l0


def bands_first(data):
    """(rows, cols[, bands]) -> (bands, rows, cols) for :class:`..io.raster_io.GeoTiffWriter`."""
    return data if data.ndim == 2 else np.moveaxis(data, -1, 0)


# bands of a multi-band channel resampled per pass of rectify_model (its line cache
# holds the lines a band of output columns sees, for each of them)
BANDS_PER_PASS = 8
# cv2.remap's channels per call
_REMAP_CHANNELS = 4


def _remap(src, s0, l0, lines, samples, valid, interp, inplace=False, all_valid=False):
    """cv2.remap of the crop ``src`` (first line l0, first sample s0) at (lines, samples);
    ``inplace``: the float32 maps ``lines``, ``samples`` may be overwritten (no copies);
    ``all_valid``: every pixel is valid (no masking passes)."""
    if src.size == 0 or not (all_valid or valid.any()):
        return np.zeros(lines.shape + src.shape[2:], src.dtype)
    out = np.empty(lines.shape + src.shape[2:], src.dtype)    # every pixel written by remap below
    if inplace and lines.dtype == samples.dtype == np.float32:
        mx, my = np.subtract(samples, np.float32(s0), out=samples), np.subtract(lines, np.float32(l0), out=lines)
        if not all_valid:
            invalid = ~valid
            np.copyto(mx, np.float32(-10.0), where=invalid)
            np.copyto(my, np.float32(-10.0), where=invalid)
    else:
        mx = np.where(valid, samples - np.float32(s0), np.float32(-10.0)).astype(np.float32, copy=False)
        my = np.where(valid, lines - np.float32(l0), np.float32(-10.0)).astype(np.float32, copy=False)
    if src.ndim == 3 and src.shape[2] > _REMAP_CHANNELS:     # many bands: 4 at a time
        for k in range(0, src.shape[2], _REMAP_CHANNELS):
            part = np.ascontiguousarray(src[:, :, k:k + _REMAP_CHANNELS])
            out[:, :, k:k + _REMAP_CHANNELS] = _remap_planes(part, mx, my, interp)
    elif lines.shape[1] <= 32000:                   # into the output itself (no copy)
        cv2.remap(src, mx, my, interp, dst=out, borderMode=cv2.BORDER_REPLICATE)
    else:
        out[:] = _remap_planes(src, mx, my, interp)
    if not all_valid:
        np.copyto(out, 0, where=~valid if out.ndim == 2 else ~valid[:, :, None])
    return out


def _remap_planes(src, mx, my, interp):
    """cv2.remap of ``src`` at the maps, in pieces of at most 32000 columns (remap's
    maps are limited to 32767)."""
    if mx.shape[1] <= 32000:
        return cv2.remap(src, mx, my, interp, borderMode=cv2.BORDER_REPLICATE).reshape(mx.shape + src.shape[2:])
    return np.concatenate([cv2.remap(src, mx[:, a:a + 32000], my[:, a:a + 32000], interp,
                                     borderMode=cv2.BORDER_REPLICATE).reshape(mx[:, a:a + 32000].shape
                                                                              + src.shape[2:])
                           for a in range(0, mx.shape[1], 32000)], axis=1)


def lost_lines(line_times, lines, l_off, valid):
    """In place: ``valid`` False where ``lines`` (+ ``l_off``) fall into a gap of the
    strip's line-time table (:meth:`..geometry.line_times.LineTimes.in_gap`: lines the
    recorder lost are nodata, not a blend of the lines either side)."""
    if not line_times.gaps().size or not valid.any():
        return valid
    gap = line_times.in_gap(np.asarray(lines, np.float64) + l_off)
    valid &= ~gap
    return valid


def _valid_mask(lines, samples, n_lines, detectors, l_off=0.0, s_off=0.0):
    """The pixels whose (line, sample) (+ offsets) fall on the image, [-0.5, n - 0.5]
    (NaN: not), as bool: two cv2.inRange passes instead of numpy's five comparisons."""
    if lines.dtype != np.float32 or samples.dtype != np.float32 or lines.ndim != 2:
        return ((lines >= -0.5 - l_off) & (lines <= n_lines - 0.5 - l_off)
                & (samples >= -0.5 - s_off) & (samples <= detectors - 0.5 - s_off))
    valid = cv2.inRange(lines, -0.5 - l_off, n_lines - 0.5 - l_off)
    np.bitwise_and(valid, cv2.inRange(samples, -0.5 - s_off, detectors - 0.5 - s_off), out=valid)
    np.bitwise_and(valid, 1, out=valid)                 # 255 -> 1: a bool view
    return valid.view(bool)


def _crop_range(values, valid, size, pad, offset=0.0):
    """[first, last + 1) index of the source rows (or columns) the valid ``values`` (+ offset)
    need, widened by ``pad``, inside 0 .. size (one masked cv2.minMaxLoc pass for float32;
    ``valid`` None: all valid)."""
    if values.dtype == np.float32 and values.ndim == 2 and values.strides[-1] == 4:
        lo, hi = cv2.minMaxLoc(values, None if valid is None else valid.view(np.uint8))[:2]
    elif valid is None:
        lo, hi = float(values.min()), float(values.max())
    else:
        lo = float(np.min(values, where=valid, initial=np.inf))
        hi = float(np.max(values, where=valid, initial=-np.inf))
    return (max(0, int(np.floor(lo + offset)) - pad), min(size, int(np.ceil(hi + offset)) + pad + 1))


# --------------------------------------------------------------------------- methods
def rectify_window(geom, source, c0, c1, r0, r1, settings=None, method="indirect", resampling="bilinear",
                   crop=None, stats=None):
    """The rectified pixels of the output window [c0, c1) x [r0, r1) (grid columns,
    rows) and their alpha: ``(data (r1-r0, c1-c0) of the source dtype, alpha bool)``.

    ``geom``: the :class:`ChannelGeometry` of the channel on the grid; ``source``: its
    :class:`SourceLines`; ``settings``: :class:`RectifySettings`; ``method`` in
    ``METHODS``, ``resampling`` in ``RESAMPLINGS`` (indirect only); ``crop``: optional
    ``(lines array, first line)`` of cached source lines covering the window (the band
    loop's line cache), else the window reads what it needs (thread-safe); ``stats``:
    optional dict of counters (nodes, cells, cells_exact, source_pixels). Windows are
    independent: the tile loop of :func:`rectify_model` runs them in a thread pool and
    any executor may run them as tasks."""
    st = settings or RectifySettings()
    if method == "indirect":
        with _phase(stats, "window"):
            return _indirect_window(geom, source, crop, c0, c1, r0, r1, st, _CV_INTERP[resampling], stats)
    if crop is None:
        crop = _direct_crop(geom, source, c0, c1, r0, r1)
    out = source.empty((r1 - r0, c1 - c0))
    val = np.zeros(out.shape[:2], bool)
    for a in range(c0, c1, st.idw_tile):
        b = min(c1, a + st.idw_tile)
        for ra in range(r0, r1, st.idw_tile):
            rb = min(r1, ra + st.idw_tile)
            o, v = _direct_window(geom, geom.model, crop, a, b, ra, rb, st, stats)
            out[ra - r0:rb - r0, a - c0:b - c0], val[ra - r0:rb - r0, a - c0:b - c0] = o, v
    return out, val


def _band_lines(geom, c0, c1, rows):
    """[first, last] source line the output columns c0 .. c1 can see: the predictor
    +- a turbulence margin, widened to the fold windows they touch."""
    lines_of_band = geom.predict_lines(np.repeat([c0, c1 - 1], 5), np.tile(np.linspace(0, rows - 1, 5), 2))
    la = np.nanmin(lines_of_band) - 64 - 0.3 * (c1 - c0)
    lb = np.nanmax(lines_of_band) + 64 + 0.3 * (c1 - c0)
    for lo, hi, w0, w1 in geom.fold_windows:
        if hi >= c0 and lo <= c1:
            la, lb = min(la, w0), max(lb, w1)
    return int(np.floor(la)), int(np.ceil(lb))


def _direct_crop(geom, source, c0, c1, r0, r1):
    """(lines, first line) of all the source lines the window can see."""
    la, lb = _band_lines(geom, c0, c1, geom.grid.rows)
    la, lb = max(0, la), min(source.n_lines, lb + 1)
    if lb <= la:
        return source.empty((0, source.detectors)), 0
    return source.read(0, la, source.detectors, lb - la), la


def _indirect_window(geom, source, source_crop, c0, c1, r0, r1, st, interp, stats):
    src, l0 = source_crop if source_crop is not None else (None, 0)
    lines, samples, l_off, s_off = indirect_map32(geom, c0, c1, r0, r1, st, stats)
    valid = _valid_mask(lines, samples, geom.n_lines, geom.detectors, l_off, s_off)
    lost_lines(geom.model.line_times, lines, l_off, valid)
    n_valid = int(np.count_nonzero(valid))
    if n_valid == 0:
        return source.empty(lines.shape), valid
    # windows inside the swath (most of them): no masked passes
    all_valid = n_valid == valid.size
    pad = 3
    a, b = _crop_range(lines, None if all_valid else valid, geom.n_lines, pad, l_off)
    s_a, s_b = _crop_range(samples, None if all_valid else valid, geom.detectors, pad, s_off)
    if src is not None and a >= l0 and b <= l0 + src.shape[0]:
        crop = src[a - l0:b - l0, s_a:s_b]
    else:   # no cache, or beyond the band's cached lines (extreme motion): read the crop itself
        with _phase(stats, "read"):
            crop = source.read(s_a, a, s_b - s_a, b - a)
    if crop.shape[0] > 32000:
        raise InputError("a window of the rectification needs more than 32000 source lines; "
                         "reduce the band width")
    with _phase(stats, "remap"):
        return _remap(crop, s_a - s_off, a - l_off, lines, samples, valid, interp, inplace=True,
                      all_valid=all_valid), valid


def _direct_window(geom, model, source_crop, c0, c1, r0, r1, st, stats):
    """IDW gridding of every source pixel of the lines/samples the window can see."""
    src, l0 = source_crop
    out = np.zeros((r1 - r0, c1 - c0) + src.shape[2:], src.dtype)
    valid = np.zeros(out.shape[:2], bool)
    # the source pixels the window sees: from a coarse solution of its outline
    cc = np.linspace(c0 - 4, c1 + 3, 9)
    rr = np.linspace(r0 - 4, r1 + 3, 9)
    C, R = np.meshgrid(cc, rr)
    nl, ns, _ = geom.solve(C, R)
    ok = np.isfinite(nl)
    if not ok.any():
        return out, valid
    la, lb = int(np.floor(nl[ok].min())) - 4, int(np.ceil(nl[ok].max())) + 5
    for lo, hi, w0, w1 in geom.fold_windows:
        if hi >= c0 - 4 and lo <= c1 + 4:
            la, lb = min(la, int(w0)), max(lb, int(w1) + 1)
    la, lb = max(la, l0, 0), min(lb, l0 + src.shape[0], geom.n_lines)
    sa = max(0, int(np.floor(ns[ok].min())) - 4)
    sb = min(geom.detectors, int(np.ceil(ns[ok].max())) + 5)
    if lb <= la or sb <= sa:
        return out, valid
    L = np.arange(la, lb, dtype=float)
    S = np.arange(sa, sb, dtype=float)
    X0, R_cm = model.pose(L)                    # each scan line's own pose
    d = np.einsum("lij,sj->lsi", R_cm, model.camera.ray_c(geom.channel, S))
    O = np.broadcast_to(X0[:, None, :], d.shape)
    X, hit = geom.surface.intersect(O.reshape(-1, 3), d.reshape(-1, 3))
    values = src[la - l0:lb - l0, sa:sb].reshape((lb - la) * (sb - sa), -1).astype(np.float64)   # (pixels, bands)
    # ground points -> grid pixel coordinates: affine fit to the lattice (exact to
    # micrometres over a window, see PlaneLattice)
    fc, fr = np.meshgrid(np.linspace(c0 - 8, c1 + 8, 5), np.linspace(r0 - 8, r1 + 8, 5))
    P = geom.lattice.points(fc, fr)
    A = np.column_stack([P[:, 0], P[:, 1], np.ones(P.shape[0])])
    coef, *_ = np.linalg.lstsq(A, np.column_stack([fc.ravel(), fr.ravel()]), rcond=None)
    pts = np.column_stack([X[hit, 0], X[hit, 1], np.ones(int(hit.sum()))]) @ coef
    values = values[hit]
    keep = ((pts[:, 0] > c0 - 2 - st.idw_radius_px) & (pts[:, 0] < c1 + 1 + st.idw_radius_px)
            & (pts[:, 1] > r0 - 2 - st.idw_radius_px) & (pts[:, 1] < r1 + 1 + st.idw_radius_px))
    pts, values = pts[keep], values[keep]
    _count(stats, source_pixels=int(keep.sum()))
    if pts.shape[0] == 0:
        return out, valid
    tree = cKDTree(pts)
    qc, qr = np.meshgrid(np.arange(c0, c1, dtype=float), np.arange(r0, r1, dtype=float))
    k = min(st.idw_neighbours, pts.shape[0])
    dist, idx = tree.query(np.column_stack([qc.ravel(), qr.ravel()]), k=k,
                           distance_upper_bound=st.idw_radius_px)
    dist, idx = dist.reshape(-1, k), idx.reshape(-1, k)
    res, got = idw_values(dist, idx, values, out.dtype)
    out[:] = res.reshape(out.shape)
    valid[:] = got.reshape(valid.shape)
    return out, valid


def idw_values(dist, idx, values, dtype):
    """Inverse-distance-squared means (the paper's gridding of the direct method):
    ``dist``, ``idx`` (Q, k) of the k nearest source pixels of Q cells (cKDTree.query,
    inf / n where none within the radius), ``values`` (n, bands). Returns ((Q, bands)
    in ``dtype``, rounded and clipped for integers; (Q,) bool: a neighbour found)."""
    found = np.isfinite(dist)
    w = np.where(found, 1.0 / np.maximum(dist, 1e-3) ** 2, 0.0)
    sw = w.sum(axis=1)
    got = sw > 0
    v = np.where(found[:, :, None], values[np.minimum(idx, values.shape[0] - 1)], 0.0)   # (Q, k, bands)
    res = np.einsum("qk,qkb->qb", w, v) / np.where(got, sw, 1.0)[:, None]
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        res = np.clip(np.rint(res), info.min, info.max)
    return res.astype(dtype), got


# --------------------------------------------------------------------------- products
def calibration_label(calibration):
    """THREELINE_CALIBRATION: ``direct`` or "<file name> sha256=<hex>" of the calibration.json."""
    if calibration is None or (isinstance(calibration, (str, os.PathLike)) and not os.fspath(calibration)):
        return "direct"
    if not isinstance(calibration, (str, os.PathLike)):
        return "in-memory calibration"
    from ..io.calibration_io import calibration_path
    path = calibration_path(os.fspath(calibration))
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    return f"{os.path.basename(path)} sha256={digest}"


def default_height(mission, dem=None):
    """docs/formats.md: the mean height of the mission's ground points, or of ``dem`` when the
    mission has none (m, ellipsoidal)."""
    gp = mission.ground_points
    if gp is not None and len(gp.ids):
        return float(np.mean(gp.xyz[:, 2]))
    if dem:
        from ..geometry.footprint import dem_region
        from ..geometry.terrain import Dem
        try:
            d = Dem.open(dem, region=dem_region(mission, dem))
        except ValueError as exc:
            raise InputError(f"DEM {dem}: {exc}") from None
        if np.isfinite(d.array).any():
            return float(np.nanmean(d.array))
        raise InputError(f"DEM {dem}: holds no valid height")
    raise InputError("HEIGHT is needed: the mission has no ground points and no DEM was given")


def check_height(height, model, crs, reference=None):
    """InputError when the plane is not below the aircraft or far from the terrain
    (more than the flying height away from the ``reference`` terrain height)."""
    _, h_pc = strip_track(model, crs)
    if reference is None:
        lo, hi = -np.inf, h_pc - 50.0
    else:
        agl = h_pc - reference
        lo, hi = reference - agl, reference + 0.5 * agl
    if not (lo <= height <= hi):
        where = f"the perspective centres are at {h_pc:.1f} m"
        if reference is not None:
            where += f", the terrain at {reference:.1f} m"
        raise InputError(f"HEIGHT {height:.1f} m is far outside the terrain ({where}; "
                         f"accepted {lo:.1f} .. {hi:.1f} m)")


def nadir_gsd(model, crs, height):
    """Ground sampling distance (m) of a detector at the plane, mean over the strip."""
    _, h_pc = strip_track(model, crs)
    return float((h_pc - height) * model.camera.pixel_size_mm / model.camera.focal_length_mm)


@contextlib.contextmanager
def _cv_single_thread():
    """OpenCV on one thread inside the block (restored after) when the windows run in
    our thread pool: OpenCV's own threads inside each remap / gemm / resize would only
    add hand-over and spinning."""
    n = cv2.getNumThreads()
    if workers() > 1:
        cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(n)


def rectify_model(model, channel, image_path, grid: RectifiedGrid, crs, output, method="indirect",
                  resampling="bilinear", metadata=None, settings=None, progress=None, cog=False, geometry=None,
                  bands="all"):
    """Write the rectified image of ``channel`` of the strip ``model`` on ``grid`` to
    ``output`` (GeoTIFF: the channel image's bands, then an alpha band). ``geometry``:
    the :class:`ChannelGeometry` of this channel on this grid when the caller has built
    it already (the DTM's tiles use the same). ``bands``: the image bands rectified
    (1-based, or "all"); more than ``BANDS_PER_PASS`` are rectified in passes of that
    many over the whole grid (the band loop's line cache holds every band it reads).
    Returns a summary dict (sizes, seconds, Mpixel/s, cells solved exactly)."""
    if geometry is not None and (geometry.channel != channel or geometry.grid is not grid
                                 or geometry.model is not model):
        raise ValueError("rectify_model: the geometry given is of another channel, grid or strip")
    progress = Progress.wrap(progress)
    st = settings or RectifySettings()
    check_method(method, METHODS, resampling)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    source = SourceLines.of_channel(image_path, model, channel, bands)
    image_bands = source.bands
    passes = [image_bands[k:k + BANDS_PER_PASS] for k in range(0, len(image_bands), BANDS_PER_PASS)]
    prep, work = progress.split(1, 20)
    prep.set(0.0, "rectification: geometry")
    geom = geometry or ChannelGeometry(model, channel, grid, crs)
    prep.set(1.0)
    stats = {"cpu_geometry": time.process_time() - cpu_start}
    band = max(512, (st.band_cols // 512) * 512)
    col_bands = [(c, min(grid.cols, c + band)) for c in range(0, grid.cols, band)]
    md = rectify_metadata(grid, method, resampling, metadata)
    wrows = st.idw_tile if method == "direct" else st.window_rows
    with _cv_single_thread(), GeoTiffWriter(output, grid.cols, grid.rows, grid.geotransform, crs.wkt(),
                                            source.dtype, bands=len(image_bands), alpha=True, metadata=md,
                                            band_descriptions=source.descriptions(), cog=cog) as writer, \
            ThreadPoolExecutor(max_workers=workers()) as pool:
        writer.in_passes(len(passes[0]))
        steps = [(k, cb) for k in range(len(passes)) for cb in col_bands]
        # the previous band is written window by window as its results come in, while
        # this band's windows already wait in the pool behind them: the workers do not
        # idle at a band's end, nor during the last band's writing
        previous, futures = None, []
        try:
            for (k, (c0, c1)), p in work.steps(steps, "rectifying band"):
                if k and c0 == 0:
                    source = source.with_bands(passes[k])        # the next pass of image bands
                # the source lines this band can see, read once through the sliding cache
                # (views of the previous cache stay valid: it is replaced, not overwritten)
                with _phase(stats, "read"):
                    la, lb = _band_lines(geom, c0, c1, grid.rows)
                    crop = source.lines(la, lb + 1)
                windows = [(r, min(grid.rows, r + wrows)) for r in range(0, grid.rows, wrows)]

                def run(rw, c0=c0, c1=c1, crop=crop, p=p, source=source):
                    p.check()
                    return rectify_window(geom, source, c0, c1, rw[0], rw[1], st, method, resampling, crop,
                                          stats)

                futures = [pool.submit(run, rw) for rw in windows]
                if previous:
                    _write_band(writer, stats, *previous, check=p.check)
                previous = (c0, windows, futures, k * BANDS_PER_PASS)
                p.check()
            if previous:
                _write_band(writer, stats, *previous, check=progress.check)
        except BaseException:
            # a cancel or a failed window: the windows still queued are not run
            for f in futures + (previous[2] if previous else []):
                f.cancel()
            raise
        progress.text("rectification: overviews")
        cpu_finish = time.process_time()
    # the writer's last tiles and its overviews (all threads: nothing else runs then)
    stats["cpu_finish"] = time.process_time() - cpu_finish
    stats["cpu_total"] = time.process_time() - cpu_start
    seconds = time.perf_counter() - t_start
    n = grid.cols * grid.rows
    return {"cols": grid.cols, "rows": grid.rows, "pixel_size_m": grid.pixel_size, "plane_h_m": grid.plane_h,
            "track_deg": grid.track_deg, "seconds": seconds, "mpixel_per_s": n / seconds / 1e6,
            "method": method, "threads": workers(), "bands": len(image_bands), **stats}


def _write_band(writer, stats, c0, windows, futures, band0=0, check=None):
    """The windows of the band starting at column ``c0`` into ``writer`` (image bands
    from ``band0``, 0-based), each as soon as its future is done, in row order;
    ``check`` (raises on cancel) before each."""
    for (r0, r1), f in zip(windows, futures):
        if check is not None:
            check()
        data, valid = f.result()
        with _phase(stats, "write"):
            writer.write(bands_first(data), c0, r0, alpha=valid, band0=band0)


def rectify(mission, output, strip=None, channel="nadir", calibration=None, height=None, pixel_size=None,
            method="indirect", resampling="bilinear", dem=None, trajectories=None, ins_grade="navigation",
            settings=None, progress=None):
    """threeline:rectify: ``channel`` of ``strip`` (default the first) of a mission (path or
    loaded Mission) onto the plane h = ``height`` (default per docs/formats.md) with pixels of
    ``pixel_size`` m (default the nadir GSD on the plane), written to ``output``."""
    from ..ins.orientation import strip_models
    progress = Progress.wrap(progress)
    m, strip, sdef = product_inputs(mission, output, strip, channel, pixel_size, method, METHODS, resampling)
    channel = sdef.camera.resolve_channel(channel)       # a view (nadir) names the camera's channel
    orient, rest = progress.split(1, 10)
    orient.set(0.0, "orientation of the strip")
    model = strip_models(m, calibration, trajectories, ins_grade=ins_grade, names=[strip], progress=orient)[strip]
    orient.set(1.0)
    crs = m.mission_crs()
    grid = rectify_prechecks(m, model, crs, height, pixel_size, dem)
    progress.info(f"grid {grid.cols} x {grid.rows} px of {grid.pixel_size:.4f} m on h = {grid.plane_h:.3f} m, "
                  f"track {grid.track_deg:.3f} deg")
    summary = rectify_model(model, channel, sdef.images[channel], grid, crs, output, method, resampling,
                            strip_metadata(strip, channel, calibration), settings, rest)
    if summary["bands"] > 1:
        progress.info(f"{sdef.images[channel]}: its {summary['bands']} bands rectified (bands 1 .. "
                      f"{summary['bands']} of the product, then the alpha band)")
    summary.update(strip=strip, channel=channel, output=os.fspath(output))
    return summary


def rectify_prechecks(mission, model, crs, height=None, pixel_size=None, dem=None) -> RectifiedGrid:
    """The grid of a rectification of ``model`` (a strip of ``mission``) after the checks
    that need its orientation: HEIGHT (default per docs/formats.md: the ground points',
    else the ``dem``'s mean height) below the aircraft and near the terrain
    (:func:`check_height`), PIXEL_SIZE (default the nadir GSD on the plane); InputError
    names the parameter otherwise."""
    reference = None
    try:
        reference = default_height(mission, dem)
    except InputError:
        if height is None:
            raise
    height = float(reference if height is None else height)
    check_height(height, model, crs, reference)
    if pixel_size is None:
        pixel_size = nadir_gsd(model, crs, height)
    return rectified_grid(model, height, float(pixel_size), crs)


def rectify_metadata(grid: RectifiedGrid, method, resampling, extra=None):
    """The THREELINE_* metadata items of a rectified image on ``grid`` (docs/formats.md,
    section 5 "Rectified image"), ``extra`` items added (:func:`strip_metadata`)."""
    md = {"THREELINE_PRODUCT": "rectified", "THREELINE_PLANE_H": f"{grid.plane_h:.3f}",
          "THREELINE_TRACK_DEG": f"{grid.track_deg:.6f}", "THREELINE_METHOD": method,
          "THREELINE_PIXEL_SIZE": f"{grid.pixel_size:.6f}"}
    if method == "indirect":
        md["THREELINE_RESAMPLING"] = resampling
    md.update(extra or {})
    return md


def strip_metadata(strip, channel, calibration):
    """THREELINE_STRIP, THREELINE_CHANNEL and THREELINE_CALIBRATION (:func:`calibration_label`)."""
    return {"THREELINE_STRIP": strip, "THREELINE_CHANNEL": channel,
            "THREELINE_CALIBRATION": calibration_label(calibration)}


def check_method(method, methods, resampling):
    """InputError naming METHOD or RESAMPLING when one is not among the options."""
    if method not in methods:
        raise InputError(f"METHOD must be one of {', '.join(methods)}, got {method!r}")
    if resampling not in RESAMPLINGS:
        raise InputError(f"RESAMPLING must be one of {', '.join(RESAMPLINGS)}, got {resampling!r}")


def product_inputs(mission, output, strip, channel, pixel_size, method, methods, resampling):
    """(Mission, strip name, StripDefinition) of a product of one channel of one strip
    (rectify, ortho), after the checks every such product makes: the strip (default the
    first) and its channel image exist, PIXEL_SIZE > 0, METHOD in ``methods``,
    RESAMPLING known, OUTPUT a GeoTIFF outside the mission; InputError/OutputError
    name the parameter otherwise."""
    from ..io.mission_io import Mission, load_mission, select_strip
    m = mission if isinstance(mission, Mission) else load_mission(mission)
    strip, sdef = select_strip(m, strip, channel)
    check_grid_crs(m)
    if pixel_size is not None and not pixel_size > 0:
        raise InputError(f"PIXEL_SIZE must be > 0 m, got {pixel_size}")
    check_method(method, methods, resampling)
    _check_output(output, m)
    return m, strip, sdef


def check_grid_crs(mission):
    """The products' grids (rectified, ortho, DTM) are laid out in mission-CRS units with
    pixel sizes in metres: a geographic mission CRS (degrees) or a projected one in other
    units (US feet) is refused with an InputError naming it (a grid of degrees came out
    as a 1 x 1 image before)."""
    crs = mission.mission_crs()
    if crs.is_geographic:
        raise InputError(f"{mission.path}: the mission CRS {mission.crs} is geographic (degrees); rectified "
                         "images, orthos and DTMs are laid out on grids in metres: give the mission a projected "
                         "CRS in metres (the UTM zone of the area, for example)")
    to_m = float(crs.srs.GetLinearUnits())
    if abs(to_m - 1.0) > 1e-9:
        raise InputError(f"{mission.path}: the unit of the mission CRS {mission.crs} is "
                         f"{crs.srs.GetLinearUnitsName()} ({to_m:g} m); rectified images, orthos and DTMs "
                         "are laid out on grids in metres: give the mission a projected CRS in metres")


def _check_output(output, mission):
    out = os.path.abspath(os.fspath(output))
    if not out.lower().endswith((".tif", ".tiff")):
        raise OutputError(f"OUTPUT {output}: a GeoTIFF (.tif) is written")
    folder = os.path.abspath(mission.folder)
    if out == folder or out.startswith(folder + os.sep):
        raise OutputError(f"OUTPUT {output} lies inside the mission folder {folder}; "
                         "no algorithm writes into its input mission")
