"""Common base of the ThreeLine Processing algorithms.

:meth:`ThreeLineAlgorithm.processAlgorithm` is implemented once, here: it wraps the
feedback in the one progress protocol (:class:`..core.progress.Progress`) and calls
the subclass's :meth:`ThreeLineAlgorithm.process`; every
:class:`..core.errors.ThreeLineError` (bad input, output, adjustment errors, and
:class:`..core.errors.Canceled`) becomes a ``QgsProcessingException`` carrying its
message, and any other exception one naming its type (the traceback goes to the debug
log only), so no user error reaches QGIS as a traceback.
"""

import html
import os
import traceback

from qgis.core import (Qgis, QgsProcessingAlgorithm, QgsProcessingException, QgsProcessingParameterDefinition,
                       QgsProcessingParameterEnum, QgsProcessingParameterString)
from qgis.PyQt.QtCore import QCoreApplication

from ...core.errors import Canceled, ThreeLineError
from ...core.ins.imu_models import GRADE_OPTIONS
from ...core.progress import Progress

# the IMU stochastic models of the simulator and the mechanization: core owns the list
IMU_GRADES = list(GRADE_OPTIONS)


def imu_grade_parameter(name, label):
    """The static-string IMU_GRADE enum (default navigation) of the algorithms."""
    return QgsProcessingParameterEnum(name, label, options=IMU_GRADES, defaultValue="navigation",
                                      usesStaticStrings=True)

SCHEDULER = "SCHEDULER"
SCHEDULER_HELP = ("\nSCHEDULER (advanced): the address of a Dask scheduler (tcp://host:8786) whose workers run "
                  "the independent per-strip or per-tile tasks (they must see the same files and have "
                  "ThreeLine and dask[distributed] installed); empty: the THREELINE_SCHEDULER environment "
                  "variable, else this machine.")


def scheduler_parameter(label):
    """The optional, advanced SCHEDULER string (core/executor.py)."""
    param = QgsProcessingParameterString(SCHEDULER, label, defaultValue="", optional=True)
    try:
        advanced = Qgis.ProcessingParameterFlag.Advanced       # QGIS >= 3.36
    except AttributeError:
        advanced = QgsProcessingParameterDefinition.FlagAdvanced
    param.setFlags(param.flags() | advanced)
    return param


HELP_URL = "https://github.com/threeline-plugin/threeline#readme"


