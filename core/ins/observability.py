"""Heading observability of a straight GPS/INS record (issue 15): the best heading
sigma any estimator with the IMU grade's bias model can reach from the record's own
motion, independent of the Kalman filter.

On a straight line over a few minutes the error equations of :mod:`.ekf` reduce, in the
local level frame n (NED, m), to (Jekeli 2001, eq. 10.97; Earth rate and transport rate
kept only where they couple the heading into the tilt):

    dv_N' = -g psi_E - a_E psi_D + b_N        psi_N' = eps_N - w_E psi_D
    dv_E' =  g psi_N + a_N psi_D + b_E        psi_E' = eps_E + w_N psi_D
    psi_D = psi_D0 + eps_D t

(a_N, a_E: horizontal acceleration of the aircraft; w = omega_ie^n + omega_en^n; b:
accelerometer bias, eps: gyro bias in n). The horizontal position error of the GPS-
aided solution is therefore, per axis, a cubic polynomial (start position, velocity,
tilt + accelerometer bias, gyro bias) plus psi_D times the double integral of the
perpendicular acceleration, which is the horizontal position itself once its polynomial
part is removed: the heading is visible only through the record's non-polynomial
horizontal excursions (turbulent wander, turns), and through gyrocompassing, the
w_N psi_D term against the gyro bias eps_E, which bounds it at
sigma_eps / w_N (Titterton & Weston 2004, ch. 10).

:func:`straight_heading_sigma` evaluates the weighted least-squares (Cramer-Rao) sigma
of psi_D0 for that model from the GPS positions: white GPS noise, the three gyro biases
with the grade's a priori sigma, everything else free.
"""
from __future__ import annotations

import numpy as np

from ..geodesy.ellipsoid import OMEGA_E, meridian_radius, prime_vertical_radius
from ..geodesy.gravity import normal_gravity


def _cumtrapz(y, t):
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t)[:, None], axis=0)
    return out


def _noise_covariance(t, sigma_h, vrw, arw, g):
    """Covariance (N,N) of one horizontal position error coordinate at the epochs t: GPS
    white noise sigma_h, plus the sensor noise the INS position carries between them:
    velocity random walk ``vrw`` (m/s/sqrt(s)) integrated once, the tilt random walk of
    the angle random walk ``arw`` (rad/sqrt(s)) times g integrated twice."""
    dt = np.diff(t, prepend=t[0])
    S = np.tril(np.ones((t.size, t.size)))                 # running sum
    Sdt = S * dt[None, :]                                  # running integral
    La = Sdt @ S * np.sqrt(vrw ** 2 * dt)[None, :]
    Lg = g * (Sdt @ Sdt @ S) * np.sqrt(arw ** 2 * dt)[None, :]
    return sigma_h ** 2 * np.eye(t.size) + La @ La.T + Lg @ Lg.T


def straight_heading_sigma(time, pos_ne, sigma_h, lat, gyro_bias_sigma, height=0.0, vrw=0.0, arw=0.0):
    """Heading sigma (rad) at ``time[0]`` that GPS positions on a straight record give
    (module docstring). ``time`` (N,) s; ``pos_ne`` (N,2) horizontal antenna (or IMU)
    positions north, east in one local level frame (m); ``sigma_h`` (m) per horizontal
    coordinate and epoch; ``lat`` (rad), ``height`` (m); ``gyro_bias_sigma`` (rad/s) the
    grade's a priori gyro bias sigma per axis; ``vrw`` (m/s/sqrt(s)), ``arw``
    (rad/sqrt(s)): the grade's sensor noise, a correlated position noise between the
    GPS epochs (:func:`_noise_covariance`; generalized least squares). Returns (sigma_heading, sigma_gyrocompass)
    where the second is the motionless limit sigma_eps / w_N of the same model."""
    t = np.asarray(time, float)
    t = t - t[0]
    p = np.asarray(pos_ne, float)
    if t.size < 10 or p.shape != (t.size, 2):
        raise ValueError("straight_heading_sigma needs at least 10 epochs and (N, 2) positions")
    g = float(normal_gravity(lat, height))
    T = max(float(t[-1]), 1.0)
    v = (p[-1] - p[0]) / T
    rm, rn = meridian_radius(lat) + height, prime_vertical_radius(lat) + height
    w_n = OMEGA_E * np.cos(lat) + v[1] / rn
    w_e = -v[0] / rm
    # regressors of psi_D0 and eps_D: D = perpendicular positions (their polynomial part is
    # absorbed by the free terms), B = double integral of a t = t D - 2 int D
    D = p - p[0] - np.outer(t, v)
    B = t[:, None] * D - 2.0 * _cumtrapz(D, t)
    n = t.size
    one, c3, z = np.ones(n), g * t ** 3 / 6.0, np.zeros(n)
    # unknowns: r_N, v_N, a_N, r_E, v_E, a_E (free), eps_N, eps_E, eps_D (prior), psi_D0
    rows_n = np.column_stack([one, t, t ** 2, z, z, z, z, -c3, -B[:, 1], -D[:, 1] - w_n * c3])
    rows_e = np.column_stack([z, z, z, one, t, t ** 2, c3, z, B[:, 0], D[:, 0] - w_e * c3])
    if vrw > 0 or arw > 0:
        W = np.linalg.inv(np.linalg.cholesky(_noise_covariance(t, float(sigma_h), vrw, arw, g)))
        A = np.vstack([W @ rows_n, W @ rows_e])
    else:
        A = np.vstack([rows_n, rows_e]) / float(sigma_h)
    prior = np.zeros((3, 10))
    prior[:, 6:9] = np.eye(3) / float(gyro_bias_sigma)
    A = np.vstack([A, prior])
    # column equilibration (metres against radians per second: 1e20 apart otherwise)
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    _, sv, vt = np.linalg.svd(A / scale, full_matrices=False)
    cov = (vt.T / sv ** 2) @ vt / np.outer(scale, scale)
    return float(np.sqrt(cov[9, 9])), float(gyro_bias_sigma / abs(w_n))


def record_heading_sigma(gps, model, t0=None, t1=None):
    """:func:`straight_heading_sigma` of a GpsRecord over [t0, t1] (default: all of it)
    for an :class:`.imu_models.ImuErrorModel` (gyro bias sigma, VRW, ARW): positions in
    the local level frame of the first epoch, the horizontal GPS sigma the mean of the
    record's north and east sigmas (0.02 m without). Returns (sigma_heading,
    sigma_gyrocompass) in rad."""
    from ..geodesy.ellipsoid import ned_to_ecef_matrix
    t = np.asarray(gps.time, float)
    k = np.ones(t.size, bool)
    if t0 is not None:
        k &= t >= t0
    if t1 is not None:
        k &= t <= t1
    i0 = int(np.argmax(k))
    R = ned_to_ecef_matrix(gps.lat[i0], gps.lon[i0])
    ne = ((np.asarray(gps.ecef, float)[k] - gps.ecef[i0]) @ R)[:, :2]
    sig = 0.02 if gps.sigmas is None else float(np.mean(np.asarray(gps.sigmas, float)[k][:, :2]))
    return straight_heading_sigma(t[k], ne, sig, float(gps.lat[i0]), model.gyro_bias_sigma,
                                  float(gps.h[i0]), model.vrw, model.arw)
