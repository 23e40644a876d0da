"""threeline:tiepoints -- automatic tie points and signalized-point detection."""

import os

from qgis.core import (
    QgsProcessingOutputMultipleLayers,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsProcessingParameterVectorDestination,
)

from ..compat import advanced, DOUBLE, FILE, FOLDER, INTEGER
from .base import (
    CALIBRATION_FILTER, imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, SCHEDULER,
    SCHEDULER_HELP, scheduler_parameter, ThreeLineAlgorithm,
)


def _names(text):
    """Comma-separated names -> list, or None for an empty text (= all)."""
    items = [t.strip() for t in (text or "").split(",") if t.strip()]
    return items or None


class TiePointsAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    OUTPUT = "OUTPUT"
    DENSITY = "DENSITY"
    STRIPS = "STRIPS"
    CHANNELS = "CHANNELS"
    REFERENCE_CHANNEL = "REFERENCE_CHANNEL"
    DEM = "DEM"
    HEIGHT = "HEIGHT"
    CALIBRATION = "CALIBRATION"
    TRAJECTORIES = "TRAJECTORIES"
    IMU_GRADE = "IMU_GRADE"
    SIGNALIZED = "SIGNALIZED"
    PLATE_SIZE = "PLATE_SIZE"
    POINTS = "POINTS"
    COVERAGE = "COVERAGE"
    REPORT = "REPORT"
    N_TIE_POINTS = "N_TIE_POINTS"
    N_TARGETS = "N_TARGETS"
    COVERAGE_LAYERS = "COVERAGE_LAYERS"
    OUTPUT_STYLES = {"POINTS": "tie_points"}

    NAME = "tiepoints"
    DISPLAY_NAME = "Automatic tie points"
    GROUP = "Aerotriangulation"
    GROUP_ID = "aerotriangulation"
    HELP = (
        "Automatic tie points between the forward, nadir and backward channels and between "
        "overlapping strips (reference paper, section 3.2): Förstner points on a regular grid"
        " of cells of the reference channel, predicted in every other channel and strip by "
        "direct georeferencing (trajectory, a priori calibration, DEM or mean height), "
        "normalized cross-correlation in patches resampled by the predicted geometry, "
        "least-squares matching, back-matching and forward-nadir-backward closure. "
        "Low-contrast areas are reported in a coverage map rather than filled with weak "
        "matches.\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder).\n"
        "Measurements (OUTPUT): measurements.csv (docs/formats.md) with source=tie (ids "
        "T000001...) and, with Detect signalized points (SIGNALIZED), source=auto "
        "measurements of the white plates of the mission's ground points, for the operator to"
        " confirm.\n"
        "DEM for the prediction (DEM, optional): the terrain model the points are predicted "
        "on.\n"
        "Trajectories (TRAJECTORIES): the output folder of Mechanize GPS/INS, for strips "
        "given as raw IMU/GPS only (without it such strips are mechanized here, EKF with the "
        "IMU grade's stochastic model).\n"
        "Tie points (POINTS): GeoPackage point layer of the tie points (approximate ground "
        "positions, mission CRS). Coverage maps (COVERAGE): folder for the coverage maps "
        "(GeoTIFF + PNG per strip).\n\n"
        "Advanced parameters:\n"
        "Grid cell size (DENSITY, px): one tie point per cell. Strips (STRIPS) and Channels "
        "(CHANNELS): comma-separated selections (empty: all); Reference channel "
        "(REFERENCE_CHANNEL).\n"
        "Mean terrain height without DEM (HEIGHT, m, ellipsoidal; default: the mean of the "
        "ground points).\n"
        "Calibration (CALIBRATION): an adjustment's calibration.json to predict with instead "
        "of the a priori values.\n"
        "IMU grade for strips mechanized here (IMU_GRADE). Plate size (PLATE_SIZE, m; empty: "
        "estimated from the images). Summary (REPORT): a JSON summary of the run."
        + SCHEDULER_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MISSION, self.tr("Mission (mission.json)"),
            behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, self.tr("Measurements (measurements.csv)"), fileFilter=self.tr("CSV files (*.csv)")))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.DENSITY, self.tr("Grid cell size (px, one tie point per cell)"),
            type=INTEGER, defaultValue=96, minValue=16, maxValue=4096)))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.STRIPS, self.tr("Strips (comma-separated, empty = all)"), defaultValue="", optional=True)))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.CHANNELS, self.tr("Channels (comma-separated, empty = all)"), defaultValue="", optional=True)))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.REFERENCE_CHANNEL, self.tr("Reference channel"), defaultValue="nadir")))
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.DEM, self.tr("DEM for the prediction"), optional=True))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.HEIGHT, self.tr("Mean terrain height without DEM (m, ellipsoidal)"),
            type=DOUBLE, optional=True)))
        self.addParameter(advanced(QgsProcessingParameterFile(
            self.CALIBRATION, self.tr("Calibration (calibration.json, optional)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True)))
        self.addParameter(QgsProcessingParameterFile(
            self.TRAJECTORIES, self.tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        self.addParameter(advanced(imu_grade_parameter(self.IMU_GRADE,
                                              self.tr("IMU grade for strips mechanized here (stochastic model)"))))
        self.addParameter(QgsProcessingParameterBoolean(
            self.SIGNALIZED, self.tr("Detect signalized points (white plates)"), defaultValue=True))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.PLATE_SIZE, self.tr("Plate size (m; empty: estimated from the images)"),
            type=DOUBLE, optional=True, minValue=0.01)))
        self.addParameter(scheduler_parameter(self.tr("Dask scheduler (tcp://host:8786; empty: this machine)")))
        self.addParameter(QgsProcessingParameterVectorDestination(
            self.POINTS, self.tr("Tie points (GeoPackage)"), optional=True, createByDefault=True))
        self.addParameter(QgsProcessingParameterFolderDestination(
            self.COVERAGE, self.tr("Coverage maps"), optional=True, createByDefault=True))
        self.addParameter(advanced(QgsProcessingParameterFileDestination(
            self.REPORT, self.tr("Summary (JSON)"), fileFilter=self.tr("JSON files (*.json)"),
            optional=True, createByDefault=False)))
        self.addOutput(QgsProcessingOutputNumber(self.N_TIE_POINTS, self.tr("Number of tie points")))
        self.addOutput(QgsProcessingOutputNumber(self.N_TARGETS, self.tr("Number of target measurements")))
        self.addOutput(QgsProcessingOutputMultipleLayers(self.COVERAGE_LAYERS, self.tr("Coverage maps (per strip)")))

    def process(self, parameters, context, progress):
        from ...core.matching.targets import TargetSettings
        from ...core.matching.tiepoints import TiePointSettings
        from ...core.workflows.tiepoints import tiepoints

        mission = resolve_mission_path(self.parameterAsFile(parameters, self.MISSION, context))
        output = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        dem_layer = self.parameterAsRasterLayer(parameters, self.DEM, context)
        dem = dem_layer.source() if dem_layer is not None else None
        height = parameters.get(self.HEIGHT)
        height = None if height in (None, "") else self.parameterAsDouble(parameters, self.HEIGHT, context)
        calibration = self.calibration_value(parameters, context)
        points = self.parameterAsOutputLayer(parameters, self.POINTS, context) or None
        coverage = self.parameterAsString(parameters, self.COVERAGE, context) or None
        report = self.parameterAsFileOutput(parameters, self.REPORT, context) or None
        settings = TiePointSettings(
            cell=self.parameterAsInt(parameters, self.DENSITY, context),
            reference_channel=self.parameterAsString(parameters, self.REFERENCE_CHANNEL, context) or "nadir",
            strips=_names(self.parameterAsString(parameters, self.STRIPS, context)),
            channels=_names(self.parameterAsString(parameters, self.CHANNELS, context)))
        plate = parameters.get(self.PLATE_SIZE)
        plate = None if plate in (None, "") else self.parameterAsDouble(parameters, self.PLATE_SIZE, context)
        targets = TargetSettings(plate_size_m=plate)
        if points and not points.lower().endswith(".gpkg"):
            points = os.path.splitext(points.split("|")[0])[0] + ".gpkg"
        progress.info(self.tr("Tie points of {}").format(mission))
        summary = tiepoints(
            mission, output, gpkg=points, coverage_folder=coverage, dem=dem, height=height,
            settings=settings, signalized=self.parameterAsBool(parameters, self.SIGNALIZED, context),
            target_settings=targets, calibration=calibration,
            trajectories=self.parameterAsFile(parameters, self.TRAJECTORIES, context) or None,
            ins_grade=self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context),
            progress=progress, report=report, scheduler=self.parameterAsString(parameters, SCHEDULER, context))
        for strip, cells in summary.get("coverage", {}).items():
            progress.info(self.tr("{}: coverage cells {}").format(strip, cells))
        coverage_layers = [files[0] for files in summary.get("coverage_files", {}).values()]     # the GeoTIFFs
        return {self.OUTPUT: output, self.POINTS: points, self.COVERAGE: coverage, self.REPORT: report,
                self.COVERAGE_LAYERS: coverage_layers,
                self.N_TIE_POINTS: summary["tie_points"], self.N_TARGETS: summary.get("targets_found", 0)}
