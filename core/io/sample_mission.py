"""A tiny, deterministic, geometrically consistent sample mission (tests, ``make demo``).

``write_sample_mission(folder)`` writes one strip over the Big Tujunga area (about
lat 34.30, lon -118.20, CRS EPSG:32611): a 3-channel camera of 100 detectors
(f = 60 mm, 0.1 mm detectors, x = +20/0/-20 mm), 800 lines at 20 Hz, flown at 70 m/s
along a constant track azimuth of 75 deg, 2000 m above a flat ground at ellipsoidal
height 1000 m, with roll 0.5 deg, pitch 1.0 deg, crab 2 deg.

Everything follows docs/formats.md, sections 2-4 rigorously on WGS84 (no flat-earth shortcuts):

* trajectory.csv (50 Hz, IMU centre), gps.csv (10 Hz, antenna = IMU + R_n^e R_b^n a_gps,
  sigmas 0.05/0.05/0.10 m) and imu.csv (100 Hz increments, from the exact kinematics:
  w_ib^b = R_n^b (w_ie^n + w_en^n + w_nb^n), f^b = R_n^b (dv^n/dt + (2 w_ie^n + w_en^n)
  x v^n - g^n), g = WGS84 normal gravity), all covering the strip with 10 s margins;
* the rasters are rendered by intersecting every detector's ray (2x2 sub-samples per
  pixel) with the ground surface h = 1000 m and sampling a value-noise texture with
  signalized targets (white disc r = 4 m, dark ring to 7 m) at the ground points;
* measurements.csv holds the exact (noise-free) image positions of the 15 ground
  points (source ``manual``) and of 6 tie points without ground coordinates
  (source ``tie``), computed by solving the collinearity equation for the line time.

Boresight is zero; lever arms a_cam = (0, 0, -0.25) m, a_gps = (0.1, 0, -1.2) m.
"""
from __future__ import annotations

import os

import numpy as np

from ..geometry.camera import Camera, Channel, Distortion
from ..geodesy.crs import MissionCrs
from ..geodesy.ellipsoid import (A, E2, OMEGA_E, ecef_to_geodetic, geodetic_to_ecef,
                                 meridian_radius, ned_to_ecef_matrix, prime_vertical_radius)
from ..geodesy.gravity import normal_gravity
from ..geodesy.local_frame import LocalFrame
from ..geometry.line_times import LineTimes
from ..geometry.rotations import boresight_matrix, rx, ry, rz
from ..geometry.trajectory import Trajectory
from .gps_io import GpsRecord
from .ground_points_io import GroundPoints
from .imu_io import ImuRecord
from .measurements_io import Measurements
from .mission_io import StripData, write_mission

CRS = "EPSG:32611"
LAT_C, LON_C = np.radians(34.30), np.radians(-118.20)
H_GROUND = 1000.0
H_FLIGHT = H_GROUND + 2000.0
SPEED = 70.0
TRACK = np.radians(75.0)
ROLL, PITCH, CRAB = np.radians(0.5), np.radians(1.0), np.radians(2.0)
T0, DT_LINE, N_LINES = 302460.0, 0.05, 800
MARGIN = 10.0
LEVER_CAM = np.array([0.0, 0.0, -0.25])
LEVER_GPS = np.array([0.1, 0.0, -1.2])
STRIP = "strip01"


# Bit-reproducible linear algebra: numpy's matmul/einsum may round differently with
# memory alignment (SIMD/BLAS kernels); elementwise products summed over a short axis
# do not, so the written files are identical on every run.
def _mm(A, B):
    """A @ B for stacks of 3x3 matrices (broadcasting)."""
    return (np.asarray(A)[..., :, :, None] * np.asarray(B)[..., None, :, :]).sum(axis=-2)


def _mv(R, v):
    """R @ v for stacks of 3x3 matrices and 3-vectors (broadcasting)."""
    return (np.asarray(R) * np.asarray(v)[..., None, :]).sum(axis=-1)


def _T(R):
    return np.swapaxes(R, -1, -2)


def _rph_to_matrix(roll, pitch, heading):
    """R_b^n = Rz(h) Ry(p) Rx(r) (docs/formats.md, section 2)."""
    return _mm(rz(heading), _mm(ry(pitch), rx(roll)))


def _to_m(frame, X):
    return _mv(frame.R_e_m, np.asarray(X) - frame.origin_ecef)


def _from_m(frame, xm):
    return ecef_to_geodetic(_mv(_T(frame.R_e_m), xm) + frame.origin_ecef)


