"""Cross-checks between the files of a mission: units and time offsets that every
file passes on its own but that contradict another file (issue 15).

* :func:`gps_vs_trajectory`: where a strip has both a GPS record and a stored
  trajectory (they describe one flight), the antenna positions and the trajectory
  (IMU centre, lever arms of metres) must agree within :data:`AGREE_M`. A disagreement
  is named: heights in feet (ratio 0.3048), a time offset (estimated from the
  along-track difference over the velocity, e.g. the 18 s between GPS time and UTC),
  or else files that do not belong together.
* (angles in radians are found by the trajectory reader itself: the heading against
  the flight direction, :mod:`.trajectory_io`);
* :func:`heights_vs_ground`: the trajectory must fly above the ground points.
* :func:`line_time_problems`: the scan lines' times must lie inside the records that
  orient them, with a line rate of a pushbroom scanner; a ``line,time`` table is named.
* :func:`record_gaps`: gaps in the record that orients a strip (longer than
  :data:`GAP_FACTOR` times its median interval and :data:`GAP_MIN_S`) that fall
  inside the strip's lines; the lines inside them cannot be oriented by interpolation.

Every function returns a list of :class:`~.errors.Problem`; :func:`mission_cross_checks`
runs them on a loaded mission (validation and the workflows).
"""
from __future__ import annotations

import numpy as np

from ..geodesy.ellipsoid import geodetic_to_ecef
from .errors import Problem

AGREE_M = 20.0          # GPS antenna vs trajectory IMU centre (lever arms of metres, GPS biases)
FEET = 0.3048
GAP_FACTOR = 5.0
GAP_MIN_S = 1.0
LINE_DT_RANGE_S = (1e-5, 1.0)   # line periods of airborne pushbroom scanners


def _interp_ecef(t, traj, times):
    X = geodetic_to_ecef(traj.lat, traj.lon, traj.h)
    return np.column_stack([np.interp(times, t, X[:, k]) for k in range(3)])


def gps_vs_trajectory(gps, traj, strip_name, gps_path, traj_path) -> list:
    """Problems of a GPS record against the stored trajectory of the same strip."""
    t = traj.time
    inside = (gps.time >= t[0]) & (gps.time <= t[-1])
    if np.count_nonzero(inside) < 3:
        return [Problem("error", gps_path, None, f"strip '{strip_name}': the GPS epochs ({gps.time[0]:.3f}.."
                        f"{gps.time[-1]:.3f} s) do not overlap its trajectory ({t[0]:.3f}..{t[-1]:.3f} s in "
                        f"{traj_path}): different time scales?", "time")]
    tg = gps.time[inside]
    G = gps.ecef[inside]
    T = _interp_ecef(t, traj, tg)
    d = np.linalg.norm(G - T, axis=1)
    med = float(np.median(d))
    if med <= AGREE_M:
        return []
    h_g = gps.h[inside] if getattr(gps, "h", None) is not None else None
    h_t = np.interp(tg, t, traj.h)
    # heights in feet: horizontal agreement, heights in the ratio of a foot
    if h_g is not None:
        lat_t, lon_t = np.interp(tg, t, traj.lat), np.interp(tg, t, traj.lon)
        Tg = geodetic_to_ecef(lat_t, lon_t, h_g)            # trajectory position at the GPS height
        horiz = float(np.median(np.linalg.norm(G - Tg, axis=1)))
        if horiz <= AGREE_M and np.all(np.abs(h_t) > 100) and np.all(np.abs(h_g) > 100):
            r = float(np.median(h_g / h_t))
            for ratio, where, path in ((1 / FEET, "GPS", gps_path), (FEET, "trajectory", traj_path)):
                if abs(r / ratio - 1) < 0.01:
                    return [Problem("error", path, None, f"strip '{strip_name}': the {where} heights are "
                                    f"{r if ratio > 1 else 1 / r:.4f} times the "
                                    f"{'trajectory' if where == 'GPS' else 'GPS'}'s: heights in feet, the file "
                                    "must give metres", "h")]
            return [Problem("error", traj_path, None, f"strip '{strip_name}': the trajectory heights differ from "
                            f"the GPS heights by {float(np.median(h_t - h_g)):+.1f} m (median) while the "
                            "horizontal positions agree: another height datum or unit?", "h")]
    # a time offset: the difference lies along the track
    V = np.gradient(_interp_ecef(t, traj, t), t, axis=0)
    Vg = np.column_stack([np.interp(tg, t, V[:, k]) for k in range(3)])
    speed2 = np.sum(Vg ** 2, axis=1)
    moving = speed2 > 25.0
    if np.count_nonzero(moving) >= 3:
        tau = 0.0
        for _ in range(4):
            T = _interp_ecef(t, traj, tg + tau)
            dd = G - T
            tau += float(np.median(np.sum(dd[moving] * Vg[moving], axis=1) / speed2[moving]))
        ok = (tg + tau >= t[0]) & (tg + tau <= t[-1])
        if np.count_nonzero(ok) >= 3:
            res = float(np.median(np.linalg.norm(G[ok] - _interp_ecef(t, traj, tg[ok] + tau), axis=1)))
            if res <= AGREE_M and abs(tau) > 0.01:
                leap = " (the 18 s between GPS time and UTC?)" if abs(abs(tau) - 18.0) < 0.5 else ""
                return [Problem("error", gps_path, None, f"strip '{strip_name}': the GPS times are {tau:+.2f} s "
                                f"off the trajectory's ({traj_path}): the antenna positions match the trajectory "
                                f"{abs(tau):.2f} s {'later' if tau > 0 else 'earlier'}{leap}; one time scale "
                                "for all files of a mission (docs/formats.md, section 4)", "time")]
    return [Problem("error", gps_path, None, f"strip '{strip_name}': the GPS antenna positions are {med:.1f} m "
                    f"(median) from the trajectory {traj_path}: not the same flight, or different units or "
                    "time scales", "lat" if h_g is not None else "x")]


