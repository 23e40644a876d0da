"""The paper's decentralized GPS/INS scheme (section 3.1): "Using the estimated initial
alignment and sensor offsets the mechanization is done, whereas the INS derived positions
are updated via GPS at every GPS measurement epoch."

The mechanization (:mod:`.mechanization`, e frame) runs from GPS epoch to GPS epoch; at
the IMU epoch nearest each GPS epoch the INS position is replaced by the GPS antenna
position reduced by the lever arm with the INS attitude,
``r = r_gps + v (t_imu - t_gps) - C_b^e a_gps``. With ``reset_velocity`` (default) the
velocity is reset too, to the GPS-derived antenna velocity (local quadratic fit of the
positions): the paper names only positions, but a decentralized scheme passes the GPS
filter's position and velocity; with positions alone the velocity error of the unaided
attitude errors grows to m/s and the position saw-tooth between epochs to metres.
Attitude is never updated: it carries the offsets and drifts of
paper eq. 2 that the aerotriangulation estimates.
"""
from __future__ import annotations

import numpy as np

from ..geometry.rotations import quaternion_to_matrix
from ..progress import Progress
from .alignment import gps_kinematics
from .ekf import _gps_covariances, _node_indices
from .mechanization import NavSolution, NavState, coning_sculling, compensate, propagate


def run_reset(time, dtheta, dv, gps, lever_arm_gps, state0: NavState, gyro_bias=None,
              accel_bias=None, reset_velocity=True, default_sigma=(0.02, 0.02, 0.04),
              progress=None) -> NavSolution:
    """Mechanize with GPS position resets (module docstring). Returns a NavSolution at
    the IMU epochs; its sigmas are those of the GPS positions (sigma_n, sigma_e,
    sigma_u, interpolated), the only accuracy this scheme knows. ``progress``: a
    :class:`..progress.Progress` or feedback (raises :class:`..errors.Canceled`)."""
    progress = Progress.wrap(progress)
    time = np.asarray(time, float)
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    phi_all, dvc_all = coning_sculling(dtheta, dv)
    phi_all, dvc_all = compensate(time, phi_all, dvc_all, gyro_bias, accel_bias)
    gt = np.asarray(gps.time, float)
    nodes, gps_node = _node_indices(time, gt, 1e9)
    at = {int(k): j for j, k in enumerate(gps_node) if k >= 0}
    vel = gps_kinematics(gt, gps.ecef, gt)[0] if reset_velocity else None
    n = time.size
    r_out, v_out, q_out = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 4))
    nav = state0

    def reset(k, nav):
        j = at.get(int(k))
        if j is None:
            return nav
        C = quaternion_to_matrix(nav.q)
        r = gps.ecef[j] + nav.v * (time[k] - gt[j]) - C @ lever
        v = nav.v if vel is None else vel[j]
        return NavState(nav.time, r, v, nav.q)

    nav = reset(0, nav)
    r_out[0], v_out[0], q_out[0] = nav.r, nav.v, nav.q
    for kk in range(1, nodes.size):
        a, b = nodes[kk - 1], nodes[kk]
        if kk % 100 == 0:
            progress.check()
        q, v, r, _, _ = propagate(nav, time[a:b + 1], phi_all[a + 1:b + 1], dvc_all[a + 1:b + 1],
                                  iterations=1, gravity_stride=16)
        nav = reset(b, NavState(time[b], r[-1], v[-1], q[-1]))
        r_out[a + 1:b + 1], v_out[a + 1:b + 1], q_out[a + 1:b + 1] = r[1:], v[1:], q[1:]
        r_out[b], v_out[b] = nav.r, nav.v
        if kk % 100 == 0:
            progress.set(kk / nodes.size)
    cov = _gps_covariances(gps, default_sigma)
    from ..geodesy.ellipsoid import ned_to_ecef_matrix
    R = ned_to_ecef_matrix(gps.lat, gps.lon)
    cn = np.swapaxes(R, -1, -2) @ cov @ R
    sig = np.sqrt(np.einsum("nii->ni", cn))
    sigmas = {name: np.interp(time, gt, sig[:, i]) for i, name in
              enumerate(("sigma_n", "sigma_e", "sigma_u"))}
    return NavSolution(time, r_out, v_out, q_out, sigmas)
