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


def test_more_measurements_are_added_without_touching_the_mission(qgis_processing, good_mission, tmp_path):
    """MEASUREMENTS (e.g. the tie points of threeline:tiepoints) join the mission's own."""
    from threeline.core.io.measurements_io import read_measurements, write_measurements

    base = {"MISSION": str(good_mission), "ATTITUDE_MODEL": "offset-drift", "BLUNDER_HANDLING": "none",
            "SELF_CALIBRATION": "none"}
    _run(dict(base, OUTPUT_FOLDER=str(tmp_path / "a")))
    mission_json = good_mission if good_mission.name == "mission.json" else good_mission / "mission.json"
    before = mission_json.read_bytes()
    doc = json.loads(before)
    m = read_measurements(mission_json.parent / doc["measurements"][0])
    # the same observations again under new ids: twice the image observations, same solution
    m.ids = [f"X{i}" for i in m.ids]
    extra = tmp_path / "extra.csv"
    write_measurements(extra, m)
    _run(dict(base, OUTPUT_FOLDER=str(tmp_path / "b"), MEASUREMENTS=[str(extra)]))
    sa = json.loads((tmp_path / "a" / "summary.json").read_text())
    sb = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert sb["observations"] > sa["observations"]
    assert mission_json.read_bytes() == before
