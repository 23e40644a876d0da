"""threeline:simulatemission -- write a simulated mission folder (docs/formats.md, section 5 + truth/)."""

import os

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)
from qgis.PyQt.QtCore import QCoreApplication

from ..compat import advanced, DOUBLE, INTEGER, TYPE_FILE, TYPE_VECTOR_POINT
from .base import IMU_GRADES, imu_grade_parameter, ThreeLineAlgorithm
from ..layer_outputs import csv_points_uri

from ...core.simulation.presets import PRESETS as _PRESETS

PRESETS = list(_PRESETS)     # core owns the list (dict order: mini, dpa, block)


def _tr(text):
    return QCoreApplication.translate("SimulateMissionAlgorithm", text)


def _vector3(text, name):
    """Three numbers from "a,b,c" (or one number for all three); None for empty."""
    text = (text or "").strip()
    if not text:
        return None
    parts = [p for p in text.replace(";", ",").replace(" ", ",").split(",") if p]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise QgsProcessingException(_tr("{}: expected three numbers 'e,n,u', got {!r}").format(name, text)) from None
    if len(vals) == 1:
        vals = vals * 3
    if len(vals) != 3:
        raise QgsProcessingException(_tr("{}: expected three numbers 'e,n,u', got {!r}").format(name, text))
    return vals


