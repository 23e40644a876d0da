"""Core of the desktop's geometry (no QGIS): tabulated poses agree with the sensor
model, footprints enclose what the strip images, linked views and the rectified link
invert each other, LSM refinement across channels finds the truth."""
import numpy as np
import pytest

from sim_fixtures import make_mission
from threeline.core.geometry.footprint import footprint_m, mission_surface, perspective_centres_m
from threeline.core.geometry.pose_table import PoseTable
from threeline.core.geometry.projection import ground_to_image
from threeline.core.ins.orientation import strip_models
from threeline.core.io.image_io import read_image
from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.mission_io import load_mission
from threeline.core.measurement.refine import refine_lsm
from threeline.core.measurement.transfer import LinkedViews


@pytest.fixture(scope="module")
def desk(tmp_path_factory):
    folder, _ = make_mission(tmp_path_factory, "desk", n_lines=1100, n_points=60)
    mission = load_mission(folder)
    model = strip_models(mission, folder / "truth" / "calibration.json")["strip01"]
    truth = read_measurements(folder / "truth" / "measurements.csv")
    return folder, mission, model, truth


def test_cached_poses_agree_with_the_model(desk):
    _, _, model, _ = desk
    cached = PoseTable(model, outside="model")
    lines = np.random.default_rng(0).uniform(-40, model.n_lines + 40, 500)
    X0, R = model.pose(lines)
    X1, R1 = cached.pose(lines)
    assert np.abs(X1 - X0).max() < 2e-3                 # m
    assert np.abs(R1 - R).max() < 1e-6                  # rad
    far = np.array([-500.0, model.n_lines + 500.0])     # outside the table: the model itself
    assert np.allclose(cached.pose(far)[0], model.pose(far)[0])
    assert cached.camera is model.camera and cached.n_lines == model.n_lines


def test_footprint_encloses_the_imaged_points(desk):
    from matplotlib.path import Path
    _, mission, model, truth = desk
    surface = mission_surface(mission)
    X = mission.mission_crs().crs_to_m(mission.ground_points.xyz)
    for c in ("forward", "nadir", "backward"):
        ring = footprint_m(model, c, surface)
        assert np.allclose(ring[0], ring[-1])
        path = Path(ring[:, :2])
        l, s, f = ground_to_image(model, c, X)
        inside = path.contains_points(X[:, :2])
        assert np.array_equal(inside, f == 0), c
    pc = perspective_centres_m(model)
    assert len(pc) > 100 and np.all(pc[:, 2] > 1500)


def test_linked_views_on_the_dem_predict_the_truth(desk):
    folder, mission, model, truth = desk
    lv = LinkedViews(PoseTable(model, outside="model"), mission_surface(mission, folder / "truth" / "dem.tif"))
    err = []
    for i in np.flatnonzero(truth.channel == "nadir"):
        X, out = lv.transfer("nadir", truth.line[i], truth.sample[i])
        for c, (l, s, f) in out.items():
            j = np.flatnonzero((truth.ids == truth.ids[i]) & (truth.channel == c))
            if len(j):
                assert f == 0
                err.append([l - truth.line[j[0]], s - truth.sample[j[0]]])
    err = np.abs(np.array(err))
    assert len(err) > 60 and err.max() < 0.5


def test_lsm_refinement_against_a_measured_channel(desk):
    folder, mission, model, truth = desk
    cm = PoseTable(model, outside="model")
    surface = mission_surface(mission, folder / "truth" / "dem.tif")
    imgs = {c: read_image(mission.strip("strip01").images[c]) for c in ("nadir", "forward")}
    err = []
    rng = np.random.default_rng(5)
    for i in np.flatnonzero(truth.channel == "nadir")[::3]:
        j = np.flatnonzero((truth.ids == truth.ids[i]) & (truth.channel == "forward"))
        if not len(j):
            continue
        t = np.array([truth.line[j[0]], truth.sample[j[0]]])
        r = refine_lsm(imgs["nadir"], cm, "nadir", (truth.line[i], truth.sample[i]), imgs["forward"], cm, "forward",
                       t + rng.uniform(-1.5, 1.5, 2), surface)
        if r.ok:
            err.append(r.position - t)
    err = np.abs(np.array(err))
    assert len(err) >= 15 and np.sqrt(np.mean(err ** 2)) < 0.3 and np.median(err) < 0.2


def test_linked_transfer_agrees_with_the_strip_wide_search(desk):
    """The cursor link (secant guess + Newton) finds the same image points as the
    strip-wide search of ground_to_image, and its guess is nearer the root than the
    constant line offset between the channels it starts from."""
    folder, mission, model, _ = desk
    lv = LinkedViews(PoseTable(model, outside="model"), mission_surface(mission, folder / "truth" / "dem.tif"))
    rng = np.random.default_rng(5)
    n = model.n_lines
    det = model.camera.channel("nadir").detectors
    start_err, guess_err = [], []
    for line, sample in zip(rng.uniform(0.15 * n, 0.85 * n, 25), rng.uniform(0.1 * det, 0.9 * det, 25)):
        X, out = lv.transfer("nadir", line, sample)
        assert X is not None
        for c, (l, s, f) in out.items():
            l0, s0, f0 = ground_to_image(lv.model, c, X[None])
            if f0[0] != 0:
                continue
            assert f == 0 and abs(l - l0[0]) < 1e-4 and abs(s - s0[0]) < 1e-4, (c, line, sample)
            g0 = line + lv._offsets[("nadir", c)]
            start_err.append(abs(g0 - l0[0]))
            guess_err.append(abs(lv.better_guess(X[None], c, np.array([g0]))[0] - l0[0]))
    assert len(guess_err) > 30
    assert np.median(guess_err) < 0.1 * np.median(start_err) and np.median(guess_err) < 0.5
