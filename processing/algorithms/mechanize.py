"""threeline:mechanize -- GPS/INS integration of every strip (core/workflows/mechanize.py)."""

import os

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputMultipleLayers,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
)

from ..compat import advanced, FILE
from ..layer_outputs import csv_points_uri
from .base import (
    CALIBRATION_FILTER, imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, SCHEDULER,
    SCHEDULER_HELP, scheduler_parameter, ThreeLineAlgorithm,
)

from ...core.ins.alignment import ALIGNMENTS as _ALIGNMENTS
from ...core.ins.integration import METHODS as _METHODS

# core owns the lists, in the Processing index order (an index keeps its meaning)
METHODS, ALIGNMENTS = list(_METHODS), list(_ALIGNMENTS)


class MechanizeAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    METHOD = "METHOD"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"
    CALIBRATION = "CALIBRATION"
    IMU_GRADE = "IMU_GRADE"
    ALIGNMENT = "ALIGNMENT"
    SUMMARY = "SUMMARY"
    N_STRIPS = "N_STRIPS"
    TRAJECTORY_LAYERS = "TRAJECTORY_LAYERS"

    NAME = "mechanize"
    DISPLAY_NAME = "Mechanize GPS/INS"
    GROUP = "GPS/INS"
    GROUP_ID = "gpsins"
    HELP = (
        "Strapdown mechanization in the Earth-fixed frame (Wei and Schwarz 1990) of every "
        "strip's imu.csv, integrated with its gps.csv.\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder).\n"
        "Method (METHOD): ekf (default) - loosely coupled error-state Kalman filter with "
        "Rauch-Tung-Striebel smoother, sigma_* columns in the output; reset - the reference "
        "paper's scheme, INS positions (and velocities) reset by GPS at every GPS epoch.\n"
        "IMU grade (IMU_GRADE): the stochastic model of the IMU.\n"
        "Output folder (OUTPUT_FOLDER): receives <strip>/trajectory.csv (IMU centre, IMU "
        "rate, the whole IMU record; column gps_aided = 0 where no GPS is within reach: free "
        "inertial, forward after the last fix, backward before the first, each such span "
        "named in a warning), trajectory.out (SBET), sensor_errors.csv, "
        "exterior_orientation.csv, mechanization.png and summary.json. Give this folder as "
        "Trajectories to the tie points, the aerotriangulation and the products.\n\n"
        "Advanced parameters:\n"
        "Calibration (CALIBRATION, optional): calibration.json of an aerotriangulation (on "
        "the command line also its folder); its antenna lever arm and the strip's INS offsets"
        " and drifts are fed back.\n"
        "Alignment (ALIGNMENT): motion (levelling + a second smoothed pass), level, or paper "
        "(roll = pitch = 0, heading from the GPS track).\n\n"
        "Rejected GPS epochs are warnings; the reset method logs its alignment offsets and "
        "warns when they exceed the IMU grade."
        + SCHEDULER_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MISSION, self.tr("Mission (mission.json)"),
            behavior=FILE, fileFilter=MISSION_FILTER))
        p = QgsProcessingParameterEnum(self.METHOD, self.tr("Method"), options=METHODS,
                                       defaultValue="ekf", usesStaticStrings=True)
        self.addParameter(p)
        self.addParameter(QgsProcessingParameterFolderDestination(
            self.OUTPUT_FOLDER, self.tr("Output folder")))
        self.addParameter(advanced(QgsProcessingParameterFile(
            self.CALIBRATION, self.tr("Calibration (calibration.json, optional)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True)))
        self.addParameter(imu_grade_parameter(self.IMU_GRADE, self.tr("IMU grade (stochastic model)")))
        self.addParameter(advanced(QgsProcessingParameterEnum(
            self.ALIGNMENT, self.tr("Alignment"), options=ALIGNMENTS, defaultValue="motion",
            usesStaticStrings=True)))
        self.addParameter(scheduler_parameter(self.tr("Dask scheduler (tcp://host:8786; empty: this machine)")))
        self.addOutput(QgsProcessingOutputFile(self.SUMMARY, self.tr("Summary JSON")))
        self.addOutput(QgsProcessingOutputNumber(self.N_STRIPS, self.tr("Strips mechanized")))
        self.addOutput(QgsProcessingOutputMultipleLayers(self.TRAJECTORY_LAYERS,
                                                         self.tr("Trajectories (IMU centre, WGS84)")))

    def process(self, parameters, context, progress):
        from ...core.workflows.mechanize import mechanize

        mission = self.parameterAsFile(parameters, self.MISSION, context)
        if not mission:
            raise QgsProcessingException(self.tr("No mission given"))
        mission = resolve_mission_path(mission)
        method = self.enum_value(parameters, self.METHOD, METHODS, context)
        grade = self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context)
        alignment = self.enum_value(parameters, self.ALIGNMENT, ALIGNMENTS, context)
        out = self.parameterAsString(parameters, self.OUTPUT_FOLDER, context)
        cal = self.calibration_value(parameters, context)
        progress.info(self.tr("Mechanizing {} (METHOD={}, IMU_GRADE={}, ALIGNMENT={})").format(
            mission, method, grade, alignment))
        summary = mechanize(mission, out, method, cal, grade, alignment, progress=progress,
                            scheduler=self.parameterAsString(parameters, SCHEDULER, context))
        for name, why in summary["skipped"].items():
            progress.warning(self.tr("{}: skipped, {}").format(name, why))
        for name, s in summary["strips"].items():
            if s["n_rejected"]:
                progress.warning(self.tr("{}: {} GPS epoch(s) rejected by the innovation test").format(
                    name, s["n_rejected"]))
            for w in s.get("warnings", ()):
                progress.warning("{}: {}".format(name, w))
        # trajectory.csv: lat/lon in degrees on WGS84 (docs/formats.md, section 5)
        layers = [csv_points_uri(os.path.join(out, name, "trajectory.csv"), "EPSG:4326", "lon", "lat")
                  for name in summary["strips"]]
        return {self.SUMMARY: os.path.join(out, "summary.json"), self.N_STRIPS: len(summary["strips"]),
                self.OUTPUT_FOLDER: out, self.TRAJECTORY_LAYERS: layers}
