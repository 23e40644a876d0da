"""GeoTiffWriter: the product GeoTIFF written block-wise and published atomically."""
import os

import numpy as np
import pytest
from osgeo import gdal, osr

from threeline.core.errors import Canceled
from threeline.core.io.raster_io import GeoTiffWriter, overview_factors


def _wkt():
    s = osr.SpatialReference()
    s.ImportFromEPSG(32611)
    return s.ExportToWkt()


GT = (394000.0, 0.3, 0.05, 3798000.0, 0.05, -0.3)        # rotated


@pytest.mark.parametrize("cog", [False, True])
def test_blocks_reopen_with_layout_metadata_and_overviews(tmp_path, cog):
    rng = np.random.default_rng(0)
    data = rng.integers(0, 255, (1300, 2100), dtype=np.uint8)
    alpha = np.ones(data.shape, bool)
    alpha[:, :40] = False
    out = tmp_path / "p.tif"
    with GeoTiffWriter(out, 2100, 1300, GT, _wkt(), np.uint8, alpha=True, cog=cog,
                       metadata={"THREELINE_PRODUCT": "rectified", "THREELINE_STRIP": "s1"}) as w:
        for c in range(0, 2100, 1024):                       # bands of columns, as rectify writes
            for r in range(0, 1300, 700):
                w.write(data[r:r + 700, c:c + 1024], c, r, alpha=alpha[r:r + 700, c:c + 1024])
        assert not out.exists()                              # nothing visible before the end
    ds = gdal.Open(str(out))
    assert ds.RasterXSize == 2100 and ds.RasterYSize == 1300 and ds.RasterCount == 2
    assert ds.GetGeoTransform() == pytest.approx(GT)
    assert ds.GetSpatialRef().GetAuthorityCode(None) == "32611"
    assert ds.GetMetadataItem("THREELINE_PRODUCT") == "rectified" and ds.GetMetadataItem("AREA_OR_POINT") == "Area"
    assert ds.GetMetadata("IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
    b = ds.GetRasterBand(1)
    assert b.GetBlockSize() == [512, 512]
    assert b.GetOverviewCount() == len(overview_factors(2100, 1300)) == 3
    assert b.GetOverview(0).XSize == 1050
    assert ds.GetRasterBand(2).GetColorInterpretation() == gdal.GCI_AlphaBand
    np.testing.assert_array_equal(b.ReadAsArray(), data)
    np.testing.assert_array_equal(ds.GetRasterBand(2).ReadAsArray(), np.where(alpha, 255, 0))
    assert os.listdir(tmp_path) == ["p.tif"]


def test_failure_and_cancel_leave_nothing(tmp_path):
    out = tmp_path / "p.tif"
    out.write_bytes(b"old")                                  # an older product stays intact
    for exc in (Canceled, RuntimeError):
        with pytest.raises(exc):
            with GeoTiffWriter(out, 600, 600, GT, _wkt(), np.uint16, nodata=0) as w:
                w.write(np.ones((600, 600), np.uint16), 0, 0)
                raise exc()
        assert out.read_bytes() == b"old"
        assert os.listdir(tmp_path) == ["p.tif"]


def test_nodata_float_product(tmp_path):
    out = tmp_path / "dtm.tif"
    z = np.full((300, 400), -9999.0, np.float32)
    z[50:, 60:] = 300.5
    with GeoTiffWriter(out, 400, 300, (0, 1, 0, 0, 0, -1), _wkt(), np.float32, bands=2, nodata=-9999,
                       band_descriptions=["height", "sigma"]) as w:
        w.write(np.stack([z, z * 0]), 0, 0)
    ds = gdal.Open(str(out))
    assert ds.GetRasterBand(1).GetNoDataValue() == -9999 and ds.GetRasterBand(2).GetDescription() == "sigma"
    np.testing.assert_array_equal(ds.GetRasterBand(1).ReadAsArray(), z)
