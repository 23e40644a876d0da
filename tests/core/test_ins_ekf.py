"""GPS/INS integration on simulated 10 km lines (core/ins/ekf.py, reset.py, integration.py):
accuracy against the simulator's truth, honest covariance, outage bridging, gross
error rejection."""
import numpy as np
import pytest

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.io.gps_io import GpsRecord
from threeline.core.ins.integration import integrate_strip, scan_line_orientation
from threeline.core.simulation.flight import straight_line_flight
from threeline.core.simulation.gps import synthesize_gps
from threeline.core.simulation.imu import synthesize_imu

LEVER = np.array([0.1, 0.0, -1.2])
FRAME = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)


def errors(res, fl):
    """(time, position error (N,3) m in e, attitude error (N,3) rad) on the imaged line."""
    tr = res.trajectory
    truth = fl.trajectory(tr.time)
    st = fl.state(tr.time)
    d = (tr.rph - truth.rph + np.pi) % (2 * np.pi) - np.pi
    sel = (tr.time >= fl.t_line_start) & (tr.time <= fl.t_line_end)
    return tr.time[sel], (res.solution.r - st.pos_e)[sel], d[sel], sel


def rms(x):
    return np.sqrt(np.mean(x ** 2, axis=0))


@pytest.fixture(scope="module")
def line():
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 10000.0, 1500.0, 70.0, seed=3)
    imu = synthesize_imu(fl, 200.0, "navigation", seed=1)
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2)
    return fl, imu, sg


@pytest.fixture(scope="module")
def nav_ekf(line):
    fl, imu, sg = line
    return integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")


def test_error_free_imu_and_gps_reproduce_truth():
    """Perfect increments and error-free GPS: 1 mm and 1e-6 rad over a 10 km line, from
    the real alignment (levelling + GPS track, 3 deg crab) and in-motion refinement."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 10000.0, 1500.0, 70.0, seed=3)
    imu = synthesize_imu(fl, 200.0, "perfect", seed=1)
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.0, 0.0, 0.0), seed=2)
    gps = GpsRecord.from_geodetic(sg.time, sg.lat, sg.lon, sg.h, np.full((sg.time.size, 3), 1e-3))
    res = integrate_strip(imu.to_record(), gps, LEVER, "ekf", "perfect", alignment="motion")
    _, dr, da, _ = errors(res, fl)
    assert np.max(np.linalg.norm(dr, axis=1)) < 1e-3
    assert np.max(np.abs(da)) < 1e-6
    assert abs(res.alignment.rph[2] - fl.trajectory([fl.t_start, fl.t_start + 0.01]).rph[0, 2]) > np.radians(2)  # crab


def test_navigation_grade_ekf_accuracy_and_honest_heading(nav_ekf, line):
    fl = line[0]
    _, dr, da, sel = errors(nav_ekf, fl)
    pos = np.linalg.norm(rms(dr))
    att = np.degrees(rms(da))
    assert pos <= 0.05
    assert att[0] <= 0.003 and att[1] <= 0.003
    sig = {k: nav_ekf.trajectory.sigmas[k][sel] for k in ("sigma_roll", "sigma_pitch", "sigma_heading")}
    # heading weakly observable on a straight line (paper section 2.2): the covariance
    # says so, and it is honest (the error is within 3 sigma)
    assert np.median(sig["sigma_heading"]) > 5 * max(np.median(sig["sigma_roll"]), np.median(sig["sigma_pitch"]))
    assert np.degrees(rms(da))[2] < 3 * np.degrees(np.median(sig["sigma_heading"]))
    # roll/pitch: error within 3 sigma too
    for k, i in (("sigma_roll", 0), ("sigma_pitch", 1)):
        assert rms(da)[i] < 3 * np.median(sig[k])
    # position sigmas at the cm level and consistent
    assert np.median(nav_ekf.trajectory.sigmas["sigma_n"][sel]) < 0.02
    assert nav_ekf.rejected == []


@pytest.fixture(scope="module")
def turn_line():
    """A line flown as in a mission, shortened to 4 km (the full 10 km case runs with
    THREELINE_SLOW=1 in test_ins_grades.py and in bench/ins_accuracy.py): 10 s straight,
    a 180 deg coordinated procedure turn onto the line (25 deg bank), 10 s run-in, the
    line, 10 s run-out, a 180 deg racetrack turn out, 10 s straight (209 s of flight,
    about 5 s for synthesis + filter on an idle core)."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 4000.0, 1500.0, 70.0, seed=3, lead_s=10.0,
                              lead_turn_deg=180.0, turn_bank_deg=25.0, run_in_s=10.0)
    imu = synthesize_imu(fl, 200.0, "navigation", seed=1)
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2)
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
    return fl, res


