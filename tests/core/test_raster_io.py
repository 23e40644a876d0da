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


def _block_mean(v, w, f):
    """Independent reference: the f x f mean of v weighted by w (0 where no weight)."""
    h, wd = v.shape
    num = (v * w).reshape(h // f, f, wd // f, f).sum(axis=(1, 3))
    den = w.reshape(h // f, f, wd // f, f).sum(axis=(1, 3))
    return np.where(den > 0, num / np.where(den > 0, den, 1), 0), den / f ** 2


def test_overviews_from_aligned_windows_are_alpha_weighted_means(tmp_path):
    """Windows aligned to the largest overview factor: the overview levels are filled
    from the windows (never read back): the alpha-weighted means of the data, the
    alpha the mean of the alpha, equal to GDAL's AVERAGE (the unaligned path) within
    rounding where the data are opaque."""
    rng = np.random.default_rng(3)
    rows, cols = 1536, 2048
    data = rng.integers(0, 255, (rows, cols), dtype=np.uint8)
    alpha = np.ones(data.shape, bool)
    alpha[100:403, 301:777] = False                         # a hole with odd edges
    out, ref = tmp_path / "aligned.tif", tmp_path / "gdal.tif"
    for path, step in ((out, 512), (ref, 700)):             # 700: not aligned, GDAL builds them
        with GeoTiffWriter(path, cols, rows, GT, _wkt(), np.uint8, alpha=True) as w:
            for c in range(0, cols, 1024):
                for r in range(0, rows, step):
                    w.write(data[r:r + step, c:c + 1024], c, r, alpha=alpha[r:r + step, c:c + 1024])
    ds, dg = gdal.Open(str(out)), gdal.Open(str(ref))
    assert overview_factors(cols, rows) == [2, 4]
    v, a = data.astype(float), alpha.astype(float)
    for i, f in enumerate((2, 4)):
        mean, am = _block_mean(v, a, f)
        ov = ds.GetRasterBand(1).GetOverview(i).ReadAsArray()
        oa = ds.GetRasterBand(2).GetOverview(i).ReadAsArray()
        assert ov.shape == (rows // f, cols // f)
        assert np.abs(ov - np.rint(mean)).max() <= 0.5 + 1e-9
        np.testing.assert_array_equal(oa, np.rint(255 * am))
        opaque = am == 1
        g = dg.GetRasterBand(1).GetOverview(i).ReadAsArray()
        assert opaque.sum() > 0.8 * opaque.size
        assert np.abs(ov[opaque].astype(int) - g[opaque]).max() <= 1
    np.testing.assert_array_equal(ds.GetRasterBand(1).ReadAsArray(), data)
    assert ds.GetMetadata("IMAGE_STRUCTURE")["INTERLEAVE"] == "BAND"


def test_overviews_of_wholly_transparent_and_wholly_opaque_windows(tmp_path):
    """The windows' fast paths (no weight pass): a window with no opaque pixel gives
    transparent zeros in every level, an opaque one the plain means with alpha 255, a
    mixed one the weighted means, all equal to the independent block means."""
    rng = np.random.default_rng(5)
    rows, cols = 1024, 3072                                 # factors 2, 4; windows 1024 x 1024
    data = rng.integers(1, 255, (rows, cols), dtype=np.uint8)
    alpha = np.zeros(data.shape, bool)
    alpha[:, 1024:2048] = True                              # window 2 opaque
    alpha[::3, 2048:] = True                                # window 3 mixed
    out = tmp_path / "fast.tif"
    with GeoTiffWriter(out, cols, rows, GT, _wkt(), np.uint8, alpha=True) as w:
        for c in range(0, cols, 1024):
            w.write(data[:, c:c + 1024], c, 0, alpha=alpha[:, c:c + 1024])
    ds = gdal.Open(str(out))
    for i, f in enumerate(overview_factors(cols, rows)):
        mean, am = _block_mean(data.astype(float), alpha.astype(float), f)
        ov = ds.GetRasterBand(1).GetOverview(i).ReadAsArray()
        oa = ds.GetRasterBand(2).GetOverview(i).ReadAsArray()
        n = 1024 // f
        assert not ov[:, :n].any() and not oa[:, :n].any()
        assert (oa[:, n:2 * n] == 255).all()
        assert np.abs(ov - np.rint(mean)).max() <= 0.5 + 1e-9
        np.testing.assert_array_equal(oa, np.rint(255 * am))


@pytest.mark.parametrize("nodata", [-9999.0, float("nan")])
def test_overviews_from_windows_with_nodata_and_odd_edge(tmp_path, nodata):
    """A float product with nodata (a number, or NaN) and an odd size: overview cells
    over nodata only stay nodata, the others are the means of their valid pixels."""
    rows, cols = 1101, 1203                                 # factors 2, 4: edges padded
    z = np.add.outer(np.arange(rows, dtype=np.float32), 0.5 * np.arange(cols, dtype=np.float32))
    z[:, :333] = nodata                                     # an odd column: mixed 2 x 2 blocks
    out = tmp_path / "z.tif"
    with GeoTiffWriter(out, cols, rows, (0, 1, 0, 0, 0, -1), _wkt(), np.float32, nodata=nodata) as w:
        for r in range(0, rows, 512):
            for c in range(0, cols, 512):
                w.write(z[r:r + 512, c:c + 512], c, r)
    ds = gdal.Open(str(out))
    ov = ds.GetRasterBand(1).GetOverview(0).ReadAsArray()
    assert ov.shape == ((rows + 1) // 2, (cols + 1) // 2)
    zp = np.pad(z, ((0, 1), (0, 1)), constant_values=nodata).astype(float)
    valid = ~np.isnan(zp) if np.isnan(nodata) else zp != nodata
    mean, wm = _block_mean(np.where(valid, zp, 0), valid.astype(float), 2)
    np.testing.assert_array_equal(np.isnan(ov) if np.isnan(nodata) else ov == nodata, wm == 0)
    np.testing.assert_allclose(ov[wm > 0], mean[wm > 0], rtol=0, atol=1e-3)
