"""The simulated mission as a whole (``mini``): files in the formats of docs/formats.md, truth consistent
with the rendered images, measurements, navigation records, determinism, cancel,
quick-looks."""
import hashlib
import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest
from osgeo import gdal
from feedback import Feedback
from sim_fixtures import mini_mission, mini_smooth_mission, simulation_json  # noqa: F401  (fixtures)

from threeline.core.geometry.calibration import StripCorrection
from threeline.core.io.calibration_io import read_calibration
from threeline.core.io.ground_points_io import read_ground_points
from threeline.core.io.image_io import read_image
from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.mission_io import load_mission
from threeline.core.io.trajectory_io import read_trajectory
from threeline.core.geometry.projection import OK, ground_to_image
from threeline.core.geometry.rotations import rph_to_matrix
from threeline.core.geometry.sensor_model import PushbroomModel
from threeline.core.errors import Canceled, OutputError
from threeline.core.simulation.simulate import simulate_mission
from threeline.core.simulation.targets import plate_centroids
from threeline.core.geometry.trajectory import TrajectoryInterpolator
from threeline.core.io.validation import validate_mission

REPO = Path(__file__).resolve().parents[2]


def _truth_models(folder):
    """True PushbroomModels rebuilt from the written files only (truth/ + camera)."""
    m = load_mission(folder)
    cal = read_calibration(Path(folder) / "truth" / "calibration.json")
    frame = m.frame()
    models = {}
    for s in m.strips:
        traj = read_trajectory(Path(folder) / "truth" / s.name / "trajectory.csv")
        models[s.name] = PushbroomModel(s.camera, s.line_times, TrajectoryInterpolator(traj, frame),
                                        cal.lever_arm_camera, cal.lever_arm_gps, cal.boresight, None,
                                        n_lines=s.line_times.n_lines, name=s.name)
    return m, cal, models


def test_mini_is_made_in_seconds_and_valid(mini_mission):
    folder, summary = mini_mission
    # "made in seconds": ~10-15 s on the shared 2-core machine; generous bound under load
    assert summary["timings"]["total_s"] < 180.0
    assert summary["n_points"] >= 150 and summary["n_control"] == 6
    report = validate_mission(folder)
    errors = [p for p in report["problems"] if p["severity"] == "error"]
    assert report["ok"] and not errors, errors
    for rel in ("mission.json", "camera.json", "simulation.json", "ground_points.csv", "measurements.csv",
                "strips/strip01/strip.json", "strips/strip01/forward.tif", "strips/strip01/nadir.tif",
                "strips/strip01/backward.tif", "strips/strip01/imu.csv", "strips/strip01/gps.csv",
                "strips/strip01/trajectory.csv", "truth/strip01/trajectory.csv", "truth/calibration.json",
                "truth/ground_points.csv", "truth/measurements.csv", "truth/dem.tif", "truth/ortho.tif"):
        assert (folder / rel).is_file(), rel
    m = load_mission(folder)
    s = m.strips[0]
    assert s.line_times.n_lines == 2000 and s.camera.channel("nadir").detectors == 1000
    assert s.camera.channel("nadir").table is not None          # butted arrays as detector tables
    np.testing.assert_array_equal(s.boresight, 0.0)              # a priori: no boresight
    sim = simulation_json(folder)
    assert sim["parameters"]["preset"] == "mini" and sim["terrain"]["dem"].endswith("bigtujunga.tif")
    assert len(sim["radiance"]["texture"]["photos"]) == 3 and sim["seed"] == 7
    # no leftovers of the temporary folder
    assert not [p for p in os.listdir(folder.parent) if p.startswith(".")]


