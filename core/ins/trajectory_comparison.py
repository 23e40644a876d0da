"""Differences between two navigation solutions of the same IMU centre.

Used to grade a mechanization against a reference (the simulator's truth, or a
post-processed solution): the reference is interpolated (core/trajectory) at the
estimate's epochs; positions are compared in the m frame (metres, E/N/U), attitudes
as roll/pitch/heading differences (rad, heading wrapped to (-pi, pi]).
"""
from __future__ import annotations

import numpy as np

from ..geometry.rotations import matrix_to_rph, rph_to_matrix
from ..geometry.trajectory import Trajectory, TrajectoryInterpolator


def compare_trajectories(estimate: Trajectory, reference: Trajectory, frame, t_start=None, t_end=None):
    """RMS and max differences ``estimate - reference`` over [t_start, t_end].

    Returns a dict: ``n``, ``position_rms_m`` (3D), ``position_rms_enu_m`` (3,),
    ``position_max_m``, ``attitude_rms_rad`` (roll, pitch, heading), ``attitude_max_rad``,
    and the per-epoch arrays ``time``, ``dpos_m`` (N,3), ``datt_rad`` (N,3).
    Attitude differences are the small angles of R_ref^T R_est expressed as Euler
    angle differences, so they are exact for any size of heading.
    """
    t = estimate.time
    lo = max(reference.time[0], t[0] if t_start is None else t_start)
    hi = min(reference.time[-1], t[-1] if t_end is None else t_end)
    sel = (t >= lo) & (t <= hi)
    if not np.any(sel):
        raise ValueError("the two trajectories do not overlap in time")
    est = estimate.subset(sel)
    ref = TrajectoryInterpolator(reference, frame).at(est.time)
    p_est = frame.geodetic_to_m(est.lat, est.lon, est.h)
    dpos = p_est - ref.pos_m
    R_est = rph_to_matrix(est.rph[:, 0], est.rph[:, 1], est.rph[:, 2])
    r_e, p_e, h_e = matrix_to_rph(R_est)
    r_r, p_r, h_r = matrix_to_rph(ref.R_b_n)
    datt = np.column_stack([r_e - r_r, p_e - p_r, h_e - h_r])
    datt = (datt + np.pi) % (2 * np.pi) - np.pi
    return {
        "n": int(sel.sum()),
        "time": est.time,
        "dpos_m": dpos,
        "datt_rad": datt,
        "position_rms_m": float(np.sqrt(np.mean(np.sum(dpos ** 2, axis=1)))),
        "position_rms_enu_m": np.sqrt(np.mean(dpos ** 2, axis=0)),
        "position_max_m": float(np.max(np.linalg.norm(dpos, axis=1))),
        "attitude_rms_rad": np.sqrt(np.mean(datt ** 2, axis=0)),
        "attitude_max_rad": np.max(np.abs(datt), axis=0),
    }
