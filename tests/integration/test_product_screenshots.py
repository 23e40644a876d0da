"""scripts/product_screenshots.py on a short simulated mission (800 lines, the truth DEM as
DTM): the three PNGs are drawn by QGIS's renderer and show something, and the rotated
grid of the rectified channels is where QGIS puts it (layer extent = bounding box of the
geotransform corners; the value QGIS identifies at a ground point = GDAL's pixel there)."""
import importlib.util
import os
import sys
from pathlib import Path

import pytest
from osgeo import gdal

pytestmark = pytest.mark.qgis

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "core"))


def _script():
    spec = importlib.util.spec_from_file_location("product_screenshots", REPO / "scripts" / "product_screenshots.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def shots(qgis_app, tmp_path_factory):
    from sim_fixtures import make_mission
    folder, _ = make_mission(tmp_path_factory, "rectify_short", n_lines=800, n_points=30)
    work = tmp_path_factory.mktemp("screens")
    mod = _script()
    report = mod.make_screenshots(str(folder), str(work), str(work / "img"), dtm="truth", width=400)
    return mod, folder, work, report


def test_pngs_written_and_not_blank(shots):
    from qgis.PyQt.QtGui import QImage
    _, _, work, report = shots
    assert sorted(os.listdir(work / "img")) == ["ortho_dtm.png", "rectify_over_base.png",
                                                 "rectify_rotated_grid.png"]
    for name, v in report["pngs"].items():
        img = QImage(v["path"])
        assert not img.isNull() and img.width() == 400 and img.height() > 100, name
        colours, non_white = v["colours_non_white"]
        assert colours > 100 and non_white > 0.5, (name, colours, non_white)


def test_qgis_extent_is_the_rotated_geotransform(shots):
    mod, _, work, report = shots
    for ch in mod.CHANNELS:
        path = str(work / "rectified" / f"{ch}.tif")
        gt = gdal.Open(path).GetGeoTransform()
        assert gt[2] != 0 and gt[4] != 0, ch                      # a rotated grid, not north-up
        e = report["extent"][ch]
        # QGIS reads the rotated grid through a warped VRT: its north-up extent is the
        # corners' bounding box to within a pixel
        assert e["max_diff_px"] < 1.0, (ch, e)
        i = report["identify"][ch]
        assert i["points"] >= 10, (ch, i)
        # nearest-neighbour resampling: every value within a pixel, about 60 % the very pixel
        # (a raster misplaced by one pixel diagonally: ~5 %)
        assert i["within_1px"] == i["points"] and i["equal"] >= 0.3 * i["points"], (ch, i)


def test_identify_check_fails_on_a_misplaced_raster(shots):
    """GDAL's pixel looked up 3 columns off: most ground points find no match in 3 x 3."""
    mod, folder, work, _ = shots
    from threeline.core.io.mission_io import load_mission
    xy = load_mission(str(folder), open_images=False).ground_points.xyz[:, :2]
    i = mod.identify_check(str(work / "rectified" / "nadir.tif"), xy, shift_px=(3, 0))
    assert i["points"] >= 10 and i["within_1px"] < 0.6 * i["points"], i


def test_qgis_follows_a_moved_geotransform(shots, tmp_path):
    """The same raster with its origin moved 5 pixels east: QGIS's extent moves with it."""
    mod, _, work, _ = shots
    src = str(work / "rectified" / "nadir.tif")
    moved = str(tmp_path / "moved.tif")
    gdal.Translate(moved, src)
    ds = gdal.Open(moved, gdal.GA_Update)
    gt = list(ds.GetGeoTransform())
    ref = mod.extent_check(src)
    gt[0] += 5 * ref["pixel_size_m"]
    ds.SetGeoTransform(gt)
    ds = None
    g = mod.extent_check(moved)["gdal"]
    assert g[0] - ref["gdal"][0] == pytest.approx(5 * ref["pixel_size_m"], rel=1e-6)
    q = mod.extent_check(moved)["qgis"]
    assert q[0] - ref["qgis"][0] == pytest.approx(5 * ref["pixel_size_m"], abs=0.5 * ref["pixel_size_m"])


def test_ortho_targets_on_the_truth(shots):
    o = shots[3]["ortho"]
    assert o["targets"] >= 10 and o["ncc"] > 0.9
    assert o["rms_x_px"] < 0.5 and o["rms_y_px"] < 0.5, o
