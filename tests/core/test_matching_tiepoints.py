"""Tie points end to end on a rendered one-strip mission with known geometry: the
images are rendered from the real NIR texture on the plane U = 1200 m with the truth
model (turbulent flight), the mission's a priori boresight is wrong by ~0.2 deg, and
a featureless field is painted into the texture (tests/core/matching_synth.py).

The ``simulated`` tests run the whole step (run_tiepoints, default options: no DEM,
no plate size) on the current simulator's standard mini mission (sim_fixtures,
seed 7: real relief, plates of 3 GSD on dark surrounds, turbulent flight) and check
targets, tie points and the refined prediction boresight against its truth/."""
import numpy as np
import pytest
from osgeo import gdal, ogr

from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.mission_io import load_mission
from threeline.core.matching.evaluation import summarize, summarize_heights, tie_point_errors, tie_point_heights
from threeline.core.errors import InputError
from threeline.core.ins.orientation import strip_models
from threeline.core.matching.tiepoints import (MULTI_RAY, NO_TEXTURE, TiePointSettings, find_tie_points,
                                               run_tiepoints)

from feedback import Feedback
from matching_synth import write_rendered_mission

ERROR_DEG = (0.2, -0.15, 0.25)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rendered")
    path, truth, surface = write_rendered_mission(folder / "m", noise=1.5, boresight_error_deg=ERROR_DEG,
                                                  n_lines=800, flat_field=(-700.0, -100.0))
    mission = load_mission(path)
    res = find_tie_points(mission, TiePointSettings(cell=64), surface=surface)
    return mission, truth, surface, res


def test_tie_points_match_the_truth_projections(rendered):
    mission, truth, surface, res = rendered
    ids, strip, channel, err, ok = tie_point_errors(res.measurements, {"strip01": truth}, surface)
    s = summarize(err, ok)
    assert s["n"] > 120
    assert s["wrong_fraction"] < 0.01, s
    assert s["rms_line_px"] < 0.1 and s["rms_sample_px"] < 0.1, s
    assert set(channel) == {"forward", "backward"}
    assert np.any(res.rays >= 3)                       # multi-ray points where all channels overlap
    # every observation of a tie point has a distinct channel, ids are unique per point
    m = res.measurements
    keys = list(zip(m.ids, m.strip, m.channel))
    assert len(set(keys)) == len(keys)
    assert np.all(m.source == "tie")


def test_prediction_boresight_is_recovered(rendered):
    mission, truth, surface, res = rendered
    refined = res.models["strip01"].boresight
    # the a priori (strip.json) was truth + ERROR; the refinement removes it
    np.testing.assert_allclose(np.degrees(refined - truth.boresight), 0.0, atol=0.03)
    apriori = strip_models(mission)["strip01"].boresight
    np.testing.assert_allclose(np.degrees(apriori - truth.boresight), ERROR_DEG, atol=1e-9)


def test_featureless_field_is_reported_not_matched(rendered):
    mission, truth, surface, res = rendered
    cov = res.coverage["strip01"]
    assert np.sum(cov == NO_TEXTURE) >= 10
    assert np.sum(cov >= 2) > 0.5 * cov.size
    # no tie point lies in the painted field: their ground E is outside (-700, -100)
    e = res.ground_m[:, 0]
    margin = 64 * 3.0            # a cell may straddle the field's edge
    assert not np.any((e > -700 + margin) & (e < -100 - margin))
    # the cells marked without texture are those over the field
    from threeline.core.geometry.projection import image_to_ground
    r, c = np.nonzero(cov == NO_TEXTURE)
    X, hit = image_to_ground(truth, "nadir", (r + 0.5) * 64, np.minimum((c + 0.5) * 64, 999), surface)
    assert np.mean((X[:, 0] > -700 - margin) & (X[:, 0] < -100 + margin)) > 0.8


