"""Synthetic aerotriangulation problems for the adjustment tests.

True model: stored trajectory + true INS corrections (StripCorrection) + true
boresight; ground points projected with core.projection.ground_to_image through it,
noise added. The adjustment starts from the nominal model (boresight 0, no INS
corrections) and must recover the truth.
"""
from __future__ import annotations

import numpy as np

from threeline.core.geometry import projection as pj
from threeline.core.adjustment.observations import (GroundPointsM, ImageObservations, Problem,
                                                    StripData)
from threeline.core.geometry.calibration import StripCorrection
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.line_times import LineTimes
from threeline.core.geometry.rotations import matrix_to_rph, rotation_angle
from threeline.core.geometry.sensor_model import PushbroomModel
from threeline.core.geometry.trajectory import Trajectory, TrajectoryInterpolator

from geometry_fixtures import ORIGIN, binned_dpa_camera, flight

TRUE_BORESIGHT = np.radians([0.2, -0.15, 0.3])
LEVER_CAM = np.array([0.2, -0.1, -0.3])


def shifted(traj, frame, shift_m):
    """The same flight moved by ``shift_m`` (3,) in m, keeping R_b^m (attitude re-expressed)."""
    p = frame.geodetic_to_m(traj.lat, traj.lon, traj.h) + shift_m
    R_n_m = frame.R_n_m(traj.lat, traj.lon)
    from threeline.core.geometry.rotations import rph_to_matrix
    R_b_m = R_n_m @ rph_to_matrix(*traj.rph.T)
    v_m = np.einsum("nij,nj->ni", R_n_m, traj.v_ned)
    lat, lon, h = frame.m_to_geodetic(p)
    R2 = frame.R_n_m(lat, lon)
    rph = np.stack(matrix_to_rph(np.swapaxes(R2, 1, 2) @ R_b_m), axis=-1)
    return Trajectory(traj.time, lat, lon, h, np.einsum("nji,nj->ni", R2, v_m), rph)


def true_correction(rng, t_ref, scale=1.0, offset_sigma=None):
    ins = dict(r0=np.radians(0.01), p0=np.radians(-0.02), h0=np.radians(0.03),
               r1=np.radians(2e-4), p1=np.radians(-1.5e-4), h1=np.radians(3e-4))
    ins = {k: v * scale * (1 + 0.3 * rng.standard_normal()) for k, v in ins.items()}
    if offset_sigma is not None:      # zero-mean random offsets, as the a priori sigmas assume
        ins.update({k: float(rng.normal(0, offset_sigma)) for k in ("r0", "p0", "h0")})
    return StripCorrection(t_ref=t_ref, ins=ins)


