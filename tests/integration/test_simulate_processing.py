"""threeline:simulatemission through processing.run (in-process), then validated."""

import json
import os

import pytest
from qgis.core import QgsApplication, QgsProcessingException, QgsProcessingFeedback

pytestmark = pytest.mark.qgis

ALG = "threeline:simulatemission"


def _alg(threeline_provider):
    """The registered algorithm, or (until the lead registers it in provider.py) an
    instance of the class, which processing.run accepts as well."""
    if QgsApplication.processingRegistry().algorithmById(ALG) is not None:
        return ALG
    from threeline.processing.algorithms.simulate_mission import SimulateMissionAlgorithm

    alg = SimulateMissionAlgorithm()
    alg.initAlgorithm()
    return alg


SMALL = {"PRESET": "mini", "SEED": 5, "STRIP_LENGTH": 2700.0, "N_CONTROL": 4, "N_POINTS": 30,
         "IMU_GRADE": "tactical", "GPS_OFFSET": "0.1,-0.2,0.3", "GPS_DRIFT": "", "GPS_NOISE": "0.03"}


def test_simulate_then_validate(threeline_provider, tmp_path):
    import processing

    out = tmp_path / "sim"
    params = dict(SMALL, OUTPUT_FOLDER=str(out))
    result = processing.run(_alg(threeline_provider), params)
    assert result["OUTPUT_FOLDER"] == str(out)
    assert os.path.isfile(result["MISSION"])
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    p = sim["parameters"]
    assert p["imu_grade"] == "tactical" and p["gps_offset_m"] == [0.1, -0.2, 0.3]
    assert p["gps_noise_m"] == [0.03, 0.03, 0.03] and p["n_control"] == 4 and p["n_lines"] == 900
    assert result["N_POINTS_OUT"] > 10
    report = tmp_path / "report.json"
    v = processing.run("threeline:validatemission", {"MISSION": str(out), "OUTPUT": str(report)})
    assert v["OK"] is True


def test_geometry_only_raw_imu_gps(threeline_provider, tmp_path):
    """RENDER_IMAGES=false, STORE_TRAJECTORY=false: the paper's set-up in seconds; the
    strips carry raw IMU/GPS only and the mission is still valid."""
    import processing

    out = tmp_path / "geo"
    result = processing.run(_alg(threeline_provider), dict(SMALL, OUTPUT_FOLDER=str(out), RENDER_IMAGES=False,
                                                           STORE_TRAJECTORY=False))
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    assert sim["parameters"]["render_images"] is False and sim["parameters"]["store_trajectory"] is False
    strip = json.loads((out / "strips" / "strip01" / "strip.json").read_text(encoding="utf-8"))
    assert "trajectory" not in strip and strip.get("imu") and strip.get("gps")
    assert not (out / "strips" / "strip01" / "trajectory.csv").exists()
    v = processing.run("threeline:validatemission", {"MISSION": result["MISSION"],
                                                     "OUTPUT": str(tmp_path / "report.json")})
    assert v["OK"] is True


def test_enum_index_and_bad_values(threeline_provider, tmp_path):
    import processing

    with pytest.raises(QgsProcessingException):
        processing.run(_alg(threeline_provider), dict(SMALL, GPS_OFFSET="1,2", OUTPUT_FOLDER=str(tmp_path / "x")))
    assert not (tmp_path / "x").exists() or not os.listdir(tmp_path / "x")


def test_cancel_leaves_no_output(threeline_provider, tmp_path):
    import processing

    class CancelSoon(QgsProcessingFeedback):
        def setProgress(self, p):  # noqa: N802
            super().setProgress(p)
            if p > 10:
                self.cancel()

    out = tmp_path / "canceled"
    with pytest.raises(QgsProcessingException, match="cancel"):
        processing.run(_alg(threeline_provider), dict(SMALL, OUTPUT_FOLDER=str(out)), feedback=CancelSoon())
    assert not out.exists() or not os.listdir(out)
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]


def _user_dem(path, crs="EPSG:3310"):
    """A DEM of the user's own: the north-east part of the shipped one, warped to
    California Albers at 40 m and turned upside down (h' = 2500 - h), so that its
    terrain differs from the shipped DEM's everywhere."""
    from osgeo import gdal

    from threeline.core.simulation.presets import DEFAULT_DEM

    warped = gdal.Warp("", DEFAULT_DEM, format="MEM", dstSRS=crs, xRes=40, yRes=40,
                       outputBounds=(398000, 3794000, 410000, 3806000), outputBoundsSRS="EPSG:32611",
                       resampleAlg="bilinear", dstNodata=-9999)
    arr = warped.GetRasterBand(1).ReadAsArray().astype(float)
    assert (arr != -9999).all()
    out = gdal.GetDriverByName("GTiff").Create(str(path), warped.RasterXSize, warped.RasterYSize, 1, gdal.GDT_Float32)
    out.SetGeoTransform(warped.GetGeoTransform())
    out.SetProjection(warped.GetProjection())
    out.GetRasterBand(1).WriteArray(2500.0 - arr)
    out = None
    return path


