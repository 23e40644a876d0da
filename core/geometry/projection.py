"""Image <-> ground for pushbroom strips.

image_to_ground: the ray of (line, sample) (docs/formats.md, section 3) intersected with a surface
(`HorizontalPlane` or `TerrainSurface`, m frame).
ground_to_image: the scan line in which a ground point is imaged, found by an iterative
search that drives the point's along-track distance from the CCD line in the focal
plane to zero (reference paper, section 4.2), then the detector. Vectorized.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .roots import illinois

OK = 0
OUTSIDE = 1          # the solution lies outside the strip's lines or detectors
HIDDEN = 2           # the terrain occludes the point from that line's perspective centre
NOT_CONVERGED = 4    # the line search did not converge
DOUBLE = 8           # imaged more than once by the channel (pitch rate > V/H)
NO_SOLUTION = 16     # the point is never on the CCD line within the strip's time span

FLAG_NAMES = {OUTSIDE: "outside", HIDDEN: "hidden", NOT_CONVERGED: "not converged",
              DOUBLE: "double", NO_SOLUTION: "no solution"}


def describe_flags(flag: int) -> str:
    return "ok" if flag == 0 else ", ".join(n for b, n in FLAG_NAMES.items() if flag & b)


def image_to_ground(model, channel, lines, samples, surface):
    """Ground points (N,3) in m of image points and a bool array ``ok`` (hit found)."""
    X0, d = model.rays_m(channel, lines, samples)
    return surface.intersect(X0, d)


def along_track_offset(model, channel, lines, X_m, pose=None):
    """(dx_mm, sample) of ground points X_m (N,3) seen from fractional lines (N,);
    ``pose``: their (X0, R_c^m) when already computed (``lines`` is then unused)."""
    X0, R = model.pose(lines) if pose is None else pose
    xc = np.einsum("nji,nj->ni", R, X_m - X0)         # R^T (X - X0): point in c
    x, y = model.camera.project_c(xc)
    s, dx = model.camera.detector_from_focal_plane(channel, x, y)
    return dx, s


@dataclass(frozen=True)
class PoseGrid:
    """Poses of a strip on the coarse grid of lines that brackets the line search:
    ``lines`` (M,), perspective centres ``X0`` (M,3) and ``R`` = R_c^m (M,3,3)."""

    lines: np.ndarray
    X0: np.ndarray
    R: np.ndarray


def pose_grid(model, coarse_step=None) -> PoseGrid:
    """The bracketing grid of :func:`ground_to_image` (every ``coarse_step`` lines, default
    ~ n_lines/100, at most 25, one step beyond both ends), computed once so that repeated
    searches (interactive measurement) need no whole-strip pose evaluation."""
    if model.n_lines is None:
        raise ValueError("ground_to_image needs the strip's number of lines")
    step = coarse_step or max(1.0, min(25.0, model.n_lines / 100.0))
    grid = np.arange(-step, model.n_lines - 1 + 2 * step, step)
    X0g, Rg = model.pose(grid)
    return PoseGrid(grid, X0g, Rg)


def ground_to_image(model, channel, X_m, line_guess=None, surface=None, tol_lines=1e-9,
                    max_iter=30, coarse_step=None, chunk=4000, search=None, grid=None):
    """Image coordinates (lines, samples) and flags of ground points X_m (N,3) in m.

    With ``search`` (the default without ``line_guess``) the roots of the along-track
    offset are bracketed on a coarse grid of lines over the whole strip (every
    ``coarse_step`` lines, default ~ n_lines/100, at most 25); where a channel sees a
    point more than once, the root nearest ``line_guess`` (or the first in time) is
    returned and flagged DOUBLE (docs/formats.md, section 4). Without search, Newton
    iterations start at ``line_guess`` (the fast path for points whose line is known
    roughly). With ``surface``, points occluded by the terrain are flagged HIDDEN.
    Lines/samples are NaN where no solution exists. ``grid``: a
    precomputed :func:`pose_grid` of the model (replaces ``coarse_step``).
    """
    X_m = np.atleast_2d(np.asarray(X_m, float))
    n = X_m.shape[0]
    lines = np.full(n, np.nan)
    flags = np.zeros(n, np.int64)
    n_lines = model.n_lines
    if n_lines is None:
        raise ValueError("ground_to_image needs the strip's number of lines")
    guess = None if line_guess is None else np.broadcast_to(np.asarray(line_guess, float), (n,)).copy()
    if search is None:
        search = guess is None
    dx, samples = np.full(n, np.nan), np.full(n, np.nan)
    if search:
        g = grid if grid is not None else pose_grid(model, coarse_step)
        for a in range(0, n, chunk):
            sl = slice(a, a + chunk)
            lo, hi, fl = _bracket(model, channel, X_m[sl], g.lines, g.X0, g.R,
                                  None if guess is None else guess[sl])
            lines[sl], dx[sl], samples[sl] = _refine(model, channel, X_m[sl], lo, hi, tol_lines, max_iter)
            flags[sl] |= fl
    else:
        lines, dx, samples = _newton(model, channel, X_m, guess, tol_lines, max_iter)
    bad = ~np.isfinite(lines) | ~np.isfinite(dx) | (np.abs(dx) > 1e-6)
    flags |= np.where(bad & np.isfinite(lines), NOT_CONVERGED, 0)
    flags |= np.where(~np.isfinite(lines), NO_SOLUTION, 0)
    samples = np.where(np.isfinite(lines), samples, np.nan)
    det = model.camera.channel(channel).detectors
    outside = (lines < -0.5) | (lines > n_lines - 0.5) | (samples < -0.5) | (samples > det - 0.5)
    flags |= np.where(outside & np.isfinite(lines), OUTSIDE, 0)
    if surface is not None:
        flags |= np.where(is_hidden(model, channel, lines, samples, X_m, surface), HIDDEN, 0)
    return lines, samples, flags


def line_start(model, channel, X_m, grid: PoseGrid, line_guess=None):
    """(start lines (N,), flags (N,)) for the Newton path of :func:`ground_to_image`
    from a precomputed :func:`pose_grid`: the bracketed root of the along-track offset
    nearest ``line_guess`` (or the first in time), interpolated linearly between its
    two grid lines; flags DOUBLE where the channel images the point more than once (as
    the search does), NO_SOLUTION (line NaN) where never. No pose is evaluated."""
    X_m = np.atleast_2d(np.asarray(X_m, float))
    guess = None if line_guess is None else np.broadcast_to(np.asarray(line_guess, float), (X_m.shape[0],))
    lo, hi, flags = _bracket(model, channel, X_m, grid.lines, grid.X0, grid.R, guess)
    ok = np.isfinite(lo)
    start = np.full(X_m.shape[0], np.nan)
    if ok.any():
        k = np.flatnonzero(ok)
        i = np.clip(np.searchsorted(grid.lines, lo[k]), 0, grid.lines.size - 2)
        X0 = np.concatenate([grid.X0[i], grid.X0[i + 1]])
        R = np.concatenate([grid.R[i], grid.R[i + 1]])
        dx, _ = along_track_offset(model, channel, None, np.concatenate([X_m[k], X_m[k]]), pose=(X0, R))
        fa, fb = dx[:k.size], dx[k.size:]
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.clip(np.where(fa != fb, fa / (fa - fb), 0.5), 0.0, 1.0)
        start[k] = grid.lines[i] + u * (grid.lines[i + 1] - grid.lines[i])
    flags = flags | np.where(ok, 0, NO_SOLUTION)
    return start, flags


def is_hidden(model, channel, lines, samples, X_m, surface, tolerance_m=0.5):
    """True where the terrain intersects the ray before it reaches X_m."""
    good = np.isfinite(lines) & np.isfinite(samples)
    hidden = np.zeros(lines.shape, bool)
    if not np.any(good):
        return hidden
    X0, d = model.rays_m(channel, lines[good], samples[good])
    hit, ok = surface.intersect(X0, d)
    dist_hit = np.linalg.norm(hit - X0, axis=1)
    dist_pt = np.linalg.norm(X_m[good] - X0, axis=1)
    hidden[good] = ok & (dist_hit < dist_pt - tolerance_m)
    return hidden


def _offsets_on_grid(model, channel, X, X0g, Rg):
    """Along-track offsets dx (N, M) of N points from M precomputed poses."""
    diff = X[:, None, :] - X0g[None, :, :]
    xc = np.einsum("mji,nmj->nmi", Rg, diff)
    x, y = model.camera.project_c(xc)
    _, dx = model.camera.detector_from_focal_plane(channel, x, y)
    return dx


def is_touch(a0, a1, a2, limit):
    """|dx| at three consecutive lines (a0, a1, a2) with a local minimum a1 below
    ``limit`` (half a pixel, mm): with no sign change on either side (the caller's part)
    a touch, the close double image the bracketing cannot resolve (:func:`_bracket`)."""
    return (a1 < a0) & (a1 < a2) & (a1 < limit)


def _bracket(model, channel, X, grid, X0g, Rg, guess=None):
    """Coarse-grid brackets [lo, hi] of the first root, or of the root nearest ``guess``."""
    dx = _offsets_on_grid(model, channel, X, X0g, Rg)
    s = np.sign(dx)
    change = (s[:, :-1] * s[:, 1:] <= 0) & np.isfinite(dx[:, :-1]) & np.isfinite(dx[:, 1:]) \
        & (s[:, :-1] != 0)
    count = change.sum(axis=1)
    if guess is None:
        first = np.argmax(change, axis=1)
    else:
        g = guess[:, None]
        edge = np.maximum(np.maximum(grid[None, :-1] - g, g - grid[None, 1:]), 0.0)
        dist = np.where(change, edge, np.inf)
        first = np.argmin(dist, axis=1)
    lo = np.where(count > 0, grid[first], np.nan)
    hi = np.where(count > 0, grid[np.minimum(first + 1, grid.size - 1)], np.nan)
    # a touch without a sign change (local minimum of |dx| near zero) is a close
    # double image the grid cannot resolve: flag it too
    a = np.abs(dx)
    touch = is_touch(a[:, :-2], a[:, 1:-1], a[:, 2:], 0.5 * model.camera.pixel_size_mm) & ~change[:, :-1] \
        & ~change[:, 1:]
    flags = np.where((count > 1) | ((count > 0) & touch.any(axis=1)), DOUBLE, 0)
    return lo, hi, flags


def _refine(model, channel, X, lo, hi, tol, max_iter):
    """Root of the along-track offset inside [lo, hi] (Illinois regula falsi + secant):
    (lines, offsets, samples) as :func:`_newton`."""
    out = np.full(X.shape[0], np.nan)
    k = np.flatnonzero(np.isfinite(lo))
    if not k.size:
        return out, out.copy(), out.copy()
    fa, _ = along_track_offset(model, channel, lo[k], X[k])
    fb, _ = along_track_offset(model, channel, hi[k], X[k])
    out[k] = illinois(lambda c: along_track_offset(model, channel, c, X[k])[0], lo[k], fa, hi[k], fb,
                      tol, max_iter * 2)
    return _newton(model, channel, X, out, tol, 3)


def _newton(model, channel, X, lines, tol, max_iter, h=1e-3):
    """Damped secant-Newton iterations on the line: ``(lines, offsets, samples)``, the
    along-track offset (mm) and the sample at the lines returned (NaN where a line is).

    The derivative of the along-track offset starts as a forward difference and is
    then updated from the last two iterates (secant: one evaluation per iteration,
    superlinear); it is kept where the step is too small for a clean difference or the
    update changes its sign. A step is halved until |offset| decreases, so the
    iteration cannot jump to a far root when the offset is not monotonic (strong
    attitude motion).
    """
    lines = lines.copy()
    active = np.flatnonzero(np.isfinite(lines))
    f = np.full(lines.shape, np.nan)
    smp = np.full(lines.shape, np.nan)
    deriv = np.full(lines.shape, np.nan)
    if active.size:
        f[active], smp[active] = along_track_offset(model, channel, lines[active], X[active])
        fp, _ = along_track_offset(model, channel, lines[active] + h, X[active])
        deriv[active] = (fp - f[active]) / h
    for _ in range(max_iter):
        if not active.size:
            break
        l, fa, da = lines[active], f[active], deriv[active]
        with np.errstate(divide="ignore", invalid="ignore"):
            delta = np.clip(fa / da, -50.0, 50.0)
        delta = np.where(np.isfinite(delta), delta, 0.0)
        new_l = l - delta
        new_f, new_s = along_track_offset(model, channel, new_l, X[active])
        for _ in range(12):
            worse = ~(np.abs(new_f) < np.abs(fa)) & (np.abs(delta) > tol)
            if not worse.any():
                break
            delta = np.where(worse, 0.5 * delta, delta)
            new_l = l - delta
            new_f[worse], new_s[worse] = along_track_offset(model, channel, new_l[worse], X[active[worse]])
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = (fa - new_f) / delta
        upd = (np.abs(delta) > 1e-6) & np.isfinite(sec) & (np.sign(sec) == np.sign(da))
        deriv[active] = np.where(upd, sec, da)
        lines[active], f[active], smp[active] = new_l, new_f, new_s
        active = active[(np.abs(delta) > tol) & (new_f != 0)]
    return lines, f, smp