def test_run_tiepoints_writes_spec_outputs(rendered, tmp_path):
    mission, truth, surface, res = rendered
    out = tmp_path / "measurements.csv"
    gpkg = tmp_path / "tie_points.gpkg"
    cov = tmp_path / "coverage"
    s = run_tiepoints(mission.path, str(out), gpkg=str(gpkg), coverage_folder=str(cov),
                      settings=TiePointSettings(cell=96), signalized=False)
    m = read_measurements(str(out))
    assert len(m) == s["observations"] and s["tie_points"] > 30
    assert set(m.source) == {"tie"}
    assert all(i.startswith("T") and len(i) == 7 for i in m.ids)
    ds = ogr.Open(str(gpkg))
    lyr = ds.GetLayer(0)
    assert lyr.GetFeatureCount() == s["tie_points"]
    assert "32611" in lyr.GetSpatialRef().ExportToWkt() or lyr.GetSpatialRef().GetAuthorityCode(None) == "32611"
    f = lyr.GetNextFeature()
    assert f.GetField("rays") >= 2
    tif = gdal.Open(str(cov / "coverage_strip01.tif"))
    arr = tif.ReadAsArray()
    assert arr.max() <= MULTI_RAY and tif.GetMetadata()["cell_px"] == "96"
    assert (cov / "coverage_strip01.png").exists()


def test_bad_selection_is_a_clear_error(rendered):
    mission, truth, surface, res = rendered
    with pytest.raises(ValueError, match="no strip selected"):
        find_tie_points(mission, TiePointSettings(strips=["nope"]), surface=surface)
    with pytest.raises(ValueError, match="reference channel"):
        find_tie_points(mission, TiePointSettings(channels=["forward", "backward"]), surface=surface)


def test_signalized_plates_are_found_in_every_channel(tmp_path):
    """White 9 m plates painted into the ground texture of a rendered mission: every
    plate image inside the strips is found near the truth projection of its centre.
    The renderer point-samples the bicubically interpolated ground texture (no footprint
    integration), so the plate model is rendered with one ray per pixel (render_sub=1)
    and a PSF standing for the interpolation's blur."""
    from geometry_fixtures import make_model
    from threeline.core.matching.prediction import cached_pose_model
    from threeline.core.matching.targets import TargetSettings, detect_targets
    from threeline.core.matching.tiepoints import _load
    from threeline.core.geometry.projection import ground_to_image, image_to_ground
    from threeline.core.geometry.terrain import HorizontalPlane
    truth = make_model(turbulent=True, n_lines=800, pitch_amp_deg=0.25, correction=False)
    plane = HorizontalPlane(1200.0)
    rng = np.random.default_rng(4)
    X, _ = image_to_ground(truth, "nadir", rng.uniform(100, 700, 20), rng.uniform(30, 970, 20), plane)
    path, truth, surface = write_rendered_mission(tmp_path / "plates", noise=1.0, n_lines=800, plates=X[:, :2])
    mission = load_mission(path)
    images = {}
    ids = np.array([f"P{i}" for i in range(len(X))], object)
    st = TargetSettings(plate_size_m=9.0, psf_sigma_px=0.5, boresight_sigma_deg=0.05, render_sub=1)
    meas, report = detect_targets({"strip01": cached_pose_model(truth)}, lambda s, c: _load(mission, s, c, images),
                                  ids, X, st, surface=surface)
    assert set(meas.source) == {"auto"}
    errors, visible = [], 0
    for c in ("forward", "nadir", "backward"):
        l, s, f = ground_to_image(truth, c, X)
        inside = (f == 0) & (l > 15) & (l < 785) & (s > 15) & (s < 985)
        visible += inside.sum()
        for i in np.flatnonzero(inside):
            k = (meas.ids == ids[i]) & (meas.channel == c)
            if k.any():
                errors.append([meas.line[k][0] - l[i], meas.sample[k][0] - s[i]])
    errors = np.array(errors)
    assert visible > 30
    assert len(errors) >= 0.98 * visible
    assert len(meas) <= visible + 2                       # no spurious detections
    assert np.all(np.abs(errors) < 1.0)
    # point-sampled plate edges alias (steps of a pixel at 3 px plates): the simulator's
    # footprint-integrated images give 0.1 px (bench/RESULTS.md); here 0.3 px is the bound
    assert np.sqrt(np.mean(errors ** 2)) < 0.3


