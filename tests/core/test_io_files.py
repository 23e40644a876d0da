"""Readers/writers of every docs/formats.md, section 5 file: round trips and precise errors."""
import json
import os

from pathlib import Path

import numpy as np
import pytest

from threeline.core.geometry.calibration import Calibration, StripCorrection
from threeline.core.geometry.camera import Camera, Channel, Distortion
from threeline.core.io.calibration_io import read_calibration, write_calibration
from threeline.core.io.camera_io import read_camera, write_camera
from threeline.core.io.errors import MissionFileError
from threeline.core.io.gps_io import GpsRecord, read_gps, write_gps
from threeline.core.io.ground_points_io import GroundPoints, read_ground_points, write_ground_points
from threeline.core.io.imu_io import ImuRecord, read_imu, write_imu
from threeline.core.io.measurements_io import Measurements, read_measurements, write_measurements
from threeline.core.io.strip_io import read_strip, write_strip
from threeline.core.io.trajectory_io import (read_sbet, read_trajectory, read_trajectory_csv,
                                             wander_to_ned, write_sbet, write_trajectory_csv)
from threeline.core.geometry.trajectory import Trajectory


def w(tmp_path, name, text):
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text, encoding="utf-8")
    return str(p)


# camera ------------------------------------------------------------------------------
def make_camera(table=False):
    t = None
    if table:
        t = np.column_stack([np.linspace(0.01, -0.01, 5), -0.02 + 0.01 * np.arange(5)])
    ch = {"forward": Channel("forward", 5, 37.305, -0.02, 0.01, t),
          "nadir": Channel("nadir", 5, 0.0, -0.02, 0.01),
          "backward": Channel("backward", 5, -37.305, -0.02, 0.01)}
    return Camera("test cam", 80.0, (0.001, -0.002), 0.01, ch, Distortion(k1=1e-5, p2=-2e-7))


def test_camera_round_trip_with_table(tmp_path):
    cam = make_camera(table=True)
    p = write_camera(str(tmp_path / "camera.json"), cam)
    assert os.path.exists(tmp_path / "camera_forward_detectors.csv")
    back = read_camera(p)
    assert back.name == cam.name and back.focal_length_mm == 80.0
    assert back.principal_point_mm == cam.principal_point_mm
    assert back.distortion == cam.distortion
    assert list(back.channels) == ["forward", "nadir", "backward"]
    np.testing.assert_array_equal(back.channels["forward"].table, cam.channels["forward"].table)
    assert back.channels["nadir"].table is None
    assert back.channels["backward"].x_mm == -37.305


def cam_json(**over):
    d = {"format": "threeline-camera/1", "name": "c", "focal_length_mm": 80.0,
         "principal_point_mm": [0.0, 0.0], "pixel_size_mm": 0.01,
         "channels": [{"name": "nadir", "detectors": 4, "x_mm": 0.0, "y_first_mm": -0.015,
                       "y_step_mm": 0.01}]}
    d.update(over)
    return json.dumps(d, indent=2)


@pytest.mark.parametrize("over,key,msg", [
    ({"format": "threeline-camera/2"}, "format", "is not 'threeline-camera/1'"),
    ({"focal_length_mm": -80}, "focal_length_mm", "must be positive"),
    ({"focal_length_mm": "80"}, "focal_length_mm", "is not a number"),
])
def test_camera_errors(tmp_path, over, key, msg):
    p = w(tmp_path, "camera.json", cam_json(**over))
    with pytest.raises(MissionFileError) as e:
        read_camera(p)
    assert msg in str(e.value) and e.value.column == key
    text = Path(p).read_text().splitlines()
    assert f'"{key}"' in text[e.value.line - 1]


def test_camera_detector_errors(tmp_path):
    d = json.loads(cam_json())
    d["channels"][0]["detectors"] = 0
    p = w(tmp_path, "camera.json", json.dumps(d, indent=2))
    with pytest.raises(MissionFileError) as e:
        read_camera(p)
    assert e.value.column == "channels.0.detectors" and "positive integer" in e.value.message
    assert '"detectors"' in Path(p).read_text().splitlines()[e.value.line - 1]
    d["channels"][0]["detectors"] = 4
    d["channels"][0]["detector_table"] = "t.csv"
    p = w(tmp_path, "camera.json", json.dumps(d))
    w(tmp_path, "t.csv", "detector,x_mm,y_mm\n0,0,-0.015\n1,0,-0.005\n1,0,0.005\n3,0,0.015\n")
    with pytest.raises(MissionFileError) as e:
        read_camera(p)
    assert e.value.file.endswith("t.csv") and e.value.line == 4 and "repeated" in e.value.message
    with pytest.raises(MissionFileError, match="invalid JSON"):
        read_camera(w(tmp_path, "bad.json", '{"format": "threeline-camera/1",\n "x": }'))


