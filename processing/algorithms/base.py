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

from qgis.core import (QgsProcessingAlgorithm, QgsProcessingException, QgsProcessingParameterEnum,
                       QgsProcessingParameterFile, QgsProcessingParameterString)
from qgis.PyQt.QtCore import QCoreApplication, QUrl
from qgis.PyQt.QtGui import QIcon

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
SCHEDULER_HELP = ("\nDask scheduler (SCHEDULER, advanced): the address of a Dask scheduler (tcp://host:8786) "
                  "whose workers run the independent per-strip or per-tile tasks (they must see the same "
                  "files and have ThreeLine and dask[distributed] installed); empty: the THREELINE_SCHEDULER "
                  "environment variable, else this machine.")


def scheduler_parameter(label):
    """The optional, advanced SCHEDULER string (core/executor.py)."""
    from ..compat import advanced
    return advanced(QgsProcessingParameterString(SCHEDULER, label, defaultValue="", optional=True))


def scheduler_value(alg, parameters, context):
    """The SCHEDULER string ('' when the algorithm has none or it is empty)."""
    if alg.parameterDefinition(SCHEDULER) is None:
        return ""
    return alg.parameterAsString(parameters, SCHEDULER, context)


PLUGIN_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HELP_DIR = os.path.join(PLUGIN_DIR, "docs", "help")
ICON_DIR = os.path.join(PLUGIN_DIR, "icons")
# the filters of the file widgets (the command line also takes the folder holding the file)
MISSION_FILTER = "Mission (mission.json);;JSON files (*.json);;All files (*)"
CALIBRATION_FILTER = "Calibration (calibration.json);;JSON files (*.json);;All files (*)"
CSV_FILTER = "CSV files (*.csv);;All files (*)"


def _tr(text):
    """Messages of the base class (lupdate context ThreeLineAlgorithm)."""
    return QCoreApplication.translate("ThreeLineAlgorithm", text)


