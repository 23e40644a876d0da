"""The mechanize workflow (core/workflows/mechanize.py; files of core/ins/mission_run.py) on
the sample mission: files per docs/formats.md
section 5, readable by core/io, consistent with the sample's truth; calibration fed back."""
import json

import numpy as np

from threeline.core.geometry.calibration import Calibration, StripCorrection
from threeline.core.geodesy.ellipsoid import geodetic_to_ecef
from threeline.core.workflows.mechanize import mechanize as mechanize_mission
from threeline.core.io.calibration_io import write_calibration
from threeline.core.io.csv_table import read_csv
from threeline.core.io.mission_io import load_mission
from threeline.core.io.sample_mission import write_sample_mission
from threeline.core.io.trajectory_io import read_sbet, read_trajectory_csv


def _pos_rms(tr, truth):
    i = np.searchsorted(tr.time, truth.time)
    ok = (i < len(tr.time)) & (np.abs(tr.time[np.minimum(i, len(tr.time) - 1)] - truth.time) < 1e-6)
    a = geodetic_to_ecef(tr.lat[i[ok]], tr.lon[i[ok]], tr.h[i[ok]])
    b = geodetic_to_ecef(truth.lat[ok], truth.lon[ok], truth.h[ok])
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def test_mechanize_mission_outputs(tmp_path):
    m = write_sample_mission(tmp_path / "mission")
    out = tmp_path / "out"
    summary = mechanize_mission(m, out, "ekf", alignment="level")
    assert json.loads((out / "summary.json").read_text())["strips"]["strip01"]["n_rejected"] == 0
    tr = read_trajectory_csv(out / "strip01" / "trajectory.csv")
    sb = read_sbet(out / "strip01" / "trajectory.out")
    assert len(sb.time) == len(tr.time) and np.allclose(sb.h, tr.h, atol=1e-6)
    assert {"sigma_n", "sigma_heading", "sigma_v_d"} <= set(tr.sigmas)
    truth = load_mission(m).trajectory("strip01")
    assert _pos_rms(tr, truth) < 0.03            # 5 cm GPS, exact 100 Hz IMU
    eo = read_csv(out / "strip01" / "exterior_orientation.csv", required=("line", "x_m", "omega"))
    assert len(eo["line"]) == 800 and summary["strips"]["strip01"]["scan_lines"] == 800
    se = read_csv(out / "strip01" / "sensor_errors.csv", required=("time", "gyro_bias_x_deg_h"))
    assert np.all(np.abs(se["gyro_bias_x_deg_h"]) < 0.1)


def test_calibration_lever_arm_and_terms_are_used(tmp_path):
    m = write_sample_mission(tmp_path / "mission")
    # a wrong lever arm in the calibration must show in the positions (the antenna
    # is 1.2 m above the IMU: claiming 0 moves the IMU centre up by about 1.2 m)
    cal = Calibration(lever_arm_gps=np.zeros(3), lever_arm_camera=np.array([0.0, 0.0, -0.25]),
                      strips={"strip01": StripCorrection(t_ref=302480.0, ins={
                          "r0": 0.0, "p0": 0.0, "h0": np.radians(0.5), "r1": 0.0, "p1": 0.0, "h1": 0.0})})
    cp = write_calibration(tmp_path / "cal" / "calibration.json", cal)
    out = tmp_path / "out"
    mechanize_mission(m, out, "reset", calibration=cp)
    tr = read_trajectory_csv(out / "strip01" / "trajectory.csv")
    truth = load_mission(m).trajectory("strip01")
    dh = np.interp(truth.time, tr.time, tr.h) - truth.h
    inside = (truth.time > tr.time[0]) & (truth.time < tr.time[-1])
    assert abs(np.median(dh[inside]) - 1.2) < 0.1
    s = json.loads((out / "summary.json").read_text())
    assert s["strips"]["strip01"]["alignment"] == "paper+corrections"


def test_exterior_orientation_carries_the_fed_terms_once(tmp_path):
    """The mechanized trajectory carries the calibration's INS terms already: the scan-line
    camera attitude of a calibration with h0 = 0.5 deg turns by 0.5 deg about the
    vertical against the same calibration without INS terms (formerly 1.0 deg, the terms
    applied a second time by the sensor model), in both methods."""
    from threeline.core.geometry.rotations import opk_to_matrix, rotation_angle
    m = write_sample_mission(tmp_path / "mission")
    h0 = np.radians(0.5)
    kw = dict(lever_arm_gps=np.array([0.0, 0.0, -1.2]), lever_arm_camera=np.array([0.0, 0.0, -0.25]))
    for method in ("reset", "ekf"):
        R = {}
        for tag, ins in (("zero", 0.0), ("h0", h0)):
            cal = Calibration(**kw, strips={"strip01": StripCorrection(t_ref=302480.0, ins={
                "r0": 0.0, "p0": 0.0, "h0": ins, "r1": 0.0, "p1": 0.0, "h1": 0.0})})
            cp = write_calibration(tmp_path / f"cal_{method}_{tag}" / "calibration.json", cal)
            out = tmp_path / f"out_{method}_{tag}"
            mechanize_mission(m, out, method, calibration=cp)
            eo = read_csv(out / "strip01" / "exterior_orientation.csv", required=("line", "omega", "phi", "kappa"))
            R[tag] = opk_to_matrix(*np.radians([eo["omega"], eo["phi"], eo["kappa"]]))
        ang = rotation_angle(R["zero"], R["h0"])
        assert np.max(np.abs(ang - h0)) < np.radians(0.01), method
