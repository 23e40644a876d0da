"""Initial alignment of the strapdown mechanization (paper section 3.1) and its options.

``align_paper`` is the paper's initialisation: "The initial position for each flight line
is obtained by GPS. A first estimation of the initial yaw angle kappa_0 is calculated from
the GPS positions rotated to the local level frame. The initial roll angle omega_0 and
pitch angle phi_0 are assumed to be zero", and the gyro drift and accelerometer offsets
"are estimated by assuming a straight flight line resulting in zero values for the mean
accelerations": over the strip the mean sensed rate must be the Earth and transport rate
and the mean specific force the one of unaccelerated flight,

    b_g = mean(w_ib^b) - C_n^b (w_ie^n + w_en^n)
    b_a = mean(f^b)    - C_n^b ((2 w_ie^n + w_en^n) x v^n - g^n)

with C_n^b of the assumed attitude (roll = pitch = 0, heading = the track). The real mean
roll and pitch end up in these offsets (the attitude then carries the offsets r0, p0, h0
and drifts r1, p1, h1 of paper eq. 2 that the aerotriangulation estimates).

``align_level``: roll and pitch by accelerometer levelling, in motion: the specific
force summed over a window and referred to the body frame at t0 by the gyros, matched
to the GPS-derived specific force in n (f^n = dv^n/dt + (2 w_ie + w_en) x v - g);
heading from the GPS track (the crab angle is left to the filter, whose a priori heading
sigma covers it).

``apply_corrections``: the paper's loop - INS error terms estimated by the aerotriangulation
(a StripCorrection: offsets r0, p0, h0 and drifts r1, p1, h1, paper eq. 2) fed back: the
initial attitude is corrected by the offsets at t0 and, for the free-running attitude of
METHOD=reset, the drifts become gyro drift corrections (Euler-angle rates mapped to body
rates); METHOD=ekf keeps its gyro biases (integration.integrate_strip, docs/ins.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geodesy.ellipsoid import (OMEGA_E, ecef_to_geodetic, meridian_radius, ned_to_ecef_matrix,
                                 prime_vertical_radius)
from ..geodesy.gravity import normal_gravity
from ..geometry.rotations import matrix_to_quaternion, matrix_to_rph, quaternion_to_matrix, rph_to_matrix
from .mechanization import NavState, attitude, coning_sculling

ALIGNMENTS = ("motion", "level", "paper")      # in the index order threeline:mechanize offers
STATIONARY_M_S = 1.0     # GPS speed below which the track gives no heading (gyrocompassing instead)


@dataclass
class Alignment:
    """Initial state and sensor corrections: ``state`` (NavState at t0), ``gyro_bias``
    (3,) rad/s and ``accel_bias`` (3,) m/s^2 to subtract from the sensor outputs,
    ``rph`` (3,) rad of the initial attitude, ``sigma`` (dict of a priori sigmas for the
    filter: position, velocity, roll, pitch, heading), ``method`` and ``info``."""

    state: NavState
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    rph: np.ndarray
    sigma: dict
    method: str
    info: dict = field(default_factory=dict)


def gps_kinematics(gps_time, gps_ecef, t, half_window=1.0):
    """Velocity (N,3) m/s and acceleration (N,3) m/s^2 in e of the antenna at times t by
    a local least-squares quadratic fit of the GPS positions within +-half_window s
    (widened to hold at least 5 epochs)."""
    gps_time = np.asarray(gps_time, float)
    x = np.asarray(gps_ecef, float)
    t = np.atleast_1d(np.asarray(t, float))
    v = np.empty((t.size, 3))
    a = np.empty((t.size, 3))
    for i, ti in enumerate(t):
        hw = half_window
        while True:
            sel = np.abs(gps_time - ti) <= hw
            if sel.sum() >= 5 or hw > 60:
                break
            hw *= 1.5
        if sel.sum() < 3:
            raise ValueError(f"too few GPS epochs near t = {ti:.3f} s to derive a velocity")
        dt = gps_time[sel] - ti
        A = np.column_stack([np.ones_like(dt), dt, 0.5 * dt * dt])
        coef, *_ = np.linalg.lstsq(A, x[sel] - x[sel].mean(axis=0), rcond=None)
        v[i], a[i] = coef[1], coef[2]
    return v, a


def _earth_rates_n(lat, h, v_ned):
    rm, rn = meridian_radius(lat) + h, prime_vertical_radius(lat) + h
    w_ie = OMEGA_E * np.array([np.cos(lat), 0.0, -np.sin(lat)])
    w_en = np.array([v_ned[1] / rn, -v_ned[0] / rm, -v_ned[1] * np.tan(lat) / rn])
    return w_ie, w_en


def _start_state(time0, gps, lever, R_b_n_fn, half_window):
    """(lat, lon, h, R_n_e, v_ned) of the IMU centre at time0 from the antenna."""
    v_e, _ = gps_kinematics(gps.time, gps.ecef, [time0], half_window)
    i = int(np.argmin(np.abs(gps.time - time0)))
    ant = gps.ecef[i] + v_e[0] * (time0 - gps.time[i])
    lat, lon, _ = ecef_to_geodetic(ant)
    R_n_e = ned_to_ecef_matrix(lat, lon)
    v_ned = R_n_e.T @ v_e[0]
    R_b_n = R_b_n_fn(v_ned)
    r = ant - R_n_e @ R_b_n @ lever
    lat, lon, h = ecef_to_geodetic(r)
    R_n_e = ned_to_ecef_matrix(lat, lon)
    return float(lat), float(lon), float(h), R_n_e, R_n_e.T @ v_e[0], R_b_n


def track_heading(v_ned):
    """Heading (rad) of the horizontal velocity, clockwise from north."""
    return float(np.arctan2(v_ned[1], v_ned[0]))


def align_paper(time, dtheta, dv, gps, lever_arm_gps=(0, 0, 0), window_s=None,
                half_window=1.0) -> Alignment:
    """The paper's initialisation (module docstring). Biases from the whole record, or
    its first ``window_s`` seconds."""
    time = np.asarray(time, float)
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    lat, lon, h, R_n_e, v_ned, R_b_n = _start_state(
        time[0], gps, lever, lambda v: rph_to_matrix(0.0, 0.0, track_heading(v)), half_window)
    heading = track_heading(v_ned)
    end = time[-1] if window_s is None else min(time[-1], time[0] + window_s)
    sel = np.flatnonzero(time <= end)
    ts = time[sel]
    T = ts[-1] - ts[0]
    # mean velocity over the window from GPS (straight line)
    gsel = (gps.time >= time[0]) & (gps.time <= end)
    if gsel.sum() >= 2:
        ig = np.flatnonzero(gsel)
        vm = R_n_e.T @ ((gps.ecef[ig[-1]] - gps.ecef[ig[0]]) / (gps.time[ig[-1]] - gps.time[ig[0]]))
    else:
        vm = v_ned
    rph = np.array([0.0, 0.0, heading])
    r0, v0e, q0 = _ecef_state(lat, lon, h, v_ned, rph)
    # local level frames along the line (GPS positions interpolated to the IMU epochs)
    glat = np.interp(ts, gps.time, np.unwrap(gps.lat))
    glon = np.interp(ts, gps.time, np.unwrap(gps.lon))
    R_e_n = np.swapaxes(ned_to_ecef_matrix(glat, glon), -1, -2)
    w_ie, w_en = _earth_rates_n(lat, h, vm)
    g_n = np.array([0.0, 0.0, float(normal_gravity(lat, h))])
    f_n = np.cross(2 * w_ie + w_en, vm) - g_n
    phi, dvc = coning_sculling(dtheta[sel], dv[sel])
    dt = np.diff(ts)[:, None]
    bg = np.zeros(3)
    for _ in range(2):
        # straight line: the INS body rate relative to n has zero mean
        q, _ = attitude(q0, ts - ts[0], phi[1:] - bg * dt)
        C_b_n = R_e_n @ quaternion_to_matrix(q)
        C_mid = C_b_n[:-1]
        w_in_b = np.einsum("nji,j->ni", C_mid, w_ie + w_en)
        bg = bg + (phi[1:] - bg * dt - w_in_b * dt).sum(axis=0) / T
    q, _ = attitude(q0, ts - ts[0], phi[1:] - bg * dt)
    C_b_n = (R_e_n @ quaternion_to_matrix(q))[:-1]
    # zero mean acceleration: mean of C_b^n (f^b - b_a) equals the specific force of
    # unaccelerated flight
    A = np.einsum("nij,n->ij", C_b_n, dt[:, 0]) / T
    rhs = np.einsum("nij,nj->i", C_b_n, dvc[1:]) / T - f_n
    ba = np.linalg.solve(A, rhs)
    hm = track_heading(vm)
    rph = np.array([0.0, 0.0, heading])
    state = NavState(time[0], *_ecef_state(lat, lon, h, v_ned, rph))
    return Alignment(state, bg, ba, rph,
                     {"position": 0.1, "velocity": 0.1, "roll": np.radians(5.0),
                      "pitch": np.radians(5.0), "heading": np.radians(5.0)}, "paper",
                     {"mean_track_deg": float(np.degrees(hm)), "window_s": float(T),
                      "track_range_deg": _track_range_deg(gps, time[0], end)})


def _gps_track(gps):
    """(track (N,) rad unwrapped, moving (N,) bool) of a GPS record: the direction of
    the GPS velocity (central differences of the positions in the local level frame of
    the first epoch), and whether it is flying (> 5 m/s)."""
    R_e_n = ned_to_ecef_matrix(gps.lat[0], gps.lon[0]).T
    v = np.gradient((gps.ecef - gps.ecef[0]) @ R_e_n.T, np.asarray(gps.time, float), axis=0)[:, :2]
    return np.unwrap(np.arctan2(v[:, 1], v[:, 0])), np.hypot(v[:, 0], v[:, 1]) > 5.0


def straight_part(gps, t0, t1, tol_deg=5.0, rate_deg_s=0.2, margin_s=2.0):
    """(lo, hi): the longest time interval holding [t0, t1] (s, e.g. a strip's scan
    lines) over which the GPS track stays within ``tol_deg`` of its mean over [t0, t1]
    and turns by less than ``rate_deg_s`` (a coordinated turn at 70 m/s banks 1.4 deg
    at 0.2 deg/s; turbulence gives 0.1 deg/s), shrunk by ``margin_s`` (the end of a
    roll-out), bounded by the GPS record: the straight, level flight the paper's
    alignment assumes (run-in, line, run-out, without the turns). Track from
    :func:`_gps_track`, its rate smoothed over 5 epochs."""
    gt = np.asarray(gps.time, float)
    lo_all, hi_all = float(gt[0]), float(gt[-1])
    inside = (gt >= t0) & (gt <= t1)
    if inside.sum() < 5:
        return lo_all, hi_all
    track, moving = _gps_track(gps)
    smooth = np.convolve(np.pad(track, 2, mode="edge"), np.ones(5) / 5.0, mode="valid")
    rate = np.gradient(smooth, gt)
    core = moving & inside
    if core.sum() < 2:
        return lo_all, hi_all
    mean = np.angle(np.mean(np.exp(1j * track[core])))
    bad = (~moving | (np.abs(np.angle(np.exp(1j * (track - mean)))) > np.radians(tol_deg))
           | (np.abs(rate) > np.radians(rate_deg_s)))
    before = np.flatnonzero(bad & (gt < t0))
    after = np.flatnonzero(bad & (gt > t1))
    lo = float(gt[before[-1]]) + margin_s if before.size else lo_all
    hi = float(gt[after[0]]) - margin_s if after.size else hi_all
    return min(lo, t0), max(hi, t1)


def _track_range_deg(gps, t0, t1):
    """Range (deg) of the GPS track direction over [t0, t1] (:func:`_gps_track`): the
    paper's straight-line assumption holds only when it is small (turns violate it)."""
    if len(gps.time) < 3:
        return 0.0
    track, moving = _gps_track(gps)
    sel = moving & (gps.time >= t0) & (gps.time <= t1)
    if sel.sum() < 2:
        return 0.0
    return float(np.degrees(np.ptp(track[sel])))


