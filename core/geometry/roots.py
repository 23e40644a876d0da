"""The one bracketing root solver of the geometry layer, vectorized over many brackets.

Used by ground -> image (the along-track offset's root in the scan line,
core/geometry/projection.py) and by the ray-terrain intersection (the height above the
surface along a ray, core/geometry/terrain.py).
"""
from __future__ import annotations

import numpy as np


def illinois(f, a, fa, b, fb, tol, max_iter):
    """Roots of ``f`` inside the brackets [a, b] (arrays, f(a) and f(b) of opposite signs)
    by the Illinois variant of regula falsi (Dowell and Jarratt 1971): the secant
    point replaces the end whose value has its sign, and the value of an end kept
    twice in a row is halved, so that convergence stays superlinear.

    ``f(x) -> values``: evaluates every bracket at once (x has the shape of ``a``);
    ``tol``: width (scalar or per bracket) below which a bracket is done; iterations
    stop when every bracket is done or hit an exact zero, or after ``max_iter``.
    Returns the end with the smaller |f| per bracket (NaN where a bracket is NaN).
    """
    a, fa, b, fb = (np.asarray(x, float) for x in (a, fa, b, fb))
    side = np.zeros(a.shape)
    for _ in range(int(max_iter)):
        denom = fb - fa
        c = np.where(denom != 0, b - fb * (b - a) / np.where(denom != 0, denom, 1.0), 0.5 * (a + b))
        fc = f(c)
        same_a = np.sign(fc) == np.sign(fa)
        a_n, fa_n = np.where(same_a, c, a), np.where(same_a, fc, fa)
        b_n, fb_n = np.where(same_a, b, c), np.where(same_a, fb, fc)
        fb_n = np.where(same_a & (side == 1), fb_n * 0.5, fb_n)
        fa_n = np.where(~same_a & (side == -1), fa_n * 0.5, fa_n)
        side = np.where(same_a, 1, -1)
        a, fa, b, fb = a_n, fa_n, b_n, fb_n
        if np.all((np.abs(b - a) < tol) | (fc == 0)):
            break
    return np.where(np.abs(fa) < np.abs(fb), a, b)
