"""Subprocess of test_killed_qgis_process: a QGIS application (offscreen) with the
measurement dock on a mission measures one point by synthetic click, R and Return,
prints the stored measurement, then waits to be killed.
Usage: measure_and_wait.py MISSION STORE POINT CHANNEL LINE SAMPLE"""
import sys
import time

from qgis.core import QgsApplication
from qgis.PyQt.QtCore import QPoint, Qt
from qgis.PyQt.QtTest import QTest


def main():
    mission, store, pid, channel, line, sample = sys.argv[1:7]
    app = QgsApplication([], True)
    app.initQgis()
    from threeline.ui.measurement_dock import MeasurementDock
    from threeline.ui.session import MissionSession
    dock = MeasurementDock()
    dock.resize(1200, 700)
    dock.show()
    dock.set_session(MissionSession(mission, store))
    QTest.qWait(700)
    dock.select_point(pid)
    view = dock.views[channel]
    p = view.screen_point(float(line), float(sample))
    QTest.mouseClick(view.canvas.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                     QPoint(int(round(p.x())), int(round(p.y()))))
    QTest.keyClick(view.canvas, Qt.Key.Key_R)
    QTest.keyClick(view.canvas, Qt.Key.Key_Return)
    m = dock.session.store.get(dock.strip, pid, channel)
    print("ACCEPTED {!r} {!r}".format(m.line, m.sample), flush=True)
    while True:
        app.processEvents()
        time.sleep(0.05)


if __name__ == "__main__":
    main()