def heights_vs_ground(traj_h, path, strip_name, ground_h, camera=None, what="ground points") -> list:
    """Flying heights (m) of a strip against terrain heights (m) below it."""
    ground_h = np.asarray(ground_h, float)
    ground_h = ground_h[np.isfinite(ground_h)]
    if not ground_h.size or not np.size(traj_h):
        return []
    above = float(np.median(traj_h)) - float(np.max(ground_h))
    if above <= 0:
        return [Problem("error", path, None, f"strip '{strip_name}': the trajectory flies {-above:.0f} m below the "
                        f"highest of the {what} (heights in another datum or unit?)", "h")]
    return []


def line_time_problems(strip, spans) -> list:
    """Scan-line times against the records orienting the strip; ``spans``: kind ->
    (path, first, last) of its records."""
    lt = strip.line_times
    src = strip.line_times_path or strip.path
    col = "time" if strip.line_times_path else "line_times"
    n = lt.n_lines
    if n is None:
        return []
    try:
        t = lt.time(np.array([0.0, n - 1.0]))
    except (ValueError, TypeError):
        return []
    out = []
    dt = (t[1] - t[0]) / max(n - 1, 1)
    if not LINE_DT_RANGE_S[0] <= dt <= LINE_DT_RANGE_S[1]:
        out.append(Problem("error", src, strip.line(col) if not strip.line_times_path else None,
                           f"strip '{strip.name}': the line times give {dt:.3g} s per scan line ({n} lines over "
                           f"{t[1] - t[0]:.6g} s), outside {LINE_DT_RANGE_S[0]:g}..{LINE_DT_RANGE_S[1]:g} s: "
                           "times in other units (ms?) or a wrong line,time table", col))
    for kind, (path, a, b) in spans.items():
        if t[0] < a or t[1] > b:
            what = "line,time table" if strip.line_times_path else "line_times (t0, dt)"
            if kind == "GPS":
                # the mechanization covers the whole IMU record: lines beyond the GPS are
                # oriented free inertial (flagged gps_aided = 0), with growing sigmas
                out.append(Problem("warning", src, None, f"strip '{strip.name}': its {what} puts the lines at "
                                   f"{t[0]:.3f}..{t[1]:.3f} s, beyond the GPS record {path} ({a:.3f}..{b:.3f} s): "
                                   "those lines are oriented free inertial (or the times are on another "
                                   "time scale)", col))
            else:
                out.append(Problem("error", src, None, f"strip '{strip.name}': its {what} puts the lines at "
                                   f"{t[0]:.3f}..{t[1]:.3f} s, outside the {kind} record {path} "
                                   f"({a:.3f}..{b:.3f} s): the lines cannot be oriented (another time scale, "
                                   "or a wrong table?)", col))
            break
    return out


