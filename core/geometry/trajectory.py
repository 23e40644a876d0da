"""Navigation solution of the IMU centre and its interpolation (docs/formats.md, section 5).

Positions are interpolated in the Cartesian m frame by cubic Hermite polynomials using
the velocities; attitudes by slerp of R_b^m (m is Earth-fixed, so this is the rotation
the body actually performed between samples), then R_b^n = R_n^m(t)^T R_b^m(t).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import matrix_to_quaternion, matrix_to_rph, quaternion_to_matrix, rph_to_matrix, slerp


@dataclass
class Trajectory:
    """Time-tagged navigation states. lat, lon, roll/pitch/heading (rph) in radians,
    h ellipsoidal (m), v_ned (N,3) m/s; ``sigmas`` maps documented column names
    (sigma_lat...) to arrays in SI units (m, m/s, rad)."""

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    v_ned: np.ndarray
    rph: np.ndarray
    sigmas: dict = field(default_factory=dict)

    def __post_init__(self):
        self.time = np.asarray(self.time, float)
        self.lat = np.asarray(self.lat, float)
        self.lon = np.asarray(self.lon, float)
        self.h = np.asarray(self.h, float)
        self.v_ned = np.asarray(self.v_ned, float).reshape(-1, 3)
        self.rph = np.asarray(self.rph, float).reshape(-1, 3)
        n = self.time.size
        for name in ("lat", "lon", "h", "v_ned", "rph"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"trajectory field {name} has {len(getattr(self, name))} rows, time has {n}")
        if n < 2:
            raise ValueError("a trajectory needs at least two records")
        if np.any(np.diff(self.time) <= 0):
            i = int(np.argmax(np.diff(self.time) <= 0))
            raise ValueError(f"trajectory times must increase strictly (record {i + 1}: "
                             f"{self.time[i + 1]!r} after {self.time[i]!r})")

    def __len__(self):
        return self.time.size

    def subset(self, mask) -> "Trajectory":
        return Trajectory(self.time[mask], self.lat[mask], self.lon[mask], self.h[mask],
                          self.v_ned[mask], self.rph[mask],
                          {k: np.asarray(v)[mask] for k, v in self.sigmas.items()})

    def between(self, t0, t1) -> "Trajectory":
        """The records that interpolate every time in [t0, t1] (GPS s): those inside
        and the neighbour on each side, so interpolation there is unchanged."""
        i0 = max(int(np.searchsorted(self.time, t0, side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(self.time, t1, side="left")) + 1, self.time.size)
        if i0 == 0 and i1 == self.time.size:
            return self
        return self.subset(slice(i0, max(i1, i0 + 2)))


@dataclass
class TrajectorySample:
    """State at requested times: pos_m, v_m (N,3) in m; lat, lon, h; R_b_n (N,3,3),
    rph (N,3); ``inside``: the time lies within the trajectory (else clamped)."""

    time: np.ndarray
    pos_m: np.ndarray
    v_m: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    R_b_n: np.ndarray
    R_n_m: np.ndarray
    inside: np.ndarray

    @property
    def rph(self):
        return np.stack(matrix_to_rph(self.R_b_n), axis=-1)


class TrajectoryInterpolator:
    """Evaluate a :class:`Trajectory` at arbitrary times in the m frame of ``frame``."""

    def __init__(self, trajectory: Trajectory, frame):
        self.trajectory = trajectory
        self.frame = frame
        tr = trajectory
        self.time = tr.time
        self.pos_m = frame.geodetic_to_m(tr.lat, tr.lon, tr.h)
        R_n_m = frame.R_n_m(tr.lat, tr.lon)
        self.v_m = np.einsum("nij,nj->ni", R_n_m, tr.v_ned)
        self.q_b_m = matrix_to_quaternion(R_n_m @ rph_to_matrix(tr.rph[:, 0], tr.rph[:, 1], tr.rph[:, 2]))

    @property
    def t_start(self):
        return float(self.time[0])

    @property
    def t_end(self):
        return float(self.time[-1])

    def at(self, t) -> TrajectorySample:
        t = np.atleast_1d(np.asarray(t, float))
        inside = (t >= self.time[0]) & (t <= self.time[-1])
        tc = np.clip(t, self.time[0], self.time[-1])
        i = np.clip(np.searchsorted(self.time, tc, side="right") - 1, 0, self.time.size - 2)
        h = self.time[i + 1] - self.time[i]
        u = (tc - self.time[i]) / h
        # cubic Hermite basis (value and derivative) on [t_i, t_i+1]
        u2, u3 = u * u, u * u * u
        h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
        d00, d10, d01, d11 = (6 * u2 - 6 * u) / h, 3 * u2 - 4 * u + 1, (-6 * u2 + 6 * u) / h, 3 * u2 - 2 * u
        p0, p1, v0, v1 = self.pos_m[i], self.pos_m[i + 1], self.v_m[i], self.v_m[i + 1]
        hc = h[:, None]
        pos = h00[:, None] * p0 + (h10[:, None] * hc) * v0 + h01[:, None] * p1 + (h11[:, None] * hc) * v1
        vel = d00[:, None] * p0 + d10[:, None] * v0 + d01[:, None] * p1 + d11[:, None] * v1
        R_b_m = quaternion_to_matrix(slerp(self.q_b_m[i], self.q_b_m[i + 1], u))
        lat, lon, hgt = self.frame.m_to_geodetic(pos)
        R_n_m = self.frame.R_n_m(lat, lon)
        R_b_n = np.swapaxes(R_n_m, -1, -2) @ R_b_m
        return TrajectorySample(t, pos, vel, lat, lon, hgt, R_b_n, R_n_m, inside)