def test_truth_measurements_follow_from_the_truth_files(mini_mission):
    """Projecting truth ground points with the truth trajectory and calibration files
    reproduces truth/measurements.csv; only OK projections are there, all three channels."""
    folder, _ = mini_mission
    m, cal, models = _truth_models(folder)
    gp = read_ground_points(folder / "truth" / "ground_points.csv")
    tm = read_measurements(folder / "truth" / "measurements.csv")
    assert set(tm.source) == {"truth"}
    X = m.mission_crs().crs_to_m(gp.xyz)
    model = models["strip01"]
    for ch in ("forward", "nadir", "backward"):
        ln, sm, fl = ground_to_image(model, ch, X)
        sel = tm.channel == ch
        idx = np.array([gp.index(i) for i in tm.ids[sel]])
        assert np.all(fl[idx] == OK)
        np.testing.assert_allclose(ln[idx], tm.line[sel], atol=1e-6)
        np.testing.assert_allclose(sm[idx], tm.sample[sel], atol=1e-6)
        assert sel.sum() == len(gp)      # every kept point is seen by all three channels


def test_painted_plates_are_where_the_truth_projects_them(mini_mission, mini_smooth_mission):
    """Automatic centroids of the plates in the rendered images against the truth
    projections. Smooth flight: every plate within 0.1 px. Turbulent flight: the plate's
    image is distorted by the motion during its ~3 lines (real pushbroom physics), so
    per plate the centroid scatters; the mean agrees within 0.03 px."""
    for (folder, _), smooth in ((mini_smooth_mission, True), (mini_mission, False)):
        sim = simulation_json(folder)
        plate_px = sim["parameters"]["plate_size_m"] / sim["parameters"]["gsd_m"]
        tm = read_measurements(folder / "truth" / "measurements.csv")
        for ch in ("forward", "nadir", "backward"):
            img = read_image(folder / "strips" / "strip01" / f"{ch}.tif")
            sel = tm.channel == ch
            cl, cs, ok = plate_centroids(img, tm.line[sel], tm.sample[sel], plate_px=plate_px)
            assert ok.mean() > 0.97
            dl, ds = cl[ok] - tm.line[sel][ok], cs[ok] - tm.sample[sel][ok]
            if smooth:
                assert np.max(np.abs(dl)) < 0.1 and np.max(np.abs(ds)) < 0.1, (ch, np.abs(dl).max(), np.abs(ds).max())
            else:
                assert abs(dl.mean()) < 0.03 and abs(ds.mean()) < 0.03
                assert np.median(np.abs(dl)) < 0.1 and np.median(np.abs(ds)) < 0.1


def test_noisy_measurements_and_surveyed_points(mini_mission):
    folder, _ = mini_mission
    tm = read_measurements(folder / "truth" / "measurements.csv")
    mm = read_measurements(folder / "measurements.csv")
    assert set(mm.source) == {"manual"} and np.all(mm.sigma_px == 0.3)
    assert list(mm.ids) == list(tm.ids)
    d = np.concatenate([mm.line - tm.line, mm.sample - tm.sample])
    assert abs(d.mean()) < 0.03 and np.std(d) == pytest.approx(0.3, rel=0.1)
    gt = read_ground_points(folder / "truth" / "ground_points.csv")
    gs = read_ground_points(folder / "ground_points.csv")
    assert list(gt.ids) == list(gs.ids) and list(gt.role) == list(gs.role)
    assert (gt.role == "control").sum() == 6
    z = (gs.xyz - gt.xyz) / gt.sigma
    assert np.std(z) == pytest.approx(1.0, rel=0.15)
    np.testing.assert_allclose(gt.sigma[gt.role == "control"], [[0.02, 0.02, 0.03]] * 6)


