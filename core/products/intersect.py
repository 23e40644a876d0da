"""Point determination: measurements in rectified (or original) images -> 3-D points
(reference paper, section 4.2; docs/formats.md, section 5 "rectified_measurements.csv",
"Intersected points"). Method, weights and figures: docs/intersect.md.

1. :func:`back_project`: a point measured in a rectified image is a point (x, y, h) of
   its plane, the surface of constant ellipsoidal height h of the mission CRS
   (docs/conventions.md). It is taken to the m frame (:class:`MissionCrs`) and brought
   back into the original strip by the scan-line search of section 4.2: the roots of the
   along-track offset are bracketed on a coarse pose grid cached per strip
   (:func:`..geometry.projection.line_start`, the bracketing of ``ground_to_image``,
   which flags double images), then Newton's method on the line finishes them for all
   channels of a strip at once (:class:`BackProjector`). A plane point the channel
   images more than once (scan lines folding back, docs/formats.md, section 4) is left out and
   named. Its weight: ``sigma_m`` (isotropic on the plane) becomes the image covariance
   ``sigma_m^2 J J^T`` with the local plane -> image Jacobian ``J = d(line, sample)/
   d(x, y)``; without ``sigma_m``, 0.3 px in line and sample of the original strip.
2. :func:`intersect_points`: the rays of each id intersected by weighted least squares
   in image space: the unknown is the point X (m frame), the observations the
   (line, sample) of its rays, the model the collinearity of docs/formats.md, section 3 with the
   line solved from the along-track condition (:class:`LinearizedImage`: exact at the
   image lines, first order in the line about them), weights ``W = C^-1`` per ray.
   Gauss-Newton from the linear multi-ray intersection (the point nearest all rays),
   linearized first about the observed lines, then about the computed ones; analytic
   Jacobian (:meth:`LinearizedImage.jacobian`); one loop (:func:`_gauss_newton`) for
   this function and the DTM's :func:`intersect_dense`. Cofactors ``Qxx = (A^T W A)^-1``, NOT scaled by the
   residuals (docs/formats.md: sigmas propagated from the measurement sigmas), propagated to the
   mission CRS through the Jacobian of m -> CRS.
3. Blunder test (points with 3+ rays): normalized residuals ``w = v / sqrt(Qvv_ii)``,
   ``Qvv = C - A Qxx A^T`` per image coordinate (Baarda's w-test for uncorrelated
   coordinates); the ray with the largest |w| above ``w_critical`` (3.29, alpha 0.1 %) is
   rejected and the point re-intersected, repeated while 3+ rays remain. A point seen
   once per channel of one strip has 3 line coordinates for 2 unknowns (along track,
   height): its line residuals are nearly proportional and their |w| alike, so a line
   blunder may not be attributable to a ray; such a point (another ray within 0.8 of
   the largest |w|) is left out whole and named, as the adjustment does
   (core/adjustment/quality.py).

Residuals are computed - observed, original strip pixels. Every id that yields no
point is returned in ``left_out`` with its reason; nothing is dropped silently.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, OutputError
from ..geometry.sensor_model import offset_jacobian
from ..geometry.projection import (DOUBLE, NO_SOLUTION, NOT_CONVERGED, OK, OUTSIDE, along_track_offset,
                                   describe_flags, line_start, pose_grid)
from ..io.errors import MissionFileError
from ..io.measurements_io import Measurements, read_measurements
from ..linalg import inverse_sym3
from ..io.rectified_measurements_io import RectifiedMeasurements, read_rectified_measurements, subset_rows
from ..progress import Progress

DEFAULT_SIGMA_PX = 0.3
W_CRITICAL = 3.29          # Baarda, alpha = 0.1 % two-sided
AMBIGUOUS_RATIO = 0.8      # another ray tests this high: the blunder cannot be pinned
MIN_RAYS = 2
JACOBIAN_STEP_M = 0.05     # forward-difference step of the plane (x, y) -> m frame Jacobian (m)
FIRST_PASS_TOL_M = 0.02    # Gauss-Newton tolerance of the first linearization pass (m)
JACOBIAN_SPREAD_M = 5000.0  # intersect_dense: one m -> CRS Jacobian for points within this (m)
LOCAL_FIT_M = 1000.0       # m_to_crs_local: a quadratic m -> CRS for points within this (m) ...
LOCAL_FIT_TOL = 1e-5       # ... when it agrees with the exact map to this (CRS units, m) ...
LOCAL_FIT_MIN = 2000       # ... for at least this many points (fewer: the exact map is as cheap)


@dataclass
class Rays:
    """Observations of :func:`intersect_points`: ``ids``, ``strip``, ``channel`` (N,) str;
    ``line``, ``sample`` (N,) original strip pixels; ``cov`` (N,2,2) px^2 of
    (line, sample). ``files`` / ``rows``: file and physical line of each measurement
    (for messages; None in memory); ``linearization``: a :class:`LinearizedImage` at
    (within 1e-9 lines of) the observed lines, when the back-projection made one."""

    ids: np.ndarray
    strip: np.ndarray
    channel: np.ndarray
    line: np.ndarray
    sample: np.ndarray
    cov: np.ndarray
    files: np.ndarray | None = None
    rows: np.ndarray | None = None
    linearization: "LinearizedImage | None" = None

    def __post_init__(self):
        for k in ("ids", "strip", "channel"):
            setattr(self, k, np.asarray(getattr(self, k), dtype=object))
        self.line, self.sample = np.asarray(self.line, float), np.asarray(self.sample, float)
        self.cov = np.asarray(self.cov, float).reshape(-1, 2, 2)

    def __len__(self):
        return len(self.ids)

    def subset(self, mask) -> "Rays":
        return subset_rows(self, mask)

    @classmethod
    def from_measurements(cls, m: Measurements) -> "Rays":
        """Rays of original-pixel measurements (measurements.csv): ``sigma_px^2 I``."""
        cov = np.zeros((len(m), 2, 2))
        cov[:, 0, 0] = cov[:, 1, 1] = m.sigma_px ** 2
        return cls(m.ids, m.strip, m.channel, m.line, m.sample, cov, m.files, m.lines)

    def label(self, i) -> str:
        return f"{self.strip[i]}/{self.ids[i]}/{self.channel[i]}"


@dataclass
class IntersectionResult:
    """Points (P,): ``ids``, ``X_m`` (P,3), ``cov_m`` (P,3,3) m^2, ``xyz`` (P,3) and
    ``sigma`` (P,3) mission CRS (None without a CRS), ``n_rays`` (P,), ``rmse_px`` (P,).
    Rays (N, the input order): ``point`` (index into ids, -1 for a left-out id),
    ``residuals`` (N,2) px computed - observed (NaN where not computed), ``w`` (N,2)
    normalized residuals (NaN: untested), ``rejected`` (N,) bool. ``left_out``: [{"id",
    "reason"}]; ``rejections``: [{"ray", "id", "strip", "channel", "w_line", "w_sample"}]."""

    ids: np.ndarray
    X_m: np.ndarray
    cov_m: np.ndarray
    xyz: np.ndarray | None
    sigma: np.ndarray | None
    n_rays: np.ndarray
    rmse_px: np.ndarray
    point: np.ndarray
    residuals: np.ndarray
    w: np.ndarray
    rejected: np.ndarray
    left_out: list = field(default_factory=list)
    rejections: list = field(default_factory=list)


class LinearizedImage:
    """Image coordinates of points in given rays' channels, to first order in the line
    about the lines ``lines`` (one per ray): with the poses of lines l - h, l, l + h
    (one pose evaluation per strip for all rays), a point X has the along-track offset
    dx(l) and sample s(l) of :func:`..geometry.projection.along_track_offset`, and its
    image line is the Newton step ``l - dx(l) / dx'(l)``, its sample ``s(l) + s'(l) dl``.
    Exact where dx(l) = 0, i.e. when ``lines`` are the point's image lines; the
    intersection therefore re-linearizes at the computed lines (second pass)."""

    def __init__(self, models, strip, channel, lines, h=0.5, poses=None, groups=None):
        self.models, self.h = models, float(h)
        self.strip = np.asarray(strip, dtype=object)
        self.channel = np.asarray(channel, dtype=object)
        self.lines = lines = np.asarray(lines, float)
        self.n = n = self.lines.size
        self.groups = _groups(self.strip, self.channel) if groups is None else groups
        if poses is None:
            # poses (3, n, ...) of the lines l - h, l, l + h: one evaluation per strip
            strips = {}
            for st, _, k in self.groups:
                strips.setdefault(st, []).append(k)
            if len(strips) == 1:
                # one strip (the DTM's rays): its poses are the arrays, nothing scattered
                x, r = models[next(iter(strips))].pose(np.concatenate([lines - h, lines, lines + h]))
                poses = (x.reshape(3, n, 3), r.reshape(3, n, 3, 3))
            else:
                X0, R = np.full((3, n, 3), np.nan), np.full((3, n, 3, 3), np.nan)
                for st, ks in strips.items():
                    k = ks[0] if len(ks) == 1 else np.concatenate([np.arange(n)[i] for i in ks])
                    lk = self.lines[k]
                    x, r = models[st].pose(np.concatenate([lk - h, lk, lk + h]))
                    X0[:, k], R[:, k] = x.reshape(3, lk.size, 3), r.reshape(3, lk.size, 3, 3)
                poses = (X0, R)
        self.X0, self.R = poses

    def __getitem__(self, idx) -> "LinearizedImage":
        """The same linearization for the rays ``idx`` (no pose evaluation)."""
        return LinearizedImage(self.models, self.strip[idx], self.channel[idx], self.lines[idx], self.h,
                               (self.X0[:, idx], self.R[:, idx]))

    def at(self, lines) -> "LinearizedImage":
        """The same rays linearized about other lines (NaN: keep this one's line)."""
        lines = np.asarray(lines, float)
        return LinearizedImage(self.models, self.strip, self.channel, np.where(np.isfinite(lines), lines, self.lines),
                               self.h, groups=self.groups)

    @staticmethod
    def concatenate(items) -> "LinearizedImage":
        a = items[0]
        return LinearizedImage(a.models, np.concatenate([i.strip for i in items]),
                               np.concatenate([i.channel for i in items]), np.concatenate([i.lines for i in items]),
                               a.h, (np.concatenate([i.X0 for i in items], axis=1),
                                     np.concatenate([i.R for i in items], axis=1)))

    def center_pose(self, k):
        """(X0, R_c^m) of the lines themselves for the rays ``k``."""
        return self.X0[1, k], self.R[1, k]

    def _offsets(self, s, c, k, X, poses=(0, 1, 2)):
        """[(dx, sample)] of points X (rays k) at the poses ``poses`` of their lines."""
        return [along_track_offset(self.models[s], c, None, X, pose=(self.X0[j, k], self.R[j, k])) for j in poses]

    def image(self, X):
        """(..., n, 2) (line, sample) of points X (..., n, 3) in m, one per ray (leading
        axes: several point sets evaluated in one pass)."""
        X = np.asarray(X, float)
        lead = X.shape[:-2]
        Xs = X.reshape(-1, self.n, 3)
        out = np.full((Xs.shape[0], self.n, 2), np.nan)
        for s, c, k in self.groups:
            for j in range(Xs.shape[0]):
                (dx0, s0), (dx1, s1), (dx2, s2) = self._offsets(s, c, k, Xs[j, k])
                out[j, k] = self._newton_step(k, dx0, dx1, dx2, s0, s1, s2)[0]
        return out.reshape(lead + (self.n, 2))

    def _newton_step(self, k, dx0, dx1, dx2, s0, s1, s2):
        """((m,2) image, dx' per line, s' per line, dl) of the rays k from their offsets
        and samples at the three poses (class docstring)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            ddx = (dx2 - dx0) / (2 * self.h)
            ds = (s2 - s0) / (2 * self.h)
            dl = -dx1 / ddx
        return np.column_stack([self.lines[k] + dl, s1 + ds * dl]), ddx, ds, dl

    def jacobian(self, X, rays=None):
        """(image (n,2) as :meth:`image`, A (n,2,3) = d(line, sample)/dX px per m) of
        points X (n,3), one per ray (``rays``: only those rays, sorted indices, X one
        point per such ray; their (image, A) in that order), analytic: the image line solves dx(X, l) = 0, so
        (implicit function; paper section 4.2, the along-track condition of the
        scan-line search)

            d line / dX   = -(d dx / dX) / dx',    d sample / dX = d s / dX + s' d line / dX

        with d dx / dX, d s / dX at the fixed pose of the ray's line (the collinearity
        derivative, :func:`..geometry.sensor_model.offset_jacobian`) and the line
        derivatives dx', s' from the pose change between the lines l - h and l + h (as
        :meth:`image`). At the rays' image lines (dx(l) = 0: every pass's converged
        point, the covariance) this is the derivative of :meth:`image` itself; away from
        them it leaves out the change of those derivatives along the line (relative
        size |dl| / (lines over which the pose turns noticeably)), which moves only the
        iterates, not the point Gauss-Newton converges to."""
        X = np.asarray(X, float)
        m = self.n if rays is None else rays.size
        img, A = np.full((m, 2), np.nan), np.full((m, 2, 3), np.nan)
        for s, c, k in self.groups:
            if rays is None:
                out = k
            else:
                # the requested rays (sorted) of this group, and where they go in the output
                if isinstance(k, slice):
                    out = slice(*np.searchsorted(rays, [k.start, k.stop]))
                else:
                    out = np.flatnonzero(np.isin(rays, k, assume_unique=True))
                k = rays[out]
                if not k.size:
                    continue
            Xk = X[out]
            (dx0, s0), (dx2, s2) = self._offsets(s, c, k, Xk, (0, 2))
            dx1, s1, G = offset_jacobian(self.models[s].camera, c, Xk, (self.X0[1, k], self.R[1, k]))
            img[out], ddx, ds, _ = self._newton_step(k, dx0, dx1, dx2, s0, s1, s2)
            with np.errstate(invalid="ignore", divide="ignore"):
                a_line = G[:, 0] / -ddx[:, None]
            A[out, 0] = a_line
            A[out, 1] = G[:, 1] + ds[:, None] * a_line
        return img, A


def _groups(strip, channel):
    """[(strip, channel, rays)] of the rays' (strip, channel) pairs; ``rays`` a slice where
    a pair's rays are contiguous (views of the per-ray arrays, no copies), else indices."""
    n = strip.size
    if not n:
        return []
    cut = np.flatnonzero((strip[1:] != strip[:-1]) | (channel[1:] != channel[:-1])) + 1
    starts, ends = np.concatenate([[0], cut]), np.concatenate([cut, [n]])
    runs = {}
    for a, b in zip(starts, ends):
        runs.setdefault((strip[a], channel[a]), []).append((int(a), int(b)))
    out = []
    for (s, c), rs in sorted(runs.items()):
        k = slice(*rs[0]) if len(rs) == 1 else np.concatenate([np.arange(a, b) for a, b in rs])
        out.append((s, c, k))
    return out


