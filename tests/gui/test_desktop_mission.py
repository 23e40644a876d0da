"""The mission on the map: "Open mission" and drag-and-drop add a layer group in the
mission CRS (flight lines, footprints, ground points by role with measurement counts);
nothing is written into the mission folder; unload leaves nothing behind."""
import gc
import os

import numpy as np
import pytest

from desk_helpers import flush, truth_measurements

pytestmark = pytest.mark.qgis


def _snapshot(folder):
    return {os.path.relpath(os.path.join(d, f), folder): os.stat(os.path.join(d, f)).st_mtime_ns
            for d, _, files in os.walk(folder) for f in files}


def test_open_mission_adds_layer_group(plugin, desk_mission, tmp_path):
    from qgis.core import QgsGeometry, QgsPointXY, QgsProject
    folder, _ = desk_mission
    before = _snapshot(folder)
    desktop = plugin.desktop
    session = desktop.open_mission(str(folder / "mission.json"), str(tmp_path / "store.gpkg"))
    assert session is not None
    group = QgsProject.instance().layerTreeRoot().findGroup("ThreeLine: mission")
    assert group is not None
    layers = {l.name(): l for l in desktop.layers.layers()}
    assert set(layers) == {"Ground points", "Flight lines", "Strip footprints", "Flight track"}
    for layer in layers.values():
        assert layer.crs().authid() == "EPSG:32611"
    gp = layers["Ground points"]
    feats = list(gp.getFeatures())
    assert len(feats) == len(session.mission.ground_points)
    assert {f["role"] for f in feats} == {"control", "check"}
    # counts per point and channel = the store's (a new store holds the mission's measurements)
    meas = session.mission.measurements
    for f in feats:
        for c in ("forward", "nadir", "backward"):
            assert f["n_" + c] == int(np.sum((meas.ids == f["id"]) & (meas.channel == c)))
    # every truth image position lies in the footprint of its channel
    truth = truth_measurements(folder)
    fp = {f["channel"]: f.geometry() for f in layers["Strip footprints"].getFeatures()}
    assert set(fp) == {"forward", "nadir", "backward"}
    xyz = dict(zip(session.mission.ground_points.ids, session.mission.ground_points.xyz))
    for (strip, pid, ch) in truth:
        assert fp[ch].contains(QgsGeometry.fromPointXY(QgsPointXY(*xyz[pid][:2]))), (pid, ch)
    # the flight line runs over the nadir footprint's centre line
    line = next(layers["Flight lines"].getFeatures()).geometry()
    assert line.length() > 0.9 * 1100 * 3.0
    assert fp["nadir"].intersects(line)
    assert _snapshot(folder) == before, "the mission folder was changed"
    assert not any(p.endswith(".gpkg") for p in os.listdir(folder))


def test_drop_of_mission_json_opens_it(plugin, desk_mission, desk_iface, tmp_path, monkeypatch):
    folder, _ = desk_mission
    desktop = plugin.desktop
    handler = desk_iface.drop_handlers[0]
    monkeypatch.setattr(desktop, "store_path_for", lambda p: str(tmp_path / "dropped.gpkg"))
    assert handler.handleFileDrop(str(folder / "ground_points.csv")) is False
    assert desktop.session is None
    assert handler.handleFileDrop(str(folder / "mission.json")) is True
    assert desktop.session is not None and desktop.session.store.path == str(tmp_path / "dropped.gpkg")
    assert desktop.dock.isVisible()


