"""Small dense linear algebra used by several layers: batched inverses of symmetric
3x3 matrices (the point blocks of the bundle adjustment's normal equations, the
normal matrices of ray intersections)."""
from __future__ import annotations

import numpy as np


def inverse_sym3(D):
    """Inverses (P,3,3) of the symmetric 3x3 matrices ``D`` (P,3,3) by the adjugate
    (vectorized); LAPACK (then the pseudo-inverse) where a matrix is ill-conditioned
    (|det| <= 1e-10 (|a| + |e| + |i|)^3)."""
    a, b, c = D[:, 0, 0], D[:, 0, 1], D[:, 0, 2]
    e, f, i = D[:, 1, 1], D[:, 1, 2], D[:, 2, 2]
    A = np.empty_like(D)
    A[:, 0, 0] = e * i - f * f
    A[:, 0, 1] = A[:, 1, 0] = c * f - b * i
    A[:, 0, 2] = A[:, 2, 0] = b * f - c * e
    A[:, 1, 1] = a * i - c * c
    A[:, 1, 2] = A[:, 2, 1] = b * c - a * f
    A[:, 2, 2] = a * e - b * b
    det = a * A[:, 0, 0] + b * A[:, 0, 1] + c * A[:, 0, 2]
    scale = (np.abs(a) + np.abs(e) + np.abs(i)) ** 3
    good = np.abs(det) > 1e-10 * scale
    out = A / np.where(good, det, 1.0)[:, None, None]
    if good.all():
        return out
    try:
        out[~good] = np.linalg.inv(D[~good])
        return out
    except np.linalg.LinAlgError:
        for k in np.flatnonzero(~good):
            out[k] = np.linalg.pinv(D[k])
        return out
