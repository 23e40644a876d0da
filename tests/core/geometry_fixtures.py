"""Synthetic strips for geometry tests: analytic flight paths with exact derivatives."""
from __future__ import annotations

import numpy as np

from threeline.core.geometry.camera import Camera, Channel
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.line_times import LineTimes
from threeline.core.geometry.calibration import StripCorrection
from threeline.core.geometry.rotations import matrix_to_rph, rz, ry, rx
from threeline.core.geometry.sensor_model import PushbroomModel
from threeline.core.geometry.trajectory import Trajectory, TrajectoryInterpolator

ORIGIN = (np.radians(34.30), np.radians(-118.20), 1200.0)


def binned_dpa_camera(detectors=1000, pixel_mm=0.12, table=False):
    """DPA stereo geometry (f = 80 mm, +-25 deg) with binned detectors."""
    f = 80.0
    x_off = f * np.tan(np.radians(25.0))
    y_first = -(detectors - 1) / 2 * pixel_mm
    chans = {}
    for name, x in (("forward", x_off), ("nadir", 0.0), ("backward", -x_off)):
        tab = None
        if table:  # two butted arrays: the second half shifted along track, slightly bent
            s = np.arange(detectors)
            xs = x + np.where(s >= detectors // 2, 0.004, -0.003) + 1e-9 * (s - detectors / 2) ** 2
            tab = np.column_stack([xs, y_first + s * pixel_mm + np.where(s >= detectors // 2, 0.002, 0.0)])
        chans[name] = Channel(name, detectors, x, y_first, pixel_mm, tab)
    return Camera("DPA binned", f, (0.01, -0.02), pixel_mm, chans)


def flight(frame, duration=40.0, rate=200.0, speed=70.0, heading_deg=30.0, height=3200.0,
           turbulent=False, t0=302400.0, pitch_amp_deg=0.5):
    """Trajectory of the IMU centre: straight line, optionally with turbulence.

    Position in m: p(t) = p0 + v t + wander; attitude R_b^m = R_n^m... built from
    heading/pitch/roll in m, converted rigorously to n.
    """
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    hd = np.radians(heading_deg)
    direction = np.array([np.sin(hd), np.cos(hd), 0.0])
    side = np.array([np.cos(hd), -np.sin(hd), 0.0])
    p = (-0.5 * duration * speed) * direction + speed * t[:, None] * direction
    v = np.tile(speed * direction, (t.size, 1))
    roll = np.zeros_like(t)
    pitch = np.zeros_like(t)
    yaw = np.full_like(t, hd)
    if turbulent:
        for amp, f_hz, ph in ((3.0, 0.13, 0.3), (1.5, 0.7, 1.1)):
            w = 2 * np.pi * f_hz
            p = p + (amp * np.sin(w * t + ph))[:, None] * side
            v = v + (amp * w * np.cos(w * t + ph))[:, None] * side
            p[:, 2] += amp * 0.5 * np.sin(w * t + 2 * ph)
            v[:, 2] += amp * 0.5 * w * np.cos(w * t + 2 * ph)
        roll = np.radians(1.5) * np.sin(2 * np.pi * 0.3 * t) + np.radians(0.1) * np.sin(2 * np.pi * 1.7 * t)
        # pitch rate stays below V/H (0.035 rad/s): every point imaged once per channel
        pitch = np.radians(pitch_amp_deg) * np.sin(2 * np.pi * 0.2 * t + 0.5) \
            + np.radians(0.05) * np.sin(2 * np.pi * 1.1 * t)
        yaw = yaw + np.radians(1.0) * np.sin(2 * np.pi * 0.1 * t) + np.radians(4.0)  # crab
    p[:, 2] += height
    lat, lon, h = frame.m_to_geodetic(p)
    R_n_m = frame.R_n_m(lat, lon)
    v_ned = np.einsum("nji,nj->ni", R_n_m, v)
    # attitude given in m as ENU heading: body FRD -> NED-like axes of m, then to n
    ned_of_m = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])   # R_(ned at origin)^m
    R_b_m = ned_of_m @ (rz(yaw) @ ry(pitch) @ rx(roll))
    R_b_n = np.swapaxes(R_n_m, -1, -2) @ R_b_m
    rph = np.stack(matrix_to_rph(R_b_n), axis=-1)
    return Trajectory(t0 + t, lat, lon, h, v_ned, rph)


def make_model(turbulent=False, table=False, correction=True, n_lines=None, camera=None,
               frame=None, height=3200.0, pitch_amp_deg=0.5):
    frame = frame or LocalFrame(*ORIGIN)
    cam = camera or binned_dpa_camera(table=table)
    traj = flight(frame, turbulent=turbulent, height=height, pitch_amp_deg=pitch_amp_deg)
    interp = TrajectoryInterpolator(traj, frame)
    gsd = (height - 1200.0) * cam.pixel_size_mm / cam.focal_length_mm
    dt = gsd / 70.0
    t_mid = traj.time[traj.time.size // 2]
    # centre the strip in time; leave margins for the trajectory
    nl = n_lines or int(30.0 / dt)
    lt = LineTimes(t0=t_mid - 0.5 * nl * dt, dt=dt, n_lines=nl)
    corr = StripCorrection(t_ref=t_mid, ins=dict(r0=1e-3, p0=-5e-4, h0=2e-3, r1=1e-6, p1=-2e-6, h1=3e-6),
                           gps_d0=np.array([0.3, -0.2, 0.5]), gps_d1=np.array([1e-3, 0, -2e-3])) if correction else None
    return PushbroomModel(cam, lt, interp, lever_arm_camera=(0.2, -0.1, -0.3), lever_arm_gps=(0.1, 0.0, -1.5),
                          boresight=np.radians([0.2, -0.15, 0.3]), correction=corr, n_lines=nl)
