"""The one bracketing root solver of the geometry layer, vectorized over many brackets.

Used by ground -> image (the along-track offset's root in the scan line,
core/geometry/projection.py) and by the ray-terrain intersection (the height above the
surface along a ray, core/geometry/terrain.py).
"""
from __future__ import annotations

import numpy as np


def illinois(f, a, fa, b, fb, tol, max_iter, subset=False, step_tol=False):
    """Roots of ``f`` inside the brackets [a, b] (arrays, f(a) and f(b) of opposite signs)
    by the Illinois variant of regula falsi (Dowell and Jarratt 1971): the secant
    point replaces the end whose value has its sign, and the value of an end kept
    twice in a row is halved, so that convergence stays superlinear.

    ``f(x) -> values``: evaluates every bracket at once (x has the shape of ``a``);
    ``tol``: width (scalar or per bracket) below which a bracket is done; iterations
    stop when every bracket is done or hit an exact zero, or after ``max_iter``.
    ``subset``: ``f(x, k)`` evaluates only the brackets ``k`` (indices into the
    flattened brackets; x of the shape of ``k``), and only the brackets not done are
    iterated, each until its own width is below ``tol`` or it hits an exact zero: far
    fewer evaluations where a few brackets converge slowly (a fold's pixels in
    rectify: 3 per bracket instead of 8).
    ``step_tol``: a bracket is also done when the secant step from its new point,
    |f(c)| (b - a) / |f(b) - f(a)|, is below ``tol`` (a nearly linear ``f``: regula falsi
    lands on the root from one side while the bracket's far end stays put).
    Returns the end with the smaller |f| per bracket (NaN where a bracket is NaN).
    """
    a, fa, b, fb = (np.array(x, float) for x in (a, fa, b, fb))
    shape = a.shape
    a, fa, b, fb = a.ravel(), fa.ravel(), b.ravel(), fb.ravel()
    tol = np.broadcast_to(np.asarray(tol, float), shape).ravel()
    side = np.zeros(a.size)
    k = np.arange(a.size) if subset else slice(None)      # the brackets iterated
    for _ in range(int(max_iter)):
        if subset and not k.size:
            break
        A, FA, B, FB, S = a[k], fa[k], b[k], fb[k], side[k]
        denom = FB - FA
        c = np.where(denom != 0, B - FB * (B - A) / np.where(denom != 0, denom, 1.0), 0.5 * (A + B))
        fc = f(c, k) if subset else np.ravel(f(c.reshape(shape)))
        same_a = np.sign(fc) == np.sign(FA)
        a_n, fa_n = np.where(same_a, c, A), np.where(same_a, fc, FA)
        b_n, fb_n = np.where(same_a, B, c), np.where(same_a, FB, fc)
        fb_n = np.where(same_a & (S == 1), fb_n * 0.5, fb_n)
        fa_n = np.where(~same_a & (S == -1), fa_n * 0.5, fa_n)
        a[k], fa[k], b[k], fb[k], side[k] = a_n, fa_n, b_n, fb_n, np.where(same_a, 1, -1)
        done = (np.abs(b_n - a_n) < tol[k]) | (fc == 0)
        if step_tol:
            with np.errstate(invalid="ignore", divide="ignore"):
                done |= np.abs(fc) * np.abs(B - A) < tol[k] * np.abs(denom)
        if not subset:
            if np.all(done):
                break
            continue
        k = k[~done]
    return np.where(np.abs(fa) < np.abs(fb), a, b).reshape(shape)