class ThreeLineAlgorithm(QgsProcessingAlgorithm):
    """Subclasses set NAME, DISPLAY_NAME, GROUP, GROUP_ID and HELP (plain text written with
    the dialog's labels, shown through :func:`help_html`; the same text is the page
    docs/help/<NAME>.html of :meth:`helpUrl`, written by scripts/help_pages.py). The icon
    is icons/alg_<NAME>.svg. GROUP is one of the workflow's groups (:data:`GROUPS`)."""

    NAME = ""
    DISPLAY_NAME = ""
    GROUP = ""
    GROUP_ID = ""
    HELP = ""
    # output name -> style of the plugin's styles/ applied when the output is loaded (layer_outputs.py)
    OUTPUT_STYLES = {}

    def tr(self, text):
        # the context is the class name, as lupdate (scripts/update_translations.py) extracts it
        return QCoreApplication.translate(type(self).__name__, text)

    def process(self, parameters, context, progress):
        """The algorithm's work (subclasses): ``progress`` is a
        :class:`..core.progress.Progress` around the feedback, to hand to the core
        functions. Returns the results dict."""
        raise NotImplementedError

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        progress = Progress.wrap(feedback)
        try:
            return self.layer_results(self.process(parameters, context, progress), context)
        except QgsProcessingException:
            raise
        except Canceled:
            raise QgsProcessingException(
                _tr("{}: canceled; no output was written").format(self.displayName())) from None
        except ThreeLineError as exc:
            raise QgsProcessingException(str(exc)) from None
        except Exception as exc:  # a bug: the message names it, the traceback goes to the debug log
            if feedback is not None:
                feedback.pushDebugInfo(traceback.format_exc())
            raise QgsProcessingException("{}: {}: {}".format(self.displayName(), type(exc).__name__, exc)) from None

    def layer_results(self, results, context):
        """``results`` with its layer outputs registered to load on completion, styled
        by ``OUTPUT_STYLES`` (:func:`..layer_outputs.register_layers`)."""
        from ..layer_outputs import register_layers
        return register_layers(self, results, context)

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
        """The installed help page (file:// URL inside the plugin folder)."""
        return QUrl.fromLocalFile(os.path.join(HELP_DIR, "{}.html".format(self.NAME))).toString()

    def icon(self):
        return QIcon(self.svgIconPath())

    def svgIconPath(self):  # noqa: N802
        return os.path.join(ICON_DIR, "alg_{}.svg".format(self.NAME))

    def checkParameterValues(self, parameters, context):  # noqa: N802
        """Quick checks before a run, so that the dialog shows the plugin's message instead
        of QGIS's generic "Wrong or missing parameter value": the mission (MISSION, a
        mission.json or, on the command line, the folder holding one; docs/formats.md,
        section 5) exists and its mission.json, camera and strip files read; STRIP and
        STRIPS name strips of it and CHANNEL a channel with an image; CALIBRATION (a
        calibration.json or an adjustment output folder, section 6) exists. A folder is
        checked as the file it must hold (the stock File parameter rejects folders)."""
        if self.parameterDefinition("MISSION") is not None:
            ok, message, parameters = self.check_mission(parameters)
            if not ok:
                return False, message
            ok, message = self.check_selection(parameters)
            if not ok:
                return False, message
        cal = parameters.get("CALIBRATION")
        if self.parameterDefinition("CALIBRATION") is not None and isinstance(cal, str) and cal:
            if not os.path.exists(cal):
                return False, _tr("{}: {} does not exist").format(self.label("CALIBRATION"), cal)
            if os.path.isdir(cal):
                if not os.path.isfile(os.path.join(cal, "calibration.json")):
                    return False, _tr("{}: folder {} holds no calibration.json").format(
                        self.label("CALIBRATION"), cal)
                parameters = dict(parameters, CALIBRATION=os.path.join(cal, "calibration.json"))
        return super().checkParameterValues(parameters, context)

    # -- parameters shared by the per-strip products (rectify, ortho, dtm); their labels are
    # translated in this class's context (_tr), where lupdate finds them
    def add_strip_parameters(self, channels=None):
        """MISSION, STRIP, CHANNEL (when ``channels`` lists the options) and CALIBRATION,
        with the same labels in every product algorithm."""
        from ..compat import FILE
        self.addParameter(QgsProcessingParameterFile(
            "MISSION", _tr("Mission (mission.json)"), behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterString(
            "STRIP", _tr("Strip (empty: the first)"), defaultValue="", optional=True))
        if channels:
            from ..compat import advanced
            self.addParameter(QgsProcessingParameterEnum(
                "CHANNEL", _tr("Channel"), options=list(channels), defaultValue="nadir",
                usesStaticStrings=True))
            # any channel of the camera by its name (cameras whose channels are not named
            # for their views, more than three lines): overrides CHANNEL
            self.addParameter(advanced(QgsProcessingParameterString(
                "CHANNEL_NAME", _tr("Channel by its camera.json name (overrides Channel)"),
                defaultValue="", optional=True)))
        self.addParameter(QgsProcessingParameterFile(
            "CALIBRATION", _tr("Calibration (calibration.json; empty: direct georeferencing)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True))

    def add_resampling_parameters(self, methods, resamplings):
        """The advanced METHOD (default indirect) and RESAMPLING (default bilinear) enums."""
        from ..compat import advanced
        self.addParameter(advanced(QgsProcessingParameterEnum(
            "METHOD", _tr("Method"), options=list(methods), defaultValue="indirect", usesStaticStrings=True)))
        self.addParameter(advanced(QgsProcessingParameterEnum(
            "RESAMPLING", _tr("Resampling (indirect)"), options=list(resamplings), defaultValue="bilinear",
            usesStaticStrings=True)))

    def add_orientation_source_parameters(self, scheduler=True):
        """TRAJECTORIES and the advanced IMU_GRADE for strips given as raw IMU/GPS, and the
        advanced SCHEDULER of the per-tile work."""
        from ..compat import advanced, FOLDER
        self.addParameter(QgsProcessingParameterFile(
            "TRAJECTORIES", _tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        self.addParameter(advanced(imu_grade_parameter(
            "IMU_GRADE", _tr("IMU grade for strips mechanized here (stochastic model)"))))
        if scheduler:
            self.addParameter(scheduler_parameter(_tr("Dask scheduler (tcp://host:8786; empty: this machine)")))

    def strip_product_arguments(self, parameters, context):
        """The keyword arguments of the per-strip product workflows common to all of them:
        mission (resolved to its mission.json), strip, channel (when declared),
        calibration, trajectories, ins_grade and scheduler (when declared)."""
        args = {
            "strip": self.parameterAsString(parameters, "STRIP", context) or None,
            "calibration": self.calibration_value(parameters, context),
            "trajectories": self.parameterAsFile(parameters, "TRAJECTORIES", context) or None,
            "ins_grade": self.enum_value(parameters, "IMU_GRADE", IMU_GRADES, context),
        }
        channel = self.parameterDefinition("CHANNEL")
        if channel is not None:
            args["channel"] = self.enum_value(parameters, "CHANNEL", list(channel.options()), context)
            named = self.parameterAsString(parameters, "CHANNEL_NAME", context).strip() \
                if self.parameterDefinition("CHANNEL_NAME") is not None else ""
            if named:
                args["channel"] = named
        if self.parameterDefinition(SCHEDULER) is not None:
            args["scheduler"] = scheduler_value(self, parameters, context)
        return resolve_mission_path(self.parameterAsFile(parameters, "MISSION", context)), args

    def optional_double(self, parameters, name, context):
        """A number parameter left empty is None (the core default), else its value."""
        value = parameters.get(name)
        return None if value in (None, "") else self.parameterAsDouble(parameters, name, context)

    def label(self, name):
        """The dialog's label of parameter ``name`` without its parenthesis, with the
        command-line name: "Mission (MISSION)"."""
        definition = self.parameterDefinition(name)
        text = definition.description().split(" (")[0] if definition is not None else name
        return "{} ({})".format(text, name)

    def check_selection(self, parameters):
        """(ok, message): the mission of MISSION (already resolved to its mission.json)
        loads (camera, strips, ground points, measurements; no image, IMU or GPS file is
        read) and STRIP / STRIPS / CHANNEL name what it holds."""
        from ...core.errors import ThreeLineError
        from ...core.io.errors import MissionFileError
        from ...core.io.mission_io import load_mission, select_strip

        mission = parameters.get("MISSION")
        if not isinstance(mission, str) or not mission:
            return True, ""
        try:
            m = load_mission(mission, open_images=False)
        except MissionFileError as exc:     # the file with its full path, as a run names it
            full = MissionFileError(exc.file, exc.message, exc.line, exc.column, display=exc.file)
            return False, "{}: {}".format(self.label("MISSION"), full if exc.file else exc)
        except ThreeLineError as exc:
            return False, "{}: {}".format(self.label("MISSION"), exc)
        channel = self._static_enum(parameters, "CHANNEL")
        if self.parameterDefinition("CHANNEL_NAME") is not None and str(parameters.get("CHANNEL_NAME") or "").strip():
            channel = str(parameters["CHANNEL_NAME"]).strip()
        selections = [(parameters.get("STRIP") or None, channel)] \
            if self.parameterDefinition("STRIP") is not None or channel is not None else []
        selections += [(s.strip(), None) for s in str(parameters.get("STRIPS") or "").split(",") if s.strip()]
        for strip, chan in selections:
            try:
                select_strip(m, strip, chan)
            except ThreeLineError as exc:   # "STRIP: ..." -> "Strip (STRIP): ..." (the dialog's label)
                text = str(exc)
                by_name = channel != self._static_enum(parameters, "CHANNEL")
                for name in ("STRIP", "CHANNEL"):
                    if text.startswith(name + ":") and self.parameterDefinition(name) is not None:
                        shown = "CHANNEL_NAME" if name == "CHANNEL" and by_name else name
                        text = self.label(shown) + text[len(name):]
                if self.parameterDefinition("STRIPS") is not None and text.startswith("STRIP:"):
                    text = self.label("STRIPS") + text[len("STRIP"):]
                return False, text
        return True, ""

    def _static_enum(self, parameters, name):
        """The string of a static-string enum parameter as given (an index mapped to its
        option), the default when not given, None without such a parameter."""
        definition = self.parameterDefinition(name)
        if definition is None or not hasattr(definition, "options"):
            return None
        value = parameters.get(name)
        if value is None or value == "":
            return definition.defaultValue()
        options = definition.options()
        if isinstance(value, int) or (isinstance(value, str) and value.isdigit() and value not in options):
            index = int(value)
            return options[index] if 0 <= index < len(options) else str(value)
        return str(value)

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
            return False, _tr("{}: {} does not exist").format(self.label(name), mission), parameters
        if isinstance(mission, str) and os.path.isdir(mission):
            resolved = resolve_mission_path(mission)
            if resolved == mission:
                return False, _tr("{}: folder {} holds no mission.json").format(self.label(name), mission), parameters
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
