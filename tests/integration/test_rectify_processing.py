"""threeline:rectify through processing.run (in-process) and qgis_process.bin on a short
simulated mission: the GeoTIFF reopens with its CRS, rotated geotransform, metadata,
overviews and alpha band; bad parameters fail with a message naming them."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from osgeo import gdal
from qgis.core import QgsProcessingException

pytestmark = pytest.mark.qgis

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))


@pytest.fixture(scope="module")
def short_mission(tmp_path_factory):
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "rectify_short", n_lines=800, n_points=30)


def test_rectify_through_processing_run(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    out = tmp_path / "out" / "nadir.tif"
    result = processing.run("threeline:rectify", {
        "MISSION": str(folder), "CHANNEL": "nadir", "CALIBRATION": str(folder / "truth" / "calibration.json"),
        "METHOD": "indirect", "RESAMPLING": "bicubic", "OUTPUT": str(out)})
    assert result["OUTPUT"] == str(out)
    ds = gdal.Open(str(out))
    gt = ds.GetGeoTransform()
    assert gt[2] != 0 and gt[4] != 0                      # rotated, flight-aligned
    assert "32611" in ds.GetSpatialRef().GetAuthorityCode(None)
    md = ds.GetMetadata()
    assert md["THREELINE_PRODUCT"] == "rectified" and md["THREELINE_CHANNEL"] == "nadir"
    assert md["THREELINE_CALIBRATION"].startswith("calibration.json sha256=")
    assert float(md["THREELINE_PLANE_H"]) == pytest.approx(result["PLANE_H"], abs=1e-3)
    assert float(md["THREELINE_TRACK_DEG"]) == pytest.approx(result["TRACK_DEG"], abs=1e-5)
    assert md["THREELINE_RESAMPLING"] == "bicubic"
    assert ds.GetRasterBand(2).GetColorInterpretation() == gdal.GCI_AlphaBand
    assert ds.GetRasterBand(1).GetOverviewCount() >= 1
    img = ds.GetRasterBand(1).ReadAsArray()
    alpha = ds.GetRasterBand(2).ReadAsArray()
    assert img[alpha == 255].std() > 5 and np.all(img[alpha == 0] == 0)
    # the QGIS layer sees the same extent and CRS
    from qgis.core import QgsRasterLayer
    layer = QgsRasterLayer(str(out), "r")
    assert layer.isValid() and layer.crs().authid() == "EPSG:32611"


def test_rectify_bad_parameters_fail_with_message(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    with pytest.raises(QgsProcessingException, match="no strip 'x'"):
        processing.run("threeline:rectify", {"MISSION": str(folder), "STRIP": "x", "OUTPUT": str(tmp_path / "a.tif")})
    with pytest.raises(QgsProcessingException, match="PIXEL_SIZE"):
        processing.run("threeline:rectify", {"MISSION": str(folder), "PIXEL_SIZE": -1.0,
                                              "OUTPUT": str(tmp_path / "a.tif")})
    assert not (tmp_path / "a.tif").exists()


@pytest.mark.slow
def test_rectify_through_qgis_process(qgis_process_env, short_mission, tmp_path):
    folder, _ = short_mission
    out = tmp_path / "backward.tif"
    # CALIBRATION as a folder holding a calibration.json (an adjustment output folder or truth/)
    proc = subprocess.run(["/usr/bin/qgis_process.bin", "--json", "run", "threeline:rectify", "--",
                           f"MISSION={folder}", "CHANNEL=backward", "METHOD=indirect",
                           f"CALIBRATION={folder / 'truth'}", f"OUTPUT={out}"],
                          env=qgis_process_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["results"]["OUTPUT"] == str(out)
    ds = gdal.Open(str(out))
    assert ds.GetMetadataItem("THREELINE_CALIBRATION").startswith("calibration.json sha256=")
    assert ds.GetMetadataItem("THREELINE_CHANNEL") == "backward"


def test_rectify_direct_georeferencing_metadata(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    out = tmp_path / "fwd.tif"
    processing.run("threeline:rectify", {"MISSION": str(folder), "CHANNEL": "forward", "OUTPUT": str(out)})
    assert gdal.Open(str(out)).GetMetadataItem("THREELINE_CALIBRATION") == "direct"
