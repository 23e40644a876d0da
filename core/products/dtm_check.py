"""A DTM against a reference DEM (the simulator's truth, a survey): height errors over
open terrain, steep slopes and low-contrast cells apart, coverage of the triple
overlap, and the errors against the DTM's own band-2 standard deviations
(docs/dtm.md). Used by the tests, scripts/demo.py and bench/."""
from __future__ import annotations

import cv2
import numpy as np
from osgeo import gdal, ogr

from .dtm import FILLED, NODATA, polygon_mask
from .ortho import OrthoGrid

gdal.UseExceptions()

STEEP_DEG = 30.0
LOW_CONTRAST_DN = 6.0      # std of the (8-bit) reference ortho over a cell's 5 x 5 cells


def _on_grid(path, grid: OrthoGrid, wkt, resample="bilinear", factor=1):
    x1, y1 = grid.x0 + grid.cols * grid.pixel_size, grid.y0 - grid.rows * grid.pixel_size
    ds = gdal.Warp("", str(path), format="MEM", dstSRS=wkt, outputBounds=(grid.x0, y1, x1, grid.y0),
                   width=grid.cols * factor, height=grid.rows * factor, resampleAlg=resample,
                   outputType=gdal.GDT_Float32, dstNodata=float("nan"))
    return ds.GetRasterBand(1).ReadAsArray().astype(np.float64)


def _stats(e):
    e = e[np.isfinite(e)]
    if not e.size:
        return {"n": 0, "rmse_m": None, "mean_m": None, "p95_abs_m": None}
    return {"n": int(e.size), "rmse_m": float(np.sqrt(np.mean(e ** 2))), "mean_m": float(np.mean(e)),
            "p95_abs_m": float(np.percentile(np.abs(e), 95))}


def local_contrast(ortho_path, grid: OrthoGrid, wkt, factor=4, cells=5):
    """Std (DN) of the reference ortho over the ``cells`` x ``cells`` DTM cells around
    each cell (the ortho resampled at ``factor`` x the DTM resolution)."""
    o = _on_grid(ortho_path, grid, wkt, "average", factor).astype(np.float32)
    o = np.where(np.isfinite(o), o, np.nanmean(o)).astype(np.float32)
    k = cells * factor
    m = cv2.blur(o, (k, k))
    m2 = cv2.blur(o * o, (k, k))
    s = np.sqrt(np.maximum(m2 - m * m, 0))
    return s[factor // 2::factor, factor // 2::factor][:grid.rows, :grid.cols]


def dtm_against_reference(dtm_path, reference_dem, reference_ortho=None, area=None, steep_deg=STEEP_DEG,
                          low_contrast_dn=LOW_CONTRAST_DN):
    """Figures of the DTM ``dtm_path`` against ``reference_dem`` (resampled bilinearly
    onto the DTM's cell centres): ``open``, ``steep`` (reference slope > ``steep_deg``)
    and ``low_contrast`` (reference-ortho std below ``low_contrast_dn``; only with
    ``reference_ortho``) cells as {n, rmse_m, mean_m, p95_abs_m}; ``all``; ``coverage``
    (matched cells / cells of ``area``, a bool mask on the DTM grid, default the file's
    THREELINE_TRIPLE_OVERLAP); ``normalized_rms`` = RMS(error / band 2) of the matched
    cells; ``filled`` cells (band 2 = -1), left out of the errors."""
    ds = gdal.Open(str(dtm_path))
    gt, wkt = ds.GetGeoTransform(), ds.GetProjection()
    grid = OrthoGrid(gt[0], gt[3], gt[1], ds.RasterXSize, ds.RasterYSize)
    H = ds.GetRasterBand(1).ReadAsArray().astype(np.float64)
    S = ds.GetRasterBand(2).ReadAsArray().astype(np.float64)
    ref = _on_grid(reference_dem, grid, wkt)
    matched = (S > 0) & (H != NODATA) & np.isfinite(ref)
    err = np.where(matched, H - ref, np.nan)
    gy, gx = np.gradient(ref, grid.pixel_size)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    steep = slope > steep_deg
    low = np.zeros(H.shape, bool)
    if reference_ortho is not None:
        low = local_contrast(reference_ortho, grid, wkt) < low_contrast_dn
    if area is None:
        wkt_area = ds.GetMetadataItem("THREELINE_TRIPLE_OVERLAP")
        area = polygon_mask(ogr.CreateGeometryFromWkt(wkt_area), grid, 0, 0, grid.cols, grid.rows) \
            if wkt_area else np.ones(H.shape, bool)
    area = area & np.isfinite(ref)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = err / S
    return {"all": _stats(err), "open": _stats(np.where(~steep & ~low, err, np.nan)),
            "steep": _stats(np.where(steep & ~low, err, np.nan)),
            "low_contrast": _stats(np.where(low, err, np.nan)),
            "coverage": float((matched & area).sum() / max(int(area.sum()), 1)),
            "normalized_rms": float(np.sqrt(np.nanmean(z[matched] ** 2))) if matched.any() else None,
            "median_sigma_m": float(np.median(S[matched])) if matched.any() else None,
            "filled": int((S == FILLED).sum()), "cells": int(matched.sum()), "pixel_size_m": grid.pixel_size}


def triple_overlap_on_terrain(model, crs, dtm_path, reference_dem, step=4):
    """bool mask on the DTM grid (every ``step``-th cell evaluated, the rest copied) of the
    cells whose reference-terrain point is imaged by all three channels: an independent
    derivation of the triple overlap (ground-to-image, section 4.2)."""
    from ..geometry.projection import ground_to_image
    ds = gdal.Open(str(dtm_path))
    gt = ds.GetGeoTransform()
    grid = OrthoGrid(gt[0], gt[3], gt[1], ds.RasterXSize, ds.RasterYSize)
    ref = _on_grid(reference_dem, grid, ds.GetProjection())
    rr, cc = np.meshgrid(np.arange(0, grid.rows, step), np.arange(0, grid.cols, step), indexing="ij")
    x, y = grid.xy(cc.ravel(), rr.ravel())
    h = ref[rr.ravel(), cc.ravel()]
    ok = np.isfinite(h)
    seen = ok.copy()
    X = crs.crs_to_m(np.column_stack([x[ok], y[ok], h[ok]]))
    for ch in ("forward", "nadir", "backward"):
        lines, samples, flags = ground_to_image(model, ch, X)
        det = model.camera.channel(ch).detectors
        inside = (np.isfinite(lines) & (lines >= -0.5) & (lines <= model.n_lines - 0.5)
                  & (samples >= -0.5) & (samples <= det - 0.5))
        seen[np.flatnonzero(ok)[~inside]] = False
    small = seen.reshape(rr.shape)
    return np.repeat(np.repeat(small, step, axis=0), step, axis=1)[:grid.rows, :grid.cols]
