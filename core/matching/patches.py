"""Resampling of image patches by a local affine map (image coordinates: line, sample).

A patch in *reference geometry* is the target image sampled at
``x_t = c + A @ (dl, ds)`` for the reference offsets (dl, ds) of the patch grid; the
2x2 map ``A`` (target px per reference px) comes from the prediction (direct
georeferencing), so the motion distortion of the original strips is removed before
correlation.

`bicubic` is the cubic-convolution interpolation of Keys (1981, IEEE TASSP 29(6),
a = -0.5, third-order accurate), vectorized over any number of sample points, with its
analytic derivatives (needed by least-squares matching); `warp_window` uses
cv2.warpAffine (same kernel family, bicubic) for the larger NCC search windows.
"""
from __future__ import annotations

import cv2
import numpy as np


def keys_weights(t):
    """Keys weights (a = -0.5) and their derivatives for fractional offsets t in [0, 1).

    Returns w (..., 4), dw (..., 4) for the neighbours at offsets -1, 0, 1, 2 (the
    closed-form cubic polynomials of the kernel on each tap)."""
    t2 = t * t
    t3 = t2 * t
    w = np.stack([-0.5 * t3 + t2 - 0.5 * t, 1.5 * t3 - 2.5 * t2 + 1.0,
                  -1.5 * t3 + 2.0 * t2 + 0.5 * t, 0.5 * t3 - 0.5 * t2], axis=-1)
    dw = np.stack([-1.5 * t2 + 2.0 * t - 0.5, 4.5 * t2 - 5.0 * t,
                   -4.5 * t2 + 4.0 * t + 0.5, 1.5 * t2 - t], axis=-1)
    return w, dw


def bicubic(image, rows, cols, derivatives=False):
    """Image values at fractional (rows, cols) by Keys cubic convolution.

    ``rows``, ``cols``: arrays of any common shape, pixel centres at integers.
    Points within 1 px of the border use clamped neighbours; NaN beyond the image.
    With ``derivatives`` returns (value, d/drow, d/dcol) (grey values per px).
    """
    img = np.asarray(image)
    rows, cols = np.broadcast_arrays(np.asarray(rows, float), np.asarray(cols, float))
    nr, nc = img.shape
    inside = (rows >= 0) & (rows <= nr - 1) & (cols >= 0) & (cols <= nc - 1)
    r = np.where(inside, rows, 0.0)
    c = np.where(inside, cols, 0.0)
    r0, c0 = np.floor(r), np.floor(c)
    wr, dwr = keys_weights(r - r0)
    wc, dwc = keys_weights(c - c0)
    ri = np.clip(r0.astype(np.int64)[..., None] + np.arange(-1, 3), 0, nr - 1)
    ci = np.clip(c0.astype(np.int64)[..., None] + np.arange(-1, 3), 0, nc - 1)
    # one flat take instead of 2-D fancy indexing (faster on large images)
    g = np.take(np.ascontiguousarray(img).reshape(-1), (ri * nc)[..., :, None] + ci[..., None, :]).astype(float)
    gc = np.einsum("...ab,...b->...a", g, wc)                       # (..., 4) along columns
    v = np.where(inside, np.einsum("...a,...a->...", gc, wr), np.nan)
    if not derivatives:
        return v
    vr = np.where(inside, np.einsum("...a,...a->...", gc, dwr), np.nan)
    vc = np.where(inside, np.einsum("...a,...a->...", np.einsum("...ab,...b->...a", g, dwc), wr), np.nan)
    return v, vr, vc


def patch_grid(half):
    """Reference offsets (dl, ds) of a (2 half + 1)^2 patch, each (n, n)."""
    o = np.arange(-half, half + 1, dtype=float)
    return np.meshgrid(o, o, indexing="ij")


def affine_sample_points(centres, affines, half):
    """Target coordinates (rows, cols), each (N, n, n), of patches with centres (N,2)
    (line, sample) and affine maps (N,2,2) applied to the reference offsets."""
    dl, ds = patch_grid(half)
    c = np.asarray(centres, float)
    A = np.asarray(affines, float)
    rows = c[:, 0, None, None] + A[:, 0, 0, None, None] * dl + A[:, 0, 1, None, None] * ds
    cols = c[:, 1, None, None] + A[:, 1, 0, None, None] * dl + A[:, 1, 1, None, None] * ds
    return rows, cols


def extract_patches(image, centres, affines, half, derivatives=False):
    """Patches (N, n, n) of ``image`` resampled in reference geometry (see module doc)."""
    rows, cols = affine_sample_points(centres, affines, half)
    return bicubic(image, rows, cols, derivatives)


def crop(image, centre, half):
    """Integer-centred (2 half + 1)^2 window of ``image`` at (line, sample) rounded, as
    float32, or None where it does not fit."""
    r, c = int(round(centre[0])), int(round(centre[1]))
    if r - half < 0 or c - half < 0 or r + half >= image.shape[0] or c + half >= image.shape[1]:
        return None
    return np.asarray(image[r - half:r + half + 1, c - half:c + half + 1], np.float32)


def crop_padded(image, centre, half):
    """Like :func:`crop`, but a window reaching past the image border is filled there
    with the median of its inside part (no mirrored features for a correlation to
    find); None only when the centre pixel is outside the image."""
    r, c = int(round(centre[0])), int(round(centre[1]))
    H, W = image.shape
    if not (0 <= r < H and 0 <= c < W):
        return None
    win = crop(image, (r, c), half)
    if win is not None:
        return win
    r0, r1, c0, c1 = max(0, r - half), min(H, r + half + 1), max(0, c - half), min(W, c + half + 1)
    part = np.asarray(image[r0:r1, c0:c1], np.float32)
    out = np.full((2 * half + 1,) * 2, float(np.median(part)), np.float32)
    out[r0 - (r - half):r1 - (r - half), c0 - (c - half):c1 - (c - half)] = part
    return out


def warp_window(image, centre, affine, half):
    """Search window (2 half + 1)^2 in reference geometry around the target position
    ``centre`` (line, sample), by cv2.warpAffine (bicubic); None if the window leaves
    the image. Pixel (half, half) of the window is the target point ``centre``."""
    A = np.asarray(affine, float)
    c = np.asarray(centre, float)
    # corners of the window in the target image
    ext = np.abs(A).sum(axis=1) * half + 3
    if (c[0] - ext[0] < 0 or c[1] - ext[1] < 0 or c[0] + ext[0] > image.shape[0] - 1
            or c[1] + ext[1] > image.shape[1] - 1):
        return None
    # cv2 works in (x=col, y=row): target (col,row) = M @ (u, v, 1) for window (u=col, v=row)
    # from the crop around the window (OpenCV takes at most 32767 rows)
    r0, c0 = int(np.floor(c[0] - ext[0])) - 1, int(np.floor(c[1] - ext[1])) - 1
    r0, c0 = max(r0, 0), max(c0, 0)
    src = image[r0:int(np.ceil(c[0] + ext[0])) + 2, c0:int(np.ceil(c[1] + ext[1])) + 2]
    c = c - np.array([r0, c0])
    M = np.array([[A[1, 1], A[1, 0], c[1] - half * (A[1, 1] + A[1, 0])],
                  [A[0, 1], A[0, 0], c[0] - half * (A[0, 1] + A[0, 0])]], np.float64)
    n = 2 * half + 1
    src = np.ascontiguousarray(src if src.dtype in (np.uint8, np.float32) else src.astype(np.float32))
    out = cv2.warpAffine(src, M, (n, n), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_REFLECT)
    return out.astype(np.float32)
