"""The likely cause of an adjustment that cannot fit its data (issue 15: trajectory
heights in feet or angles in radians gave "datum defect ... add control points", or
data snooping rejecting every control point).

:func:`likely_causes` projects the mission's ground points into the strips by direct
georeferencing (the a priori orientation, :func:`..ins.orientation.strip_models`, and
:func:`..geometry.projection.ground_to_image`) and compares them with their
measurements. When they are far off (:data:`FAR_PX`), it repeats the projection with
the stored trajectory read in other units (heights in feet, angles in radians) and
names the reading that brings the points onto their measurements. Only strips with a
stored trajectory are examined (nothing is mechanized here).
"""
from __future__ import annotations

import numpy as np

from ..geometry.projection import OK, ground_to_image
from ..geometry.trajectory import Trajectory

FAR_PX = 20.0             # median distance of the direct georeferencing beyond which a cause is sought
FEET = 0.3048

READINGS = {
    "the trajectory heights in feet": lambda tr: Trajectory(tr.time, tr.lat, tr.lon, tr.h * FEET, tr.v_ned,
                                                             tr.rph, tr.sigmas),
    "the trajectory angles (roll, pitch, heading) in radians":
        lambda tr: Trajectory(tr.time, tr.lat, tr.lon, tr.h, tr.v_ned, np.degrees(tr.rph), tr.sigmas),
}


def projection_misfit(mission, trajectories=None) -> dict:
    """{strip: median image distance (px) of the measured ground points from their
    direct-georeferencing projection} for the strips with a stored trajectory
    (``trajectories``: replacements {strip: Trajectory})."""
    from ..ins.orientation import strip_models
    gp = mission.ground_points
    m = mission.measurements
    if not len(gp) or not len(m):
        return {}
    names = [s.name for s in mission.strips if s.trajectory_path]
    trajs = {n: (trajectories or {}).get(n) or mission.trajectory(n) for n in names}
    models = strip_models(mission, trajectories=trajs, names=names)
    X = mission.mission_crs().crs_to_m(gp.xyz)
    index = {str(i): k for k, i in enumerate(gp.ids)}
    out = {}
    for name, model in models.items():
        dist = []
        for ch in model.camera.channels:
            sel = np.flatnonzero((m.strip == name) & (m.channel == ch)
                                 & np.isin(m.ids.astype(str), list(index)))
            if not sel.size:
                continue
            P = X[[index[str(i)] for i in m.ids[sel]]]
            ln, sm, flags = ground_to_image(model, ch, P)
            d = np.hypot(ln - m.line[sel], sm - m.sample[sel])
            dist.append(np.where((flags == OK) & np.isfinite(d), d, np.inf))
        if dist:
            out[name] = float(np.median(np.concatenate(dist)))
    return out


def misfit_problems(mission) -> list:
    """:class:`~..io.errors.Problem` per strip whose ground points direct georeferencing
    puts far from their measurements: an error on the trajectory file when another
    reading of its units fits (named), else a warning (boresight, lever arms, wrong
    files...). Empty when it fits or nothing can be tested."""
    from ..io.errors import Problem
    try:
        base = projection_misfit(mission)
    except (ValueError, ArithmeticError):
        return []
    far = {k: v for k, v in base.items() if v > FAR_PX}
    out = {}
    for what, fix in READINGS.items():
        pending = [n for n in far if n not in out]
        if not pending:
            break
        try:
            fixed = projection_misfit(mission, {n: fix(mission.trajectory(n)) for n in pending})
        except (ValueError, ArithmeticError):
            continue
        for n in pending:
            v = far[n]
            if fixed.get(n, np.inf) < min(FAR_PX, 0.2 * v):
                unit, reading = what.replace("the trajectory ", "").split(" in ")
                out[n] = Problem("error", mission.strip(n).trajectory_path, None,
                                 f"strip {n}: direct georeferencing puts the ground points {_px(v)} (median) from "
                                 f"their measurements, {fixed[n]:.1f} px when reading {what}: the file likely "
                                 f"gives {unit} in {reading} (it must give metres and degrees)", None)
    for n, v in far.items():
        if n not in out:
            out[n] = Problem("warning", mission.strip(n).trajectory_path, None,
                             f"strip {n}: direct georeferencing puts the ground points {_px(v)} (median) from "
                             "their measurements (boresight, lever arms, time offset or files of another "
                             "mission?)", None)
    return list(out.values())


def _px(v):
    return f"{v:.0f} px" if np.isfinite(v) else "outside the images"


def likely_causes(mission) -> list:
    """Sentences (with the file) naming the likely cause of a misfit."""
    return [f"{p.file}: {p.message}" for p in misfit_problems(mission)]