def _ecef_state(lat, lon, h, v_ned, rph):
    from ..geodesy.ellipsoid import geodetic_to_ecef
    R_n_e = ned_to_ecef_matrix(lat, lon)
    return (geodetic_to_ecef(lat, lon, h), R_n_e @ np.asarray(v_ned, float),
            matrix_to_quaternion(R_n_e @ rph_to_matrix(*rph)))


def level(time, dtheta, dv, gps, heading, window_s=10.0, half_window=1.0):
    """Roll and pitch (rad) at time[0] by in-motion accelerometer levelling (module
    docstring), for a given heading; returns (roll, pitch, residual m/s)."""
    time = np.asarray(time, float)
    sel = np.flatnonzero(time <= time[0] + window_s)
    if sel.size < 3:
        raise ValueError("levelling window holds fewer than 3 IMU epochs")
    t = time[sel]
    phi, dvc = coning_sculling(dtheta[sel], dv[sel])
    q_rel = np.array([1.0, 0.0, 0.0, 0.0])
    # body attitude relative to b(t0) (Earth rate over a few seconds is below 1e-3 rad)
    q, P = attitude(q_rel, t - t[0], phi[1:])
    from .mechanization import quat_rotate
    u = quat_rotate(P[:-1], dvc[1:]).sum(axis=0)          # sum of f^b0 dt
    v0, _ = gps_kinematics(gps.time, gps.ecef, [t[0], t[-1]], half_window)
    lat, lon, h = ecef_to_geodetic(gps.ecef[int(np.argmin(np.abs(gps.time - t[0])))])
    R_n_e = ned_to_ecef_matrix(lat, lon)
    vn0, vn1 = R_n_e.T @ v0[0], R_n_e.T @ v0[1]
    w_ie, w_en = _earth_rates_n(lat, h, 0.5 * (vn0 + vn1))
    T = t[-1] - t[0]
    g_n = np.array([0.0, 0.0, float(normal_gravity(lat, h))])
    f_n = np.cross(2 * w_ie + w_en, 0.5 * (vn0 + vn1)) - g_n
    w = (vn1 - vn0) + f_n * T                                                    # sum f^n dt
    # ... referred to n(t0): n turns by (w_ie + w_en) against the inertial frame in which
    # the gyros refer u to b(t0) (0.5 w_ie T = 0.02 deg of tilt over 10 s otherwise)
    w = w + np.cross(w_ie + w_en, f_n) * T * T / 2.0
    wp = rph_to_matrix(0.0, 0.0, heading).T @ w
    # solve Ry(p) Rx(r) u = wp (Gauss-Newton from the gravity-only solution)
    r = np.arctan2(-u[1], -u[2])
    p = np.arctan2(u[0], np.hypot(u[1], u[2]))
    for _ in range(8):
        R = rph_to_matrix(r, p, 0.0)
        res = R @ u - wp
        eps = 1e-7
        J = np.column_stack([(rph_to_matrix(r + eps, p, 0.0) @ u - R @ u) / eps,
                             (rph_to_matrix(r, p + eps, 0.0) @ u - R @ u) / eps])
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        r, p = r + step[0], p + step[1]
        if np.max(np.abs(step)) < 1e-10:
            break
    res = rph_to_matrix(r, p, 0.0) @ u - wp
    return float(r), float(p), float(np.linalg.norm(res))