def sample_camera() -> Camera:
    chans = {n: Channel(n, 100, x, -4.95, 0.1) for n, x in
             (("forward", 20.0), ("nadir", 0.0), ("backward", -20.0))}
    return Camera("ThreeLine sample camera", 60.0, (0.0, 0.0), 0.1, chans, Distortion())


class _Flight:
    """Exact kinematics of the sample flight (positions linear in lat/lon)."""

    def __init__(self):
        self.t_mid = T0 + DT_LINE * (N_LINES - 1) / 2
        mc, nc = meridian_radius(LAT_C), prime_vertical_radius(LAT_C)
        self.dlat = SPEED * np.cos(TRACK) / (mc + H_FLIGHT)
        self.dlon = SPEED * np.sin(TRACK) / ((nc + H_FLIGHT) * np.cos(LAT_C))

    def geodetic(self, t):
        t = np.asarray(t, float) - self.t_mid
        return LAT_C + self.dlat * t, LON_C + self.dlon * t, np.full(t.shape, H_FLIGHT)

    def v_ned(self, t):
        lat, _, h = self.geodetic(t)
        return np.stack([(meridian_radius(lat) + h) * self.dlat,
                         (prime_vertical_radius(lat) + h) * np.cos(lat) * self.dlon,
                         np.zeros_like(lat)], axis=-1)

    def heading(self, t):
        v = self.v_ned(t)
        return np.arctan2(v[..., 1], v[..., 0]) + CRAB

    def rph(self, t):
        hd = self.heading(t)
        return np.stack([np.full_like(hd, ROLL), np.full_like(hd, PITCH), hd], axis=-1)

    def R_b_n(self, t):
        return _rph_to_matrix(ROLL, PITCH, self.heading(t))

    def R_b_e(self, t):
        lat, lon, _ = self.geodetic(t)
        return _mm(ned_to_ecef_matrix(lat, lon), self.R_b_n(t))

    def imu_ecef(self, t):
        return geodetic_to_ecef(*self.geodetic(t))

    def point_ecef(self, t, lever_b):
        return self.imu_ecef(t) + _mv(self.R_b_e(t), lever_b)

    def v_dot(self, t):
        """dv^n/dt (N,3) m/s^2, analytic (v_n = (M + h) dlat/dt, v_e = (N + h) cos(lat) dlon/dt)."""
        lat, _, h = self.geodetic(t)
        s, c = np.sin(lat), np.cos(lat)
        w = 1.0 - E2 * s * s
        dM = 3.0 * A * (1.0 - E2) * E2 * s * c / w ** 2.5          # dM/dlat
        dN = A * E2 * s * c / w ** 1.5                              # dN/dlat
        return np.stack([dM * self.dlat ** 2,
                         (dN * c - (prime_vertical_radius(lat) + h) * s) * self.dlat * self.dlon,
                         np.zeros_like(lat)], axis=-1)

    def rates(self, t):
        """(w_ib^b, f^b) (N,3) rad/s, m/s^2 at times t."""
        lat, _, h = self.geodetic(t)
        v = self.v_ned(t)
        vdot = self.v_dot(t)
        rm, rn = meridian_radius(lat) + h, prime_vertical_radius(lat) + h
        w_ie = OMEGA_E * np.stack([np.cos(lat), np.zeros_like(lat), -np.sin(lat)], axis=-1)
        w_en = np.stack([v[:, 1] / rn, -v[:, 0] / rm, -v[:, 1] * np.tan(lat) / rn], axis=-1)
        # heading = atan2(v_e, v_n) + crab: its rate from the velocity and its derivative
        hdot = (v[:, 0] * vdot[:, 1] - v[:, 1] * vdot[:, 0]) / (v[:, 0] ** 2 + v[:, 1] ** 2)
        w_nb = np.stack([np.zeros_like(lat), np.zeros_like(lat), hdot], axis=-1)
        g = np.stack([np.zeros_like(lat), np.zeros_like(lat), normal_gravity(lat, h)], axis=-1)
        f_n = vdot + np.cross(2 * w_ie + w_en, v) - g
        R_n_b = _T(self.R_b_n(t))
        return _mv(R_n_b, w_ie + w_en + w_nb), _mv(R_n_b, f_n)


def _camera_pose(fl, t):
    """Perspective centre (N,3) and R_c^e (N,3,3) at times t."""
    R_c_e = _mm(fl.R_b_e(t), boresight_matrix(0.0, 0.0, 0.0))
    return fl.point_ecef(t, LEVER_CAM), R_c_e


