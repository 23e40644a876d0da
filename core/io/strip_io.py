"""strip.json (docs/formats.md, section 5) <-> :class:`StripDefinition`.

Paths are resolved relative to strip.json. Lever arms in b (m), boresight in the file
in degrees (bw, bp, bk of R_c^b, docs/formats.md, section 2), radians in the object.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..geometry.line_times import LineTimes
from .csv_table import read_csv, write_csv
from .jsonfile import check_format, get, read_json, resolve, write_json
from .names import file_name_problem

FORMAT = "threeline-strip/1"
SBET_EXTENSIONS = (".out", ".sbet")
_KNOWN = {"format", "name", "camera", "images", "line_times", "imu", "gps", "trajectory",
          "lever_arm_camera_m", "lever_arm_gps_m", "boresight_deg"}


@dataclass
class StripDefinition:
    """One strip as described by its strip.json.

    ``path``: absolute path of strip.json; ``images``: channel -> absolute raster path;
    ``line_times``: :class:`LineTimes` (``n_lines`` set by :func:`load_mission` from the
    rasters when they can be opened); ``line_times_path``: the ``line,time`` CSV or None;
    ``imu_path`` / ``gps_path`` / ``trajectory_path``: absolute or None;
    ``lever_arm_camera`` / ``lever_arm_gps``: (3,) m in b (IMU centre -> perspective
    centre / antenna); ``boresight``: (3,) rad (bw, bp, bk); ``camera_path``: the strip's
    camera.json or None; ``camera``: the Camera in force (set by load_mission);
    ``extra``: unknown keys, kept verbatim; ``lines``: key -> line in strip.json.
    """

    path: str
    name: str
    images: dict
    line_times: LineTimes
    camera_path: str | None = None
    line_times_path: str | None = None
    imu_path: str | None = None
    gps_path: str | None = None
    trajectory_path: str | None = None
    lever_arm_camera: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lever_arm_gps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boresight: np.ndarray = field(default_factory=lambda: np.zeros(3))
    camera: object = None
    extra: dict = field(default_factory=dict)
    lines: dict = field(default_factory=dict)

    @property
    def folder(self):
        return os.path.dirname(self.path)

    @property
    def channel_names(self):
        return list(self.images)

    @property
    def trajectory_is_sbet(self) -> bool:
        return bool(self.trajectory_path) and self.trajectory_path.lower().endswith(SBET_EXTENSIONS)

    def line(self, key):
        """Line of ``key`` in strip.json (1 when unknown)."""
        return self.lines.get(key, 1)


def read_line_time_table(path):
    """(lines, times) from a ``line,time`` CSV; both strictly increasing."""
    t = read_csv(path, required=("line", "time"), min_rows=2)
    ln, tm = t["line"], t["time"]
    for name, arr in (("line", ln), ("time", tm)):
        d = np.diff(arr)
        if np.any(d <= 0):
            i = int(np.argmax(d <= 0)) + 1
            what = "repeats" if d[i - 1] == 0 else "is smaller than"
            raise t.error(i, name, f"{name} {arr[i]!r} {what} the previous row's "
                          f"{arr[i - 1]!r} (line {t.lines[i - 1]}); {name}s must increase strictly")
    return ln, tm


def read_strip(path) -> StripDefinition:
    """Read strip.json (format "threeline-strip/1"); does not open rasters or data
    files except a ``line,time`` table. Raises MissionFileError."""
    doc = read_json(path, "strip.json")
    check_format(doc, FORMAT)
    d = doc.data
    name = get(doc, d, "name", "str")
    why = file_name_problem(name)
    if why:
        # the name becomes an output folder (OUTPUT_FOLDER/<strip>/, strips/<strip>/)
        raise doc.error(f"strip name: {why}; it must be a plain file name", "name")
    cam = get(doc, d, "camera", "str", default=None)
    imgs = get(doc, d, "images", "dict")
    if not imgs:
        raise doc.error("no images", "images")
    images = {ch: resolve(doc, get(doc, imgs, ch, "str", "images")) for ch in imgs}
    lt = get(doc, d, "line_times", "dict") if isinstance(d.get("line_times"), dict) else None
    lt_path = None
    if lt is not None:
        t0 = get(doc, lt, "t0", "number", "line_times")
        dt = get(doc, lt, "dt", "posnumber", "line_times")
        line_times = LineTimes(t0=t0, dt=dt)
    else:
        rel = get(doc, d, "line_times", "str")
        lt_path = resolve(doc, rel)
        lines, times = read_line_time_table(lt_path)
        line_times = LineTimes(table_lines=lines, table_times=times)
    paths = {k: (resolve(doc, get(doc, d, k, "str")) if d.get(k) is not None else None)
             for k in ("imu", "gps", "trajectory")}
    if paths["trajectory"] is None and (paths["imu"] is None or paths["gps"] is None):
        have = [k for k in ("imu", "gps") if paths[k]]
        raise doc.error("a strip needs 'imu' and 'gps', or a 'trajectory'"
                        + (f" (only '{have[0]}' given)" if have else ""))
    la_c = get(doc, d, "lever_arm_camera_m", "vec3", default=[0.0, 0.0, 0.0])
    la_g = get(doc, d, "lever_arm_gps_m", "vec3", default=[0.0, 0.0, 0.0])
    bs = get(doc, d, "boresight_deg", "vec3", default=[0.0, 0.0, 0.0])
    lines = {k: doc.line(k) for k in d}
    lines.update({f"images.{ch}": doc.line("images", ch) for ch in imgs})
    return StripDefinition(
        path=os.path.abspath(os.fspath(path)), name=name, images=images, line_times=line_times,
        camera_path=resolve(doc, cam) if cam else None, line_times_path=lt_path,
        imu_path=paths["imu"], gps_path=paths["gps"], trajectory_path=paths["trajectory"],
        lever_arm_camera=np.array(la_c), lever_arm_gps=np.array(la_g),
        boresight=np.radians(bs), extra={k: v for k, v in d.items() if k not in _KNOWN},
        lines=lines)


def _rel(path, folder):
    return os.path.relpath(os.path.join(folder, path), folder).replace(os.sep, "/")


def strip_to_dict(strip: StripDefinition, folder) -> dict:
    """strip.json content with paths relative to ``folder`` (strip.json's folder)."""
    out = {"format": FORMAT, "name": strip.name}
    if strip.camera_path:
        out["camera"] = _rel(strip.camera_path, folder)
    out["images"] = {ch: _rel(p, folder) for ch, p in strip.images.items()}
    lt = strip.line_times
    if lt.is_regular:
        out["line_times"] = {"t0": lt.t0, "dt": lt.dt}
    else:
        out["line_times"] = _rel(strip.line_times_path, folder)
    for k, p in (("imu", strip.imu_path), ("gps", strip.gps_path), ("trajectory", strip.trajectory_path)):
        if p:
            out[k] = _rel(p, folder)
    out["lever_arm_camera_m"] = [float(v) for v in strip.lever_arm_camera]
    out["lever_arm_gps_m"] = [float(v) for v in strip.lever_arm_gps]
    out["boresight_deg"] = [float(v) for v in np.degrees(strip.boresight)]
    out.update(strip.extra)
    return out


def write_strip(path, strip: StripDefinition) -> str:
    """Write strip.json atomically (paths of ``strip`` are absolute or relative to the
    new file's folder); an irregular LineTimes is written to ``strip.line_times_path``
    (default ``line_times.csv`` beside it). Returns the path."""
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    lt = strip.line_times
    if not lt.is_regular:
        if not strip.line_times_path:
            strip.line_times_path = os.path.join(folder, "line_times.csv")
        strip.line_times_path = os.path.join(folder, strip.line_times_path)
        write_csv(strip.line_times_path, ["line", "time"], [lt.table_lines, lt.table_times])
    write_json(path, strip_to_dict(strip, folder))
    return path
