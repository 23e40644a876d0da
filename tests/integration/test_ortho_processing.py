"""threeline:ortho and threeline:mosaic through processing.run and qgis_process.bin on a
short simulated mission: the GeoTIFFs reopen north-up with CRS, metadata and alpha, and
bad parameters fail with a message naming them."""

import json
import os
import subprocess
import sys

import pytest
from osgeo import gdal
from qgis.core import QgsProcessingException

pytestmark = pytest.mark.qgis

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))


@pytest.fixture(scope="module")
def short_mission(tmp_path_factory):
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "rectify_short", n_lines=800, n_points=30)


def test_ortho_and_mosaic_through_processing_run(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    outs = []
    for channel, method in (("forward", "indirect"), ("backward", "direct")):
        out = tmp_path / f"{channel}.tif"
        result = processing.run("threeline:ortho", {
            "MISSION": str(folder), "CHANNEL": channel, "CALIBRATION": str(folder / "truth" / "calibration.json"),
            "DTM": str(folder / "truth" / "dem.tif"), "PIXEL_SIZE": 6.0, "METHOD": method, "RESAMPLING": "bicubic",
            "OUTPUT": str(out)})
        assert result["OUTPUT"] == str(out) and result["HIDDEN_CELLS"] >= 0
        ds = gdal.Open(str(out))
        gt = ds.GetGeoTransform()
        assert gt[1] == pytest.approx(6.0) and gt[2] == 0 and gt[4] == 0
        assert "32611" in ds.GetSpatialRef().GetAuthorityCode(None)
        md = ds.GetMetadata()
        assert md["THREELINE_PRODUCT"] == "ortho" and md["THREELINE_CHANNEL"] == channel
        assert md["THREELINE_METHOD"] == method
        alpha = ds.GetRasterBand(2).ReadAsArray()
        img = ds.GetRasterBand(1).ReadAsArray()
        assert (alpha == 255).mean() > 0.3 and img[alpha == 255].std() > 5
        outs.append(out)
    mos = tmp_path / "mosaic.tif"
    result = processing.run("threeline:mosaic", {"INPUTS": [str(p) for p in outs], "BALANCE": True,
                                                 "OUTPUT": str(mos)})
    ds = gdal.Open(str(mos))
    assert ds.GetMetadataItem("THREELINE_PRODUCT") == "ortho"
    assert ds.GetMetadataItem("THREELINE_CHANNEL") == "mixed"
    a = ds.GetRasterBand(2).ReadAsArray() > 0
    # the dataset is kept alive while its band is read (GDAL's Python bindings)
    sizes = [int((gdal.Open(str(p)).ReadAsArray()[1] > 0).sum()) for p in outs]
    assert a.sum() >= max(sizes)
    from qgis.core import QgsRasterLayer
    layer = QgsRasterLayer(str(mos), "m")
    assert layer.isValid() and layer.crs().authid() == "EPSG:32611"


def test_ortho_bad_parameters_fail_with_message(threeline_provider, short_mission, tmp_path):
    import processing

    folder, _ = short_mission
    dtm = str(folder / "truth" / "dem.tif")
    with pytest.raises(QgsProcessingException, match="no strip 'x'"):
        processing.run("threeline:ortho", {"MISSION": str(folder), "STRIP": "x", "DTM": dtm,
                                           "OUTPUT": str(tmp_path / "a.tif")})
    with pytest.raises(QgsProcessingException, match="not an ortho image"):
        processing.run("threeline:mosaic", {"INPUTS": [dtm], "OUTPUT": str(tmp_path / "a.tif")})
    assert not (tmp_path / "a.tif").exists()


@pytest.mark.slow
def test_ortho_through_qgis_process(qgis_process_env, short_mission, tmp_path):
    folder, _ = short_mission
    out = tmp_path / "nadir.tif"
    proc = subprocess.run(["/usr/bin/qgis_process.bin", "--json", "run", "threeline:ortho", "--",
                           f"MISSION={folder}", f"DTM={folder / 'truth' / 'dem.tif'}", "PIXEL_SIZE=9",
                           "METHOD=indirect", f"OUTPUT={out}"],
                          env=qgis_process_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["results"]["OUTPUT"] == str(out)
    ds = gdal.Open(str(out))
    assert ds.GetMetadataItem("THREELINE_CALIBRATION") == "direct"
    assert ds.GetMetadataItem("THREELINE_PRODUCT") == "ortho"
