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

Unit conversions: deg/sqrt(h) -> rad/sqrt(s): x pi/180 / 60; deg/h -> rad/s:
x pi/180 / 3600; m/s/sqrt(h) -> m/s/sqrt(s): / 60; micro-g -> m/s^2: x 9.80665e-6.

Sagem arithmetic (the reference paper: "nominally the noise (rms max) of the gyro is
5e-2 deg/s"): read as the rms of the rate samples at the 200 Hz output rate, white
noise of that rms has N_g = 0.05 deg/s / sqrt(200 Hz) = 3.536e-3 deg/sqrt(s)
= 0.2121 deg/sqrt(h) -- the "about 0.2 deg/sqrt(h)" of issue 3.

``sagem-noisy``: the paper's description of the fault read literally, white noise three
times nominal in every sensor, no quantization fault at all.

``sagem-faulty``: the same sensors behind a coarse A/D that drops the remainder. The A/D
samples each analog signal ``adc_oversampling`` = N times per 200 Hz output interval
and outputs the sum of the N rounded samples. Besides the navigation-band motion and
noise the analog signal carries content above the output band (the dry-tuned gyros'
rotor / rebalance-loop ripple, airframe vibration), which an exact A/D sums to zero over
each output interval; it is modelled as a dither of ``adc_dither`` quanta rms per
sample whose sum over every interval is exactly zero, so it changes nothing but the
rounding. With that dither each sample's rounding error is uniform and independent of
the signal (rms q / sqrt(12)), the output error white with rms q sqrt(N / 12); for a
total noise three times nominal, sqrt(sigma^2 + N q^2/12) = 3 sigma, i.e.
q = sqrt(96 / N) sigma with sigma = N_g sqrt(dt) the nominal increment noise at 200 Hz
(N = 8: gyro q = 1.511e-5 rad, accelerometer q = 1.225e-4 m/s). This is the paper's
own account of the fault ("a sensor noise approximately three times higher"), and its
noise is white: the estimator's white-noise model holds.

``sagem-faulty-undithered``: the coarse A/D without dither (N = 1, the quantum of a
3 sigma rms rounding error, q = sqrt(96) sigma). Where the signal changes by less
than a quantum between samples the rounding follows the signal instead of averaging
out: slow rates below about q / 2 per sample (0.25 deg/s) are read as zero, which acts
as an attitude drift. Measured on a turbulent 10 km line (bench/bench_sim_motion.py):
increment-noise ratio to nominal 2.98-3.00 (gyros), 2.97-3.00 (accelerometers), yet a
free-inertial attitude error after 183 s of 2140 arcsec against 257 arcsec nominal.
It is kept to show what an undithered fault does to the adjustment (bench/RESULTS.md).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.signal import lfilter

G0 = 9.80665
DEG_SQRT_H = np.pi / 180.0 / 60.0          # deg/sqrt(h) -> rad/sqrt(s)
DEG_H = np.pi / 180.0 / 3600.0             # deg/h -> rad/s
MICRO_G = 1e-6 * G0                        # micro-g -> m/s^2
SAGEM_RATE_NOISE_DEG_S = 0.05              # rms of 200 Hz rate samples (paper)
NOMINAL_RATE_HZ = 200.0


@dataclass(frozen=True)
class ImuGrade:
    """Error parameters of an IMU (1-sigma values; see the module docstring).

    gyro: ``gyro_arw_deg_sqrt_h`` (deg/sqrt(h)), ``gyro_bias_deg_h`` (turn-on bias sigma,
    deg/h), ``gyro_bias_instability_deg_h`` (Gauss-Markov sigma, deg/h),
    ``gyro_bias_corr_time_s``; accelerometers: ``accel_vrw_m_s_sqrt_h``,
    ``accel_bias_ug``, ``accel_bias_instability_ug`` (micro-g), ``accel_bias_corr_time_s``
    (None: that of the gyros); ``scale_factor_ppm``, ``misalignment_urad`` (gyros; the
    accelerometers use ``accel_scale_factor_ppm`` / ``accel_misalignment_urad``, None:
    the same); ``gyro_quantum_rad``, ``accel_quantum_m_s`` (0: none);
    ``quantization_carry``: the A/D carries the remainder (True) or drops it (False);
    ``adc_oversampling``: A/D samples per output interval, each rounded on its own when
    the remainder is dropped; ``adc_dither``: rms (in quanta) of the out-of-band dither
    on those samples (zero sum per output interval).
    """

    name: str
    gyro_arw_deg_sqrt_h: float = 0.0
    gyro_bias_deg_h: float = 0.0
    gyro_bias_instability_deg_h: float = 0.0
    gyro_bias_corr_time_s: float = 3600.0
    accel_vrw_m_s_sqrt_h: float = 0.0
    accel_bias_ug: float = 0.0
    accel_bias_instability_ug: float = 0.0
    scale_factor_ppm: float = 0.0
    misalignment_urad: float = 0.0
    gyro_quantum_rad: float = 0.0
    accel_quantum_m_s: float = 0.0
    quantization_carry: bool = True
    adc_oversampling: int = 1
    adc_dither: float = 0.0
    accel_bias_corr_time_s: float | None = None
    accel_scale_factor_ppm: float | None = None
    accel_misalignment_urad: float | None = None
    description: str = ""

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and (not np.isfinite(v) or v < 0):
                raise ValueError(f"IMU grade {self.name!r}: {f.name} must be finite and >= 0, got {v}")
        if int(self.adc_oversampling) != self.adc_oversampling or self.adc_oversampling < 1:
            raise ValueError(f"IMU grade {self.name!r}: adc_oversampling must be an integer >= 1")
        if self.gyro_bias_corr_time_s <= 0 or (self.accel_bias_corr_time_s is not None
                                               and self.accel_bias_corr_time_s <= 0):
            raise ValueError(f"IMU grade {self.name!r}: correlation times must be positive")

    # SI values
    @property
    def gyro_arw(self):
        """rad/sqrt(s)"""
        return self.gyro_arw_deg_sqrt_h * DEG_SQRT_H

    @property
    def accel_vrw(self):
        """m/s/sqrt(s)"""
        return self.accel_vrw_m_s_sqrt_h / 60.0

    def to_dict(self):
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def with_(self, **changes) -> "ImuGrade":
        return replace(self, **changes)


_SAGEM_ARW = SAGEM_RATE_NOISE_DEG_S / np.sqrt(NOMINAL_RATE_HZ) * 60.0    # 0.2121 deg/sqrt(h)
_SAGEM_VRW = 0.03                                                          # m/s/sqrt(h), assumed
_DT0 = 1.0 / NOMINAL_RATE_HZ
_FAULTY_N = 8                                                              # A/D samples per 5 ms
_FAULTY_GYRO_Q = np.sqrt(96.0 / _FAULTY_N) * _SAGEM_ARW * DEG_SQRT_H * np.sqrt(_DT0)   # 1.511e-5 rad
_FAULTY_ACCEL_Q = np.sqrt(96.0 / _FAULTY_N) * _SAGEM_VRW / 60.0 * np.sqrt(_DT0)        # 1.225e-4 m/s

IMU_GRADES: dict[str, ImuGrade] = {
    "perfect": ImuGrade("perfect", description="error-free increments (exact integrals)"),
    "navigation": ImuGrade(
        "navigation", gyro_arw_deg_sqrt_h=0.003, gyro_bias_deg_h=0.005, gyro_bias_instability_deg_h=0.01,
        gyro_bias_corr_time_s=3600.0, accel_vrw_m_s_sqrt_h=0.003, accel_bias_ug=25.0,
        accel_bias_instability_ug=5.0, scale_factor_ppm=5.0, misalignment_urad=5.0,
        gyro_quantum_rad=1e-7, accel_quantum_m_s=1e-5, quantization_carry=True,
        description="modern navigation-grade unit (ring-laser class)"),
    "sagem": ImuGrade(
        "sagem", gyro_arw_deg_sqrt_h=_SAGEM_ARW, gyro_bias_deg_h=0.5, gyro_bias_instability_deg_h=0.1,
        gyro_bias_corr_time_s=1800.0, accel_vrw_m_s_sqrt_h=_SAGEM_VRW, accel_bias_ug=100.0,
        accel_bias_instability_ug=10.0, scale_factor_ppm=30.0, misalignment_urad=30.0,
        gyro_quantum_rad=1e-6, accel_quantum_m_s=1e-5, quantization_carry=True,
        description="Sagem unit of the reference paper, nominal: 5e-2 deg/s rms gyro noise at "
                    "200 Hz (ARW 0.212 deg/sqrt(h)); accelerometer VRW assumed 0.03 m/s/sqrt(h)"),
    "sagem-faulty": ImuGrade(
        "sagem-faulty", gyro_arw_deg_sqrt_h=_SAGEM_ARW, gyro_bias_deg_h=0.5, gyro_bias_instability_deg_h=0.1,
        gyro_bias_corr_time_s=1800.0, accel_vrw_m_s_sqrt_h=_SAGEM_VRW, accel_bias_ug=100.0,
        accel_bias_instability_ug=10.0, scale_factor_ppm=30.0, misalignment_urad=30.0,
        gyro_quantum_rad=float(_FAULTY_GYRO_Q), accel_quantum_m_s=float(_FAULTY_ACCEL_Q),
        quantization_carry=False, adc_oversampling=_FAULTY_N, adc_dither=1.0,
        description="the paper's faulty Sagem unit: coarse A/D (8 samples per output, dithered "
                    "by out-of-band ripple) dropping the remainder, about 3x the nominal noise"),
    "sagem-noisy": ImuGrade(
        "sagem-noisy", gyro_arw_deg_sqrt_h=3.0 * _SAGEM_ARW, gyro_bias_deg_h=0.5, gyro_bias_instability_deg_h=0.1,
        gyro_bias_corr_time_s=1800.0, accel_vrw_m_s_sqrt_h=3.0 * _SAGEM_VRW, accel_bias_ug=100.0,
        accel_bias_instability_ug=10.0, scale_factor_ppm=30.0, misalignment_urad=30.0,
        gyro_quantum_rad=1e-6, accel_quantum_m_s=1e-5, quantization_carry=True,
        description="the paper's words for the fault taken literally: white sensor noise three "
                    "times nominal (as behind a dithered A/D), no signal-correlated rounding"),
    "tactical": ImuGrade(
        "tactical", gyro_arw_deg_sqrt_h=0.125, gyro_bias_deg_h=1.0, gyro_bias_instability_deg_h=0.35,
        gyro_bias_corr_time_s=300.0, accel_vrw_m_s_sqrt_h=0.05, accel_bias_ug=1000.0,
        accel_bias_instability_ug=50.0, scale_factor_ppm=150.0, misalignment_urad=200.0,
        gyro_quantum_rad=1e-6, accel_quantum_m_s=1e-4, quantization_carry=True,
        accel_scale_factor_ppm=300.0,
        description="HG1700-class tactical unit"),
    "sagem-faulty-undithered": ImuGrade(
        "sagem-faulty-undithered", gyro_arw_deg_sqrt_h=_SAGEM_ARW, gyro_bias_deg_h=0.5,
        gyro_bias_instability_deg_h=0.1, gyro_bias_corr_time_s=1800.0, accel_vrw_m_s_sqrt_h=_SAGEM_VRW,
        accel_bias_ug=100.0, accel_bias_instability_ug=10.0, scale_factor_ppm=30.0, misalignment_urad=30.0,
        gyro_quantum_rad=float(np.sqrt(_FAULTY_N) * _FAULTY_GYRO_Q),
        accel_quantum_m_s=float(np.sqrt(_FAULTY_N) * _FAULTY_ACCEL_Q), quantization_carry=False,
        description="the faulty A/D without dither: one coarse sample per output, rounding that "
                    "follows slow signals (rates below about 0.25 deg/s read as zero)"),
}


def get_grade(grade) -> ImuGrade:
    """An :class:`ImuGrade` from itself or its name in :data:`IMU_GRADES`."""
    if isinstance(grade, ImuGrade):
        return grade
    try:
        return IMU_GRADES[str(grade)]
    except KeyError:
        raise ValueError(f"unknown IMU grade {grade!r}; choose one of {', '.join(IMU_GRADES)} "
                         "or pass an ImuGrade") from None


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
