"""threeline:intersect -- 3-D points from measurements in rectified (or original) images."""

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from ..compat import advanced, FILE, FOLDER, TYPE_VECTOR_POINT
from ..layer_outputs import csv_points_uri
from .base import (
    CALIBRATION_FILTER, imu_grade_parameter, IMU_GRADES, MISSION_FILTER, resolve_mission_path, ThreeLineAlgorithm,
)


class IntersectAlgorithm(ThreeLineAlgorithm):
    MISSION = "MISSION"
    CALIBRATION = "CALIBRATION"
    MEASUREMENTS = "MEASUREMENTS"
    TRAJECTORIES = "TRAJECTORIES"
    IMU_GRADE = "IMU_GRADE"
    OUTPUT = "OUTPUT"
    POINTS_LAYER = "POINTS_LAYER"
    RESIDUALS = "RESIDUALS"
    N_POINTS = "N_POINTS"
    N_LEFT_OUT = "N_LEFT_OUT"
    N_REJECTED = "N_REJECTED"

    NAME = "intersect"
    DISPLAY_NAME = "Point determination (intersection)"
    GROUP = "Products"
    GROUP_ID = "products"
    HELP = (
        "3-D points from points measured in rectified images (reference paper, section 4.2): "
        "each measurement, a point (x, y, h) on its rectified image's plane in the mission "
        "CRS, is brought back into its original strip by the scan-line search, and the rays "
        "of each point id are intersected by weighted least squares in image space. Points "
        "with 3 or more rays get a blunder test (normalized residuals, critical value 3.29): "
        "the worst ray is rejected and the point re-intersected.\n\n"
        "Mission (MISSION): the mission.json (on the command line also its folder).\n"
        "Calibration (CALIBRATION): the adjustment's calibration.json (on the command line "
        "also the adjustment output folder; or a simulated mission's truth/calibration.json);"
        " empty = direct georeferencing with the strips' a priori values.\n"
        "Measurements (MEASUREMENTS): rectified_measurements.csv "
        "(id,strip,channel,x,y,h[,sigma_m]) or measurements.csv "
        "(id,strip,channel,line,sample[,sigma_px]), told apart by the header; without sigma_m"
        " a plane point is weighted as 0.3 px of the original strip.\n"
        "Trajectories (TRAJECTORIES): the output folder of Mechanize GPS/INS for strips given"
        " as raw IMU/GPS only (without it they are mechanized here, EKF with the stochastic "
        "model of IMU grade for strips mechanized here, IMU_GRADE, an advanced parameter).\n"
        "Intersected points (OUTPUT): CSV id,x,y,z,sigma_x,sigma_y,sigma_z,rays,rmse_px in "
        "the mission CRS (sigmas propagated from the measurement sigmas, not scaled by the "
        "residuals; rmse_px: RMS of the ray residuals in original strip pixels).\n"
        "Ray residuals (RESIDUALS, optional): one row per ray: "
        "id,strip,channel,line,sample,residual_line_px,residual_sample_px,rejected,w_line,w_sample.\n\n"
        "Ids with fewer than 2 usable rays, double images (scan lines folding back) and "
        "rejected rays are warnings in the log."
    )

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile(
            self.MISSION, self.tr("Mission (mission.json)"),
            behavior=FILE, fileFilter=MISSION_FILTER))
        self.addParameter(QgsProcessingParameterFile(
            self.CALIBRATION, self.tr("Calibration (calibration.json; empty: direct georeferencing)"),
            behavior=FILE, fileFilter=CALIBRATION_FILTER, optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.MEASUREMENTS, self.tr("Measurements (rectified_measurements.csv or measurements.csv)"),
            behavior=FILE, fileFilter=self.tr("CSV files (*.csv)")))
        self.addParameter(QgsProcessingParameterFile(
            self.TRAJECTORIES, self.tr("Trajectories (threeline:mechanize output folder, optional)"),
            behavior=FOLDER, optional=True))
        self.addParameter(advanced(imu_grade_parameter(self.IMU_GRADE,
                                              self.tr("IMU grade for strips mechanized here (stochastic model)"))))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, self.tr("Intersected points"), fileFilter=self.tr("CSV files (*.csv)")))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.RESIDUALS, self.tr("Ray residuals"), fileFilter=self.tr("CSV files (*.csv)"),
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.N_POINTS, self.tr("Number of points")))
        self.addOutput(QgsProcessingOutputVectorLayer(self.POINTS_LAYER, self.tr("Intersected points (layer)"),
                                                      TYPE_VECTOR_POINT))
        self.addOutput(QgsProcessingOutputNumber(self.N_LEFT_OUT, self.tr("Number of ids left out")))
        self.addOutput(QgsProcessingOutputNumber(self.N_REJECTED, self.tr("Number of rejected rays")))

    def process(self, parameters, context, progress):
        from ...core.products.intersect import run_intersect

        mission = resolve_mission_path(self.parameterAsFile(parameters, self.MISSION, context))
        calibration = self.calibration_value(parameters, context)
        measurements = self.parameterAsFile(parameters, self.MEASUREMENTS, context)
        output = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        residuals = self.parameterAsFileOutput(parameters, self.RESIDUALS, context) or None
        progress.info(self.tr("Intersecting {} ({})").format(
            measurements, self.tr("direct georeferencing") if not calibration else calibration))
        summary = run_intersect(
            mission, calibration, measurements, output, residuals=residuals,
            trajectories=self.parameterAsFile(parameters, self.TRAJECTORIES, context) or None,
            ins_grade=self.enum_value(parameters, self.IMU_GRADE, IMU_GRADES, context), progress=progress)
        progress.info(self.tr("{} points from {} rays ({} input); {} ids left out, {} rays rejected").format(
            summary["points"], summary["rays"], summary["input"], len(summary["left_out"]),
            len(summary["rejected_rays"])))
        return {self.OUTPUT: output, self.RESIDUALS: residuals, self.N_POINTS: summary["points"],
                self.N_LEFT_OUT: len(summary["left_out"]), self.N_REJECTED: len(summary["rejected_rays"]),
                self.POINTS_LAYER: csv_points_uri(output, summary["crs"])}