def gyrocompass(time, dtheta, roll, pitch, window_s=10.0):
    """Heading (rad) of a stationary IMU from the Earth rate its gyros sense: the mean
    body rate over the window, levelled with roll and pitch, has the horizontal
    components (Omega_e cos(lat) cos(psi), -Omega_e cos(lat) sin(psi)) (gyrocompassing,
    Titterton & Weston 2004, ch. 10). Accuracy sigma(gyro bias + noise
    over the window) / (Omega_e cos(lat)): about 0.3 deg for a navigation grade in 10 s."""
    time = np.asarray(time, float)
    sel = np.flatnonzero(time <= time[0] + window_s)
    w_b = np.asarray(dtheta, float)[sel[1:]].sum(axis=0) / (time[sel[-1]] - time[0])
    w_l = rph_to_matrix(roll, pitch, 0.0) @ w_b
    return float(np.arctan2(-w_l[1], w_l[0]))


def gyrocompass_sigma(gyro_bias_sigma, arw, window_s, lat):
    """A priori sigma (rad) of a gyrocompassed heading: the horizontal gyro error over the
    window, turn-on/instability bias (rad/s) and angle random walk (rad/sqrt(s)) averaged
    over ``window_s``, against the horizontal Earth rate Omega_e cos(lat)."""
    return float(np.hypot(gyro_bias_sigma, arw / np.sqrt(window_s)) / (OMEGA_E * np.cos(lat)))