class ThreeLineAlgorithm(QgsProcessingAlgorithm):
    """Subclasses set NAME, DISPLAY_NAME, GROUP, GROUP_ID and HELP (plain text, shown
    through :func:`help_html`)."""

    NAME = ""
    DISPLAY_NAME = ""
    GROUP = ""
    GROUP_ID = ""
    HELP = ""

    def tr(self, text):
        return QCoreApplication.translate("ThreeLine", text)

    def process(self, parameters, context, progress):
        """The algorithm's work (subclasses): ``progress`` is a
        :class:`..core.progress.Progress` around the feedback, to hand to the core
        functions. Returns the results dict."""
        raise NotImplementedError

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        progress = Progress.wrap(feedback)
        try:
            return self.process(parameters, context, progress)
        except QgsProcessingException:
            raise
        except Canceled:
            raise QgsProcessingException(
                self.tr("{}: canceled; no output was written").format(self.displayName())) from None
        except ThreeLineError as exc:
            raise QgsProcessingException(str(exc)) from None
        except Exception as exc:  # a bug: the message names it, the traceback goes to the debug log
            if feedback is not None:
                feedback.pushDebugInfo(traceback.format_exc())
            raise QgsProcessingException("{}: {}: {}".format(self.displayName(), type(exc).__name__, exc)) from None

    def createInstance(self):  # noqa: N802
        return type(self)()

    def name(self):
        return self.NAME

    def displayName(self):  # noqa: N802
        return self.tr(self.DISPLAY_NAME)

    def group(self):
        return self.tr(self.GROUP)

    def groupId(self):  # noqa: N802
        return self.GROUP_ID

    def shortHelpString(self):  # noqa: N802
        return help_html(self.tr(self.HELP))

    def helpUrl(self):  # noqa: N802
        return HELP_URL

    def checkParameterValues(self, parameters, context):  # noqa: N802
        """Every algorithm with a MISSION parameter accepts a mission folder too, and one
        with a CALIBRATION parameter an adjustment output folder (docs/formats.md,
        section 6): the stock File parameter rejects folders, so a folder is checked as
        the file it must hold."""
        if self.parameterDefinition("MISSION") is not None:
            ok, message, parameters = self.check_mission(parameters)
            if not ok:
                return False, message
        cal = parameters.get("CALIBRATION")
        if self.parameterDefinition("CALIBRATION") is not None and isinstance(cal, str) and cal:
            if not os.path.exists(cal):
                return False, self.tr("CALIBRATION: {} does not exist").format(cal)
            if os.path.isdir(cal):
                if not os.path.isfile(os.path.join(cal, "calibration.json")):
                    return False, self.tr("CALIBRATION: folder {} holds no calibration.json").format(cal)
                parameters = dict(parameters, CALIBRATION=os.path.join(cal, "calibration.json"))
        return super().checkParameterValues(parameters, context)

    def calibration_value(self, parameters, context, name="CALIBRATION"):
        """The CALIBRATION value for core (``ins.orientation.strip_models``): an adjustment
        output folder as it is (its corrected trajectories are used), a file's path, or
        None (direct georeferencing)."""
        cal = parameters.get(name)
        if isinstance(cal, str) and os.path.isdir(cal):
            return cal
        return self.parameterAsFile(parameters, name, context) or None

    def check_mission(self, parameters, name="MISSION"):
        """(ok, message, parameters) for a MISSION value: a mission.json, or a folder
        holding one (docs/formats.md, section 5; the stock File parameter rejects folders, e.g. in
        qgis_process). The folder is replaced by its mission.json in the copy returned."""
        mission = parameters.get(name)
        if isinstance(mission, str) and mission and not os.path.exists(mission):
            return False, self.tr("{}: {} does not exist").format(name, mission), parameters
        if isinstance(mission, str) and os.path.isdir(mission):
            resolved = resolve_mission_path(mission)
            if resolved == mission:
                return False, self.tr("{}: folder {} holds no mission.json").format(name, mission), parameters
            parameters = dict(parameters)
            parameters[name] = resolved
        return True, "", parameters

    def enum_value(self, parameters, name, options, context):
        """The string of a static-string enum (docs/formats.md, section 6: METHOD=ekf on the command
        line); an index, as older callers pass it, is accepted too; a parameter not
        given takes its definition's default string (parameterAsEnum would give index 0
        for a string default)."""
        value = parameters.get(name)
        if value is None or value == "":
            definition = self.parameterDefinition(name)
            default = None if definition is None else definition.defaultValue()
            if isinstance(default, str) and default in options:
                return default
        if isinstance(value, str) and value in options:
            return value
        return options[self.parameterAsEnum(parameters, name, context)]


def help_html(text):
    """The HTML the Processing dialog shows for a plain-text help: special characters
    escaped (``OUTPUT_FOLDER/<strip>/trajectory.csv`` stays visible), blank lines
    separate paragraphs, single newlines break lines."""
    paragraphs = [p.strip("\n") for p in text.split("\n\n") if p.strip()]
    return "".join("<p>{}</p>".format(html.escape(p).replace("\n", "<br>")) for p in paragraphs)


def resolve_mission_path(path):
    """A folder holding a mission.json stands for that file (docs/formats.md, section 5)."""
    path = os.fspath(path)
    if os.path.isdir(path) and os.path.isfile(os.path.join(path, "mission.json")):
        return os.path.join(path, "mission.json")
    return path