# ---- a mission of the simulator (core/simulation), default options --------------------------
from sim_fixtures import mini_mission, simulation_json  # noqa: E402,F401


def _truth_models_and_surface(folder):
    """Truth geometry of a simulated mission: truth/<strip>/trajectory.csv with the
    boresight and lever arms of truth/calibration.json (no INS corrections: the truth
    trajectory has none), and the simulator's exact terrain (simulation.json)."""
    import json
    from threeline.core.io.calibration_io import read_calibration
    from threeline.core.io.trajectory_io import read_trajectory
    from threeline.core.simulation.scene import place_terrain
    mission = load_mission(str(folder / "mission.json"))
    cal = read_calibration(str(folder / "truth" / "calibration.json"))
    cal.strips = {}
    trajs = {s: read_trajectory(str(folder / "truth" / s / "trajectory.csv")) for s in mission.strip_names}
    t = json.loads((folder / "simulation.json").read_text())["terrain"]
    _, surface, _ = place_terrain(t["dem"], mission.frame(), t["surface_bounds_m"], t["base_height_m"],
                                  t["relief_scale"], t["surface_spacing_m"])
    return strip_models(mission, calibration=cal, trajectories=trajs), surface


@pytest.fixture(scope="module")
def simulated(mini_mission, tmp_path_factory):
    """run_tiepoints with its defaults (no DEM, no plate size, cells of 96 px) on the
    simulator's standard mini mission (seed 7): (folder, summary, measurements
    written)."""
    folder, _ = mini_mission
    out = tmp_path_factory.mktemp("tp_sim") / "measurements.csv"
    summary = run_tiepoints(str(folder / "mission.json"), str(out))
    return folder, summary, read_measurements(str(out))


def test_simulated_mission_targets_found_at_truth(simulated):
    folder, summary, m = simulated
    truth = read_measurements(str(folder / "truth" / "measurements.csv"))
    key = {(i, s, c): (l, p) for i, s, c, l, p in zip(truth.ids, truth.strip, truth.channel, truth.line, truth.sample)}
    auto = m.subset(m.source == "auto")
    found = {(i, s, c): (l, p) for i, s, c, l, p in zip(auto.ids, auto.strip, auto.channel, auto.line, auto.sample)}
    assert len(key) > 300
    assert sum(k in found for k in key) >= 0.98 * len(key), (len(found), len(key))
    assert all(k in key for k in found)                  # no detection of a plate not imaged
    e = np.array([np.subtract(found[k], key[k]) for k in found])
    assert np.sqrt(np.mean(np.sum(e ** 2, axis=1))) < 0.2
    assert np.max(np.hypot(*e.T)) < 0.8
    # the plate size is estimated from the images (simulation: 3 GSD; the estimate is
    # 7 % to 19 % large on the simulator's missions, see targets.estimate_plate_size)
    plate = simulation_json(folder)["radiance"]["plates"]["size_m"]
    assert abs(summary["plate_size_m"] - plate) < 0.25 * plate


def test_simulated_mission_tie_points_match_truth(simulated):
    folder, summary, m = simulated
    models, surface = _truth_models_and_surface(folder)
    tie = m.subset(m.source == "tie")
    ids, strip, channel, err, ok = tie_point_errors(tie, models, surface)
    s = summarize(err, ok)
    assert s["wrong_fraction"] < 0.01, s
    assert s["rms_px"] < 0.2, s
    assert set(channel) == {"forward", "backward"}
    # most interest points predicted into a channel are matched there: the single-strip
    # mission predicts nadir -> forward and nadir -> backward, each with real counts
    predicted = {pair: st for pair, st in summary["stats"].items() if "predicted" in st}
    assert {pair.split("/")[-1] for pair in predicted} == {"forward", "backward"}, summary["stats"]
    for pair, st in predicted.items():
        assert st["predicted"] > 100, (pair, st)
        assert st["matched"] >= 0.6 * st["predicted"], (pair, st)
    assert summary["tie_points"] > 100


