"""Least-squares matching (Förstner 1993; Gruen 1985): affine geometry and linear
radiometry, Gauss-Newton, vectorized over many point pairs.

Observation model for each pixel x = (dl, ds) of the reference patch g1:

    g1(x) + v = r0 + r1 * g2(b(x) + t + B x)

g2: the target image (bicubic, `patches.bicubic`); b(x): the predicted target
position of reference pixel x (a dense map from the prediction, or c + A x for a
plain affine start); t (2) the translation and B (2 x 2) the affine correction to be
estimated; r0, r1 radiometric offset and gain. Unknowns p = (t_l, t_s, B_ll, B_ls,
B_sl, B_ss, r0, r1) (or only t, r0, r1 with ``affine=False``). The match of the
reference point (x = 0) is b(0) + t.

Optional curvature along the parallax direction e (target px, unit vector per point):
the geometry becomes b(x) + t + B x + e (c_1 dl^2 + c_2 dl ds + c_3 ds^2) / half.
Where the prediction surface misses the terrain's relief inside the window, the
target is displaced along e by the parallax of the height residual, which is curved
over the window wherever the terrain is; an affine fit of a curved displacement
field is biased at the centre (the mean of the curvature term), and on steep or
curved terrain by several tenths of a pixel -- metres of height that two rays cannot
reveal. The three terms fit the second-order part, so t is the displacement at the
reference point itself. Precision: sigma0^2 = v'Pv / (n - u) and
Sigma_pp = sigma0^2 (J'PJ)^-1, so ``sigma`` is the standard deviation of the match
(target px) under white image noise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .patches import bicubic, patch_grid


@dataclass
class LsmResult:
    """Per point: ``position`` (N,2) target (line, sample) of the reference point;
    ``affine`` (N,2,2) local map at the solution (the start's plus the correction B);
    ``radiometry`` (N,2) r0, r1; ``sigma`` (N,2) std of the position (px);
    ``sigma0`` (N,) grey values; ``rho`` (N,) correlation after fitting;
    ``iterations`` (N,); ``ok`` (N,) converged with a sane geometry;
    ``curvature_chi2`` (N,): with curvature terms, the test statistic
    c' Sigma_cc^-1 c of the three (chi-square with 3 degrees of freedom when the
    displacement has no curvature), else NaN."""

    position: np.ndarray
    affine: np.ndarray
    radiometry: np.ndarray
    sigma: np.ndarray
    sigma0: np.ndarray
    rho: np.ndarray
    iterations: np.ndarray
    ok: np.ndarray
    curvature_chi2: np.ndarray | None = None


def lsm(templates, image, centres, affines, affine=True, max_iter=20, tol_px=1e-3,
        max_shift_px=3.0, weights=None):
    """LSM of reference patches ``templates`` (N, n, n), centred on their reference
    points, in ``image``, started at ``centres`` (N,2) with affine maps ``affines``
    (N,2,2): b(x) = c + A x. See :func:`lsm_mapped`."""
    T = np.asarray(templates, float)
    half = T.shape[1] // 2
    dl, ds = patch_grid(half)
    c = np.asarray(centres, float)
    A = np.asarray(affines, float)
    br = c[:, 0, None, None] + A[:, 0, 0, None, None] * dl + A[:, 0, 1, None, None] * ds
    bc = c[:, 1, None, None] + A[:, 1, 0, None, None] * dl + A[:, 1, 1, None, None] * ds
    return lsm_mapped(T, image, br, bc, affine=affine, max_iter=max_iter, tol_px=tol_px,
                      max_shift_px=max_shift_px, weights=weights, start_affines=A)


def lsm_mapped(templates, image, base_rows, base_cols, shift=None, affine=True, max_iter=20,
               tol_px=1e-3, max_shift_px=3.0, weights=None, start_affines=None, curvature=None):
    """LSM with predicted target coordinates ``base_rows``/``base_cols`` (N, n, n) of
    every template pixel; ``shift`` (N,2) start translation (default 0).

    ``max_shift_px``: a translation larger than this is rejected (the solution slid
    off to another feature). ``weights`` (n, n): optional pixel weights.
    ``curvature`` (N,2): unit parallax directions e (target line, sample) to estimate
    the second-order terms along (module docstring); None: affine only. A curvature
    term beyond 0.5 (5 px at the edge of a 21 px window) is a failure.
    """
    T = np.asarray(templates, float)
    N, n, _ = T.shape
    half = n // 2
    dl, ds = patch_grid(half)
    dl, ds = dl.ravel(), ds.ravel()
    br = np.asarray(base_rows, float).reshape(N, -1)
    bc = np.asarray(base_cols, float).reshape(N, -1)
    g1 = T.reshape(N, -1)
    w = np.ones(n * n) if weights is None else np.asarray(weights, float).ravel()
    t = np.zeros((N, 2)) if shift is None else np.array(shift, float, copy=True)
    t0 = t.copy()
    B = np.zeros((N, 2, 2))
    curved = curvature is not None
    if curved:
        e = np.asarray(curvature, float).reshape(N, 2)
        q = np.stack([dl * dl, dl * ds, ds * ds], axis=-1) / max(half, 1)     # (n*n, 3)
        C = np.zeros((N, 3))

    def coords(idx):
        rows = br[idx] + t[idx, 0, None] + B[idx, 0, 0, None] * dl + B[idx, 0, 1, None] * ds
        cols = bc[idx] + t[idx, 1, None] + B[idx, 1, 0, None] * dl + B[idx, 1, 1, None] * ds
        if curved:
            k = C[idx] @ q.T                                   # (M, n*n) px along e
            rows = rows + e[idx, 0, None] * k
            cols = cols + e[idx, 1, None] * k
        return rows, cols

    allidx = np.arange(N)
    g2 = bicubic(image, *coords(allidx))
    with np.errstate(invalid="ignore", divide="ignore"):
        r1 = np.nanstd(g1, axis=1) / np.nanstd(g2, axis=1)
        r1 = np.where(np.isfinite(r1) & (r1 > 0), r1, 1.0)
        r0 = np.nanmean(g1, axis=1) - r1 * np.nanmean(g2, axis=1)
    r0 = np.where(np.isfinite(r0), r0, 0.0)
    active = np.isfinite(br).all(axis=1) & np.isfinite(bc).all(axis=1)
    iters = np.zeros(N, int)
    converged = np.zeros(N, bool)
    u = (8 if affine else 4) + (3 if curved else 0)
    JTJ_last = np.full((N, u, u), np.nan)
    for it in range(max_iter):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        v2, gr, gc = bicubic(image, *coords(idx), derivatives=True)
        bad = ~np.isfinite(v2).all(axis=1)
        v2, gr, gc = (np.nan_to_num(a) for a in (v2, gr, gc))
        k1 = r1[idx, None]
        cols_J = [k1 * gr, k1 * gc]
        if affine:
            cols_J += [k1 * gr * dl, k1 * gr * ds, k1 * gc * dl, k1 * gc * ds]
        if curved:
            ge = k1 * (gr * e[idx, 0, None] + gc * e[idx, 1, None])    # gradient along e
            cols_J += [ge * q[:, 0], ge * q[:, 1], ge * q[:, 2]]
        cols_J += [np.ones_like(v2), v2]
        J = np.stack(cols_J, axis=-1)                       # (M, n*n, u)
        res = g1[idx] - (r0[idx, None] + k1 * v2)
        Jw = J * w[None, :, None]
        JTJ = np.einsum("mki,mkj->mij", Jw, J)
        JTr = np.einsum("mki,mk->mi", Jw, res)
        sol, solvable = spd_solve(JTJ, JTr[..., None])
        dp = np.where(solvable[:, None], sol[..., 0], 0.0)
        JTJ_last[idx] = JTJ
        t[idx] += dp[:, :2]
        if affine:
            B[idx, 0, 0] += dp[:, 2]
            B[idx, 0, 1] += dp[:, 3]
            B[idx, 1, 0] += dp[:, 4]
            B[idx, 1, 1] += dp[:, 5]
        if curved:
            C[idx] += dp[:, u - 5:u - 2]
        r0[idx] += dp[:, -2]
        r1[idx] += dp[:, -1]
        iters[idx] = it + 1
        fail = bad | ~solvable | (np.hypot(*(t[idx] - t0[idx]).T) > max_shift_px) \
            | (np.abs(B[idx]).max(axis=(1, 2)) > 0.5)
        if curved:
            fail |= np.abs(C[idx]).max(axis=1) > 0.5
        done = np.hypot(dp[:, 0], dp[:, 1]) < tol_px
        converged[idx[done & ~fail]] = True
        active[idx[done | fail]] = False
    v2 = bicubic(image, *coords(allidx))
    res = g1 - (r0[:, None] + r1[:, None] * v2)
    dof = max(n * n - u, 1)
    sigma0 = np.sqrt(np.nansum(w * res ** 2, axis=1) / dof)
    sigma = np.full((N, 2), np.nan)
    good = np.isfinite(JTJ_last).all(axis=(1, 2))
    if good.any():
        E = np.zeros((int(good.sum()), u, 2))
        E[:, 0, 0] = E[:, 1, 1] = 1.0
        Q, qok = spd_solve(JTJ_last[good], E)          # first two columns of (J'PJ)^-1
        qd = np.where(qok[:, None], np.abs(Q[:, [0, 1], [0, 1]]), np.nan)
        sigma[good] = sigma0[good, None] * np.sqrt(qd)
    chi2 = np.full(N, np.nan)
    if curved and good.any():
        i0 = u - 5                                     # the curvature unknowns: columns i0 .. i0 + 2
        E = np.zeros((int(good.sum()), u, 3))
        E[:, i0:i0 + 3, :] = np.eye(3)
        Q, qok = spd_solve(JTJ_last[good], E)
        Qcc = Q[:, i0:i0 + 3, :] * sigma0[good, None, None] ** 2
        x, xok = spd_solve(Qcc, C[good][..., None])
        chi2[good] = np.where(qok & xok, np.einsum("ni,ni->n", C[good], x[..., 0]), np.nan)
    rho = _corr(g1, v2)
    position = np.column_stack([br[:, (n * n) // 2], bc[:, (n * n) // 2]]) + t
    A0 = np.zeros((N, 2, 2)) if start_affines is None else np.asarray(start_affines, float)
    ok = converged & np.isfinite(sigma).all(axis=1) & (r1 > 0)
    return LsmResult(position, A0 + B, np.column_stack([r0, r1]), sigma, sigma0, rho, iters, ok, chi2)


def spd_solve(A, B):
    """Solve A X = B for a batch of small symmetric positive definite A (M,u,u), B
    (M,u,k) by a vectorized Cholesky decomposition; (X, ok). Written out because
    LAPACK's batched solve through a multi-threaded BLAS is ten times slower on
    thousands of 8 x 8 systems (thread start-up per matrix)."""
    A = np.array(A, float, copy=True)
    M, u, _ = A.shape
    L = np.zeros_like(A)
    ok = np.ones(M, bool)
    scale = np.maximum(np.abs(np.einsum("mii->mi", A)).max(axis=1), 1e-300)
    for j in range(u):
        d = A[:, j, j] - np.einsum("mk,mk->m", L[:, j, :j], L[:, j, :j])
        ok &= d > 1e-12 * scale
        dj = np.sqrt(np.where(d > 0, d, 1.0))
        L[:, j, j] = dj
        if j + 1 < u:
            L[:, j + 1:, j] = (A[:, j + 1:, j] - np.einsum("mik,mk->mi", L[:, j + 1:, :j], L[:, j, :j])) / dj[:, None]
    Y = np.array(B, float, copy=True)
    for j in range(u):                       # forward substitution L Y = B
        Y[:, j] = (Y[:, j] - np.einsum("mk,mkc->mc", L[:, j, :j], Y[:, :j])) / L[:, j, j, None]
    X = Y
    for j in range(u - 1, -1, -1):           # back substitution L' X = Y
        X[:, j] = (X[:, j] - np.einsum("mk,mkc->mc", L[:, j + 1:, j], X[:, j + 1:])) / L[:, j, j, None]
    return X, ok


def _corr(a, b):
    a = a - np.nanmean(a, axis=1, keepdims=True)
    b = b - np.nanmean(b, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.nansum(a * b, axis=1) / np.sqrt(np.nansum(a * a, axis=1) * np.nansum(b * b, axis=1))
