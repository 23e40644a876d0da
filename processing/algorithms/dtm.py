"""threeline:dtm -- DTM of a strip by dense matching of its rectified channels (docs/formats.md, sections 5 and 6)."""

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterDestination,
    QgsProcessingParameterString,
    QgsProcessingParameterVectorDestination,
)

from ..compat import advanced, DOUBLE, FILE, FOLDER
from .base import (
    CALIBRATION_FILTER, imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, SCHEDULER,
    SCHEDULER_HELP, scheduler_parameter, ThreeLineAlgorithm,
)


class DtmAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    STRIP = "STRIP"
    CALIBRATION = "CALIBRATION"
    PIXEL_SIZE = "PIXEL_SIZE"
    FILL_HOLES = "FILL_HOLES"
    POINTS = "POINTS"
    TRAJECTORIES = "TRAJECTORIES"
    IMU_GRADE = "IMU_GRADE"
    OUTPUT = "OUTPUT"
    COVERAGE = "COVERAGE"
    N_POINTS = "N_POINTS"

    OUTPUT_STYLES = {"OUTPUT": "dtm"}

    NAME = "dtm"
    DISPLAY_NAME = "DTM by dense matching"
    GROUP = "Products"
    GROUP_ID = "products"
    HELP = (
        "Digital terrain model of one strip (reference paper, section 4): the forward, nadir "
        "and backward channels rectified onto one plane (quasi-epipolar), matched densely by "
        "semi-global matching (forward-backward, validated through the nadir image) in tiles "
        "with a disparity range from the ground points' heights; every match is brought back "
        "into the original strip and intersected by least squares with the orientation, and "
        "the 3-D points are gridded (median per cell).\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder); its ground "
        "points give the height range. Strip (STRIP): strip name (empty: the first).\n"
        "Calibration (CALIBRATION): an adjustment's calibration.json (on the command line also "
        "its output folder); empty: direct georeferencing.\n"
        "Trajectories (TRAJECTORIES): the output folder of Mechanize GPS/INS for strips given "
        "as raw IMU/GPS only (else they are mechanized here with the IMU grade).\n"
        "DTM (OUTPUT): north-up float32 GeoTIFF in the mission CRS, band 1 ellipsoidal height "
        "(m), band 2 its standard deviation (m), nodata -9999; metadata THREELINE_PRODUCT=dtm, "
        "THREELINE_STRIP, THREELINE_CALIBRATION, THREELINE_TRIPLE_OVERLAP.\n"
        "Matched 3-D points (POINTS, optional): a GeoPackage of the intersected points (z, "
        "sigma_z; every surviving match: about four per cell).\n\n"
        "Advanced parameters:\n"
        "Cell size (PIXEL_SIZE, m; empty: twice the nadir GSD).\n"
        "Fill holes (FILL_HOLES): fill cells without a match inside the triple overlap by "
        "interpolation (band 2 = -1 there).\n"
        "IMU grade for strips mechanized here (IMU_GRADE)."
        + SCHEDULER_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MISSION, self.tr("Mission (mission.json)"), behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterString(
            self.STRIP, self.tr("Strip (empty: the first)"), defaultValue="", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.CALIBRATION, self.tr("Calibration (calibration.json; empty: direct georeferencing)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.PIXEL_SIZE, self.tr("Cell size (m; empty: twice the nadir GSD)"), type=DOUBLE, optional=True)))
        self.addParameter(advanced(QgsProcessingParameterBoolean(
            self.FILL_HOLES, self.tr("Fill holes (filled cells: band 2 = -1)"), defaultValue=False)))
        self.addParameter(QgsProcessingParameterFile(
            self.TRAJECTORIES, self.tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        self.addParameter(advanced(imu_grade_parameter(
            self.IMU_GRADE, self.tr("IMU grade for strips mechanized here (stochastic model)"))))
        self.addParameter(scheduler_parameter(self.tr("Dask scheduler (tcp://host:8786; empty: this machine)")))
        self.addParameter(QgsProcessingParameterRasterDestination(self.OUTPUT, self.tr("DTM (GeoTIFF)")))
        self.addParameter(QgsProcessingParameterVectorDestination(
            self.POINTS, self.tr("Matched 3-D points (GeoPackage)"), optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.COVERAGE, self.tr("Share of the triple overlap matched")))
        self.addOutput(QgsProcessingOutputNumber(self.N_POINTS, self.tr("Intersected points")))

    def process(self, parameters, context, progress):
        from ...core.products.dtm import dtm

        output = self.parameterAsOutputLayer(parameters, self.OUTPUT, context)
        points = None
        if parameters.get(self.POINTS) not in (None, ""):
            points = self.parameterAsOutputLayer(parameters, self.POINTS, context) or None
        pixel = parameters.get(self.PIXEL_SIZE)
        summary = dtm(
            resolve_mission_path(self.parameterAsFile(parameters, self.MISSION, context)), output,
            strip=self.parameterAsString(parameters, self.STRIP, context) or None,
            calibration=self.calibration_value(parameters, context),
            pixel_size=None if pixel in (None, "") else self.parameterAsDouble(parameters, self.PIXEL_SIZE, context),
            fill_holes=self.parameterAsBoolean(parameters, self.FILL_HOLES, context),
            points=points,
            trajectories=self.parameterAsFile(parameters, self.TRAJECTORIES, context) or None,
            ins_grade=self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context),
            progress=progress,
            scheduler=self.parameterAsString(parameters, SCHEDULER, context))
        result = {self.OUTPUT: output, self.COVERAGE: summary["coverage"], self.N_POINTS: summary["points"]}
        if points:
            result[self.POINTS] = points
        return result
