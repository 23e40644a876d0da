"""Strapdown IMU sensor error models and the named grades of issue 3.

Error model applied to the error-free increments of one interval of length dt
(gyro; the accelerometer triad likewise with its own terms):

    dtheta = (I + M) (I + diag(s)) dtheta_true + (b + b_gm(t)) dt + n,  n ~ N(0, N_g^2 dt)

- ``b``: constant (turn-on) bias, drawn per axis from N(0, bias^2) for each seed;
- ``b_gm``: bias instability, a first-order Gauss-Markov process with standard deviation
  ``bias_instability`` and correlation time ``corr_time`` (exactly discretized:
  b_k = phi b_{k-1} + sigma sqrt(1 - phi^2) w_k, phi = exp(-dt / tau)), started from
  its stationary distribution. (The Allan-deviation "bias instability" floor of a real
  sensor is a flicker process; the Gauss-Markov of the same sigma is the usual
  Kalman-filter surrogate, e.g. Groves 2013, ch. 4.)
- ``s``: scale factor errors N(0, ppm^2); ``M``: axis misalignment / non-orthogonality,
  off-diagonal entries N(0, urad^2), zero diagonal;
- ``n``: white rate noise integrated over the interval: angle random walk N_g
  (rad/sqrt(s)) gives increments of standard deviation N_g sqrt(dt); equivalently a rate
  sample noise of N_g / sqrt(dt) rms at the sampling rate 1/dt. Velocity random walk
  likewise for the accelerometers.
- quantization with quantum q: with ``quantization_carry`` the A/D keeps the remainder
  (the output is the difference of the rounded *running sum*, so the long-term sum is
  exact to one quantum); without it every increment is rounded on its own and the
  remainder is lost (zero-mean rounding, no carry: the faulty unit of the paper).

The grades themselves (:class:`ImuGrade`, :data:`IMU_GRADES`, :func:`get_grade`, unit
constants) are defined in :mod:`..ins.imu_models`, the stochastic models of the
mechanization; they are re-exported here for the simulator's callers.
"""
from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from ..ins.imu_models import (DEG_H, DEG_SQRT_H, G0, IMU_GRADES, MICRO_G, ImuGrade,  # noqa: F401
                              get_grade)


def gauss_markov(rng, n, sigma, dt, tau):
    """(n,3) samples of a first-order Gauss-Markov process (stationary start), exact
    discretization at step dt, standard deviation sigma, correlation time tau."""
    if sigma == 0 or n == 0:
        rng.standard_normal((1, 3))        # stream alignment
        return np.zeros((n, 3))
    phi = np.exp(-dt / tau)
    w = rng.standard_normal((n, 3)) * (sigma * np.sqrt(1.0 - phi * phi))
    x0 = rng.standard_normal((1, 3)) * sigma
    out, _ = lfilter([1.0], [1.0, -phi], w, axis=0, zi=phi * x0)
    return out


def quantize(x, quantum, carry, rng=None, residual0=None, oversampling=1, dither=0.0):
    """Quantize increments x (n,3) to multiples of ``quantum``.

    carry=True: y_k = q (round((S_k + r0)/q) - round((S_{k-1} + r0)/q)), S the running
    sum and r0 the A/D's initial remainder (uniform in a quantum, from ``rng``), so that
    |sum(y) - sum(x)| <= q at all times. carry=False (remainder lost): the interval is
    sampled ``oversampling`` = N times, x_k / N + d_kj, with d a Gaussian dither of
    ``dither`` quanta rms made zero-sum over each interval (from ``rng``), and
    y_k = q sum_j round((x_k / N + d_kj) / q); N = 1 without dither is y_k = q round(x_k / q).
    Returns (y, r0)."""
    x = np.asarray(x, float)
    if quantum == 0:
        return x.copy(), np.zeros(x.shape[-1])
    if not carry:
        n_s = int(oversampling)
        if n_s == 1 and dither == 0:
            return quantum * np.round(x / quantum), np.zeros(x.shape[-1])
        samples = np.broadcast_to(x / n_s, (n_s,) + x.shape)
        if dither > 0 and n_s > 1:
            d = rng.standard_normal(samples.shape) * (dither * quantum * np.sqrt(n_s / (n_s - 1.0)))
            samples = samples + (d - d.mean(axis=0))   # out of band: sums to zero per interval
        return quantum * np.round(samples / quantum).sum(axis=0), np.zeros(x.shape[-1])
    if residual0 is None:
        residual0 = (rng.random(x.shape[-1]) - 0.5) * quantum if rng is not None else np.zeros(x.shape[-1])
    s = np.cumsum(x, axis=0) + residual0
    k = np.round(s / quantum)
    k0 = np.round(residual0 / quantum)
    return quantum * np.diff(np.vstack([k0[None, :], k]), axis=0), residual0


