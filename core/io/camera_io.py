"""camera.json (docs/formats.md, section 5) <-> :class:`~threeline.core.geometry.camera.Camera`.

Focal-plane quantities in mm as in the file; the optional per-channel
``detector_table`` CSV (``detector,x_mm,y_mm``) is resolved relative to camera.json
and becomes ``Channel.table`` (detectors, 2).
"""
from __future__ import annotations

import os

import numpy as np

from ..geometry.camera import Camera, Channel, Distortion
from .csv_table import read_csv, write_csv
from .errors import MissionFileError
from .jsonfile import check_format, get, read_json, resolve, write_json

FORMAT = "threeline-camera/1"
DISTORTION_TERMS = ("k1", "k2", "k3", "p1", "p2")


MAX_DETECTORS = 1_000_000      # line sensors have up to some 10^4..10^5 detectors per channel


def read_detector_table(path, detectors) -> np.ndarray:
    """(detectors, 2) x_mm, y_mm from a ``detector,x_mm,y_mm`` CSV; every detector
    0..detectors-1 exactly once (any row order), y_mm monotonic."""
    t = read_csv(path, required=("detector", "x_mm", "y_mm"))
    det = t["detector"]
    out = np.full((detectors, 2), np.nan)
    seen = {}
    for i, d in enumerate(det):
        if not float(d).is_integer() or not 0 <= d < detectors:
            raise t.error(i, "detector", f"detector {d!r} is not an integer in 0..{detectors - 1}")
        d = int(d)
        if d in seen:
            raise t.error(i, "detector", f"detector {d} repeated (first on line {seen[d]})")
        seen[d] = int(t.lines[i])
        out[d] = t["x_mm"][i], t["y_mm"][i]
    if len(seen) != detectors:
        miss = [k for k in range(detectors) if k not in seen]
        raise MissionFileError(path, f"{detectors - len(seen)} detector(s) missing, e.g. "
                               + ", ".join(map(str, miss[:5])) + f" (channel has {detectors})")
    dy = np.diff(out[:, 1])
    if not (np.all(dy > 0) or np.all(dy < 0)):
        k = int(np.argmax(dy <= 0)) + 1 if np.any(dy > 0) else int(np.argmax(dy >= 0)) + 1
        raise MissionFileError(path, f"y_mm must be monotonic in the detector index (detector {k})",
                               column="y_mm")
    return out


def camera_from_doc(doc) -> Camera:
    """Camera from a parsed camera.json :class:`JsonDoc` (errors name key and line)."""
    check_format(doc, FORMAT)
    d = doc.data
    name = get(doc, d, "name", "str", default="camera")
    f = get(doc, d, "focal_length_mm", "posnumber")
    pp = get(doc, d, "principal_point_mm", "vec2", default=[0.0, 0.0])
    pix = get(doc, d, "pixel_size_mm", "posnumber", default=None)
    chans = get(doc, d, "channels", "list")
    if not chans:
        raise doc.error("the camera has no channels", "channels")
    channels = {}
    for i, c in enumerate(chans):
        p = ("channels", i)
        if not isinstance(c, dict):
            raise doc.error("a channel must be an object", *p)
        cname = get(doc, c, "name", "str", *p)
        if cname in channels:
            raise doc.error(f"duplicate channel name {cname!r}", *p, "name")
        n = get(doc, c, "detectors", "posint", *p)
        if n > MAX_DETECTORS:
            # checked before anything is allocated per detector (a MemoryError otherwise)
            raise doc.error(f"{n} detectors: more than the {MAX_DETECTORS} of any line sensor", *p, "detectors")
        x = get(doc, c, "x_mm", "number", *p)
        y0 = get(doc, c, "y_first_mm", "number", *p)
        dy = get(doc, c, "y_step_mm", "number", *p)
        if dy == 0:
            raise doc.error("y_step_mm must not be 0", *p, "y_step_mm")
        table = None
        if "detector_table" in c:
            rel = get(doc, c, "detector_table", "str", *p)
            table = read_detector_table(resolve(doc, rel), n)
        channels[cname] = Channel(cname, n, x, y0, dy, table)
    dist = Distortion()
    if "distortion" in d:
        dd = get(doc, d, "distortion", "dict")
        dist = Distortion(**{k: get(doc, dd, k, "number", "distortion", default=0.0)
                             for k in DISTORTION_TERMS})
    cam = Camera(name, f, tuple(pp), pix if pix is not None else abs(next(iter(channels.values())).y_step_mm),
                 channels, dist)
    return cam


def read_camera(path) -> Camera:
    """Read camera.json (format "threeline-camera/1"). Raises MissionFileError."""
    return camera_from_doc(read_json(path, "camera.json"))


def camera_to_dict(camera: Camera, table_files=None) -> dict:
    """camera.json content; ``table_files`` maps channel -> detector table file name
    (relative to camera.json) for channels with a table."""
    table_files = table_files or {}
    chans = []
    for ch in camera.channels.values():
        c = {"name": ch.name, "detectors": int(ch.detectors), "x_mm": float(ch.x_mm),
             "y_first_mm": float(ch.y_first_mm), "y_step_mm": float(ch.y_step_mm)}
        if ch.table is not None:
            c["detector_table"] = table_files[ch.name]
        chans.append(c)
    out = {"format": FORMAT, "name": camera.name, "focal_length_mm": float(camera.focal_length_mm),
           "principal_point_mm": [float(v) for v in camera.principal_point_mm],
           "pixel_size_mm": float(camera.pixel_size_mm), "channels": chans}
    dist = camera.distortion
    if dist is not None and not dist.is_zero:
        out["distortion"] = {k: float(getattr(dist, k)) for k in DISTORTION_TERMS}
    return out


def write_camera(path, camera: Camera) -> str:
    """Write camera.json atomically; channels with a detector table get a CSV
    ``<camera file stem>_<channel>_detectors.csv`` beside it. Returns the path."""
    path = os.path.abspath(os.fspath(path))
    stem = os.path.splitext(os.path.basename(path))[0]
    files = {}
    for ch in camera.channels.values():
        if ch.table is not None:
            fn = f"{stem}_{ch.name}_detectors.csv"
            files[ch.name] = fn
            t = np.asarray(ch.table, float)
            write_csv(os.path.join(os.path.dirname(path), fn), ["detector", "x_mm", "y_mm"],
                      [np.arange(ch.detectors), t[:, 0], t[:, 1]])
    write_json(path, camera_to_dict(camera, files))
    return path