def align_level(time, dtheta, dv, gps, lever_arm_gps=(0, 0, 0), window_s=10.0,
                half_window=1.0) -> Alignment:
    """Accelerometer levelling in motion + heading from the GPS track; biases zero. A
    stationary start (GPS speed below STATIONARY_M_S, no track) takes its heading from
    :func:`gyrocompass` instead."""
    time = np.asarray(time, float)
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    v_e, _ = gps_kinematics(gps.time, gps.ecef, [time[0]], half_window)
    lat0, lon0, _ = ecef_to_geodetic(gps.ecef[int(np.argmin(np.abs(gps.time - time[0])))])
    v_n0 = ned_to_ecef_matrix(lat0, lon0).T @ v_e[0]
    heading = track_heading(v_n0)
    roll, pitch, res = level(time, dtheta, dv, gps, heading, window_s, half_window)
    stationary = bool(np.hypot(v_n0[0], v_n0[1]) < STATIONARY_M_S)
    for _ in range(3 if stationary else 0):
        # the levelling depends on the heading a little (the Earth turn over the window)
        heading = gyrocompass(time, dtheta, roll, pitch, window_s)
        roll, pitch, res = level(time, dtheta, dv, gps, heading, window_s, half_window)
    lat, lon, h, R_n_e, v_ned, _ = _start_state(
        time[0], gps, lever, lambda v: rph_to_matrix(roll, pitch, heading), half_window)
    rph = np.array([roll, pitch, heading])
    state = NavState(time[0], *_ecef_state(lat, lon, h, v_ned, rph))
    return Alignment(state, np.zeros(3), np.zeros(3), rph,
                     {"position": 0.1, "velocity": 0.1, "roll": np.radians(0.3),
                      "pitch": np.radians(0.3), "heading": np.radians(1.0 if stationary else 6.0)},
                     "level", {"levelling_residual_m_s": res, "window_s": float(window_s),
                               "heading_from": "gyrocompass" if stationary else "gps track",
                               "latitude": float(lat)})


