"""Helpers of the desktop GUI tests."""
import os


def flush():
    from qgis.PyQt.QtCore import QCoreApplication, QEvent
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    QCoreApplication.processEvents()


def wait_for(predicate, timeout_s=120.0):
    import time
    from qgis.PyQt.QtCore import QCoreApplication
    t0 = time.time()
    while not predicate():
        if time.time() - t0 > timeout_s:
            return False
        QCoreApplication.processEvents()
        time.sleep(0.02)
    return True


def truth_measurements(folder):
    from threeline.core.io.measurements_io import read_measurements
    t = read_measurements(os.path.join(folder, "truth", "measurements.csv"))
    return {(t.strip[i], t.ids[i], t.channel[i]): (float(t.line[i]), float(t.sample[i])) for i in range(len(t))}
