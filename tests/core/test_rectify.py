"""threeline:rectify in core: the flight-aligned grid, the indirect map against the exact
per-pixel back-projection, plates where the true rays meet the plane, forward/backward
parallax, direct vs indirect, errors and cancel (the simulated ``mini`` mission with its
truth calibration)."""
from __future__ import annotations

import time

import numpy as np
import pytest
from osgeo import gdal
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.errors import Canceled, InputError, OutputError
from threeline.core.geometry.projection import image_to_ground
from threeline.core.geometry.terrain import EllipsoidalHeightSurface
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.ground_points_io import read_ground_points
from threeline.core.matching.targets import TargetSettings, centroid_plate
from threeline.core.products import rectify as R
from threeline.core.products.rectified_grid import rectified_grid

CHANNELS = ("forward", "nadir", "backward")
_CACHE = {}


def _setup(folder):
    key = ("setup", str(folder))
    if key not in _CACHE:
        m = load_mission(folder)
        cal = str(folder / "truth" / "calibration.json")
        model = strip_models(m, cal)["strip01"]
        crs = m.mission_crs()
        H = R.default_height(m)
        grid = rectified_grid(model, H, R.nadir_gsd(model, crs, H), crs)
        _CACHE[key] = (m, cal, model, crs, grid)
    return _CACHE[key]


def _rectified(folder, tmp_root, channel, method="indirect"):
    key = (str(folder), channel, method)
    if key not in _CACHE:
        out = tmp_root / f"{channel}_{method}.tif"
        summary = R.rectify(folder, out, channel=channel, calibration=str(folder / "truth" / "calibration.json"),
                            method=method)
        _CACHE[key] = (out, summary)
    return _CACHE[key]


@pytest.fixture(scope="module")
def out_root(tmp_path_factory):
    return tmp_path_factory.mktemp("rectified")


def _read(path):
    ds = gdal.Open(str(path))
    return ds, ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray()


def _plate_positions(folder, image, alpha, grid, model, channel, crs):
    """{id: (row, col) found, (row, col) of the true ray on the plane, h of the point}."""
    truth = read_measurements(str(folder / "truth" / "measurements.csv"))
    gp = read_ground_points(str(folder / "truth" / "ground_points.csv"))
    z = dict(zip(gp.ids, gp.xyz[:, 2]))
    sel = np.array([c == channel for c in truth.channel])
    ids = np.asarray(truth.ids)[sel]
    X, ok = image_to_ground(model, channel, np.asarray(truth.line)[sel], np.asarray(truth.sample)[sel],
                            EllipsoidalHeightSurface(grid.plane_h, model.frame))
    xy = crs.m_to_crs(X)
    col, row = grid.pixel(xy[:, 0], xy[:, 1])
    expect = np.column_stack([row - 0.5, col - 0.5])          # array index coordinates
    st = TargetSettings(plate_size_m=_plate_size(folder))
    t = grid.track
    J = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) / grid.pixel_size
    out = {}
    for i, pid in enumerate(ids):
        r0, c0 = np.round(expect[i]).astype(int)
        if not (8 <= r0 < image.shape[0] - 8 and 8 <= c0 < image.shape[1] - 8):
            continue
        if alpha[r0 - 6:r0 + 7, c0 - 6:c0 + 7].min() == 0:
            continue
        pos, _, good, _ = centroid_plate(image.astype(float), expect[i], J, 2.0, st)
        if good:
            out[pid] = (pos, expect[i], z[pid])
    return out


def _plate_size(folder):
    import json
    return float(json.loads((folder / "simulation.json").read_text())["parameters"]["plate_size_m"])


