"""Mission checks behind ``threeline:validatemission`` (docs/formats.md, section 6).

``validate_mission(path)`` reads every file of a mission strictly and cross-checks
them, collecting *all* problems instead of stopping at the first:

* mission.json, camera.json(s), strip.json(s), every CSV and SBET file readable and
  valid (the readers of :mod:`core.io`; errors carry file, line and column);
* the mission CRS is understood by OSR, ground points transform with it;
* rasters exist and open with GDAL, width = detectors of the channel, every strip has
  exactly the camera's channels, all channels the same number of lines; a line-time
  table covers the raster's lines;
* the strip's line times are covered by its IMU and GPS (or trajectory) records,
  with a margin of :data:`TIME_MARGIN_S` (warning when the margin is short, error when
  lines fall outside a record);
* measurements name existing strips, channels and ground points (points without ground
  coordinates are fine for ``source=tie``), lie inside the raster
  (-0.5 <= line <= lines - 0.5, same for samples), and a (strip, id, channel) appears
  once across all measurement files;
* ground points lie in at least one strip's imaged area (approximation: the antenna /
  IMU track during the strip's lines, each channel looking ahead by
  ``x_mm / f * height above the point`` and covering ``|y| <= max |y_mm| / f * height``
  across, with tolerances for crab and attitude; warning otherwise);
* the mission origin is plausible (not radians, near the flown area).

* the cross-checks of :mod:`.cross_checks` (GPS against the trajectory: heights in
  feet, time offsets; flying height against the ground points;
  line times against the records; gaps of the orienting record inside the lines);
  skipped for a strip whose own files already have errors.

Result: ``{"ok": bool, "problems": [{"severity", "file", "line", "message"}],
"counts": {"error": n, "warning": n}}`` with ``ok`` = no problem of severity "error".
Problems of one kind in one file are reported once, the first, with the number of
the others in its message and in ``more`` (a bad file no longer cascades into
hundreds of entries); ``counts`` counts them all. ``file`` is relative to the mission folder
when the file lies inside it.
"""
from __future__ import annotations

import os
import re

import numpy as np

from ..geodesy.ellipsoid import geodetic_to_ecef, ned_to_ecef_matrix
from .camera_io import camera_from_doc
from .cross_checks import ground_points_in_degrees, strip_cross_checks
from .errors import MissionFileError, Problem
from .gps_io import looks_like_radians, read_gps
from .ground_points_io import read_ground_points
from .image_io import open_image
from .imu_io import read_imu
from .jsonfile import check_format, get, read_json, resolve
from .measurements_io import Measurements, read_measurements
from .mission_io import FORMAT as MISSION_FORMAT, find_mission_json
from .strip_io import read_strip
from .trajectory_io import read_trajectory

TIME_MARGIN_S = 1.0          # records should extend this far beyond the strip's lines
ORIGIN_MAX_DISTANCE_M = 200e3


class _Collector:
    def __init__(self):
        self.problems: list[Problem] = []

    def add(self, severity, file, message, line=None, column=None):
        self.problems.append(Problem(severity, None if file is None else str(file), line, message, column))

    def error(self, file, message, line=None, column=None):
        self.add("error", file, message, line, column)

    def warning(self, file, message, line=None, column=None):
        self.add("warning", file, message, line, column)

    def exc(self, e: MissionFileError):
        self.problems.append(e.to_problem())

    def attempt(self, fn, *args, **kw):
        """fn(*args) or None after recording its MissionFileError."""
        try:
            return fn(*args, **kw)
        except MissionFileError as e:
            self.exc(e)
        except (ValueError, RuntimeError, OSError) as e:      # defensive: never a traceback
            self.error(args[0] if args else None, f"{type(e).__name__}: {e}")
        return None


