"""Prediction of corresponding image points by direct georeferencing.

A reference image point (strip, channel, line, sample) is projected to the ground
with the a priori model (trajectory + calibration, docs/formats.md, section 3, eq. 3) onto a
surface (a `HorizontalPlane` at the mean terrain height or a `TerrainSurface` from a
DEM) and back into any other channel and strip (`projection.ground_to_image`,
paper section 4.2). The local geometry between the channels is the Jacobian of that
mapping, estimated by finite differences (``delta`` px): the 2 x 2 affine map ``A``
(target px per reference px) used to resample the search windows, which removes the
motion distortion of the original strips from the matching.

Search-window size from the a priori uncertainty: the prediction is repeated with the
boresight perturbed by +-sigma about each axis (for both strips at once, it is a
camera constant) and with the surface shifted by +-height_sigma; the radius is the
root sum of squares of half these displacements, times ``k``.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..parallel import slices, thread_map

from ..geometry.projection import OK, ground_to_image, image_to_ground
from ..geometry.rotations import boresight_matrix
from ..geometry.pose_table import PoseTable
from ..geometry.terrain import HorizontalPlane
from .patches import bicubic, keys_weights


class OffsetSurface:
    """``surface`` shifted vertically by ``dh`` m (the prediction's height uncertainty)."""

    def __init__(self, surface, dh):
        self.surface = surface
        self.dh = float(dh)
        self.u_min = surface.u_min + self.dh
        self.u_max = surface.u_max + self.dh

    def intersect(self, origins, directions):
        O = np.atleast_2d(np.asarray(origins, float)).copy()
        O[:, 2] -= self.dh
        X, ok = self.surface.intersect(O, directions)
        X = X.copy()
        X[:, 2] += self.dh
        return X, ok

    def height_m(self, e, n):
        return self.surface.height_m(e, n) + self.dh


def with_boresight(model, boresight):
    """A shallow copy of a PushbroomModel (or a `PoseTable`, whose R_c^m follows its
    boresight) with another boresight (bw, bp, bk) rad."""
    m = copy.copy(model)
    m.boresight = np.asarray(boresight, float)
    m.R_c_b = boresight_matrix(*m.boresight)
    return m


@dataclass
class Prediction:
    """Predicted target positions: ``position`` (N,2) (line, sample); ``affine`` (N,2,2)
    target px per reference px (d(line_t, sample_t) / d(line_r, sample_r));
    ``ground`` (N,3) m frame; ``ok`` (N,) found, not hidden, inside the target image;
    ``flags`` (N,) projection flags."""

    position: np.ndarray
    affine: np.ndarray
    ground: np.ndarray
    ok: np.ndarray
    flags: np.ndarray


def _to_image(model, channel, X, guess=None):
    if guess is None:
        return ground_to_image(model, channel, X)
    return ground_to_image(model, channel, X, line_guess=guess, search=False)


def predict(ref_model, ref_channel, lines, samples, target_model, target_channel, surface,
            delta=4.0, ground=None, margin=0.0):
    """Predict the target (line, sample) and local affine map of reference points.

    ``ground``: the points' ground coordinates if already known (skips the ray
    intersection). ``margin``: the predicted position must lie this far (px) inside
    the target image to be ``ok``.
    """
    lines = np.atleast_1d(np.asarray(lines, float))
    samples = np.atleast_1d(np.asarray(samples, float))
    n = lines.size
    if ground is None:
        X, hit = image_to_ground(ref_model, ref_channel, lines, samples, surface)
    else:
        X, hit = np.asarray(ground, float), np.isfinite(np.asarray(ground, float)).all(axis=1)
    pos = np.full((n, 2), np.nan)
    A = np.full((n, 2, 2), np.nan)
    flags = np.full(n, -1, np.int64)
    k = np.flatnonzero(hit)
    if k.size:
        l0, s0, f0 = _to_image(target_model, target_channel, X[k])
        pos[k, 0], pos[k, 1], flags[k] = l0, s0, f0
        good = (f0 == OK)
        kk = k[good]
        if kk.size:
            # local affine map: reference offsets of +delta in line and in sample
            cols = []
            for dl, ds in ((delta, 0.0), (0.0, delta)):
                Xd, okd = image_to_ground(ref_model, ref_channel, lines[kk] + dl, samples[kk] + ds, surface)
                ld, sd, fd = _to_image(target_model, target_channel, Xd, guess=pos[kk, 0])
                cols.append(np.column_stack([ld - pos[kk, 0], sd - pos[kk, 1]]) / delta)
            A[kk] = np.stack(cols, axis=-1)
    H = target_model.n_lines
    W = target_model.camera.channel(target_channel).detectors
    inside = ((pos[:, 0] >= margin) & (pos[:, 0] <= H - 1 - margin)
              & (pos[:, 1] >= margin) & (pos[:, 1] <= W - 1 - margin))
    ok = hit & (flags == OK) & inside & np.isfinite(A).all(axis=(1, 2))
    return Prediction(pos, A, X, ok, flags)


def search_radius(ref_model, ref_channel, lines, samples, target_model, target_channel,
                  surface, position, boresight_sigma=np.radians(0.3), height_sigma=20.0,
                  k=1.0, minimum=3.0):
    """Search radius (N,) px around predicted positions (N,2) from the a priori
    uncertainty of the boresight (rad, scalar or (3,)) and of the surface height (m)."""
    lines = np.atleast_1d(np.asarray(lines, float))
    samples = np.atleast_1d(np.asarray(samples, float))
    sig = np.broadcast_to(np.asarray(boresight_sigma, float), (3,))
    var = np.zeros(lines.size)
    same_camera_model = target_model is ref_model
    for axis in range(3):
        if sig[axis] == 0:
            continue
        d = []
        for sgn in (-1.0, 1.0):
            b = ref_model.boresight.copy()
            b[axis] += sgn * sig[axis]
            rm = with_boresight(ref_model, b)
            tb = target_model.boresight.copy()
            tb[axis] += sgn * sig[axis]
            tm = rm if same_camera_model else with_boresight(target_model, tb)
            X, hit = image_to_ground(rm, ref_channel, lines, samples, surface)
            l, s, f = _to_image(tm, target_channel, X, guess=position[:, 0])
            d.append(np.column_stack([l, s]))
        var += 0.25 * np.sum((d[1] - d[0]) ** 2, axis=1)
    if height_sigma:
        d = []
        for dh in (-height_sigma, height_sigma):
            X, hit = image_to_ground(ref_model, ref_channel, lines, samples, OffsetSurface(surface, dh))
            l, s, f = _to_image(target_model, target_channel, X, guess=position[:, 0])
            d.append(np.column_stack([l, s]))
        var += 0.25 * np.sum((d[1] - d[0]) ** 2, axis=1)
    r = k * np.sqrt(var)
    return np.where(np.isfinite(r), np.maximum(r, minimum), np.nan)


class PointSurface:
    """Terrain U = g(E, N) (m frame) interpolated from surveyed points (N,3) m by a
    thin-plate spline (``smooth``: its smoothing parameter, scipy's RBFInterpolator;
    0 passes through the points) or, with ``method="linear"``, linearly on their Delaunay
    triangulation; sampled on a grid of ``spacing`` m over the points' extent plus
    ``margin_m`` (beyond the points' hull the spline is held within the points' height
    range); the grid then behaves like a `terrain.TerrainSurface` (bilinear heights,
    first-hit ray marching).

    The prediction surface of a mission without DEM: its ground points (signalized
    control and check points, surveyed heights) follow the terrain far better than one
    horizontal plane at their mean height, whose height errors of +-100 m over rolling
    terrain shift the predictions along track in the tilted channels by tan(25 deg) /
    GSD px per m (15 px at 3 m GSD), bias the boresight refinement and hide points
    below the plane. The spline, not the triangulation: the matching windows are
    resampled through this surface, and the kinks of a triangulated surface along its
    edges (and of a coarse grid) put a non-quadratic displacement into the windows
    that least-squares matching cannot model -- a parallax error of decimetres to
    metres in height (bench/eval_tiepoints.py, mini preset)."""

    def __init__(self, points_m, spacing=20.0, margin_m=3000.0, method="tps", smooth=0.0):
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator, RBFInterpolator
        from ..geometry.terrain import TerrainSurface
        P = np.atleast_2d(np.asarray(points_m, float))
        P = P[np.isfinite(P).all(axis=1)]
        if len(P) < 3:
            raise ValueError(f"a surface from points needs at least 3 points with heights, got {len(P)}")
        lo, hi = P[:, :2].min(axis=0) - margin_m, P[:, :2].max(axis=0) + margin_m
        self.spacing = float(spacing)
        self.e0, self.n0 = float(lo[0]), float(lo[1])
        e = self.e0 + np.arange(int(np.ceil((hi[0] - lo[0]) / spacing)) + 1) * spacing
        n = self.n0 + np.arange(int(np.ceil((hi[1] - lo[1]) / spacing)) + 1) * spacing
        E, N = np.meshgrid(e, n)
        g = np.full(E.shape, np.nan)
        if method == "tps":
            try:
                # centred coordinates: the spline's polynomial part stays well conditioned
                c = P[:, :2].mean(axis=0)
                f = RBFInterpolator(P[:, :2] - c, P[:, 2], kernel="thin_plate_spline", smoothing=smooth)
                g = f(np.column_stack([E.ravel() - c[0], N.ravel() - c[1]])).reshape(E.shape)
                g = np.clip(g, P[:, 2].min(), P[:, 2].max())
            except Exception:        # collinear or coincident points: no spline
                g = np.full(E.shape, np.nan)
        else:
            try:
                g = LinearNDInterpolator(P[:, :2], P[:, 2])(E, N)
            except Exception:            # collinear points: no triangulation
                g = np.full(E.shape, np.nan)
        near = ~np.isfinite(g)
        if near.any():
            g[near] = NearestNDInterpolator(P[:, :2], P[:, 2])(E[near], N[near])
        self.grid = g
        self.u_min, self.u_max = float(g.min()), float(g.max())
        self._impl = TerrainSurface.__new__(TerrainSurface)
        self._impl.__dict__.update(grid=g, e0=self.e0, n0=self.n0, spacing=self.spacing,
                                   u_min=self.u_min, u_max=self.u_max)

    @property
    def shape(self):
        return self.grid.shape

    def height_m(self, e, n):
        return self._impl.height_m(e, n)

    def intersect(self, origins, directions):
        return self._impl.intersect(origins, directions)


def mean_plane(height_m):
    """The horizontal plane U = height (m frame) used without a DEM."""
    return HorizontalPlane(height_m)


class ChannelMap:
    """Predicted target (line, sample) of every reference pixel, from nodes of the
    reference image (every ``line_step`` lines, ``sample_step`` samples) interpolated
    by Keys bicubic convolution.

    The dense map, not just a local affine map, is needed because the aircraft's
    attitude oscillations distort the strips on the scale of a few lines, differently
    in each channel (they image a ground point at different times). Nodes whose
    prediction fails are NaN, and so is the map near them.
    ``ground``: optional (lines, samples) -> (X (N,3), ok) ground function of the
    reference image (default: its rays intersected with ``surface``).
    """

    def __init__(self, ref_model, ref_channel, target_model, target_channel, surface, ref_shape,
                 line_step=1.0, sample_step=8.0, coarse_lines=40.0):
        H, W = ref_shape
        self.ref_model, self.ref_channel = ref_model, ref_channel
        self.target_model, self.target_channel = target_model, target_channel
        self.surface = surface
        self.line_step, self.sample_step = float(line_step), float(sample_step)
        self.node_lines = np.arange(-2 * line_step, H - 1 + 3 * line_step, line_step)
        self.node_samples = np.arange(-2 * sample_step, W - 1 + 3 * sample_step, sample_step)
        L, S = np.meshgrid(self.node_lines, self.node_samples, indexing="ij")
        Lr, Sr = L.ravel(), S.ravel()
        parts = thread_map(lambda sl: ground_of_pixels(ref_model, ref_channel, Lr[sl], Sr[sl], surface),
                           slices(Lr.size, minimum=20000))
        X = np.concatenate([p[0] for p in parts])
        hit = np.concatenate([p[1] for p in parts])
        # line guesses from a coarse search, then Newton at every node
        cl = np.arange(0.0, H - 1 + coarse_lines, coarse_lines)
        cs = self.node_samples[::max(1, len(self.node_samples) // 8)]
        CL, CS = np.meshgrid(cl, cs, indexing="ij")
        Xc, hc = ground_of_pixels(ref_model, ref_channel, CL.ravel(), CS.ravel(), surface)
        lc = np.full(CL.size, np.nan)
        if hc.any():
            lc[hc], _, _ = ground_to_image(target_model, target_channel, Xc[hc])
        lc = lc.reshape(CL.shape)
        guess_by_line = np.array([np.nanmedian(r) if np.isfinite(r).any() else np.nan for r in lc])
        ok_l = np.isfinite(guess_by_line)
        tl = np.full(L.size, np.nan)
        ts = np.full(L.size, np.nan)
        if ok_l.sum() >= 2:
            g = np.interp(L.ravel(), cl[ok_l], guess_by_line[ok_l])
            k = np.flatnonzero(hit)

            def solve(sl):
                kk = k[sl]
                return ground_to_image(target_model, target_channel, X[kk], line_guess=g[kk], search=False,
                                       tol_lines=1e-5)
            parts = thread_map(solve, slices(k.size, minimum=20000))
            if parts:
                l, s, f = (np.concatenate(v) for v in zip(*parts))
                bad = (f & ~1) != 0          # keep OUTSIDE nodes: the map extends past the edge
                tl[k] = np.where(bad, np.nan, l)
                ts[k] = np.where(bad, np.nan, s)
        self.tl = tl.reshape(L.shape)
        self.ts = ts.reshape(L.shape)
        self.target_shape = (target_model.n_lines, target_model.camera.channel(target_channel).detectors)

    def __call__(self, lines, samples):
        """Target (lines, samples) of reference (lines, samples), arrays of any shape."""
        r = (np.asarray(lines, float) - self.node_lines[0]) / self.line_step
        c = (np.asarray(samples, float) - self.node_samples[0]) / self.sample_step
        return bicubic(self.tl, r, c), bicubic(self.ts, r, c)

    def on_grid(self, lines, samples):
        """The map on tensor grids, one per point: target (lines, samples) (N, n, m) of
        the reference pixels (lines[i, a], samples[i, b]) for lines (N, n) and samples
        (N, m). The same Keys bicubic values as :meth:`__call__` (NaN where a tap is
        NaN or the pixel is off the node grid), computed separably as W_l G W_s^T on the
        block of nodes under each window: for the NCC search windows, where evaluating
        the 16 taps of every pixel one by one costs two orders of magnitude more."""
        r = (np.asarray(lines, float) - self.node_lines[0]) / self.line_step
        c = (np.asarray(samples, float) - self.node_samples[0]) / self.sample_step
        (Wr, Sr, rows, okr), (Wc, Sc, cols, okc) = _tap_matrix(r, self.tl.shape[0]), _tap_matrix(c, self.tl.shape[1])
        bad = ~(okr[:, :, None] & okc[:, None, :])
        out = []
        for G in (self.tl, self.ts):
            sub = G[rows[:, :, None], cols[:, None, :]]                  # (N, K, L) nodes
            nan = np.isnan(sub)
            v = Wr @ np.where(nan, 0.0, sub) @ np.swapaxes(Wc, 1, 2)
            if nan.any():
                bad_g = (Sr @ nan.astype(float) @ np.swapaxes(Sc, 1, 2)) > 0
                v = np.where(bad_g, np.nan, v)
            out.append(np.where(bad, np.nan, v))
        return out[0], out[1]

    def exact(self, lines, samples):
        """Target (lines, samples) of reference pixels computed rigorously (ray to the
        surface, `ground_to_image` by Newton from the interpolated map); for the LSM
        windows, where the terrain's fine relief (DEM grid kinks) must be followed."""
        lines, samples = np.broadcast_arrays(np.asarray(lines, float), np.asarray(samples, float))
        shp = lines.shape
        l, s = lines.ravel(), samples.ravel()
        gl, _ = self(l, s)
        X, hit = ground_of_pixels(self.ref_model, self.ref_channel, l, s, self.surface)
        out_l = np.full(l.size, np.nan)
        out_s = np.full(l.size, np.nan)
        k = np.flatnonzero(hit & np.isfinite(gl))
        if k.size:
            tl, ts, f = ground_to_image(self.target_model, self.target_channel, X[k], line_guess=gl[k],
                                        search=False, tol_lines=1e-6)
            bad = (f & ~1) != 0
            out_l[k] = np.where(bad, np.nan, tl)
            out_s[k] = np.where(bad, np.nan, ts)
        return out_l.reshape(shp), out_s.reshape(shp)

    def parallax_direction(self, lines, samples, dh=10.0):
        """Unit direction (N,2) (target line, sample) in which the target image of
        reference pixels moves when their ground point moves up the reference ray: the
        parallax of a height error (the epipolar line). NaN where a projection fails."""
        lines, samples = np.atleast_1d(np.asarray(lines, float)), np.atleast_1d(np.asarray(samples, float))
        X0, d = self.ref_model.rays_m(self.ref_channel, lines, samples)
        X, hit = intersect_surface(self.surface, X0, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            Xu = X + d * (dh / d[:, 2:3])              # dh metres higher on the same ray
        gl, _ = self(lines, samples)
        out = np.full((lines.size, 2), np.nan)
        k = np.flatnonzero(hit & np.isfinite(gl) & np.isfinite(Xu).all(axis=1))
        if k.size:
            P = [np.column_stack(ground_to_image(self.target_model, self.target_channel, Y[k], line_guess=gl[k],
                                                 search=False)[:2]) for Y in (X, Xu)]
            v = P[1] - P[0]
            with np.errstate(invalid="ignore"):
                out[k] = v / np.linalg.norm(v, axis=1)[:, None]
        return out

    def jacobian(self, lines, samples, d=1.0):
        """Local affine map (N,2,2) d(target)/d(reference) by central differences."""
        lines, samples = np.asarray(lines, float), np.asarray(samples, float)
        a = self(lines + d, samples)
        b = self(lines - d, samples)
        c = self(lines, samples + d)
        e = self(lines, samples - d)
        J = np.empty(lines.shape + (2, 2))
        J[..., 0, 0] = (a[0] - b[0]) / (2 * d)
        J[..., 1, 0] = (a[1] - b[1]) / (2 * d)
        J[..., 0, 1] = (c[0] - e[0]) / (2 * d)
        J[..., 1, 1] = (c[1] - e[1]) / (2 * d)
        return J


def _tap_matrix(u, size):
    """Keys weights of node coordinates u (N, n) as banded matrices over each row's
    block of nodes: (W (N, n, K) weights, S (N, n, K) tap support 0/1, nodes (N, K)
    indices of the block, ok (N, n) inside [0, size - 1]). Taps beyond the grid are
    clamped to its border, as in `patches.bicubic`."""
    ok = (u >= 0) & (u <= size - 1)
    uc = np.where(ok, u, 0.0)
    u0 = np.floor(uc)
    w, _ = keys_weights(uc - u0)
    idx = np.clip(u0.astype(np.int64)[..., None] + np.arange(-1, 3), 0, size - 1)     # (N, n, 4)
    base = idx.min(axis=(1, 2))
    K = int((idx.max(axis=(1, 2)) - base).max()) + 1
    N, n = u.shape
    W = np.zeros((N, n, K))
    S = np.zeros((N, n, K))
    pi, ni = np.meshgrid(np.arange(N), np.arange(n), indexing="ij")
    for a in range(4):                     # clamped taps may coincide: accumulate
        j = idx[..., a] - base[:, None]
        W[pi, ni, j] += w[..., a]
        S[pi, ni, j] = 1.0
    nodes = np.minimum(base[:, None] + np.arange(K), size - 1)
    return W, S, nodes, ok


def cached_pose_model(model):
    """``model`` with its poses tabulated every 0.25 lines over the strip and a margin of
    a quarter of it (:class:`..geometry.pose_table.PoseTable`, exact model beyond), for
    the many projections of the prediction; a table is returned as it is. At 0.25 lines
    of the DPA (about 3 ms) the interpolation error is micrometres and 1e-7 rad for the
    simulator's motion, far below a pixel; the boresight stays live (`with_boresight`)."""
    if isinstance(model, PoseTable):
        return model
    return PoseTable(model, step=0.25, margin=max(50.0, 0.25 * model.n_lines), outside="model")


def intersect_surface(surface, origins, directions, iterations=8, tol_m=1e-4):
    """Ray-surface intersection for the prediction: Newton iterations on
    f(lambda) = Z0 + lambda dz - g(X0 + lambda dx, Y0 + lambda dy), started on the
    surface's mean height, with `surface.intersect` (the robust marcher: first hit,
    occlusions) only for the rays where Newton does not converge or lands where the
    terrain is steeper than the ray. Returns (X (N,3), ok (N,)).

    Newton finds *a* hit near the start, which for the steep rays of a line camera
    over rolling terrain is the first one; the grazing or occluded cases are left to
    the marcher (the criterion: the ray must descend faster than the terrain,
    |dz| > |grad g . (dx, dy)|).
    """
    if isinstance(surface, HorizontalPlane) or not hasattr(surface, "height_m"):
        return surface.intersect(origins, directions)
    O = np.atleast_2d(np.asarray(origins, float))
    D = np.atleast_2d(np.asarray(directions, float))
    u0 = 0.5 * (surface.u_min + surface.u_max)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (u0 - O[:, 2]) / D[:, 2]
    ok = np.isfinite(lam) & (lam > 0) & (D[:, 2] < 0)
    slope_ok = np.ones(O.shape[0], bool)
    f = np.full(O.shape[0], np.inf)
    for _ in range(iterations):
        p = O + lam[:, None] * D
        g, ge, gn = _height_gradient(surface, p[:, 0], p[:, 1])
        f = p[:, 2] - g
        df = D[:, 2] - ge * D[:, 0] - gn * D[:, 1]
        slope_ok = df < 0.5 * D[:, 2]          # the ray descends clearly faster than the terrain
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = lam - np.where(np.isfinite(f) & (df != 0), f / df, np.nan)
    p = O + lam[:, None] * D
    f = p[:, 2] - surface.height_m(p[:, 0], p[:, 1])
    good = ok & np.isfinite(f) & (np.abs(f) < tol_m) & slope_ok & (lam > 0)
    X = np.where(good[:, None], p, np.nan)
    bad = np.flatnonzero(~good & np.isfinite(D).all(axis=1))
    if bad.size:
        Xb, okb = surface.intersect(O[bad], D[bad])
        X[bad] = Xb
        good[bad] = okb
    return X, good


def _height_gradient(surface, e, n):
    """Bilinear height U and its gradient (dU/dE, dU/dN) of a TerrainSurface grid
    (NaN outside), from one gather of the four cell corners."""
    if not hasattr(surface, "grid"):
        h = 0.5 * getattr(surface, "spacing", 10.0)
        g = surface.height_m(e, n)
        return (g, (surface.height_m(e + h, n) - surface.height_m(e - h, n)) / (2 * h),
                (surface.height_m(e, n + h) - surface.height_m(e, n - h)) / (2 * h))
    G = surface.grid
    sp = surface.spacing
    c = (np.asarray(e, float) - surface.e0) / sp
    r = (np.asarray(n, float) - surface.n0) / sp
    nr, nc = G.shape
    inside = np.isfinite(r) & np.isfinite(c) & (r >= 0) & (r <= nr - 1) & (c >= 0) & (c <= nc - 1)
    rr, cc = np.where(inside, r, 0.0), np.where(inside, c, 0.0)
    r0 = np.minimum(np.floor(rr).astype(np.int64), nr - 2)
    c0 = np.minimum(np.floor(cc).astype(np.int64), nc - 2)
    fr, fc = rr - r0, cc - c0
    z00, z01, z10, z11 = G[r0, c0], G[r0, c0 + 1], G[r0 + 1, c0], G[r0 + 1, c0 + 1]
    z = z00 * (1 - fr) * (1 - fc) + z01 * (1 - fr) * fc + z10 * fr * (1 - fc) + z11 * fr * fc
    dze = ((z01 - z00) * (1 - fr) + (z11 - z10) * fr) / sp
    dzn = ((z10 - z00) * (1 - fc) + (z11 - z01) * fc) / sp
    nan = np.nan
    return np.where(inside, z, nan), np.where(inside, dze, nan), np.where(inside, dzn, nan)


def ground_of_pixels(model, channel, lines, samples, surface):
    """Ground points (N,3) m and ok (N,) of image points by `intersect_surface`."""
    X0, d = model.rays_m(channel, lines, samples)
    return intersect_surface(surface, X0, d)


def refine_boresight(model, ref_channel, pixels, matches, surface, sigma_px=0.3,
                     prior_sigma=np.radians(0.3), iterations=5, reject=3.0):
    """Boresight correction (3,) rad of ``model`` that best predicts observed matches.

    ``pixels`` (N,2) reference (line, sample); ``matches``: dict channel -> (ok (N,),
    positions (N,2)) in the same strip. Minimizes sum |prediction - match|^2 / sigma_px^2
    + |delta|^2 / prior_sigma^2 by Gauss-Newton with numerical derivatives; the
    prediction goes through ``surface`` (a DEM makes the absolute misalignment
    observable through the terrain's parallaxes; the prior keeps flat terrain
    well-posed). Rejects residuals beyond ``reject`` times the robust spread and
    iterates. The correction absorbs the strip's INS attitude offsets too (they act
    like a boresight on a straight strip): it is for the prediction only.
    Returns (delta (3,), rms_px before, rms_px after, n used).
    """
    pix = np.asarray(pixels, float)
    obs = [(c, np.flatnonzero(ok), pos) for c, (ok, pos) in matches.items() if np.any(ok)]
    if not obs:
        return np.zeros(3), np.nan, np.nan, 0
    delta = np.zeros(3)

    def residuals(d):
        m = with_boresight(model, model.boresight + d)
        out = []
        for c, k, pos in obs:
            X, hit = ground_of_pixels(m, ref_channel, pix[k, 0], pix[k, 1], surface)
            l, s, f = ground_to_image(m, c, X, line_guess=pos[k, 0], search=False)
            r = np.column_stack([l, s]) - pos[k]
            r[~hit | ((f & ~1) != 0)] = np.nan
            out.append(r.ravel())
        return np.concatenate(out)

    r = residuals(delta)
    use = np.isfinite(r)
    rms0 = float(np.sqrt(np.mean(r[use] ** 2)))
    h = 1e-5
    for _ in range(iterations):
        J = np.column_stack([(residuals(delta + h * np.eye(3)[i]) - r) / h for i in range(3)])
        use = np.isfinite(r) & np.isfinite(J).all(axis=1)
        spread = 1.4826 * np.median(np.abs(r[use] - np.median(r[use]))) if use.any() else 0.0
        use &= np.abs(r - np.median(r[use])) <= max(reject * spread, 0.5)
        N = J[use].T @ J[use] / sigma_px ** 2 + np.eye(3) / prior_sigma ** 2
        g = J[use].T @ r[use] / sigma_px ** 2 + delta / prior_sigma ** 2
        step = -np.linalg.solve(N, g)
        delta = delta + step
        r = residuals(delta)
        if np.max(np.abs(step)) < 1e-7:
            break
    ok = np.isfinite(r)
    return delta, rms0, float(np.sqrt(np.mean(r[ok & use] ** 2))) if (ok & use).any() else np.nan, int((ok & use).sum())
