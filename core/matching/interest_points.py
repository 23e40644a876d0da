"""Förstner interest operator with sub-pixel location, selected on a grid of cells.

Förstner & Gülch (1987), Förstner (1993): with the image gradient g = (g_l, g_s) and
the structure tensor N = G_sigma * (g g') (integration window G_sigma),

    w = det N / trace N        (size of the error ellipse: precision of the point)
    q = 4 det N / trace(N)^2   (roundness, 1 = isotropic, 0 = edge)

Points are local maxima of w with q >= q_min. Sub-pixel location (``location``):
``"w_peak"`` (default) the vertex of a parabola through w in each axis, the most
repeatable on the smooth, corner-poor NIR texture (0.2 px under sub-pixel shifts in
the tests, against ~0.5 px for the gradient-line models); ``"corner"`` / ``"circle"``
Förstner's least-squares point closest to all edge lines (corners) or to all gradient
lines (circular features) of the window: N x = sum(g g' p) with g or g rotated.

Cells: the image is divided into a regular grid of ``cell`` x ``cell`` px (the last
row/column of cells reaching the image border), and each cell keeps its best point(s),
so the tie points cover the strip evenly, its edges included. Cells where no point
passes the thresholds are reported (low contrast: `coverage`).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..parallel import thread_map


@dataclass
class InterestPoints:
    """``position`` (N,2) sub-pixel (line, sample); ``pixel`` (N,2) int of the maximum;
    ``w`` (N,), ``q`` (N,); ``cell`` (N,2) cell indices (row, col);
    ``cell_w`` (rows, cols) the best w of each cell (0 where nothing passed q_min);
    ``w_min``: threshold used; ``cell_size`` px; ``shape`` image shape."""

    position: np.ndarray
    pixel: np.ndarray
    w: np.ndarray
    q: np.ndarray
    cell: np.ndarray
    cell_w: np.ndarray
    w_min: float
    cell_size: int
    shape: tuple

    def __len__(self):
        return self.w.size


def forstner(image, sigma_grad=0.7, sigma_int=2.0):
    """Förstner measures of every pixel: (w, q, N) with N = (Nll, Nls, Nss) float32.

    Gradients: derivative of a Gaussian (sigma_grad px) via cv2.Sobel on the
    pre-smoothed image; integration: Gaussian (sigma_int px).
    """
    img = np.asarray(image, np.float32)
    if img.ndim != 2:
        raise ValueError(f"forstner needs a single-band image, got shape {img.shape}")
    if sigma_grad > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma_grad)
    gs = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gl = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    k = (0, 0)
    nll = cv2.GaussianBlur(gl * gl, k, sigma_int)
    nls = cv2.GaussianBlur(gl * gs, k, sigma_int)
    nss = cv2.GaussianBlur(gs * gs, k, sigma_int)
    det = nll * nss - nls * nls
    tr = nll + nss
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(tr > 0, det / tr, 0.0).astype(np.float32)
        q = np.where(tr > 0, 4 * det / (tr * tr), 0.0).astype(np.float32)
    return w, q, (nll, nls, nss, gl, gs)


def w_peak_location(w, pixels):
    """Vertex of a parabola through w at each integer maximum (N,2) -> (N,2)."""
    p = np.asarray(pixels, int)
    r = np.clip(p[:, 0], 1, w.shape[0] - 2)
    c = np.clip(p[:, 1], 1, w.shape[1] - 2)

    def vertex(a, b, c_):
        den = a - 2 * b + c_
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(den < 0, 0.5 * (a - c_) / den, 0.0)
        return np.clip(v, -0.5, 0.5)
    return np.column_stack([r + vertex(w[r - 1, c], w[r, c], w[r + 1, c]),
                            c + vertex(w[r, c - 1], w[r, c], w[r, c + 1])])


def subpixel_location(gl, gs, pixels, radius=2):
    """Förstner corner location near integer ``pixels`` (N,2) from the gradients.

    Minimizes sum over the window of (g'(x - p))^2: N x = sum(g g' p). Returns (N,2);
    falls back to the pixel where N is singular or the solution leaves the window.
    """
    p = np.asarray(pixels, int)
    o = np.arange(-radius, radius + 1)
    L, S = np.meshgrid(o, o, indexing="ij")
    rr = np.clip(p[:, 0, None, None] + L, 0, gl.shape[0] - 1)
    cc = np.clip(p[:, 1, None, None] + S, 0, gl.shape[1] - 1)
    a, b = gl[rr, cc].astype(float), gs[rr, cc].astype(float)
    n11, n12, n22 = (a * a).sum((1, 2)), (a * b).sum((1, 2)), (b * b).sum((1, 2))
    # right-hand side with coordinates relative to the pixel (numerical stability)
    h1 = (a * a * L + a * b * S).sum((1, 2))
    h2 = (a * b * L + b * b * S).sum((1, 2))
    det = n11 * n22 - n12 * n12
    with np.errstate(divide="ignore", invalid="ignore"):
        dl = (n22 * h1 - n12 * h2) / det
        ds = (n11 * h2 - n12 * h1) / det
    bad = ~np.isfinite(dl) | ~np.isfinite(ds) | (np.abs(dl) > radius) | (np.abs(ds) > radius)
    dl, ds = np.where(bad, 0.0, dl), np.where(bad, 0.0, ds)
    return np.column_stack([p[:, 0] + dl, p[:, 1] + ds])


def grid_interest_points(image, cell=64, per_cell=1, margin=12, q_min=0.5, w_min=None,
                         w_rel=0.0, noise_sigma=None, nms_radius=3, sigma_grad=0.7,
                         sigma_int=2.0, mask=None, location="w_peak", band_lines=512):
    """Best Förstner points of each grid cell of ``image``.

    ``margin``: no point closer than this to the border (the matching window must fit);
    ``w_min``: absolute threshold on w (grey^2/px^2); default from the image noise:
    ``w_min = 4 * (noise_sigma / 8)^2 * ...`` estimated robustly as
    ``max(w_rel * median(w), 10 * noise_w)`` with noise_w the w of pure noise of
    ``noise_sigma`` (estimated from the image's finest Laplacian if not given).
    ``mask``: bool image, True where points may be selected (e.g. valid pixels).

    The operator runs on bands of about ``band_lines`` lines (whole rows of cells, with
    a halo wider than the filters), so the float copies stay a few bands large however
    long the strip; the result is the same as on the whole image.
    """
    img = np.asarray(image)
    if img.ndim != 2:
        raise ValueError(f"interest points need a single-band image, got shape {img.shape}")
    if cell < 4:
        raise ValueError(f"cell size must be >= 4 px, got {cell}")
    if location not in ("w_peak", "corner", "circle"):
        raise ValueError(f"location must be w_peak, corner or circle, got {location!r}")
    H, W = img.shape
    halo = int(np.ceil(3 * sigma_grad + 3 * sigma_int)) + nms_radius + 4
    rows_per_band = max(1, int(band_lines) // cell) * cell
    bands = [(b, min(H, b + rows_per_band)) for b in range(0, H, rows_per_band)]
    if w_min is None:
        if noise_sigma is None:
            noise_sigma = estimate_noise(img)
        # w of white noise: E[g^2] of the smoothed Sobel gradient ~ noise^2 * c;
        # det/trace of the integrated tensor ~ half of that
        c = _gradient_noise_gain(sigma_grad)
        noise_w = 0.5 * c * noise_sigma ** 2
        med = 0.0
        if w_rel > 0:
            med = float(np.median(np.concatenate([forstner(img[a:b], sigma_grad, sigma_int)[0].ravel()
                                                  for a, b in bands[::max(1, len(bands) // 4)]])))
        w_min = max(w_rel * med, 10.0 * noise_w, 1e-6)
    ncr, ncc_ = int(np.ceil(H / cell)), int(np.ceil(W / cell))
    cell_w = np.zeros((ncr, ncc_), np.float32)
    def band(ab):
        a, b = ab
        lo, hi = max(0, a - halo), min(H, b + halo)
        w, q, (_, _, _, gl, gs) = forstner(img[lo:hi], sigma_grad, sigma_int)
        dil = cv2.dilate(w, np.ones((2 * nms_radius + 1,) * 2, np.uint8))
        cand = (w >= dil) & (q >= q_min) & (w >= w_min)
        gr = np.arange(lo, hi)[:, None]                       # global line of each band row
        cand &= (gr >= max(a, margin)) & (gr < min(b, H - margin))
        cand[:, :margin] = cand[:, W - margin:] = False
        if mask is not None:
            cand &= np.asarray(mask[lo:hi], bool)
        r, c_ = np.nonzero(cand)
        cr, cc = (r + lo) // cell, c_ // cell
        cid = cr * ncc_ + cc
        wv = w[r, c_]
        order = np.lexsort((-wv, cid))            # by cell, then descending w
        cid_s = cid[order]
        first = np.r_[0, np.flatnonzero(np.diff(cid_s)) + 1] if cid_s.size else np.zeros(0, int)
        rank = np.arange(cid_s.size) - np.repeat(first, np.diff(np.r_[first, cid_s.size]))
        keep = order[rank < per_cell]
        if order.size:
            best = order[first]
            cell_w[cr[best], cc[best]] = wv[best]      # cells of distinct bands: no overlap
        pix = np.column_stack([r[keep], c_[keep]])
        if not pix.size:
            pos = np.zeros((0, 2))
        elif location == "w_peak":
            pos = w_peak_location(w, pix)
        elif location == "corner":
            pos = subpixel_location(gl, gs, pix)
        else:
            pos = subpixel_location(-gs, gl, pix)
        shift = np.array([lo, 0])
        return (pos + shift, pix + shift, wv[keep], q[r[keep], c_[keep]], np.column_stack([cr[keep], cc[keep]]))
    parts = thread_map(band, bands)
    pos, pix, wk, qk, cells = (np.concatenate(x) for x in zip(*parts))
    return InterestPoints(pos.reshape(-1, 2).astype(float), pix.reshape(-1, 2).astype(np.int64), wk, qk,
                          cells.reshape(-1, 2).astype(np.int64), cell_w, float(w_min), int(cell), (H, W))


def estimate_noise(image, max_lines=4096):
    """Robust image noise sigma (grey values): Immerkaer (1996) Laplacian-difference
    operator, mean absolute value. Images longer than ``max_lines`` are sampled in
    eight evenly spaced bands (the noise of a sensor does not change along a strip)."""
    img = np.asarray(image)
    if img.shape[0] > max_lines:
        n = max_lines // 8
        starts = np.linspace(0, img.shape[0] - n, 8).astype(int)
        vals = [_immerkaer_sum(img[a:a + n]) for a in starts]
        total = sum(v[0] for v in vals)
        count = sum(v[1] for v in vals)
    else:
        total, count = _immerkaer_sum(img)
    return float(np.sqrt(np.pi / 2) * total / count / 6.0) if count else 0.0


def _immerkaer_sum(img):
    """(sum |L * img|, count) over the interior of a band."""
    k = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
    r = cv2.filter2D(np.asarray(img, np.float32), cv2.CV_32F, k)[1:-1, 1:-1]
    return float(np.abs(r).sum(dtype=np.float64)), r.size


def _gradient_noise_gain(sigma_grad):
    """Variance of the (blurred, /8-normalized Sobel) gradient of unit white noise."""
    rng = np.random.default_rng(0)
    n = rng.normal(size=(128, 128)).astype(np.float32)
    if sigma_grad > 0:
        n = cv2.GaussianBlur(n, (0, 0), sigma_grad)
    g = cv2.Sobel(n, cv2.CV_32F, 1, 0, ksize=3)[8:-8, 8:-8] / 8.0
    return float(g.var())
