#!/usr/bin/env python3
"""Screenshots of the operator's desktop in the real QGIS desktop (under Xvfb).

Launcher (e.g. ``.venv/bin/python scripts/desktop_screenshots.py``): simulates a
``mini`` mission (or takes ``--mission``), then runs ``qgis.bin --code <this file>``
through `check_desktop_load.launch` with a throwaway profile holding the plugin.
Inside QGIS: the plugin is loaded, the simulator's ortho image is the base layer, the
mission is opened (layer group, with the nadir channel rectified by
`core.products.rectify` beforehand into build/screenshots/results), a control point is measured by click + refine in
all three views, "Adjust now" runs, and three PNGs are written into ``--out``
(default docs/img): ``desktop_mission.png`` (the mission layer group over the base
layer), ``desktop_dock.png`` (the measurement dock, three views on a target),
``desktop_residuals.png`` (the residual map).
"""
import json
import os
import sys
import time
import traceback

OUT_ENV = "THREELINE_SCREENSHOTS_OUT"
WORK_ENV = "THREELINE_SCREENSHOTS_WORK"
MISSION_ENV = "THREELINE_SCREENSHOTS_MISSION"


# --------------------------------------------------------------- inside QGIS
def _wait(seconds, until=None):
    from qgis.PyQt.QtCore import QCoreApplication
    t0 = time.time()
    while time.time() - t0 < seconds:
        QCoreApplication.processEvents()
        if until is not None and until():
            return True
        time.sleep(0.02)
    return until is None


def _render(canvas):
    canvas.refresh()
    _wait(0.3)
    canvas.waitWhileRendering()
    _wait(0.3)