def test_user_dem_and_texture(threeline_provider, tmp_path):
    """DEM and TEXTURE of the user's own: the mission lies on that DEM in its CRS, the
    truth DEM is that terrain placed by the documented transform, and simulation.json
    names the files."""
    import numpy as np
    import processing
    from osgeo import gdal

    from threeline.core.simulation.presets import DEFAULT_TEXTURES

    dem_path = _user_dem(tmp_path / "my_dem.tif")
    photo = tmp_path / "my_photo.png"
    src = gdal.Open(DEFAULT_TEXTURES[1])
    gdal.Translate(str(photo), src, format="PNG", bandList=[1], srcWin=[0, 0, 1800, 1500])
    out = tmp_path / "own"
    result = processing.run(_alg(threeline_provider), dict(SMALL, OUTPUT_FOLDER=str(out), RENDER_IMAGES=False,
                                                           DEM=str(dem_path), TEXTURE=[str(photo)]))
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    assert sim["parameters"]["dem_path"] == str(dem_path) and sim["terrain"]["dem"] == str(dem_path)
    assert sim["parameters"]["texture_paths"] == [str(photo)] and sim["radiance"]["texture"]["photos"] == [str(photo)]
    mission = json.loads((out / "mission.json").read_text(encoding="utf-8"))
    assert mission["crs"] == "EPSG:3310"

    # truth/dem.tif = base + relief_scale (h_user - h_ref), sampled at its own pixel centres
    truth = gdal.Open(str(out / "truth" / "dem.tif"))
    h = truth.GetRasterBand(1).ReadAsArray().astype(float)
    gt = truth.GetGeoTransform()
    rows, cols = np.mgrid[5:h.shape[0] - 5:7, 5:h.shape[1] - 5:7]
    x, y = gt[0] + (cols + 0.5) * gt[1], gt[3] + (rows + 0.5) * gt[5]
    user = gdal.Open(str(dem_path))
    ugt = user.GetGeoTransform()
    ua = user.GetRasterBand(1).ReadAsArray().astype(float)
    from scipy.ndimage import map_coordinates
    expected = map_coordinates(ua, [(y - ugt[3]) / ugt[5] - 0.5, (x - ugt[0]) / ugt[1] - 0.5], order=1)
    t = sim["terrain"]
    expected = t["base_height_m"] + t["relief_scale"] * (expected - t["h_ref_m"])
    got = h[rows, cols]
    assert np.isfinite(got).all() and got.size > 200
    diff = got - expected
    # the truth surface is resampled once onto an m-frame grid of the DEM's spacing
    assert np.median(np.abs(diff)) < 1.0 and np.abs(diff).max() < 15.0, (np.median(np.abs(diff)), np.abs(diff).max())
    assert np.std(got) > 50.0           # real relief, not a plane
    v = processing.run("threeline:validatemission", {"MISSION": result["MISSION"],
                                                     "OUTPUT": str(tmp_path / "report.json")})
    assert v["OK"] is True


@pytest.mark.parametrize("case", ["not a raster", "too small", "geographic", "missing texture"])
def test_bad_dem_or_texture_named_in_the_error(threeline_provider, tmp_path, case):
    import processing
    from osgeo import gdal

    from threeline.core.simulation.presets import DEFAULT_DEM

    params = dict(SMALL, OUTPUT_FOLDER=str(tmp_path / "x"), RENDER_IMAGES=False)
    if case == "not a raster":
        bad = tmp_path / "dem.tif"
        bad.write_text("time,lat,lon\n1,2,3\n", encoding="utf-8")
        params["DEM"], expect = str(bad), "dem.tif: GDAL cannot read it as a raster"
    elif case == "too small":
        bad = tmp_path / "small.tif"
        gdal.Translate(str(bad), DEFAULT_DEM, srcWin=[500, 300, 80, 60])
        params["DEM"], expect = str(bad), "reaches beyond the DEM " + str(bad)
    elif case == "geographic":
        bad = tmp_path / "geo.tif"
        gdal.Warp(str(bad), DEFAULT_DEM, dstSRS="EPSG:4326")
        params["DEM"], expect = str(bad), "geo.tif: its CRS must be projected with metre units"
    else:
        params["TEXTURE"], expect = [str(tmp_path / "nope.jpg")], "nope.jpg"
    with pytest.raises(QgsProcessingException) as err:
        processing.run(_alg(threeline_provider), params)
    assert expect in str(err.value)
    assert not (tmp_path / "x").exists() or not os.listdir(tmp_path / "x")