def _image_coords(fl, cam, X, t):
    """Ideal focal-plane (x, y) mm of ECEF points X (N,3) seen at times t (N,)."""
    C, R = _camera_pose(fl, t)
    u = _mv(_T(R), X - C)
    f = cam.focal_length_mm
    return -f * u[:, 0] / u[:, 2], -f * u[:, 1] / u[:, 2]


def _ground_to_image(fl, cam, lt, X):
    """Exact (line, sample) of ground points X (N,3) for every channel."""
    out = {}
    for name, ch in cam.channels.items():
        t = np.full(len(X), fl.t_mid)
        for _ in range(30):
            x, _ = _image_coords(fl, cam, X, t)
            x2, _ = _image_coords(fl, cam, X, t + 1e-3)
            step = (x - ch.x_mm) / ((x2 - x) / 1e-3)
            t = t - step
            if np.all(np.abs(step) < 1e-10):
                break
        _, y = _image_coords(fl, cam, X, t)
        out[name] = (lt.line(t), (y - ch.y_first_mm) / ch.y_step_mm)
    return out


def _intersect_ground(C, d):
    """ECEF points where rays C + lam d (N,3) meet the surface h = H_GROUND."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    lat, lon, h = ecef_to_geodetic(C)
    up = -ned_to_ecef_matrix(lat, lon)[..., :, 2]
    lam = (h - H_GROUND) / -np.sum(d * up, axis=-1)
    for _ in range(4):
        X = C + lam[..., None] * d
        lat, lon, h = ecef_to_geodetic(X)
        up = -ned_to_ecef_matrix(lat, lon)[..., :, 2]
        lam = lam - (h - H_GROUND) / np.sum(d * up, axis=-1)
    return C + lam[..., None] * d


class _Texture:
    """Value noise (6 m and 24 m cells) plus signalized targets, in ground m coordinates."""

    def __init__(self, targets_m, seed=20240517):
        rng = np.random.RandomState(seed)
        self.fine = rng.uniform(0, 1, (1101, 1101))     # 6 m cells, +-3300 m
        self.coarse = rng.uniform(0, 1, (301, 301))     # 24 m cells, +-3600 m
        self.targets = np.asarray(targets_m, float)[:, :2]

    @staticmethod
    def _bilinear(grid, cell, e, n):
        half = (grid.shape[0] - 1) / 2
        u = np.clip(e / cell + half, 0, grid.shape[1] - 1.001)
        v = np.clip(n / cell + half, 0, grid.shape[0] - 1.001)
        i, j = v.astype(int), u.astype(int)
        fv, fu = v - i, u - j
        return ((1 - fv) * ((1 - fu) * grid[i, j] + fu * grid[i, j + 1])
                + fv * ((1 - fu) * grid[i + 1, j] + fu * grid[i + 1, j + 1]))

    def __call__(self, e, n):
        val = 60 + 70 * self._bilinear(self.fine, 6.0, e, n) + 60 * self._bilinear(self.coarse, 24.0, e, n)
        for te, tn in self.targets:
            r = np.hypot(e - te, n - tn)
            val = np.where(r < 7.0, 20.0, val)
            val = np.where(r < 4.0, 250.0, val)
        return val


def _render(fl, cam, lt, frame, texture):
    images = {}
    lines = np.arange(N_LINES, dtype=float)
    for name, ch in cam.channels.items():
        acc = np.zeros((N_LINES, ch.detectors))
        for dl in (-0.25, 0.25):
            t = lt.time(lines + dl)
            C, R = _camera_pose(fl, t)
            for ds in (-0.25, 0.25):
                xc = cam.ray_c(name, np.arange(ch.detectors) + ds)           # (S,3) m
                d = _mv(R[:, None], xc[None, :])                             # (L,S,3)
                X = _intersect_ground(np.broadcast_to(C[:, None, :], d.shape).reshape(-1, 3),
                                      d.reshape(-1, 3))
                xm = _to_m(frame, X)
                acc += texture(xm[:, 0], xm[:, 1]).reshape(acc.shape)
        images[name] = np.clip(np.rint(acc / 4), 0, 255).astype(np.uint8)
    return images


def _ground_point(frame, along, across):
    """ECEF of the ground point at (along, across) m from the centre (along the track)."""
    e = along * np.sin(TRACK) + across * np.cos(TRACK)
    n = along * np.cos(TRACK) - across * np.sin(TRACK)
    lat, lon, _ = _from_m(frame, np.column_stack([e, n, np.zeros_like(e)]))
    return geodetic_to_ecef(lat, lon, np.full(lat.shape, H_GROUND))


def sample_mission_data():
    """In-memory content of the sample mission: dict with camera, strip (StripData),
    ground_points (GroundPoints in EPSG:32611), measurements, origin (rad, rad, m), crs."""
    fl = _Flight()
    cam = sample_camera()
    lt = LineTimes(t0=T0, dt=DT_LINE, n_lines=N_LINES)
    frame = LocalFrame(LAT_C, LON_C, H_GROUND)
    t_a, t_b = T0 - MARGIN, T0 + DT_LINE * (N_LINES - 1) + MARGIN

    # trajectory (50 Hz) and GPS (10 Hz)
    tt = np.round(np.arange(t_a, t_b + 1e-9, 0.02), 6)
    lat, lon, h = fl.geodetic(tt)
    rph = fl.rph(tt)
    rph[:, 2] = (rph[:, 2] + np.pi) % (2 * np.pi) - np.pi
    traj = Trajectory(tt, lat, lon, h, fl.v_ned(tt), rph)
    tg = np.round(np.arange(t_a, t_b + 1e-9, 0.1), 6)
    glat, glon, gh = ecef_to_geodetic(fl.point_ecef(tg, LEVER_GPS))
    gps = GpsRecord.from_geodetic(tg, glat, glon, gh, np.tile([0.05, 0.05, 0.10], (tg.size, 1)))

    # IMU increments (100 Hz), Simpson's rule over each interval
    ti = np.round(np.arange(t_a, t_b + 1e-9, 0.01), 6)
    w0, f0 = fl.rates(ti)
    wm, fm = fl.rates(0.5 * (ti[1:] + ti[:-1]))
    dti = np.diff(ti)[:, None]
    dth = np.vstack([np.zeros((1, 3)), dti * (w0[:-1] + 4 * wm + w0[1:]) / 6])
    dv = np.vstack([np.zeros((1, 3)), dti * (f0[:-1] + 4 * fm + f0[1:]) / 6])
    imu = ImuRecord(ti, dth, dv, "increments")

    # ground points: 5 x 3 grid in the triple-overlap area, and 6 tie points
    along = np.repeat([-550.0, -275.0, 0.0, 275.0, 550.0], 3)
    across = np.tile([-100.0, 0.0, 100.0], 5)
    Xg = _ground_point(frame, along, across)
    ids = [f"P{k + 1:02d}" for k in range(len(Xg))]
    role = ["control" if k in (0, 2, 6, 12, 14) else "check" for k in range(len(Xg))]
    crs = MissionCrs(CRS, frame)
    glat2, glon2, gh2 = ecef_to_geodetic(Xg)
    x, y, z = crs.geodetic_to_crs(glat2, glon2, gh2)
    sig = np.array([[0.02, 0.02, 0.03] if r == "control" else [0.05, 0.05, 0.08] for r in role])
    points = GroundPoints(np.array(ids, object), np.column_stack([x, y, z]), sig, np.array(role, object))
    Xt = _ground_point(frame, np.array([-420.0, -140.0, 140.0, 420.0, -300.0, 300.0]),
                       np.array([60.0, -60.0, 60.0, -60.0, -130.0, 130.0]))
    tids = [f"T{k + 1}" for k in range(len(Xt))]

    # measurements
    rows = []
    for X, pid, src in ((Xg, ids, "manual"), (Xt, tids, "tie")):
        obs = _ground_to_image(fl, cam, lt, X)
        for name in cam.channels:
            ln, sm = obs[name]
            for k in range(len(X)):
                if 0 <= ln[k] <= N_LINES - 1 and -0.5 <= sm[k] <= cam.channels[name].detectors - 0.5:
                    rows.append((pid[k], STRIP, name, float(ln[k]), float(sm[k]), 0.3, src))
    cols = list(zip(*rows))
    meas = Measurements(cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6])

    texture = _Texture(_to_m(frame, Xg))
    images = _render(fl, cam, lt, frame, texture)
    strip = StripData(STRIP, images, lt, imu=imu, gps=gps, trajectory=traj,
                      lever_arm_camera=LEVER_CAM, lever_arm_gps=LEVER_GPS, boresight=np.zeros(3))
    return {"camera": cam, "strip": strip, "ground_points": points, "measurements": meas,
            "origin": (LAT_C, LON_C, H_GROUND), "crs": CRS}


def write_sample_mission(folder) -> str:
    """Write the sample mission into ``folder`` (created if needed) and return the path
    of its mission.json. Deterministic: the same files every time."""
    d = sample_mission_data()
    return write_mission(os.fspath(folder), crs=d["crs"], camera=d["camera"], strips=[d["strip"]],
                         ground_points=d["ground_points"], measurements=d["measurements"],
                         origin=d["origin"])