def image_coordinates(models, strip, channel, X, lines):
    """(n,2) image coordinates of points X (n,3) in their rays' channels, from start
    lines near their images: two :class:`LinearizedImage` passes (the second at the
    lines of the first), exact to second order in the first pass's line error."""
    first = LinearizedImage(models, strip, channel, lines).image(X)[:, 0]
    return LinearizedImage(models, strip, channel, np.where(np.isfinite(first), first, lines)).image(X)


class BackProjector:
    """Plane points of the mission CRS -> original strip pixels (paper section 4.2).

    The scan-line search brackets the line of every point on a coarse pose grid per
    strip, cached on first use (:func:`..geometry.projection.line_start`, which also
    flags double images as :func:`..geometry.projection.ground_to_image` does), and
    Newton's method on the along-track offset finishes it, for all channels of a strip
    together: one pose evaluation per iteration for all rays (:class:`LinearizedImage`),
    so a single point takes a few pose evaluations and no whole-strip work.
    """

    def __init__(self, models: dict, mission_crs, tol_lines=1e-9, max_iter=12):
        self.models = models
        self.crs = mission_crs
        self.tol, self.max_iter = float(tol_lines), int(max_iter)
        self._grids = {}

    def grid(self, strip):
        if strip not in self._grids:
            self._grids[strip] = pose_grid(self.models[strip])
        return self._grids[strip]

    def project(self, strip, channel, xyz, details=False):
        """(lines, samples, flags) of mission-CRS points (N,3) in the named strips and
        channels ((N,) arrays or one name each). ``details``: also J (N,2,2) = d(line,
        sample)/d(x, y) on the plane h = const (NaN where not OK) and the
        :class:`LinearizedImage` of the solutions (the intersection starts from it)."""
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        n = xyz.shape[0]
        strip = np.broadcast_to(np.asarray(strip, dtype=object), (n,))
        channel = np.broadcast_to(np.asarray(channel, dtype=object), (n,))
        X_m = self.crs.crs_to_m(xyz)
        lines, flags = np.full(n, np.nan), np.zeros(n, np.int64)
        step = np.ones(n)
        for s, c in sorted({(a, b) for a, b in zip(strip, channel)}):
            k = np.flatnonzero((strip == s) & (channel == c))
            g = self.grid(s)
            lines[k], flags[k] = line_start(self.models[s], c, X_m[k], g)
            step[k] = g.lines[1] - g.lines[0]
        go = np.isfinite(lines)
        converged = np.zeros(n, bool)
        img = np.full((n, 2), np.nan)
        # the linearization of each ray's last iteration (within tol of its solution)
        lin_lines, X0, R = np.full(n, np.nan), np.full((3, n, 3), np.nan), np.full((3, n, 3, 3), np.nan)
        for _ in range(self.max_iter):
            k = np.flatnonzero(go & ~converged)
            if not k.size:
                break
            lin = LinearizedImage(self.models, strip[k], channel[k], lines[k])
            lin_lines[k], X0[:, k], R[:, k] = lines[k], lin.X0, lin.R
            new = lin.image(X_m[k])
            delta = np.clip(new[:, 0] - lines[k], -step[k], step[k])
            img[k] = new
            lines[k] = lines[k] + delta
            converged[k] = np.abs(delta) < self.tol
            go[k] &= np.isfinite(delta)
        samples = img[:, 1]
        flags |= np.where(np.isfinite(lines) & ~converged, NOT_CONVERGED, 0)
        flags |= np.where(~np.isfinite(lines), NO_SOLUTION, 0)
        lines = np.where(np.isfinite(lines) & go, lines, np.nan)
        for s, c in sorted({(a, b) for a, b in zip(strip, channel)}):
            k = np.flatnonzero((strip == s) & (channel == c))
            n_l, det = self.models[s].n_lines, self.models[s].camera.channel(c).detectors
            with np.errstate(invalid="ignore"):
                out = (lines[k] < -0.5) | (lines[k] > n_l - 0.5) | (samples[k] < -0.5) | (samples[k] > det - 0.5)
            flags[k] |= np.where(out, OUTSIDE, 0)
        if not details:
            return lines, samples, flags
        lin = LinearizedImage(self.models, strip, channel, lin_lines, poses=(X0, R))
        J = np.full((n, 2, 2), np.nan)
        k = np.flatnonzero(flags == OK)
        if k.size:
            d = 5e-7 if self.crs.is_geographic else JACOBIAN_STEP_M
            Xd = self.crs.crs_to_m(np.concatenate([xyz[k] + [d, 0, 0], xyz[k] + [0, d, 0]])).reshape(2, k.size, 3)
            D = np.stack([(Xd[0] - X_m[k]) / d, (Xd[1] - X_m[k]) / d], axis=2)          # (n,3,2)
            _, A = lin[k].jacobian(X_m[k])
            J[k] = A @ D
        return lines, samples, flags, J, lin


