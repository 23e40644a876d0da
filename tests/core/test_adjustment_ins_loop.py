"""The paper's loop (core/adjustment/loop.py) on a small simulated strip mechanized by
core/ins from the simulator's flight, IMU and GPS (core/simulation/flight, imu, gps):
the fed-back INS terms are honoured by both integration methods (docs/formats.md, section 3: the
trajectory's Euler angles change by the terms of paper eq. 2), and the loop converges
with METHOD=ekf, to check-point figures at least as good as with METHOD=reset."""
import numpy as np
import pytest

from threeline.core.geometry import projection as pj
from threeline.core.adjustment.bundle import AdjustmentSettings
from threeline.core.adjustment.loop import adjust_with_loop
from threeline.core.adjustment.observations import GroundPointsM, ImageObservations, Problem, StripData
from threeline.core.adjustment.outputs import adjusted_model
from threeline.core.geometry.calibration import StripCorrection
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.ins.integration import integrate_strip
from threeline.core.geometry.line_times import LineTimes
from threeline.core.geometry.sensor_model import PushbroomModel
from threeline.core.geometry.rotations import rotation_angle
from threeline.core.simulation.flight import straight_line_flight
from threeline.core.simulation.gps import synthesize_gps
from threeline.core.simulation.imu import synthesize_imu
from threeline.core.geometry.trajectory import TrajectoryInterpolator

from geometry_fixtures import ORIGIN, binned_dpa_camera

FRAME = LocalFrame(*ORIGIN)
LEVER_GPS = np.array([0.1, 0.0, -1.2])
LEVER_CAM = np.array([0.2, -0.1, -0.3])
BORESIGHT = np.radians([0.2, -0.15, 0.3])
HEIGHT, HEADING, SPEED = 3200.0, 30.0, 70.0
_CACHE = {}


def _wrap(a):
    return np.angle(np.exp(1j * a))


def _strip():
    """Flight (3 km line, 15 s lead-in/out), navigation IMU at 100 Hz, 2 Hz cm GPS."""
    if "strip" not in _CACHE:
        fl = straight_line_flight(FRAME, (0.0, 0.0), HEADING, 3000.0, HEIGHT, SPEED, seed=5, lead_s=15.0)
        imu = synthesize_imu(fl, 100.0, "navigation", seed=1).to_record()
        gps = synthesize_gps(fl, LEVER_GPS, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2).to_record()
        _CACHE["strip"] = (fl, imu, gps)
    return _CACHE["strip"]


def _observations(fl, n=100, noise_px=0.2, seed=3):
    """Camera, line times, the true pushbroom model (true trajectory and boresight, no
    INS errors) and image observations of n ground points (6 control, the rest check)."""
    cam = binned_dpa_camera()
    truth = fl.trajectory(rate_hz=100.0)
    dt = (HEIGHT - ORIGIN[2]) * cam.pixel_size_mm / cam.focal_length_mm / SPEED
    t_mid = 0.5 * (truth.time[0] + truth.time[-1])
    nl = int(36.0 / dt)
    lt = LineTimes(t0=t_mid - 0.5 * nl * dt, dt=dt, n_lines=nl)
    model = PushbroomModel(cam, lt, TrajectoryInterpolator(truth, FRAME), LEVER_CAM, (0, 0, 0), BORESIGHT,
                           None, n_lines=nl)
    rng = np.random.default_rng(seed)
    (xa,), _ = model.pose([0.15 * nl])
    (xb,), _ = model.pose([0.85 * nl])
    hd = np.radians(HEADING)
    along, side = np.array([np.sin(hd), np.cos(hd), 0.0]), np.array([np.cos(hd), -np.sin(hd), 0.0])
    centre = 0.5 * (xa + xb) * np.array([1.0, 1.0, 0.0])
    half_len = 0.45 * np.linalg.norm((xb - xa)[:2])
    half_w = 0.45 * (HEIGHT - ORIGIN[2]) * cam.channel("nadir").detectors * cam.pixel_size_mm / cam.focal_length_mm
    a, b = rng.uniform(-half_len, half_len, n), rng.uniform(-half_w, half_w, n)
    P = centre + a[:, None] * along + b[:, None] * side
    P[:, 2] = 40.0 * np.sin(P[:, 0] / 700.0) + rng.uniform(-20, 20, n)
    ids = np.array([f"P{i:03d}" for i in range(n)], dtype=object)
    pid, ch, line, samp = [], [], [], []
    for c in ("forward", "nadir", "backward"):
        lines, samples, flags = pj.ground_to_image(model, c, P)
        ok = flags == 0
        pid += list(ids[ok])
        ch += [c] * int(ok.sum())
        line += list(lines[ok])
        samp += list(samples[ok])
    m = len(pid)
    obs = ImageObservations(np.array(pid, dtype=object), np.full(m, "s1", dtype=object), np.array(ch, dtype=object),
                            np.array(line) + rng.normal(0, noise_px, m), np.array(samp) + rng.normal(0, noise_px, m),
                            noise_px)
    score = np.column_stack([a / half_len, b / half_w])
    ctrl = []
    for tg in ([-1, -1], [-1, 1], [1, -1], [1, 1], [0, -1], [0, 1]):
        d = np.linalg.norm(score - tg, axis=1)
        d[ctrl] = np.inf
        ctrl.append(int(np.argmin(d)))
    role = np.full(n, "check", dtype=object)
    role[ctrl] = "control"
    ground = GroundPointsM(ids, P.copy(), np.full((n, 3), 0.02), role)
    return cam, lt, nl, model, obs, ground