def test_grid_is_flight_aligned_and_shared(mini_mission, out_root):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    # the strip is flown east: track ~ 90 deg, columns along x, rows to the south
    assert abs(grid.track_deg - 90.0) < 3.0
    gt = grid.geotransform
    assert gt[1] > 0 and gt[5] < 0 and abs(gt[2]) > 0 and abs(gt[4]) > 0
    assert np.hypot(gt[1], gt[4]) == pytest.approx(grid.pixel_size)
    # pixel <-> CRS round trip, pixel-is-area: pixel (0, 0) centre at GT(0.5, 0.5)
    x, y = grid.xy(0.5, 0.5)
    assert x == pytest.approx(gt[0] + 0.5 * gt[1] + 0.5 * gt[2])
    assert y == pytest.approx(gt[3] + 0.5 * gt[4] + 0.5 * gt[5])
    c, r = grid.pixel(*grid.xy(123.25, 45.5))
    assert (c, r) == (pytest.approx(123.25), pytest.approx(45.5))
    # the origin is snapped to the pixel size in the rotated frame
    a, b = grid.pixel(0.0, 0.0)
    assert a == pytest.approx(round(a), abs=1e-6) and b == pytest.approx(round(b), abs=1e-6)
    # every channel's footprint lies inside the grid, and the footprint touches its sides
    from threeline.core.products.rectified_grid import footprint_xy
    fc, fr = grid.pixel(*footprint_xy(model, crs, grid.plane_h).T)
    assert fc.min() >= 0 and fr.min() >= 0 and fc.max() <= grid.cols and fr.max() <= grid.rows
    assert fc.min() < 1 and fr.min() < 1 and fc.max() > grid.cols - 1 and fr.max() > grid.rows - 1
    # the three rectified channels share the grid pixel for pixel
    gts = set()
    for ch in CHANNELS:
        ds, _, _ = _read(_rectified(folder, out_root, ch)[0])
        gts.add((ds.RasterXSize, ds.RasterYSize) + tuple(np.round(ds.GetGeoTransform(), 9)))
    assert len(gts) == 1
    assert gts.pop()[2:] == tuple(np.round(gt, 9))


@pytest.mark.parametrize("channel", CHANNELS)
def test_indirect_map_matches_exact_back_projection(mini_mission, channel):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    geom = R.ChannelGeometry(model, channel, grid, crs)
    rng = np.random.default_rng(3)
    c0, c1 = 0, min(grid.cols, 1536)            # the start of the strip: its edge included
    lines, samples = R.indirect_map(geom, c0, c1, 0, grid.rows)
    cols = np.concatenate([rng.integers(c0, c1, 4000), np.arange(c0, c1, 3)])
    rows = np.concatenate([rng.integers(0, grid.rows, 4000), rng.integers(0, grid.rows, cols.size - 4000)])
    el, es, flags = R.exact_map(model, channel, grid, crs, cols, rows)
    valid = geom.valid(el, es) & ((flags & ~1) == 0)
    il, is_ = lines[rows, cols], samples[rows, cols]
    assert valid.sum() > 2000
    # the same pixels are inside the image in both
    assert np.mean(geom.valid(il, is_) == geom.valid(el, es)) > 0.999
    d = np.hypot(il - el, is_ - es)[valid]
    assert np.sqrt(np.mean(d ** 2)) <= 0.02, np.sqrt(np.mean(d ** 2))
    assert d.max() <= 0.05, d.max()


@pytest.mark.parametrize("channel", CHANNELS)
def test_plates_sit_where_true_rays_meet_plane(mini_mission, out_root, channel):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    path, summary = _rectified(folder, out_root, channel)
    _, img, alpha = _read(path)
    found = _plate_positions(folder, img, alpha, grid, model, channel, crs)
    assert len(found) > 60
    d = np.array([f[0] - f[1] for f in found.values()])
    rms = np.sqrt(np.mean(d ** 2, axis=0))
    assert np.all(rms <= 0.3), rms


def test_forward_backward_quasi_epipolar_with_height_parallax(mini_mission, out_root):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    pos = {}
    for ch in ("forward", "backward"):
        _, img, alpha = _read(_rectified(folder, out_root, ch)[0])
        pos[ch] = _plate_positions(folder, img, alpha, grid, model, ch, crs)
    ids = sorted(set(pos["forward"]) & set(pos["backward"]))
    assert len(ids) > 50
    f = np.array([pos["forward"][i][0] for i in ids])
    b = np.array([pos["backward"][i][0] for i in ids])
    dh = np.array([pos["forward"][i][2] for i in ids]) - grid.plane_h
    near = np.abs(dh) < 30.0
    assert near.sum() >= 10
    across = f[near, 0] - b[near, 0]
    assert np.sqrt(np.mean(across ** 2)) <= 0.5
    # along-row parallax: forward minus backward column = dh * B / Z / pixel (B/Z from the
    # camera's look angles), positive above the plane
    cam = model.camera
    b_over_z = (cam.channel("forward").x_mm - cam.channel("backward").x_mm) / cam.focal_length_mm
    _, h_pc = R.strip_track(model, crs)
    predicted = dh * b_over_z * (h_pc - grid.plane_h) / (h_pc - grid.plane_h - dh) / grid.pixel_size
    parallax = f[:, 1] - b[:, 1]
    assert np.all(np.sign(parallax[np.abs(dh) > 30]) == np.sign(dh[np.abs(dh) > 30]))
    slope = np.sum(parallax * predicted) / np.sum(predicted ** 2)
    assert slope == pytest.approx(1.0, abs=0.03)
    assert np.sqrt(np.mean((parallax - predicted) ** 2)) < 0.03 * np.abs(predicted).max() + 0.5