def test_navigation_grade_with_turns_meets_heading_target(turn_line, nav_ekf, line):
    """Issue 4's must-show on a line with its lead-in and lead-out turns: position
    <= 5 cm, roll/pitch <= 0.003 deg, heading <= 0.008 deg RMS over the imaged line.
    The turns' 4.6 m/s^2 horizontal specific force makes heading observable (-[f x] psi
    in the velocity error), the navigation-grade gyro keeps it over the 3 min between
    them; the covariance says so, and on the straight-only flight it honestly reports
    a heading sigma an order of magnitude larger."""
    fl, res = turn_line
    _, dr, da, sel = errors(res, fl)
    assert np.linalg.norm(rms(dr)) <= 0.05
    att = np.degrees(rms(da))
    assert att[0] <= 0.003 and att[1] <= 0.003
    assert att[2] <= 0.008
    sig = {k: np.median(res.trajectory.sigmas[k][sel]) for k in ("sigma_roll", "sigma_pitch", "sigma_heading")}
    for k, i in (("sigma_roll", 0), ("sigma_pitch", 1), ("sigma_heading", 2)):
        assert rms(da)[i] < 3 * sig[k]                          # honest within 3 sigma
    assert np.degrees(sig["sigma_heading"]) < 0.004             # the filter knows the target is met
    # straight-only flight of the same line: heading far worse, and its sigma says so
    _, _, da_s, sel_s = errors(nav_ekf, line[0])
    sig_s = np.median(nav_ekf.trajectory.sigmas["sigma_heading"][sel_s])
    assert sig_s > 10 * sig["sigma_heading"]
    assert rms(da_s)[2] > 10 * rms(da)[2]
    assert res.rejected == []


def test_reset_method_beside_ekf(nav_ekf, line):
    """The paper's scheme: positions (and velocities) reset by GPS, attitude with the
    offsets of the alignment (roll = pitch = 0 at the start, heading = track)."""
    fl, imu, sg = line
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "reset")
    _, dr, da, _ = errors(res, fl)
    _, dr_k, da_k, _ = errors(nav_ekf, fl)
    assert np.linalg.norm(rms(dr)) < 0.15
    # attitude carries the alignment offsets: much worse than the filter's, and mostly
    # an offset + drift per angle (what the aerotriangulation of paper eq. 2 absorbs)
    assert np.all(rms(da) > 10 * rms(da_k))
    t = np.arange(len(da))
    for i in range(3):
        resid = da[:, i] - np.polyval(np.polyfit(t, da[:, i], 1), t)
        assert rms(resid) < 0.5 * rms(da[:, i])
    assert "sigma_n" in res.trajectory.sigmas and "sigma_heading" not in res.trajectory.sigmas


def test_outage_bridged_and_blunders_rejected(line):
    fl, imu, _ = line
    t_out = fl.t_line_start + 60.0
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2,
                        outages=[(t_out, t_out + 30.0)])
    gps = sg.to_record()
    bad = np.array([50, 51, 200])
    gps.ecef[bad] += np.array([3.0, -2.0, 4.0])
    res = integrate_strip(imu.to_record(), gps, LEVER, "ekf", "navigation", alignment="level")
    rej = sorted(r["time"] for r in res.rejected)
    assert rej == sorted(gps.time[bad].tolist())
    tr = res.trajectory
    st = fl.state(tr.time)
    err = np.linalg.norm(res.solution.r - st.pos_e, axis=1)
    inside = (tr.time >= t_out) & (tr.time < t_out + 30.0)
    assert np.max(err[inside]) <= 0.5
    s = tr.sigmas["sigma_n"]
    mid = int(np.argmin(np.abs(tr.time - (t_out + 15.0))))
    before = int(np.argmin(np.abs(tr.time - (t_out - 20.0))))
    assert s[mid] > 1.5 * s[before]          # the (smoothed) covariance grows in the outage
    assert err[mid] < 4 * np.hypot(s[mid], tr.sigmas["sigma_e"][mid]) + 0.01
    # outside the outage and the blunders the cm level holds
    _, dr, _, sel = errors(res, fl)
    keep = ~inside[sel]
    assert np.linalg.norm(rms(dr[keep])) < 0.05