def euler_rates_to_body(rph, rates):
    """Body rate (3,) of Euler-angle rates (roll, pitch, heading rates) at attitude rph."""
    r, p, _ = rph
    dr, dp, dh = rates
    return np.array([dr - dh * np.sin(p),
                     dp * np.cos(r) + dh * np.sin(r) * np.cos(p),
                     -dp * np.sin(r) + dh * np.cos(r) * np.cos(p)])


def apply_corrections(al: Alignment, correction, drift_to_gyro=True) -> Alignment:
    """Feed INS error terms of the aerotriangulation back (paper section 3, figure 1):
    the initial attitude becomes rph + (r0, p0, h0) + (r1, p1, h1)(t0 - t_ref), and, with
    ``drift_to_gyro`` (the free-running attitude of METHOD=reset), the drifts, which the
    corrected attitude adds over time, are removed from the gyro output:
    b_g <- b_g - E(rph) (r1, p1, h1) (E: Euler rates -> body rates).

    METHOD=ekf passes ``drift_to_gyro=False``: its gyro bias is a filter state with a
    tight a priori sigma, and an Euler-angle drift of the aerotriangulation is no gyro
    bias of the filter; forced in, a horizontal gyro bias change eps is explained by
    the filter as a heading error eps / (Omega_ie cos lat) (gyrocompassing): 0.0015 deg/s
    of roll drift turned the heading by 11 deg on the simulator's mini strip."""
    if correction is None:
        return al
    t0 = al.state.time
    d = correction.attitude_correction(np.array([t0]))[0]
    lat, lon, h = ecef_to_geodetic(al.state.r)
    R_n_e = ned_to_ecef_matrix(lat, lon)
    rph0 = np.array(matrix_to_rph(R_n_e.T @ al.state.R_b_e))
    rph = rph0 + d
    g = correction.ins.get
    drift = np.array([g("r1", 0.0), g("p1", 0.0), g("h1", 0.0)])
    bg = al.gyro_bias - euler_rates_to_body(rph, drift) if drift_to_gyro else al.gyro_bias.copy()
    state = NavState(t0, al.state.r, al.state.v, matrix_to_quaternion(R_n_e @ rph_to_matrix(*rph)))
    info = dict(al.info)
    info["fed_back"] = {k: float(v) for k, v in correction.ins.items()}
    return Alignment(state, bg, al.accel_bias.copy(), rph, dict(al.sigma), al.method + "+corrections", info)