def test_simulated_mission_tie_point_heights_within_a_third_of_the_gsd(simulated):
    """Issue 15: at run_tiepoints' defaults (no DEM: the prediction surface from the
    ground points; cells of 96 px) the tie points' rays (truth orientation) intersect
    within GSD/3 of the true surface for >= 95 % of them. Two-ray points cannot show
    an along-track parallax error in their residuals; they are the strip ends, beyond
    the ground points' hull, where the surface misses the relief. Before the spline
    surface and the LSM curvature terms 92.8 %, before the restart test of two-ray
    points 94.7 % (133 tie points, 86.8 % of the 38 two-ray ones); now 97.5 % (122,
    two-ray 96.3 %; bench/RESULTS.md)."""
    folder, summary, m = simulated
    models, surface = _truth_models_and_surface(folder)
    tie = m.subset(m.source == "tie")
    h = tie_point_heights(tie, models, surface)
    s = summarize_heights(h, simulation_json(folder)["parameters"]["gsd_m"])
    assert len(h.ids) == summary["tie_points"] > 100
    assert s["all"]["within_gsd_3"] >= 0.95, s["all"]
    assert abs(s["all"]["mean_m"]) < 0.1, s["all"]            # no height bias
    assert s["by_rays"]["3"]["within_gsd_3"] >= 0.97, s["by_rays"]
    assert s["by_rays"]["2"]["within_gsd_3"] >= 0.9, s["by_rays"]
    # the two-ray points were restart-tested, and the test rejected some
    tested = [v for v in summary["stats"].values() if "restart_tested" in v]
    assert tested and sum(v["restart_failed"] for v in tested) > 0, summary["stats"]
    e = tie_point_errors(tie, models, surface)
    assert summarize(e[3], e[4])["rms_px"] < 0.15                # image space: was 0.154 px


def test_simulated_mission_prediction_boresight_near_truth(simulated):
    folder, summary, m = simulated
    true = np.asarray(simulation_json(folder)["calibration_truth"]["boresight_deg"], float)
    # the refinement also absorbs the strip's INS attitude offsets (sigma 0.01, 0.01,
    # 0.03 deg in the simulator): 0.05 deg per axis
    refined = summary["prediction_boresight_deg"]
    assert set(refined) == set(load_mission(str(folder / "mission.json")).strip_names), refined
    for strip, b in refined.items():
        np.testing.assert_allclose(b, true, atol=0.05, err_msg=strip)


def test_strips_without_trajectory_use_the_mechanize_folder_or_are_mechanized(mini_mission, tmp_path):
    """A mission given as raw IMU/GPS only (the paper's set-up) still gets its tie
    points: the prediction (run_tiepoints' strip_models) uses threeline:mechanize's
    output folder, or mechanizes."""
    import shutil
    from threeline.core.io.trajectory_io import read_trajectory
    folder, _ = mini_mission
    mission = load_mission(str(folder / "mission.json"))
    s = mission.strips[0]
    stored = read_trajectory(s.trajectory_path)
    mech = tmp_path / "mech" / s.name
    mech.mkdir(parents=True)
    shutil.copy(s.trajectory_path, mech / "trajectory.csv")
    got = strip_models(mission, trajectories=str(tmp_path / "mech"))[s.name].interpolator.trajectory
    np.testing.assert_array_equal(got.time, stored.time)
    with pytest.raises(InputError, match=r"no trajectory of strip strip01 in"):
        strip_models(mission, trajectories=str(tmp_path))
    s.trajectory_path = None                                  # raw IMU/GPS only
    fb = Feedback()
    mech_traj = strip_models(mission, progress=fb)[s.name].interpolator.trajectory
    assert "mechanizing" in fb.infos[0] and fb.values[-1] == pytest.approx(100.0)
    truth = read_trajectory(str(folder / "truth" / s.name / "trajectory.csv"))
    t = s.line_times.time(np.array([0.0, s.line_times.n_lines - 1.0]))
    from threeline.core.ins.trajectory_comparison import compare_trajectories
    c = compare_trajectories(mech_traj, truth, mission.frame(), t[0], t[1])
    pos = c["position_rms_m"] if isinstance(c, dict) else c.position_rms_m
    assert pos < 0.2