def record_gaps(times, strip, path=None, kind="trajectory"):
    """(problems, spans) of the gaps of a record (``times``) inside the strip's lines;
    spans: list of (t_a, t_b, first line, last line) of the lines inside each gap."""
    times = np.asarray(times, float)
    lt = strip.line_times
    if times.size < 3 or lt.n_lines is None:
        return [], []
    d = np.diff(times)
    limit = max(GAP_FACTOR * float(np.median(d)), GAP_MIN_S)
    lines = np.arange(lt.n_lines, dtype=float)
    tl = lt.time(lines)
    spans, out = [], []
    for k in np.flatnonzero(d > limit):
        a, b = times[k], times[k + 1]
        inside = np.flatnonzero((tl > a) & (tl < b))
        if inside.size:
            spans.append((float(a), float(b), int(inside[0]), int(inside[-1])))
    if spans:
        txt = ", ".join(f"lines {la}..{lb} ({b - a:.1f} s gap {a:.3f}..{b:.3f} s)" for a, b, la, lb in spans)
        out.append(Problem("warning", path, None, f"strip '{strip.name}': the {kind} has gaps inside the strip's "
                           f"lines: {txt}; these lines cannot be oriented by interpolation, their observations "
                           "are left out of the adjustment", "time"))
    return out, spans


def gap_spans(mission, strip):
    """Gap spans (:func:`record_gaps`) of the record that orients ``strip``: its stored
    trajectory, else its IMU record."""
    tr = mission.trajectory(strip.name) if strip.trajectory_path else None
    if tr is not None:
        return record_gaps(tr.time, strip, strip.trajectory_path, "trajectory")
    imu = mission.imu(strip.name) if strip.imu_path else None
    if imu is not None:
        return record_gaps(imu.time, strip, strip.imu_path, "IMU record")
    return [], []


def strip_cross_checks(strip, gps=None, traj=None, ground_h=None) -> list:
    """The checks above for one strip with the records already read (None: absent)."""
    out = []
    spans = {}
    if traj is not None:
        if gps is not None:
            out += gps_vs_trajectory(gps, traj, strip.name, strip.gps_path, strip.trajectory_path)
        if ground_h is not None:
            out += heights_vs_ground(traj.h, strip.trajectory_path, strip.name, ground_h, strip.camera)
        spans["trajectory"] = (strip.trajectory_path, float(traj.time[0]), float(traj.time[-1]))
        out += record_gaps(traj.time, strip, strip.trajectory_path, "trajectory")[0]
    elif gps is not None:
        if ground_h is not None and getattr(gps, "h", None) is not None:
            out += heights_vs_ground(gps.h, strip.gps_path, strip.name, ground_h, strip.camera)
        spans["GPS"] = (strip.gps_path, float(gps.time[0]), float(gps.time[-1]))
    out += line_time_problems(strip, spans)
    return out


def image_widths(strip) -> list:
    """Errors for rasters whose width is not the detector count of their channel."""
    from .image_io import image_size
    from .errors import MissionFileError
    out = []
    cam = strip.camera
    for ch, img in strip.images.items():
        if cam is None or ch not in cam.channels:
            continue
        try:
            width = image_size(img)[1]
        except MissionFileError:
            continue                          # validation reports unreadable rasters
        n = cam.channels[ch].detectors
        if width != n:
            out.append(Problem("error", img, None, f"strip '{strip.name}': image width {width} is not the "
                               f"{n} detectors of channel '{ch}' (camera field channels.detectors)"))
    return out


def ground_points_in_degrees(gp, srs) -> list:
    """Every ground point within 180 m x 90 m of a projected CRS's false origin: x, y
    that are longitude and latitude in degrees (an export in WGS84 for a mission in
    UTM); an error naming the first point. ``srs``: the mission CRS (osr)."""
    if gp is None or not len(gp) or srs is None or srs.IsGeographic():
        return []
    x, y = gp.xyz[:, 0], gp.xyz[:, 1]
    if not (np.all(np.abs(x) <= 180.0) and np.all(np.abs(y) <= 90.0)):
        return []
    return [Problem("error", gp.path, int(gp.lines[0]) if gp.lines is not None else None,
                    f"the ground points look like longitude/latitude in degrees (point '{gp.ids[0]}': x {x[0]:g}, "
                    f"y {y[0]:g}), but the mission CRS is projected (metres): give x, y in the mission CRS", "x")]


def mission_cross_checks(mission, names=None) -> list:
    """:func:`strip_cross_checks` and :func:`image_widths` for every strip of a loaded
    mission (``names``: only those) against its ground points, and
    :func:`ground_points_in_degrees`."""
    gp = mission.ground_points
    ground_h = gp.xyz[:, 2] if len(gp) else None
    out = ground_points_in_degrees(gp, mission.mission_crs().srs)
    for s in mission.strips:
        if names is not None and s.name not in names:
            continue
        out += image_widths(s)
        gps = mission.gps(s.name) if s.gps_path else None
        traj = mission.trajectory(s.name) if s.trajectory_path else None
        # records with errors of their own are left out (their units are named already)
        bad = {p.file for p in mission.problems if p.severity == "error"}
        out += strip_cross_checks(s, gps if s.gps_path not in bad else None,
                                  traj if s.trajectory_path not in bad else None, ground_h)
    return out