def test_rates_form_ecef_gps_and_scan_line_poses():
    """the documented other file forms (imu rates, gps ECEF) integrate alike; the scan-line
    exterior orientation comes from the sensor model."""
    from threeline.core.geometry.camera import Camera, Channel
    from threeline.core.io.strip_io import StripDefinition
    from threeline.core.geometry.line_times import LineTimes
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 1500.0, 1500.0, 70.0, seed=5, lead_s=10.0)
    imu = synthesize_imu(fl, 100.0, "perfect", seed=1, kind="rates")
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.0, 0.0, 0.0), seed=2)
    g = sg.to_record()
    gps = GpsRecord.from_ecef(g.time, g.ecef, np.full((g.time.size, 3), 0.005))
    res = integrate_strip(imu.to_record(), gps, LEVER, "ekf", "perfect", alignment="level")
    _, dr, da, _ = errors(res, fl)
    # rate samples integrated trapezoidally: mm-level, not exact; on this short line
    # (single pass from levelling, 3 deg crab) heading has converged to 0.05 deg only
    assert np.linalg.norm(rms(dr)) < 0.01
    assert np.max(np.abs(da[:, :2])) < 2e-5 and np.max(np.abs(da[:, 2])) < 1e-3
    cam = Camera("c", 60.0, (0.0, 0.0), 0.01, {"nadir": Channel("nadir", 10, 0.0, -0.045, 0.01)})
    lt = LineTimes(t0=fl.t_line_start, dt=0.01, n_lines=500)
    strip = StripDefinition("strip.json", "s1", {"nadir": "n.tif"}, lt, camera=cam,
                            lever_arm_camera=np.array([0.0, 0.0, -0.25]), lever_arm_gps=LEVER)
    eo = scan_line_orientation(res.trajectory, strip, FRAME)
    assert eo["X0_m"].shape == (500, 3) and eo["R_c_m"].shape == (500, 3, 3)
    p, R = fl.pose_m(eo["time"])
    X0_true = p + R @ np.array([0.0, 0.0, -0.25])
    assert np.max(np.linalg.norm(eo["X0_m"] - X0_true, axis=1)) < 0.01


def test_bad_method_and_disjoint_records(line):
    fl, imu, sg = line
    with pytest.raises(ValueError, match="METHOD"):
        integrate_strip(imu.to_record(), sg.to_record(), LEVER, "kalman")
    g = sg.to_record()
    shifted = GpsRecord.from_ecef(g.time + 1e4, g.ecef)
    with pytest.raises(ValueError, match="overlap"):
        integrate_strip(imu.to_record(), shifted, LEVER, "ekf")


