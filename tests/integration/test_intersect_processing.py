"""threeline:intersect through processing.run (in-process) and qgis_process.bin on the
sample mission (direct georeferencing reproduces its exact measurements)."""
import json
import subprocess

import numpy as np
import pytest

pytestmark = pytest.mark.qgis

QGIS_PROCESS = "/usr/bin/qgis_process.bin"


def _rectified(mission_json, path, height=1000.0):
    """The sample mission's measurements as plane points of h = height (the ground)."""
    from threeline.core.ins.orientation import strip_models
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.rectified_measurements_io import write_rectified_measurements
    from threeline.core.simulation.measurements import rectified_measurements

    m = load_mission(mission_json)
    rect, hit = rectified_measurements(strip_models(m), m.mission_crs(), m.measurements, height)
    assert hit.all()
    write_rectified_measurements(path, rect)
    return m


def _check_points(mission, path, n_expected=21):
    from threeline.core.io.intersected_points_io import read_intersected_points

    pts = read_intersected_points(path)
    assert len(pts) == n_expected                          # 15 ground points and 6 tie points
    gp = mission.ground_points
    idx = {p: k for k, p in enumerate(gp.ids)}
    k = [i for i, p in enumerate(pts.ids) if p in idx]
    assert len(k) == 15
    err = pts.xyz[k] - gp.xyz[[idx[p] for p in pts.ids[k]]]
    assert np.max(np.abs(err)) < 0.01
    assert np.all(pts.sigma > 0) and np.all(pts.rays[k] == 3) and np.all(pts.rays >= 2)
    return pts


def test_processing_run_rectified_and_pixel_input(threeline_provider, good_mission, tmp_path):
    import processing
    from qgis.core import QgsVectorLayer

    mission = _rectified(good_mission, tmp_path / "rectified_measurements.csv")
    out = tmp_path / "points.csv"
    res = processing.run("threeline:intersect", {
        "MISSION": str(good_mission.parent), "CALIBRATION": "",
        "MEASUREMENTS": str(tmp_path / "rectified_measurements.csv"), "OUTPUT": str(out),
        "RESIDUALS": str(tmp_path / "residuals.csv")})
    assert res["N_POINTS"] == 21 and res["N_LEFT_OUT"] == 0 and res["N_REJECTED"] == 0
    a = _check_points(mission, out)
    assert (tmp_path / "residuals.csv").read_text().count("\n") == 1 + len(mission.measurements)
    # QGIS's delimited-text provider opens the output as it is
    uri = f"file://{out}?delimiter=,&xField=x&yField=y&crs=EPSG:32611"
    layer = QgsVectorLayer(uri, "points", "delimitedtext")
    assert layer.isValid() and layer.featureCount() == 21
    # the mission's own measurements.csv (original pixels) gives the same points
    out2 = tmp_path / "points_px.csv"
    processing.run("threeline:intersect", {"MISSION": str(good_mission), "MEASUREMENTS":
                                           str(good_mission.parent / "measurements.csv"), "OUTPUT": str(out2)})
    b = _check_points(mission, out2)
    assert np.max(np.abs(a.xyz - b.xyz)) < 1e-4
    # CALIBRATION as a folder holding a calibration.json (here: the a priori values)
    from threeline.core.geometry.calibration import Calibration
    from threeline.core.io.calibration_io import write_calibration

    s = mission.strips[0]
    (tmp_path / "cal").mkdir()
    write_calibration(tmp_path / "cal" / "calibration.json",
                      Calibration(s.boresight, s.lever_arm_camera, s.lever_arm_gps))
    out3 = tmp_path / "points_cal.csv"
    res = processing.run("threeline:intersect", {"MISSION": str(good_mission), "CALIBRATION": str(tmp_path / "cal"),
                                                 "MEASUREMENTS": str(good_mission.parent / "measurements.csv"),
                                                 "OUTPUT": str(out3)})
    assert np.max(np.abs(_check_points(mission, out3).xyz - b.xyz)) < 1e-6


def test_processing_run_names_the_bad_row(threeline_provider, good_mission, tmp_path):
    import processing
    from qgis.core import QgsProcessingException

    bad = tmp_path / "r.csv"
    bad.write_text("id,strip,channel,x,y,h\nA,strip01,nadir,1,2,3\nB,strip01,nadir,1,zz,3\n")
    with pytest.raises(QgsProcessingException, match=r"r\.csv, line 3, column 'y'"):
        processing.run("threeline:intersect", {"MISSION": str(good_mission), "MEASUREMENTS": str(bad),
                                               "OUTPUT": str(tmp_path / "p.csv")})
    assert not (tmp_path / "p.csv").exists()


@pytest.mark.slow
def test_qgis_process_run(qgis_process_env, good_mission, tmp_path):
    mission = _rectified(good_mission, tmp_path / "rectified_measurements.csv")
    out = tmp_path / "points.csv"
    proc = subprocess.run([QGIS_PROCESS, "--json", "run", "threeline:intersect", "--",
                           f"MISSION={good_mission.parent}", f"MEASUREMENTS={tmp_path / 'rectified_measurements.csv'}",
                           f"OUTPUT={out}", f"RESIDUALS={tmp_path / 'residuals.csv'}"],
                          env=qgis_process_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["results"]["N_POINTS"] == 21
    _check_points(mission, out)
