"""A killed QGIS process that measured loses nothing it confirmed; "Adjust now" runs in
the background and updates the residual layer in place (the L1 views:
test_desktop_rasters.py)."""
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from desk_helpers import truth_measurements, wait_for
from killed_process import child_env, kill_after_line

pytestmark = pytest.mark.qgis
HERE = Path(__file__).resolve().parent


def test_killed_qgis_process_keeps_the_measurement(desk_mission, tmp_path):
    folder, _ = desk_mission
    truth = truth_measurements(folder)
    store = tmp_path / "killed.gpkg"
    pid = "P004"
    tl, ts = truth[("strip01", pid, "forward")]
    line = kill_after_line([sys.executable, str(HERE / "measure_and_wait.py"), str(folder / "mission.json"),
                            str(store), pid, "forward", str(tl + 1.0), str(ts - 0.8)],
                           "ACCEPTED", child_env(QT_QPA_PLATFORM="offscreen"))
    _, l_txt, s_txt = line.split()
    from threeline.core.measurement.store import MeasurementStore
    with MeasurementStore(store) as st:
        m = st.get("strip01", pid, "forward")
    assert m is not None and (m.line, m.sample) == (float(l_txt), float(s_txt))
    assert np.hypot(m.line - tl, m.sample - ts) < 0.3


def test_adjust_now_updates_the_residual_layer(plugin, desk_mission, tmp_path, monkeypatch):
    from qgis.core import QgsProject
    folder, _ = desk_mission
    d = plugin.desktop
    d.open_mission(str(folder / "mission.json"), str(tmp_path / "s.gpkg"))
    dock = d.dock
    n_obs = len(dock.session.store)
    task = dock.run_adjustment()
    assert task is not None
    assert not dock.buttons["adjust"].isEnabled() and dock.buttons["cancel"].isEnabled()
    assert wait_for(lambda: not task.active, 240), "the adjustment did not finish"
    assert dock.adjustment_folder and os.path.isfile(os.path.join(dock.adjustment_folder, "summary.json")), \
        dock.status.text()
    assert dock.session.calibration == dock.adjustment_folder       # the views use the adjustment
    res = [l for l in d.layers.layers() if l.name().startswith("Residuals")]
    assert len(res) == 1 and res[0].featureCount() == n_obs
    assert "1 px = " in res[0].name()
    # the shipped style (styles/residuals.qml), the one the Processing outputs load
    assert res[0].renderer().type() == "RuleRenderer"
    assert any("rejected" in r.label() for r in res[0].renderer().rootRule().descendants())
    assert "sigma0" in dock.summary_label.text() and "boresight" in dock.summary_label.text()
    pid = dock._point_ids()[10]
    row = dock._point_ids().index(pid)
    assert dock.table.item(row, 5).text() != ""
    # move one measurement by 4 px and adjust again: its residual grows, the layer is replaced
    old = dock.residuals[("strip01", pid, "nadir")]["v_px"]
    m = dock.session.store.get("strip01", pid, "nadir")
    dock.select_point(pid)
    dock.measure("nadir", m.line + 4.0, m.sample)
    dock.accept("nadir")
    first = dock.adjustment_folder
    task = dock.run_adjustment()
    assert wait_for(lambda: not task.active, 240)
    assert dock.adjustment_folder != first
    new = dock.residuals[("strip01", pid, "nadir")]["v_px"]
    assert new > old + 1.0, (old, new)
    res = [l for l in d.layers.layers() if l.name().startswith("Residuals")]
    assert len(res) == 1
    f = next(f for f in res[0].getFeatures() if f["point"] == pid and f["channel"] == "nadir")
    assert f["v_px"] == pytest.approx(new)
    assert len(QgsProject.instance().layerTreeRoot().findGroup("ThreeLine: mission").findLayers()) == 8
    # the observation table, sorted by |w|: the moved observation first; double-click goes to it
    ot = dock.obs_table
    ws = [float(ot.item(r, 5).text()) for r in range(ot.rowCount()) if ot.item(r, 5).text()]
    assert ws == sorted(ws, reverse=True) and len(ws) > 100
    assert (ot.item(0, 1).text(), ot.item(0, 2).text()) == (pid, "nadir")
    dock.select_point(dock._point_ids()[0])
    ot.cellDoubleClicked.emit(0, 0)
    assert dock.point == pid
    # the attitude plot shows the correction of the strip (drawn when its tab is shown)
    dock.tabs.setCurrentWidget(dock.plot)
    ax = dock.plot.figure.axes[0]
    assert len(ax.lines) == 3 and "strip01" in dock.plot.series
    # the attitude correction layer
    att = [l for l in d.layers.layers() if l.name() == "Attitude correction"]
    assert len(att) == 1 and att[0].featureCount() > 10
    pts = next(l for l in d.layers.layers() if l.name() == "Adjusted points")
    chk = next(l for l in d.layers.layers() if l.name().startswith("Check point errors"))
    n_check = int(np.sum(dock.session.mission.ground_points.role == "check"))
    assert chk.featureCount() == n_check
    summary = dock.summary
    dxy = np.array([f["d_xy"] for f in pts.getFeatures() if f["role"] == "check"])
    dxy_rms = np.sqrt(np.mean(dxy ** 2))
    assert dxy_rms == pytest.approx(np.hypot(summary["check"]["rmse_x_m"], summary["check"]["rmse_y_m"]), rel=1e-3)
    print("adjust now: {:.2f} s, {} observations".format(task.elapsed_s, n_obs))
    # the report is written when it is opened
    assert not os.path.exists(os.path.join(dock.adjustment_folder, "report.html"))
    from qgis.PyQt.QtGui import QDesktopServices
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url.toLocalFile()) or True)
    path = dock.open_report()
    assert opened == [path] and os.path.getsize(path) > 1000