class SimulateMissionAlgorithm(ThreeLineAlgorithm):
    PRESET = "PRESET"
    SEED = "SEED"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"
    IMU_GRADE = "IMU_GRADE"
    GPS_OFFSET = "GPS_OFFSET"
    GPS_DRIFT = "GPS_DRIFT"
    GPS_NOISE = "GPS_NOISE"
    STRIP_LENGTH = "STRIP_LENGTH"
    N_STRIPS = "N_STRIPS"
    N_CONTROL = "N_CONTROL"
    OVERWRITE = "OVERWRITE"
    MISSION = "MISSION"
    N_POINTS = "N_POINTS"
    RENDER_IMAGES = "RENDER_IMAGES"
    STORE_TRAJECTORY = "STORE_TRAJECTORY"
    DEM = "DEM"
    TEXTURE = "TEXTURE"
    GROUND_POINTS = "GROUND_POINTS"
    OUTPUT_STYLES = {"GROUND_POINTS": "ground_points"}

    NAME = "simulatemission"
    DISPLAY_NAME = "Simulate mission"
    GROUP = "Mission"
    GROUP_ID = "mission"
    HELP = (
        "Writes a simulated three-line mission with known truth: pushbroom images rendered "
        "from a real DEM and real aerial photos with signalized white plates, IMU increments "
        "and GPS antenna positions from a true flight, ground points and image measurements, "
        "and a truth/ folder (true trajectories, calibration, ground points, noise-free "
        "measurements, DEM and ortho). simulation.json records every parameter.\n\n"
        "Preset (PRESET): mini (binned DPA camera, 1000 detectors, 3 m GSD, made in seconds),"
        " dpa (the reference paper's experiment: 12000 detectors, 10 km x 3 km strip, 25 cm "
        "GSD, 6 control points) or block (3 overlapping strips in alternating directions with"
        " a roll manoeuvre).\n"
        "Seed (SEED): every random draw derives from it (same seed, same files).\n"
        "IMU grade (IMU_GRADE): navigation, sagem (the paper's unit, nominal), sagem-faulty "
        "(its A/D fault: coarse dithered rounding, 3x the nominal noise), sagem-noisy (white "
        "noise 3x nominal), sagem-faulty-undithered (the fault without dither: rounding that "
        "follows slow signals), tactical or perfect.\n"
        "Render the images (RENDER_IMAGES): unchecked, blank sparse images of the right size "
        "are written (geometry only: the measurements, IMU, GPS and truth are the same; the "
        "dpa preset in seconds instead of 20 minutes).\n"
        "Replace a non-empty output folder (OVERWRITE): else such a folder is refused.\n"
        "Output folder (OUTPUT_FOLDER): the mission is written into a temporary folder beside"
        " it and renamed at the end: a failure or a cancel leaves nothing half-written.\n\n"
        "Advanced parameters:\n"
        "GPS offset (GPS_OFFSET, m), GPS drift (GPS_DRIFT, m/s) and GPS noise (GPS_NOISE, m, "
        "1 sigma): the GPS errors, each as east,north,up (one number: the same for all "
        "three); empty = the preset's default.\n"
        "Strip length (STRIP_LENGTH, m; 0 = preset), Number of strips (N_STRIPS, 0 = preset),"
        " Control points (N_CONTROL, -1 = preset), Signalized points (N_POINTS, 0 = preset).\n"
        "Store the external trajectory (STORE_TRAJECTORY): unchecked, "
        "strips/<s>/trajectory.csv is left out, so the strips carry raw IMU/GPS only (the "
        "paper's set-up).\n"
        "DEM (DEM): the terrain, any GDAL raster with a projected CRS in metres (heights "
        "taken as ellipsoidal); empty = the shipped SRTM DEM of Big Tujunga (data/dem). A DEM"
        " of your own makes its CRS the mission CRS and centres the strips on it; it must "
        "cover the strips plus about 2 km around them. The relief is placed as with the "
        "shipped one (h = base height + 0.5 (h_dem - mean height of the area)).\n"
        "Texture images (TEXTURE): one or more image files (any GDAL format; band 1 is the "
        "ground reflectance, all cropped to the smallest height) tiled over the ground; empty"
        " = the shipped CC0 near-infrared photos (data/texture). simulation.json records the "
        "DEM and texture files used."
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterEnum(self.PRESET, self.tr("Preset"), options=PRESETS,
                                                     defaultValue="mini", usesStaticStrings=True))
        self.addParameter(QgsProcessingParameterNumber(self.SEED, self.tr("Seed"),
                                                       INTEGER, 0, minValue=0))
        self.addParameter(imu_grade_parameter(self.IMU_GRADE, self.tr("IMU grade")))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.GPS_OFFSET, self.tr("GPS offset (m, east,north,up)"),
            defaultValue="", optional=True)))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.GPS_DRIFT, self.tr("GPS drift (m/s, east,north,up)"),
            defaultValue="", optional=True)))
        self.addParameter(advanced(QgsProcessingParameterString(
            self.GPS_NOISE, self.tr("GPS noise (m, 1 sigma, east,north,up)"), defaultValue="", optional=True)))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.STRIP_LENGTH, self.tr("Strip length (m, 0 = preset)"),
            DOUBLE, 0.0, minValue=0.0)))
        self.addParameter(advanced(QgsProcessingParameterNumber(self.N_STRIPS, self.tr("Number of strips (0 = preset)"),
                                                       INTEGER, 0, minValue=0)))
        self.addParameter(advanced(QgsProcessingParameterNumber(self.N_CONTROL, self.tr("Control points (-1 = preset)"),
                                                       INTEGER, -1, minValue=-1)))
        self.addParameter(advanced(QgsProcessingParameterNumber(
            self.N_POINTS, self.tr("Signalized points (0 = preset)"),
            INTEGER, 0, minValue=0)))
        self.addParameter(QgsProcessingParameterBoolean(self.RENDER_IMAGES, self.tr("Render the images"),
                                                        defaultValue=True))
        self.addParameter(advanced(QgsProcessingParameterBoolean(
            self.STORE_TRAJECTORY, self.tr("Store the external trajectory (false: raw IMU/GPS only)"),
            defaultValue=True)))
        self.addParameter(advanced(QgsProcessingParameterFile(
            self.DEM, self.tr("DEM (empty = the shipped SRTM DEM)"), optional=True,
            fileFilter="Rasters (*.tif *.tiff *.vrt *.img *.asc *.hgt *.dem *.nc *.bil);;All files (*)")))
        self.addParameter(advanced(QgsProcessingParameterMultipleLayers(
            self.TEXTURE, self.tr("Texture images (empty = the shipped photos)"), TYPE_FILE,
            optional=True)))
        self.addParameter(QgsProcessingParameterBoolean(self.OVERWRITE, self.tr("Replace a non-empty output folder"),
                                                        defaultValue=False))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT_FOLDER, self.tr("Output folder")))
        self.addOutput(QgsProcessingOutputFile(self.MISSION, self.tr("mission.json")))
        self.addOutput(QgsProcessingOutputVectorLayer(self.GROUND_POINTS, self.tr("Ground points (surveyed)"),
                                                      TYPE_VECTOR_POINT))
        self.addOutput(QgsProcessingOutputNumber("N_POINTS_OUT", self.tr("Ground points")))

    def process(self, parameters, context, progress):
        from ...core.workflows.simulate import simulate

        preset = self.parameterAsString(parameters, self.PRESET, context)
        if preset not in PRESETS:   # an index given on the command line
            try:
                preset = PRESETS[int(preset)]
            except (ValueError, IndexError):
                raise QgsProcessingException(self.tr("PRESET must be one of {}").format(", ".join(PRESETS))) from None
        grade = self.parameterAsString(parameters, self.IMU_GRADE, context) or "navigation"
        if grade not in IMU_GRADES:
            try:
                grade = IMU_GRADES[int(grade)]
            except (ValueError, IndexError):
                raise QgsProcessingException(
                    self.tr("IMU_GRADE must be one of {}").format(", ".join(IMU_GRADES))) from None
        seed = self.parameterAsInt(parameters, self.SEED, context)
        out = self.parameterAsString(parameters, self.OUTPUT_FOLDER, context)
        if not out:
            raise QgsProcessingException(self.tr("No output folder given"))
        options = {"imu_grade": grade}
        for key, name in ((self.GPS_OFFSET, "gps_offset_m"), (self.GPS_DRIFT, "gps_drift_m_s"),
                          (self.GPS_NOISE, "gps_noise_m")):
            v = _vector3(self.parameterAsString(parameters, key, context), key)
            if v is not None:
                options[name] = v
        length = self.parameterAsDouble(parameters, self.STRIP_LENGTH, context)
        if length > 0:
            options["strip_length_m"] = length
        n_strips = self.parameterAsInt(parameters, self.N_STRIPS, context)
        if n_strips > 0:
            options["n_strips"] = n_strips
        n_control = self.parameterAsInt(parameters, self.N_CONTROL, context)
        if n_control >= 0:
            options["n_control"] = n_control
        n_points = self.parameterAsInt(parameters, self.N_POINTS, context)
        if n_points > 0:
            options["n_points"] = n_points
        options["render_images"] = self.parameterAsBool(parameters, self.RENDER_IMAGES, context)
        options["store_trajectory"] = self.parameterAsBool(parameters, self.STORE_TRAJECTORY, context)
        options.update(self._terrain_options(parameters, context))
        overwrite = self.parameterAsBool(parameters, self.OVERWRITE, context)
        progress.info(self.tr("Simulating preset {} (seed {}) into {}").format(preset, seed, out))
        summary = simulate(preset, seed, out, overwrite=overwrite, progress=progress, **options)
        t = summary["timings"]
        progress.info(self.tr("{} strip(s), {} ground points ({} control), {} image measurements; rendered at "
                              "{:.2f} Mpixel/s, total {:.1f} s").format(len(summary["strips"]), summary["n_points"],
                                                                   summary["n_control"], summary["n_measurements"],
                                                                   t.get("render_mpix_s", 0.0), t["total_s"]))
        return {self.OUTPUT_FOLDER: summary["output_folder"], self.MISSION: summary["mission"],
                "N_POINTS_OUT": summary["n_points"],
                self.GROUND_POINTS: csv_points_uri(os.path.join(summary["output_folder"], "ground_points.csv"),
                                                   summary["crs"])}

    def _terrain_options(self, parameters, context):
        """dem_path / texture_paths of the simulator from DEM and TEXTURE (files of the
        user's own; absent = the shipped data)."""
        options = {}
        dem = self.parameterAsFile(parameters, self.DEM, context)
        if dem:
            options["dem_path"] = dem      # read (and checked) by the simulator: errors name the file
        textures = [t for t in self.parameterAsFileList(parameters, self.TEXTURE, context) if t]
        if textures:
            options["texture_paths"] = list(textures)
        return options
