"""threeline:aerotriangulate -- bundle adjustment with system calibration (paper section 3)."""

import math
import os

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputHtml,
    QgsProcessingOutputNumber,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
)

from ..compat import advanced, DOUBLE, FILE, FOLDER, INTEGER, TYPE_FILE, TYPE_VECTOR_LINE, TYPE_VECTOR_POINT
from ..layer_outputs import csv_points_uri, gpkg_layer_uri
from .base import imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, ThreeLineAlgorithm

from ...core.adjustment.bundle import ATTITUDE_MODELS, BLUNDER_HANDLING, SELF_CALIBRATIONS
from ...core.adjustment.loop import INS_METHODS

# core owns the lists, in the Processing index order (an index keeps its meaning)
ATTITUDE_MODELS, SELF_CALIBRATIONS, BLUNDERS = list(ATTITUDE_MODELS), list(SELF_CALIBRATIONS), list(BLUNDER_HANDLING)
INS_METHODS = list(INS_METHODS)


class AerotriangulateAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"
    MEASUREMENTS = "MEASUREMENTS"
    ATTITUDE_MODEL = "ATTITUDE_MODEL"
    POLY_DEGREE = "POLY_DEGREE"
    FIX_INTERVAL_LINES = "FIX_INTERVAL_LINES"
    FIX_SIGMA_FROM_TRAJECTORY = "FIX_SIGMA_FROM_TRAJECTORY"
    OFFSET_SIGMA_DEG = "OFFSET_SIGMA_DEG"
    ESTIMATE_BORESIGHT = "ESTIMATE_BORESIGHT"
    ESTIMATE_LEVER_ARMS = "ESTIMATE_LEVER_ARMS"
    ESTIMATE_GPS_OFFSET = "ESTIMATE_GPS_OFFSET"
    SELF_CALIBRATION = "SELF_CALIBRATION"
    LOOPS = "LOOPS"
    BLUNDER_HANDLING = "BLUNDER_HANDLING"
    INS_METHOD = "INS_METHOD"
    IMU_GRADE = "IMU_GRADE"
    TRAJECTORIES = "TRAJECTORIES"
    RESIDUALS = "RESIDUALS"
    POINTS = "POINTS"
    REPORT = "REPORT"
    OUTPUT_STYLES = {"RESIDUALS": "residuals", "POINTS": "ground_points"}

    NAME = "aerotriangulate"
    DISPLAY_NAME = "Aerotriangulation with system calibration"
    GROUP = "Aerotriangulation"
    GROUP_ID = "aerotriangulation"
    HELP = (
        "Bundle adjustment of the image measurements of tie, control and check points with "
        "system calibration (reference paper section 3): per strip INS attitude offset and "
        "drift (or polynomials, or orientation fixes every so many lines), the boresight "
        "shared by all strips, optional lever arm, GPS offsets and camera self-calibration.\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder).\n"
        "Output folder (OUTPUT_FOLDER): receives calibration.json, "
        "strips/<name>/trajectory.csv, points.csv, residuals.gpkg, summary.json and "
        "report.html.\n"
        "More measurements (MEASUREMENTS): measurements.csv files beyond the mission's own, "
        "e.g. the output of Automatic tie points.\n"
        "Attitude correction model (ATTITUDE_MODEL): offset-drift, polynomial or "
        "orientation-fixes. Estimate the boresight (ESTIMATE_BORESIGHT). Camera "
        "self-calibration (SELF_CALIBRATION): none, interior or full.\n"
        "Blunder handling (BLUNDER_HANDLING): none, data-snooping (Baarda w-test) or robust "
        "(reweighting, then data snooping).\n\n"
        "Advanced parameters:\n"
        "Polynomial degree (POLY_DEGREE) of the polynomial model; Orientation fix interval "
        "(FIX_INTERVAL_LINES, lines) of the orientation-fixes model.\n"
        "Weight the orientation fixes by the trajectory's own attitude sigmas "
        "(FIX_SIGMA_FROM_TRAJECTORY): the trajectory itself as weighted observations: each "
        "orientation fix is held to the trajectory with its sigma_roll/pitch/heading at the "
        "fix (0.05 deg where the file has no sigmas).\n"
        "A priori sigma of the attitude offsets (OFFSET_SIGMA_DEG, deg): of the per-strip "
        "attitude offsets (0 = fixed, -1 = free); only boresight + roll offset is observable "
        "per strip.\n"
        "Estimate the lever arm (ESTIMATE_LEVER_ARMS); Estimate GPS offsets per strip "
        "(ESTIMATE_GPS_OFFSET).\n"
        "Mechanization/adjustment loops (LOOPS): passes of mechanization (its method: "
        "Mechanization method of the loops, INS_METHOD) and adjustment, the estimated INS "
        "terms fed back (needs raw IMU/GPS); 1 adjusts the stored trajectories.\n"
        "IMU grade of the loops (IMU_GRADE): the IMU's stochastic model for the strips "
        "mechanized here (as in Mechanize GPS/INS); a unit noisier than its model gives a "
        "trajectory the adjustment cannot absorb.\n"
        "Trajectories (TRAJECTORIES, optional): the output folder of Mechanize GPS/INS "
        "(threeline:mechanize), one <strip>/trajectory.csv per strip; the first pass adjusts "
        "them instead of mechanizing again (later loops re-mechanize); the log names them."
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(self.MISSION, self.tr("Mission (mission.json)"),
                                                     behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT_FOLDER, self.tr("Output folder")))
        self.addParameter(QgsProcessingParameterMultipleLayers(
            self.MEASUREMENTS, self.tr("More measurements (measurements.csv, e.g. tie points)"),
            TYPE_FILE, optional=True))
        p = QgsProcessingParameterEnum(self.ATTITUDE_MODEL, self.tr("Attitude correction model"),
                                       options=ATTITUDE_MODELS, defaultValue="offset-drift")
        p.setUsesStaticStrings(True)
        self.addParameter(p)
        self.addParameter(advanced(QgsProcessingParameterNumber(self.POLY_DEGREE, self.tr("Polynomial degree"),
                                                       INTEGER, 2, minValue=1, maxValue=6)))
        self.addParameter(advanced(QgsProcessingParameterNumber(self.FIX_INTERVAL_LINES,
                                                       self.tr("Orientation fix interval (lines)"),
                                                       INTEGER, 500, minValue=1)))
        self.addParameter(advanced(QgsProcessingParameterBoolean(
            self.FIX_SIGMA_FROM_TRAJECTORY,
            self.tr("Weight the orientation fixes by the trajectory's own attitude sigmas"), False)))
        self.addParameter(advanced(QgsProcessingParameterNumber(self.OFFSET_SIGMA_DEG,
                                                       self.tr("A priori sigma of the attitude offsets (deg)"),
                                                       DOUBLE, 0.05, minValue=-1)))
        self.addParameter(QgsProcessingParameterBoolean(self.ESTIMATE_BORESIGHT, self.tr("Estimate the boresight"),
                                                        True))
        self.addParameter(advanced(QgsProcessingParameterBoolean(
            self.ESTIMATE_LEVER_ARMS, self.tr("Estimate the lever arm"),
            False)))
        self.addParameter(advanced(QgsProcessingParameterBoolean(self.ESTIMATE_GPS_OFFSET,
                                                        self.tr("Estimate GPS offsets per strip"),
                                                        False)))
        p = QgsProcessingParameterEnum(self.SELF_CALIBRATION, self.tr("Camera self-calibration"),
                                       options=SELF_CALIBRATIONS, defaultValue="none")
        p.setUsesStaticStrings(True)
        self.addParameter(p)
        self.addParameter(advanced(QgsProcessingParameterNumber(self.LOOPS, self.tr("Mechanization/adjustment loops"),
                                                       INTEGER, 1, minValue=1,
                                                       maxValue=20)))
        p = QgsProcessingParameterEnum(self.INS_METHOD, self.tr("Mechanization method of the loops"),
                                       options=INS_METHODS, defaultValue="ekf")
        p.setUsesStaticStrings(True)
        self.addParameter(advanced(p))
        self.addParameter(advanced(imu_grade_parameter(
            self.IMU_GRADE, self.tr("IMU grade of the loops (stochastic model)"))))
        self.addParameter(QgsProcessingParameterFile(
            self.TRAJECTORIES, self.tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        p = QgsProcessingParameterEnum(self.BLUNDER_HANDLING, self.tr("Blunder handling"), options=BLUNDERS,
                                       defaultValue="data-snooping")
        p.setUsesStaticStrings(True)
        self.addParameter(p)
        self.addOutput(QgsProcessingOutputFile("CALIBRATION", self.tr("calibration.json")))
        self.addOutput(QgsProcessingOutputFile("SUMMARY", self.tr("summary.json")))
        self.addOutput(QgsProcessingOutputHtml(self.REPORT, self.tr("Adjustment report")))
        self.addOutput(QgsProcessingOutputVectorLayer(self.RESIDUALS, self.tr("Image residuals"),
                                                      TYPE_VECTOR_LINE))
        self.addOutput(QgsProcessingOutputVectorLayer(self.POINTS, self.tr("Adjusted points"),
                                                      TYPE_VECTOR_POINT))
        self.addOutput(QgsProcessingOutputNumber("SIGMA0", self.tr("sigma0 a posteriori")))

    def _measurement_files(self, parameters, context):
        """MEASUREMENTS as paths (qgis_process: repeat MEASUREMENTS=... per file)."""
        paths = [p for p in self.parameterAsFileList(parameters, self.MEASUREMENTS, context) if p]
        missing = [p for p in paths if not os.path.isfile(p)]
        if missing:
            raise QgsProcessingException(self.tr("MEASUREMENTS: {} not found").format(", ".join(missing)))
        return paths

    def process(self, parameters, context, progress):
        from ...core.adjustment.bundle import AdjustmentSettings
        from ...core.workflows.aerotriangulate import aerotriangulate

        mission = resolve_mission_path(self.parameterAsFile(parameters, self.MISSION, context))
        folder = self.parameterAsString(parameters, self.OUTPUT_FOLDER, context)
        off = self.parameterAsDouble(parameters, self.OFFSET_SIGMA_DEG, context)
        settings = AdjustmentSettings(
            attitude_model=self.enum_value(parameters, self.ATTITUDE_MODEL, ATTITUDE_MODELS, context),
            poly_degree=self.parameterAsInt(parameters, self.POLY_DEGREE, context),
            fix_interval_lines=self.parameterAsInt(parameters, self.FIX_INTERVAL_LINES, context),
            fix_sigma_from_trajectory=self.parameterAsBool(parameters, self.FIX_SIGMA_FROM_TRAJECTORY, context),
            offset_sigma=(math.inf if off < 0 else math.radians(off),) * 3,
            estimate_boresight=self.parameterAsBool(parameters, self.ESTIMATE_BORESIGHT, context),
            estimate_lever_arm=self.parameterAsBool(parameters, self.ESTIMATE_LEVER_ARMS, context),
            gps="offset" if self.parameterAsBool(parameters, self.ESTIMATE_GPS_OFFSET, context) else "none",
            self_calibration=self.enum_value(parameters, self.SELF_CALIBRATION, SELF_CALIBRATIONS, context),
            blunders=self.enum_value(parameters, self.BLUNDER_HANDLING, BLUNDERS, context),
        )
        loops = self.parameterAsInt(parameters, self.LOOPS, context)
        progress.info(self.tr("Adjusting {}").format(mission))
        # the mechanization's and the adjustment's warnings are pushed by the core, each once
        result, paths = aerotriangulate(
            mission, folder, settings, loops, progress=progress,
            ins_method=self.enum_value(parameters, self.INS_METHOD, INS_METHODS, context),
            ins_grade=self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context),
            extra_measurements=self._measurement_files(parameters, context),
            trajectories=self.parameterAsFile(parameters, self.TRAJECTORIES, context) or None)
        q = result.quality
        progress.info(self.tr("sigma0 {:.3f}, image RMS {:.3f} px, {} rejected observation(s)").format(
            q["sigma0"], q["image_rmse_px"], len(result.rejected)))
        return {self.OUTPUT_FOLDER: folder, "CALIBRATION": paths["calibration"], "SUMMARY": paths["summary"],
                self.REPORT: paths["report"], "SIGMA0": q["sigma0"],
                self.RESIDUALS: gpkg_layer_uri(paths["residuals"], "residuals"),
                self.POINTS: csv_points_uri(paths["points"], result.problem.crs.crs_text)}