def make_block(seed=0, strips=(("s1", 30.0, 0.0),), n_points=120, n_control=6, noise_px=0.3,
               duration=70.0, height=3200.0, turbulent=True, sigma_px=0.3, control_sigma=0.02,
               ins_scale=1.0, boresight=TRUE_BORESIGHT, extra_attitude=None, detectors=1000,
               offset_sigma=None, true_camera=None):
    """A Problem and its truth. ``strips``: (name, heading_deg, across-track offset m).
    ``extra_attitude``: optional callable(t) -> (N,3) rad, a true attitude error beyond
    equation 2 (for the orientation-fix tests), added to the true corrections."""
    rng = np.random.default_rng(seed)
    frame = LocalFrame(*ORIGIN)
    cam = binned_dpa_camera(detectors=detectors)
    sdata, models, truth_corr = {}, {}, {}
    for k, (name, hd, off) in enumerate(strips):
        tr = flight(frame, duration=duration, heading_deg=hd, height=height, turbulent=turbulent,
                    rate=100.0)
        if off:
            h = np.radians(hd)
            tr = shifted(tr, frame, off * np.array([np.cos(h), -np.sin(h), 0.0]))
        gsd = (height - ORIGIN[2]) * cam.pixel_size_mm / cam.focal_length_mm
        dt = gsd / 70.0
        t_mid = tr.time[tr.time.size // 2]
        nl = int((duration - 6.0) / dt)
        lt = LineTimes(t0=t_mid - 0.5 * nl * dt, dt=dt, n_lines=nl)
        corr = true_correction(rng, t_mid, ins_scale, offset_sigma)
        true_model = PushbroomModel(true_camera or cam, lt, TrajectoryInterpolator(tr, frame), LEVER_CAM, (0, 0, 0),
                                    boresight, corr, n_lines=nl)
        if extra_attitude is not None:
            base = corr.attitude_correction
            corr.attitude_correction = lambda t, base=base: base(t) + extra_attitude(np.asarray(t, float))
        sdata[name] = StripData(name, cam, lt, tr, nl, LEVER_CAM, (0, 0, 0), (0, 0, 0))
        models[name] = true_model
        truth_corr[name] = corr
    # ground points inside the area seen by all channels of the first strip
    m0 = models[strips[0][0]]
    L = m0.n_lines
    X0a, _ = m0.pose([0.25 * L])
    X0b, _ = m0.pose([0.75 * L])
    hd = np.radians(strips[0][1])
    along = np.array([np.sin(hd), np.cos(hd), 0.0])
    side = np.array([np.cos(hd), -np.sin(hd), 0.0])
    centre = 0.5 * (X0a + X0b)[0]
    half_len = 0.5 * np.linalg.norm(X0b - X0a) * 0.9
    half_w = 0.45 * (height - ORIGIN[2]) * cam.channel("nadir").detectors * cam.pixel_size_mm / cam.focal_length_mm
    a = rng.uniform(-half_len, half_len, n_points)
    b = rng.uniform(-half_w, half_w, n_points)
    P = centre[None, :] + a[:, None] * along + b[:, None] * side
    P[:, 2] = 40.0 * np.sin(P[:, 0] / 700.0) + 30.0 * np.cos(P[:, 1] / 900.0) + rng.uniform(-20, 20, n_points)
    ids = np.array([f"P{i:04d}" for i in range(n_points)], dtype=object)
    rows = []
    for name, model in models.items():
        for ch in ("forward", "nadir", "backward"):
            lines, samples, flags = pj.ground_to_image(model, ch, P)
            ok = flags == 0
            for i in np.flatnonzero(ok):
                rows.append((ids[i], name, ch, lines[i], samples[i]))
    pid = np.array([r[0] for r in rows], dtype=object)
    line = np.array([r[3] for r in rows]) + rng.normal(0, noise_px, len(rows))
    samp = np.array([r[4] for r in rows]) + rng.normal(0, noise_px, len(rows))
    obs = ImageObservations(pid, np.array([r[1] for r in rows], dtype=object),
                            np.array([r[2] for r in rows], dtype=object), line, samp, sigma_px)
    # control: points near the corners and centre; the rest check points
    score = np.column_stack([a / half_len, b / half_w])
    targets = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1], [0, -1], [0, 1], [0, 0], [-0.5, 0]])[:n_control]
    ctrl = []
    for tg in targets:
        d = np.linalg.norm(score - tg, axis=1)
        d[ctrl] = np.inf
        ctrl.append(int(np.argmin(d)))
    role = np.full(n_points, "check", dtype=object)
    role[ctrl] = "control"
    ref = P.copy()
    ref[role == "control"] += rng.normal(0, control_sigma, (len(ctrl), 3))
    ground = GroundPointsM(ids, ref, np.full((n_points, 3), control_sigma), role)
    problem = Problem(frame, sdata, obs, ground)
    truth = {"boresight": np.asarray(boresight), "corrections": truth_corr, "models": models,
             "points": dict(zip(ids, P)), "P": P, "ids": ids}
    return problem, truth


def effective_attitude_error_deg(result, truth, strip, n=50):
    """Max angle (deg) between the true and adjusted R_c^m along the strip, over the
    lines that hold observations (no extrapolation beyond the measured part)."""
    from threeline.core.adjustment.outputs import adjusted_model
    est = adjusted_model(result, strip)
    tm = truth["models"][strip]
    obs = result.problem.observations
    ol = obs.line[obs.strip == strip]
    lines = np.linspace(ol.min(), ol.max(), n)
    _, Rt = tm.pose(lines)
    _, Re = est.pose(lines)
    ang = rotation_angle(Rt, Re)
    return float(np.degrees(ang).max())


def block_layout(n_strips, spacing_m=1600.0, cross_every=5, speed=70.0, margin_m=2500.0):
    """Flight lines of a rectangular block of ``n_strips``: about one cross strip per
    ``cross_every`` strips, the rest parallel east-west lines ``spacing_m`` apart in
    alternating directions; cross strips north-south, evenly spread over the block and
    long enough to cross every line. Returns [(name, heading_deg, (east, north) centre m,
    duration s)] and the block's (width, height) in m."""
    n_cross = max(1, round(n_strips / cross_every)) if n_strips > 2 else 0
    n_par = n_strips - n_cross
    height = (n_par - 1) * spacing_m
    width = max(2.0 * spacing_m * max(n_cross, 1), 6000.0)
    out = []
    for k in range(n_par):
        out.append((f"L{k + 1:03d}", 90.0 if k % 2 == 0 else 270.0, (0.0, k * spacing_m - 0.5 * height),
                    (width + 2 * margin_m) / speed))
    for k in range(n_cross):
        e = (k + 0.5) / n_cross * width - 0.5 * width
        out.append((f"X{k + 1:03d}", 0.0 if k % 2 == 0 else 180.0, (e, 0.0), (height + 2 * margin_m) / speed))
    return out, (width, height)


