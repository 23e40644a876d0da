"""A killed QGIS process that measured loses nothing it confirmed; "Adjust now" runs in
the background and updates the residual layer in place; the rectified (L1) views
measure in the original strip through ground_to_image."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from osgeo import gdal, osr
from qgis.PyQt.QtCore import QPoint, Qt
from qgis.PyQt.QtTest import QTest

from desk_helpers import truth_measurements, wait_for

pytestmark = pytest.mark.qgis
HERE = Path(__file__).resolve().parent


def test_killed_qgis_process_keeps_the_measurement(desk_mission, tmp_path):
    folder, _ = desk_mission
    truth = truth_measurements(folder)
    store = tmp_path / "killed.gpkg"
    pid = "P004"
    tl, ts = truth[("strip01", pid, "forward")]
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    proc = subprocess.Popen([sys.executable, str(HERE / "measure_and_wait.py"), str(folder / "mission.json"),
                             str(store), pid, "forward", str(tl + 1.0), str(ts - 0.8)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = ""
        while not line.startswith("ACCEPTED"):
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                pytest.fail("the measuring process ended: " + proc.stderr.read()[-3000:])
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
    assert proc.returncode == -signal.SIGKILL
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
    # the attitude plot shows the correction of the strip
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


def _rectified_image(session, channel, plane_h, path, gsd=3.0):
    """A rectified image in the documented layout made in the test: a flight-aligned grid
    (rotated geotransform) on the plane h = plane_h, each cell the strip pixel that
    ground_to_image gives for (x, y, plane_h)."""
    from threeline.core.geometry.projection import ground_to_image
    from threeline.core.matching.patches import bicubic
    model = session.model("strip01")
    crs = session.mission.mission_crs()
    X0, _ = model.pose(np.array([0.0, model.n_lines - 1.0]))
    a, b = crs.m_to_crs(X0)[:, :2]
    u = (b - a) / np.linalg.norm(b - a)              # columns along the flight
    v = np.array([u[1], -u[0]])                      # rows to the right of it
    rows, cols = 400, 1200
    origin = a - v * rows * gsd / 2
    gt = (origin[0], u[0] * gsd, v[0] * gsd, origin[1], u[1] * gsd, v[1] * gsd)
    r, c = np.mgrid[0:rows, 0:cols] + 0.5
    x = gt[0] + c * gt[1] + r * gt[2]
    y = gt[3] + c * gt[4] + r * gt[5]
    X = crs.crs_to_m(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, plane_h)]))
    l, s, f = ground_to_image(model, channel, X)
    img = np.nan_to_num(bicubic(session.image("strip01", channel).astype(float), l, s)).reshape(rows, cols)
    ds = gdal.GetDriverByName("GTiff").Create(str(path), cols, rows, 1, gdal.GDT_Byte)
    ds.SetGeoTransform(gt)
    srs = osr.SpatialReference()
    srs.SetFromUserInput(session.mission.crs)
    ds.SetProjection(srs.ExportToWkt())
    ds.GetRasterBand(1).WriteArray(np.clip(img, 0, 255).astype(np.uint8))
    ds.SetMetadata({"THREELINE_PRODUCT": "rectified", "THREELINE_STRIP": "strip01", "THREELINE_CHANNEL": channel,
                    "THREELINE_PLANE_H": repr(float(plane_h)), "THREELINE_CALIBRATION": "direct"})
    ds = None
    return path


def test_rectified_view_measures_in_the_original_strip(plugin, desk_mission, tmp_path):
    """L1: the plane point under the cursor is brought into the strip with
    ground_to_image; with the plane through the point's height a click on its plane
    position stores (after refinement) the original-strip measurement, and the plane
    point is kept for the rectified export."""
    folder, _ = desk_mission
    truth = truth_measurements(folder)
    d = plugin.desktop
    d.open_mission(str(folder / "mission.json"), str(tmp_path / "s.gpkg"), str(folder / "truth" / "calibration.json"))
    dock = d.dock
    session = dock.session
    pid = "P010"
    xyz = session.mission.ground_points.xyz[session.mission.ground_points.index(pid)]
    path = _rectified_image(session, "nadir", xyz[2], tmp_path / "nadir_rect.tif")
    dock.set_rectified({"nadir": str(path)})
    dock.set_view_mode("L1")
    QTest.qWait(700)
    dock.select_point(pid)
    view = dock.views["nadir"]
    assert view.rectified is not None and view.canvas.mapSettings().destinationCrs().authid() == "EPSG:32611"
    from qgis.core import QgsPointXY
    sp = view.canvas.getCoordinateTransform().transform(QgsPointXY(xyz[0] + 2.0, xyz[1] - 1.5))
    QTest.mouseClick(view.canvas.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                     QPoint(int(round(sp.x())), int(round(sp.y()))))
    QTest.keyClick(view.canvas, Qt.Key.Key_R)
    QTest.keyClick(view.canvas, Qt.Key.Key_Return)
    m = session.store.get("strip01", pid, "nadir")
    tl, ts = truth[("strip01", pid, "nadir")]
    assert np.hypot(m.line - tl, m.sample - ts) < 0.3
    assert m.plane is not None and m.plane[2] == pytest.approx(xyz[2])
    out = tmp_path / "rect.csv"
    assert session.store.export_rectified_csv(out) == 1
    # the marker shows the strip measurement at its plane point
    mx = view.markers["measured"].center()
    assert np.hypot(mx.x() - xyz[0], mx.y() - xyz[1]) < 0.3 * 3.0 + 0.1
