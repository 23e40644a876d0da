"""Strip rasters (docs/formats.md, section 4): rows = scan lines in time order, columns = detectors.

Read through GDAL; written as (ungeoreferenced) GeoTIFF.
"""
from __future__ import annotations

import os

import numpy as np
from osgeo import gdal

from .atomic import atomic_path
from .errors import MissionFileError

gdal.UseExceptions()

_GDAL_TYPES = {np.dtype(np.uint8): gdal.GDT_Byte, np.dtype(np.uint16): gdal.GDT_UInt16,
               np.dtype(np.int16): gdal.GDT_Int16, np.dtype(np.float32): gdal.GDT_Float32}


def open_image(path):
    """GDAL dataset of a strip raster (read-only); MissionFileError if it cannot open."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MissionFileError(path, "image not found")
    try:
        ds = gdal.Open(path, gdal.GA_ReadOnly)
    except RuntimeError as exc:
        raise MissionFileError(path, f"GDAL cannot open the image: {str(exc).strip()}") from None
    if ds is None:
        raise MissionFileError(path, "GDAL cannot open the image")
    return ds


def image_size(path):
    """(lines, detectors) = (raster height, width) of a strip raster."""
    ds = open_image(path)
    return ds.RasterYSize, ds.RasterXSize


def read_image(path, band=1) -> np.ndarray:
    """Band ``band`` as a (lines, detectors) array."""
    ds = open_image(path)
    return ds.GetRasterBand(band).ReadAsArray()


def write_image(path, array, compress="DEFLATE"):
    """Write a (lines, detectors) or (bands, lines, detectors) array as GeoTIFF,
    atomically. dtype uint8, uint16, int16 or float32."""
    a = np.asarray(array)
    if a.ndim == 2:
        a = a[None]
    if a.dtype not in _GDAL_TYPES:
        raise ValueError(f"image dtype {a.dtype} not supported ({', '.join(map(str, _GDAL_TYPES))})")
    opts = [f"COMPRESS={compress}"] if compress else []
    with atomic_path(path) as tmp:
        ds = gdal.GetDriverByName("GTiff").Create(tmp, a.shape[2], a.shape[1], a.shape[0],
                                                  _GDAL_TYPES[a.dtype], opts)
        for b in range(a.shape[0]):
            ds.GetRasterBand(b + 1).WriteArray(a[b])
        ds.FlushCache()
        ds = None
