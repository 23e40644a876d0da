"""Spikes of a gridded DTM: small groups of cells that no neighbour joins to the surface.

A consistent mismatch of the three rectified channels (repetitive texture, the edge of a
low-contrast field) passes the left-right checks, the forward -> nadir -> backward chain
and the ray residual test, and lands tens or hundreds of metres off the surface, alone
or with a few cells of the same mismatch beside it, usually in a hole of the matching.
Real terrain is one connected surface at the DTM's cell size: 4-neighbours differ by at
most the cell size times the tangent of the steepest slope, plus the noise of the two
heights. So a cell belongs to a blob of cells whose 4-neighbours differ by at most
``max_step_m``; blobs of fewer than ``max_cells`` cells are removed (OpenCV's
``filterSpeckles``: the "removal of peaks" of semi-global matching, Hirschmueller 2008,
IEEE PAMI 30(2), applied here to heights instead of disparities).

The filter runs on windows of a large grid (:func:`spike_mask` with a halo of at least
``max_cells`` cells: a blob of fewer cells that touches the window's core cannot reach the
window's edge, so every decision is the one the whole grid would give).
"""
from __future__ import annotations

import cv2
import numpy as np

# 4-neighbour steps up to 2 cells (63 deg) join; the noise floor: 4 sigma of one height
STEP_CELLS = 2.0
STEP_SIGMAS = 4.0
MAX_CELLS = 16


def max_step_m(cell_m, sigma_m, step_cells=STEP_CELLS, step_sigmas=STEP_SIGMAS):
    """Largest height step (m) between 4-neighbour cells of one surface: ``step_cells``
    cells of slope (2: 63 deg) or ``step_sigmas`` times the heights' standard deviation
    ``sigma_m`` (the difference of two noisy heights), whichever is larger."""
    s = float(sigma_m) if np.isfinite(sigma_m) else 0.0
    return max(step_cells * float(cell_m), step_sigmas * s)


def spike_mask(heights, valid, step_m, max_cells=MAX_CELLS):
    """True at the valid cells of ``heights`` (2-D, m) that belong to a blob of fewer than
    ``max_cells`` cells whose 4-neighbours differ by at most ``step_m``. The heights are
    quantized to int16 steps of at most step_m / 16 (relative to the window's lowest
    height) for OpenCV; the quantum grows with the window's relief beyond 32000 steps."""
    valid = np.asarray(valid, bool)
    if not valid.any() or max_cells < 2:
        return np.zeros(valid.shape, bool)
    h = np.asarray(heights, float)
    lo, hi = float(h[valid].min()), float(h[valid].max())
    q = max(step_m / 16.0, (hi - lo) / 32000.0, 1e-6)
    img = np.zeros(h.shape, np.int16)                # 0: no height (OpenCV's newVal)
    img[valid] = (np.round((h[valid] - lo) / q) + 1).astype(np.int16)
    img, _ = cv2.filterSpeckles(img, 0, int(max_cells) - 1, max(1, int(np.floor(step_m / q))))
    return valid & (img == 0)


def remove_spikes(ds, nodata, cell_m, max_cells=MAX_CELLS, block=512, progress=None):
    """Remove the spikes (:func:`spike_mask`) of a 2-band GDAL dataset opened for update
    (band 1 heights, band 2 their sigma, ``nodata`` in both) in place, window by window
    with a halo of ``max_cells`` (at least 32) cells; the step bound from the cell size
    and the median sigma of the cells (:func:`max_step_m`). Every window is decided on
    the unmodified heights before any is changed. Returns the number of cells removed."""
    b1, b2 = ds.GetRasterBand(1), ds.GetRasterBand(2)
    cols, rows = ds.RasterXSize, ds.RasterYSize
    windows = [(c0, r0, min(block, cols - c0), min(block, rows - r0))
               for r0 in range(0, rows, block) for c0 in range(0, cols, block)]
    sample = []
    for c0, r0, w, h in windows:
        s = b2.ReadAsArray(c0, r0, w, h)[::4, ::4]
        sample.append(s[(s != nodata) & (s > 0)])
    sample = np.concatenate(sample) if sample else np.zeros(0)
    step = max_step_m(cell_m, float(np.median(sample)) if sample.size else np.nan)
    halo = max(32, int(max_cells))
    found = []
    for c0, r0, w, h in windows:
        if progress is not None:
            progress.check()
        wc0, wr0 = max(0, c0 - halo), max(0, r0 - halo)              # the window with its halo
        wc1, wr1 = min(cols, c0 + w + halo), min(rows, r0 + h + halo)
        H = b1.ReadAsArray(wc0, wr0, wc1 - wc0, wr1 - wr0)
        m = spike_mask(H, H != nodata, step, max_cells)[r0 - wr0:r0 - wr0 + h, c0 - wc0:c0 - wc0 + w]
        if m.any():
            found.append((c0, r0, w, h, m))
    n = 0
    for c0, r0, w, h, m in found:
        for band in (b1, b2):
            a = band.ReadAsArray(c0, r0, w, h)
            a[m] = nodata
            band.WriteArray(a, c0, r0)
        n += int(m.sum())
    ds.FlushCache()
    return n
