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


def test_loops_mechanize_raw_strips_with_the_chosen_imu_grade(qgis_processing, tmp_path):
    """Raw IMU/GPS only (the paper's set-up): IMU_GRADE is the stochastic model of the
    loop's mechanization, recorded in summary.json and the report; the check points
    come out at the Sagem unit's level."""
    from threeline.core.simulation.simulate import simulate_mission

    sim = simulate_mission("mini", seed=4, output_folder=str(tmp_path / "m"), render_images=False,
                           imu_grade="sagem", store_trajectory=False)
    out = tmp_path / "at"
    result, ok = _run({"MISSION": sim["mission"], "OUTPUT_FOLDER": str(out), "LOOPS": 2,
                       "INS_METHOD": "ekf", "IMU_GRADE": "sagem", "BLUNDER_HANDLING": "none"})
    assert ok
    summ = json.loads((out / "summary.json").read_text())
    assert summ["loop"]["mechanization"] == {"method": "ekf", "imu_grade": "sagem", "warnings": []}
    assert summ["loop"]["loops"] == 2
    assert "IMU stochastic model sagem" in (out / "report.html").read_text()
    # measured 0.32 px; the navigation model on the same data gives 1.23 px
    assert summ["check"]["n"] > 100 and summ["check"]["rmse_image_px"] < 0.6
    # the same data with the navigation-grade model: the summary and the report say
    # that the mechanization's model is too optimistic
    out2 = tmp_path / "at_nav"
    _, ok = _run({"MISSION": sim["mission"], "OUTPUT_FOLDER": str(out2), "LOOPS": 2,
                  "INS_METHOD": "ekf", "IMU_GRADE": "navigation", "BLUNDER_HANDLING": "none"})
    assert ok
    s2 = json.loads((out2 / "summary.json").read_text())
    warned = [w for w in s2["warnings"] if w.startswith("mechanization:")]
    assert warned and any("too optimistic" in w for w in warned), s2["warnings"]
    assert "too optimistic" in (out2 / "report.html").read_text()
    assert not any(w.startswith("mechanization:") for w in summ["warnings"])
    assert s2["check"]["rmse_image_px"] > 2 * summ["check"]["rmse_image_px"]


def test_orientation_fixes_held_by_the_trajectory_sigmas(qgis_processing, tmp_path):
    """FIX_SIGMA_FROM_TRAJECTORY: the EKF trajectory with its sigma columns weights the
    orientation fixes, so the fixes that images do not determine keep the trajectory's
    sigma (tenths of a millidegree for this navigation unit) instead of the 0.05 deg
    default prior."""
    from threeline.core.simulation.simulate import simulate_mission

    sim = simulate_mission("mini", seed=5, output_folder=str(tmp_path / "m"), render_images=False,
                           store_trajectory=False)
    sig = {}
    for flag in (False, True):
        out = tmp_path / f"at_{flag}"
        _, ok = _run({"MISSION": sim["mission"], "OUTPUT_FOLDER": str(out), "LOOPS": 1, "INS_METHOD": "ekf",
                      "ATTITUDE_MODEL": "orientation-fixes", "FIX_INTERVAL_LINES": 200,
                      "FIX_SIGMA_FROM_TRAJECTORY": flag, "BLUNDER_HANDLING": "none"})
        assert ok
        cal = json.loads((out / "calibration.json").read_text())
        of = cal["strips"]["strip01"]["orientation_fixes"]
        sig[flag] = max(max(of[f"{a}_sigma_deg"]) for a in ("roll", "pitch", "heading"))
    assert sig[False] > 0.02                       # end fixes held by the 0.05 deg prior
    assert sig[True] < 0.01, sig
