"""threeline:dtm -- DTM of a strip by dense matching of its rectified channels (docs/formats.md, sections 5 and 6)."""

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterDestination,
    QgsProcessingParameterVectorDestination,
)

from ..compat import advanced, DOUBLE
from .base import SCHEDULER_HELP, ThreeLineAlgorithm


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
        self.add_strip_parameters()
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.PIXEL_SIZE, self.tr("Cell size (m; empty: twice the nadir GSD)"), type=DOUBLE, optional=True)))
        self.addParameter(advanced(QgsProcessingParameterBoolean(
            self.FILL_HOLES, self.tr("Fill holes (filled cells: band 2 = -1)"), defaultValue=False)))
        self.add_orientation_source_parameters()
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
        mission, args = self.strip_product_arguments(parameters, context)
        summary = dtm(
            mission, output,
            pixel_size=self.optional_double(parameters, self.PIXEL_SIZE, context),
            fill_holes=self.parameterAsBoolean(parameters, self.FILL_HOLES, context),
            points=points, progress=progress, **args)
        result = {self.OUTPUT: output, self.COVERAGE: summary["coverage"], self.N_POINTS: summary["points"]}
        if points:
            result[self.POINTS] = points
        return result
