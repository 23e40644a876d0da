"""Point determination (core/products/intersect.py) against the simulator's truth:
plane measurements on h = H (rectified images) and original-pixel measurements,
weighted least-squares intersection, honest sigmas, the blunder test, named left-outs."""
import os

import numpy as np
import pytest
from sim_fixtures import make_mission

from threeline.core.geodesy.crs import MissionCrs
from threeline.core.geometry import projection as pj
from threeline.core.geometry.terrain import EllipsoidalHeightSurface
from threeline.core.ins.orientation import strip_models
from threeline.core.io.errors import MissionFileError
from threeline.core.io.ground_points_io import read_ground_points
from threeline.core.io.intersected_points_io import read_intersected_points
from threeline.core.io.measurements_io import Measurements, read_measurements, write_measurements
from threeline.core.io.mission_io import load_mission
from threeline.core.io.rectified_measurements_io import (RectifiedMeasurements, read_rectified_measurements,
                                                         write_rectified_measurements)
from threeline.core.products.intersect import (BackProjector, Rays, back_project, intersect_points,
                                               read_point_measurements, run_intersect)
from threeline.core.simulation.measurements import noisy_measurements, rectified_measurements, truth_models


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """The mini mission (images not rendered: geometry only) with its truth."""
    folder, _ = make_mission(tmp_path_factory, "intersect_geometry", render_images=False)
    mission = load_mission(folder / "mission.json")
    truth = folder / "truth"
    gp = read_ground_points(truth / "ground_points.csv")
    return {"folder": folder, "mission": mission, "crs": mission.mission_crs(), "gp": gp,
            "meas": read_measurements(truth / "measurements.csv"),
            "true": truth_models(mission, truth),
            "models": strip_models(mission, truth / "calibration.json"),
            "height": float(np.mean(gp.xyz[:, 2]))}


def _errors(sim, res):
    idx = {p: k for k, p in enumerate(sim["gp"].ids)}
    return res.xyz - sim["gp"].xyz[[idx[p] for p in res.ids]]


def _intersect(sim, rect, **kw):
    rays, left = back_project(sim["models"], sim["crs"], rect)
    return intersect_points(sim["models"], rays, sim["crs"], **kw), rays, left


def test_plane_surface_is_constant_ellipsoidal_height(sim):
    frame = sim["crs"].frame
    surf = EllipsoidalHeightSurface(300.0, frame)
    X0 = np.array([[0.0, 0.0, 2300.0], [3000.0, -2000.0, 2200.0]])
    d = np.array([[0.1, -0.2, -1.0], [-0.3, 0.4, -1.0]])
    X, ok = surf.intersect(X0, d)
    assert ok.all()
    _, _, h = frame.m_to_geodetic(X)
    np.testing.assert_allclose(h, 300.0, atol=1e-6)
    # on the ray, and not the tangent plane U = 300 - h0 (the Earth curves 0.7 m over 3.6 km)
    lam = (X - X0) / d
    np.testing.assert_allclose(lam, lam[:, :1].repeat(3, axis=1), rtol=1e-9)
    assert abs(X[1, 2] - (300.0 - frame.h0)) > 0.5
    np.testing.assert_allclose(surf.height_m(X[:, 0], X[:, 1]), X[:, 2], atol=1e-6)


def test_back_projection_matches_the_full_search(sim):
    """BackProjector (cached grid + multi-channel Newton) = ground_to_image's search."""
    rect, _ = rectified_measurements(sim["true"], sim["crs"], sim["meas"], sim["height"])
    proj = BackProjector(sim["models"], sim["crs"])
    lines, samples, flags = proj.project(rect.strip, rect.channel, rect.xyz)
    X_m = sim["crs"].crs_to_m(rect.xyz)
    for ch in ("forward", "nadir", "backward"):
        k = np.flatnonzero(rect.channel == ch)
        l2, s2, f2 = pj.ground_to_image(sim["models"]["strip01"], ch, X_m[k])
        np.testing.assert_array_equal(flags[k], f2)
        ok = f2 == 0
        assert np.max(np.abs(lines[k][ok] - l2[ok])) < 1e-6
        assert np.max(np.abs(samples[k][ok] - s2[ok])) < 1e-6
    # the plane point of a truth pixel goes back to that pixel
    ok = flags == 0
    assert ok.mean() > 0.95
    assert np.max(np.abs(lines[ok] - sim["meas"].line[ok])) < 1e-6
    assert np.max(np.abs(samples[ok] - sim["meas"].sample[ok])) < 1e-6


