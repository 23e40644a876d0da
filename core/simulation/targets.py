"""Signalized ground points: square white plates painted on the texture, and their
automatic centroiding in rendered images.

A plate is the square |E - E_t| <= s/2, |N - N_t| <= s/2 in m-frame horizontal
coordinates (sides along m-east and m-north), draped onto the terrain like the rest of
the texture; its centre on the terrain, (E_t, N_t, g(E_t, N_t)), is the ground point.
The reference paper's plates are 1 x 1 m (section 5: "white PVC plates or paintings
with the size of 1 x 1 m^2"); for coarse ground sampling the simulator enlarges them
to at least ``3 GSD`` so that they stay measurable (documented in simulation.json).
Each plate lies on a uniform dark square surround (``surround_factor`` x its size,
reflectance ``surround_reflectance``: mown grass or asphalt), as signalized points
are laid out for contrast; it keeps the field texture out of the centroiding.
"""
from __future__ import annotations

import numpy as np


class TargetField:
    """Fast point-in-plate lookup for many plates.

    ``centres_m`` (N,2) m-frame (E, N); ``size_m``: side length; ``reflectance``: the
    plates' reflectance. Plates must not overlap. A coarse hash grid (cell >= plate
    size) maps every cell to the one plate that can touch it, so painting costs a few
    operations per sample whatever the number of plates.
    """

    def __init__(self, centres_m, size_m, reflectance=0.95, margin_m=0.0, surround_factor=4.0,
                 surround_reflectance=0.22):
        self.centres = np.asarray(centres_m, float).reshape(-1, 2)
        self.size = float(size_m)
        self.reflectance = float(reflectance)
        self.margin = float(margin_m)
        self.surround = max(float(surround_factor), 1.0) * self.size
        self.surround_reflectance = float(surround_reflectance)
        if not self.size > 0:
            raise ValueError(f"plate size must be positive, got {size_m}")
        self.cell = max(self.size, 2.0)
        if len(self.centres) == 0:
            self.grid = np.full((1, 1), -1, np.int32)
            self.e0 = self.n0 = 0.0
            return
        lo = self.centres.min(axis=0) - self.cell - self.surround - self.margin
        hi = self.centres.max(axis=0) + self.cell + self.surround + self.margin
        self.e0, self.n0 = float(lo[0]), float(lo[1])
        nc = np.ceil((hi - lo) / self.cell).astype(int) + 1
        self.grid = np.full((nc[1], nc[0]), -1, np.int32)
        half = 0.5 * self.surround + self.margin
        for k, (e, n) in enumerate(self.centres):
            c0, c1 = int((e - half - self.e0) // self.cell), int((e + half - self.e0) // self.cell)
            r0, r1 = int((n - half - self.n0) // self.cell), int((n + half - self.n0) // self.cell)
            taken = self.grid[r0:r1 + 1, c0:c1 + 1]
            if np.any(taken >= 0):
                j = int(taken[taken >= 0][0])
                gap = np.hypot(*(self.centres[k] - self.centres[j]))
                raise ValueError(f"plates {k} and {j} are too close ({gap:.2f} m)"
                                 f" for plates of {self.size} m with a {self.margin} m margin")
            taken[...] = k

    @staticmethod
    def min_spacing(size_m, margin_m=0.0, surround_factor=4.0):
        """Centre distance above which two plates never share a hash cell (the cells
        are squares: sqrt(2) times the needed per-axis separation)."""
        cell = max(float(size_m), 2.0)
        return np.sqrt(2.0) * (max(surround_factor, 1.0) * size_m + 2.0 * margin_m + 2.0 * cell)

    def candidates(self, e, n):
        """True where a plate lies within ``margin_m`` of (E, N) (a superset, from
        the hash grid alone: cheap per-pixel pre-selection)."""
        e, n = np.asarray(e, float), np.asarray(n, float)
        with np.errstate(invalid="ignore"):
            c = np.floor((e - self.e0) / self.cell)
            r = np.floor((n - self.n0) / self.cell)
            inside = (c >= 0) & (r >= 0) & (c < self.grid.shape[1]) & (r < self.grid.shape[0])
        out = np.zeros(e.shape, bool)
        out[inside] = self.grid[r[inside].astype(np.int64), c[inside].astype(np.int64)] >= 0
        return out

    def plate_index(self, e, n, surround=False):
        """Index of the plate (or, with ``surround``, of its surround square) containing
        each (E, N), -1 where none (arrays)."""
        e, n = np.asarray(e, float), np.asarray(n, float)
        c = np.floor((e - self.e0) / self.cell).astype(np.int64)
        r = np.floor((n - self.n0) / self.cell).astype(np.int64)
        inside = (c >= 0) & (r >= 0) & (c < self.grid.shape[1]) & (r < self.grid.shape[0])
        k = np.where(inside, self.grid[np.where(inside, r, 0), np.where(inside, c, 0)], -1)
        cand = k >= 0
        kk = np.where(cand, k, 0)
        half = 0.5 * (self.surround if surround else self.size)
        hit = cand & (np.abs(e - self.centres[kk, 0]) <= half) & (np.abs(n - self.centres[kk, 1]) <= half)
        return np.where(hit, k, -1)

    def paint(self, e, n, values):
        """Set ``values`` (array of the shape of e) to the surround's reflectance inside
        the surround squares and to the plate reflectance inside the plates."""
        if self.surround > self.size:
            values[self.plate_index(e, n, surround=True) >= 0] = self.surround_reflectance
        values[self.plate_index(e, n) >= 0] = self.reflectance
        return values


def plate_centroids(image, lines, samples, plate_px=3.0, half_window=None, ring=2, min_contrast=20.0):
    """Intensity-weighted centroids of bright plates near predicted image positions.

    For each predicted (line, sample) a window of ``2 half_window + 1`` pixels
    (default ``ceil(plate_px / 2 + 1)``: the plate and its blur) is cut around the
    nearest pixel; the background is the median of the ``ring`` pixels wide frame
    around the window (the plate's uniform surround); the weights are
    ``max(I - background, 0)`` and the centroid is their weighted mean of the pixel
    centre coordinates (0-based, docs/formats.md, section 4). Returns (lines, samples, ok); ``ok``
    is False where the window leaves the image or the plate's contrast is below
    ``min_contrast`` DN.
    """
    img = np.asarray(image, float)
    lines, samples = np.atleast_1d(lines).astype(float), np.atleast_1d(samples).astype(float)
    hw = int(half_window if half_window is not None else np.ceil(0.5 * plate_px + 1.0))
    out_l = np.full(lines.shape, np.nan)
    out_s = np.full(lines.shape, np.nan)
    ok = np.zeros(lines.shape, bool)
    off = np.arange(-hw, hw + 1)
    big = hw + ring
    frame = np.ones((2 * big + 1, 2 * big + 1), bool)
    frame[ring:-ring, ring:-ring] = False
    for k, (l, s) in enumerate(zip(lines, samples)):
        if not (np.isfinite(l) and np.isfinite(s)):
            continue
        l0, s0 = int(round(l)), int(round(s))
        if l0 - big < 0 or s0 - big < 0 or l0 + big >= img.shape[0] or s0 + big >= img.shape[1]:
            continue
        cut = img[l0 - big:l0 + big + 1, s0 - big:s0 + big + 1]
        bg = np.median(cut[frame])
        w = np.maximum(cut[ring:-ring, ring:-ring] - bg, 0.0)
        if w.max() < min_contrast:
            continue
        tot = w.sum()
        out_l[k] = l0 + (w.sum(axis=1) @ off) / tot
        out_s[k] = s0 + (w.sum(axis=0) @ off) / tot
        ok[k] = True
    return out_l, out_s, ok