def validate_mission(path) -> dict:
    """Check a mission (mission.json or its folder); see the module docstring."""
    col = _Collector()
    try:
        mpath = find_mission_json(path)
    except MissionFileError as e:
        col.exc(e)
        return _result(col, None)
    try:
        _validate(mpath, col)
    except Exception as e:                     # never a traceback from validatemission
        col.error(mpath, f"validation stopped by an internal error: {type(e).__name__}: {e}")
    return _result(col, os.path.dirname(mpath))


def _kind(message):
    """A problem's message with its names and numbers blanked: problems of one kind."""
    return re.sub(r"'[^']*'|\"[^\"]*\"|[-+]?\d[\d.eE+-]*", "#", message)


def collapse(problems):
    """The first problem per (severity, file, kind) with the number of the others of
    that kind in that file (``more``): one bad file no longer cascades into hundreds
    of follow-on entries."""
    first, order = {}, []
    for p in problems:
        key = (p.severity, p.file, _kind(p.message))
        if key in first:
            first[key][1] += 1
        else:
            first[key] = [p, 0]
            order.append(key)
    return [tuple(first[k]) for k in order]


def _result(col, folder):
    out = []
    for p, more in collapse(col.problems):
        d = p.to_dict()
        if more:
            d["message"] += f" (and {more} more like it in this file)"
            d["more"] = more
        if d["file"] and folder:
            ap = os.path.abspath(d["file"])
            if ap.startswith(folder + os.sep):
                d["file"] = os.path.relpath(ap, folder).replace(os.sep, "/")
        out.append(d)
    return {"ok": not any(p.severity == "error" for p in col.problems), "problems": out,
            "counts": {sev: sum(p.severity == sev for p in col.problems) for sev in ("error", "warning")}}


def format_report(report) -> str:
    """Human-readable text of a :func:`validate_mission` result."""
    lines = ["mission OK" if report["ok"] else "mission has errors"]
    for p in report["problems"]:
        where = p["file"] or ""
        if p.get("line") is not None:
            where += f", line {p['line']}"
        lines.append(f"{p['severity']}: {where}: {p['message']}")
    return "\n".join(lines)