# strip -------------------------------------------------------------------------------
def test_strip_read_resolves_paths_and_converts(tmp_path):
    p = w(tmp_path, "s1/strip.json", json.dumps({
        "format": "threeline-strip/1", "name": "strip01", "camera": "../camera.json",
        "images": {"nadir": "nadir.tif", "forward": "img/f.tif"},
        "line_times": {"t0": 302400.0, "dt": 0.003571}, "imu": "imu.csv", "gps": "gps.csv",
        "lever_arm_camera_m": [0.0, 0.0, -0.25], "lever_arm_gps_m": [0.1, 0.0, -1.2],
        "boresight_deg": [0.5, -0.25, 90.0], "future_key": {"a": 1}}))
    s = read_strip(p)
    assert s.camera_path == str(tmp_path / "camera.json")
    assert s.images["forward"] == str(tmp_path / "s1" / "img" / "f.tif")
    assert s.trajectory_path is None and s.imu_path == str(tmp_path / "s1" / "imu.csv")
    np.testing.assert_allclose(s.boresight, np.radians([0.5, -0.25, 90.0]))
    assert s.line_times.time(2) == pytest.approx(302400.0 + 2 * 0.003571)
    assert s.extra == {"future_key": {"a": 1}}
    out = write_strip(str(tmp_path / "copy" / "strip.json"), s)
    s2 = read_strip(out)
    assert s2.images == s.images and s2.camera_path == s.camera_path
    np.testing.assert_allclose(s2.boresight, s.boresight, rtol=1e-15)
    assert s2.extra == s.extra


def test_strip_line_time_table_and_errors(tmp_path):
    w(tmp_path, "lt.csv", "# lines\nline,time\n0,10.0\n1,10.1\n2,10.1\n")
    p = w(tmp_path, "strip.json", json.dumps({
        "format": "threeline-strip/1", "name": "s", "images": {"nadir": "n.tif"},
        "line_times": "lt.csv", "trajectory": "t.out"}))
    with pytest.raises(MissionFileError) as e:
        read_strip(p)
    assert e.value.file.endswith("lt.csv") and e.value.line == 5 and e.value.column == "time"
    w(tmp_path, "lt.csv", "line,time\n0,10.0\n1,10.1\n2,10.2\n")
    s = read_strip(p)
    assert not s.line_times.is_regular and s.trajectory_is_sbet
    s2 = read_strip(write_strip(str(tmp_path / "o" / "strip.json"), s))
    np.testing.assert_array_equal(s2.line_times.table_times, [10.0, 10.1, 10.2])
    p = w(tmp_path, "strip2.json", json.dumps({
        "format": "threeline-strip/1", "name": "s", "images": {"nadir": "n.tif"},
        "line_times": {"t0": 1.0, "dt": 0.1}, "imu": "imu.csv"}))
    with pytest.raises(MissionFileError, match="needs 'imu' and 'gps', or a 'trajectory'"):
        read_strip(p)


# imu ---------------------------------------------------------------------------------
def imu_record(kind="increments", n=50, dt=0.01):
    t = 1000.0 + dt * np.arange(n)
    g = np.tile([1e-4, -2e-4, 3e-4], (n, 1))
    a = np.tile([0.1, 0.0, -9.8], (n, 1))
    if kind == "increments":
        g, a = g * dt, a * dt
    return ImuRecord(t, g, a, kind)


@pytest.mark.parametrize("kind", ["increments", "rates"])
def test_imu_round_trip(tmp_path, kind):
    rec = imu_record(kind)
    p = str(tmp_path / "imu.csv")
    write_imu(p, rec)
    problems = []
    back = read_imu(p, problems)
    assert back.kind == kind and problems == []
    np.testing.assert_array_equal(back.time, rec.time)
    np.testing.assert_array_equal(back.gyro, rec.gyro)
    np.testing.assert_array_equal(back.accel, rec.accel)