def back_project(models, mission_crs, meas: RectifiedMeasurements, projector=None, progress=None, chunk=2000):
    """(Rays, left_out) of plane measurements: each brought into its original strip by
    the scan-line search (:class:`BackProjector`); ``left_out`` lists {"id", "strip",
    "channel", "reason", "line"} of those with no unique image (double image, outside the
    strip, no solution), ``line`` naming the file line."""
    progress = Progress.wrap(progress)
    proj = projector or BackProjector(models, mission_crs)
    n = len(meas)
    line, sample = np.full(n, np.nan), np.full(n, np.nan)
    flags = np.zeros(n, np.int64)
    J = np.full((n, 2, 2), np.nan)
    lins = []
    for a, step in progress.steps(range(0, n, chunk), "back-projection"):
        sl = slice(a, a + chunk)
        line[sl], sample[sl], flags[sl], J[sl], lin = proj.project(meas.strip[sl], meas.channel[sl], meas.xyz[sl],
                                                                   details=True)
        lins.append(lin)
    good = flags == OK
    lost = lost_lines_of(models, mission_crs, meas, line, good)
    good &= ~lost
    cov = np.full((n, 2, 2), np.nan)
    cov[good] = DEFAULT_SIGMA_PX ** 2 * np.eye(2)
    given = good & np.isfinite(meas.sigma_m)
    cov[given] = meas.sigma_m[given, None, None] ** 2 * np.einsum("nij,nkj->nik", J[given], J[given])
    left = []
    for i in np.flatnonzero(~good):
        if lost[i]:
            why = (f"the plane point falls on lines missing from {meas.strip[i]} (a gap of its "
                   "line-time table, threeline:validatemission names it)")
        elif flags[i] & DOUBLE:
            why = (f"the plane point is imaged more than once by {meas.channel[i]} of {meas.strip[i]} "
                   "(scan lines fold back, docs/formats.md, section 4)")
        else:
            why = f"back-projection into {meas.strip[i]}/{meas.channel[i]} failed: {describe_flags(int(flags[i]))}"
        left.append({"id": str(meas.ids[i]), "strip": str(meas.strip[i]), "channel": str(meas.channel[i]),
                     "reason": why, "line": _where(meas, i)})
    rays = Rays(meas.ids[good], meas.strip[good], meas.channel[good], line[good], sample[good], cov[good],
                None if meas.files is None else meas.files[good], None if meas.lines is None else meas.lines[good],
                LinearizedImage.concatenate(lins)[good] if lins else None)
    return rays, left


