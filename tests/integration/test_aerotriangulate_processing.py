"""threeline:aerotriangulate run in-process on the sample mission (static enum strings)."""
import json

import pytest

pytestmark = pytest.mark.qgis


def _run(params):
    from qgis.core import QgsApplication, QgsProcessingContext, QgsProcessingFeedback

    from threeline.processing.algorithms.aerotriangulate import AerotriangulateAlgorithm

    registered = QgsApplication.processingRegistry().algorithmById("threeline:aerotriangulate")
    if registered is not None:
        import processing
        return processing.run("threeline:aerotriangulate", params), True
    alg = AerotriangulateAlgorithm()
    alg.initAlgorithm()
    ok_params, msg = alg.checkParameterValues(params, QgsProcessingContext())
    assert ok_params, msg
    feedback = QgsProcessingFeedback()
    result, ok = alg.run(params, QgsProcessingContext(), feedback)
    return result, ok


def test_aerotriangulate_writes_the_spec_outputs(qgis_processing, good_mission, tmp_path):
    out = tmp_path / "at"
    result, ok = _run({"MISSION": str(good_mission.parent), "OUTPUT_FOLDER": str(out),
                       "ATTITUDE_MODEL": "offset-drift", "BLUNDER_HANDLING": "data-snooping",
                       "SELF_CALIBRATION": "none"})
    assert ok
    for name in ("calibration.json", "points.csv", "residuals.gpkg", "summary.json", "report.html"):
        assert (out / name).is_file(), name
    summ = json.loads((out / "summary.json").read_text())
    assert summ["converged"] and summ["sigma0"] == pytest.approx(result["SIGMA0"])
