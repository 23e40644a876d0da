""""Adjust now": the bundle adjustment of the store's measurements as a QgsTask.

The store is exported (main thread, a snapshot) as the only measurements.csv of a
temporary mission.json that names the mission's own camera, strips and ground points
(the mission folder is not touched); the core workflow
(`core.adjustment.loop.aerotriangulate_mission`, the back-end of
threeline:aerotriangulate) runs in the task's thread and writes into
``<folder>.partial``, renamed to ``folder`` on success (a cancel or failure leaves
nothing). The report (matplotlib figures, seconds) is written when the operator
opens it."""

import datetime as _dt
import os
import shutil
import tempfile

from qgis.core import QgsTask
from qgis.PyQt.QtCore import QCoreApplication, pyqtSignal

from ..core.errors import ThreeLineError
from ..core.io.mission_io import write_mission_json


def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


def adjustment_folder(store_path):
    """A new output folder beside the store: ``<store>.adjustments/<UTC time>``."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%f")
    return os.path.join(os.path.splitext(store_path)[0] + ".adjustments", stamp)


class AdjustTask(QgsTask):
    done = pyqtSignal(bool, str, str)      # ok, output folder, message

    def __init__(self, session, folder, settings=None):
        super().__init__(tr("ThreeLine: adjust {0}").format(session.name), QgsTask.Flag.CanCancel)
        self.folder = os.path.abspath(folder)
        self.settings = settings
        self.active = True
        self.message = ""
        self.result = None
        self.elapsed_s = float("nan")
        m = session.mission
        self.work = tempfile.mkdtemp(prefix="threeline-adjust-")
        meas = os.path.join(self.work, "measurements.csv")
        session.store.export_csv(meas)
        self.mission_path = write_mission_json(
            os.path.join(self.work, "mission.json"), m.crs, [s.path for s in m.strips], m.camera_path,
            m.ground_points_path, [meas], m.origin_given)

    def run(self):
        import time
        from ..core.adjustment.loop import aerotriangulate_mission
        t0 = time.perf_counter()
        partial = self.folder + ".partial"
        shutil.rmtree(partial, ignore_errors=True)
        try:
            self.result, _ = aerotriangulate_mission(self.mission_path, partial, self.settings,
                                                     progress=self, report=False)
            if self.isCanceled():
                raise ThreeLineError(tr("canceled"))
            os.makedirs(os.path.dirname(self.folder), exist_ok=True)
            os.replace(partial, self.folder)
            self.elapsed_s = time.perf_counter() - t0
            return True
        except Exception as exc:  # noqa: BLE001 -- reported to the dock
            self.message = str(exc) or type(exc).__name__
            shutil.rmtree(partial, ignore_errors=True)
            return False
        finally:
            shutil.rmtree(self.work, ignore_errors=True)

    def finished(self, ok):
        self.active = False
        if not ok and not self.message:
            self.message = tr("canceled") if self.isCanceled() else tr("failed")
        self.done.emit(bool(ok), self.folder, self.message)