def test_truth_rasters(mini_mission):
    folder, _ = mini_mission
    m = load_mission(folder)
    gt = read_ground_points(folder / "truth" / "ground_points.csv")
    for name in ("dem", "ortho"):
        ds = gdal.Open(str(folder / "truth" / f"{name}.tif"))
        assert "32611" in ds.GetProjection() or "UTM zone 11N" in ds.GetProjection()
        gt_ = ds.GetGeoTransform()
        arr = ds.GetRasterBand(1).ReadAsArray().astype(float)
        col = (gt.xyz[:, 0] - gt_[0]) / gt_[1] - 0.5
        row = (gt.xyz[:, 1] - gt_[3]) / gt_[5] - 0.5
        inside = (col > 1) & (row > 1) & (col < arr.shape[1] - 2) & (row < arr.shape[0] - 2)
        assert inside.mean() > 0.95
        if name == "dem":
            from threeline.core.geometry.terrain import bilinear
            h = bilinear(arr, row[inside], col[inside])
            # ground points lie on the truth surface; the 10 m raster samples it
            assert np.max(np.abs(h - gt.xyz[inside, 2])) < 1.0
        else:
            # a white plate (reflectance 0.95) at every ground point
            v = arr[np.round(row[inside]).astype(int), np.round(col[inside]).astype(int)]
            assert np.all(v > 200) and np.median(arr) < 150
    assert m.crs == "EPSG:32611"


def test_navigation_records_and_stored_trajectory(mini_mission):
    folder, _ = mini_mission
    m, cal, models = _truth_models(folder)
    s = m.strips[0]
    frame = m.frame()
    truth = read_trajectory(folder / "truth" / "strip01" / "trajectory.csv")
    t0, t1 = s.line_times.time_span()
    assert truth.time[0] < t0 - 10 and truth.time[-1] > t1 + 10
    # GPS: antenna = IMU + R_b^m a_gps, with the stated noise
    gps = m.gps("strip01")
    ti = TrajectoryInterpolator(truth, frame).at(gps.time)
    ant = ti.pos_m + np.einsum("nij,j->ni", ti.R_n_m @ ti.R_b_n, cal.lever_arm_gps)
    d = frame.geodetic_to_m(gps.lat, gps.lon, gps.h) - ant
    assert np.all(np.std(d, axis=0) < [0.04, 0.04, 0.08]) and np.all(np.abs(d.mean(axis=0)) < 0.02)
    imu = m.imu("strip01")
    assert imu.kind == "increments" and np.median(np.diff(imu.time)) == pytest.approx(1 / 200.0)
    # stored trajectory + the truth corrections (docs/formats.md, section 3) = the truth
    stored = m.trajectory("strip01")
    corr: StripCorrection = cal.strips["strip01"]
    rph = stored.rph + corr.attitude_correction(stored.time)
    R1 = rph_to_matrix(*rph.T)
    R0 = rph_to_matrix(*truth.rph.T)
    dR = np.einsum("nji,njk->nik", R0, R1)
    assert np.max(np.abs(dR - np.eye(3))) < 1e-9
    assert 0 < np.max(np.abs(np.degrees([corr.ins["r0"], corr.ins["p0"], corr.ins["h0"]]))) < 0.2
    # positions: stored + d0 + d1 (t - t_ref) = truth (zero GPS offset/drift here, so equal)
    p_st = frame.geodetic_to_m(stored.lat, stored.lon, stored.h) + corr.gps_correction(stored.time)
    np.testing.assert_allclose(p_st, frame.geodetic_to_m(truth.lat, truth.lon, truth.h), atol=1e-6)
    # a priori lever arms: surveyed, within a few cm of the truth
    assert np.max(np.abs(s.lever_arm_camera - cal.lever_arm_camera)) < 0.05
    assert 0.1 <= np.min(np.abs(np.degrees(cal.boresight))) and np.max(np.abs(np.degrees(cal.boresight))) <= 0.5


def _digest(folder):
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = hashlib.sha256(fh.read()).hexdigest()
    return out


