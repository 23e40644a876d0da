"""Exterior orientation of any (fractional) scan line: docs/formats.md, section 3, paper eq. 2 and 3.

    X_P^m = X_gps^m + R_n^m(t) R_b^n(t) [ lambda R_c^b x_c + a_cam - a_gps ]

With the stored trajectory of the IMU centre, X_gps = X_imu + R_n^m R_b^n' a_gps
(corrected attitude), so the perspective centre is
    X0 = X_imu + R_b^m' a_cam + d0 + d1 (t - t_ref),   R_c^m = R_n^m R_b^n' R_c^b,
where R_b^n' is built from the corrected Euler angles r + r0 + r1 (t - t_ref) etc.
R_n^m is taken at the IMU centre's geodetic position at time t.
"""
from __future__ import annotations

import numpy as np

from .calibration import StripCorrection
from .rotations import boresight_matrix, rph_to_matrix


class PushbroomModel:
    """Geometry of one strip: camera, line timing, trajectory and calibration."""

    def __init__(self, camera, line_times, interpolator, lever_arm_camera=(0, 0, 0),
                 lever_arm_gps=(0, 0, 0), boresight=(0, 0, 0), correction: StripCorrection | None = None,
                 n_lines=None, name="strip"):
        self.camera = camera
        self.line_times = line_times
        self.interpolator = interpolator
        self.frame = interpolator.frame
        self.lever_arm_camera = np.asarray(lever_arm_camera, float)
        self.lever_arm_gps = np.asarray(lever_arm_gps, float)
        self.boresight = np.asarray(boresight, float)
        self.R_c_b = boresight_matrix(*self.boresight)
        self.correction = correction
        self.n_lines = n_lines if n_lines is not None else line_times.n_lines
        self.name = name

    def body_attitude(self, t):
        """(R_b^m, sample) at times t with the strip's INS corrections applied."""
        s = self.interpolator.at(t)
        if self.correction is None:
            R_b_n = s.R_b_n
        else:
            rph = s.rph + self.correction.attitude_correction(s.time)
            R_b_n = rph_to_matrix(rph[:, 0], rph[:, 1], rph[:, 2])
        return s.R_n_m @ R_b_n, s

    def body_pose_at_time(self, t):
        """Perspective centre X0 (N,3) and the corrected body attitude R_b^m (N,3,3) at
        GPS times t: X0 = X_imu + R_b^m' a_cam + d0 + d1 (t - t_ref) (module docstring).
        The pose without the boresight, for callers that keep R_c^b apart (the
        tie-point prediction's cached poses with a boresight that changes)."""
        R_b_m, s = self.body_attitude(t)
        X0 = s.pos_m + R_b_m @ self.lever_arm_camera
        if self.correction is not None:
            X0 = X0 + self.correction.gps_correction(s.time)
        return X0, R_b_m

    def pose_at_time(self, t):
        """Perspective centre X0 (N,3) and R_c^m = R_b^m' R_c^b (N,3,3) at GPS times t."""
        X0, R_b_m = self.body_pose_at_time(t)
        return X0, R_b_m @ self.R_c_b

    def pose(self, lines):
        """Perspective centre X0 (N,3) and R_c^m (N,3,3) of fractional scan lines."""
        return self.pose_at_time(self.line_times.time(np.atleast_1d(np.asarray(lines, float))))

    def rays_m(self, channel, lines, samples):
        """Ray origins X0 (N,3) and directions R_c^m x_c (N,3) (not normalized, m)."""
        lines, samples = np.broadcast_arrays(np.atleast_1d(np.asarray(lines, float)),
                                             np.atleast_1d(np.asarray(samples, float)))
        X0, R = self.pose(lines)
        d = np.einsum("nij,nj->ni", R, self.camera.ray_c(channel, samples))
        return X0, d


def offset_jacobian(camera, channel, X_m, pose):
    """Along-track offset dx (N,) mm and sample (N,) of ground points X_m (N,3) in m at
    fixed poses ``pose`` = (X0 (N,3), R_c^m (N,3,3)) (the quantities of
    :func:`.projection.along_track_offset`), and G (N,2,3) = d(dx, sample)/dX_m (mm and
    px per m) at those fixed poses: the collinearity of docs/formats.md, section 3
    (paper eq. 3) inverted for the point, x_c = R_c^m^T (X - X0), x = x0 - f x_c1 / x_c3,
    y = y0 - f x_c2 / x_c3, so

        d(x, y)/dX = -f / x_c3 [[r_1 - (x_c1 / x_c3) r_3], [r_2 - (x_c2 / x_c3) r_3]]^T

    with r_i the columns of R_c^m, then the camera's ideal focal plane -> (dx, sample)
    derivative (:meth:`.camera.Camera.detector_jacobian`: distortion, detector layout)."""
    X0, R = pose
    xc = np.einsum("nji,nj->ni", R, X_m - X0)
    x, y = camera.project_c(xc)
    s, dx, Jd = camera.detector_jacobian(channel, x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        fz = -camera.focal_length_mm / xc[:, 2:3]
        r0, r1 = xc[:, 0:1] / xc[:, 2:3], xc[:, 1:2] / xc[:, 2:3]
    Px = fz * (R[:, :, 0] - r0 * R[:, :, 2])            # d x / dX (N,3) mm per m
    Py = fz * (R[:, :, 1] - r1 * R[:, :, 2])
    G = np.empty(X_m.shape[:-1] + (2, 3))
    G[:, 0] = Jd[:, 0, 0, None] * Px + Jd[:, 0, 1, None] * Py
    G[:, 1] = Jd[:, 1, 0, None] * Px + Jd[:, 1, 1, None] * Py
    return dx, s, G
