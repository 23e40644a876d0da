"""threeline:mechanize (processing/algorithms/mechanize.py) run in-process on the sample
mission; through processing.run once the provider registers it."""

import json

import numpy as np
import pytest

pytestmark = pytest.mark.qgis


def _run_direct(params):
    from qgis.core import QgsProcessingContext, QgsProcessingFeedback

    from threeline.processing.algorithms.mechanize import MechanizeAlgorithm

    alg = MechanizeAlgorithm().create()
    ctx, fb = QgsProcessingContext(), QgsProcessingFeedback()
    ok, msg = alg.checkParameterValues(params, ctx)
    assert ok, msg
    res, ok = alg.run(params, ctx, fb)
    return res, ok


@pytest.mark.parametrize("method", ["ekf", "reset"])
def test_mechanize_sample_mission(qgis_app, good_mission, tmp_path, method):
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.trajectory_io import read_sbet, read_trajectory_csv

    out = tmp_path / "mech"
    res, ok = _run_direct({"MISSION": str(good_mission.parent), "METHOD": method,
                           "OUTPUT_FOLDER": str(out)})
    assert ok and res["N_STRIPS"] == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == method and "strip01" in summary["strips"]
    tr = read_trajectory_csv(out / "strip01" / "trajectory.csv")
    sb = read_sbet(out / "strip01" / "trajectory.out")
    assert np.allclose(sb.lat, tr.lat, atol=1e-11) and len(sb.time) == len(tr.time)
    truth = load_mission(good_mission).trajectory("strip01")
    # the sample mission's exact IMU and 5 cm GPS: the IMU centre at the cm level
    from threeline.core.geodesy.ellipsoid import geodetic_to_ecef
    t = truth.time[(truth.time >= tr.time[0]) & (truth.time <= tr.time[-1])]
    i = np.searchsorted(tr.time, t)
    ok_i = np.abs(tr.time[np.clip(i, 0, len(tr.time) - 1)] - t) < 1e-6
    i = i[ok_i]
    j = np.flatnonzero((truth.time >= tr.time[0]) & (truth.time <= tr.time[-1]))[ok_i]
    d = geodetic_to_ecef(tr.lat[i], tr.lon[i], tr.h[i]) - geodetic_to_ecef(truth.lat[j], truth.lon[j], truth.h[j])
    assert np.sqrt(np.mean(np.sum(d ** 2, axis=1))) < (0.05 if method == "ekf" else 0.2)
    files = {p.name for p in (out / "strip01").iterdir()}
    assert {"trajectory.csv", "trajectory.out", "exterior_orientation.csv"} <= files
    if method == "ekf":
        assert "sigma_heading" in tr.sigmas and "sensor_errors.csv" in files


def test_bad_calibration_path_is_rejected(qgis_app, good_mission, tmp_path):
    from qgis.core import QgsProcessingContext

    from threeline.processing.algorithms.mechanize import MechanizeAlgorithm

    alg = MechanizeAlgorithm().create()
    ok, msg = alg.checkParameterValues({"MISSION": str(good_mission), "METHOD": "ekf",
                                        "OUTPUT_FOLDER": str(tmp_path),
                                        "CALIBRATION": str(tmp_path / "nope.json")},
                                       QgsProcessingContext())
    assert not ok and "CALIBRATION" in msg
