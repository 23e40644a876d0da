"""trajectory.csv and Applanix SBET (docs/formats.md, section 5) <-> :class:`Trajectory`.

CSV: ``time,lat,lon,h,v_n,v_e,v_d,roll,pitch,heading`` of the IMU centre (deg, deg, m,
m/s NED, deg), optional ``sigma_*`` columns: ``sigma_<name>`` of an angle column
(lat, lon, roll, pitch, heading) in degrees in the file and radians in
``Trajectory.sigmas``; all other sigma columns (e.g. sigma_n, sigma_e, sigma_u,
sigma_v_n) are taken as metres or m/s and kept as they are.

SBET (``*.out`` / ``*.sbet``): headerless records of 17 little-endian float64:
time (s), latitude, longitude (rad), altitude (m, ellipsoidal), x_vel, y_vel, z_vel
(m/s, wander-azimuth frame), roll, pitch, platform_heading, wander_angle (rad),
x/y/z body acceleration (m/s^2), x/y/z body angular rate (rad/s).

Wander-azimuth convention (Applanix POS "standard navigation record", as quoted by
several SBET readers): the velocity frame is locally level; if its X axis points North
its Y axis points West and Z Up; the wander angle w relates it to north by
``true_heading = platform_heading - wander_angle``, i.e. the wander X axis has azimuth
-w. Hence

    v_north =  x_vel cos w - y_vel sin w
    v_east  = -x_vel sin w - y_vel cos w
    v_down  = -z_vel

This 2x2 map is its own inverse, which the writer uses. The writer stores w = 0,
platform_heading = heading, zero body accelerations and angular rates (the plugin
never reads them). Headings read from SBET are wrapped to [-pi, pi).
"""
from __future__ import annotations

import os

import numpy as np

from ..geodesy.ellipsoid import meridian_radius, prime_vertical_radius
from ..geometry.trajectory import Trajectory
from ._checks import check_gaps, check_increasing
from .atomic import atomic_path
from .csv_table import read_csv, read_header, write_csv
from .errors import MissionFileError, add_problem

COLUMNS = ("time", "lat", "lon", "h", "v_n", "v_e", "v_d", "roll", "pitch", "heading")
ANGLE_COLUMNS = ("lat", "lon", "roll", "pitch", "heading")
SBET_FIELDS = ("time", "lat", "lon", "alt", "x_vel", "y_vel", "z_vel", "roll", "pitch",
               "platform_heading", "wander_angle", "x_acc", "y_acc", "z_acc",
               "x_ang_rate", "y_ang_rate", "z_ang_rate")
SBET_EXTENSIONS = (".out", ".sbet")


def is_sbet_path(path) -> bool:
    return os.fspath(path).lower().endswith(SBET_EXTENSIONS)


def read_trajectory(path, problems=None) -> Trajectory:
    """Read a trajectory: SBET for ``*.out`` / ``*.sbet``, else trajectory.csv."""
    return read_sbet(path, problems) if is_sbet_path(path) else read_trajectory_csv(path, problems)


def _sigma_is_angle(col):
    return col[len("sigma_"):] in ANGLE_COLUMNS


def _unit_checks(path, time, lat, lon, h, v, rph, lines, problems, deg_file):
    """Findings about angle units: positions and headings compared with velocities."""
    n = time.size
    if n < 3:
        return
    dt = np.diff(time)
    latm = 0.5 * (lat[1:] + lat[:-1])
    vn = 0.5 * (v[1:, 0] + v[:-1, 0])
    ve = 0.5 * (v[1:, 1] + v[:-1, 1])
    speed = np.hypot(vn, ve)
    moving = speed > 5.0
    if np.count_nonzero(moving) >= 2:
        # position-derived north/east speed versus the stored velocity
        dn = np.diff(lat) * (meridian_radius(latm) + h[1:]) / dt
        de = np.diff(lon) * (prime_vertical_radius(latm) + h[1:]) * np.cos(latm) / dt
        ratio = float(np.median(np.hypot(dn, de)[moving] / speed[moving]))
        if deg_file and 0.3 * np.pi / 180 < ratio < 3 * np.pi / 180:
            add_problem(problems, "error", path, "lat/lon look like radians: read as degrees the "
                        f"positions move {ratio:.3g} times as fast as the velocities say; the file "
                        "must give degrees", line=int(lines[1]), column="lat")
        elif 0.3 < ratio < 3.0:
            pass
        elif not deg_file and 0.3 * 180 / np.pi < ratio < 3 * 180 / np.pi:
            add_problem(problems, "error", path, "latitude/longitude look like degrees, SBET needs "
                        "radians", line=None, column="lat")
        else:
            add_problem(problems, "warning", path, "positions and velocities disagree: the "
                        f"position change is {ratio:.3g} times the velocity", line=int(lines[1]),
                        column="v_n")
        if 0.3 < ratio < 3.0:
            # the direction too: swapped or mirrored velocity components keep the speed
            off = float(np.degrees(np.median(np.abs(np.angle((dn + 1j * de) * np.conj(vn + 1j * ve))[moving]))))
            if off > 30.0:
                # SBET: a warning (the plugin interpolates positions with the velocities, a
                # few cm at 200 Hz; the wander-frame reading is the one SBET readers quote)
                what = ("the wander-azimuth reading of x_vel, y_vel (docs/formats.md) does not fit this file"
                        if not deg_file else "v_n, v_e swapped or of another frame (north, east, down asked)")
                add_problem(problems, "error" if deg_file else "warning", path, f"the velocities point "
                            f"{off:.0f} deg away from the direction the positions move: {what}",
                            line=int(lines[1]) if deg_file else None, column="v_n")
        if deg_file:
            track = np.arctan2(ve[moving], vn[moving])
            hd = 0.5 * (rph[1:, 2] + rph[:-1, 2])[moving]
            def spread(a):
                return float(np.median(np.abs((a - track + np.pi) % (2 * np.pi) - np.pi)))
            as_deg, as_rad = spread(hd), spread(np.degrees(hd))
            if as_rad < np.radians(20) and as_deg > np.radians(30) and as_deg > 4 * as_rad:
                add_problem(problems, "error", path, "heading looks like radians: the flight "
                            f"direction differs from it by {np.degrees(as_deg):.3g} deg read as "
                            f"degrees but {np.degrees(as_rad):.3g} deg read as radians; the file "
                            "must give degrees", line=int(lines[1]), column="heading")


