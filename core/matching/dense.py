"""Dense matching of quasi-epipolar image pairs by semi-global matching (reference paper,
section 4; Hirschmueller 2008, OpenCV ``StereoSGBM``).

The pairs are windows of rectified channels of one strip on one grid
(:mod:`..products.rectified_grid`): parallax runs along the columns (along track), the
rows (across track) correspond. For a pair (left, right) the disparity of a left pixel
at column x is ``d = x - x_right`` (OpenCV's sign), in rectified pixels, 1/16 px steps
from the matching cost's parabola fit (sub-pixel).

:func:`match_pair`: SGBM (``MODE_SGBM_3WAY``) in both directions over the disparity
range [d_min, d_max] given by the caller (from the geometry, never a blind full range);
uniqueness and speckle filtering inside SGBM, then a left-right consistency check: the
right image's own disparity at ``x - d`` must agree with ``d`` to ``lr_tolerance_px``
(``SgbmSettings.lr_check``: by default a second SGBM run on the mirrored pair; or
OpenCV's own check, ``disp12MaxDiff``, whose right disparities come from the same cost
volume: half the SGBM time, a weaker filter of mismatches, docs/dtm.md, "Performance").
:func:`chain_disparity`: the disparity of a third image through an intermediate one
(forward -> nadir -> backward), the validation of a forward-backward match by a second
pair of images.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

INVALID = np.nan


@dataclasses.dataclass
class SgbmSettings:
    """Parameters of OpenCV's StereoSGBM (P1, P2 per pixel of the block, as OpenCV's
    sample: 8 and 32 times the block area) and of the checks."""

    block_size: int = 5
    p1_factor: int = 8
    p2_factor: int = 32
    uniqueness: int = 10          # % margin of the best cost over the second best
    speckle_window: int = 100     # px; regions of fewer pixels are removed
    speckle_range: int = 2        # disparity variation inside a region (px)
    lr_tolerance_px: float = 1.0
    lr_check: str = "mirrored"    # "mirrored": a second SGBM run on the mirrored pair; "sgbm":
    #                               OpenCV's own check (disp12MaxDiff) from the one cost volume
    refine_window: int = 15       # least-squares sub-pixel refinement (0: SGBM's own)
    refine_iterations: int = 3
    outlier_window: int = 5       # local-median mismatch filter (cv2.medianBlur: 3 or 5)
    outlier_px: float = 0.5       # 0: off
    mode: int = cv2.STEREO_SGBM_MODE_SGBM_3WAY


def to_uint8(images, valid):
    """The images (same shape, any numeric type) as 8-bit with one common linear stretch
    (0.5 / 99.5 percentiles of their valid pixels), 0 outside ``valid``."""
    vals = np.concatenate([im[v] for im, v in zip(images, valid)])
    if vals.size == 0:
        return [np.zeros(im.shape, np.uint8) for im in images]
    if all(im.dtype == np.uint8 for im in images):
        return [np.where(v, im, 0).astype(np.uint8) for im, v in zip(images, valid)]
    lo, hi = np.percentile(vals, [0.5, 99.5])
    scale = 255.0 / max(float(hi - lo), 1e-9)
    return [np.where(v, np.clip((im.astype(np.float32) - lo) * scale, 0, 255), 0).astype(np.uint8)
            for im, v in zip(images, valid)]


def _sgbm(left, right, d_min, n_disp, st: SgbmSettings, disp12=-1):
    b = st.block_size
    m = cv2.StereoSGBM_create(minDisparity=int(d_min), numDisparities=int(n_disp), blockSize=b,
                              P1=st.p1_factor * b * b, P2=st.p2_factor * b * b, disp12MaxDiff=int(disp12),
                              uniquenessRatio=st.uniqueness, speckleWindowSize=st.speckle_window,
                              speckleRange=st.speckle_range, mode=st.mode)
    d = m.compute(left, right).astype(np.float32) / 16.0
    d[d < d_min] = INVALID                         # OpenCV marks failures with d_min - 1
    return d


def disparity_window(d_min, d_max):
    """(minDisparity, numDisparities) of SGBM covering [d_min, d_max] (a multiple of 16)."""
    lo = int(np.floor(d_min))
    n = int(np.ceil((np.ceil(d_max) - lo + 1) / 16.0)) * 16
    return lo, max(16, n)


def match_pair(left, right, left_valid, right_valid, d_min, d_max, settings=None):
    """Disparity (float32, NaN where no consistent match) of the left image's pixels
    against the right image, disparities limited to [d_min, d_max] px.

    ``left``/``right``: 8-bit images of one shape (rows across track, columns along the
    parallax); ``*_valid``: their masks (pixels outside the strip). A disparity is kept
    when SGBM finds it in both directions (left-right check within
    ``lr_tolerance_px``, OpenCV's integer one with ``lr_check="sgbm"``), its pixel and its
    partner lie inside the valid masks.
    """
    st = settings or SgbmSettings()
    if st.lr_check not in ("mirrored", "sgbm"):
        raise ValueError(f"lr_check must be 'mirrored' or 'sgbm', not {st.lr_check!r}")
    lo, n = disparity_window(d_min, d_max)
    if st.lr_check == "sgbm":
        # OpenCV's left-right check (integer tolerance) on the right disparities of the same cost volume
        dl = _sgbm(left, right, lo, n, st, disp12=max(1, int(np.ceil(st.lr_tolerance_px))))
        dr = None
    else:
        dl = _sgbm(left, right, lo, n, st)
        # the right image's disparities: both images mirrored keep the sign of d
        dr = _sgbm(np.ascontiguousarray(right[:, ::-1]), np.ascontiguousarray(left[:, ::-1]), lo, n, st)[:, ::-1]
    rows, cols = dl.shape
    x = np.arange(cols, dtype=np.float32)[None, :]
    xr = x - dl
    xi = np.rint(np.where(np.isfinite(xr), xr, -1)).astype(np.int64)
    inside = (xi >= 0) & (xi < cols)
    r_idx = np.broadcast_to(np.arange(rows)[:, None], dl.shape)
    ok = inside & np.isfinite(dl) & left_valid
    if dr is not None:
        partner = np.full(dl.shape, np.nan, np.float32)
        partner[inside] = dr[r_idx[inside], xi[inside]]
        ok &= np.abs(partner - dl) <= st.lr_tolerance_px
    ok[inside] &= right_valid[r_idx[inside], xi[inside]]
    ok &= (dl >= d_min) & (dl <= d_max)
    d = np.where(ok, dl, np.float32(np.nan))
    if st.refine_window:
        d = refine_subpixel(left, right, d, st.refine_window, st.refine_iterations)
    if st.outlier_px:
        d = drop_outliers(d, st.outlier_window, st.outlier_px)
    return d


def drop_outliers(d, window=5, tolerance_px=0.5):
    """``d`` with NaN where a disparity differs by more than ``tolerance_px`` from the
    median of its ``window`` x ``window`` neighbourhood (isolated mismatches; the gaps
    filled by the local mean of the valid disparities for the median)."""
    ok = np.isfinite(d)
    if not ok.any():
        return d
    k = (int(window), int(window))
    v = np.where(ok, d, 0).astype(np.float32)
    w = cv2.blur(ok.astype(np.float32), k)
    filled = np.where(ok, v, cv2.blur(v, k) / np.maximum(w, 1e-6)).astype(np.float32)
    med = cv2.medianBlur(filled, int(window))
    return np.where(ok & (np.abs(d - med) <= tolerance_px), d, np.float32(np.nan))


def refine_subpixel(left, right, d, window=7, iterations=3, max_shift=1.0):
    """Disparities ``d`` refined by least-squares matching along the row (1-D
    Lucas-Kanade): per pixel, the shift ``delta`` minimizing the sum over a ``window``
    x ``window`` neighbourhood of (L(x) - R(x - d - delta))^2, both images with their
    local mean removed (offset-free), ``iterations`` Gauss-Newton steps. SGBM's
    parabola fit of the cost is biased towards whole pixels (pixel locking: up to
    0.3 px); this removes it. Pixels moved more than ``max_shift`` are dropped."""
    L = left.astype(np.float32)
    R = right.astype(np.float32)
    rows, cols = L.shape
    x = np.broadcast_to(np.arange(cols, dtype=np.float32)[None, :], (rows, cols))
    y = np.broadcast_to(np.arange(rows, dtype=np.float32)[:, None], (rows, cols))
    ok = np.isfinite(d)
    d0 = np.where(ok, d, 0).astype(np.float32)
    cur = d0.copy()
    gx = cv2.Sobel(R, cv2.CV_32F, 1, 0, ksize=3, scale=1.0 / 8.0)
    k = (int(window), int(window))
    Lc = L - cv2.blur(L, k)
    for _ in range(int(iterations)):
        xr = np.ascontiguousarray(x - cur)
        Rw = cv2.remap(R, xr, np.ascontiguousarray(y), cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)
        G = cv2.remap(gx, xr, np.ascontiguousarray(y), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        r = Lc - (Rw - cv2.blur(Rw, k))
        Gc = G - cv2.blur(G, k)
        num = cv2.blur(r * Gc, k)
        den = cv2.blur(Gc * Gc, k)
        # L(x) = R(x - d - delta) ~ R(x - d) - G delta  ->  delta = -sum(r G) / sum(G^2)
        step = np.where(den > 1e-6, -num / np.maximum(den, 1e-6), 0.0).astype(np.float32)
        cur = cur + np.clip(step, -0.5, 0.5)
    good = ok & (np.abs(cur - d0) <= max_shift)
    return np.where(good, cur, np.float32(np.nan))


def sample_row(values, x):
    """``values`` (rows, cols) linearly interpolated along each row at fractional column
    ``x`` (rows, cols); NaN where a neighbour is NaN or x lies outside."""
    rows, cols = values.shape
    xs = np.where(np.isfinite(x), x, -10.0)
    i0 = np.floor(xs).astype(np.int64)
    w = (xs - i0).astype(np.float32)
    inside = (i0 >= 0) & (i0 + 1 < cols)
    i0c, i1c = np.clip(i0, 0, cols - 1), np.clip(i0 + 1, 0, cols - 1)
    r = np.arange(rows)[:, None]
    v = values[r, i0c] * (1 - w) + values[r, i1c] * w
    return np.where(inside, v, np.float32(np.nan))


def chain_disparity(d_ab, d_bc):
    """Disparity a -> c through b: at a's column x, ``x_b = x - d_ab(x)``, then
    ``d_ac = d_ab(x) + d_bc(x_b)`` (d_bc interpolated along the row); NaN where a link
    is missing. (c's column = x - d_ac.)"""
    x = np.arange(d_ab.shape[1], dtype=np.float32)[None, :]
    return d_ab + sample_row(d_bc, x - d_ab)
