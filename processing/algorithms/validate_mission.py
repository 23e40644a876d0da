"""threeline:validatemission -- check a mission's files and cross-references."""

import os

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputBoolean,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from ..compat import FILE
from .base import MISSION_FILTER, resolve_mission_path, ThreeLineAlgorithm


def _format_problem(problem):
    where = str(problem.get("file") or "")
    if where and problem.get("line") not in (None, ""):
        where += ":{}".format(problem["line"])
    text = str(problem.get("message", ""))
    return "{}: {}".format(where, text) if where else text


class ValidateMissionAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    OUTPUT = "OUTPUT"
    OK = "OK"
    N_PROBLEMS = "N_PROBLEMS"

    NAME = "validatemission"
    DISPLAY_NAME = "Validate mission"
    GROUP = "Mission"
    GROUP_ID = "mission"
    HELP = (
        "Checks every file of a ThreeLine mission (mission.json, camera, strips, "
        "IMU/GPS/trajectory tables, ground points, measurements) and their cross-references.\n\n"
        "Mission (MISSION): the mission.json; on the command line the folder holding it works"
        " too (MISSION=/path/to/folder).\n"
        "Validation report (OUTPUT): a JSON file {\"ok\": bool, \"problems\": [{\"severity\", "
        "\"file\", \"line\", \"message\"}]}.\n\n"
        "The report is always written, a missing mission.json included; the algorithm fails "
        "when any problem is an error, and the log lists errors and warnings with their file "
        "and line."
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(
            QgsProcessingParameterFile(
                self.MISSION,
                self.tr("Mission (mission.json)"),
                behavior=FILE, fileFilter=MISSION_FILTER,
            )
        )
        self.addParameter(
            QgsProcessingParameterFileDestination(
                self.OUTPUT,
                self.tr("Validation report"),
                fileFilter=self.tr("JSON files (*.json)"),
            )
        )
        self.addOutput(QgsProcessingOutputBoolean(self.OK, self.tr("Mission is valid")))
        self.addOutput(QgsProcessingOutputNumber(self.N_PROBLEMS, self.tr("Number of problems")))

    def checkParameterValues(self, parameters, context):  # noqa: N802
        """A missing mission (or a folder without mission.json) is reported in OUTPUT
        like any other problem, so the MISSION check of the base class is skipped (a
        folder is checked as the mission.json it should hold)."""
        mission = parameters.get(self.MISSION)
        if isinstance(mission, str) and os.path.isdir(mission):
            parameters = dict(parameters)
            parameters[self.MISSION] = os.path.join(mission, "mission.json")
        return super(ThreeLineAlgorithm, self).checkParameterValues(parameters, context)

    def process(self, parameters, context, progress):
        from ...core.workflows.validate import validate

        mission = parameters.get(self.MISSION) or self.parameterAsFile(parameters, self.MISSION, context)
        output = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if not mission:
            raise QgsProcessingException(self.tr("No mission given"))
        mission = resolve_mission_path(str(mission))
        progress.pushInfo(self.tr("Validating {}").format(mission))
        result = validate(mission, output, progress=progress)

        problems = list(result.get("problems", []))
        n_errors = 0
        for problem in problems:
            severity = str(problem.get("severity", "error")).lower()
            text = _format_problem(problem)
            if severity == "error":
                n_errors += 1
                progress.reportError(text, False)
            elif severity == "warning":
                progress.pushWarning(text)
            else:
                progress.pushInfo("{}: {}".format(severity, text))

        ok = bool(result.get("ok", n_errors == 0)) and n_errors == 0
        progress.pushInfo(
            self.tr("{} problem(s), {} error(s); report written to {}").format(len(problems), n_errors, output)
        )
        if n_errors:
            raise QgsProcessingException(
                self.tr("Mission {} has {} error(s); see {}").format(mission, n_errors, output)
            )
        return {self.OUTPUT: output, self.OK: ok, self.N_PROBLEMS: len(problems)}