def test_noise_free_plane_points_give_the_truth(sim):
    rect, hit = rectified_measurements(sim["true"], sim["crs"], sim["meas"], sim["height"])
    assert hit.all()
    res, rays, left = _intersect(sim, rect)
    ids = set(sim["meas"].ids)
    assert len(res.ids) == len(ids) and not res.left_out
    err = _errors(sim, res)
    assert np.max(np.abs(err)) < 0.01                 # every point within 1 cm (control and check)
    assert np.max(res.rmse_px) < 1e-4
    roles = {p: r for p, r in zip(sim["gp"].ids, sim["gp"].role)}
    assert {roles[p] for p in res.ids} == {"control", "check"}
    # a left-out ray (double image of its plane point) is named, its point kept with 2 rays
    for r in left:
        assert "more than once" in r["reason"] and r["id"] in ids
        assert res.n_rays[list(res.ids).index(r["id"])] == 2


def test_sigmas_are_honest_with_noise_on_the_plane(sim):
    """0.3 px (of the original pixel's footprint) on the plane: error/sigma RMS ~ 1 per axis."""
    rect, _ = rectified_measurements(sim["true"], sim["crs"], sim["meas"], sim["height"], sigma_px=0.3,
                                     rng=np.random.default_rng(11))
    assert np.all(np.isfinite(rect.sigma_m)) and 0.5 < np.median(rect.sigma_m) < 1.5   # 3 m GSD
    res, _, _ = _intersect(sim, rect)
    assert len(res.ids) >= 150
    ratio = np.sqrt(np.mean((_errors(sim, res) / res.sigma) ** 2, axis=0))
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio
    # and the ray residuals are of the size of the noise (0.3 px, fewer with 3 of 6 redundant)
    assert 0.1 < np.median(res.rmse_px) < 0.35


def test_sigmas_are_honest_with_pixel_noise(sim):
    noisy = noisy_measurements(sim["meas"], 0.3, np.random.default_rng(5))
    res = intersect_points(sim["models"], Rays.from_measurements(noisy), sim["crs"])
    ratio = np.sqrt(np.mean((_errors(sim, res) / res.sigma) ** 2, axis=0))
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


def test_pixel_input_gives_the_same_points_as_plane_input(sim, tmp_path):
    noisy = noisy_measurements(sim["meas"], 0.3, np.random.default_rng(8))
    # the plane points of these very pixels (no sigma_m: weighted as 0.3 px, like sigma_px)
    rect, _ = rectified_measurements(sim["models"], sim["crs"], noisy, sim["height"])
    write_measurements(tmp_path / "measurements.csv", noisy)
    write_rectified_measurements(tmp_path / "rectified.csv", rect)
    a = read_point_measurements(tmp_path / "measurements.csv")
    b = read_point_measurements(tmp_path / "rectified.csv")
    assert isinstance(a, Measurements) and isinstance(b, RectifiedMeasurements)
    ra = intersect_points(sim["models"], Rays.from_measurements(a), sim["crs"])
    rb, _, left = _intersect(sim, b)
    common = [p for p in ra.ids if p not in {r["id"] for r in left}]
    ia, ib = ([list(r.ids).index(p) for p in common] for r in (ra, rb))
    assert len(common) > 150
    assert np.max(np.abs(ra.xyz[ia] - rb.xyz[ib])) < 1e-4
    np.testing.assert_allclose(ra.sigma[ia], rb.sigma[ib], rtol=1e-5)
    np.testing.assert_allclose(ra.rmse_px[ia], rb.rmse_px[ib], atol=1e-5)