def test_gps_offset_state_is_honestly_unobservable(line):
    """A constant GPS offset (long-baseline DGPS) shifts the whole strip; GPS/INS alone
    cannot see it (the paper leaves it to the aerotriangulation). With the offset state
    the filter says so: the offset sigma stays at its prior, and the position sigma
    covers the offset; the attitude is unaffected. Scale-factor states run alike."""
    from threeline.core.ins.ekf import FilterOptions
    fl, imu, _ = line
    off = np.array([0.3, -0.2, 0.1])
    gps = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), offset_m=off, seed=2).to_record()
    opts = FilterOptions(gps_offset=True, scale_factors=True, gps_offset_sigma=0.5)
    res = integrate_strip(imu.to_record(), gps, LEVER, "ekf", "navigation", options=opts,
                          alignment="level")
    _, dr, da, sel = errors(res, fl)
    assert abs(np.linalg.norm(rms(dr)) - np.linalg.norm(off)) < 0.05      # shifted by the offset
    s = res.sensor_errors.sigmas["gps_offset"]
    assert np.all(s[len(s) // 2] > 0.45)
    assert np.median(res.trajectory.sigmas["sigma_n"][sel]) > 0.4
    assert np.all(np.degrees(rms(da[:, :2])) < 0.003)
    assert "gyro_scale" in res.sensor_errors.values


def _not_offsets(warnings):
    """The warnings but those about the reset alignment's offsets (tests/core/
    test_ins_reset_offsets.py: a short turbulent line always has them)."""
    return [w for w in warnings if not w.startswith("METHOD=reset: the paper's alignment estimated")]


def test_reset_on_a_record_with_turns_is_warned_about():
    """The paper's alignment assumes a straight line (zero mean acceleration, roll =
    pitch = 0): on a record with a 180 deg turn it is wrong, and the summary says so;
    the straight record raises no warning."""
    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 1000.0, 1500.0, 70.0, seed=3, lead_s=5.0,
                              lead_turn_deg=180.0, lead_out_turn_deg=0.0, run_in_s=5.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=1)
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2)
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "reset")
    assert 170 < res.alignment.info["track_range_deg"] < 190
    assert any("straight" in w for w in res.summary["warnings"])
    ok = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 1000.0, 1500.0, 70.0, seed=3, lead_s=5.0)
    imu = synthesize_imu(ok, 100.0, "navigation", seed=1)
    sg = synthesize_gps(ok, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2)
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "reset")
    assert res.alignment.info["track_range_deg"] < 5 and _not_offsets(res.summary["warnings"]) == []


def test_imu_model_too_optimistic_is_warned_about(line, nav_ekf):
    """A Sagem-class unit processed with the navigation-grade model: the filter keeps
    re-opening and its GPS innovations are larger than predicted, and the summary says
    so; with the unit's own model (and the navigation unit with its own) there is no
    warning and the mean normalized innovation squared is near its expectation 3."""
    fl, _, sg = line
    sagem = synthesize_imu(fl, 200.0, "sagem", seed=1)
    wrong = integrate_strip(sagem.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
    text = " ".join(wrong.summary["warnings"])
    assert "re-opened" in text and "too optimistic" in text and "'navigation'" in text, text
    assert wrong.summary["innovation_nis_mean"] > 4.5
    right = integrate_strip(sagem.to_record(), sg.to_record(), LEVER, "ekf", "sagem")
    for res in (right, nav_ekf):
        assert res.summary["warnings"] == [], res.summary["warnings"]
        assert 2.4 < res.summary["innovation_nis_mean"] < 3.6


def test_reset_is_cut_to_the_straight_part_around_the_lines():
    """With the strip's line times, METHOD=reset runs on the straight flight around
    them (alignment.straight_part): the turns are left out, the run-in kept; the
    alignment is no longer warned about and the attitude is the paper's (offsets of a
    degree or so), not the 35 deg roll of an alignment across a turn."""
    from threeline.core.ins.alignment import straight_part

    fl = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 2000.0, 1500.0, 70.0, seed=3, lead_s=10.0,
                              lead_turn_deg=180.0, turn_bank_deg=25.0, run_in_s=15.0)
    imu = synthesize_imu(fl, 100.0, "navigation", seed=1)
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2)
    span = (fl.t_line_start, fl.t_line_end)
    lo, hi = straight_part(sg.to_record(), *span)
    assert span[0] - 15.0 <= lo <= span[0] - 10.0, lo - span[0]
    assert span[1] + 10.0 <= hi <= span[1] + 15.0, hi - span[1]
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "reset", lines_span=span)
    assert res.summary["straight_part_s"] == [lo, hi] and _not_offsets(res.summary["warnings"]) == []
    tr = res.trajectory
    assert tr.time[0] >= lo - 0.01 and tr.time[-1] <= hi + 0.01
    da = (tr.rph - fl.trajectory(tr.time).rph + np.pi) % (2 * np.pi) - np.pi
    assert np.degrees(rms(da[:, 0])) < 2.0
    full = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "reset")
    assert any("straight" in w for w in full.summary["warnings"])
    # a straight record is kept whole
    ok = straight_line_flight(FRAME, (0.0, 0.0), 60.0, 1000.0, 1500.0, 70.0, seed=3, lead_s=5.0)
    g = synthesize_gps(ok, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
    assert straight_part(g, ok.t_line_start, ok.t_line_end) == (float(g.time[0]), float(g.time[-1]))
