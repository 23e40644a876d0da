"""The GeoTIFF writer of every raster product (docs/formats.md, section 5, "Rasters written by the plugin").

:class:`GeoTiffWriter` writes a product window by window with bounded memory into a
temporary file next to the output: tiled 512 x 512, DEFLATE level 1 (compressed by
``NUM_THREADS`` GDAL threads; level 1 costs a third of the default level's time), an
alpha band or a nodata value, the CRS as WKT, a (possibly rotated) geotransform in
GDAL's pixel-is-area convention and the ``THREELINE_*`` metadata items; GDAL's block
cache is ``cache_mb`` while it writes. On success it builds internal overviews (tiled,
DEFLATE, on one thread, after the full-resolution data; ``cog=True`` instead copies the file through
GDAL's COG driver, whose layout puts the overviews first) and renames the file onto
the output with ``os.replace``; a failure or a cancel removes the temporary file, so
no half-written product is ever visible.

Usage::

    with GeoTiffWriter(path, cols, rows, gt, wkt, np.uint8, alpha=True, metadata=md) as w:
        for ...:
            w.write(block, col0, row0, alpha=mask)
"""
from __future__ import annotations

import contextlib
import os

import numpy as np
from osgeo import gdal

from ..errors import OutputError
from ..parallel import workers
from .atomic import _tmp_path

gdal.UseExceptions()

GDAL_TYPES = {np.dtype(np.uint8): gdal.GDT_Byte, np.dtype(np.uint16): gdal.GDT_UInt16,
              np.dtype(np.int16): gdal.GDT_Int16, np.dtype(np.uint32): gdal.GDT_UInt32,
              np.dtype(np.int32): gdal.GDT_Int32, np.dtype(np.float32): gdal.GDT_Float32,
              np.dtype(np.float64): gdal.GDT_Float64}

BLOCK = 512
# DEFLATE level 1: a third of level 6's CPU time (GDAL 3.6, a 28 Mpixel rectified image:
# 0.5 instead of 1.6 CPU-s), files within a few percent of its size (bench/RESULTS.md)
ZLEVEL = 1


