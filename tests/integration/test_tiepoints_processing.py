"""threeline:tiepoints (TiePointsAlgorithm) run in-process on a small rendered mission."""
import os
import sys

import pytest
from qgis.core import QgsProcessingContext, QgsProcessingFeedback

pytestmark = pytest.mark.qgis

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))


def test_tiepoints_algorithm_writes_measurements_layer_and_coverage(qgis_processing, tmp_path):
    from matching_synth import write_rendered_mission

    from threeline.core.io.measurements_io import read_measurements
    from threeline.processing.algorithms.tiepoints import TiePointsAlgorithm

    path, truth, surface = write_rendered_mission(tmp_path / "m", noise=1.0, n_lines=700)
    alg = TiePointsAlgorithm()
    alg.initAlgorithm()
    out = tmp_path / "out" / "measurements.csv"
    params = {"MISSION": str(os.path.dirname(path)), "OUTPUT": str(out), "DENSITY": 128,
              "SIGNALIZED": False, "POINTS": str(tmp_path / "out" / "tie_points.gpkg"),
              "COVERAGE": str(tmp_path / "out" / "coverage")}
    context = QgsProcessingContext()
    feedback = QgsProcessingFeedback()
    ok, msg = alg.checkParameterValues(params, context)
    assert ok, msg
    params["MISSION"] = path
    result, success = alg.run(params, context, feedback)
    assert success, result
    assert result["N_TIE_POINTS"] > 10
    m = read_measurements(str(out))
    assert set(m.source) == {"tie"} and len(set(m.ids)) == result["N_TIE_POINTS"]
    assert os.path.exists(tmp_path / "out" / "tie_points.gpkg")
    assert os.path.exists(tmp_path / "out" / "coverage" / "coverage_strip01.png")
    assert feedback.progress() == pytest.approx(100.0)