def _validate(mpath, col):
    doc = col.attempt(read_json, mpath, "mission.json")
    if doc is None:
        return
    try:
        check_format(doc, MISSION_FORMAT)
    except MissionFileError as e:
        col.exc(e)
        return
    d = doc.data

    def field(key, kind, default=None):
        if key not in d:
            if default == "required":
                col.error(mpath, f"missing key '{key}'", line=1, column=key)
            return None
        try:
            return get(doc, d, key, kind)
        except MissionFileError as e:
            col.exc(e)
            return None

    crs = field("crs", "str", "required")
    srs = _check_crs(doc, crs, col) if crs else None
    origin = None
    o = field("origin", "vec3")
    if o is not None:
        if abs(o[0]) > 90 or abs(o[1]) > 360:
            col.error(mpath, f"origin {o} is not (latitude deg, longitude deg, height m)",
                      doc.line("origin"), "origin")
        else:
            origin = (np.radians(o[0]), np.radians(o[1]), o[2])
            if not -1000 < o[2] < 20000:
                col.warning(mpath, f"origin height {o[2]} m is implausible", doc.line("origin"), "origin")

    cameras = {}

    def camera_at(p, named_in, line):
        if p not in cameras:
            cdoc = col.attempt(read_json, p, "camera.json")
            cameras[p] = col.attempt(camera_from_doc, cdoc) if cdoc is not None else None
        return cameras[p]

    mcam_path = resolve(doc, d["camera"]) if isinstance(d.get("camera"), str) else None
    if "camera" in d and mcam_path is None:
        col.error(mpath, "camera must be a path", doc.line("camera"), "camera")
    mcam = camera_at(mcam_path, mpath, doc.line("camera")) if mcam_path else None

    strips = []
    rels = field("strips", "list", "required") or []
    if "strips" in d and not rels:
        col.error(mpath, "the mission has no strips", doc.line("strips"), "strips")
    names = {}
    for i, rel in enumerate(rels):
        if not isinstance(rel, str):
            col.error(mpath, f"strip entry {rel!r} is not a path", doc.line("strips", i), "strips")
            continue
        sp = resolve(doc, rel)
        s = col.attempt(read_strip, sp)
        if s is None:
            continue
        if s.name in names:
            col.error(sp, f"strip name '{s.name}' already used by {names[s.name]}", s.line("name"), "name")
            continue
        names[s.name] = sp
        if s.camera_path:
            s.camera = camera_at(s.camera_path, sp, s.line("camera"))
        elif mcam_path:
            s.camera = mcam
        else:
            col.error(sp, "no camera: neither strip.json nor mission.json names one", 1)
        strips.append(s)

    # ground points and measurements
    gp = None
    if d.get("ground_points"):
        if isinstance(d["ground_points"], str):
            gp = col.attempt(read_ground_points, resolve(doc, d["ground_points"]))
        else:
            col.error(mpath, "ground_points must be a path", doc.line("ground_points"), "ground_points")
    mrel = d.get("measurements", [])
    mrel = [mrel] if isinstance(mrel, str) else mrel
    meas = []
    if not isinstance(mrel, list):
        col.error(mpath, "measurements must be a list of paths", doc.line("measurements"), "measurements")
        mrel = []
    for i, r in enumerate(mrel):
        if not isinstance(r, str):
            col.error(mpath, f"measurements entry {r!r} is not a path", doc.line("measurements", i),
                      "measurements")
            continue
        m = col.attempt(read_measurements, resolve(doc, r), allow_duplicates=True)
        if m is not None:
            meas.append(m)
    meas = Measurements.concatenate(meas)

    tracks = {}
    sizes = {}
    ground_h = gp.xyz[:, 2] if gp is not None and len(gp) else None
    for s in strips:
        sizes[s.name], tracks[s.name] = _check_strip(s, col, origin, ground_h)

    _check_origin(mpath, doc, origin, tracks, col)
    gp_geo = _check_ground_points(gp, srs, col) if gp is not None and srs is not None else None
    gp_unreadable = bool(d.get("ground_points")) and gp is None
    _check_measurements(meas, strips, sizes, gp, col, check_ids=not gp_unreadable)
    if gp_geo is not None:
        _check_footprints(gp, gp_geo, strips, sizes, tracks, col)


def _check_crs(doc, crs, col):
    from osgeo import osr
    srs = osr.SpatialReference()
    try:
        if srs.SetFromUserInput(crs) != 0:
            raise RuntimeError("not a CRS OSR understands")
    except RuntimeError as e:
        col.error(doc.path, f"CRS {crs!r} is not valid for OSR: {str(e).strip()}", doc.line("crs"), "crs")
        return None
    srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    if srs.IsGeocentric():
        col.error(doc.path, f"CRS {crs!r} is geocentric; the mission CRS needs x, y and a height",
                  doc.line("crs"), "crs")
        return None
    if srs.IsLocal():
        col.error(doc.path, f"CRS {crs!r} is a local CRS without a datum", doc.line("crs"), "crs")
        return None
    return srs


