"""calibration.json (docs/formats.md, section 5, adjustment results) <-> :class:`Calibration`.

File: angles in degrees, drifts in deg/s, t_ref in s, lever arms in m (b frame), GPS
terms d0 (m) and d1 (m/s) in the m frame. Object: radians and rad/s. Keys this module
does not know (other strip models, extra result keys) are kept in ``extra`` (top level
and per strip) and written back unchanged.
"""
from __future__ import annotations

import os

import numpy as np

from ..geometry.calibration import INS_TERMS, Calibration, StripCorrection
from .jsonfile import check_format, get, read_json, write_json

FORMAT = "threeline-calibration/1"
_TOP = {"format", "boresight_deg", "boresight_sigma_deg", "lever_arm_camera_m", "lever_arm_gps_m",
        "camera", "strips", "parameters"}
_STRIP = {"t_ref", "ins", "ins_sigma", "gps"}


def calibration_path(path) -> str:
    """``path`` itself, or ``path/calibration.json`` when ``path`` is a folder."""
    path = os.fspath(path)
    return os.path.join(path, "calibration.json") if os.path.isdir(path) else path


def _ins(doc, d, *p):
    out = {}
    for k, v in get(doc, d, p[-1], "dict", *p[:-1]).items():
        val = get(doc, {k: v}, k, "number", *p)
        if k in INS_TERMS:
            out[k] = float(np.radians(val))
        else:
            raise doc.error(f"unknown INS term '{k}' (terms: {', '.join(INS_TERMS)})", *p, k)
    return out


def read_calibration(path) -> Calibration:
    """Read calibration.json (or the folder holding it). Raises MissionFileError."""
    doc = read_json(calibration_path(path), "calibration.json")
    check_format(doc, FORMAT)
    d = doc.data
    cal = Calibration(
        boresight=np.radians(get(doc, d, "boresight_deg", "vec3", default=[0.0, 0.0, 0.0])),
        lever_arm_camera=np.array(get(doc, d, "lever_arm_camera_m", "vec3", default=[0.0, 0.0, 0.0])),
        lever_arm_gps=np.array(get(doc, d, "lever_arm_gps_m", "vec3", default=[0.0, 0.0, 0.0])))
    if "boresight_sigma_deg" in d:
        cal.boresight_sigma = np.radians(get(doc, d, "boresight_sigma_deg", "vec3"))
    cam = get(doc, d, "camera", "dict", default={})
    if "focal_length_mm" in cam:
        get(doc, cam, "focal_length_mm", "posnumber", "camera")
    if "principal_point_mm" in cam:
        get(doc, cam, "principal_point_mm", "vec2", "camera")
    cal.camera = dict(cam)
    cal.parameters = dict(get(doc, d, "parameters", "dict", default={}))
    for name, s in get(doc, d, "strips", "dict", default={}).items():
        p = ("strips", name)
        get(doc, d["strips"], name, "dict", "strips")
        sc = StripCorrection(t_ref=get(doc, s, "t_ref", "number", *p, default=0.0))
        ins = {k: 0.0 for k in INS_TERMS}
        if "ins" in s:
            ins.update(_ins(doc, s, *p, "ins"))
        sc.ins = ins
        if "ins_sigma" in s:
            sc.ins_sigma = _ins(doc, s, *p, "ins_sigma")
        if "gps" in s:
            g = get(doc, s, "gps", "dict", *p)
            sc.gps_d0 = np.array(get(doc, g, "d0", "vec3", *p, "gps", default=[0.0, 0.0, 0.0]))
            sc.gps_d1 = np.array(get(doc, g, "d1", "vec3", *p, "gps", default=[0.0, 0.0, 0.0]))
            if set(g) - {"d0", "d1"}:
                sc.extra["gps"] = {k: v for k, v in g.items() if k not in ("d0", "d1")}
        sc.extra.update({k: v for k, v in s.items() if k not in _STRIP})
        cal.strips[name] = sc
    cal.extra = {k: v for k, v in d.items() if k not in _TOP}
    return cal


def _deg(ins):
    return {k: float(np.degrees(v)) for k, v in ins.items()}


def calibration_to_dict(cal: Calibration) -> dict:
    """calibration.json content (degrees, deg/s)."""
    out = {"format": FORMAT, "boresight_deg": [float(v) for v in np.degrees(cal.boresight)]}
    if cal.boresight_sigma is not None:
        out["boresight_sigma_deg"] = [float(v) for v in np.degrees(cal.boresight_sigma)]
    out["lever_arm_camera_m"] = [float(v) for v in cal.lever_arm_camera]
    out["lever_arm_gps_m"] = [float(v) for v in cal.lever_arm_gps]
    if cal.camera:
        out["camera"] = {k: (list(v) if isinstance(v, (tuple, np.ndarray)) else v)
                         for k, v in cal.camera.items()}
    strips = {}
    for name, sc in cal.strips.items():
        s = {"t_ref": float(sc.t_ref), "ins": _deg(sc.ins)}
        if sc.ins_sigma:
            s["ins_sigma"] = _deg(sc.ins_sigma)
        extra = dict(sc.extra)
        g = {"d0": [float(v) for v in sc.gps_d0], "d1": [float(v) for v in sc.gps_d1]}
        g.update(extra.pop("gps", {}) if isinstance(extra.get("gps"), dict) else {})
        s["gps"] = g
        s.update(extra)
        strips[name] = s
    out["strips"] = strips
    out["parameters"] = dict(cal.parameters)
    out.update(cal.extra)
    return out


def write_calibration(path, cal: Calibration) -> str:
    """Write calibration.json atomically (``path`` may be the output folder)."""
    path = os.fspath(path)
    if os.path.isdir(path) or not path.lower().endswith(".json"):
        path = os.path.join(path, "calibration.json")
    write_json(path, calibration_to_dict(cal))
    return path
