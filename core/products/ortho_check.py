"""Quality of an ortho image against a reference ortho (the simulator's truth/ortho.tif)
and signalized points of known ground position: the figures the tests and the demo
report (issue 12: targets within 0.5 GSD RMS, NCC >= 0.9)."""
from __future__ import annotations

import cv2
import numpy as np
from osgeo import gdal

gdal.UseExceptions()


def reference_on_grid(ds, reference_path):
    """The reference raster resampled (bilinear) onto the grid of the open dataset ``ds``."""
    gt = ds.GetGeoTransform()
    return gdal.Warp("", str(reference_path), format="MEM", dstSRS=ds.GetProjection(),
                     outputBounds=(gt[0], gt[3] + gt[5] * ds.RasterYSize, gt[0] + gt[1] * ds.RasterXSize, gt[3]),
                     width=ds.RasterXSize, height=ds.RasterYSize, resampleAlg="bilinear").ReadAsArray().astype(float)


def ortho_against_reference(ortho_path, reference_path, points_xy, half=16):
    """(NCC of the ortho with the reference over the ortho's opaque cells, (n, 2) offsets
    (x, y) in ortho pixels of the windows of 2*half px around ``points_xy`` (mission-CRS
    x, y of signalized points) found by phase correlation against the reference; windows
    not wholly inside the ortho are skipped)."""
    ds = gdal.Open(str(ortho_path))
    img = ds.GetRasterBand(1).ReadAsArray().astype(float)
    alpha = ds.GetRasterBand(ds.RasterCount).ReadAsArray() > 0
    ref = reference_on_grid(ds, reference_path)
    m = alpha & (ref > 0)
    ncc = float(np.corrcoef(img[m], ref[m])[0, 1]) if m.sum() > 10 else float("nan")
    gt = ds.GetGeoTransform()
    offs = []
    h = int(half)
    for x, y in np.asarray(points_xy, float)[:, :2]:
        c, r = int(round((x - gt[0]) / gt[1] - 0.5)), int(round((y - gt[3]) / gt[5] - 0.5))
        if r - h < 0 or c - h < 0 or r + h > img.shape[0] or c + h > img.shape[1] \
                or not alpha[r - h:r + h, c - h:c + h].all():
            continue
        (dx, dy), _ = cv2.phaseCorrelate(ref[r - h:r + h, c - h:c + h], img[r - h:r + h, c - h:c + h])
        offs.append((dx, dy))
    return ncc, np.array(offs).reshape(-1, 2)
