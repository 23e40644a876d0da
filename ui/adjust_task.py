""""Adjust now": the bundle adjustment of the store's measurements as a QgsTask.

The store's measurements (a snapshot taken in the main thread) are the measurements
of a shallow copy of the session's loaded mission (camera, strips, ground points, and
the trajectories it has read already: nothing is loaded again; the mission folder is
not touched). The core back-end of threeline:aerotriangulate
(`core.adjustment.loop.adjust_mission` + `core.adjustment.outputs.write_results`)
runs in the task's thread on the stored trajectories cut to each strip's scan lines
and a margin (`MissionSession.adjustment_trajectories`; the interpolation at every
line is unchanged, so the adjustment is the same) and writes ``<folder>.partial``,
renamed to ``folder`` on success (a cancel or failure leaves nothing). The adjusted
sensor models and corrected trajectories are handed to the session in memory, so
the views switch orientation without reading the folder back. The report
(matplotlib figures, seconds) is written when the operator opens it."""

import copy
import datetime as _dt
import os
import shutil

from qgis.core import QgsTask
from qgis.PyQt.QtCore import QCoreApplication, pyqtSignal

from ..core.errors import ThreeLineError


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
        self.models = {}
        self.corrected = {}
        self.mission = copy.copy(session.mission)      # shares the trajectories read already
        self.mission.measurements = session.store.measurements()    # a snapshot
        self.mission.measurement_paths = [session.store.path]
        self.session = session

    def run(self):
        import time
        from ..core.adjustment.loop import adjust_mission
        from ..core.adjustment.outputs import adjusted_model, corrected_trajectory, write_results
        from ..core.progress import Progress
        t0 = time.perf_counter()
        partial = self.folder + ".partial"
        shutil.rmtree(partial, ignore_errors=True)
        try:
            progress = Progress.wrap(self)
            p_adjust, p_write = progress.split(85, 15)
            trajectories = self.session.adjustment_trajectories()
            self.result = adjust_mission(self.mission, self.settings, progress=p_adjust,
                                         trajectories=trajectories)
            write_results(partial, self.result, report=False, progress=p_write)
            if self.isCanceled():
                raise ThreeLineError(tr("canceled"))
            strips = self.result.problem.strips
            self.models = {n: adjusted_model(self.result, n) for n in strips}
            self.corrected = {n: corrected_trajectory(self.result, n) for n in strips}
            os.makedirs(os.path.dirname(self.folder), exist_ok=True)
            os.replace(partial, self.folder)
            self.elapsed_s = time.perf_counter() - t0
            return True
        except Exception as exc:  # noqa: BLE001 -- reported to the dock
            self.message = str(exc) or type(exc).__name__
            shutil.rmtree(partial, ignore_errors=True)
            return False

    def finished(self, ok):
        self.active = False
        if ok:
            self.session.use_adjustment(self.folder, self.models, self.corrected)
        if not ok and not self.message:
            self.message = tr("canceled") if self.isCanceled() else tr("failed")
        self.done.emit(bool(ok), self.folder, self.message)