def _correction(t):
    """0.045 deg offsets and drifts of 0.045 deg over 30 s about the strip middle."""
    t_ref = 0.5 * (t[0] + t[-1])
    o, d = np.radians(0.045), np.radians(0.045) / 30.0
    return StripCorrection(t_ref=t_ref, ins={"r0": o, "p0": -o, "h0": o, "r1": d, "p1": -d, "h1": d})


@pytest.mark.parametrize("method", ["ekf", "reset"])
def test_mechanization_honours_fed_back_ins_terms(method):
    """The trajectory mechanized with a correction differs from the unfed one by the
    terms of eq. 2; with ekf the filter's own smoothed solution moves by less than its
    sigmas (before the fix the drifts went into the filter's gyro bias: heading turned
    by degrees through gyrocompassing)."""
    fl, imu, gps = _strip()
    base = integrate_strip(imu, gps, LEVER_GPS, method, "navigation")
    corr = _correction(base.trajectory.time)
    fed = integrate_strip(imu, gps, LEVER_GPS, method, "navigation", correction=corr)
    t = base.trajectory.time
    expected = corr.attitude_correction(t)
    assert np.max(np.abs(expected)) > np.radians(0.09)           # the terms are not negligible
    diff = _wrap(fed.trajectory.rph - base.trajectory.rph)
    err = np.abs(diff - expected)
    if method == "ekf":
        sig = np.column_stack([base.trajectory.sigmas[k] for k in ("sigma_roll", "sigma_pitch", "sigma_heading")])
        own = np.abs(_wrap(fed.solution.to_trajectory().rph - base.solution.to_trajectory().rph))
        assert np.all(own <= sig)
        assert np.all(err <= sig)
        assert np.max(err) < np.radians(0.002)
    else:
        # the free-running attitude: offsets exact, drifts through the gyro output (a
        # gyro bias change couples into the other axes over the strip)
        assert np.max(err) < np.radians(0.005)
        assert np.max(np.abs(err[0])) < np.radians(1e-6)


def test_loop_converges_with_ekf_to_figures_at_least_as_good_as_reset():
    fl, imu, gps = _strip()
    cam, lt, nl, true_model, obs, ground = _observations(fl)

    def make_problem(trajs):
        s = StripData("s1", cam, lt, trajs["s1"], nl, LEVER_CAM, LEVER_GPS, (0, 0, 0))
        return Problem(FRAME, {"s1": s}, obs, ground)

    out = {}
    for method in ("ekf", "reset"):
        calls = []

        def remech(cal, progress=None, method=method):
            calls.append(cal)
            corr = None if cal is None else cal.strips["s1"]
            return {"s1": integrate_strip(imu, gps, LEVER_GPS, method, "navigation", correction=corr).trajectory}

        res = adjust_with_loop(make_problem, remech, AdjustmentSettings(), loops=5, tol_deg=1e-5)
        out[method] = res
        assert len(calls) == len(res.loop["history"])
    h = out["ekf"].loop["history"]
    ch = [x["max_change_deg"] for x in h[1:]]
    # converged: the corrections shrink loop by loop, below tol after three passes
    assert 2 <= len(h) <= 3 and ch[-1] < 1e-5
    assert all(b < a for a, b in zip(ch, ch[1:]))
    # the first adjustment finds real terms; the refed EKF trajectory leaves < 0.1 % of them
    assert h[0]["max_ins_term_deg"] > 0.01 and ch[0] < 1e-3 * h[0]["max_ins_term_deg"]
    assert abs(h[-1]["sigma0"] - h[0]["sigma0"]) < 1e-3
    # check points: ekf at least as good as reset (the loop's default)
    ce, cr = out["ekf"].quality["check"], out["reset"].quality["check"]
    assert ce["n"] >= 80
    for k in ("rmse_image_px", "rmse_planimetry_m", "rmse_z_m"):
        assert ce[k] <= cr[k]
    assert ce["rmse_image_px"] < 0.3
    # the adjusted camera attitude (fed trajectory + final terms + boresight) against
    # truth: ekf within 0.03 deg (measured 0.018), and not worse than reset
    lines = np.linspace(0.1 * nl, 0.9 * nl, 40)
    _, Rt = true_model.pose(lines)
    worst = {}
    for method, res in out.items():
        _, Re = adjusted_model(res, "s1").pose(lines)
        worst[method] = np.degrees(rotation_angle(Rt, Re)).max()
    assert worst["ekf"] < 0.03 and worst["ekf"] <= worst["reset"]