# turns that tell the roll's sign: a coordinated bank above this (deg) for this long (s)
TURN_BANK_DEG, TURN_MIN_S = 10.0, 10.0


def _roll_sign_check(path, time, v, rph, lines, problems):
    """In turns the aircraft banks into the turn: a right turn (heading increasing) needs
    the right wing down, a positive roll (docs/formats.md, section 2: FRD body,
    ``R_b^n = Rz(h) Ry(p) Rx(r)``); the coordinated bank is atan(V dpsi/dt / g), with
    the turn rate from the velocity's direction. A record with 10 s or more of such turns
    whose roll has the opposite sign almost everywhere has its roll mirrored (another
    body frame, e.g. ENU or x-right); an error naming that."""
    if time.size < 10:
        return
    track = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    speed = np.hypot(v[:, 0], v[:, 1])
    rate = np.gradient(track, time)
    bank = np.arctan(speed * rate / 9.81)
    turning = (np.abs(bank) > np.radians(TURN_BANK_DEG)) & (speed > 5.0)
    dt = np.gradient(time)
    if float(np.sum(dt[turning])) < TURN_MIN_S:
        return
    r = rph[turning, 0]
    against = (np.sign(r) == -np.sign(bank[turning])) & (np.abs(r) > np.radians(3.0))
    if np.mean(against) > 0.8:
        k = int(np.flatnonzero(turning)[0])
        add_problem(problems, "error", path, "roll looks mirrored: in the turns (from "
                    f"{time[k]:.1f} s, {float(np.sum(dt[turning])):.0f} s of them) the roll is "
                    f"{np.degrees(np.median(np.abs(r))):.0f} deg the other way than the bank of the turn; "
                    "roll must be positive with the right wing down (body x forward, y right, z down)",
                    line=int(lines[k]), column="roll")


def read_trajectory_csv(path, problems=None) -> Trajectory:
    """Read trajectory.csv strictly (degrees in the file -> radians). Findings (angles
    that look like radians: error; gaps: warning) go to ``problems``."""
    header, _ = read_header(path)
    sig_cols = tuple(c for c in header if c.startswith("sigma_"))
    t = read_csv(path, required=COLUMNS, optional=sig_cols, min_rows=2)
    check_increasing(t)
    lat, lon = t["lat"], t["lon"]
    for name, lim in (("lat", 90.0), ("lon", 360.0)):
        bad = np.abs(t[name]) > lim
        if bad.any():
            i = int(np.argmax(bad))
            raise t.error(i, name, f"{name} {t[name][i]!r} outside -{lim:g}..{lim:g} degrees")
    sigmas = {}
    for c in sig_cols:
        if np.any(t[c] < 0):
            i = int(np.argmax(t[c] < 0))
            raise t.error(i, c, f"negative sigma {t[c][i]!r}")
        sigmas[c] = np.radians(t[c]) if _sigma_is_angle(c) else t[c].copy()
    v = np.column_stack([t["v_n"], t["v_e"], t["v_d"]])
    rph = np.radians(np.column_stack([t["roll"], t["pitch"], t["heading"]]))
    local = []
    _unit_checks(path, t["time"], np.radians(lat), np.radians(lon), t["h"], v, rph, t.lines, local, True)
    _roll_sign_check(path, t["time"], v, rph, t.lines, local)
    check_gaps(t, local, "trajectory")
    if problems is not None:
        problems.extend(local)
    return Trajectory(t["time"], np.radians(lat), np.radians(lon), t["h"], v, rph, sigmas)


