"""load_mission / write_mission and the sample mission (core/io/mission_io.py,
core/io/sample_mission.py)."""
import json
import os
import shutil

from pathlib import Path

import numpy as np
import pytest

from threeline.core.geodesy.crs import MissionCrs
from threeline.core.io.errors import MissionFileError
from threeline.core.io.mission_io import load_mission
from threeline.core.io.sample_mission import write_sample_mission
from threeline.core.geometry.rotations import boresight_matrix
from threeline.core.geometry.trajectory import TrajectoryInterpolator


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample")
    return write_sample_mission(str(folder))


def _same_csv(a, b):
    """Identical text, or equal up to float64 rounding noise (AVX-512 transcendental
    kernels may differ by 1 ulp with memory alignment inside one process)."""
    la, lb = a.decode().splitlines(), b.decode().splitlines()
    if len(la) != len(lb):
        return False
    for x, y in zip(la, lb):
        if x == y:
            continue
        fx, fy = x.split(","), y.split(",")
        if len(fx) != len(fy):
            return False
        for u, v in zip(fx, fy):
            if u != v and not np.isclose(float(u), float(v), rtol=1e-12, atol=1e-20):
                return False
    return True


def test_sample_mission_is_deterministic(sample, tmp_path):
    other = write_sample_mission(str(tmp_path / "again"))
    base = os.path.dirname(sample)
    for rel in ("mission.json", "camera.json", "ground_points.csv", "measurements.csv",
                "strip01/strip.json", "strip01/imu.csv", "strip01/gps.csv", "strip01/trajectory.csv",
                "strip01/nadir.tif", "strip01/forward.tif"):
        a = Path(base, rel).read_bytes()
        b = Path(os.path.dirname(other), rel).read_bytes()
        assert a == b or (rel.endswith(".csv") and _same_csv(a, b)), rel


def test_load_mission(sample):
    m = load_mission(os.path.dirname(sample))          # the folder works too
    assert m.path == sample and m.crs == "EPSG:32611"
    assert m.strip_names == ["strip01"]
    s = m.strip("strip01")
    assert s.camera is m.camera and list(m.camera.channels) == ["forward", "nadir", "backward"]
    assert s.line_times.n_lines == 800
    assert len(m.ground_points) == 15 and set(m.ground_points.role) == {"control", "check"}
    assert len(m.measurements) > 45 and set(m.measurements.source) == {"manual", "tie"}
    np.testing.assert_allclose(np.degrees(m.origin[:2]), [34.3, -118.2])
    assert m.imu("strip01").kind == "increments"
    assert m.gps("strip01").sigmas.shape[1] == 3
    assert m.trajectory("strip01") is m.trajectory("strip01")        # cached
    assert m.problems == []


def test_default_origin_is_mean_gps(sample, tmp_path):
    folder = tmp_path / "m"
    shutil.copytree(os.path.dirname(sample), folder)
    d = json.loads(Path(folder / "mission.json").read_text())
    del d["origin"]
    Path(folder / "mission.json").write_text(json.dumps(d))
    m = load_mission(str(folder))
    g = m.gps("strip01")
    np.testing.assert_allclose(m.origin, (g.lat.mean(), g.lon.mean(), g.h.mean()))


def test_sample_mission_geometry_is_consistent(sample):
    """Every ground-point measurement lies on the collinearity ray (docs/formats.md, section 3)."""
    m = load_mission(sample)
    s = m.strip("strip01")
    frame = m.frame()
    ip = TrajectoryInterpolator(m.trajectory("strip01"), frame)
    X = MissionCrs(m.crs, frame).crs_to_m(m.ground_points.xyz)
    meas = m.measurements
    sel = np.nonzero(meas.source == "manual")[0]
    assert sel.size == 45
    R_c_b = boresight_matrix(*s.boresight)
    for i in sel:
        st = ip.at(s.line_times.time(meas.line[i]))
        R_b_m = st.R_n_m[0] @ st.R_b_n[0]
        C = st.pos_m[0] + R_b_m @ s.lever_arm_camera
        ray = R_b_m @ R_c_b @ m.camera.ray_c(meas.channel[i], np.array([meas.sample[i]]))[0]
        d = X[m.ground_points.index(meas.ids[i])] - C
        miss = np.linalg.norm(np.cross(d, ray / np.linalg.norm(ray)))
        assert miss < 0.01, (meas.ids[i], meas.channel[i], miss)
        assert np.dot(d, ray) > 0


def test_sample_images_show_targets(sample):
    from osgeo import gdal
    m = load_mission(sample)
    s = m.strip("strip01")
    meas = m.measurements
    for ch in m.camera.channels:
        img = gdal.Open(s.images[ch]).ReadAsArray()
        assert img.shape == (800, 100) and img.dtype == np.uint8
        k = (meas.channel == ch) & (meas.source == "manual")
        assert k.sum() >= 3, f"{ch}: only {k.sum()} manual measurements to check"
        vals = img[np.rint(meas.line[k]).astype(int), np.rint(meas.sample[k]).astype(int)]
        assert np.all(vals > 200), vals


def test_gps_consistent_with_trajectory_and_lever_arm(sample):
    m = load_mission(sample)
    s = m.strip("strip01")
    frame = m.frame()
    g = m.gps("strip01")
    st = TrajectoryInterpolator(m.trajectory("strip01"), frame).at(g.time)
    ant = st.pos_m + np.einsum("nij,j->ni", st.R_n_m @ st.R_b_n, s.lever_arm_gps)
    np.testing.assert_allclose(frame.ecef_to_m(g.ecef), ant, atol=1e-3)


def test_load_mission_errors(sample, tmp_path):
    with pytest.raises(MissionFileError, match="no mission.json"):
        load_mission(str(tmp_path))
    folder = tmp_path / "m"
    shutil.copytree(os.path.dirname(sample), folder)
    d = json.loads(Path(folder / "mission.json").read_text())
    d["crs"] = "EPSG:999999"
    Path(folder / "mission.json").write_text(json.dumps(d, indent=2))
    with pytest.raises(MissionFileError) as e:
        load_mission(str(folder))
    assert e.value.column == "crs" and e.value.line == 3
    d["crs"] = "EPSG:32611"
    d["strips"].append("strip01/strip.json")
    Path(folder / "mission.json").write_text(json.dumps(d, indent=2))
    with pytest.raises(MissionFileError, match="already used"):
        load_mission(str(folder))
