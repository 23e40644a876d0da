"""The mission on the map: "Open mission" and drag-and-drop add a layer group in the
mission CRS (flight lines, footprints, ground points by role with measurement counts);
nothing is written into the mission folder; unload leaves nothing behind."""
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
    folder, _ = desk_mission
    window = desk_iface.mainWindow()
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