def lost_lines_of(models, mission_crs, meas, line, good):
    """Bool (N,): plane points on lines the recorder lost (a gap of the strip's line-time
    table, :meth:`..geometry.line_times.LineTimes.gaps`): a solution inside the gap, or,
    where the search failed (Newton does not converge across the gap's kink), an
    along-track offset that changes sign between the gap's two lines."""
    lost = np.zeros(len(meas), bool)
    for s in np.unique(meas.strip):
        lt = models[s].line_times
        g = lt.gaps()
        if not g.size:
            continue
        k = np.flatnonzero(meas.strip == s)
        ok = good[k]
        lost[k[ok]] = lt.in_gap(line[k[ok]])
        bad = k[~ok]
        if bad.size:
            X = mission_crs.crs_to_m(meas.xyz[bad])
            for a, b, _ in g:
                for ch in np.unique(meas.channel[bad]):
                    j = meas.channel[bad] == ch
                    fa, _ = along_track_offset(models[s], ch, np.full(j.sum(), a), X[j])
                    fb, _ = along_track_offset(models[s], ch, np.full(j.sum(), b), X[j])
                    lost[bad[j]] |= fa * fb < 0
    return lost


def _where(table, i):
    if table.files is None or table.lines is None:
        return None
    return f"{os.path.basename(str(table.files[i]))} line {int(table.lines[i])}"


def linear_intersection(lin: "LinearizedImage", samples, pidx, n_points):
    """Point nearest the rays of each point (m frame), the start of Gauss-Newton:
    sum (I - u u^T) X = sum (I - u u^T) X0 over the unit ray directions u (docs/formats.md, section 3,
    ``R_c^m x_c`` at the poses of ``lin``'s lines); NaN where the rays are (nearly) parallel
    (condition bound of :func:`_inverse3` >= 1e10)."""
    M, b = _linear_system(lin, samples, pidx, n_points)
    Minv, _ = _inverse3(M, 1e10)
    return np.einsum("nij,nj->ni", Minv, b)


def _linear_system(lin: "LinearizedImage", samples, pidx, n_points):
    """(M (P,3,3), b (P,3)) of :func:`linear_intersection`: M X = b."""
    M = np.zeros((n_points, 3, 3))
    b = np.zeros((n_points, 3))
    for s, c, k in lin.groups:
        X0, R = lin.center_pose(k)
        d = np.einsum("nij,nj->ni", R, lin.models[s].camera.ray_c(c, samples[k]))
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        P = np.eye(3) - u[:, :, None] * u[:, None, :]
        M += _sum_by(pidx[k], P, n_points)
        b += _sum_by(pidx[k], np.einsum("nij,nj->ni", P, X0), n_points)
    return M, b


def _sum_by(index, values, n):
    """(n, ...) sums of ``values`` (k, ...) by ``index`` (k,): np.add.at's result, by
    np.bincount per component (several times faster)."""
    flat = values.reshape(values.shape[0], -1)
    out = np.empty((n, flat.shape[1]))
    for j in range(flat.shape[1]):
        out[:, j] = np.bincount(index, weights=flat[:, j], minlength=n)
    return out.reshape((n,) + values.shape[1:])


