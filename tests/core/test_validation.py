"""validate_mission (core/io/validation.py): a good mission and one with many problems."""
import json
import os
import shutil

from pathlib import Path

import numpy as np
import pytest
from osgeo import gdal

from threeline.core.io.sample_mission import write_sample_mission
from threeline.core.io.validation import format_report, validate_mission


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    return os.path.dirname(write_sample_mission(str(tmp_path_factory.mktemp("v"))))


@pytest.fixture
def mission(sample, tmp_path):
    folder = tmp_path / "m"
    shutil.copytree(sample, folder)
    return folder


def test_good_mission(sample):
    r = validate_mission(sample)
    assert r["ok"] is True, format_report(r)
    assert [p for p in r["problems"] if p["severity"] == "error"] == []
    assert r["problems"] == []


def test_missing_mission():
    r = validate_mission("/nonexistent/mission.json")
    assert r["ok"] is False and "not found" in r["problems"][0]["message"]


def find(r, text, severity="error"):
    hits = [p for p in r["problems"] if text in p["message"] and p["severity"] == severity]
    assert hits, f"no {severity} with {text!r} in:\n{format_report(r)}"
    return hits[0]


def test_many_injected_problems_are_all_reported(mission):
    s = mission / "strip01"
    # 1. nadir image one column short
    ds = gdal.Open(str(s / "nadir.tif"))
    a = ds.ReadAsArray()[:, :99]
    ds = None
    out = gdal.GetDriverByName("GTiff").Create(str(s / "nadir.tif"), 99, a.shape[0], 1, gdal.GDT_Byte)
    out.GetRasterBand(1).WriteArray(a)
    out = None
    # 2. backward image missing, and an unknown channel
    os.remove(s / "backward.tif")
    sj = json.loads(Path(s / "strip.json").read_text())
    sj["images"]["side"] = "side.tif"
    Path(s / "strip.json").write_text(json.dumps(sj, indent=2))
    # 3. GPS ends before the last line
    g = Path(s / "gps.csv").read_text().splitlines()
    Path(s / "gps.csv").write_text("\n".join(g[:300]) + "\n")
    # 4. a broken IMU value on line 11
    imu = Path(s / "imu.csv").read_text().splitlines()
    f = imu[10].split(",")
    f[2] = "abc"
    imu[10] = ",".join(f)
    Path(s / "imu.csv").write_text("\n".join(imu) + "\n")
    # 5. measurements: unknown strip, unknown point, sample outside, unknown channel
    with open(mission / "measurements.csv", "a") as fh:
        fh.write("P01,strip99,nadir,10,10,0.3,manual\n")
        fh.write("Q77,strip01,nadir,10,10,0.3,manual\n")
        fh.write("P02,strip01,forward,10,150,0.3,auto\n")      # also a duplicate
        fh.write("P02,strip01,pan,10,10,0.3,auto\n")
    n_meas_lines = len(Path(mission / "measurements.csv").read_text().splitlines())
    # 6. a ground point far outside the strip
    with open(mission / "ground_points.csv", "a") as fh:
        fh.write("FAR,400000.0,3810000.0,1000.0,0.05,0.05,0.05,check\n")

    r = validate_mission(str(mission))
    assert r["ok"] is False
    p = find(r, "image width 99 != 100")
    assert p["file"] == "strip01/nadir.tif"
    find(r, "image not found")
    p = find(r, "image channel 'side' is not a channel")
    assert p["file"] == "strip01/strip.json"
    lines = Path(s / "strip.json").read_text().splitlines()
    assert p["line"] == next(i + 1 for i, ln in enumerate(lines) if '"side"' in ln)
    p = find(r, "gps records")
    assert p["file"] == "strip01/gps.csv" and "do not cover" in p["message"]
    p = find(r, "value 'abc' is not a number")
    assert p["file"] == "strip01/imu.csv" and p["line"] == 11 and "dtheta_y" in p["message"]
    assert find(r, "unknown strip 'strip99'")["line"] == n_meas_lines - 3
    assert find(r, "point 'Q77' is not in the ground points")["line"] == n_meas_lines - 2
    assert find(r, "sample 150 is outside")["line"] == n_meas_lines - 1
    assert find(r, "has no channel 'pan'")["line"] == n_meas_lines
    assert find(r, "point 'P02' measured again")["line"] == n_meas_lines - 1
    p = find(r, "point 'FAR' lies outside", "warning")
    assert p["file"] == "ground_points.csv" and p["line"] == 17
    # no check point of the sample lies outside the footprint
    assert not [q for q in r["problems"] if "lies outside" in q["message"] and "'FAR'" not in q["message"]]


def test_bad_crs_time_scale_and_radian_origin(mission):
    d = json.loads(Path(mission / "mission.json").read_text())
    d["crs"] = "EPSG:123456789"
    d["origin"] = [float(np.radians(34.3)), float(np.radians(-118.2)), 1000.0]
    Path(mission / "mission.json").write_text(json.dumps(d, indent=2))
    sj = json.loads(Path(mission / "strip01" / "strip.json").read_text())
    sj["line_times"]["t0"] = 1000.0                    # another time scale
    Path(mission / "strip01" / "strip.json").write_text(json.dumps(sj, indent=2))
    r = validate_mission(str(mission / "mission.json"))
    assert find(r, "is not valid for OSR")["line"] == 3
    find(r, "origin looks like radians")
    for kind in ("imu", "gps", "trajectory"):
        find(r, f"{kind} records")
    assert "different time scales" in find(r, "imu records")["message"]


def test_duplicate_points_and_measurements_across_files(mission):
    shutil.copy(mission / "measurements.csv", mission / "more.csv")
    d = json.loads(Path(mission / "mission.json").read_text())
    d["measurements"].append("more.csv")
    Path(mission / "mission.json").write_text(json.dumps(d, indent=2))
    with open(mission / "ground_points.csv", "a") as fh:
        fh.write("P01,1,2,3,0.1,0.1,0.1,control\n")
    r = validate_mission(str(mission))
    p = find(r, "duplicate point id 'P01'")
    assert p["line"] == 17 and p["file"] == "ground_points.csv"
    p = find(r, "measured again")
    assert p["file"] == "more.csv" and p["line"] == 2


def test_ground_points_in_degrees_for_a_projected_crs(mission):
    """Ground points exported as longitude/latitude for a mission in UTM: an error of the
    validation and of the runs (the adjustment of such a mission 'succeeded' with sigma0
    605 and check points 3800 km off)."""
    from osgeo import osr
    from threeline.core.errors import InputError
    from threeline.core.io.mission_io import load_mission
    from threeline.core.workflows.inputs import load_for_run
    m = load_mission(mission)
    geo = osr.SpatialReference()
    geo.ImportFromEPSG(4326)
    for r in (m.mission_crs().srs, geo):
        r.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    ct = osr.CoordinateTransformation(m.mission_crs().srs, geo)
    path = Path(m.ground_points.path)
    rows = path.read_text(encoding="utf-8").splitlines()
    hdr = rows[0].split(",")
    xi, yi = hdr.index("x"), hdr.index("y")
    out = [rows[0]]
    for row in rows[1:]:
        f = row.split(",")
        lon, lat, _ = ct.TransformPoint(float(f[xi]), float(f[yi]))
        f[xi], f[yi] = repr(lon), repr(lat)
        out.append(",".join(f))
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    p = find(validate_mission(str(mission)), "look like longitude/latitude in degrees")
    assert p["line"] == 2 and "mission CRS is projected" in p["message"]
    with pytest.raises(InputError, match="look like longitude/latitude in degrees"):
        load_for_run(str(mission))
