"""threeline:ortho -- ortho image of one channel of a strip on a DTM (docs/formats.md, sections 5 and 6)."""

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterDestination,
    QgsProcessingParameterRasterLayer,
)

from ..compat import advanced, DOUBLE
from .base import SCHEDULER_HELP, ThreeLineAlgorithm

from ...core.products.ortho import METHODS as _METHODS
from ...core.products.rectify import RESAMPLINGS as _RESAMPLINGS
from ...core.geometry.camera import CHANNELS as _CHANNELS

CHANNELS, METHODS, RESAMPLINGS = list(_CHANNELS), list(_METHODS), list(_RESAMPLINGS)


class OrthoAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    STRIP = "STRIP"
    CHANNEL = "CHANNEL"
    CALIBRATION = "CALIBRATION"
    DTM = "DTM"
    PIXEL_SIZE = "PIXEL_SIZE"
    METHOD = "METHOD"
    RESAMPLING = "RESAMPLING"
    TRAJECTORIES = "TRAJECTORIES"
    IMU_GRADE = "IMU_GRADE"
    OUTPUT = "OUTPUT"
    OUTPUT_STYLES = {"OUTPUT": "ortho"}
    HIDDEN_CELLS = "HIDDEN_CELLS"

    NAME = "ortho"
    DISPLAY_NAME = "Ortho image on a DTM"
    GROUP = "Products"
    GROUP_ID = "products"
    HELP = (
        "One channel of one strip projected onto a DTM (reference paper, section 4), on a "
        "north-up grid in the mission CRS.\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder). Strip "
        "(STRIP): strip name (empty: the first). Channel (CHANNEL): forward, nadir, backward: "
        "the camera's channel of that name, else of that view (by its position along track in "
        "the focal plane). Channel by its camera.json name (CHANNEL_NAME, advanced): any channel "
        "of the camera; overrides CHANNEL.\n"
        "Calibration (CALIBRATION): an adjustment's calibration.json (on the command line "
        "also its output folder); empty: direct georeferencing.\n"
        "DTM (DTM): any GDAL raster of ellipsoidal heights in any CRS (reprojected once onto "
        "the ortho grid).\n"
        "Trajectories (TRAJECTORIES): the output folder of Mechanize GPS/INS for strips given"
        " as raw IMU/GPS only (else they are mechanized here with the IMU grade).\n"
        "Ortho image (OUTPUT): tiled DEFLATE GeoTIFF with overviews, the channel image's "
        "band(s) in its data type and an alpha band (the last); metadata THREELINE_PRODUCT=ortho, THREELINE_STRIP, "
        "THREELINE_CHANNEL, THREELINE_CALIBRATION, THREELINE_METHOD, THREELINE_NADIR_TRACK "
        "(used by Mosaic of ortho images). Cells hidden from the strip by the terrain are "
        "transparent.\n\n"
        "Advanced parameters:\n"
        "Pixel size (PIXEL_SIZE, m; empty: the nadir GSD at the mean height of the DTM under the strip).\n"
        "Method (METHOD): indirect (each cell's ground point brought back into the strip by "
        "scan-line search on a coarse lattice in x, y and height layers, interpolated, "
        "resampled with Resampling (RESAMPLING): bilinear or bicubic) or direct (the paper's:"
        " every strip pixel projected onto the DTM and gridded).\n"
        "IMU grade for strips mechanized here (IMU_GRADE)."
        + SCHEDULER_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.add_strip_parameters(CHANNELS)
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.DTM, self.tr("DTM (ellipsoidal heights, any CRS)")))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.PIXEL_SIZE, self.tr("Pixel size (m; empty: nadir GSD)"),
            type=DOUBLE, optional=True)))
        self.add_resampling_parameters(METHODS, RESAMPLINGS)
        self.add_orientation_source_parameters()
        self.addParameter(QgsProcessingParameterRasterDestination(self.OUTPUT, self.tr("Ortho image (GeoTIFF)")))
        self.addOutput(QgsProcessingOutputNumber(self.HIDDEN_CELLS, self.tr("Cells hidden by the terrain")))

    def process(self, parameters, context, progress):
        from ...core.errors import InputError
        from ...core.products.tiled import ortho

        dtm_layer = self.parameterAsRasterLayer(parameters, self.DTM, context)
        if dtm_layer is None:
            raise InputError(self.tr("DTM: a raster layer or file is needed"))
        output = self.parameterAsOutputLayer(parameters, self.OUTPUT, context)
        mission, args = self.strip_product_arguments(parameters, context)
        summary = ortho(
            mission, output, dtm_layer.source(),
            pixel_size=self.optional_double(parameters, self.PIXEL_SIZE, context),
            method=self.enum_value(parameters, self.METHOD, METHODS, context),
            resampling=self.enum_value(parameters, self.RESAMPLING, RESAMPLINGS, context),
            progress=progress, **args)
        return {self.OUTPUT: output, self.HIDDEN_CELLS: summary["hidden_cells"]}