def test_blunder_on_one_ray_is_detected_and_rejected(sim):
    noisy = noisy_measurements(sim["meas"], 0.3, np.random.default_rng(21))
    full = [p for p in dict.fromkeys(noisy.ids) if np.count_nonzero(noisy.ids == p) == 3][:12]
    chans = ("forward", "nadir", "backward")
    bad, blunder = {}, np.zeros(len(noisy))
    for k, p in enumerate(full):
        i = int(np.flatnonzero((noisy.ids == p) & (noisy.channel == chans[k % 3]))[0])
        blunder[i] = 5.0 if k % 2 else -5.0            # 5 px across track
        bad[p] = chans[k % 3]
    noisy.sample += blunder
    res = intersect_points(sim["models"], Rays.from_measurements(noisy), sim["crs"])
    found = {r["id"]: r["channel"] for r in res.rejections}
    assert found == bad                                   # the right ray of each, no other
    for r in res.rejections:
        assert abs(r["w_sample"]) > 3.29
    # re-intersected from the 2 good rays: the point is good again, the blunder shows in
    # the rejected ray's residual against it
    err = _errors(sim, res)
    k = [list(res.ids).index(p) for p in bad]
    assert np.all(np.abs(err[k] / res.sigma[k]) < 4.5)
    assert np.all(res.n_rays[k] == 2)
    rej = np.flatnonzero(res.rejected)
    np.testing.assert_array_equal(rej, np.flatnonzero(blunder))
    assert np.all(-res.residuals[rej, 1] * np.sign(blunder[rej]) > 3.0)    # computed - observed


def test_line_blunder_is_pinned_or_the_point_left_out_never_misattributed(sim):
    """A single-strip point has 3 line coordinates for 2 unknowns (along track, height):
    a line blunder shows in all three rays alike and only the small sample coupling
    (crab, attitude) can point to the ray. Either the right ray is rejected or the point
    is left out whole and named; a good ray is never rejected in its place."""
    noisy = noisy_measurements(sim["meas"], 0.3, np.random.default_rng(22))
    full = [p for p in dict.fromkeys(noisy.ids) if np.count_nonzero(noisy.ids == p) == 3][:15]
    chans = ("forward", "nadir", "backward")
    bad = {}
    for k, p in enumerate(full):
        i = int(np.flatnonzero((noisy.ids == p) & (noisy.channel == chans[k % 3]))[0])
        noisy.line[i] += 5.0
        bad[p] = chans[k % 3]
    res = intersect_points(sim["models"], Rays.from_measurements(noisy), sim["crs"])
    rejected = {r["id"]: r["channel"] for r in res.rejections if r["id"] in bad}
    left = {r["id"]: r["reason"] for r in res.left_out}
    assert all(rejected[p] == bad[p] for p in rejected)              # never a good ray instead
    assert set(left) <= set(bad)
    assert all("not attributable" in left[p] and f"strip01/{p}/forward" in left[p] for p in left)
    # the rest went undetected: |w| below the critical value (a forward or backward line
    # coordinate can have a redundancy number of a few per cent in this geometry)
    missed = set(bad) - set(rejected) - set(left)
    assert len(missed) <= len(bad) // 3
    for p in missed:
        rows = np.flatnonzero(noisy.ids == p)
        assert np.nanmax(np.abs(res.w[rows])) <= 3.29


def test_one_ray_ids_are_named_not_dropped(sim):
    m = sim["meas"]
    p, q = m.ids[0], m.ids[-1]
    keep = ~(((m.ids == p) & (m.channel != "nadir")) | (m.ids == q) & (m.channel == "forward"))
    res = intersect_points(sim["models"], Rays.from_measurements(m.subset(keep)), sim["crs"])
    left = {r["id"]: r["reason"] for r in res.left_out}
    assert set(left) == {p}
    assert "1 ray" in left[p] and f"strip01/{p}/nadir" in left[p]
    assert q in set(res.ids)
    assert res.n_rays[list(res.ids).index(q)] == 2


