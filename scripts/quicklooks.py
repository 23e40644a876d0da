#!/usr/bin/env python3
"""PNG quick-looks of a (simulated) mission: every channel of every strip and the truth
ortho, reduced to at most ``--max-size`` pixels (area averaging) with a 0.5-99.5 %
contrast stretch, so a person can check that the images look like airborne imagery.

Usage: quicklooks.py MISSION_FOLDER [--out FOLDER] [--max-size 1600] [--dtm DTM.tif]
Writes <out>/<strip>_<channel>.png and <out>/truth_ortho.png (default out:
MISSION_FOLDER/quicklooks). Rows of a strip image are scan lines (time runs down).
With ``--dtm`` (a threeline:dtm output) also <out>/dtm_hillshade.png: the DTM's hillshade
(GDAL, sun azimuth 315 deg, altitude 45 deg) times a colour ramp of its heights, cells
without a match black.
"""
from __future__ import annotations

import argparse
import os
import sys

import cv2
import numpy as np
from osgeo import gdal

gdal.UseExceptions()
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import import_threeline  # noqa: E402


def _read_reduced(path, max_size):
    """Band 1 of a raster read at reduced resolution (GDAL overview-free decimation
    with averaging), as float32."""
    ds = gdal.Open(os.fspath(path))
    w, h = ds.RasterXSize, ds.RasterYSize
    f = max(1.0, max(w, h) / float(max_size))
    ow, oh = max(1, int(round(w / f))), max(1, int(round(h / f)))
    arr = ds.GetRasterBand(1).ReadAsArray(buf_xsize=ow, buf_ysize=oh,
                                          resample_alg=gdal.GRIORA_Average).astype(np.float32)
    return arr


def _stretch(a):
    lo, hi = np.percentile(a[np.isfinite(a)], [0.5, 99.5]) if np.isfinite(a).any() else (0, 1)
    return np.clip((a - lo) * (255.0 / max(hi - lo, 1e-6)), 0, 255).astype(np.uint8)


def write_quicklooks(mission_folder, out_folder=None, max_size=1600):
    """Write the PNGs; returns their paths."""
    import_threeline()
    from threeline.core.io.mission_io import load_mission

    m = load_mission(mission_folder, open_images=False)
    out_folder = out_folder or os.path.join(m.folder, "quicklooks")
    os.makedirs(out_folder, exist_ok=True)
    written = []
    for s in m.strips:
        for ch, path in s.images.items():
            p = os.path.join(out_folder, f"{s.name}_{ch}.png")
            cv2.imwrite(p, _stretch(_read_reduced(path, max_size)))
            written.append(p)
    ortho = os.path.join(m.folder, "truth", "ortho.tif")
    if os.path.exists(ortho):
        p = os.path.join(out_folder, "truth_ortho.png")
        cv2.imwrite(p, _stretch(_read_reduced(ortho, max_size)))
        written.append(p)
    dem = os.path.join(m.folder, "truth", "dem.tif")
    if os.path.exists(dem):
        p = os.path.join(out_folder, "truth_dem.png")
        d = _read_reduced(dem, max_size)
        d[d < -9000] = np.nan
        cv2.imwrite(p, cv2.applyColorMap(_stretch(d), cv2.COLORMAP_VIRIDIS))
        written.append(p)
    return written


def write_dtm_hillshade(dtm, out_path, max_size=1600):
    """The hillshade PNG of a threeline:dtm output (band 1, nodata -9999); returns its path."""
    mem = "/vsimem/threeline_hillshade.tif"
    gdal.DEMProcessing(mem, os.fspath(dtm), "hillshade", band=1, azimuth=315, altitude=45, computeEdges=True)
    sds = gdal.Open(mem)          # kept alive while its band is read
    shade = sds.GetRasterBand(1).ReadAsArray().astype(np.float32)
    sds = None
    gdal.Unlink(mem)
    ds = gdal.Open(os.fspath(dtm))
    h = ds.GetRasterBand(1).ReadAsArray().astype(np.float32)
    empty = h == ds.GetRasterBand(1).GetNoDataValue()
    h[empty] = np.nan
    ramp = cv2.applyColorMap(np.where(empty, 0, _stretch(np.where(empty, np.nanmedian(h), h))),
                             cv2.COLORMAP_TERRAIN if hasattr(cv2, "COLORMAP_TERRAIN")
                             else cv2.COLORMAP_VIRIDIS).astype(np.float32)
    img = ramp * (0.25 + 0.75 * shade[..., None] / 255.0)
    img[empty] = 0
    f = max(1.0, max(img.shape[:2]) / float(max_size))
    if f > 1:
        img = cv2.resize(img, (int(img.shape[1] / f), int(img.shape[0] / f)), interpolation=cv2.INTER_AREA)
    cv2.imwrite(os.fspath(out_path), np.clip(img, 0, 255).astype(np.uint8))
    return out_path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("--out", default=None)
    ap.add_argument("--max-size", type=int, default=1600)
    ap.add_argument("--dtm", default=None, help="a threeline:dtm output: also write dtm_hillshade.png")
    a = ap.parse_args(argv)
    for p in write_quicklooks(a.mission, a.out, a.max_size):
        print(p)
    if a.dtm:
        out = a.out or os.path.join(a.mission, "quicklooks")
        print(write_dtm_hillshade(a.dtm, os.path.join(out, "dtm_hillshade.png"), a.max_size))
    return 0


if __name__ == "__main__":
    sys.exit(main())