def test_unload_and_reload_leave_nothing(desk_iface, desk_mission, tmp_path, qgis_new_project):
    from qgis.core import QgsProject
    from qgis.PyQt.QtWidgets import QAction, QDockWidget, QToolBar
    from threeline.plugin.threeline_plugin import ThreeLinePlugin
    from qgis.gui import QgsMapCanvas
    folder, _ = desk_mission
    window = desk_iface.mainWindow()
    project = QgsProject.instance()
    signals = (project.readProject, project.layersAdded)
    # objects of earlier tests in this process that are already unreachable go now, not
    # during the rounds (their slots would leave fewer receivers than the baseline)
    gc.collect()
    flush()
    receivers = [project.receivers(sig) for sig in signals]
    for round_ in range(2):
        p = ThreeLinePlugin(desk_iface)
        p.initGui()
        d = p.desktop
        d.open_mission(str(folder / "mission.json"), str(tmp_path / "store.gpkg"))
        dock = d.dock
        dock.select_point(dock._point_ids()[3])
        v = dock.views["nadir"]
        dock.on_move(v, v.pixel_to_map(500.0, 500.0))
        assert len(QgsProject.instance().mapLayers()) == 4
        p.unload()
        flush()
        assert QgsProject.instance().mapLayers() == {}
        assert QgsProject.instance().layerTreeRoot().findGroup("ThreeLine: mission") is None
        assert window.findChildren(QDockWidget, "ThreeLineMeasurementDock") == []
        assert [a for a in window.findChildren(QAction) if a.objectName().startswith("ThreeLine")] == []
        assert window.findChildren(QToolBar, "ThreeLineToolbar") == []
        assert desk_iface.drop_handlers == []
        assert [c for c in window.findChildren(QgsMapCanvas) if c.objectName().startswith("ThreeLine")] == []
        assert [project.receivers(sig) for sig in signals] == receivers      # no slot left connected


def test_dock_state_is_remembered_per_project(plugin, desk_mission, tmp_path):
    from qgis.core import QgsProject
    folder, _ = desk_mission
    d = plugin.desktop
    store = tmp_path / "state.gpkg"
    d.open_mission(str(folder / "mission.json"), str(store), str(folder / "truth" / "calibration.json"))
    dock = d.dock
    pid = dock._point_ids()[7]
    dock.zoom_spin.setValue(8.0)
    dock.radius_spin.setValue(4.5)
    dock.select_point(pid)
    project = QgsProject.instance()
    path = str(tmp_path / "work.qgz")
    assert project.write(path)
    d.close_mission()
    project.clear()
    dock.zoom_spin.setValue(2.0)
    assert project.read(path)
    assert d.session is not None and d.session.store.path == str(store)
    assert d.session.calibration == str(folder / "truth" / "calibration.json")
    assert dock.point == pid
    assert (dock.zoom_spin.value(), dock.radius_spin.value()) == (8.0, 4.5)


def test_actions_and_dock_strings_go_through_tr_with_icons_and_tooltips(desk_iface, qgis_new_project):
    """A translator that marks every ThreeLine string (contexts ThreeLine*): each action's text and tooltip,
    the dock's title, buttons, tool tips and tabs come out marked; every action has an
    icon that renders."""
    from qgis.PyQt.QtCore import QCoreApplication, QTranslator
    from qgis.PyQt.QtWidgets import QAction
    from threeline.plugin.threeline_plugin import ThreeLinePlugin

    class Marking(QTranslator):
        def translate(self, context, text, disambiguation=None, n=-1):
            return "\u00a7" + text if context.startswith("ThreeLine") and text else ""

    marker = Marking()
    QCoreApplication.installTranslator(marker)
    p = ThreeLinePlugin(desk_iface)
    try:
        p.initGui()
        acts = [a for a in desk_iface.mainWindow().findChildren(QAction) if a.objectName().startswith("ThreeLine")]
        assert len(acts) == 6
        for a in acts:
            assert a.text().startswith("\u00a7") and a.toolTip().startswith("\u00a7"), a.objectName()
            assert not a.icon().pixmap(16, 16).isNull(), a.objectName()
        dock = p.desktop.dock
        assert dock.windowTitle().startswith("\u00a7")
        for key, b in dock.buttons.items():
            assert b.text().startswith("\u00a7") and b.toolTip().startswith("\u00a7"), key
        assert all(dock.tabs.tabText(i).startswith("\u00a7") for i in range(dock.tabs.count()))
        for w in (dock.strip_box, dock.orientation_box, dock.mode_box, dock.radius_spin, dock.zoom_spin,
                  dock.magnifier, dock.table, dock.obs_table):
            assert w.toolTip().startswith("\u00a7"), w
    finally:
        p.unload()
        QCoreApplication.removeTranslator(marker)
        flush()