def _shoot(out):
    import qgis.utils
    from qgis.core import QgsProject, QgsRasterLayer, QgsRectangle
    from qgis.PyQt.QtCore import QPoint, Qt
    from qgis.PyQt.QtTest import QTest

    iface = qgis.utils.iface
    mission = os.environ[MISSION_ENV]
    folder = os.path.dirname(mission)
    shots = {}
    win = iface.mainWindow()
    win.resize(1600, 1000)
    assert qgis.utils.loadPlugin("threeline") and qgis.utils.startPlugin("threeline")
    desktop = qgis.utils.plugins["threeline"].desktop
    base = QgsRasterLayer(os.path.join(folder, "truth", "ortho.tif"), "ortho (base layer)")
    QgsProject.instance().addMapLayer(base)
    # the store and its adjustments are scratch: under build/, never beside the PNGs
    store = os.path.join(os.environ[WORK_ENV], "screenshots.threeline.gpkg")
    for f in (store, store + "-wal", store + "-shm"):
        if os.path.exists(f):
            os.remove(f)
    session = desktop.open_mission(mission, store)
    if session is None:
        raise RuntimeError("the mission did not open: " + str(iface.messageBar().currentItem().text()
                                                              if iface.messageBar().currentItem() else ""))
    dock = desktop.dock
    results = os.path.join(os.environ[WORK_ENV], "results")
    if os.path.isdir(results):          # the rectified nadir image in the group
        desktop.add_rasters(results)
    desktop.layers.group.setExpanded(True)
    iface.layerTreeView().expandAll()
    dock.hide()
    canvas = iface.mapCanvas()
    canvas.setDestinationCrs(desktop.layers.points.crs())
    ext = QgsRectangle(desktop.layers.footprints.extent())
    ext.grow(300)
    canvas.setExtent(ext)
    _wait(1.0)
    _render(canvas)
    p = os.path.join(out, "desktop_mission.png")
    win.grab().save(p)
    shots["mission"] = p

    # the dock floating and large, three views on a control point
    dock.setFloating(True)
    dock.resize(1500, 900)
    dock.move(40, 40)
    dock.show()
    _wait(1.0)
    def margin(p):       # distance of the point from the strip's side edges, worst channel
        pos = dock.point_positions(p)
        if any(pos[c]["predicted"] is None for c in ("forward", "nadir", "backward")):
            return -1.0
        return min(min(pos[c]["predicted"][1], 999 - pos[c]["predicted"][1]) for c in ("forward", "nadir", "backward"))
    ranked = sorted(session.point_ids(), key=lambda p: (session.role(p) != "control", -margin(p)))
    pid = next(p for p in ranked if margin(p) > 120) if any(margin(p) > 120 for p in ranked) else ranked[0]
    dock.zoom_spin.setValue(8.0)
    dock.select_point(pid)
    dock.stretch_to_view()
    from threeline.core.io.measurements_io import read_measurements
    truth = read_measurements(os.path.join(folder, "truth", "measurements.csv"))
    for c in ("forward", "nadir", "backward"):
        v = dock.views[c]
        k = next(i for i in range(len(truth)) if truth.ids[i] == pid and truth.channel[i] == c)
        # the operator clicks near the plate (the noise-free truth + 1 px), then refines
        sp = v.screen_point(truth.line[k] + 0.8, truth.sample[k] - 0.6)
        QTest.mouseClick(v.canvas.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                         QPoint(int(sp.x()), int(sp.y())))
        QTest.keyClick(v.canvas, Qt.Key.Key_R)
        QTest.keyClick(v.canvas, Qt.Key.Key_Return)
    _wait(1.0)
    dock.select_point(pid)
    nadir = dock.views["nadir"]
    QTest.mouseMove(nadir.canvas.viewport(), QPoint(nadir.canvas.width() // 2 + 6, nadir.canvas.height() // 2 + 4))
    for v in dock.views.values():
        _render(v.canvas)
    _render(dock.magnifier)
    p = os.path.join(out, "desktop_dock.png")
    dock.grab().save(p)
    shots["dock"] = p

    task = dock.run_adjustment()
    ok = _wait(600, lambda: not task.active)
    shots["adjusted"] = bool(ok and dock.adjustment_folder)
    dock.tabs.setCurrentIndex(1)
    _wait(0.5)
    p = os.path.join(out, "desktop_dock_adjusted.png")
    dock.grab().save(p)
    shots["dock_adjusted"] = p
    dock.setFloating(False)
    dock.hide()
    res = next(l for l in desktop.layers.layers() if l.name().startswith("Residuals"))
    ext = QgsRectangle(res.extent())
    ext.grow(400)
    canvas.setExtent(ext)
    _wait(1.0)
    _render(canvas)
    p = os.path.join(out, "desktop_residuals.png")
    win.grab().save(p)
    shots["residuals"] = p
    shots["summary"] = dock.summary_text()
    return shots


def _in_qgis_main():
    from qgis.PyQt.QtCore import QTimer

    def go():
        try:
            result = {"ok": True, "shots": _shoot(os.environ[OUT_ENV])}
        except Exception:  # noqa: BLE001
            result = {"ok": False, "exception": traceback.format_exc()}
        with open(os.environ["THREELINE_DESKTOP_RESULT"], "w", encoding="utf-8") as f:
            json.dump(result, f, indent=2)
        os._exit(0)

    QTimer.singleShot(3000, go)


# --------------------------------------------------------------- launcher
def main():
    import argparse
    import tempfile
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, here)
    from check_desktop_load import launch
    from threeline_path import import_threeline
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(os.path.dirname(here), "docs", "img"))
    ap.add_argument("--mission", help="mission.json (default: simulate a mini mission)")
    args = ap.parse_args()
    mission = args.mission
    if mission is None:
        import_threeline()
        from threeline.core.simulation.simulate import simulate_mission
        folder = os.path.join(tempfile.mkdtemp(prefix="threeline-shots-"), "mission")
        mission = simulate_mission("mini", 7, folder, n_lines=1100, n_points=60)["mission"]
    os.makedirs(args.out, exist_ok=True)
    work = os.path.join(os.path.dirname(here), "build", "screenshots")
    os.makedirs(os.path.join(work, "results"), exist_ok=True)
    import_threeline()
    from threeline.core.products.rectify import rectify
    rectify(mission, os.path.join(work, "results", "nadir_rectified.tif"), channel="nadir")
    # QGIS's Python must see this interpreter's packages (OpenCV from the venv): without
    # them the plugin fails to load and QGIS waits on its error dialog
    import site
    pythonpath = os.pathsep.join([*site.getsitepackages(), *filter(None, [os.environ.get("PYTHONPATH")])])
    result = launch(timeout=900, code=os.path.abspath(__file__), screen="1700x1100x24",
                    env_extra={OUT_ENV: os.path.abspath(args.out), WORK_ENV: work,
                               MISSION_ENV: os.path.abspath(mission), "PYTHONPATH": pythonpath})
    print(json.dumps(result, indent=2))
    return 0 if result.get("ok") else 1


if os.environ.get(OUT_ENV) and "qgis.utils" in sys.modules:
    _in_qgis_main()
elif __name__ == "__main__":
    sys.exit(main())