def _check_strip(s, col, origin, ground_h=None):
    """Images, channels, time coverage, the cross-checks of :mod:`.cross_checks`
    (``ground_h``: heights of the ground points). Returns ((n_lines, {channel: width}),
    track)."""
    cam = s.camera
    widths, heights = {}, {}
    if cam is not None:
        for ch in cam.channels:
            if ch not in s.images:
                col.error(s.path, f"strip '{s.name}' has no image for camera channel '{ch}'",
                          s.line("images"), "images")
        for ch in s.images:
            if ch not in cam.channels:
                col.error(s.path, f"image channel '{ch}' is not a channel of camera '{cam.name}' "
                          f"(channels: {', '.join(cam.channels)})", s.line(f"images.{ch}"), "images")
    for ch, img in s.images.items():
        ds = col.attempt(open_image, img)
        if ds is None:
            continue
        w, h = ds.RasterXSize, ds.RasterYSize
        widths[ch], heights[ch] = w, h
        if cam is not None and ch in cam.channels and w != cam.channels[ch].detectors:
            col.error(img, f"image width {w} != {cam.channels[ch].detectors} detectors of channel "
                      f"'{ch}' (rows are scan lines, columns detectors)")
    if len(set(heights.values())) > 1:
        col.error(s.path, f"strip '{s.name}': channels have different numbers of lines: "
                  + ", ".join(f"{c} {n}" for c, n in heights.items()), s.line("images"), "images")
    n_lines = max(heights.values()) if heights else None
    lt = s.line_times
    if n_lines is not None:
        lt.n_lines = n_lines
        if not lt.is_regular and lt.table_lines[-1] < n_lines - 1 or \
                not lt.is_regular and lt.table_lines[0] > 0:
            one_based = lt.table_lines[0] == 1 and lt.table_lines[-1] == n_lines
            col.warning(s.line_times_path, f"line,time table covers lines {lt.table_lines[0]:g}.."
                        f"{lt.table_lines[-1]:g}, the images have lines 0..{n_lines - 1}: extrapolated"
                        + ("; it looks numbered from 1, and lines are numbered from 0 (the first image row is "
                           "line 0): every line would take its successor's time" if one_based else ""))
    gaps = lt.gaps()
    if gaps.size:
        step = lt.median_step
        shown = "; ".join(f"between lines {a:g} and {b:g}: {t:.3f} s, about {t / step - (b - a):.0f} "
                          "line(s)" for a, b, t in gaps[:5])
        more = f" and {len(gaps) - 5} more" if len(gaps) > 5 else ""
        col.warning(s.line_times_path, f"strip '{s.name}': {len(gaps)} gap(s) in the line times (lines lost "
                    f"by the recorder?) {shown}{more}; the products leave them empty (nodata), "
                    "measurements there are left out")
    t_first = t_last = None
    if n_lines is not None:
        t_first, t_last = lt.time(0.0), lt.time(n_lines - 1.0)
    elif lt.is_regular:
        t_first = t_last = lt.t0
    track = None
    recs = {}
    if s.imu_path:
        recs["imu"] = col.attempt(read_imu, s.imu_path, col.problems)
    if s.gps_path:
        recs["gps"] = col.attempt(read_gps, s.gps_path, col.problems, origin)
    if s.trajectory_path:
        recs["trajectory"] = col.attempt(read_trajectory, s.trajectory_path, col.problems)
    bad = {p.file for p in col.problems if p.severity == "error"}     # the readers' findings
    for kind, rec in recs.items():
        if rec is None or t_first is None:
            continue
        path = getattr(s, f"{kind}_path")
        a, b = float(rec.time[0]), float(rec.time[-1])
        if t_last < a or t_first > b:
            col.error(path, f"{kind} records ({a:.3f}..{b:.3f} s) do not overlap the lines of strip "
                      f"'{s.name}' ({t_first:.3f}..{t_last:.3f} s): different time scales?")
        elif t_first < a or t_last > b:
            col.error(path, f"{kind} records ({a:.3f}..{b:.3f} s) do not cover the lines of strip "
                      f"'{s.name}' ({t_first:.3f}..{t_last:.3f} s)")
        elif t_first - a < TIME_MARGIN_S or b - t_last < TIME_MARGIN_S:
            col.warning(path, f"{kind} records ({a:.3f}..{b:.3f} s) end less than {TIME_MARGIN_S:g} s "
                        f"from the lines of strip '{s.name}' ({t_first:.3f}..{t_last:.3f} s)")
    src = recs.get("gps") or recs.get("trajectory")
    if src is not None:
        track = (src.time, src.lat, src.lon, src.h, t_first, t_last)
    if n_lines is not None and s.path not in bad and s.line_times_path not in bad:
        # records with errors of their own are left out (their units are already named)
        gps = recs.get("gps") if s.gps_path not in bad else None
        traj = recs.get("trajectory") if s.trajectory_path not in bad else None
        col.problems += strip_cross_checks(s, gps, traj, ground_h)
    return (n_lines, widths), track