def make_grid_block(n_strips, seed=0, points_per_km2=6.0, n_control=None, noise_px=0.3, height=3200.0,
                    spacing_m=1600.0, detectors=1000, progress=None):
    """A geometry-only block (issue 16): the strips of :func:`block_layout` (smooth
    flights, one shared true boresight, true offset/drift per strip), ground points at
    random over the block (``points_per_km2``) observed in every channel of every strip
    that sees them (tie points between neighbouring strips, and where the cross strips
    cross the lines), ``n_control`` (default one per 3 strips, at least 4) of them
    control points. Returns (Problem, truth) as :func:`make_block`."""
    rng = np.random.default_rng(seed)
    frame = LocalFrame(*ORIGIN)
    cam = binned_dpa_camera(detectors=detectors)
    gsd = (height - ORIGIN[2]) * cam.pixel_size_mm / cam.focal_length_mm
    swath = gsd * cam.channel("nadir").detectors
    layout, (width, block_h) = block_layout(n_strips, spacing_m)
    sdata, models, truth_corr, tracks = {}, {}, {}, {}
    for name, hd, (e, n), duration in layout:
        tr = shifted(flight(frame, duration=duration, heading_deg=hd, height=height, rate=20.0), frame,
                     np.array([e, n, 0.0]))
        dt = gsd / 70.0
        t_mid = tr.time[tr.time.size // 2]
        nl = int((duration - 6.0) / dt)
        lt = LineTimes(t0=t_mid - 0.5 * nl * dt, dt=dt, n_lines=nl)
        corr = true_correction(rng, t_mid, 1.0, offset_sigma=np.radians(0.01))
        models[name] = PushbroomModel(cam, lt, TrajectoryInterpolator(tr, frame), LEVER_CAM, (0, 0, 0),
                                      TRUE_BORESIGHT, corr, n_lines=nl)
        sdata[name] = StripData(name, cam, lt, tr, nl, LEVER_CAM, (0, 0, 0), (0, 0, 0))
        truth_corr[name] = corr
        h = np.radians(hd)
        tracks[name] = (np.array([e, n]), np.array([np.sin(h), np.cos(h)]), 0.5 * 70.0 * (duration - 6.0))
    n_points = max(50, int(points_per_km2 * (width + 2000) * (block_h + 2000) / 1e6))
    P = np.column_stack([rng.uniform(-0.5 * width - 1000, 0.5 * width + 1000, n_points),
                         rng.uniform(-0.5 * block_h - 1000, 0.5 * block_h + 1000, n_points),
                         np.zeros(n_points)])
    P[:, 2] = 40.0 * np.sin(P[:, 0] / 700.0) + 30.0 * np.cos(P[:, 1] / 900.0) + rng.uniform(-20, 20, n_points)
    ids = np.array([f"P{i:05d}" for i in range(n_points)], dtype=object)
    parts = []
    for name, model in models.items():
        c, d, half = tracks[name]
        rel = P[:, :2] - c
        along, across = rel @ d, rel @ np.array([d[1], -d[0]])
        near = np.flatnonzero((np.abs(across) < 0.45 * swath) & (np.abs(along) < half - 700.0))
        for ch in ("forward", "nadir", "backward"):
            lines, samples, flags = pj.ground_to_image(model, ch, P[near])
            ok = flags == 0
            parts.append((near[ok], np.full(ok.sum(), name, dtype=object), np.full(ok.sum(), ch, dtype=object),
                          lines[ok], samples[ok]))
    pi = np.concatenate([p[0] for p in parts])
    seen = np.bincount(pi, minlength=n_points)
    keep = seen[pi] >= 2
    pi = pi[keep]
    line = np.concatenate([p[3] for p in parts])[keep] + rng.normal(0, noise_px, pi.size)
    samp = np.concatenate([p[4] for p in parts])[keep] + rng.normal(0, noise_px, pi.size)
    obs = ImageObservations(ids[pi], np.concatenate([p[1] for p in parts])[keep],
                            np.concatenate([p[2] for p in parts])[keep], line, samp, 0.3)
    used = np.unique(pi)
    n_control = n_control or max(4, n_strips // 3)
    ctrl = rng.choice(used, size=min(n_control, used.size), replace=False)
    ground = GroundPointsM(ids[ctrl], P[ctrl] + rng.normal(0, 0.02, (ctrl.size, 3)), np.full((ctrl.size, 3), 0.02),
                           np.full(ctrl.size, "control", dtype=object))
    problem = Problem(frame, sdata, obs, ground)
    truth = {"boresight": TRUE_BORESIGHT, "corrections": truth_corr, "models": models, "P": P, "ids": ids,
             "layout": layout}
    return problem, truth
