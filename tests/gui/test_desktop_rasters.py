"""The mission's rasters on the map and in the dock: the real output of
core/products/rectify.py (rotated geotransform, THREELINE_PLANE_H, THREELINE_TRACK_DEG)
found in a results folder goes into the mission's group with its style and becomes the
dock's L1 view; a plate measured there is stored as its original-strip pixel (<= 0.3 px
of truth after refinement) and exported as its plane point; a raster the plugin's
algorithms load into the project joins the group; foreign rasters stay out."""
import os

import numpy as np
import pytest
from osgeo import gdal
from qgis.PyQt.QtCore import QPoint, Qt
from qgis.PyQt.QtTest import QTest

from desk_helpers import flush, truth_measurements

pytestmark = pytest.mark.qgis


@pytest.fixture(scope="module")
def rectified_nadir(desk_mission, tmp_path_factory):
    """threeline:rectify's core function on the desk mission's nadir channel with the
    truth calibration, pixels of 2 GSD (a lean test; the link does not depend on it)."""
    from threeline.core.products.rectify import rectify
    folder, _ = desk_mission
    out = tmp_path_factory.mktemp("results") / "rectified"
    out.mkdir()
    summary = rectify(str(folder / "mission.json"), str(out / "strip01_nadir.tif"), channel="nadir",
                      calibration=str(folder / "truth" / "calibration.json"), pixel_size=6.0)
    return out, summary


def _dtm_copy(folder, path):
    """The simulator's DEM written as a plugin DTM (GeoTiffWriter, THREELINE_PRODUCT=dtm)."""
    from threeline.core.io.raster_io import GeoTiffWriter
    ds = gdal.Open(str(folder / "truth" / "dem.tif"))
    a = ds.GetRasterBand(1).ReadAsArray().astype(np.float32)
    with GeoTiffWriter(path, a.shape[1], a.shape[0], ds.GetGeoTransform(), ds.GetProjection(), np.float32,
                       nodata=-9999.0, metadata={"THREELINE_PRODUCT": "dtm",
                                                 "THREELINE_CALIBRATION": "direct"}) as w:
        w.write(a, 0, 0)
    return path