def _normal_equations(A, w, v, pidx, P):
    """(N (P,3,3) = sum A^T W A, g (P,3) = -sum A^T W v) over the given rays (A (k,2,3),
    v (k,2), point index pidx (k,)) of each point; ``w``: W per ray (k,2,2) or a scalar
    (W = w I). 6 + 3 sums by np.bincount (N is symmetric)."""
    AtW = w * np.swapaxes(A, 1, 2) if np.ndim(w) == 0 else np.einsum("nki,nkj->nij", A, w)   # (k,3,2)
    N = np.empty((P, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            N[:, i, j] = N[:, j, i] = np.bincount(pidx, AtW[:, i, 0] * A[:, 0, j] + AtW[:, i, 1] * A[:, 1, j], P)
    g = np.stack([np.bincount(pidx, -(AtW[:, i, 0] * v[:, 0] + AtW[:, i, 1] * v[:, 1]), P) for i in range(3)],
                 axis=1)
    return N, g


def _gauss_newton(lin: "LinearizedImage", obs, pidx, X, w, max_iter, tol_m, passes=2, lazy=False,
                  first_pass_steps=None):
    """Weighted Gauss-Newton (module docstring, step 2) for the points X (P,3 m; NaN rows:
    start from :func:`linear_intersection`) from the rays of ``lin`` (observations
    ``obs`` (n,2) original pixels, point index ``pidx`` (n,) in [0, P)), weights ``w``
    (W = C^-1 per ray (n,2,2), or a scalar: W = w I). Linearized in the line about the
    lines of ``lin`` (the observed ones), then ``passes`` - 1 times about the lines
    computed from the last pass's points (the first passes to ``FIRST_PASS_TOL_M``, or
    ``first_pass_steps`` steps each without a check: a step from the linear intersection
    lands within ~1e-4 m of that pass's point, whose lines are all the next pass needs);
    analytic Jacobian (:meth:`LinearizedImage.jacobian`); the 3 x 3 normal equations
    solved and inverted in closed form (:func:`_inverse3`, condition bound 1e12).
    ``lazy``: a point whose step fell below the tolerance is not evaluated again (its v,
    A and Qxx stay those of its last linearization, ``X_eval``), so a few slow points do
    not cost a whole evaluation. Returns (X, Qxx (P,3,3) = N^-1, v (n,2) computed -
    observed, A (n,2,3), ok (P,), the last LinearizedImage, X_eval (P,3): the points v, A
    and Qxx were evaluated at, before the last step); not ok: parallel rays, a failed
    projection, no convergence."""
    pidx = np.asarray(pidx, np.int64)
    P = X.shape[0]
    start = ~np.all(np.isfinite(X), axis=1)
    if start.any():
        X = X.copy()
        X[start] = linear_intersection(lin, obs[:, 1], pidx, P)[start]
    ok = np.all(np.isfinite(X), axis=1)

    n = pidx.size
    comp, A = np.full((n, 2), np.nan), np.full((n, 2, 3), np.nan)
    X_eval = X.copy()

    def evaluate(moved):
        # image and Jacobian of the rays whose point moved (the others' are current);
        # their bad rays (no image) take their points out
        r = np.flatnonzero(moved[pidx])
        comp[r], A[r] = lin.jacobian(X[pidx[r]], None if r.size == n else r)
        X_eval[moved] = X[moved]
        bad = ~np.all(np.isfinite(comp[r]), axis=1) | ~np.all(np.isfinite(A[r]), axis=(1, 2))
        ok[pidx[r[bad]]] = False

    def normals(r):
        # the normal equations over the rays r (all rays of their points)
        if r.size == n:
            return _normal_equations(A, w, comp - obs, pidx, P)
        return _normal_equations(A[r], w if np.ndim(w) == 0 else w[r], comp[r] - obs[r], pidx[r], P)

    converged = False
    Q_last = np.full((P, 3, 3), np.nan)       # lazy: N^-1 of each point's last linearization
    for pss in range(passes):
        if pss and lazy:
            # the lines of the last pass's points: its last image and Jacobian updated by
            # the last step (second order in a step below the pass's tolerance)
            lin = lin.at(comp[:, 0] + np.einsum("nj,nj->n", A[:, 0], X[pidx] - X_eval[pidx]))
        elif pss:
            lin = lin.at(lin.image(X[pidx])[:, 0])
        # the first pass only brings the lines close to the solution's
        tol = tol_m if pss == passes - 1 else max(tol_m, FIRST_PASS_TOL_M)
        active, moved, converged = ok.copy(), ok.copy(), False
        steps = first_pass_steps if first_pass_steps and pss < passes - 1 else max_iter
        for it in range(max_iter):
            if it == steps:
                break                            # a first pass cut short: its lines are close enough
            evaluate(moved)
            act = np.flatnonzero(active & ok)
            N, g = normals(np.flatnonzero((active & ok)[pidx]))
            Ninv, solvable_a = _inverse3(N[act], 1e12)
            if lazy:
                Q_last[act] = Ninv
            solvable = np.zeros(P, bool)
            solvable[act] = solvable_a
            ok &= solvable | ~active
            dX = np.zeros((P, 3))
            dX[act] = np.where(solvable_a[:, None], np.einsum("nij,nj->ni", np.nan_to_num(Ninv), g[act]), 0.0)
            X = X + dX
            active = solvable & (np.max(np.abs(dX), axis=1) > tol)
            moved = active if lazy else solvable
            if not active.any():
                converged = True
                break
    if not converged:
        evaluate(moved)
    # else: comp, A of the last iteration, before a step below tol_m
    if lazy:
        # the points evaluated after their last solve (no convergence) need their N^-1
        again = np.flatnonzero((moved & ok)[pidx]) if not converged else np.zeros(0, np.int64)
        if again.size:
            N, _ = normals(again)
            k = np.flatnonzero(moved & ok)
            Q_last[k], _ = _inverse3(N[k], 1e12)
        Qxx, inv = Q_last, np.all(np.isfinite(Q_last), axis=(1, 2))
    else:
        N, _ = normals(np.flatnonzero(ok[pidx]))
        Qxx, inv = _inverse3(N, 1e12)
    v = comp - obs
    ok &= inv
    v[~ok[pidx]] = np.nan
    return X, Qxx, v, A, ok, lin, X_eval


def _inverse3(M, max_cond):
    """(inverse (P,3,3), ok (P,)) of symmetric positive (semi)definite 3x3 matrices by the
    adjugate (:func:`..linalg.inverse_sym3`); ok where the bound
    tr(M)^3 / det(M) of the condition number (lambda_min >= det / tr^2) is below
    ``max_cond`` (NaN elsewhere): no SVD per matrix."""
    tr = np.trace(M, axis1=1, axis2=2)
    with np.errstate(invalid="ignore", over="ignore"):
        a, b, c, d, e, f = M[:, 0, 0], M[:, 0, 1], M[:, 0, 2], M[:, 1, 1], M[:, 1, 2], M[:, 2, 2]
        det = a * (d * f - e * e) - b * (b * f - c * e) + c * (b * e - c * d)
        ok = np.all(np.isfinite(M), axis=(1, 2)) & (det > 0) & (tr ** 3 < max_cond * det)
    inv = np.full_like(M, np.nan)
    if ok.any():
        inv[ok] = inverse_sym3(M[ok])
    return inv, ok


def intersect_dense(models, strip, channel, line, sample, pidx, n_points, sigma_px, mission_crs, max_iter=5,
                    tol_m=1e-3, passes=2, first_pass_steps=1):
    """The intersection of :func:`intersect_points` without blunder test for many points
    of one strip with equal isotropic weights (the DTM's matches): rays (N,) of
    ``channel`` (str per ray; rays of one channel best contiguous: their poses are then
    views, not copies), original pixels (``line``, ``sample``), point index ``pidx`` (N,)
    int in [0, ``n_points``), every point with 2+ rays; ``sigma_px`` per image
    coordinate (W = I / sigma_px^2). The same Gauss-Newton (:func:`_gauss_newton`, its
    ``passes``, from the point nearest the rays; the first pass ``first_pass_steps``
    steps without a convergence check: one evaluation per ray fewer, the points the
    same within 1e-4 m at p99.9 on the DTM bench, docs/dtm.md), with integer point indices and no object
    arrays in the loop, lazy (a point whose step fell below the tolerance is not evaluated
    again; the next pass linearized about the lines of the last image and Jacobian
    updated by that step instead of a new image evaluation). The residuals are those of
    the final point (the last step's linear change added: exact to second order in a step
    below ``tol_m``). Sigmas through one Jacobian
    of m -> CRS at the points' centroid when they lie within ``JACOBIAN_SPREAD_M`` (a
    tile: the frames turn by 1e-4 rad per 600 m; sigma changes < 1e-4 of itself), else
    per point; the points themselves through :func:`m_to_crs_local` (exact to 1e-5 m).
    Returns (xyz (P,3) mission CRS, sigma (P,3) mission CRS units, rmse_px (P,), ok (P,));
    NaN where not ok (parallel rays, failed projection)."""
    pidx = np.asarray(pidx, np.int64)
    P, n = int(n_points), pidx.size
    obs = np.column_stack([np.asarray(line, float), np.asarray(sample, float)])
    lin = LinearizedImage(models, np.full(n, strip, dtype=object), np.asarray(channel, dtype=object), obs[:, 0])
    w = 1.0 / float(sigma_px) ** 2
    X, Qxx, v, A, ok, _, X_eval = _gauss_newton(lin, obs, pidx, np.full((P, 3), np.nan), w, max_iter, tol_m, passes,
                                                lazy=True, first_pass_steps=first_pass_steps)
    v = v + np.einsum("nij,nj->ni", A, X[pidx] - X_eval[pidx])
    rmse = np.sqrt(np.bincount(pidx, np.sum(v ** 2, axis=1), P) / np.maximum(2 * np.bincount(pidx, None, P), 1))
    xyz, sigma = np.full((P, 3), np.nan), np.full((P, 3), np.nan)
    k = np.flatnonzero(ok)
    if k.size:
        xyz[k] = m_to_crs_local(mission_crs, X[k])
        if np.max(np.ptp(X[k], axis=0)) <= JACOBIAN_SPREAD_M:
            # m -> CRS turns by about spread / earth radius across the points: one Jacobian
            J = _crs_jacobian(mission_crs, np.mean(X[k], axis=0, keepdims=True))[1]
        else:
            J = _crs_jacobian(mission_crs, X[k])[1]
        sigma[k] = np.sqrt(np.einsum("nij,njk,nik->ni", np.broadcast_to(J, (k.size, 3, 3)), Qxx[k], J))
    rmse[~ok] = np.nan
    return xyz, sigma, rmse, ok


def normalized_residuals(v, A, cov, Qxx_rays):
    """w (n,2) = v / sqrt(diag(C - A Qxx A^T)) per image coordinate; NaN where the
    coordinate has (almost) no redundancy (Qvv_ii < 1e-3 C_ii)."""
    Qvv = cov - np.einsum("nij,njk,nlk->nil", A, Qxx_rays, A)
    d = np.diagonal(Qvv, axis1=1, axis2=2)
    c = np.diagonal(cov, axis1=1, axis2=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(d > 1e-3 * c, v / np.sqrt(np.maximum(d, 1e-300)), np.nan)


def intersect_points(models, rays: Rays, mission_crs=None, w_critical=W_CRITICAL, blunder_test=True,
                     max_iter=10, tol_m=1e-5, progress=None) -> IntersectionResult:
    """Intersect the rays of each id (module docstring, steps 2 and 3).

    ``models``: {strip: PushbroomModel}; ``rays``: original-pixel observations with
    covariances; ``mission_crs``: MissionCrs for ``xyz`` / ``sigma`` in the mission CRS
    (propagated through the Jacobian of m -> CRS). Ids with fewer than 2 rays, parallel
    rays, a failed projection or an unpinnable blunder are in ``left_out``.
    """
    progress = Progress.wrap(progress)
    n = len(rays)
    ids, inverse = np.unique(rays.ids.astype(str), return_inverse=True) if n else (np.array([], str), np.zeros(0, int))
    # points in the order of their first ray
    first = np.full(ids.size, n, np.int64)
    np.minimum.at(first, inverse, np.arange(n))
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    ids, pidx_all = ids[order], rank[inverse]
    P = ids.size
    active = np.ones(n, bool)
    rejected = np.zeros(n, bool)
    w_all = np.full((n, 2), np.nan)
    left = {}
    counts = np.bincount(pidx_all, minlength=P)
    for p in np.flatnonzero(counts < MIN_RAYS):
        k = np.flatnonzero(pidx_all == p)
        left[p] = (f"{counts[p]} ray ({', '.join(rays.label(i) for i in k)}): at least {MIN_RAYS} needed")
    alive = counts >= MIN_RAYS
    X = np.full((P, 3), np.nan)
    Qxx = np.full((P, 3, 3), np.nan)
    W_all = np.full((n, 2, 2), np.nan)
    good_cov = np.all(np.isfinite(rays.cov), axis=(1, 2)) & (np.linalg.det(rays.cov) > 0) if n else np.zeros(0, bool)
    W_all[good_cov] = np.linalg.inv(rays.cov[good_cov])
    for i in np.flatnonzero(~good_cov):
        p = pidx_all[i]
        left.setdefault(p, f"ray {rays.label(i)} has no valid covariance")
        alive[p] = False
    rejections = []
    comp_final = np.full((n, 2), np.nan)
    todo = alive.copy()
    start = True
    rounds = 0
    while todo.any():
        progress.check()
        rounds += 1
        sel = np.flatnonzero(active & todo[pidx_all])
        pts = np.flatnonzero(todo)
        local = np.full(P, -1)
        local[pts] = np.arange(pts.size)
        lp = local[pidx_all[sel]]
        X0 = np.full((pts.size, 3), np.nan) if start else X[pts]
        lin0 = rays.linearization[sel] if rays.linearization is not None else \
            LinearizedImage(models, rays.strip[sel], rays.channel[sel], rays.line[sel])
        obs = np.stack([rays.line[sel], rays.sample[sel]], axis=1)
        Xs, Qs, v, A, ok, _, _ = _gauss_newton(lin0, obs, lp, X0, W_all[sel], max_iter, tol_m)
        comp_final[sel] = v + np.stack([rays.line[sel], rays.sample[sel]], axis=1)
        X[pts], Qxx[pts] = Xs, Qs
        for p in pts[~ok]:
            left[p] = "the intersection did not converge (rays nearly parallel or projection failed)"
            alive[p] = False
        todo[:] = False
        start = False
        if not blunder_test:
            break
        with np.errstate(invalid="ignore"):
            w = normalized_residuals(v, A, rays.cov[sel], Qs[lp])
        nr = np.bincount(lp, minlength=pts.size)
        testable = (nr >= 3)[lp] & ok[lp]
        w_all[sel[testable]] = w[testable]          # the w of the last test each ray took part in
        aw = np.where(testable, np.nanmax(np.where(np.isfinite(w), np.abs(w), -1.0), axis=1), -1.0)
        for q in np.flatnonzero((nr >= 3) & ok):
            mine = np.flatnonzero(lp == q)
            best = mine[np.argmax(aw[mine])]
            if aw[best] <= w_critical:
                continue
            p = pts[q]
            others = aw[mine[mine != best]]
            if others.size and np.max(others) >= AMBIGUOUS_RATIO * aw[best]:
                left[p] = (f"blunder detected (|w| = {aw[best]:.1f}) but not attributable to one ray "
                           f"(rays {', '.join(rays.label(sel[i]) for i in mine)} test alike: proportional "
                           "residuals, e.g. a line blunder with a single along-track redundancy)")
                alive[p] = False
                continue
            i = sel[best]
            active[i], rejected[i] = False, True
            rejections.append({"ray": int(i), "id": str(rays.ids[i]), "strip": str(rays.strip[i]),
                               "channel": str(rays.channel[i]), "w_line": float(w[best, 0]),
                               "w_sample": float(w[best, 1])})
            todo[p] = True
        if rounds > 2 * max(int(counts.max(initial=0)), 1):
            break
    # final residuals of every ray of a point (rejected rays against the final point)
    keep = np.flatnonzero(alive)
    point = np.full(n, -1)
    point_index = np.full(P, -1)
    point_index[keep] = np.arange(keep.size)
    has = alive[pidx_all] if n else np.zeros(0, bool)
    point[has] = point_index[pidx_all[has]]
    # the active rays' image coordinates come from the last pass (linearized at their
    # computed lines: exact); rejected rays are projected again against the final point
    residuals = comp_final - np.stack([rays.line, rays.sample], axis=1)
    sel = np.flatnonzero(has & rejected)
    if sel.size:
        comp = image_coordinates(models, rays.strip[sel], rays.channel[sel], X[pidx_all[sel]], rays.line[sel])
        residuals[sel] = comp - np.stack([rays.line[sel], rays.sample[sel]], axis=1)
    residuals[~has] = np.nan
    used = has & active
    n_rays = np.bincount(point[used], minlength=keep.size) if keep.size else np.zeros(0, int)
    ss = np.bincount(point[used], weights=np.sum(residuals[used] ** 2, axis=1), minlength=keep.size) \
        if keep.size else np.zeros(0)
    rmse = np.sqrt(ss / np.maximum(2 * n_rays, 1))
    Xk, Qk = X[keep], Qxx[keep]
    xyz = sigma = None
    if mission_crs is not None and keep.size:
        xyz, J = _crs_jacobian(mission_crs, Xk)
        C = np.einsum("nij,njk,nlk->nil", J, Qk, J)
        sigma = np.sqrt(np.diagonal(C, axis1=1, axis2=2))
    elif mission_crs is not None:
        xyz, sigma = np.zeros((0, 3)), np.zeros((0, 3))
    left_out = [{"id": str(ids[p]), "reason": left[p]} for p in sorted(left)]
    return IntersectionResult(ids[keep], Xk, Qk, xyz, sigma, n_rays, rmse, point, residuals, w_all, rejected,
                              left_out, rejections)


def _quadratic_terms(u):
    """(n,10) monomials 1, u_i, u_i^2, u_i u_j of u (n,3)."""
    a, b, c = u[:, 0], u[:, 1], u[:, 2]
    return np.column_stack([np.ones_like(a), a, b, c, a * a, b * b, c * c, a * b, a * c, b * c])


def m_to_crs_local(mission_crs, X_m):
    """Mission-CRS points (P,3) of m-frame points X_m (P,3) within ``LOCAL_FIT_M`` of each
    other (a DTM tile's): a quadratic polynomial in X_m fitted by least squares to the
    exact map (:meth:`MissionCrs.m_to_crs`, geodetic conversion and projection) at the
    4 x 4 x 4 nodes of the points' bounding box and checked against it at 27 points
    between the nodes; the map's terms of third order (about d^3 / R^2 over a span d,
    R the earth radius: 2.5e-5 m at 1 km, 3e-7 m at 250 m) are all it leaves out. The
    exact map itself for fewer than ``LOCAL_FIT_MIN`` points, wider spreads, a geographic
    CRS, or when the check exceeds ``LOCAL_FIT_TOL`` (the fit's error bound, not a
    guess: the exact conversion is ~2 us per point, the polynomial ~0.1 us)."""
    X_m = np.asarray(X_m, float)
    if X_m.shape[0] < LOCAL_FIT_MIN or mission_crs.is_geographic:
        return mission_crs.m_to_crs(X_m)
    lo, hi = X_m.min(axis=0), X_m.max(axis=0)
    if np.max(hi - lo) > LOCAL_FIT_M:
        return mission_crs.m_to_crs(X_m)
    centre, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 1.0)
    nodes = np.stack(np.meshgrid(*[np.linspace(-1.0, 1.0, 4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    check = np.stack(np.meshgrid(*[np.array([-2 / 3, 0.0, 2 / 3])] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    exact = mission_crs.m_to_crs(centre + half * np.concatenate([nodes, check]))
    coef = np.linalg.lstsq(_quadratic_terms(nodes), exact[:nodes.shape[0]], rcond=None)[0]
    if not np.max(np.abs(_quadratic_terms(check) @ coef - exact[nodes.shape[0]:])) <= LOCAL_FIT_TOL:
        return mission_crs.m_to_crs(X_m)
    return _quadratic_terms((X_m - centre) / half) @ coef


def _crs_jacobian(mission_crs, X_m, step=1.0):
    """(mission CRS points (P,3), J (P,3,3) = d(crs)/d(m)) by forward differences."""
    P = X_m.shape[0]
    pts = np.concatenate([X_m] + [X_m + step * e for e in np.eye(3)])
    out = mission_crs.m_to_crs(pts).reshape(4, P, 3)
    J = np.stack([(out[j + 1] - out[0]) / step for j in range(3)], axis=2)
    return out[0], J


# --- files -------------------------------------------------------------------------
RECTIFIED_COLUMNS = {"x", "y", "h"}
PIXEL_COLUMNS = {"line", "sample"}


def read_point_measurements(path):
    """RectifiedMeasurements or Measurements of a file, told apart by its header
    (x, y, h: rectified_measurements.csv; line, sample: measurements.csv)."""
    from ..io.csv_table import read_header
    header, line = read_header(path)
    names = set(header)
    if RECTIFIED_COLUMNS <= names and not PIXEL_COLUMNS <= names:
        return read_rectified_measurements(path)
    if PIXEL_COLUMNS <= names and not RECTIFIED_COLUMNS <= names:
        return read_measurements(path)
    raise MissionFileError(path, "neither rectified_measurements.csv (id,strip,channel,x,y,h[,sigma_m]) nor "
                           f"measurements.csv (id,strip,channel,line,sample[,sigma_px]); header: {','.join(header)}",
                           line=line)


def check_names(meas, mission):
    """Raise MissionFileError (file, line, column) at the first measurement naming a
    strip the mission does not have or a channel its camera does not have."""
    strips = {s.name: s for s in mission.strips}
    for i in range(len(meas)):
        f = None if meas.files is None else meas.files[i]
        ln = None if meas.lines is None else int(meas.lines[i])
        s = strips.get(meas.strip[i])
        if s is None:
            raise MissionFileError(f, f"unknown strip '{meas.strip[i]}' (strips of the mission: "
                                   f"{', '.join(strips) or 'none'})", line=ln, column="strip")
        if meas.channel[i] not in s.camera.channels:
            raise MissionFileError(f, f"strip '{meas.strip[i]}' has no channel '{meas.channel[i]}' "
                                   f"(channels: {', '.join(s.camera.channel_names)})", line=ln, column="channel")


def pixel_rays(models, meas: Measurements):
    """(Rays, left_out) of original-pixel measurements; those outside their image are
    left out and named."""
    rays = Rays.from_measurements(meas)
    inside = np.ones(len(rays), bool)
    left = []
    for i in range(len(rays)):
        m = models[rays.strip[i]]
        det = m.camera.channel(rays.channel[i]).detectors
        if not (-0.5 <= rays.line[i] <= m.n_lines - 0.5 and -0.5 <= rays.sample[i] <= det - 0.5):
            inside[i] = False
            left.append({"id": str(rays.ids[i]), "strip": str(rays.strip[i]), "channel": str(rays.channel[i]),
                         "reason": f"({rays.line[i]:g}, {rays.sample[i]:g}) is outside the image "
                                   f"({m.n_lines} x {det})", "line": _where(meas, i)})
    return rays.subset(inside), left


def run_intersect(mission, calibration, measurements, output, residuals=None, trajectories=None,
                  ins_grade="navigation", w_critical=W_CRITICAL, progress=None) -> dict:
    """threeline:intersect: read the mission and the measurements (either format),
    orient the strips (:func:`..ins.orientation.strip_models`: CALIBRATION empty =
    direct georeferencing), back-project, intersect, write ``output`` (intersected
    points) and optionally ``residuals`` (per-ray residuals), each atomically.
    Returns a summary dict (counts, left-out ids with reasons, rejected rays, timings)."""
    from ..ins.orientation import strip_models
    from ..io.intersected_points_io import IntersectedPoints, write_intersected_points, write_ray_residuals
    from ..io.mission_io import load_mission

    progress = Progress.wrap(progress)
    p_load, p_bp, p_int, p_write = progress.split(1, 1, 3, 0.2)
    t0 = time.perf_counter()
    measurements, output = os.fspath(measurements), os.fspath(output)
    for out in filter(None, [output, residuals and os.fspath(residuals)]):
        if os.path.abspath(out) == os.path.abspath(measurements):
            raise OutputError(f"{out}: the output would overwrite the input measurements")
    m = load_mission(mission)
    for out in filter(None, [output, residuals and os.fspath(residuals)]):
        if os.path.abspath(out) == os.path.abspath(m.path):
            raise OutputError(f"{out}: the output would overwrite the mission file")
    meas = read_point_measurements(measurements)
    check_names(meas, m)
    if not len(meas):
        raise InputError(f"{measurements}: no measurements")
    used = sorted(set(meas.strip))
    warnings = []
    models = strip_models(m, calibration, trajectories, ins_grade=ins_grade, names=used, progress=p_load,
                          warnings=warnings)
    for w in warnings:
        progress.warning(str(w))
    crs = m.mission_crs()
    p_load.set(1.0)
    t1 = time.perf_counter()
    if isinstance(meas, RectifiedMeasurements):
        rays, left_rays = back_project(models, crs, meas, progress=p_bp)
        kind = "rectified"
    else:
        rays, left_rays = pixel_rays(models, meas)
        kind = "pixels"
    p_bp.set(1.0)
    t2 = time.perf_counter()
    res = intersect_points(models, rays, crs, w_critical=w_critical, progress=p_int)
    t3 = time.perf_counter()
    for r in left_rays:
        progress.warning(f"{r['id']} ({r['strip']}/{r['channel']}"
                         + (f", {r['line']}" if r.get("line") else "") + f"): ray left out: {r['reason']}")
    # ids whose every ray was left out never reached intersect_points
    seen = set(rays.ids.astype(str)) if len(rays) else set()
    lost = sorted({r["id"] for r in left_rays} - seen)
    left_out = res.left_out + [{"id": i, "reason": "no usable ray (" + "; ".join(
        r["reason"] for r in left_rays if r["id"] == i) + ")"} for i in lost]
    for r in left_out:
        progress.warning(f"point {r['id']} left out: {r['reason']}")
    for r in res.rejections:
        progress.warning(f"point {r['id']}: ray {r['strip']}/{r['channel']} rejected by the blunder test "
                         f"(w line {r['w_line']:.1f}, w sample {r['w_sample']:.1f})")
    if not len(res.ids):
        reasons = "; ".join(f"{r['id']}: {r['reason']}" for r in left_out[:5])
        raise InputError(f"{measurements}: no point could be intersected ({len(left_out)} ids left out: "
                         f"{reasons}{' ...' if len(left_out) > 5 else ''})")
    pts = IntersectedPoints(res.ids, res.xyz, res.sigma, res.n_rays, res.rmse_px)
    p_write.check()
    if residuals:
        write_ray_residuals(os.fspath(residuals), rays.ids, rays.strip, rays.channel, rays.line, rays.sample,
                            res.residuals, res.w, res.rejected)
    write_intersected_points(output, pts)
    p_write.set(1.0)
    return {"input": kind, "crs": m.crs, "measurements": len(meas), "rays": len(rays), "points": int(len(res.ids)),
            "left_out": left_out, "rays_left_out": left_rays, "rejected_rays": res.rejections,
            "median_rmse_px": float(np.median(res.rmse_px)) if len(res.ids) else None,
            "calibration": "direct" if not calibration else os.fspath(calibration),
            "timings_s": {"load": t1 - t0, "back_projection": t2 - t1, "intersection": t3 - t2}}