def test_imu_unsorted_and_duplicate_times(tmp_path):
    text = ("# imu\ntime,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z\n"
            "1.00,0,0,0,0,0,0\n1.01,0,0,0,0,0,-0.098\n1.02,0,0,0,0,0,-0.098\n")
    p = w(tmp_path, "imu.csv", text + "1.02,0,0,0,0,0,-0.098\n")
    with pytest.raises(MissionFileError) as e:
        read_imu(p)
    assert (e.value.line, e.value.column) == (6, "time") and "duplicate time" in e.value.message
    p = w(tmp_path, "imu.csv", text + "1.015,0,0,0,0,0,-0.098\n")
    with pytest.raises(MissionFileError) as e:
        read_imu(p)
    assert e.value.line == 6 and "sorted" in e.value.message


def test_imu_nan_and_form_errors(tmp_path):
    p = w(tmp_path, "imu.csv", "time,wx,wy,wz,fx,fy,fz\n1,0,0,0,0,0,-9.8\n2,0,NaN,0,0,0,-9.8\n")
    with pytest.raises(MissionFileError) as e:
        read_imu(p)
    assert str(e.value) == "imu.csv, line 3, column 'wy': value 'NaN' is not a finite number"
    p = w(tmp_path, "imu.csv", "time,gx,gy,gz\n1,0,0,0\n")
    with pytest.raises(MissionFileError, match="not an IMU file"):
        read_imu(p)


def test_imu_deg_per_s_and_gap_detected(tmp_path):
    rec = imu_record("rates", n=100)
    rec.gyro[:, 2] = 15.0                       # 15 "rad/s": deg/s given as rad/s
    rec.time[60:] += 1.0                        # a 1 s gap at 100 Hz
    p = str(tmp_path / "imu.csv")
    write_imu(p, rec)
    Path(p).write_text("# c1\n" + Path(p).read_text())    # the readers keep comment lines
    problems = []
    read_imu(p, problems)
    sev = {(q.severity, q.line) for q in problems}
    assert ("error", 3) in sev                  # first data row: line 3 after comment+header
    gap = [q for q in problems if "gap" in q.message]
    assert gap and gap[0].severity == "warning" and gap[0].line == 2 + 61


