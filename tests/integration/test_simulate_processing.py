"""threeline:simulatemission through processing.run (in-process), then validated."""

import json
import os

import pytest
from qgis.core import QgsApplication, QgsProcessingException, QgsProcessingFeedback

pytestmark = pytest.mark.qgis

ALG = "threeline:simulatemission"


def _alg(threeline_provider):
    """The registered algorithm, or (until the lead registers it in provider.py) an
    instance of the class, which processing.run accepts as well."""
    if QgsApplication.processingRegistry().algorithmById(ALG) is not None:
        return ALG
    from threeline.processing.algorithms.simulate_mission import SimulateMissionAlgorithm

    alg = SimulateMissionAlgorithm()
    alg.initAlgorithm()
    return alg


SMALL = {"PRESET": "mini", "SEED": 5, "STRIP_LENGTH": 2700.0, "N_CONTROL": 4, "N_POINTS": 30,
         "IMU_GRADE": "tactical", "GPS_OFFSET": "0.1,-0.2,0.3", "GPS_DRIFT": "", "GPS_NOISE": "0.03"}


def test_simulate_then_validate(threeline_provider, tmp_path):
    import processing

    out = tmp_path / "sim"
    params = dict(SMALL, OUTPUT_FOLDER=str(out))
    result = processing.run(_alg(threeline_provider), params)
    assert result["OUTPUT_FOLDER"] == str(out)
    assert os.path.isfile(result["MISSION"])
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    p = sim["parameters"]
    assert p["imu_grade"] == "tactical" and p["gps_offset_m"] == [0.1, -0.2, 0.3]
    assert p["gps_noise_m"] == [0.03, 0.03, 0.03] and p["n_control"] == 4 and p["n_lines"] == 900
    assert result["N_POINTS_OUT"] > 10
    report = tmp_path / "report.json"
    v = processing.run("threeline:validatemission", {"MISSION": str(out), "OUTPUT": str(report)})
    assert v["OK"] is True


def test_geometry_only_raw_imu_gps(threeline_provider, tmp_path):
    """RENDER_IMAGES=false, STORE_TRAJECTORY=false: the paper's set-up in seconds; the
    strips carry raw IMU/GPS only and the mission is still valid."""
    import processing

    out = tmp_path / "geo"
    result = processing.run(_alg(threeline_provider), dict(SMALL, OUTPUT_FOLDER=str(out), RENDER_IMAGES=False,
                                                           STORE_TRAJECTORY=False))
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    assert sim["parameters"]["render_images"] is False and sim["parameters"]["store_trajectory"] is False
    strip = json.loads((out / "strips" / "strip01" / "strip.json").read_text(encoding="utf-8"))
    assert "trajectory" not in strip and strip.get("imu") and strip.get("gps")
    assert not (out / "strips" / "strip01" / "trajectory.csv").exists()
    v = processing.run("threeline:validatemission", {"MISSION": result["MISSION"],
                                                     "OUTPUT": str(tmp_path / "report.json")})
    assert v["OK"] is True


def test_enum_index_and_bad_values(threeline_provider, tmp_path):
    import processing

    with pytest.raises(QgsProcessingException):
        processing.run(_alg(threeline_provider), dict(SMALL, GPS_OFFSET="1,2", OUTPUT_FOLDER=str(tmp_path / "x")))
    assert not (tmp_path / "x").exists() or not os.listdir(tmp_path / "x")


def test_cancel_leaves_no_output(threeline_provider, tmp_path):
    import processing

    class CancelSoon(QgsProcessingFeedback):
        def setProgress(self, p):  # noqa: N802
            super().setProgress(p)
            if p > 10:
                self.cancel()

    out = tmp_path / "canceled"
    with pytest.raises(QgsProcessingException, match="cancel"):
        processing.run(_alg(threeline_provider), dict(SMALL, OUTPUT_FOLDER=str(out)), feedback=CancelSoon())
    assert not out.exists() or not os.listdir(out)
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]