def write_trajectory_csv(path, traj: Trajectory, extra=None):
    """Write trajectory.csv atomically (radians -> degrees), sigma columns included;
    ``extra``: more columns {name: (N,) values} after them (extra columns are allowed, docs/formats.md section 5;
    the reader ignores them), e.g. mechanize's ``gps_aided`` flag (0/1)."""
    cols = [traj.time, np.degrees(traj.lat), np.degrees(traj.lon), traj.h,
            traj.v_ned[:, 0], traj.v_ned[:, 1], traj.v_ned[:, 2],
            *np.degrees(traj.rph).T]
    header = list(COLUMNS)
    for c, arr in (traj.sigmas or {}).items():
        name = c if c.startswith("sigma_") else "sigma_" + c
        header.append(name)
        cols.append(np.degrees(arr) if _sigma_is_angle(name) else np.asarray(arr, float))
    for name, arr in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(arr))
    write_csv(path, header, cols)


def wander_to_ned(x_vel, y_vel, z_vel, wander):
    """NED velocity (N,3) from SBET wander-frame velocities (see module docstring)."""
    c, s = np.cos(wander), np.sin(wander)
    return np.column_stack([x_vel * c - y_vel * s, -x_vel * s - y_vel * c, -np.asarray(z_vel)])


def ned_to_wander(v_ned, wander):
    """SBET (x_vel, y_vel, z_vel) from NED velocity (N,3) and wander angle (rad)."""
    v = np.asarray(v_ned, float).reshape(-1, 3)
    c, s = np.cos(wander), np.sin(wander)
    return v[:, 0] * c - v[:, 1] * s, -v[:, 0] * s - v[:, 1] * c, -v[:, 2]


def read_sbet(path, problems=None) -> Trajectory:
    """Read an Applanix SBET file (see module docstring). "line" in errors and findings
    is the 1-based record number."""
    path = os.fspath(path)
    try:
        raw = np.fromfile(path, dtype="<f8")
    except FileNotFoundError:
        raise MissionFileError(path, "file not found") from None
    except (OSError, ValueError) as exc:
        raise MissionFileError(path, f"cannot read SBET: {exc}") from None
    if raw.size == 0 or raw.size % 17:
        size = os.path.getsize(path)
        raise MissionFileError(path, f"size {size} bytes is not a whole number of SBET records "
                               "(17 float64 = 136 bytes each)")
    rec = raw.reshape(-1, 17)
    bad = ~np.isfinite(rec)
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise MissionFileError(path, f"record {i + 1}: {SBET_FIELDS[k]} is not a finite number",
                               line=int(i + 1), column=SBET_FIELDS[k])
    time = rec[:, 0]
    d = np.diff(time)
    if np.any(d <= 0):
        i = int(np.argmax(d <= 0)) + 1
        raise MissionFileError(path, f"record {i + 1}: time {time[i]!r} is not after record {i}'s "
                               f"{time[i - 1]!r}; times must increase strictly", line=i + 1, column="time")
    if rec.shape[0] < 2:
        raise MissionFileError(path, "an SBET trajectory needs at least two records")
    lat, lon, alt = rec[:, 1], rec[:, 2], rec[:, 3]
    if np.any(np.abs(lat) > np.pi / 2 + 1e-9) or np.any(np.abs(lon) > 2 * np.pi + 1e-9):
        i = int(np.argmax((np.abs(lat) > np.pi / 2 + 1e-9) | (np.abs(lon) > 2 * np.pi + 1e-9)))
        raise MissionFileError(path, f"record {i + 1}: latitude/longitude are not radians "
                               f"({lat[i]!r}, {lon[i]!r})", line=i + 1, column="lat")
    w = rec[:, 10]
    v = wander_to_ned(rec[:, 4], rec[:, 5], rec[:, 6], w)
    heading = (rec[:, 9] - w + np.pi) % (2 * np.pi) - np.pi
    rph = np.column_stack([rec[:, 7], rec[:, 8], heading])
    local = []
    _unit_checks(path, time, lat, lon, alt, v, rph, np.arange(1, time.size + 1), local, False)
    _roll_sign_check(path, time, v, rph, np.arange(1, time.size + 1), local)
    if problems is not None:
        problems.extend(local)
    return Trajectory(time, lat, lon, alt, v, rph)


def write_sbet(path, traj: Trajectory):
    """Write an SBET file atomically (wander angle 0, see module docstring)."""
    n = len(traj.time)
    rec = np.zeros((n, 17), dtype="<f8")
    rec[:, 0], rec[:, 1], rec[:, 2], rec[:, 3] = traj.time, traj.lat, traj.lon, traj.h
    w = np.zeros(n)
    rec[:, 4], rec[:, 5], rec[:, 6] = ned_to_wander(traj.v_ned, w)
    rec[:, 7], rec[:, 8] = traj.rph[:, 0], traj.rph[:, 1]
    rec[:, 9] = traj.rph[:, 2] + w
    rec[:, 10] = w
    with atomic_path(path) as tmp:
        rec.tofile(tmp)


def write_trajectory(path, traj: Trajectory):
    """Write SBET for ``*.out`` / ``*.sbet``, else trajectory.csv."""
    if is_sbet_path(path):
        write_sbet(path, traj)
    else:
        write_trajectory_csv(path, traj)