def test_rectify_output_in_the_group_and_measured_in_l1(plugin, desk_mission, rectified_nadir, tmp_path):
    from qgis.core import QgsProject, QgsRasterLayer
    from threeline.core.geometry.projection import OK, ground_to_image, image_to_ground
    from threeline.core.geometry.terrain import EllipsoidalHeightSurface
    from threeline.core.io.rectified_measurements_io import read_rectified_measurements
    folder, _ = desk_mission
    results, summary = rectified_nadir
    truth = truth_measurements(folder)
    d = plugin.desktop
    d.open_mission(str(folder / "mission.json"), str(tmp_path / "s.gpkg"), str(folder / "truth" / "calibration.json"))
    dock, session = d.dock, d.session
    foreign = results / "ortho_of_someone_else.tif"
    gdal.Translate(str(foreign), str(folder / "truth" / "ortho.tif"))       # no THREELINE metadata
    added = d.add_rasters(str(results))
    assert [a.name() for a in added] == ["Rectified strip01 nadir (strip01_nadir.tif)"]
    group = QgsProject.instance().layerTreeRoot().findGroup("ThreeLine: mission")
    rect = added[0]
    assert group.findLayer(rect.id()) is not None
    assert group.children()[-1].layerId() == rect.id()                 # under the vector layers
    assert rect.renderer().type() == "singlebandgray"
    assert rect.renderer().alphaBand() == 2                              # transparent outside the strip
    ce = rect.renderer().contrastEnhancement()
    assert 0 <= ce.minimumValue() < ce.maximumValue() <= 255
    assert d.add_rasters(str(results)) == []                              # not twice
    # the dock's L1 view is the rectify output (rotated grid, its metadata)
    md = gdal.Open(rect.source()).GetMetadata()
    gt = gdal.Open(rect.source()).GetGeoTransform()
    assert abs(gt[2]) > 1e-3 and abs(float(md["THREELINE_TRACK_DEG"]) - summary["track_deg"]) < 1e-5
    plane_h = float(md["THREELINE_PLANE_H"])
    dock.set_view_mode("L1")
    QTest.qWait(500)
    view = dock.views["nadir"]
    assert view.rectified is not None and view.rectified.path == rect.source()
    # the plate of a check point: its truth pixel cast onto the image's plane, clicked 1.5 px off
    pid = next(p for p in session.point_ids() if session.role(p) == "check" and ("strip01", p, "nadir") in truth)
    dock.select_point(pid)
    model, crs = session.model("strip01"), session.mission.mission_crs()
    tl, ts = truth[("strip01", pid, "nadir")]
    X, ok = image_to_ground(model, "nadir", [tl], [ts], EllipsoidalHeightSurface(plane_h, session.mission.frame()))
    assert ok[0]
    xy_true = crs.m_to_crs(X)[0, :2]
    from qgis.core import QgsPointXY
    sp = view.canvas.getCoordinateTransform().transform(QgsPointXY(xy_true[0] + 4.0, xy_true[1] - 3.0))
    QTest.mouseClick(view.canvas.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                     QPoint(int(round(sp.x())), int(round(sp.y()))))
    pending = dock.pending["nadir"]
    assert 1.0 < np.hypot(pending[0] - tl, pending[1] - ts) < 6.0         # the click, in the strip
    QTest.keyClick(view.canvas, Qt.Key.Key_R)
    QTest.keyClick(view.canvas, Qt.Key.Key_Return)
    m = session.store.get("strip01", pid, "nadir")
    assert m is not None and np.hypot(m.line - tl, m.sample - ts) <= 0.3
    # exported as its plane point: h = THREELINE_PLANE_H, back in the strip at the stored pixel
    out = tmp_path / "rectified_measurements.csv"
    assert session.store.export_rectified_csv(out) == 1
    r = read_rectified_measurements(str(out))
    assert list(r.ids) == [pid] and r.channel[0] == "nadir" and r.xyz[0, 2] == pytest.approx(plane_h)
    gsd = summary["pixel_size_m"] / 2.0
    assert np.hypot(*(r.xyz[0, :2] - xy_true)) <= 0.3 * gsd * 1.5
    l, s, f = ground_to_image(model, "nadir", crs.crs_to_m(r.xyz[:1]))
    assert f[0] == OK and np.hypot(l[0] - m.line, s[0] - m.sample) < 0.01
    # a raster of the mission loaded into the project (as the plugin's algorithms do) joins
    # the group with its style; a foreign raster stays where it was
    dtm = _dtm_copy(folder, str(tmp_path / "dtm.tif"))
    layer = QgsRasterLayer(dtm, "dtm from processing")
    other = QgsRasterLayer(str(foreign), "someone's ortho")
    QgsProject.instance().addMapLayers([layer, other])
    flush()
    assert group.findLayer(layer.id()) is not None and group.findLayer(other.id()) is None
    assert layer.renderer().type() == "singlebandpseudocolor"
    assert QgsProject.instance().layerTreeRoot().findLayer(layer.id()).parent() is group
    # the rasters are part of the project state; closing the mission removes its layers
    from qgis.core import QgsProject as P
    saved, _ = P.instance().readListEntry("ThreeLine", "rasters", [])
    assert sorted(os.path.normcase(p) for p in saved) == sorted(os.path.normcase(p) for p in
                                                                 (rect.source(), os.path.abspath(dtm)))
    ids = (rect.id(), layer.id(), other.id())
    d.close_mission()
    assert [P.instance().mapLayer(i) is None for i in ids] == [True, True, False]


def test_rasters_and_l1_mode_are_restored_with_the_project(plugin, desk_mission, rectified_nadir, tmp_path):
    from qgis.core import QgsProject
    folder, _ = desk_mission
    results, _ = rectified_nadir
    d = plugin.desktop
    d.open_mission(str(folder / "mission.json"), str(tmp_path / "s.gpkg"), str(folder / "truth" / "calibration.json"))
    assert len(d.add_rasters(str(results))) == 1
    d.dock.set_view_mode("L1")
    project = QgsProject.instance()
    path = str(tmp_path / "work.qgz")
    assert project.write(path)
    d.close_mission()
    project.clear()
    assert d.dock.view_mode == "L1" and d.dock.rectified == {}
    d.dock.set_view_mode("L0")
    assert project.read(path)
    group = project.layerTreeRoot().findGroup("ThreeLine: mission")
    rasters = [n.layer() for n in group.findLayers() if n.layer().name().startswith("Rectified")]
    assert len(rasters) == 1 and rasters[0].renderer().type() == "singlebandgray"
    assert d.dock.view_mode == "L1"
    assert d.dock.views["nadir"].rectified is not None
    assert d.dock.views["nadir"].rectified.path == os.path.join(str(results), "strip01_nadir.tif")
    assert d.dock.views["forward"].rectified is None          # no rectified image of it: the strip
