"""Strapdown IMU synthesis: angular rate and specific force exactly consistent with a
:class:`~.flight.TrueFlight` in the Earth-fixed frame, integrated to increments.

Physics (e-frame navigation equations: Wei & Schwarz 1990, "A strapdown inertial
algorithm using an earth-fixed Cartesian frame", Navigation 37(2); Jekeli 2001,
"Inertial Navigation Systems with Geodetic Applications", ch. 4):

    dr_e/dt = v_e
    dv_e/dt = R_b^e f^b - 2 Omega_ie^e v_e + g_e(r_e)
    dR_b^e/dt = R_b^e [omega_eb^b x],   omega_eb^b = omega_ib^b - R_e^b omega_ie^e

with g_e the WGS84 *normal gravity* vector (Somigliana with the second-order height
term, along the ellipsoid normal: :func:`..geodesy.gravity.gravity_ecef`). Normal gravity
already contains the centrifugal acceleration (gravity = gravitation - Omega Omega r),
so no separate centrifugal term appears. Hence the sensed quantities are

    f^b        = R_e^b (a_e + 2 Omega_ie^e v_e - g_e(r_e))
    omega_ib^b = omega_eb^b + R_e^b omega_ie^e,   omega_ie^e = (0, 0, 7.292115e-5 rad/s)

with a_e, v_e, r_e, R_b^e and omega_eb^b taken analytically from the flight. (The
transport rate omega_en appears only when these equations are written in the local
level frame n; in e it is contained in omega_eb^b and a_e, which are exact here.)

Increments (documented imu.csv): row k holds dtheta_k = int omega_ib^b dt and
dv_k = int f^b dt over (t_{k-1}, t_k], both components in b integrated *as vectors in
the body frame* -- the raw integrals a real strapdown IMU delivers. The integrals are
evaluated by Gauss-Legendre quadrature (default 7 nodes per interval, exact for
polynomials of degree 13; the integrands are so smooth over 5 ms that 3 nodes already
agree with 12 to 1e-18 rad and 6e-17 m/s). Coning and sculling are *not*
pre-applied: compensating them is the mechanization's job. Row 0 only starts the
record (zero increments).
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..geodesy.ellipsoid import OMEGA_E
from ..geodesy.gravity import gravity_ecef
from ..ins.imu_models import ImuGrade, get_grade
from .imu_errors import apply_imu_errors

OMEGA_IE_E = np.array([0.0, 0.0, OMEGA_E])


def body_kinematics(flight, t, relative=False):
    """True (omega_ib^b (N,3) rad/s, f^b (N,3) m/s^2) at times t (see module docstring)."""
    st = flight.state(t, relative=relative)
    g_e = gravity_ecef(st.lat, st.lon, st.h)
    f_e = st.acc_e + 2.0 * np.cross(OMEGA_IE_E, st.vel_e) - g_e
    # rows times R_b^e = (R_e^b x)^T : body components
    f_b = np.einsum("nji,nj->ni", st.R_b_e, f_e)
    w_ie_b = np.einsum("nji,j->ni", st.R_b_e, OMEGA_IE_E)
    return st.omega_eb_b + w_ie_b, f_b


def true_increments(flight, times, nodes=7, chunk=2000, progress=None):
    """Exact increments over consecutive intervals of ``times`` (N,) by Gauss-Legendre
    quadrature with ``nodes`` nodes: (dtheta (N,3), dv (N,3)), row 0 zero. Evaluated in
    chunks of ``chunk`` intervals (memory about chunk * nodes * 2 kB; small chunks
    are faster, the working set staying in cache)."""
    times = np.asarray(times, float)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("times must be a strictly increasing 1-D array of at least 2 epochs")
    x, w = np.polynomial.legendre.leggauss(int(nodes))
    tau = times - flight.t_ref                  # relative times keep full resolution
    n = times.size
    dth = np.zeros((n, 3))
    dv = np.zeros((n, 3))
    for a in range(1, n, chunk):
        b = min(n, a + chunk)
        t0, t1 = tau[a - 1:b - 1], tau[a:b]
        half = 0.5 * (t1 - t0)
        tn = (0.5 * (t0 + t1))[:, None] + half[:, None] * x[None, :]
        wib, fb = body_kinematics(flight, tn.ravel(), relative=True)
        wq = (half[:, None] * w[None, :])[..., None]
        dth[a:b] = np.sum(wib.reshape(-1, x.size, 3) * wq, axis=1)
        dv[a:b] = np.sum(fb.reshape(-1, x.size, 3) * wq, axis=1)
        if progress is not None:
            progress(b / n)
    return dth, dv


@dataclass
class SyntheticImu:
    """A synthesized IMU record in b (FRD).

    ``kind`` "increments": ``dtheta`` (N,3) rad, ``dv`` (N,3) m/s over
    (time[k-1], time[k]], row 0 zero (documented imu.csv); "rates": ``w`` (N,3) rad/s, ``f``
    (N,3) m/s^2 samples at ``time``. ``*_true``: the error-free values; ``errors``: the
    realized error terms (see :func:`.imu_errors.apply_imu_errors`); ``grade``.
    """

    time: np.ndarray
    kind: str
    grade: ImuGrade
    seed: int
    gyro: np.ndarray
    accel: np.ndarray
    gyro_true: np.ndarray
    accel_true: np.ndarray
    errors: dict = field(default_factory=dict)
    timing_s: float = 0.0

    # increments-form names of the issue
    @property
    def dtheta(self):
        self._need("increments")
        return self.gyro

    @property
    def dv(self):
        self._need("increments")
        return self.accel

    @property
    def dtheta_true(self):
        self._need("increments")
        return self.gyro_true

    @property
    def dv_true(self):
        self._need("increments")
        return self.accel_true

    @property
    def w(self):
        self._need("rates")
        return self.gyro

    @property
    def f(self):
        self._need("rates")
        return self.accel

    def _need(self, kind):
        if self.kind != kind:
            raise AttributeError(f"this IMU record holds {self.kind}, not {kind}")

    @property
    def rate_hz(self):
        return 1.0 / float(np.median(np.diff(self.time)))

    def to_record(self, path=None):
        """The :class:`..io.imu_io.ImuRecord` to write with ``write_imu``."""
        from ..io.imu_io import ImuRecord
        return ImuRecord(self.time, self.gyro, self.accel, self.kind, path)

    def truth_dict(self):
        """JSON-able summary of the realized constant error terms (SI and file units)."""
        e = self.errors
        out = {"grade": self.grade.to_dict(), "seed": self.seed, "kind": self.kind}
        for k in ("gyro_bias", "accel_bias", "gyro_scale", "accel_scale",
                  "gyro_misalignment", "accel_misalignment"):
            if k in e:
                out[k] = np.asarray(e[k]).tolist()
        if "gyro_bias" in e:
            out["gyro_bias_deg_h"] = (np.degrees(e["gyro_bias"]) * 3600).tolist()
            out["accel_bias_ug"] = (np.asarray(e["accel_bias"]) / 9.80665e-6).tolist()
        return out


def synthesize_imu(flight, rate_hz=200.0, grade="perfect", seed=0, t_start=None, t_end=None,
                   kind="increments", nodes=7, chunk=2000, progress=None) -> SyntheticImu:
    """Synthesize the IMU of ``flight`` at ``rate_hz`` (epochs at integer multiples of
    1/rate within [t_start, t_end], default the whole flight) with the errors of
    ``grade`` (name in :data:`..ins.imu_models.IMU_GRADES` or an :class:`ImuGrade`).

    ``kind="increments"``: exact integrals (module docstring), errors applied per
    interval; ``"rates"``: samples of omega_ib^b and f^b at the epochs (the documented second
    imu.csv form), errors applied to rate * dt and divided by dt (white noise of rms
    N / sqrt(dt) per sample, the same biases). Deterministic for ``seed``; the flight's
    own randomness comes from its seed. ``progress(fraction)`` is called per chunk.
    """
    t_wall = _time.perf_counter()
    g = get_grade(grade)
    if kind not in ("increments", "rates"):
        raise ValueError(f"kind must be 'increments' or 'rates', got {kind!r}")
    times = flight.epochs(rate_hz, t_start, t_end)
    dt = 1.0 / rate_hz
    rng = np.random.default_rng(seed)
    if kind == "increments":
        gt, at = true_increments(flight, times, nodes, chunk, progress)
        gm, am, realized = apply_imu_errors(gt[1:], at[1:], dt, g, rng)
        gyro = np.vstack([np.zeros((1, 3)), gm])
        accel = np.vstack([np.zeros((1, 3)), am])
    else:
        gt = np.empty((times.size, 3))
        at = np.empty((times.size, 3))
        for a in range(0, times.size, chunk * 4):
            b = min(times.size, a + chunk * 4)
            gt[a:b], at[a:b] = body_kinematics(flight, times[a:b] - flight.t_ref, relative=True)
            if progress is not None:
                progress(b / times.size)
        gm, am, realized = apply_imu_errors(gt * dt, at * dt, dt, g, rng)
        gyro, accel = gm / dt, am / dt
    return SyntheticImu(times, kind, g, seed, gyro, accel, gt, at, realized,
                        _time.perf_counter() - t_wall)