def _assert_same_csv(pa, pb):
    with open(pa) as fh:
        la = [l for l in fh.read().splitlines() if not l.startswith("#")]
    with open(pb) as fh:
        lb = [l for l in fh.read().splitlines() if not l.startswith("#")]
    assert len(la) == len(lb) and la[0] == lb[0], pa
    for ra, rb in zip(la[1:], lb[1:]):
        for a, b in zip(ra.split(","), rb.split(",")):
            try:
                fa, fb = float(a), float(b)
            except ValueError:
                assert a == b, (pa, ra, rb)
                continue
            assert abs(fa - fb) <= 1e-12 * max(1.0, abs(fa)), (pa, ra, rb)


def test_deterministic_per_seed_and_cancel_leaves_nothing(tmp_path, mini_mission):
    opts = dict(n_lines=800, n_points=25, n_control=4, threads=2)
    a = simulate_mission("mini", 3, tmp_path / "a", **opts)
    simulate_mission("mini", 3, tmp_path / "b", **opts)
    da, db = _digest(tmp_path / "a"), _digest(tmp_path / "b")
    assert sorted(da) == sorted(db) and len(da) > 15
    for name in da:
        if da[name] != db[name]:
            # CSV numbers may differ in the last bit where threaded kernels round differently
            assert name.endswith(".csv"), name
            _assert_same_csv(tmp_path / "a" / name, tmp_path / "b" / name)
    assert a["n_control"] == 4
    # another seed, another truth (the boresight is drawn from the seed alone)
    b3 = read_calibration(tmp_path / "a" / "truth" / "calibration.json").boresight
    b7 = read_calibration(mini_mission[0] / "truth" / "calibration.json").boresight
    assert np.all(b3 != b7)
    # a non-empty output folder is refused unless overwrite
    with pytest.raises(OutputError, match="not empty"):
        simulate_mission("mini", 3, tmp_path / "a", **opts)
    # cancel in the middle: no output, no temporary folder
    fb = Feedback(cancel_after_polls=3)
    with pytest.raises(Canceled):
        simulate_mission("mini", 3, tmp_path / "d", progress=fb, **opts)
    assert not (tmp_path / "d").exists()
    assert sorted(os.listdir(tmp_path)) == ["a", "b"]
    assert fb.values and fb.values == sorted(fb.values) and fb.texts


def test_quicklooks(mini_mission, tmp_path):
    folder, _ = mini_mission
    spec = importlib.util.spec_from_file_location("quicklooks", REPO / "scripts" / "quicklooks.py")
    ql = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ql)
    written = ql.write_quicklooks(folder, tmp_path, max_size=600)
    names = sorted(os.path.basename(p) for p in written)
    assert names == ["strip01_backward.png", "strip01_forward.png", "strip01_nadir.png", "truth_dem.png",
                     "truth_ortho.png"]
    import cv2
    fwd = cv2.imread(str(tmp_path / "strip01_forward.png"), cv2.IMREAD_GRAYSCALE)
    bwd = cv2.imread(str(tmp_path / "strip01_backward.png"), cv2.IMREAD_GRAYSCALE)
    assert fwd.shape == bwd.shape and fwd.std() > 20
    # forward and backward views of the same ground: the backward view shows it about
    # 0.93 H / GSD = 620 lines later; the best along-track shift of the two images says so
    a = read_image(folder / "strips" / "strip01" / "forward.tif").astype(float)
    b = read_image(folder / "strips" / "strip01" / "backward.tif").astype(float)
    prof_a, prof_b = a[:, 400:600].mean(axis=1), b[:, 400:600].mean(axis=1)
    shifts = np.arange(400, 900)
    corr = [np.corrcoef(prof_a[:-s] if s else prof_a, prof_b[s:])[0, 1] for s in shifts]
    assert 540 < shifts[int(np.argmax(corr))] < 700


