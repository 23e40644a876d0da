"""threeline:validatemission -- check a mission's files and cross-references."""

import traceback

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputBoolean,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from ...core.io.jsonfile import write_json
from .base import resolve_mission_path, ThreeLineAlgorithm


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
        "IMU/GPS/trajectory tables, ground points, measurements) and their "
        "cross-references.\n\n"
        "MISSION: the mission.json, or a folder holding a mission.json "
        "(on the command line: MISSION=/path/to/folder).\n"
        "OUTPUT: JSON report {\"ok\": bool, \"problems\": [{\"severity\", \"file\", "
        "\"line\", \"message\"}]}.\n\n"
        "The report is always written; the algorithm fails when any problem is an error."
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(
            QgsProcessingParameterFile(
                self.MISSION,
                self.tr("Mission (mission.json or its folder)"),
                behavior=QgsProcessingParameterFile.Behavior.File,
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

    def process(self, parameters, context, feedback):
        from ...core.io.validation import validate_mission

        mission = self.parameterAsFile(parameters, self.MISSION, context)
        output = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if not mission:
            raise QgsProcessingException(self.tr("No mission given"))
        mission = resolve_mission_path(mission)
        feedback.pushInfo(self.tr("Validating {}").format(mission))

        try:
            result = validate_mission(mission)
        except Exception as exc:  # a crash is reported like any other error
            feedback.pushDebugInfo(traceback.format_exc())
            result = {
                "ok": False,
                "problems": [
                    {
                        "severity": "error",
                        "file": mission,
                        "line": None,
                        "message": "validation failed: {}: {}".format(type(exc).__name__, exc),
                    }
                ],
            }

        problems = list(result.get("problems", []))
        n_errors = 0
        for problem in problems:
            severity = str(problem.get("severity", "error")).lower()
            text = _format_problem(problem)
            if severity == "error":
                n_errors += 1
                feedback.reportError(text, False)
            elif severity == "warning":
                feedback.pushWarning(text)
            else:
                feedback.pushInfo("{}: {}".format(severity, text))

        ok = bool(result.get("ok", n_errors == 0)) and n_errors == 0
        report = dict(result)
        report["ok"] = ok
        report["problems"] = problems
        write_json(output, report)
        feedback.pushInfo(
            self.tr("{} problem(s), {} error(s); report written to {}").format(len(problems), n_errors, output)
        )
        if n_errors:
            raise QgsProcessingException(
                self.tr("Mission {} has {} error(s); see {}").format(mission, n_errors, output)
            )
        return {self.OUTPUT: output, self.OK: ok, self.N_PROBLEMS: len(problems)}
