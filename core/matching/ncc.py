"""Normalized cross-correlation search (cv2.matchTemplate, TM_CCOEFF_NORMED).

The template (reference patch) and the search window are in the same (reference)
geometry. The correlation surface is searched for its maximum, refined to sub-pixel
by a separable parabola through the 3 x 3 neighbourhood; ambiguity is measured by the
second-highest local maximum outside the main peak (``second``): a match whose
``second / peak`` ratio is high is ambiguous (repetitive texture, Förstner 1993).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class NccResult:
    """``offset``: (dl, ds) of the best match from the window centre in reference px;
    ``peak``: correlation coefficient at the maximum; ``second``: highest other local
    maximum (-1 if none); ``ok``: a peak inside the surface (not on its border)."""

    offset: np.ndarray
    peak: float
    second: float
    ok: bool

    @property
    def ratio(self):
        """second / peak (1 = fully ambiguous); 0 when there is no second peak."""
        return max(self.second, 0.0) / self.peak if self.peak > 0 else 1.0


def ncc_surface(template, window, mask=None):
    """Correlation coefficients (H, W) of ``template`` at every integer offset in
    ``window``; element (i, j) corresponds to offset (i - H // 2, j - W // 2).
    ``mask`` (template-sized, > 0 where used): correlate only those template pixels
    (e.g. a sheared plate and a thin ring around it, not the texture beyond)."""
    t = np.asarray(template, np.float32)
    w = np.asarray(window, np.float32)
    if t.shape[0] > w.shape[0] or t.shape[1] > w.shape[1]:
        raise ValueError(f"template {t.shape} larger than search window {w.shape}")
    if mask is None:
        return cv2.matchTemplate(w, t, cv2.TM_CCOEFF_NORMED)
    return cv2.matchTemplate(w, t, cv2.TM_CCOEFF_NORMED, mask=np.asarray(mask, np.float32))


def subpixel_peak(surface, i, j):
    """Sub-pixel (di, dj) of the maximum at (i, j) from a parabola in each axis."""
    def vertex(a, b, c):
        den = a - 2 * b + c
        return 0.0 if den >= 0 else float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return (vertex(surface[i - 1, j], surface[i, j], surface[i + 1, j]),
            vertex(surface[i, j - 1], surface[i, j], surface[i, j + 1]))


def ncc_match(template, window, exclusion=None, mask=None):
    """Best match of ``template`` in ``window`` (both odd-sized, reference geometry).

    ``exclusion``: radius (px) around the peak inside which other maxima are part of
    the same peak (default: a quarter of the template size, at least 2); ``mask``:
    see :func:`ncc_surface`.
    """
    s = ncc_surface(template, window, mask)
    s = np.where(np.isfinite(s), s, -1.0)
    H, W = s.shape
    i, j = np.unravel_index(int(np.argmax(s)), s.shape)
    peak = float(s[i, j])
    ok = 0 < i < H - 1 and 0 < j < W - 1
    di, dj = subpixel_peak(s, i, j) if ok else (0.0, 0.0)
    if exclusion is None:
        exclusion = max(2, min(template.shape) // 4)
    # local maxima of the surface outside the main peak's neighbourhood
    dil = cv2.dilate(s, np.ones((3, 3), np.uint8))
    loc = (s >= dil) & (s > -1.0)
    yy, xx = np.nonzero(loc)
    far = (np.abs(yy - i) > exclusion) | (np.abs(xx - j) > exclusion)
    second = float(s[yy[far], xx[far]].max()) if np.any(far) else -1.0
    off = np.array([i + di - (H // 2), j + dj - (W // 2)], float)
    return NccResult(off, peak, second, ok)
