#!/usr/bin/env python3
"""The operator's desktop (issue 13) against its speed targets, in QGIS (offscreen,
the plugin's real dock on the fake iface of tests/integration):

* linked cursor on a ``dpa`` strip (12 000 detectors, 40 000 lines, geometry only):
  one cursor move = the nadir pixel cast onto the surface and brought into forward
  and backward (`LinkedViews.transfer`, what `MeasurementDock.on_move` calls), random
  pixels over the strip and a mouse-like walk; target 50 ms;
* refine on the simulated plates of a ``mini`` mission: a click 1 px off the truth,
  `MeasurementDock.refine` (NCC + centroid + LSM of the rendered plate), time and
  error against the noise-free truth; target 100 ms and 0.1 px;
* "Adjust now" on the ``mini`` mission with ~100 measured points: from
  `MeasurementDock.run_adjustment` until the residual layers, the observation table,
  the attitude plot and the views' new orientation are in place; target 2 s.

Writes the section "## Desktop" of bench/RESULTS.md.
Usage: nice -n 10 .venv/bin/python bench/bench_desktop.py [--out build/bench_desktop]
(with QT_QPA_PLATFORM=offscreen and the plugin on PYTHONPATH, as the Makefile's QGIS_ENV;
the missions are simulated into --out once: mini ~1 min, dpa ~2 min).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SECTION = "## Desktop (issue 13)"


def _mission(out, name, preset, seed, **options):
    from threeline.core.simulation.simulate import simulate_mission
    folder = os.path.join(out, name)
    if not os.path.isfile(os.path.join(folder, "mission.json")):
        t = time.perf_counter()
        simulate_mission(preset, seed, folder, **options)
        print(f"simulated {name} in {time.perf_counter() - t:.0f} s", flush=True)
    return folder


def _stats(ms):
    ms = np.asarray(ms, float)
    return float(np.median(ms)), float(np.percentile(ms, 95)), float(ms.max())


def _wait(predicate, timeout_s=600.0):
    from qgis.PyQt.QtCore import QCoreApplication
    t0 = time.perf_counter()
    while not predicate():
        if time.perf_counter() - t0 > timeout_s:
            raise RuntimeError("timed out")
        QCoreApplication.processEvents()
        time.sleep(0.002)


def bench_link(dpa_folder, out, moves):
    """Cursor moves on the dpa strip (core calls of the dock's on_move)."""
    from threeline.ui.session import MissionSession
    store = os.path.join(out, "dpa.threeline.gpkg")
    for f in (store, store + "-wal", store + "-shm"):
        if os.path.exists(f):
            os.remove(f)
    t = time.perf_counter()
    s = MissionSession(os.path.join(dpa_folder, "mission.json"), store)
    strip = s.strip_names[0]
    link = s.link(strip)
    open_s = time.perf_counter() - t
    cam = s.model(strip).camera
    n_lines, n_det = s.model(strip).n_lines, cam.channel("nadir").detectors
    rng = np.random.default_rng(3)
    lines = rng.uniform(0.1 * n_lines, 0.9 * n_lines, moves)
    samples = rng.uniform(0.05 * n_det, 0.95 * n_det, moves)
    walk_l = 0.5 * n_lines + np.cumsum(rng.normal(0, 3, moves))
    walk_s = 0.5 * n_det + np.cumsum(rng.normal(0, 3, moves))
    link.transfer("nadir", lines[0], samples[0], ["forward", "backward"])      # warm
    res = {}
    for name, ll, ss in (("random", lines, samples), ("walk", walk_l, walk_s)):
        ms, ok = [], 0
        for l, smp in zip(ll, ss):
            t = time.perf_counter()
            X, o = link.transfer("nadir", float(l), float(smp), ["forward", "backward"])
            ms.append(1000 * (time.perf_counter() - t))
            ok += X is not None and all(v[2] == 0 for v in o.values())
        res[name] = (*_stats(ms), ok, len(ms))
    s.close()
    return {"open_s": open_s, "n_lines": n_lines, "detectors": n_det, **res}


class _Iface:
    """The parts of QgisInterface the plugin's desktop uses (a real main window)."""

    def __init__(self, window, bar):
        from qgis.PyQt.QtWidgets import QMenu
        self._window, self._bar = window, bar
        self._menus = {}
        self._raster = QMenu("&Raster", window)

    def mainWindow(self):  # noqa: N802
        return self._window

    def messageBar(self):  # noqa: N802
        return self._bar

    def addDockWidget(self, area, dock):  # noqa: N802
        self._window.addDockWidget(area, dock)

    def removeDockWidget(self, dock):  # noqa: N802
        self._window.removeDockWidget(dock)

    def addToolBar(self, name):  # noqa: N802
        return self._window.addToolBar(name)

    def addPluginToRasterMenu(self, name, action):  # noqa: N802
        self._menus.setdefault(name, self._raster.addMenu(name)).addAction(action)

    def removePluginRasterMenu(self, name, action):  # noqa: N802
        if name in self._menus:
            self._menus[name].removeAction(action)

    def registerCustomDropHandler(self, handler):  # noqa: N802
        pass

    def unregisterCustomDropHandler(self, handler):  # noqa: N802
        pass


def _plugin():
    from qgis.gui import QgsMessageBar
    from qgis.PyQt.QtWidgets import QMainWindow
    from threeline.plugin.threeline_plugin import ThreeLinePlugin
    win = QMainWindow()
    win.resize(1400, 900)
    p = ThreeLinePlugin(_Iface(win, QgsMessageBar(win)))
    p.initGui()
    win.show()
    return p, win


def bench_dock(mini_folder, out, runs, n_refine):
    """Refine and Adjust now through the real dock on the mini mission."""
    from threeline.core.io.measurements_io import read_measurements
    plugin, win = _plugin()
    d = plugin.desktop
    store = os.path.join(out, "mini.threeline.gpkg")
    for f in (store, store + "-wal", store + "-shm"):
        if os.path.exists(f):
            os.remove(f)
    import shutil
    shutil.rmtree(os.path.join(out, "mini.threeline.adjustments"), ignore_errors=True)
    t = time.perf_counter()
    session = d.open_mission(os.path.join(mini_folder, "mission.json"), store)
    open_s = time.perf_counter() - t
    dock = d.dock
    n_meas = len(session.store)
    n_pts = len({m.point_id for m in session.store.all()})
    # refine: the noise-free truth + (0.8, -0.6) px, in every channel of the first points
    tr_ = read_measurements(os.path.join(mini_folder, "truth", "measurements.csv"))
    truth = {(tr_.ids[i], tr_.channel[i]): (tr_.line[i], tr_.sample[i]) for i in range(len(tr_))}
    ms, err, first_ms = [], [], None
    for pid in [p for p in session.point_ids() if p in session.ground_m][:n_refine]:
        dock.select_point(pid)
        for c in ("forward", "nadir", "backward"):
            if (pid, c) not in truth:
                continue
            tl, ts = truth[(pid, c)]
            dock.measure(c, tl + 0.8, ts - 0.6)
            r = dock.refine(c)
            if first_ms is None:
                first_ms = dock.last_refine_ms           # includes the plate-size estimate
                continue
            ms.append(dock.last_refine_ms)
            if r is not None and r.ok:
                err.append(float(np.hypot(r.position[0] - tl, r.position[1] - ts)))
            dock.reject(c)
    refine = {"first_ms": first_ms, "ms": _stats(ms), "n": len(ms), "ok": len(err),
              "err_median": float(np.median(err)), "err_max": float(np.max(err))}
    # Adjust now, end to end
    adj = []
    for _ in range(runs):
        before = dock.adjustment_folder
        t = time.perf_counter()
        task = dock.run_adjustment()
        _wait(lambda: not task.active and dock.adjustment_folder != before)
        total = time.perf_counter() - t
        res = [lay for lay in d.layers.layers() if lay.name().startswith("Residuals")]
        assert res and res[0].featureCount() == n_meas, "the residual layer did not update"
        adj.append((total, task.elapsed_s))
    d.close_mission()
    plugin.unload()
    win.close()
    return {"open_s": open_s, "n_meas": n_meas, "n_points": n_pts, "refine": refine, "adjust": adj,
            "summary": dock.summary_text()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "bench_desktop"))
    ap.add_argument("--moves", type=int, default=300)
    ap.add_argument("--refine-points", type=int, default=12)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--no-write", action="store_true", help="print, do not write bench/RESULTS.md")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    from qgis.core import QgsApplication
    app = QgsApplication([], True)
    app.initQgis()
    load0 = os.getloadavg()[0]
    mini = _mission(a.out, "mini95", "mini", 7, n_points=95)
    dpa = _mission(a.out, "dpa", "dpa", 1, render_images=False)
    link = bench_link(dpa, a.out, a.moves)
    dock = bench_dock(mini, a.out, a.runs, a.refine_points)
    r, adj = dock["refine"], np.array(dock["adjust"])
    lines = [SECTION, "",
             f"`bench/bench_desktop.py` ({time.strftime('%Y-%m-%d')}, 2 shared cores, nice 10, load average "
             f"{load0:.0f} at the start, {os.getloadavg()[0]:.0f} at the end; QGIS offscreen, the plugin's dock in "
             "a main window).", "",
             "| what | median | p95 | max | target |", "|---|---|---|---|---|"]
    for name in ("random", "walk"):
        med, p95, mx, ok, n = link[name]
        lines.append(f"| cursor move on the dpa strip ({name} pixels, {ok}/{n} linked) | {med:.1f} ms | "
                     f"{p95:.1f} ms | {mx:.1f} ms | 50 ms |")
    med, p95, mx = r["ms"]
    lines.append(f"| refine a plate click (mini, {r['n']} clicks) | {med:.0f} ms | {p95:.0f} ms | {mx:.0f} ms | "
                 "100 ms |")
    lines.append(f"| Adjust now, end to end ({dock['n_points']} points, {dock['n_meas']} observations, "
                 f"{len(adj)} runs) | {np.median(adj[:, 0]):.2f} s | | {adj[:, 0].max():.2f} s | 2 s |")
    lines += ["",
              f"* dpa strip: {link['detectors']} detectors x {link['n_lines']} lines; opening it (pose table, "
              f"line offsets) {link['open_s']:.1f} s, once per strip and orientation.",
              f"* refine: error against the noise-free truth median {r['err_median']:.3f} px, max "
              f"{r['err_max']:.3f} px ({r['ok']}/{r['n']} refined); the first refine of a mission "
              f"{r['first_ms']:.0f} ms (it estimates the plate size once).",
              f"* Adjust now: the task's thread {np.median(adj[:, 1]):.2f} s of it (adjustment + results "
              "folder); the rest is the main thread (layers, table, plot, the views' new orientation). "
              "Before (mission re-read, whole 200 Hz trajectory written and read back three times): 9.4 s.",
              f"* {dock['summary']}", ""]
    text = "\n".join(lines)
    print(text)
    if not a.no_write:
        sys.path.insert(0, HERE)
        from results_md import write_section
        print("wrote", write_section(SECTION, text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