# gps ---------------------------------------------------------------------------------
def test_gps_round_trip_geodetic_and_ecef(tmp_path):
    t = 100.0 + 0.1 * np.arange(20)
    lat = np.radians(34.3 + 1e-5 * np.arange(20))
    lon = np.radians(np.full(20, -118.2))
    rec = GpsRecord.from_geodetic(t, lat, lon, np.full(20, 3000.0), np.tile([0.05, 0.05, 0.1], (20, 1)))
    p = str(tmp_path / "gps.csv")
    write_gps(p, rec)
    back = read_gps(p)
    assert back.kind == "geodetic" and back.sigma_frame == "neu"
    np.testing.assert_allclose(back.lat, lat, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(back.h, rec.h)
    np.testing.assert_array_equal(back.sigmas, rec.sigmas)
    write_gps(p, rec, kind="ecef")
    back = read_gps(p)
    assert back.kind == "ecef" and back.sigmas is None
    np.testing.assert_allclose(back.ecef, rec.ecef, atol=1e-8)
    np.testing.assert_allclose(back.lat, lat, atol=1e-12)


def test_gps_radians_detected(tmp_path):
    t = 100.0 + np.arange(50.0)                 # 70 m/s north
    lat = 34.3 + np.arange(50.0) * 70 / 111000
    rad = np.radians(lat)
    text = "time,lat,lon,h\n" + "".join(f"{a},{b!r},{np.radians(-118.2)!r},3000\n" for a, b in zip(t, rad))
    p = w(tmp_path, "gps.csv", text)
    problems = []
    read_gps(p, problems)
    assert [q.severity for q in problems] == ["error"] and "radians" in problems[0].message
    assert problems[0].line == 2 and problems[0].column == "lat"
    problems = []                                # with the mission origin
    read_gps(p, problems, origin=(np.radians(34.3), np.radians(-118.2)))
    assert len(problems) == 1 and "mission origin" in problems[0].message
    text = "time,lat,lon,h\n" + "".join(f"{a},{b!r},-118.2,3000\n" for a, b in zip(t, lat))
    problems = []
    read_gps(w(tmp_path, "gps2.csv", text), problems, origin=(np.radians(34.3), np.radians(-118.2)))
    assert problems == []


def test_gps_errors(tmp_path):
    p = w(tmp_path, "gps.csv", "time,lat,lon,h\n1,34.3,-118.2,3000\n2,94.3,-118.2,3000\n")
    with pytest.raises(MissionFileError) as e:
        read_gps(p)
    assert e.value.line == 3 and e.value.column == "lat"
    p = w(tmp_path, "gps.csv", "time,lat,lon,h,sigma_n\n1,34.3,-118.2,3000,1\n")
    with pytest.raises(MissionFileError, match="sigma columns come as a set"):
        read_gps(p)
    with pytest.raises(MissionFileError, match="file not found"):
        read_gps(str(tmp_path / "missing.csv"))


# trajectory --------------------------------------------------------------------------
def make_trajectory(n=40, dt=0.02, heading_deg=75.0, sigmas=True):
    t = 302400.0 + dt * np.arange(n)
    v = np.array([70 * np.cos(np.radians(heading_deg)), 70 * np.sin(np.radians(heading_deg)), 0.5])
    lat0, lon0 = np.radians(34.3), np.radians(-118.2)
    lat = lat0 + v[0] * (t - t[0]) / 6.3555e6
    lon = lon0 + v[1] * (t - t[0]) / (6.3852e6 * np.cos(lat0))
    h = 3000.0 - v[2] * (t - t[0])
    rph = np.column_stack([np.radians(0.5 + 0.1 * np.sin(t)), np.radians(np.full(n, 1.0)),
                           np.radians(np.full(n, heading_deg + 2.0))])
    sig = {"sigma_n": np.full(n, 0.05), "sigma_heading": np.radians(np.full(n, 0.01))} if sigmas else {}
    return Trajectory(t, lat, lon, h, np.tile(v, (n, 1)), rph, sig)


def test_trajectory_csv_round_trip(tmp_path):
    tr = make_trajectory()
    p = str(tmp_path / "trajectory.csv")
    write_trajectory_csv(p, tr)
    problems = []
    back = read_trajectory(p, problems)
    assert problems == []
    for k in ("time", "lat", "lon", "h", "v_ned", "rph"):
        np.testing.assert_allclose(getattr(back, k), getattr(tr, k), rtol=1e-15, atol=1e-15)
    assert set(back.sigmas) == {"sigma_n", "sigma_heading"}
    np.testing.assert_allclose(back.sigmas["sigma_heading"], tr.sigmas["sigma_heading"], rtol=1e-15)


def test_trajectory_csv_radians_detected(tmp_path):
    tr = make_trajectory(sigmas=False)
    p = str(tmp_path / "trajectory.csv")
    write_trajectory_csv(p, tr)
    lines = Path(p).read_text().splitlines()
    hdr = lines[0].split(",")
    out = [lines[0]]
    for ln in lines[1:]:
        f = ln.split(",")
        for c in ("lat", "lon", "heading"):      # write radians instead of degrees
            k = hdr.index(c)
            f[k] = repr(np.radians(float(f[k])))
        out.append(",".join(f))
    Path(p).write_text("\n".join(out) + "\n")
    problems = []
    read_trajectory_csv(p, problems)
    cols = {q.column for q in problems if q.severity == "error"}
    assert cols == {"lat", "heading"}


def test_trajectory_csv_errors(tmp_path):
    tr = make_trajectory(n=5, sigmas=False)
    p = str(tmp_path / "trajectory.csv")
    write_trajectory_csv(p, tr)
    lines = ["# one", "# two"] + Path(p).read_text().splitlines()
    lines[5] = lines[5].replace(lines[5].split(",")[8], "1.0.0")   # line 6: pitch
    Path(p).write_text("\n".join(lines) + "\n")
    with pytest.raises(MissionFileError) as e:
        read_trajectory_csv(p)
    assert str(e.value) == "trajectory.csv, line 6, column 'pitch': value '1.0.0' is not a number"


def test_sbet_round_trip(tmp_path):
    tr = make_trajectory(sigmas=False)
    p = str(tmp_path / "sbet.out")
    write_sbet(p, tr)
    assert os.path.getsize(p) == len(tr.time) * 17 * 8
    back = read_trajectory(p)
    for k in ("time", "lat", "lon", "h", "v_ned", "rph"):
        np.testing.assert_allclose(getattr(back, k), getattr(tr, k), rtol=0, atol=1e-12)


def test_sbet_wander_angle_conversion(tmp_path):
    tr = make_trajectory(n=10, sigmas=False)
    rec = np.zeros((10, 17))
    wa = np.radians(30.0)
    vn, ve, vd = tr.v_ned[:, 0], tr.v_ned[:, 1], tr.v_ned[:, 2]
    rec[:, 0], rec[:, 1], rec[:, 2], rec[:, 3] = tr.time, tr.lat, tr.lon, tr.h
    # wander frame: x at azimuth -w, y 90 deg to the left of x (west for w = 0), z up
    rec[:, 4] = vn * np.cos(wa) - ve * np.sin(wa)
    rec[:, 5] = -vn * np.sin(wa) - ve * np.cos(wa)
    rec[:, 6] = -vd
    rec[:, 7], rec[:, 8] = tr.rph[:, 0], tr.rph[:, 1]
    rec[:, 9], rec[:, 10] = tr.rph[:, 2] + wa, wa
    p = str(tmp_path / "t.sbet")
    rec.astype("<f8").tofile(p)
    back = read_sbet(p)
    np.testing.assert_allclose(back.v_ned, tr.v_ned, atol=1e-12)
    np.testing.assert_allclose(back.rph, tr.rph, atol=1e-12)
    np.testing.assert_allclose(wander_to_ned(np.array([1.0]), np.array([0.0]), np.array([0.0]),
                                             np.array([0.0])), [[1.0, 0.0, -0.0]])


def test_sbet_errors(tmp_path):
    p = tmp_path / "bad.out"
    p.write_bytes(b"\0" * 100)
    with pytest.raises(MissionFileError, match="not a whole number of SBET records"):
        read_sbet(str(p))
    tr = make_trajectory(n=5, sigmas=False)
    write_sbet(str(p), tr)
    rec = np.fromfile(str(p), "<f8").reshape(-1, 17)
    rec[3, 0] = rec[1, 0]
    rec.tofile(str(p))
    with pytest.raises(MissionFileError) as e:
        read_sbet(str(p))
    assert e.value.line == 4 and e.value.column == "time"


# ground points / measurements ------------------------------------------------------
def test_ground_points_round_trip_and_errors(tmp_path):
    gp = GroundPoints(["P1", "P2"], [[389000.5, 3796000.25, 1000.0], [389100.0, 3796100.0, 1010.0]],
                      [[0.02, 0.02, 0.03], [0.05, 0.05, 0.08]], ["control", "check"])
    p = str(tmp_path / "ground_points.csv")
    write_ground_points(p, gp)
    back = read_ground_points(p)
    assert list(back.ids) == ["P1", "P2"] and list(back.role) == ["control", "check"]
    np.testing.assert_array_equal(back.xyz, gp.xyz)
    assert back.index("P2") == 1 and "P3" not in back
    text = Path(p).read_text()
    p2 = w(tmp_path, "gp2.csv", "# points\n" + text + "P1,1,2,3,0.1,0.1,0.1,control\n")
    with pytest.raises(MissionFileError) as e:
        read_ground_points(p2)
    assert (e.value.line, e.value.column) == (5, "id") and "duplicate point id 'P1'" in e.value.message
    p3 = w(tmp_path, "gp3.csv", text.replace("check", "tie"))
    with pytest.raises(MissionFileError) as e:
        read_ground_points(p3)
    assert (e.value.line, e.value.column) == (3, "role")


def test_measurements_round_trip_defaults_and_errors(tmp_path):
    p = w(tmp_path, "m.csv", "id,strip,channel,line,sample\nP1,s1,nadir,10.5,20.25\n")
    m = read_measurements(p)
    assert m.sigma_px[0] == 0.3 and m.source[0] == "manual" and m.lines[0] == 2
    m2 = Measurements(["P1", "T1"], ["s1", "s1"], ["nadir", "forward"], [1.5, 2.5], [3.0, 4.0],
                      [0.5, 0.3], ["auto", "tie"])
    q = str(tmp_path / "m2.csv")
    write_measurements(q, m2)
    back = read_measurements(q)
    for k in ("ids", "strip", "channel", "source"):
        assert list(getattr(back, k)) == list(getattr(m2, k))
    np.testing.assert_array_equal(back.line, m2.line)
    np.testing.assert_array_equal(back.sigma_px, m2.sigma_px)
    p = w(tmp_path, "m3.csv", "id,strip,channel,line,sample,sigma_px,source\n"
          "P1,s1,nadir,1,2,,tie\nP1,s1,nadir,1,2,0.3,guess\n")
    with pytest.raises(MissionFileError) as e:
        read_measurements(p)
    assert (e.value.line, e.value.column) == (3, "source")
    p = w(tmp_path, "m4.csv", "id,strip,channel,line,sample,sigma_px\nP1,s1,nadir,1,2,0\n")
    with pytest.raises(MissionFileError, match="sigma_px must be positive"):
        read_measurements(p)


# calibration -------------------------------------------------------------------------
def test_calibration_round_trip_keeps_unknown_keys(tmp_path):
    sc = StripCorrection(t_ref=302471.5,
                         ins={"r0": 0.0, "p0": np.radians(-0.03), "h0": np.radians(0.12),
                              "r1": np.radians(1e-4), "p1": np.radians(-8e-5), "h1": np.radians(1.5e-4)},
                         gps_d0=np.array([0.1, 0.2, 0.3]), gps_d1=np.zeros(3),
                         ins_sigma={"p0": np.radians(4e-4)}, extra={"polynomial": {"order": 2, "c": [1, 2]}})
    cal = Calibration(boresight=np.radians([0.21, -0.14, 0.33]), lever_arm_camera=np.array([0.12, -0.05, -0.3]),
                      lever_arm_gps=np.array([0.4, 0.1, -1.6]), boresight_sigma=np.radians([4e-4, 3e-4, 6e-4]),
                      strips={"strip01": sc}, camera={"focal_length_mm": 80.0, "principal_point_mm": [0.0, 0.0]},
                      parameters={"boresight": "estimated", "strip01.p0": "constrained 0.005"},
                      extra={"orientation_fixes": {"strip02": [1, 2, 3]}})
    p = write_calibration(str(tmp_path), cal)
    assert p.endswith("calibration.json")
    d = json.loads(Path(p).read_text())
    assert d["boresight_deg"] == pytest.approx([0.21, -0.14, 0.33])
    assert d["strips"]["strip01"]["ins"]["h1"] == pytest.approx(1.5e-4)
    back = read_calibration(str(tmp_path))
    np.testing.assert_allclose(back.boresight, cal.boresight, rtol=1e-15)
    np.testing.assert_allclose(back.boresight_sigma, cal.boresight_sigma, rtol=1e-15)
    s = back.strips["strip01"]
    assert s.t_ref == 302471.5 and s.extra == sc.extra
    for k, v in sc.ins.items():
        assert s.ins[k] == pytest.approx(v, rel=1e-15, abs=1e-300)
    np.testing.assert_array_equal(s.gps_d0, sc.gps_d0)
    assert back.extra == cal.extra and back.parameters == cal.parameters and back.camera == cal.camera
    write_calibration(str(tmp_path / "again.json"), back)
    assert json.loads(Path(tmp_path / "again.json").read_text()) == d


def test_calibration_errors(tmp_path):
    p = w(tmp_path, "calibration.json", '{"format": "threeline-calibration/1",\n'
          '"strips": {"s": {"t_ref": 1,\n "ins": {"r0": "x"}}}}')
    with pytest.raises(MissionFileError) as e:
        read_calibration(p)
    assert e.value.line == 3 and e.value.column == "strips.s.ins.r0"


def test_the_one_geopackage_writer(tmp_path):
    """core/io/gpkg.write_layer: features reopen with their geometry, fields and nulls;
    a failure leaves no file."""
    import numpy as np
    from osgeo import ogr

    from threeline.core.geodesy.crs import spatial_reference
    from threeline.core.io.gpkg import write_layer

    path = tmp_path / "l.gpkg"
    xyz = np.array([[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], [[7.0, 8.0, 9.0], [10.0, 11.0, 12.0]]])
    write_layer(str(path), "arrows", spatial_reference("EPSG:25832"), ogr.wkbLineString25D, xyz,
                [("name", "str", ["a", "b"]), ("n", "int", np.array([3, 4])), ("v", "real", [0.5, np.nan])])
    ds = ogr.Open(str(path))
    lyr = ds.GetLayerByName("arrows")
    assert lyr.GetFeatureCount() == 2 and lyr.GetSpatialRef().GetAuthorityCode(None) == "25832"
    f = [lyr.GetNextFeature() for _ in range(2)]
    assert [x.GetField("name") for x in f] == ["a", "b"] and [x.GetField("n") for x in f] == [3, 4]
    assert f[0].GetField("v") == 0.5 and not f[1].IsFieldSetAndNotNull("v")
    assert f[1].GetGeometryRef().GetPoint(1) == (10.0, 11.0, 12.0)
    ds = None
    with pytest.raises(ValueError, match="field n: 1 values for 2 features"):
        write_layer(str(tmp_path / "bad.gpkg"), "x", None, ogr.wkbPoint, xyz[:, :1, :2], [("n", "int", [1])])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.gpkg"]
