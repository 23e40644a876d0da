"""The attitude correction an adjustment estimated for a strip, over time: the
corrected trajectory (``strips/<name>/trajectory.csv`` of the output folder) minus the
mission's stored one, in roll, pitch and heading (docs/formats.md, section 3, eq. 2: the
corrected angles are the estimate of the true ones), over the strip's scan lines."""
from __future__ import annotations

import os

import numpy as np


def attitude_correction_series(mission, folder, strip, max_points=400, corrected=None):
    """{"time" (K,) s, "correction_deg" (K,3) roll/pitch/heading deg, "xyz" (K,3)
    mission CRS} of ``strip``, or None when the folder or the mission has no
    trajectory of it (a raw-only strip). ``corrected``: the folder's corrected
    Trajectory of the strip when the caller holds it already (not read again)."""
    from ..io.trajectory_io import read_trajectory
    path = os.path.join(folder, "strips", strip, "trajectory.csv")
    stored = mission.trajectory(strip)
    if stored is None or (corrected is None and not os.path.isfile(path)):
        return None
    corr = corrected if corrected is not None else read_trajectory(path)
    lt = mission.strip(strip).line_times
    t0, t1 = lt.time(np.array([0.0, max((lt.n_lines or 1) - 1, 0)]))
    sel = np.flatnonzero((corr.time >= t0) & (corr.time <= t1))
    if sel.size < 2:
        return None
    sel = sel[np.unique(np.linspace(0, sel.size - 1, min(max_points, sel.size)).round().astype(int))]
    t = corr.time[sel]
    rph_s = np.column_stack([np.interp(t, stored.time, np.unwrap(stored.rph[:, k])) for k in range(3)])
    d = np.unwrap(corr.rph[sel], axis=0) - rph_s
    d = (d + np.pi) % (2 * np.pi) - np.pi
    x, y, h = mission.mission_crs().geodetic_to_crs(corr.lat[sel], corr.lon[sel], corr.h[sel])
    return {"time": t, "correction_deg": np.degrees(d), "xyz": np.column_stack([x, y, h])}