def test_double_images_are_left_out_and_named():
    """Strong pitch oscillation (pitch rate > V/H): plane points imaged twice by a channel."""
    from geometry_fixtures import ORIGIN, make_model
    from threeline.core.geodesy.local_frame import LocalFrame

    frame = LocalFrame(*ORIGIN)
    model = make_model(turbulent=True, pitch_amp_deg=3.0, correction=False, frame=frame)
    crs = MissionCrs("EPSG:32611", frame)
    rng = np.random.default_rng(4)
    n = 300
    lines = rng.uniform(50, model.n_lines - 50, n)
    samples = rng.uniform(20, 980, n)
    X, ok = pj.image_to_ground(model, "nadir", lines, samples, EllipsoidalHeightSurface(1250.0, frame))
    rect = RectifiedMeasurements(np.array([f"D{k}" for k in range(n)], object), np.full(n, "s", object),
                                 np.full(n, "nadir", object), crs.m_to_crs(X))
    rays, left = back_project({"s": model}, crs, rect)
    double = [r for r in left if "more than once" in r["reason"]]
    assert len(double) > 0.2 * n
    assert len(rays) + len(left) == n
    # the flags agree with the full search
    _, _, flags = pj.ground_to_image(model, "nadir", X)
    assert {r["id"] for r in double} == {f"D{k}" for k in np.flatnonzero(flags & pj.DOUBLE)}


def test_run_intersect_writes_reopenable_files(sim, tmp_path):
    rect, _ = rectified_measurements(sim["true"], sim["crs"], sim["meas"], sim["height"], sigma_px=0.3,
                                     rng=np.random.default_rng(2))
    path = tmp_path / "rectified_measurements.csv"
    write_rectified_measurements(path, rect)
    back = read_rectified_measurements(path)
    np.testing.assert_allclose(back.xyz, rect.xyz, rtol=0, atol=1e-9)
    out, resid = tmp_path / "out" / "points.csv", tmp_path / "out" / "residuals.csv"
    os.makedirs(out.parent)
    messages = []

    class Feedback:
        def pushInfo(self, m):  # noqa: N802
            messages.append(m)

        pushWarning = pushInfo  # noqa: N815

    summary = run_intersect(sim["folder"], sim["folder"] / "truth" / "calibration.json", path, out,
                            residuals=resid, progress=Feedback())
    pts = read_intersected_points(out)
    assert len(pts) == summary["points"] > 150
    assert out.read_text().startswith("id,x,y,z,sigma_x,sigma_y,sigma_z,rays,rmse_px\n")
    idx = {p: k for k, p in enumerate(sim["gp"].ids)}
    err = pts.xyz - sim["gp"].xyz[[idx[p] for p in pts.ids]]
    assert np.sqrt(np.mean(err ** 2)) < 3.0 and np.all(pts.sigma > 0)
    rows = resid.read_text().splitlines()
    assert rows[0].startswith("id,strip,channel,line,sample,residual_line_px,residual_sample_px,rejected")
    assert len(rows) - 1 == summary["rays"]
    for r in summary["rays_left_out"]:
        assert any(r["id"] in m and "rectified_measurements.csv line" in m for m in messages)
    assert sorted(os.listdir(out.parent)) == ["points.csv", "residuals.csv"]     # no temporaries