def overview_factors(cols, rows, block=BLOCK):
    """Overview decimation factors 2, 4, ... until the image fits one block."""
    factors, f = [], 2
    while max(cols, rows) / (f // 2) > block:
        factors.append(f)
        f *= 2
    return factors


class GeoTiffWriter:
    """A GeoTIFF product written block-wise and published atomically (see module doc).

    ``bands`` data bands of ``dtype`` (+ an alpha band with ``alpha=True``, or
    ``nodata`` set on every data band), ``geotransform`` the 6 GDAL terms (GT[2],
    GT[4] non-zero for a rotated grid), ``crs_wkt`` the CRS, ``metadata`` {name: value}
    in the default domain, ``band_descriptions`` optional names.
    """

    def __init__(self, path, cols, rows, geotransform, crs_wkt, dtype=np.uint8, bands=1, alpha=False,
                 nodata=None, metadata=None, band_descriptions=None, overviews=True, resampling="AVERAGE",
                 cog=False, threads=None, cache_mb=256, zlevel=None):
        if cols < 1 or rows < 1:
            raise OutputError(f"{path}: empty raster ({cols} x {rows})")
        self.dtype = np.dtype(dtype)
        if self.dtype not in GDAL_TYPES:
            raise OutputError(f"{path}: data type {self.dtype} not supported")
        self.path, self.cols, self.rows, self.bands = os.fspath(path), int(cols), int(rows), int(bands)
        self.alpha, self.nodata = bool(alpha), nodata
        self.geotransform, self.crs_wkt = tuple(float(v) for v in geotransform), crs_wkt
        self.metadata = {str(k): str(v) for k, v in (metadata or {}).items()}
        self.band_descriptions = band_descriptions
        self.overviews, self.resampling, self.cog = overviews, resampling, cog
        self.threads = int(threads or workers())
        self.cache_mb = cache_mb
        self.zlevel = ZLEVEL if zlevel is None else int(zlevel)   # DEFLATE level 1..12 (None: ZLEVEL)
        self.ds = None
        self.tmp = None

    # --- lifecycle
    def __enter__(self):
        try:
            self.path, self.tmp = _tmp_path(self.path, ".tif")
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write here: {exc}") from None
        self._old_cache = gdal.GetCacheMax()
        # the block cache holds the dirty tiles until they are compressed: bounded to
        # cache_mb while writing (GDAL's default, 5 % of the RAM, put a full dpa channel
        # over 2 GB), the caller's setting restored after
        gdal.SetCacheMax(self.cache_mb * 1024 * 1024)
        n = self.bands + (1 if self.alpha else 0)
        opts = ["TILED=YES", f"BLOCKXSIZE={BLOCK}", f"BLOCKYSIZE={BLOCK}", "COMPRESS=DEFLATE",
                f"ZLEVEL={self.zlevel}", f"NUM_THREADS={self.threads}", "BIGTIFF=IF_SAFER",
                "INTERLEAVE=PIXEL" if n > 1 else "INTERLEAVE=BAND"]
        if self.alpha:
            opts.append("ALPHA=YES")
        try:
            self.ds = gdal.GetDriverByName("GTiff").Create(self.tmp, self.cols, self.rows, n,
                                                           GDAL_TYPES[self.dtype], opts)
        except RuntimeError as exc:
            self._discard()
            raise OutputError(f"{self.path}: GDAL cannot create the file: {str(exc).strip()}") from None
        self.ds.SetGeoTransform(self.geotransform)
        if self.crs_wkt:
            self.ds.SetProjection(self.crs_wkt)
        self.ds.SetMetadataItem("AREA_OR_POINT", "Area")
        for k, v in self.metadata.items():
            self.ds.SetMetadataItem(k, v)
        for b in range(self.bands):
            band = self.ds.GetRasterBand(b + 1)
            if self.nodata is not None:
                band.SetNoDataValue(float(self.nodata))
            if self.band_descriptions:
                band.SetDescription(str(self.band_descriptions[b]))
        if self.alpha:
            self.ds.GetRasterBand(n).SetColorInterpretation(gdal.GCI_AlphaBand)
        return self

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self._finish()
        except BaseException:
            self._discard()
            raise
        finally:
            gdal.SetCacheMax(self._old_cache)
        if exc_type is not None:
            self._discard()
        return False

    def write(self, data, col0, row0, alpha=None):
        """Write ``data`` ((rows, cols) or (bands, rows, cols)) at (col0, row0);
        ``alpha``: (rows, cols) bool or uint8 (0 transparent, 255 opaque)."""
        a = np.asarray(data)
        if a.ndim == 2:
            a = a[None]
        if a.shape[0] != self.bands:
            raise ValueError(f"{a.shape[0]} bands given, the raster has {self.bands}")
        a = a.astype(self.dtype, copy=False)
        if self.alpha:
            if alpha is None:
                alpha = np.full(a.shape[1:], 255, np.uint8)
            al = np.asarray(alpha)
            opaque = np.iinfo(self.dtype).max if self.dtype.kind in "ui" else 255
            al = np.where(al, opaque, 0) if al.dtype == bool else al
            a = np.concatenate([a, al.astype(self.dtype)[None]])
        # all bands of the window at once: pixel-interleaved blocks are written whole
        self.ds.WriteArray(np.ascontiguousarray(a), col0, row0)

    # --- internals
    def _finish(self):
        factors = overview_factors(self.cols, self.rows) if self.overviews else []
        if self.cog:
            self.ds.FlushCache()
            self.ds = None
            cog_tmp = self.tmp + ".cog.tif"
            try:
                gdal.Translate(cog_tmp, self.tmp, format="COG", creationOptions=[
                    "COMPRESS=DEFLATE", f"LEVEL={self.zlevel}", f"BLOCKSIZE={BLOCK}", f"NUM_THREADS={self.threads}",
                    f"RESAMPLING={self.resampling}", "OVERVIEWS=AUTO" if factors else "OVERVIEWS=NONE",
                    "BIGTIFF=IF_SAFER"])
                os.replace(cog_tmp, self.tmp)
            finally:
                with contextlib.suppress(OSError):
                    os.remove(cog_tmp)
        else:
            if factors:
                # overviews on a handle without GDAL threads: with the creation's
                # NUM_THREADS, a decoding job that must flush a dirty block of the full
                # cache waits for the compression pool it occupies (a full dpa channel,
                # 662 Mpixel + alpha, hung in GDALRegenerateOverviewsMultiBand, GDAL 3.6)
                self.ds.FlushCache()
                self.ds = None
                with _gdal_config(COMPRESS_OVERVIEW="DEFLATE", ZLEVEL_OVERVIEW=str(self.zlevel),
                                  GDAL_TIFF_OVR_BLOCKSIZE=str(BLOCK), GDAL_NUM_THREADS="1"):
                    self.ds = gdal.OpenEx(self.tmp, gdal.OF_RASTER | gdal.OF_UPDATE, open_options=["NUM_THREADS=1"])
                    self.ds.BuildOverviews(self.resampling, factors)
            self.ds.FlushCache()
            self.ds = None
        os.replace(self.tmp, self.path)
        self.tmp = None

    def _discard(self):
        self.ds = None
        if self.tmp:
            for f in (self.tmp, self.tmp + ".aux.xml", self.tmp + ".ovr", self.tmp + ".cog.tif"):
                with contextlib.suppress(OSError):
                    os.remove(f)
            self.tmp = None


@contextlib.contextmanager
def _gdal_config(**options):
    old = {k: gdal.GetConfigOption(k) for k in options}
    for k, v in options.items():
        gdal.SetConfigOption(k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            gdal.SetConfigOption(k, v)
