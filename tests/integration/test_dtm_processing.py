"""threeline:dtm through processing.run on a short simulated mission: the DTM reopens
north-up with CRS, two float32 bands, nodata and metadata, heights near the truth DEM,
the POINTS GeoPackage reopens with z and sigma_z, FILL_HOLES marks its cells, and bad
parameters fail with a message naming them."""

import os
import sys

import numpy as np
import pytest
from osgeo import gdal, ogr
from qgis.core import QgsProcessingException

pytestmark = pytest.mark.qgis

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))


@pytest.fixture(scope="module")
def short_mission(tmp_path_factory):
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "rectify_short", n_lines=800, n_points=30)


def test_dtm_through_processing_run(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    out, pts = tmp_path / "dtm.tif", tmp_path / "points.gpkg"
    result = processing.run("threeline:dtm", {
        "MISSION": str(folder), "CALIBRATION": str(folder / "truth" / "calibration.json"), "PIXEL_SIZE": 9.0,
        "FILL_HOLES": True, "POINTS": str(pts), "OUTPUT": str(out)})
    assert result["OUTPUT"] == str(out) and result["POINTS"] == str(pts)
    assert result["N_POINTS"] > 1000 and 0.5 < result["COVERAGE"] <= 1.0
    ds = gdal.Open(str(out))
    gt = ds.GetGeoTransform()
    assert gt[1] == pytest.approx(9.0) and gt[2] == 0 and gt[4] == 0 and gt[5] == pytest.approx(-9.0)
    assert "32611" in ds.GetSpatialRef().GetAuthorityCode(None)
    md = ds.GetMetadata()
    assert md["THREELINE_PRODUCT"] == "dtm" and md["THREELINE_STRIP"] == "strip01"
    assert md["THREELINE_CALIBRATION"].startswith("calibration.json sha256=")
    assert ds.RasterCount == 2 and ds.GetRasterBand(1).GetNoDataValue() == -9999
    H, S = ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray()
    from threeline.core.products.dtm_check import dtm_against_reference
    r = dtm_against_reference(out, folder / "truth" / "dem.tif")
    assert r["all"]["n"] > 500 and r["all"]["rmse_m"] < 3.0
    # filled cells: band 2 = -1, a height, and only where no match survived
    assert np.all(H[S == -1] != -9999) and r["filled"] == int((S == -1).sum())
    lyr = ogr.Open(str(pts)).GetLayer(0)
    assert lyr.GetFeatureCount() > 100
    f = lyr.GetNextFeature()
    assert f.GetGeometryRef().GetZ() == pytest.approx(f.GetField("z")) and f.GetField("sigma_z") > 0
    from qgis.core import QgsRasterLayer
    layer = QgsRasterLayer(str(out), "dtm")
    assert layer.isValid() and layer.crs().authid() == "EPSG:32611"


def test_dtm_bad_parameters_fail_with_message(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    with pytest.raises(QgsProcessingException, match="no strip 'x'"):
        processing.run("threeline:dtm", {"MISSION": str(folder), "STRIP": "x", "OUTPUT": str(tmp_path / "a.tif")})
    with pytest.raises(QgsProcessingException, match="does not exist"):
        processing.run("threeline:dtm", {"MISSION": str(tmp_path / "nowhere"), "OUTPUT": str(tmp_path / "a.tif")})
    assert not (tmp_path / "a.tif").exists()
