"""Synthetic GPS antenna phase-centre positions of a :class:`~.flight.TrueFlight`.

True antenna position (docs/formats.md, section 3): ``X_gps^m = X_imu^m + R_b^m a_gps`` with the
true attitude and the lever arm ``a_gps`` (b frame, m). Measured position:

    X_meas^m = X_gps^m + R_n^m (n_N, n_E, -n_U) + offset + drift (t - t_ref)

- noise (n_N, n_E, n_U): white (or first-order Gauss-Markov with ``noise_corr_time_s``)
  of standard deviation ``noise_m`` = (north, east, up) in the local level frame at the
  antenna, the order of gps.csv's sigma_n, sigma_e, sigma_u;
- ``offset_m`` (m) and ``drift_m_s`` (m/s): constant offset and linear drift (long-baseline
  DGPS), given in the m frame (east, north, up) like the per-strip GPS correction
  d0, d1 of docs/formats.md, section 3 (the corrected position X + d0 + d1 (t - t_ref) is the
  true one, so the truth correction is d0 = -offset, d1 = -drift), t_ref = ``t_ref``
  (default the first GPS epoch);
- ``outages``: (t_from, t_to) intervals whose epochs are removed (t_from <= t < t_to).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .imu_errors import gauss_markov


@dataclass
class SyntheticGps:
    """Antenna positions at ``time``: measured ``lat``, ``lon`` (rad), ``h`` (m) and
    ``pos_m`` (N,3); ``sigma_neu`` (N,3) the stated sigmas (north, east, up); truth:
    ``true_pos_m`` (N,3), ``true_lat``, ``true_lon``, ``true_h``; ``error_m`` (N,3) the
    realized error in m (measured - true), of which ``noise_m`` (N,3) the noise part;
    ``params`` the generating parameters."""

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    pos_m: np.ndarray
    sigma_neu: np.ndarray
    true_pos_m: np.ndarray
    true_lat: np.ndarray
    true_lon: np.ndarray
    true_h: np.ndarray
    error_m: np.ndarray
    noise_m: np.ndarray
    params: dict = field(default_factory=dict)

    @property
    def sigma_n(self):
        return self.sigma_neu[:, 0]

    @property
    def sigma_e(self):
        return self.sigma_neu[:, 1]

    @property
    def sigma_u(self):
        return self.sigma_neu[:, 2]

    def to_record(self, path=None):
        """The :class:`..io.gps_io.GpsRecord` (geodetic form with sigmas) to write."""
        from ..io.gps_io import GpsRecord
        return GpsRecord.from_geodetic(self.time, self.lat, self.lon, self.h, self.sigma_neu, path=path)


def antenna_position_m(flight, t, lever_arm_gps_m):
    """True antenna phase-centre positions (N,3) in m: X_imu + R_b^m a_gps."""
    a = np.asarray(lever_arm_gps_m, float).reshape(3)
    p, R = flight.pose_m(t)
    return p + R @ a


def _vec3(v, name):
    v = np.asarray(v, float).reshape(-1)
    if v.size != 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be three finite numbers, got {v}")
    return v


def synthesize_gps(flight, lever_arm_gps_m, rate_hz=2.0, noise_m=(0.02, 0.02, 0.04), offset_m=(0, 0, 0),
                   drift_m_s=(0, 0, 0), outages=(), seed=0, t_start=None, t_end=None, t_ref=None,
                   noise_corr_time_s=0.0) -> SyntheticGps:
    """GPS antenna positions of ``flight`` at ``rate_hz`` (epochs at integer multiples of
    1/rate within [t_start, t_end]); errors as in the module docstring. Deterministic
    for ``seed``."""
    a = _vec3(lever_arm_gps_m, "lever_arm_gps_m")
    sig = _vec3(noise_m, "noise_m")
    off = _vec3(offset_m, "offset_m")
    drift = _vec3(drift_m_s, "drift_m_s")
    if np.any(sig < 0):
        raise ValueError(f"noise_m must be >= 0, got {sig}")
    if noise_corr_time_s < 0:
        raise ValueError("noise_corr_time_s must be >= 0")
    t = flight.epochs(rate_hz, t_start, t_end)
    t_ref = float(t[0]) if t_ref is None else float(t_ref)
    rng = np.random.default_rng(seed)
    if noise_corr_time_s > 0:
        w = gauss_markov(rng, t.size, 1.0, 1.0 / rate_hz, noise_corr_time_s)
    else:
        w = rng.standard_normal((t.size, 3))
    noise_neu = w * sig
    keep = np.ones(t.size, bool)
    for o in outages:
        lo, hi = (float(v) for v in o)
        if not hi > lo:
            raise ValueError(f"outage {o}: end must be after start")
        keep &= ~((t >= lo) & (t < hi))
    if keep.sum() < 2:
        raise ValueError(f"the outages {list(outages)} leave fewer than two GPS epochs")
    true_m = antenna_position_m(flight, t, a)
    lat_t, lon_t, h_t = flight.frame.m_to_geodetic(true_m)
    R_n_m = flight.frame.R_n_m(lat_t, lon_t)
    noise_ned = noise_neu * np.array([1.0, 1.0, -1.0])
    noise_mv = np.einsum("nij,nj->ni", R_n_m, noise_ned)
    err = noise_mv + off + np.outer(t - t_ref, drift)
    meas = true_m + err
    lat, lon, h = flight.frame.m_to_geodetic(meas)
    k = keep
    params = {"lever_arm_gps_m": a.tolist(), "rate_hz": float(rate_hz), "noise_m_neu": sig.tolist(),
              "offset_m_enu": off.tolist(), "drift_m_s_enu": drift.tolist(), "t_ref": t_ref,
              "outages": [list(map(float, o)) for o in outages], "seed": seed,
              "noise_corr_time_s": float(noise_corr_time_s)}
    return SyntheticGps(t[k], lat[k], lon[k], h[k], meas[k], np.tile(sig, (int(k.sum()), 1)),
                        true_m[k], lat_t[k], lon_t[k], h_t[k], err[k], noise_mv[k], params)