def _check_origin(mpath, doc, origin, tracks, col):
    tr = [t for t in tracks.values() if t is not None]
    if origin is None or not tr:
        return
    lat = np.concatenate([t[1] for t in tr])
    lon = np.concatenate([t[2] for t in tr])
    h = np.concatenate([t[3] for t in tr])
    o_deg = (np.degrees(origin[0]), np.degrees(origin[1]))
    # the origin was given in radians? compare it read as radians with the tracks
    why = looks_like_radians([o_deg[0]], [o_deg[1]], origin=(float(np.mean(lat)), float(np.mean(lon))))
    if why:
        col.error(mpath, "origin looks like radians, mission.json needs degrees", doc.line("origin"), "origin")
        return
    xo = geodetic_to_ecef(origin[0], origin[1], origin[2])
    xt = geodetic_to_ecef(float(np.mean(lat)), float(np.angle(np.mean(np.exp(1j * lon)))), float(np.mean(h)))
    dist = float(np.linalg.norm(xo - xt))
    if dist > ORIGIN_MAX_DISTANCE_M:
        col.warning(mpath, f"origin is {dist / 1000:.0f} km from the flown area; the m frame should "
                    "be near the mission", doc.line("origin"), "origin")


def _check_ground_points(gp, srs, col):
    """Geodetic (lat, lon, h) of the points, or None when the CRS transform fails."""
    from osgeo import osr
    if len(gp) == 0:
        return None
    degrees = ground_points_in_degrees(gp, srs)
    if degrees:
        col.problems += degrees
        return None
    geog = srs.CloneGeogCS()
    geog.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    try:
        if srs.IsGeographic():
            lon, lat = gp.xyz[:, 0], gp.xyz[:, 1]
        else:
            ct = osr.CoordinateTransformation(srs, geog)
            pts = np.asarray(ct.TransformPoints(gp.xyz[:, :2].tolist()), float)
            lon, lat = pts[:, 0], pts[:, 1]
    except RuntimeError as e:
        col.error(gp.path, f"ground points cannot be transformed from the mission CRS: {str(e).strip()}")
        return None
    bad = ~(np.isfinite(lat) & np.isfinite(lon)) | (np.abs(lat) > 90)
    if bad.any():
        i = int(np.argmax(bad))
        col.error(gp.path, f"point '{gp.ids[i]}' ({gp.xyz[i, 0]}, {gp.xyz[i, 1]}) is outside the "
                  "mission CRS's area", int(gp.lines[i]), "x")
        return None
    return np.radians(lat), np.radians(lon), gp.xyz[:, 2]