@pytest.mark.slow
def test_block_preset_three_strips_opposite_directions_with_roll_manoeuvre(tmp_path):
    """block: 3 side-overlapping strips flown in alternating directions, the middle one
    with a +-10 deg roll swing; points in the overlaps are seen by two strips."""
    s = simulate_mission("block", 2, tmp_path / "blk", binning=24, n_lines=800, n_points=60)
    folder = tmp_path / "blk"
    assert s["strips"] == ["strip01", "strip02", "strip03"]
    report = validate_mission(folder)
    assert report["ok"], [p for p in report["problems"] if p["severity"] == "error"]
    m, cal, models = _truth_models(folder)
    heading = {}
    roll = {}
    for name in s["strips"]:
        tr = read_trajectory(folder / "truth" / name / "trajectory.csv")
        # the imaged part only: the record also holds the banked turns onto the line
        t0, t1 = m.strip(name).line_times.time_span()
        tr = tr.subset((tr.time >= t0) & (tr.time <= t1))
        heading[name] = np.degrees(np.angle(np.mean(np.exp(1j * tr.rph[:, 2]))))
        roll[name] = np.degrees(np.max(np.abs(tr.rph[:, 0])))
    assert abs(((heading["strip01"] - heading["strip02"]) % 360) - 180) < 10
    assert abs(((heading["strip01"] - heading["strip03"] + 180) % 360) - 180) < 10
    assert roll["strip02"] > 8.0 and roll["strip01"] < 7.0
    tm = read_measurements(folder / "truth" / "measurements.csv")
    strips_per_point = {}
    for i, st in zip(tm.ids, tm.strip):
        strips_per_point.setdefault(i, set()).add(st)
    assert sum(len(v) >= 2 for v in strips_per_point.values()) >= 5
    assert set(cal.strips) == set(s["strips"])


def test_render_images_false_writes_blank_images_of_the_right_size(tmp_path, mini_mission):
    """render_images=False: same geometry, measurements and navigation as the rendered
    mission, the strip images blank sparse GeoTIFFs of the right size, flagged in
    simulation.json; the mission still validates."""
    folder = tmp_path / "norender"
    s = simulate_mission("mini", 7, folder, render_images=False)
    ref_folder, ref = mini_mission
    assert s["n_points"] == ref["n_points"] and s["n_measurements"] == ref["n_measurements"]
    report = validate_mission(folder)
    assert report["ok"], [p for p in report["problems"] if p["severity"] == "error"]
    sim = simulation_json(folder)
    assert sim["images"] == "not rendered" and simulation_json(ref_folder)["images"] == "rendered"
    assert sim["strips"][0]["render"] == {"images": "not rendered"}
    assert sim["truth_rasters"]["ortho_pixel_m"] >= sim["parameters"]["dem_pixel_m"]
    m = load_mission(folder)
    st = m.strips[0]
    for ch in ("forward", "nadir", "backward"):
        ds = gdal.Open(str(folder / "strips" / "strip01" / f"{ch}.tif"))
        assert (ds.RasterXSize, ds.RasterYSize) == (st.camera.channel(ch).detectors, st.line_times.n_lines)
        assert ds.GetRasterBand(1).DataType == gdal.GDT_Byte
        assert ds.GetRasterBand(1).ReadAsArray(0, 0, ds.RasterXSize, 64).max() == 0
        ds = None
    a = read_measurements(folder / "truth" / "measurements.csv")
    b = read_measurements(ref_folder / "truth" / "measurements.csv")
    np.testing.assert_array_equal(a.ids, b.ids)
    # same geometry (to the last digits a threaded BLAS may change between runs)
    np.testing.assert_allclose(a.line, b.line, rtol=0, atol=1e-6)
    np.testing.assert_allclose(a.sample, b.sample, rtol=0, atol=1e-6)
    ia = np.loadtxt(folder / "strips" / "strip01" / "imu.csv", delimiter=",", comments="#", max_rows=200,
                    skiprows=1)
    ib = np.loadtxt(ref_folder / "strips" / "strip01" / "imu.csv", delimiter=",", comments="#", max_rows=200,
                    skiprows=1)
    np.testing.assert_allclose(ia, ib, rtol=1e-9, atol=1e-12)