def test_direct_agrees_with_indirect(mini_mission, out_root):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    pos = {}
    for method in ("indirect", "direct"):
        path, summary = _rectified(folder, out_root, "nadir", method)
        ds, img, alpha = _read(path)
        assert ds.GetMetadataItem("THREELINE_METHOD") == method
        pos[method] = _plate_positions(folder, img, alpha, grid, model, "nadir", crs)
    geom = R.ChannelGeometry(model, "nadir", grid, crs)
    ids = [i for i in sorted(set(pos["indirect"]) & set(pos["direct"]))
           if not geom.in_fold(np.array([pos["indirect"][i][1][1]]))[0]]
    assert len(ids) > 60
    d = np.array([pos["direct"][i][0] - pos["indirect"][i][0] for i in ids])
    assert np.all(np.abs(np.median(d, axis=0)) <= 0.1)
    assert np.all(np.sqrt(np.mean(d ** 2, axis=0)) <= 0.1), np.sqrt(np.mean(d ** 2, axis=0))


def test_product_file(mini_mission, out_root):
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    path, summary = _rectified(folder, out_root, "nadir")
    ds = gdal.Open(str(path))
    assert ds.RasterCount == 2 and ds.GetRasterBand(2).GetColorInterpretation() == gdal.GCI_AlphaBand
    md = ds.GetMetadata()
    assert md["THREELINE_PRODUCT"] == "rectified" and md["THREELINE_STRIP"] == "strip01"
    assert md["THREELINE_CHANNEL"] == "nadir"
    assert md["THREELINE_CALIBRATION"].startswith("calibration.json sha256=")
    assert float(md["THREELINE_PLANE_H"]) == pytest.approx(grid.plane_h, abs=1e-3)
    assert float(md["THREELINE_TRACK_DEG"]) == pytest.approx(grid.track_deg, abs=1e-5)
    assert md["AREA_OR_POINT"] == "Area"
    assert ds.GetRasterBand(1).GetOverviewCount() >= 2
    assert ds.GetRasterBand(1).GetBlockSize() == [512, 512]
    assert ds.GetMetadata("IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
    assert "32611" in ds.GetSpatialRef().GetAuthorityCode(None)
    alpha = ds.GetRasterBand(2).ReadAsArray()
    assert 0.3 < np.mean(alpha == 255) < 0.95
    assert not list(out_root.glob(".*tmp*"))


def test_window_entry_point_reproduces_the_product(mini_mission, out_root):
    """rectify_window alone (reading its own source lines, as a task of another executor
    would) gives exactly the pixels and alpha that the product's band loop wrote."""
    folder, _ = mini_mission
    m, cal, model, crs, grid = _setup(folder)
    path, _ = _rectified(folder, out_root, "nadir")
    _, img, alpha = _read(path)
    geom = R.ChannelGeometry(model, "nadir", grid, crs)
    source = R.SourceLines(m.strip("strip01").images["nadir"])
    st = R.RectifySettings()
    c1, r1 = min(grid.cols, st.band_cols), min(grid.rows, st.window_rows)   # the loop's first window
    data, valid = R.rectify_window(geom, source, 0, c1, 0, r1, st)
    assert 0.3 < valid.mean() < 1.0
    assert np.array_equal(valid, alpha[:r1, :c1] == 255)
    assert np.array_equal(data[valid], img[:r1, :c1][valid])


def test_bad_parameters_are_named(mini_mission, tmp_path):
    folder, _ = mini_mission
    out = tmp_path / "r.tif"
    with pytest.raises(InputError, match="no strip 'nope'"):
        R.rectify(folder, out, strip="nope")
    with pytest.raises(InputError, match="no channel 'red'"):
        R.rectify(folder, out, channel="red")
    with pytest.raises(InputError, match="PIXEL_SIZE"):
        R.rectify(folder, out, pixel_size=0.0)
    with pytest.raises(InputError, match="HEIGHT 5000.0 m is far outside the terrain"):
        R.rectify(folder, out, height=5000.0)
    with pytest.raises(InputError, match="HEIGHT -3000.0 m is far outside"):
        R.rectify(folder, out, height=-3000.0)
    with pytest.raises(OutputError, match="inside the mission folder"):
        R.rectify(folder, folder / "rect.tif")
    assert not out.exists() and not list(tmp_path.iterdir())


def test_a_mission_crs_not_in_metres_is_refused(mini_mission, tmp_path):
    """Grids in degrees (EPSG:4326) or US feet (EPSG:2229) are refused by every product
    with the CRS named (a geographic mission gave a 1 x 1 rectified image and ortho)."""
    import json
    import shutil
    from threeline.core.products import dtm as D
    from threeline.core.products import ortho as O
    folder, _ = mini_mission
    for crs, what in (("EPSG:4326", "geographic"), ("EPSG:2229", "US survey foot")):
        mission = tmp_path / crs.replace(":", "_") / "mission"
        shutil.copytree(folder, mission, ignore=shutil.ignore_patterns("*.tif"))
        doc = json.loads((mission / "mission.json").read_text(encoding="utf-8"))
        doc["crs"] = crs
        (mission / "mission.json").write_text(json.dumps(doc), encoding="utf-8")
        out = tmp_path / "out.tif"
        for run in (lambda: R.rectify(mission, out), lambda: D.dtm(mission, out),
                    lambda: O.ortho(mission, out, str(folder / "truth" / "dem.tif"))):
            with pytest.raises(InputError, match=f"mission CRS {crs} .*{what}.*grids in metres"):
                run()
        assert not out.exists()


class _Feedback:
    """Cancels once the progress has passed ``at_percent`` (the rectification's windows
    under way, whatever the machine's speed)."""

    def __init__(self, at_percent):
        self.at, self.percent, self.canceled_at = at_percent, 0.0, None

    def setProgress(self, percent):  # noqa: N802
        self.percent = percent

    def isCanceled(self):  # noqa: N802
        if self.percent > self.at:
            self.canceled_at = self.canceled_at or time.monotonic()
            return True
        return False


def test_cancel_stops_quickly_and_leaves_no_file(mini_mission, tmp_path):
    folder, _ = mini_mission
    fb = _Feedback(at_percent=30.0)
    with pytest.raises(Canceled):
        R.rectify(folder, tmp_path / "c.tif", channel="nadir", progress=fb,
                  settings=R.RectifySettings(band_cols=512, window_rows=512))
    assert time.monotonic() - fb.canceled_at < 2.0
    assert list(tmp_path.iterdir()) == []


def test_a_failing_window_stops_the_run_and_its_queued_windows(mini_mission, tmp_path, monkeypatch):
    """The band pipeline keeps two bands of windows in the pool: a window that fails
    stops the run with its error, the windows still queued do not run, no file is left."""
    folder, _ = mini_mission
    real, calls, fail_at = R.rectify_window, [], []

    def window(*args, **kwargs):
        calls.append(args[2:6])
        if len(calls) == (fail_at[0] if fail_at else 0):
            raise OutputError("window 3 failed")
        return real(*args, **kwargs)

    monkeypatch.setattr(R, "rectify_window", window)
    st = R.RectifySettings(band_cols=512, window_rows=128)
    (tmp_path / "ok").mkdir()
    R.rectify(folder, tmp_path / "ok" / "f.tif", channel="nadir", settings=st)
    first_band = sum(1 for c in calls if c[0] == 0)
    assert first_band >= 8 and len(calls) > first_band
    calls.clear()
    fail_at.append(3)
    (tmp_path / "bad").mkdir()
    with pytest.raises(OutputError, match="window 3 failed"):
        R.rectify(folder, tmp_path / "bad" / "f.tif", channel="nadir", settings=st)
    assert list((tmp_path / "bad").iterdir()) == []
    # after the failure at most the windows the workers had already taken are run
    assert len(calls) <= 3 + 2 * R.workers()