def _check_measurements(meas, strips, sizes, gp, col, check_ids=True):
    by_name = {s.name: s for s in strips}
    gp_ids = set(gp.ids) if gp is not None else set()
    seen = {}
    counts = {}
    for i in range(len(meas)):
        f, ln = meas.files[i], int(meas.lines[i])
        sid, pid, ch, src = meas.strip[i], meas.ids[i], meas.channel[i], meas.source[i]
        key = (sid, pid, ch)
        if key in seen:
            col.error(f, f"point '{pid}' measured again in strip '{sid}' channel '{ch}' "
                      f"(also {os.path.basename(seen[key][0])} line {seen[key][1]})", ln, "id")
        seen[key] = (f, ln)
        counts[pid] = counts.get(pid, 0) + 1
        s = by_name.get(sid)
        if s is None:
            col.error(f, f"unknown strip '{sid}' (strips: {', '.join(by_name) or 'none'})", ln, "strip")
            continue
        if ch not in s.images and (s.camera is None or ch not in s.camera.channels):
            col.error(f, f"strip '{sid}' has no channel '{ch}'", ln, "channel")
            continue
        if check_ids and src != "tie" and pid not in gp_ids:
            col.error(f, f"point '{pid}' is not in the ground points (only source=tie "
                      "measurements may lack ground coordinates)", ln, "id")
        n_lines, widths = sizes.get(sid, (None, {}))
        if n_lines is not None and not -0.5 <= meas.line[i] <= n_lines - 0.5:
            col.error(f, f"line {meas.line[i]:g} is outside the image (0..{n_lines - 1})", ln, "line")
        w = widths.get(ch)
        if w is not None and not -0.5 <= meas.sample[i] <= w - 0.5:
            col.error(f, f"sample {meas.sample[i]:g} is outside the image (0..{w - 1})", ln, "sample")
    for i in range(len(meas)):
        if meas.source[i] == "tie" and counts.get(meas.ids[i], 0) == 1:
            col.warning(meas.files[i], f"tie point '{meas.ids[i]}' has a single measurement",
                        int(meas.lines[i]), "id")


def _check_footprints(gp, geo, strips, sizes, tracks, col):
    """Warn about ground points outside every strip's approximate imaged area."""
    P = geodetic_to_ecef(*geo)
    inside = np.zeros(len(gp), bool)
    usable = False
    for s in strips:
        tr = tracks.get(s.name)
        cam = s.camera
        if tr is None or cam is None or tr[4] is None:
            continue
        t, lat, lon, h, t0, t1 = tr
        m = (t >= t0) & (t <= t1)
        if np.count_nonzero(m) < 2:
            k = np.searchsorted(t, [t0, t1])
            m = np.zeros_like(t, bool)
            m[max(k[0] - 1, 0):min(k[1] + 1, t.size)] = True
        if np.count_nonzero(m) < 2:
            continue
        usable = True
        idx = np.nonzero(m)[0]
        idx = idx[np.linspace(0, idx.size - 1, min(idx.size, 1500)).astype(int)]
        C = geodetic_to_ecef(lat[idx], lon[idx], h[idx])
        R = ned_to_ecef_matrix(lat[idx], lon[idx])                 # (T,3,3) columns N,E,D
        vel = np.gradient(C, axis=0)
        v_n = np.einsum("tij,ti->tj", R, vel)                      # NED
        hd = np.arctan2(v_n[:, 1], v_n[:, 0])
        d = P[:, None, :] - C[None, :, :]                          # (P,T,3)
        dn = np.einsum("ptj,tj->pt", d, R[:, :, 0])
        de = np.einsum("ptj,tj->pt", d, R[:, :, 1])
        dd = np.einsum("ptj,tj->pt", d, R[:, :, 2])                 # height below the track
        along = dn * np.cos(hd) + de * np.sin(hd)
        across = -dn * np.sin(hd) + de * np.cos(hd)
        f = cam.focal_length_mm
        step = np.max(np.abs(np.diff(along, axis=1)), axis=1, initial=0.0)[:, None] + 1.0
        for ch in cam.channels.values():
            x, y = ch.detector_xy(np.array([0.0, ch.detectors - 1.0]))
            half = np.max(np.abs(y)) / f * dd
            look = float(np.mean(x)) / f * dd
            tol = 0.1 * np.abs(look) + 0.05 * dd + 10.0
            hit = (np.abs(along - look) <= step + tol) & (np.abs(across) <= half * 1.1 + tol) & (dd > 0)
            inside |= hit.any(axis=1)
    if not usable:
        return
    for i in np.nonzero(~inside)[0]:
        col.warning(gp.path, f"{gp.role[i]} point '{gp.ids[i]}' lies outside the imaged area of every "
                    "strip (approximate footprint from the track, camera field of view and height)",
                    int(gp.lines[i]) if gp.lines is not None else None, "id")