def _misalignment(rng, urad):
    M = rng.standard_normal((3, 3)) * (urad * 1e-6)
    np.fill_diagonal(M, 0.0)
    return M


def apply_imu_errors(dtheta_true, dv_true, dt, grade, rng):
    """Corrupt error-free increments (n,3) (rad, m/s; interval length dt s, scalar) with
    the errors of ``grade``. Returns (dtheta, dv, realized) where ``realized`` holds the
    drawn terms for the truth record: gyro_bias / accel_bias (3,) rad/s, m/s^2;
    gyro_bias_gm / accel_bias_gm (n,3) (Gauss-Markov part, rad/s, m/s^2, mean over
    each interval approximated by its sample); gyro_scale / accel_scale (3,)
    (dimensionless); gyro_misalignment / accel_misalignment (3,3) rad; quantization
    residuals. The draws happen in a fixed order, so a seed always gives the same errors
    whatever the grade's magnitudes (zeros included)."""
    g = get_grade(grade)
    dtheta_true = np.asarray(dtheta_true, float).reshape(-1, 3)
    dv_true = np.asarray(dv_true, float).reshape(-1, 3)
    if dtheta_true.shape != dv_true.shape:
        raise ValueError("dtheta_true and dv_true must have the same shape")
    if not (np.isscalar(dt) and dt > 0):
        raise ValueError(f"dt must be a positive scalar, got {dt!r}")
    n = dtheta_true.shape[0]
    a_tau = g.gyro_bias_corr_time_s if g.accel_bias_corr_time_s is None else g.accel_bias_corr_time_s
    a_sf = g.scale_factor_ppm if g.accel_scale_factor_ppm is None else g.accel_scale_factor_ppm
    a_mis = g.misalignment_urad if g.accel_misalignment_urad is None else g.accel_misalignment_urad
    r = {}
    r["gyro_bias"] = rng.standard_normal(3) * (g.gyro_bias_deg_h * DEG_H)
    r["accel_bias"] = rng.standard_normal(3) * (g.accel_bias_ug * MICRO_G)
    r["gyro_scale"] = rng.standard_normal(3) * (g.scale_factor_ppm * 1e-6)
    r["accel_scale"] = rng.standard_normal(3) * (a_sf * 1e-6)
    r["gyro_misalignment"] = _misalignment(rng, g.misalignment_urad)
    r["accel_misalignment"] = _misalignment(rng, a_mis)
    r["gyro_bias_gm"] = gauss_markov(rng, n, g.gyro_bias_instability_deg_h * DEG_H, dt, g.gyro_bias_corr_time_s)
    r["accel_bias_gm"] = gauss_markov(rng, n, g.accel_bias_instability_ug * MICRO_G, dt, a_tau)
    gyro_noise = rng.standard_normal((n, 3)) * (g.gyro_arw * np.sqrt(dt))
    accel_noise = rng.standard_normal((n, 3)) * (g.accel_vrw * np.sqrt(dt))

    Tg = (np.eye(3) + r["gyro_misalignment"]) @ np.diag(1.0 + r["gyro_scale"])
    Ta = (np.eye(3) + r["accel_misalignment"]) @ np.diag(1.0 + r["accel_scale"])
    dth = dtheta_true @ Tg.T + (r["gyro_bias"] + r["gyro_bias_gm"]) * dt + gyro_noise
    dv = dv_true @ Ta.T + (r["accel_bias"] + r["accel_bias_gm"]) * dt + accel_noise
    adc = {"oversampling": g.adc_oversampling, "dither": g.adc_dither}
    dth, r["gyro_quantization_residual0"] = quantize(dth, g.gyro_quantum_rad, g.quantization_carry, rng, **adc)
    dv, r["accel_quantization_residual0"] = quantize(dv, g.accel_quantum_m_s, g.quantization_carry, rng, **adc)
    r["gyro_transform"], r["accel_transform"] = Tg, Ta
    return dth, dv, r
