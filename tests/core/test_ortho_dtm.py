"""The DTM's heights on the ortho grid window by window (ortho.DtmOnGrid) against one
gdal.Warp of the whole grid (ortho.warp_dtm, bilinear): the same cells without a height
(holes, cells next to holes, outside the DTM) and the same heights to float32 rounding,
on both of its paths (small matrix products, gathers) and through the warp where the
DTM is in another CRS."""
from __future__ import annotations

import numpy as np
import pytest
from osgeo import gdal, osr

from threeline.core.geodesy.crs import MissionCrs
from threeline.core.products import ortho as O

UTM = 32611
X0, Y0 = 391540.0, 3799770.0


def _dem(path, spacing, holes, epsg=UTM, x0=X0, y0=Y0, shape=(60, 80)):
    rng = np.random.default_rng(3)
    r, c = np.mgrid[:shape[0], :shape[1]]
    a = (400 + 30 * np.sin(0.11 * c) * np.cos(0.07 * r) + rng.normal(0, 2, shape)).astype(np.float32)
    if holes:
        a[rng.random(shape) < 0.05] = -9999
        a[20:26, 30:41] = -9999
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(epsg)
    ds = gdal.GetDriverByName("GTiff").Create(str(path), shape[1], shape[0], 1, gdal.GDT_Float32)
    ds.SetGeoTransform((x0, spacing, 0.0, y0, 0.0, -spacing))
    ds.SetProjection(srs.ExportToWkt())
    ds.GetRasterBand(1).WriteArray(a)
    ds.GetRasterBand(1).SetNoDataValue(-9999)
    ds = None
    return srs.ExportToWkt()


@pytest.mark.parametrize("holes", [False, True])
@pytest.mark.parametrize("spacing, pixel, dx, dy", [(10.0, 0.25, -3.13, 2.07),    # matrix products
                                                    (10.0, 3.0, -30.0, 21.0),
                                                    (2.0, 1.5, -7.3, 5.1)])       # gathers
def test_heights_per_window_equal_the_warp(tmp_path, holes, spacing, pixel, dx, dy):
    wkt = _dem(tmp_path / "dem.tif", spacing, holes)
    crs = MissionCrs(wkt)
    # a grid over the DTM's north-west corner (cells outside it) and beyond
    grid = O.OrthoGrid(X0 + dx, Y0 + dy, pixel, 700, 600)
    ref = gdal.Open(O.warp_dtm(tmp_path / "dem.tif", grid, wkt, str(tmp_path))).ReadAsArray().astype(float)
    dtm = O.DtmOnGrid(tmp_path / "dem.tif", grid, crs, str(tmp_path))
    assert dtm.per_window
    h = np.full(ref.shape, -1.0)
    for r0 in range(0, grid.rows, 256):          # windows as the tile loop's, partial at the ends
        for c0 in range(0, grid.cols, 256):
            r1, c1 = min(grid.rows, r0 + 256), min(grid.cols, c0 + 256)
            h[r0:r1, c0:c1] = dtm.heights(c0, c1, r0, r1)
    assert np.isnan(ref).sum() > 1000 and np.isfinite(ref).sum() > 1000
    assert np.array_equal(np.isnan(h), np.isnan(ref))
    ok = np.isfinite(ref)
    # float32 rounding of the same bilinear value: at most one unit in the last place
    assert np.abs(h[ok] - ref[ok]).max() <= 1.2e-4
    assert np.mean(h[ok] == ref[ok]) > 0.99


def test_dtm_in_another_crs_goes_through_the_warp(tmp_path):
    _dem(tmp_path / "dem.tif", 10.0, True)
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32612)            # the mission in the next UTM zone
    crs = MissionCrs(srs.ExportToWkt())
    src = osr.SpatialReference()
    src.ImportFromEPSG(UTM)
    for s in (src, srs):
        s.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    x, y, _ = osr.CoordinateTransformation(src, srs).TransformPoint(X0 + 400.0, Y0 - 300.0)
    grid = O.OrthoGrid(np.floor(x) - 250.0, np.floor(y) + 250.0, 5.0, 100, 100)
    dtm = O.DtmOnGrid(tmp_path / "dem.tif", grid, crs, str(tmp_path))
    assert not dtm.per_window
    ref = gdal.Open(O.warp_dtm(tmp_path / "dem.tif", grid, crs.wkt(), str(tmp_path))).ReadAsArray().astype(float)
    h = dtm.heights(10, 60, 20, 90)
    dtm.close()
    assert np.array_equal(h, ref[20:90, 10:60], equal_nan=True)
