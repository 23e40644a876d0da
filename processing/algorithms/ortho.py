"""threeline:ortho -- ortho image of one channel of a strip on a DTM (docs/formats.md, sections 5 and 6)."""

import traceback

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterDestination,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
)

from ..compat import advanced, DOUBLE, FILE, FOLDER
from .base import (
    CALIBRATION_FILTER, imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, SCHEDULER,
    SCHEDULER_HELP, scheduler_parameter, ThreeLineAlgorithm,
)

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
        "(STRIP): strip name (empty: the first). Channel (CHANNEL): forward, nadir, backward.\n"
        "Calibration (CALIBRATION): an adjustment's calibration.json (on the command line "
        "also its output folder); empty: direct georeferencing.\n"
        "DTM (DTM): any GDAL raster of ellipsoidal heights in any CRS (reprojected once onto "
        "the ortho grid).\n"
        "Trajectories (TRAJECTORIES): the output folder of Mechanize GPS/INS for strips given"
        " as raw IMU/GPS only (else they are mechanized here with the IMU grade).\n"
        "Ortho image (OUTPUT): tiled DEFLATE GeoTIFF with overviews, the channel's data type "
        "and an alpha band; metadata THREELINE_PRODUCT=ortho, THREELINE_STRIP, "
        "THREELINE_CHANNEL, THREELINE_CALIBRATION, THREELINE_METHOD, THREELINE_NADIR_TRACK "
        "(used by Mosaic of ortho images). Cells hidden from the strip by the terrain are "
        "transparent.\n\n"
        "Advanced parameters:\n"
        "Pixel size (PIXEL_SIZE, m; empty: the nadir GSD at the DTM's mean height).\n"
        "Method (METHOD): indirect (each cell's ground point brought back into the strip by "
        "scan-line search on a coarse lattice in x, y and height layers, interpolated, "
        "resampled with Resampling (RESAMPLING): bilinear or bicubic) or direct (the paper's:"
        " every strip pixel projected onto the DTM and gridded).\n"
        "IMU grade for strips mechanized here (IMU_GRADE)."
        + SCHEDULER_HELP
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MISSION, self.tr("Mission (mission.json)"),
            behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterString(
            self.STRIP, self.tr("Strip (empty: the first)"), defaultValue="", optional=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.CHANNEL, self.tr("Channel"), options=CHANNELS, defaultValue="nadir", usesStaticStrings=True))
        self.addParameter(QgsProcessingParameterFile(
            self.CALIBRATION, self.tr("Calibration (calibration.json; empty: direct georeferencing)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True))
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.DTM, self.tr("DTM (ellipsoidal heights, any CRS)")))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.PIXEL_SIZE, self.tr("Pixel size (m; empty: nadir GSD)"),
            type=DOUBLE, optional=True)))
        self.addParameter(advanced(QgsProcessingParameterEnum(
            self.METHOD, self.tr("Method"), options=METHODS, defaultValue="indirect", usesStaticStrings=True)))
        self.addParameter(advanced(QgsProcessingParameterEnum(
            self.RESAMPLING, self.tr("Resampling (indirect)"), options=RESAMPLINGS, defaultValue="bilinear",
            usesStaticStrings=True)))
        self.addParameter(QgsProcessingParameterFile(
            self.TRAJECTORIES, self.tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        self.addParameter(advanced(imu_grade_parameter(self.IMU_GRADE,
                                              self.tr("IMU grade for strips mechanized here (stochastic model)"))))
        self.addParameter(scheduler_parameter(self.tr("Dask scheduler (tcp://host:8786; empty: this machine)")))
        self.addParameter(QgsProcessingParameterRasterDestination(self.OUTPUT, self.tr("Ortho image (GeoTIFF)")))
        self.addOutput(QgsProcessingOutputNumber(self.HIDDEN_CELLS, self.tr("Cells hidden by the terrain")))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        from ...core.errors import Canceled, ThreeLineError
        from ...core.io.errors import MissionFileError
        from ...core.products.tiled import ortho

        dtm_layer = self.parameterAsRasterLayer(parameters, self.DTM, context)
        if dtm_layer is None:
            raise QgsProcessingException(self.tr("DTM: a raster layer or file is needed"))
        output = self.parameterAsOutputLayer(parameters, self.OUTPUT, context)
        mission = resolve_mission_path(self.parameterAsFile(parameters, self.MISSION, context))
        pixel = parameters.get(self.PIXEL_SIZE)
        try:
            summary = ortho(
                mission, output, dtm_layer.source(),
                strip=self.parameterAsString(parameters, self.STRIP, context) or None,
                channel=self.enum_value(parameters, self.CHANNEL, CHANNELS, context),
                calibration=self.calibration_value(parameters, context),
                pixel_size=None if pixel in (None, "") else self.parameterAsDouble(parameters, self.PIXEL_SIZE,
                                                                                   context),
                method=self.enum_value(parameters, self.METHOD, METHODS, context),
                resampling=self.enum_value(parameters, self.RESAMPLING, RESAMPLINGS, context),
                trajectories=self.parameterAsFile(parameters, self.TRAJECTORIES, context) or None,
                ins_grade=self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context),
                progress=feedback,
                scheduler=self.parameterAsString(parameters, SCHEDULER, context))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled")) from None
        except (ThreeLineError, MissionFileError, ValueError, KeyError, OSError) as exc:
            feedback.pushDebugInfo(traceback.format_exc())
            raise QgsProcessingException(str(exc)) from None
        return self.layer_results({self.OUTPUT: output, self.HIDDEN_CELLS: summary["hidden_cells"]}, context)