def test_unknown_strip_and_channel_name_file_line_column(sim, tmp_path):
    rect, _ = rectified_measurements(sim["true"], sim["crs"], sim["meas"].subset(slice(0, 6)), sim["height"])
    rect.strip[3] = "strip99"
    path = tmp_path / "r.csv"
    write_rectified_measurements(path, rect)
    with pytest.raises(MissionFileError, match=r"r\.csv, line 5, column 'strip': unknown strip 'strip99'"):
        run_intersect(sim["folder"], None, path, tmp_path / "p.csv")
    rect.strip[3], rect.channel[1] = "strip01", "infrared"
    write_rectified_measurements(path, rect)
    with pytest.raises(MissionFileError, match=r"line 3, column 'channel': strip 'strip01' has no channel 'infrared'"):
        run_intersect(sim["folder"], None, path, tmp_path / "p.csv")
    assert not (tmp_path / "p.csv").exists()


@pytest.mark.parametrize("text, where", [
    ("id,strip,channel,x,y,h\nA,s,nadir,1,2,3\nB,s,nadir,abc,2,3\n", "line 3, column 'x'"),
    ("id,strip,channel,x,y,h,sigma_m\n# c\nA,s,nadir,1,2,3,\nB,s,nadir,1,2,3,-0.2\n", "line 4, column 'sigma_m'"),
    ("id,strip,channel,x,y,h,sigma_m\nA,s,nadir,1,2,3,x1\n", "line 2, column 'sigma_m'"),
    ("id,strip,channel,x,y,h\nA,s,nadir,1,2,3\nA,s,nadir,1,2,4\n", "line 3, column 'id'"),
    ("id,strip,channel,x,y,h\nA,s,nadir,1,2,\n", "line 2, column 'h'"),
    ("id,strip,channel,x,y\nA,s,nadir,1,2\n", "line 1"),
])
def test_bad_files_give_file_line_column(tmp_path, text, where):
    path = tmp_path / "rm.csv"
    path.write_text(text)
    with pytest.raises(MissionFileError, match=r"rm\.csv, " + where):
        read_point_measurements(path)


def test_rectified_reader_defaults_sigma(tmp_path):
    path = tmp_path / "rm.csv"
    path.write_text("id,strip,channel,x,y,h,sigma_m\nA,s,nadir,1,2,3,\nB,s,forward,4,5,6,0.25\n")
    m = read_rectified_measurements(path)
    assert np.isnan(m.sigma_m[0]) and m.sigma_m[1] == 0.25
    np.testing.assert_array_equal(m.lines, [2, 3])


def test_cancel_leaves_no_output(sim, tmp_path):
    from threeline.core.errors import Canceled
    from threeline.core.progress import Progress

    path = tmp_path / "measurements.csv"
    write_measurements(path, sim["meas"])
    progress = Progress()
    progress.cancel()
    with pytest.raises(Canceled):
        run_intersect(sim["folder"], sim["folder"] / "truth" / "calibration.json", path, tmp_path / "p.csv",
                      residuals=tmp_path / "r.csv", progress=progress)
    assert sorted(os.listdir(tmp_path)) == ["measurements.csv"]


def test_no_point_at_all_is_an_error_not_an_empty_output(sim, tmp_path):
    from threeline.core.errors import InputError

    one = sim["meas"].subset(sim["meas"].channel == "nadir")            # one ray per id
    path = tmp_path / "nadir_only.csv"
    write_measurements(path, one)
    with pytest.raises(InputError, match=r"nadir_only\.csv: no point could be intersected .*1 ray"):
        run_intersect(sim["folder"], None, path, tmp_path / "p.csv")
    assert not (tmp_path / "p.csv").exists()


def test_residuals_file_leaves_untested_and_left_out_cells_empty(tmp_path):
    from threeline.core.io.intersected_points_io import write_ray_residuals

    path = tmp_path / "r.csv"
    write_ray_residuals(path, ["A", "B"], ["s", "s"], ["nadir", "forward"], [1.0, 2.0], [3.0, 4.0],
                        [[0.1, -0.2], [np.nan, np.nan]], [[1.5, np.nan], [np.nan, np.nan]], [False, True])
    assert path.read_text().splitlines()[1:] == ["A,s,nadir,1.0000,3.0000,0.1000,-0.2000,0,1.500,",
                                                 "B,s,forward,2.0000,4.0000,,,1,,"]
