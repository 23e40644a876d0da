"""IMU stochastic models: the named IMU grades and the filter's model of them.

One definition of what an IMU's errors are, used by the GPS/INS filter
(:mod:`.ekf`), the Processing ``IMU_GRADE`` enums (:data:`GRADE_OPTIONS`) and the
simulator (:mod:`..simulation.imu_errors` applies them to error-free increments).

Error terms of a grade (1 sigma): angle / velocity random walk (white rate noise),
turn-on bias (random constant per run), bias instability as a first-order Gauss-Markov
process of given sigma and correlation time, scale factor and axis misalignment,
quantization (with or without the remainder carried). The simulator's module
docstring gives the exact increment model.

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

G0 = 9.80665
DEG_SQRT_H = np.pi / 180.0 / 60.0          # deg/sqrt(h) -> rad/sqrt(s)
DEG_H = np.pi / 180.0 / 3600.0             # deg/h -> rad/s
MICRO_G = 9.80665e-6                       # micro-g -> m/s^2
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


# The option list of the Processing IMU_GRADE enums, in their index order (new grades
# are appended: an index given by an older caller keeps its meaning); navigation first
# (the default).
GRADE_OPTIONS = ("navigation", "sagem", "sagem-faulty", "tactical", "perfect", "sagem-noisy",
                 "sagem-faulty-undithered")


def get_grade(grade) -> ImuGrade:
    """An :class:`ImuGrade` from itself or its name in :data:`IMU_GRADES`."""
    if isinstance(grade, ImuGrade):
        return grade
    try:
        return IMU_GRADES[str(grade)]
    except KeyError:
        raise ValueError(f"unknown IMU grade {grade!r}; choose one of {', '.join(IMU_GRADES)} "
                         "or pass an ImuGrade") from None


@dataclass
class ImuErrorModel:
    """Stochastic model of the IMU for the filter (1-sigma, SI units).

    ``arw`` rad/sqrt(s), ``vrw`` m/s/sqrt(s); biases: ``gyro_bias_sigma`` rad/s,
    ``accel_bias_sigma`` m/s^2 (a priori, turn-on + instability), Gauss-Markov driving
    via ``gyro_bias_instability`` / ``accel_bias_instability`` and correlation times
    ``*_corr_time`` (s); scale factor sigmas (dimensionless, used with
    ``FilterOptions.scale_factors``)."""

    name: str = "navigation"
    arw: float = 0.003 * np.pi / 180 / 60
    vrw: float = 0.003 / 60
    gyro_bias_sigma: float = 0.011 * DEG_H
    gyro_bias_instability: float = 0.01 * DEG_H
    gyro_corr_time: float = 3600.0
    accel_bias_sigma: float = 25.5 * MICRO_G
    accel_bias_instability: float = 5.0 * MICRO_G
    accel_corr_time: float = 3600.0
    gyro_scale_sigma: float = 5e-6
    accel_scale_sigma: float = 5e-6

    @classmethod
    def from_grade(cls, grade) -> "ImuErrorModel":
        """From an :class:`ImuGrade` (or an object with its attributes):
        the stated sensor specification becomes the filter's model. Quantization with
        a dropped remainder adds white noise of N q^2/12 per increment at 200 Hz (N A/D
        samples per increment, each rounded); axis misalignments are folded into the
        scale-factor sigma."""
        dt = 1.0 / 200.0
        arw = grade.gyro_arw_deg_sqrt_h * np.pi / 180 / 60
        vrw = grade.accel_vrw_m_s_sqrt_h / 60.0
        if not getattr(grade, "quantization_carry", True):
            n_s = getattr(grade, "adc_oversampling", 1)
            arw = np.sqrt(arw ** 2 + n_s * grade.gyro_quantum_rad ** 2 / 12.0 / dt)
            vrw = np.sqrt(vrw ** 2 + n_s * grade.accel_quantum_m_s ** 2 / 12.0 / dt)
        gb = np.hypot(grade.gyro_bias_deg_h, grade.gyro_bias_instability_deg_h) * DEG_H
        ab = np.hypot(grade.accel_bias_ug, grade.accel_bias_instability_ug) * MICRO_G
        sf = grade.scale_factor_ppm * 1e-6
        mis = grade.misalignment_urad * 1e-6
        asf = (grade.accel_scale_factor_ppm if grade.accel_scale_factor_ppm is not None
               else grade.scale_factor_ppm) * 1e-6
        act = grade.accel_bias_corr_time_s or grade.gyro_bias_corr_time_s
        tiny = 1e-12
        return cls(grade.name, max(arw, 1e-9), max(vrw, 1e-8), max(gb, tiny),
                   max(grade.gyro_bias_instability_deg_h * DEG_H, tiny), grade.gyro_bias_corr_time_s,
                   max(ab, 1e-9), max(grade.accel_bias_instability_ug * MICRO_G, 1e-10), act,
                   max(np.hypot(sf, mis), 1e-9), max(np.hypot(asf, mis), 1e-9))

    @classmethod
    def preset(cls, name) -> "ImuErrorModel":
        """The model of a named grade of :data:`IMU_GRADES` (or of an ImuGrade)."""
        return cls.from_grade(get_grade(name))
