"""True (simulated) flights: smooth analytic trajectories with exact derivatives.

A :class:`TrueFlight` gives, at any time, the position, velocity and acceleration of the
IMU centre and the body attitude with its angular rate and acceleration, all from
closed-form functions (straight lines plus sums of sinusoids), so that the IMU synthesis
(:mod:`.imu`) can derive specific force and angular rate *exactly*.

Frames (docs/formats.md, section 1): the motion is defined in the Earth-fixed Cartesian frame m
(ENU tangent plane of ``frame``). Because m is Earth-fixed and Cartesian,
``r_e = m_to_ecef(r_m)``, ``v_e = R_m^e v_m``, ``a_e = R_m^e a_m`` hold rigorously.
The attitude is built from Euler angles (roll phi, pitch theta, yaw psi) relative to the
fixed axes of m turned to North-East-Down (frame m'):

    R_b^m = T Rz(psi) Ry(theta) Rx(phi),   T = [[0,1,0],[1,0,0],[0,0,-1]] (NED -> ENU)

and the body rate relative to m (= relative to e, m being Earth-fixed) follows exactly
from the Euler-angle rates (ZYX sequence; e.g. Titterton & Weston 2004, ch. 3):

    omega_eb^b = [phi' - psi' sin(theta),
                  theta' cos(phi) + psi' sin(phi) cos(theta),
                  -theta' sin(phi) + psi' cos(phi) cos(theta)]

The stored navigation solution (:meth:`TrueFlight.trajectory`) gives roll, pitch and
heading relative to the local level frame n at the current position, obtained
rigorously as R_b^n = (R_n^m)^T R_b^m; they differ from (phi, theta, psi) by the
meridian convergence and deflection of the normal (about 1.6e-7 rad per metre from the
origin).

Nominal height: the line is flown at constant *ellipsoidal* height ``height_m`` (the
tangent plane falls away by d^2 / 2R, 7.8 m at 10 km); the m-frame up coordinate of the
nominal line is a degree-8 polynomial in the along-track distance fitted to that height
(residual reported in ``height_fit_residual_m``, sub-micrometre), and the truth is the
polynomial itself, so derivatives stay analytic.

Lead-in / lead-out turns (optional, ``straight_line_flight(..., lead_turn_deg=180)``): a
coordinated turn onto the line and off it, bank and turn rate tied by
tan(bank) = V chi' / g (e.g. Stevens & Lewis, Aircraft Control and Simulation, 2003,
sec. 2.6, the coordinated level turn); the track direction chi is analytic (smooth C^4
roll-in, :class:`TurnRate`), the horizontal position its exact integral by Gauss-Legendre
quadrature (:class:`CoordinatedTurnPath`), the nominal height a 2-D polynomial of the
horizontal position.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.polynomial import Polynomial

from ..geodesy.local_frame import LocalFrame
from ..geometry.rotations import compose, matrix_to_rph, rx, ry, rz
from ..geometry.trajectory import Trajectory

ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


# --------------------------------------------------------------------------- signals
class SineSum:
    """x(tau) = sum_j A_j sin(w_j tau + p_j): value and exact derivatives of any order."""

    def __init__(self, amplitude=(), omega=(), phase=()):
        self.amplitude = np.asarray(amplitude, float).ravel()
        self.omega = np.asarray(omega, float).ravel()
        self.phase = np.asarray(phase, float).ravel()
        if not (self.amplitude.size == self.omega.size == self.phase.size):
            raise ValueError("SineSum: amplitude, omega and phase must have the same length")

    def __call__(self, tau, order=0):
        """d^order x / d tau^order at tau (array)."""
        tau = np.asarray(tau, float)
        if self.amplitude.size == 0:
            return np.zeros_like(tau)
        arg = tau[..., None] * self.omega + self.phase + order * (np.pi / 2)
        return np.einsum("...k,k->...", np.sin(arg), self.amplitude * self.omega ** order)

    def rms(self):
        return float(np.sqrt(0.5 * np.sum(self.amplitude ** 2)))

    def __add__(self, other):
        return SineSum(np.concatenate([self.amplitude, other.amplitude]),
                       np.concatenate([self.omega, other.omega]), np.concatenate([self.phase, other.phase]))

    @classmethod
    def random_spectrum(cls, rng, rms, f_min_hz, f_max_hz, n, slope=2.0):
        """n sinusoids, frequencies log-spaced over [f_min, f_max] (jittered), amplitudes
        falling as f^-slope, random phases, scaled to the given rms. rms = 0 -> empty."""
        if rms == 0 or n == 0:
            rng.random(2 * n)          # keep the stream aligned whatever the amplitude
            return cls()
        if not (0 < f_min_hz <= f_max_hz):
            raise ValueError(f"bad frequency band [{f_min_hz}, {f_max_hz}] Hz")
        edges = np.geomspace(f_min_hz, f_max_hz, n + 1)
        u = rng.random(n)
        f = edges[:-1] * (edges[1:] / edges[:-1]) ** u
        phase = rng.random(n) * 2 * np.pi
        a = f ** (-slope)
        a *= rms / np.sqrt(0.5 * np.sum(a ** 2))
        return cls(a, 2 * np.pi * f, phase)


class SineBank:
    """Several :class:`SineSum` signals evaluated together: one sin and one cos per
    component, then value, first and second derivative of every signal (the costly part
    of a flight evaluation). Component-major layout keeps every signal's rows contiguous."""

    def __init__(self, sums):
        self.n = len(sums)
        self.omega = np.concatenate([s.omega for s in sums] + [np.zeros(0)])
        self.phase = np.concatenate([s.phase for s in sums] + [np.zeros(0)])
        self.slices, self.coef = [], []
        i = 0
        for s in sums:
            k = s.amplitude.size
            self.slices.append(slice(i, i + k))
            self.coef.append((s.amplitude, s.amplitude * s.omega, -s.amplitude * s.omega ** 2))
            i += k

    def __call__(self, tau):
        """(value, d/dtau, d2/dtau2), each (N, n_signals)."""
        tau = np.asarray(tau, float).ravel()
        out = np.zeros((3, tau.size, self.n))
        if self.omega.size:
            arg = self.omega[:, None] * tau[None, :] + self.phase[:, None]
            sn, cs = np.sin(arg), np.cos(arg)
            for j, (sl, (c0, c1, c2)) in enumerate(zip(self.slices, self.coef)):
                if c0.size:           # einsum, not BLAS: bitwise reproducible
                    out[0, :, j] = np.einsum("k,kn->n", c0, sn[sl])
                    out[1, :, j] = np.einsum("k,kn->n", c1, cs[sl])
                    out[2, :, j] = np.einsum("k,kn->n", c2, sn[sl])
        return out[0], out[1], out[2]


class Bump:
    """Smooth single excursion: A g(u), u = (tau - centre)/duration + 1/2 in [0, 1].

    ``shape="swing"``: g = sin(2 pi u) sin^4(pi u) normalized to a peak of 1 (a + then -
    excursion, back to zero), vanishing with its first four derivatives at the ends (C^4);
    ``shape="hold"``: g = sin^6(pi u) (one-sided, C^5). Angular rates and accelerations
    therefore stay continuous. Zero outside [0, 1].
    """

    # Fourier sine/cosine coefficients of g over u (exact trigonometric expansions)
    _SWING = ((2.5 / 8, 1, 0.0), (-2.0 / 8, 2, 0.0), (0.5 / 8, 3, 0.0))       # sin terms
    _HOLD = ((10 / 32, 0, 1.0), (-15 / 32, 1, 1.0), (6 / 32, 2, 1.0), (-1 / 32, 3, 1.0))  # cos

    def __init__(self, amplitude, centre, duration, shape="swing"):
        if duration <= 0:
            raise ValueError("manoeuvre duration must be positive")
        if shape not in ("swing", "hold"):
            raise ValueError(f"unknown manoeuvre shape {shape!r} (swing, hold)")
        self.amplitude, self.centre, self.duration, self.shape = float(amplitude), float(centre), float(duration), shape
        terms = self._SWING if shape == "swing" else self._HOLD
        self._terms = terms
        uu = np.linspace(0, 1, 20001)
        self._norm = 1.0 / np.max(np.abs(self._g(uu, 0)))

    def _g(self, u, order):
        out = np.zeros_like(u)
        for c, j, is_cos in self._terms:
            w = 2 * np.pi * j
            if j == 0:
                if order == 0:
                    out = out + c
                continue
            shift = (np.pi / 2 if is_cos else 0.0) + order * np.pi / 2
            out = out + c * w ** order * np.sin(w * u + shift)
        return out

    def __call__(self, tau, order=0):
        tau = np.asarray(tau, float)
        u = (tau - self.centre) / self.duration + 0.5
        inside = (u > 0) & (u < 1)
        val = self._g(np.where(inside, u, 0.0), order) * self._norm * self.amplitude / self.duration ** order
        return np.where(inside, val, 0.0)


# --------------------------------------------------------------------------- turns
def _ramp(u, order):
    """Smooth step w(u) from 0 to 1 over u in [0, 1], its integral and derivatives:
    w' = sin^4(pi u) / (3/8), so w' and its first three derivatives vanish at both ends
    (w is C^4 against the constants it joins). order -1: integral of w from 0; 0: w;
    1, 2: derivatives with respect to u."""
    tp = 2 * np.pi * u
    if order == -1:
        return (0.5 * u ** 2 + (np.cos(tp) - 1) / (3 * np.pi ** 2)
                - (np.cos(2 * tp) - 1) / (48 * np.pi ** 2))
    if order == 0:
        return u - 2 / (3 * np.pi) * np.sin(tp) + np.sin(2 * tp) / (12 * np.pi)
    if order == 1:
        return 8.0 / 3.0 * np.sin(np.pi * u) ** 4
    if order == 2:
        return 32.0 * np.pi / 3.0 * np.sin(np.pi * u) ** 3 * np.cos(np.pi * u)
    raise ValueError(f"ramp order {order} not available")


class TurnRate:
    """Normalized turn-rate profile of one turn: W(tau) rises smoothly from 0 to 1 over
    ``roll_s`` (roll-in, :func:`_ramp`), holds 1 for ``hold_s``, falls back to 0 over
    ``roll_s`` (roll-out), starting at ``t_start`` (s, flight-relative time).
    ``__call__(tau, order)`` gives G = integral of W from -inf (order -1), W (0) and its
    first two derivatives (1, 2); G ends at ``area`` = roll_s + hold_s."""

    def __init__(self, t_start, roll_s, hold_s):
        if roll_s <= 0 or hold_s < 0:
            raise ValueError(f"turn: roll-in time must be > 0 and hold >= 0 (got {roll_s}, {hold_s})")
        self.t_start, self.roll_s, self.hold_s = float(t_start), float(roll_s), float(hold_s)
        self.t_end = self.t_start + 2 * self.roll_s + self.hold_s
        self.area = self.roll_s + self.hold_s

    def knots(self):
        a, r, h = self.t_start, self.roll_s, self.hold_s
        return [a, a + r, a + r + h, a + 2 * r + h]

    def __call__(self, tau, order):
        tau = np.asarray(tau, float)
        r, h = self.roll_s, self.hold_s
        x = tau - self.t_start
        up = (x > 0) & (x < r)
        hold = (x >= r) & (x <= r + h)
        down = (x > r + h) & (x < 2 * r + h)
        u1 = np.clip(x / r, 0.0, 1.0)
        u2 = np.clip((x - r - h) / r, 0.0, 1.0)
        out = np.zeros_like(x)
        if order == -1:
            out = np.where(up, r * _ramp(u1, -1), out)
            out = np.where(hold, 0.5 * r + (x - r), out)
            out = np.where(down, 0.5 * r + h + r * (u2 - _ramp(u2, -1)), out)
            return np.where(x >= 2 * r + h, self.area, out)
        if order == 0:
            out = np.where(up, _ramp(u1, 0), out)
            out = np.where(hold, 1.0, out)
            return np.where(down, 1.0 - _ramp(u2, 0), out)
        sc = r ** -order
        out = np.where(up, _ramp(u1, order) * sc, out)
        return np.where(down, -_ramp(u2, order) * sc, out)


class CoordinatedTurnPath:
    """Horizontal nominal path of a line flown with coordinated turns before and/or after
    it, at constant ground speed V (m frame, east/north).

    Track direction (rad, clockwise from the m north axis; tau relative to the start of
    the imaged line): chi(tau) = chi_line + side r_max (G_out(tau) - (A_in - G_in(tau))),
    with :class:`TurnRate` profiles G and r_max = g tan(bank) / V, so that the bank of a
    coordinated turn, tan(phi) = V chi' / g (no lateral specific force in still air),
    reaches ``bank`` on the constant-rate part. Position:
    P(tau) = p0 + integral_0^tau V (sin chi, cos chi) dtau', by 16-point Gauss-Legendre
    quadrature on pieces of <= 2 s between precomputed knots (the integrand is analytic
    on every piece: rounding-level error); velocity V (sin chi, cos chi) and acceleration
    V chi' (cos chi, -sin chi) are exact.
    """

    GL_X, GL_W = np.polynomial.legendre.leggauss(16)

    def __init__(self, p0_en, chi_line, speed, turns, side, g, tau_lo, tau_hi):
        self.p0 = np.asarray(p0_en, float)[:2]
        self.chi_line, self.V, self.side, self.g = float(chi_line), float(speed), float(side), float(g)
        self.turns = list(turns)               # [(TurnRate, r_max, is_lead_in)]
        self.offset = sum(r * tr.area for tr, r, lead_in in self.turns if lead_in)
        brk = sorted({0.0, float(tau_lo), float(tau_hi), *[k for tr, _, _ in self.turns for k in tr.knots()]})
        knots = [brk[0]]
        for a, b in zip(brk[:-1], brk[1:]):
            m = max(1, int(np.ceil((b - a) / 2.0)))
            knots.extend(np.linspace(a, b, m + 1)[1:].tolist())
        self.knots = np.array(knots)
        i0 = int(np.argmin(np.abs(self.knots)))
        self.knots[i0] = 0.0
        seg = self._integral(self.knots[:-1], self.knots[1:])
        P = np.zeros((self.knots.size, 2))
        P[i0 + 1:] = np.cumsum(seg[i0:], axis=0)
        P[:i0] = -np.cumsum(seg[:i0][::-1], axis=0)[::-1]
        self.P_knots = P + self.p0

    def chi(self, tau, order=0):
        """d^order chi / dtau^order (rad, rad/s^order), order 0..3."""
        tau = np.asarray(tau, float)
        out = np.full(tau.shape, self.chi_line - self.side * self.offset) if order == 0 else np.zeros(tau.shape)
        for tr, r, _ in self.turns:
            out = out + self.side * r * tr(tau, order - 1)
        return out

    def _integral(self, a, b):
        """integral_a^b V (sin chi, cos chi) dtau (N,2); [a, b] inside one analytic piece."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        half = 0.5 * (b - a)
        tt = 0.5 * (a + b)[:, None] + half[:, None] * self.GL_X[None, :]
        c = self.chi(tt)
        return self.V * half[:, None] * np.stack([np.sin(c) @ self.GL_W, np.cos(c) @ self.GL_W], axis=-1)

    def position(self, tau):
        """P(tau) (N,2) m: east, north."""
        tau = np.atleast_1d(np.asarray(tau, float))
        k = np.clip(np.searchsorted(self.knots, tau, side="right") - 1, 0, self.knots.size - 2)
        return self.P_knots[k] + self._integral(self.knots[k], tau)

    def bank(self, tau):
        """Coordinated-turn bank phi = atan(V chi' / g) (rad) and its first two time
        derivatives."""
        c1, c2, c3 = self.chi(tau, 1), self.chi(tau, 2), self.chi(tau, 3)
        k = self.V * c1 / self.g
        k1, k2 = self.V * c2 / self.g, self.V * c3 / self.g
        d = 1.0 + k * k
        return np.arctan(k), k1 / d, k2 / d - 2.0 * k * k1 ** 2 / d ** 2


# --------------------------------------------------------------------------- parameters
@dataclass
class Turbulence:
    """Aircraft motion about the nominal line, deterministic from the flight's seed.

    Attitude oscillations (deg, rms of sums of ``n_components`` sinusoids over
    ``f_min_hz``..``f_max_hz``, amplitudes falling as f^-2 so that rates stay moderate:
    1.5 deg rms roll gives 1.2-1.6 deg/s rms roll rate; 0.5 deg pitch 0.4-0.6 deg/s,
    well below V/H = 2 deg/s at 70 m/s and 2000 m). Position wander (m, rms) over the slow
    band ``wander_f_min_hz``..``wander_f_max_hz``, plus gusts: a 0.1-2 Hz position
    component whose *acceleration* rms is ``gust_m_s2`` (vertical; half of it lateral
    and along track). ``crab_deg``: constant heading offset (wind correction).
    """

    roll_deg: float = 1.5
    pitch_deg: float = 0.5
    yaw_deg: float = 1.0
    wander_m: float = 3.0
    vertical_m: float = 1.5
    crab_deg: float = 3.0
    along_m: float = 1.0
    gust_m_s2: float = 0.2
    pitch_offset_deg: float = 0.0
    f_min_hz: float = 0.1
    f_max_hz: float = 2.0
    wander_f_min_hz: float = 0.005
    wander_f_max_hz: float = 0.1
    n_components: int = 8

    def __post_init__(self):
        for name in ("roll_deg", "pitch_deg", "yaw_deg", "wander_m", "vertical_m", "along_m", "gust_m_s2"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"Turbulence.{name} must be finite and >= 0, got {v!r}")
        if not (0 < self.f_min_hz <= self.f_max_hz and 0 < self.wander_f_min_hz <= self.wander_f_max_hz):
            raise ValueError("Turbulence frequency bands must satisfy 0 < f_min <= f_max")
        if int(self.n_components) != self.n_components or self.n_components < 0:
            raise ValueError(f"Turbulence.n_components must be a non-negative integer, got {self.n_components!r}")

    @classmethod
    def none(cls) -> "Turbulence":
        """No disturbance at all: straight, level, constant-speed flight along the line."""
        return cls(roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0, wander_m=0.0, vertical_m=0.0,
                   crab_deg=0.0, along_m=0.0, gust_m_s2=0.0)

    def to_dict(self):
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class Manoeuvre:
    """Attitude excursion inside the line (boresight separability in blocks, docs/formats.md, section 3).

    ``axis``: "roll" | "pitch" | "yaw"; ``amplitude_deg``: peak; ``duration_s``;
    ``centre_s``: time of its centre relative to the start of the imaged line (None:
    the middle of the line); ``shape``: "swing" (+A then -A) or "hold" (one-sided).
    """

    axis: str = "roll"
    amplitude_deg: float = 10.0
    duration_s: float = 20.0
    centre_s: float | None = None
    shape: str = "swing"

    def __post_init__(self):
        if self.axis not in ("roll", "pitch", "yaw"):
            raise ValueError(f"manoeuvre axis must be roll, pitch or yaw, got {self.axis!r}")


@dataclass
class FlightState:
    """True state of the IMU centre at times ``time`` (GPS s).

    e frame (ECEF, m): ``pos_e``, ``vel_e``, ``acc_e`` (second time derivative in e),
    ``R_b_e`` (N,3,3) body FRD -> e. ``omega_eb_b``, ``omega_dot_eb_b`` (N,3): body rate
    relative to the Earth in b (rad/s) and its time derivative (rad/s^2). m frame:
    ``pos_m``, ``vel_m``, ``acc_m``, ``R_b_m``; geodetic ``lat``, ``lon`` (rad), ``h`` (m);
    ``euler`` (N,3): (phi, theta, psi) relative to the NED-turned axes of m (rad).
    """

    time: np.ndarray
    pos_e: np.ndarray
    vel_e: np.ndarray
    acc_e: np.ndarray
    R_b_e: np.ndarray
    omega_eb_b: np.ndarray
    omega_dot_eb_b: np.ndarray
    pos_m: np.ndarray
    vel_m: np.ndarray
    acc_m: np.ndarray
    R_b_m: np.ndarray
    euler: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray


def euler_rates_to_body_rate(angles, rates, accels=None):
    """Body rate (N,3) and, with ``accels``, its derivative, of the ZYX Euler angles
    (phi, theta, psi) with first and second time derivatives (each (N,3), rad, rad/s,
    rad/s^2). Returns (omega, omega_dot or None)."""
    phi, th, _ = np.moveaxis(np.asarray(angles, float), -1, 0)
    dphi, dth, dpsi = np.moveaxis(np.asarray(rates, float), -1, 0)
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    w = np.stack([dphi - dpsi * st,
                  dth * cf + dpsi * sf * ct,
                  -dth * sf + dpsi * cf * ct], axis=-1)
    if accels is None:
        return w, None
    ddphi, ddth, ddpsi = np.moveaxis(np.asarray(accels, float), -1, 0)
    wd = np.stack([ddphi - ddpsi * st - dpsi * ct * dth,
                   ddth * cf - dth * sf * dphi + ddpsi * sf * ct + dpsi * (cf * dphi * ct - sf * st * dth),
                   -ddth * sf - dth * cf * dphi + ddpsi * cf * ct
                   + dpsi * (-sf * dphi * ct - cf * st * dth)], axis=-1)
    return w, wd


# --------------------------------------------------------------------------- flights
class TrueFlight:
    """Analytic true flight of the IMU centre over [t_start, t_end] (GPS s).

    ``kinematics(tau)`` (tau = t - t_ref, 1-D) returns m-frame position, velocity,
    acceleration and the Euler angles (phi, theta, psi) with their first and second
    derivatives, each (N,3); :func:`straight_line_flight` builds one. ``t_line_start``,
    ``t_line_end``: the imaged part; ``metadata``: the generating parameters (JSON-able).
    """

    BLOCK = 8192

    def __init__(self, frame: LocalFrame, t_start, t_end, t_ref, kinematics, metadata=None,
                 t_line_start=None, t_line_end=None):
        if not t_end > t_start:
            raise ValueError(f"flight must end after it starts ({t_start} .. {t_end})")
        self.frame = frame
        self.t_start, self.t_end, self.t_ref = float(t_start), float(t_end), float(t_ref)
        # the imaged part of the line (default: all of it)
        self.t_line_start = self.t_start if t_line_start is None else float(t_line_start)
        self.t_line_end = self.t_end if t_line_end is None else float(t_line_end)
        self._kinematics = kinematics
        self.metadata = dict(metadata or {})

    @property
    def duration(self):
        return self.t_end - self.t_start

    def kinematics_m(self, t, relative=False):
        """(pos_m, vel_m, acc_m, euler, euler_rate, euler_acc), each (N,3), at times t
        (absolute GPS s, or relative to ``t_ref`` when ``relative``)."""
        t = np.atleast_1d(np.asarray(t, float))
        tau = (t if relative else t - self.t_ref).ravel()
        if tau.size <= self.BLOCK:
            return self._kinematics(tau)
        # cache-sized blocks: the sinusoid tables of a large block cost more than its sin()
        parts = [self._kinematics(tau[i:i + self.BLOCK]) for i in range(0, tau.size, self.BLOCK)]
        return tuple(np.concatenate(p) for p in zip(*parts))

    def state(self, t, relative=False, geodetic=True) -> FlightState:
        """True state at times t (see :class:`FlightState`). Times outside
        [t_start, t_end] are allowed (the analytic functions continue) but flagged by
        :meth:`check_times` in the synthesis functions."""
        t = np.atleast_1d(np.asarray(t, float)).ravel()
        p, v, a, ang, dang, ddang = self.kinematics_m(t, relative)
        R_b_m = compose(ENU_FROM_NED, rz(ang[:, 2]), ry(ang[:, 1]), rx(ang[:, 0]))
        w, wd = euler_rates_to_body_rate(ang, dang, ddang)
        R_m_e = self.frame.R_e_m.T
        pos_e = self.frame.m_to_ecef(p)
        if geodetic:
            lat, lon, h = self.frame.m_to_geodetic(p)
        else:
            lat = lon = h = None
        time = t + self.t_ref if relative else t
        return FlightState(time, pos_e, np.einsum("ij,nj->ni", R_m_e, v), np.einsum("ij,nj->ni", R_m_e, a),
                           compose(R_m_e, R_b_m), w, wd,
                           p, v, a, R_b_m, ang, lat, lon, h)

    def pose_m(self, t):
        """(pos_m (N,3), R_b_m (N,3,3)) at times t: the cheap subset for imaging."""
        t = np.atleast_1d(np.asarray(t, float))
        p, _, _, ang, _, _ = self.kinematics_m(t)
        return p, compose(ENU_FROM_NED, rz(ang[:, 2]), ry(ang[:, 1]), rx(ang[:, 0]))

    def trajectory(self, times=None, rate_hz=200.0) -> Trajectory:
        """True navigation solution of the IMU centre (documented trajectory.csv content):
        lat, lon, h, v_ned and roll/pitch/heading relative to n at the current position
        (R_b^n = (R_n^m)^T R_b^m, rigorous). Default times: t_start..t_end at rate_hz."""
        if times is None:
            times = self.epochs(rate_hz)
        times = np.atleast_1d(np.asarray(times, float))
        cols = np.empty((times.size, 9))       # lat, lon, h, v_ned, rph; blocks bound memory
        for a in range(0, times.size, 4 * self.BLOCK):
            st = self.state(times[a:a + 4 * self.BLOCK])
            R_m_n = np.swapaxes(self.frame.R_n_m(st.lat, st.lon), -1, -2)
            cols[a:a + st.time.size, :3] = np.column_stack([st.lat, st.lon, st.h])
            cols[a:a + st.time.size, 3:6] = np.einsum("nij,nj->ni", R_m_n, st.vel_m)
            cols[a:a + st.time.size, 6:] = np.column_stack(matrix_to_rph(compose(R_m_n, st.R_b_m)))
        return Trajectory(times, cols[:, 0], cols[:, 1], cols[:, 2], cols[:, 3:6], cols[:, 6:])

    def epochs(self, rate_hz, t_start=None, t_end=None):
        """Times k / rate_hz (integer multiples, as receivers and IMUs tag them) within
        [t_start, t_end] (default the whole flight)."""
        if rate_hz <= 0:
            raise ValueError(f"rate must be positive, got {rate_hz}")
        a = self.t_start if t_start is None else float(t_start)
        b = self.t_end if t_end is None else float(t_end)
        self.check_times(a, b)
        k0 = int(np.ceil(a * rate_hz - 1e-6))
        k1 = int(np.floor(b * rate_hz + 1e-6))
        if k1 - k0 < 1:
            raise ValueError(f"interval {a}..{b} holds fewer than two epochs at {rate_hz} Hz")
        return np.arange(k0, k1 + 1) / rate_hz

    def check_times(self, a, b):
        if a < self.t_start - 1e-9 or b > self.t_end + 1e-9 or not b > a:
            raise ValueError(f"time interval {a}..{b} outside the flight {self.t_start}..{self.t_end}")


def _as_manoeuvre(m):
    if m is None or isinstance(m, Manoeuvre):
        return m
    if isinstance(m, (int, float)):
        return Manoeuvre("roll", float(m))
    if isinstance(m, dict):
        return Manoeuvre(**m)
    return Manoeuvre(*m)


def straight_line_flight(frame: LocalFrame, start_en_m, heading_deg, length_m, height_m, speed_m_s,
                         turbulence: Turbulence | None = None, seed=0, t0=302400.0, lead_s=20.0,
                         roll_manoeuvre=None, manoeuvres=(), lead_turn_deg=0.0, lead_out_turn_deg=None,
                         turn_bank_deg=25.0, turn_roll_s=8.0, run_in_s=20.0, turn_side=1) -> TrueFlight:
    """A straight flight line with realistic motion (see :class:`Turbulence`).

    The imaged part starts at the m-frame horizontal position ``start_en_m`` (east,
    north) at time ``t0 + lead_s`` and runs ``length_m`` along ``heading_deg`` (direction
    of the line in m, clockwise from the m frame's north axis; true north at the line
    differs by the meridian convergence) at ``speed_m_s``; ``lead_s`` of the same
    straight flight precede and follow it (alignment, filter convergence). The flight
    record spans [t0, t0 + 2 lead_s + length_m / speed_m_s]. ``height_m``: nominal
    ellipsoidal height. ``roll_manoeuvre``: a :class:`Manoeuvre`, a peak roll in deg
    (a +A/-A swing of 20 s in the middle of the line) or None; ``manoeuvres``: more.
    Deterministic for a given ``seed`` (numpy default_rng).

    Lead-in / lead-out turns (a real mission turns onto every line; the turns make the
    heading of a GPS/INS observable): ``lead_turn_deg`` > 0 adds a coordinated turn of
    that angle onto the line (e.g. 180: the procedure turn from the previous, reversed
    line), ending ``run_in_s`` of straight flight before the imaged part; after the line
    and the same run-out a turn of ``lead_out_turn_deg`` (None: the same angle, 0: none)
    leaves it, both to the ``turn_side`` (+1 right, -1 left: racetrack). Bank
    ``turn_bank_deg`` on the constant-rate part with tan(bank) = V chi' / g (coordinated:
    g normal gravity at the line; 25 deg at 70 m/s is 3.7 deg/s, a 180 deg turn of
    radius 1.07 km and 56 s); roll-in and roll-out take ``turn_roll_s`` each (smooth, see
    :class:`TurnRate`; peak roll rate 2.7 bank / turn_roll_s). The record then spans
    ``lead_s`` straight, the turn, the run-in, the line, the run-out, the turn and
    ``lead_s`` straight; ``t0`` is its start. With turns the turbulence's wander and gusts
    act along and across the local track, the crab angle follows a crosswind
    perpendicular to the line (crab_deg cos(chi - chi_line): reversed on the reciprocal
    track) and the nominal height is a 2-D polynomial of the horizontal position fitted
    to the constant ellipsoidal height. ``lead_turn_deg=0`` (default): the straight
    flight above, unchanged.
    """
    if speed_m_s <= 0 or length_m <= 0 or lead_s < 0:
        raise ValueError("speed and length must be positive and lead_s non-negative")
    turn_in = float(lead_turn_deg or 0.0)
    turn_out = turn_in if lead_out_turn_deg is None else float(lead_out_turn_deg)
    if turn_in < 0 or turn_out < 0 or not (np.isfinite(turn_in) and np.isfinite(turn_out)):
        raise ValueError(f"turn angles must be finite and >= 0, got {lead_turn_deg!r}, {lead_out_turn_deg!r}")
    turb = Turbulence() if turbulence is None else turbulence
    rng = np.random.default_rng(seed)
    n = int(turb.n_components)
    band = (turb.f_min_hz, turb.f_max_hz)
    wband = (turb.wander_f_min_hz, turb.wander_f_max_hz)
    deg = np.radians
    roll_s = SineSum.random_spectrum(rng, deg(turb.roll_deg), *band, n)
    pitch_s = SineSum.random_spectrum(rng, deg(turb.pitch_deg), *band, n)
    yaw_s = SineSum.random_spectrum(rng, deg(turb.yaw_deg), *band, n)
    cross_s = SineSum.random_spectrum(rng, turb.wander_m, *wband, n)
    along_s = SineSum.random_spectrum(rng, turb.along_m, *wband, n)
    vert_s = SineSum.random_spectrum(rng, turb.vertical_m, *wband, n)
    # gusts: 0.1-2 Hz position terms scaled so that their acceleration rms is gust_m_s2
    gusts = []
    for scale in (0.5, 0.5, 1.0):
        g = SineSum.random_spectrum(rng, 1.0, *band, n, slope=2.0)
        if turb.gust_m_s2 > 0 and g.amplitude.size:
            acc_rms = np.sqrt(0.5 * np.sum((g.amplitude * g.omega ** 2) ** 2))
            g.amplitude *= scale * turb.gust_m_s2 / acc_rms
        else:
            g = SineSum()
        gusts.append(g)
    cross_g, along_g, vert_g = gusts

    line_s = length_m / speed_m_s
    t_line = float(t0) + lead_s
    man = [m for m in [_as_manoeuvre(roll_manoeuvre), *map(_as_manoeuvre, manoeuvres)] if m is not None]
    bumps = {"roll": [], "pitch": [], "yaw": []}
    for m in man:
        centre = 0.5 * line_s if m.centre_s is None else m.centre_s
        bumps[m.axis].append(Bump(deg(m.amplitude_deg), centre, m.duration_s, m.shape))

    hd = deg(heading_deg)
    u_al = np.array([np.sin(hd), np.cos(hd), 0.0])
    u_cr = np.array([np.cos(hd), -np.sin(hd), 0.0])     # right of the heading
    e_up = np.array([0.0, 0.0, 1.0])
    p0 = np.array([float(start_en_m[0]), float(start_en_m[1]), 0.0])
    yaw0 = hd + deg(turb.crab_deg)
    pitch0 = deg(turb.pitch_offset_deg)

    # m-frame up coordinate of the nominal line at constant ellipsoidal height (fit)
    s_lo, s_hi = -speed_m_s * lead_s - 200.0, length_m + speed_m_s * lead_s + 200.0
    s_fit = np.linspace(s_lo, s_hi, 401)
    xy = p0 + s_fit[:, None] * u_al
    z = np.full(s_fit.size, float(height_m) - frame.h0)
    for _ in range(6):
        _, _, hh = frame.m_to_geodetic(np.column_stack([xy[:, 0], xy[:, 1], z]))
        z = z + (height_m - hh)
    zpoly = Polynomial.fit(s_fit, z, 8)
    _, _, hh = frame.m_to_geodetic(np.column_stack([xy[:, 0], xy[:, 1], zpoly(s_fit)]))
    fit_res = float(np.max(np.abs(hh - height_m)))
    dz, ddz = zpoly.deriv(1), zpoly.deriv(2)

    bank = SineBank([roll_s, pitch_s, yaw_s, cross_s + cross_g, along_s + along_g, vert_s + vert_g])
    if turn_in > 0 or turn_out > 0:
        return _turning_line_flight(frame, p0, hd, length_m, height_m, speed_m_s, turb, seed, float(t0), lead_s,
                                    man, bumps, bank, pitch0, turn_in, turn_out, turn_bank_deg, turn_roll_s,
                                    run_in_s, turn_side)

    def kinematics(tau):
        x0, x1, x2 = bank(tau)
        c, dc, ddc = x0[:, 3], x1[:, 3], x2[:, 3]
        s = speed_m_s * tau + x0[:, 4]
        ds = speed_m_s + x1[:, 4]
        dds = x2[:, 4]
        w, dw, ddw = x0[:, 5], x1[:, 5], x2[:, 5]
        zn, dzn, ddzn = zpoly(s), dz(s), ddz(s)
        pos = p0 + s[:, None] * u_al + c[:, None] * u_cr + (zn + w)[:, None] * e_up
        vel = ds[:, None] * u_al + dc[:, None] * u_cr + (dzn * ds + dw)[:, None] * e_up
        acc = dds[:, None] * u_al + ddc[:, None] * u_cr + (ddzn * ds ** 2 + dzn * dds + ddw)[:, None] * e_up
        ang, dang, ddang = _with_manoeuvres(bumps, tau, x0, x1, x2)
        ang[:, 1] += pitch0
        ang[:, 2] += yaw0
        return pos, vel, acc, ang, dang, ddang

    meta = {"kind": "straight_line", "start_en_m": [float(p0[0]), float(p0[1])],
            "heading_deg": float(heading_deg), "length_m": float(length_m), "height_m": float(height_m),
            "speed_m_s": float(speed_m_s), "seed": seed, "t0": float(t0), "lead_s": float(lead_s),
            "t_line_start": t_line, "t_line_end": t_line + line_s, "turbulence": turb.to_dict(),
            "manoeuvres": [vars(m) for m in man], "height_fit_residual_m": fit_res}
    fl = TrueFlight(frame, t0, t_line + line_s + lead_s, t_line, kinematics, meta, t_line, t_line + line_s)
    fl.height_fit_residual_m = fit_res
    return fl


def quiet_run_in(turbulent: TrueFlight, quiet: TrueFlight, onset_t, ramp_s=5.0) -> TrueFlight:
    """The flight ``quiet`` until ``onset_t - ramp_s`` (GPS s), ``turbulent`` from
    ``onset_t`` on, joined by the smooth step of :func:`_ramp` (w' and its first three
    derivatives vanish at both ends, so the IMU sees no jerk): x = x_q + w (x_t - x_q)
    for the m-frame position and the Euler angles, with x' and x'' by the product rule.
    Both must be the same line (same ``t_ref``, e.g. :func:`straight_line_flight` with
    the same arguments but the turbulence; keep the crab angle: it is the wind). The
    record of an aircraft that flies a calm, aligned run-in into turbulence (issue 15)."""
    if abs(turbulent.t_ref - quiet.t_ref) > 1e-9 or ramp_s <= 0:
        raise ValueError("quiet_run_in: both flights need the same t_ref and ramp_s must be positive")
    t_a = float(onset_t) - float(ramp_s) - turbulent.t_ref

    def kinematics(tau):
        kq, kt = quiet._kinematics(tau), turbulent._kinematics(tau)
        u = np.clip((tau - t_a) / ramp_s, 0.0, 1.0)
        w = _ramp(u, 0)[:, None]
        w1 = (_ramp(u, 1) / ramp_s)[:, None]
        w2 = (_ramp(u, 2) / ramp_s ** 2)[:, None]
        out = []
        for x, dx, ddx in ((0, 1, 2), (3, 4, 5)):
            d0, d1, d2 = kt[x] - kq[x], kt[dx] - kq[dx], kt[ddx] - kq[ddx]
            out += [kq[x] + w * d0, kq[dx] + w * d1 + w1 * d0, kq[ddx] + w * d2 + 2 * w1 * d1 + w2 * d0]
        pos, vel, acc, ang, dang, ddang = out
        return pos, vel, acc, ang, dang, ddang

    meta = dict(turbulent.metadata, quiet_until=float(onset_t) - float(ramp_s), turbulence_from=float(onset_t))
    return TrueFlight(turbulent.frame, turbulent.t_start, turbulent.t_end, turbulent.t_ref, kinematics, meta,
                      turbulent.t_line_start, turbulent.t_line_end)


def _height_surface(frame, xy_lo, xy_hi, height_m, deg=6, n=41):
    """2-D polynomial z(x, y) (m frame up) of the surface of constant ellipsoidal height
    over the box [xy_lo, xy_hi] (fitted on an n x n grid, tensor degree ``deg``, scaled
    coordinates): returns (value, gradient, Hessian) callables and the max fit residual
    in height (m) on a finer grid."""
    from numpy.polynomial import polynomial as P
    c0 = 0.5 * (np.asarray(xy_lo) + np.asarray(xy_hi))
    half = np.maximum(0.5 * (np.asarray(xy_hi) - np.asarray(xy_lo)), 1.0)

    def solve_z(x, y):
        z = np.full(x.size, float(height_m) - frame.h0)
        for _ in range(6):
            _, _, hh = frame.m_to_geodetic(np.column_stack([x, y, z]))
            z = z + (height_m - hh)
        return z

    gx, gy = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    gx, gy = gx.ravel(), gy.ravel()
    z = solve_z(c0[0] + half[0] * gx, c0[1] + half[1] * gy)
    V = P.polyvander2d(gx, gy, [deg, deg])
    coef = np.linalg.lstsq(V, z, rcond=None)[0].reshape(deg + 1, deg + 1)
    cx, cy = P.polyder(coef, 1, axis=0), P.polyder(coef, 1, axis=1)
    cxx, cxy, cyy = P.polyder(cx, 1, axis=0), P.polyder(cx, 1, axis=1), P.polyder(cy, 1, axis=1)

    def uv(x, y):
        return (x - c0[0]) / half[0], (y - c0[1]) / half[1]

    def value(x, y):
        return P.polyval2d(*uv(x, y), coef)

    def grad(x, y):
        u, v = uv(x, y)
        return P.polyval2d(u, v, cx) / half[0], P.polyval2d(u, v, cy) / half[1]

    def hess(x, y):
        u, v = uv(x, y)
        return (P.polyval2d(u, v, cxx) / half[0] ** 2, P.polyval2d(u, v, cxy) / (half[0] * half[1]),
                P.polyval2d(u, v, cyy) / half[1] ** 2)

    fx, fy = np.meshgrid(np.linspace(-1, 1, 2 * n + 3), np.linspace(-1, 1, 2 * n + 3))
    x, y = c0[0] + half[0] * fx.ravel(), c0[1] + half[1] * fy.ravel()
    _, _, hh = frame.m_to_geodetic(np.column_stack([x, y, value(x, y)]))
    return value, grad, hess, float(np.max(np.abs(hh - height_m)))


def _with_manoeuvres(bumps, tau, x0, x1, x2):
    """Euler angles (roll, pitch, yaw) and their first two derivatives (N,3) at the
    times ``tau``: the turbulence's (columns 0-2 of x0, x1, x2) plus every manoeuvre
    bump of each axis."""
    ang, dang, ddang = x0[:, :3].copy(), x1[:, :3].copy(), x2[:, :3].copy()
    for j, axis in enumerate(("roll", "pitch", "yaw")):
        for b in bumps[axis]:
            ang[:, j] += b(tau, 0)
            dang[:, j] += b(tau, 1)
            ddang[:, j] += b(tau, 2)
    return ang, dang, ddang


def _turning_line_flight(frame, p0, hd, length_m, height_m, speed_m_s, turb, seed, t0, lead_s, man, bumps,
                         bank, pitch0, turn_in, turn_out, turn_bank_deg, turn_roll_s, run_in_s, turn_side):
    """:func:`straight_line_flight` with coordinated lead-in / lead-out turns
    (:class:`CoordinatedTurnPath`); same turbulence signals, applied in the track frame."""
    from ..geodesy.gravity import normal_gravity
    if not (0 < turn_bank_deg < 60):
        raise ValueError(f"turn_bank_deg must be in (0, 60) deg, got {turn_bank_deg!r}")
    if turn_roll_s <= 0 or run_in_s < 0:
        raise ValueError("turn_roll_s must be positive and run_in_s non-negative")
    if turn_side not in (1, -1):
        raise ValueError(f"turn_side must be +1 (right) or -1 (left), got {turn_side!r}")
    deg = np.radians
    line_s = length_m / speed_m_s
    g = float(normal_gravity(frame.lat0, height_m))
    r_max = g * np.tan(deg(turn_bank_deg)) / speed_m_s
    turns, lo, hi = [], -run_in_s, line_s + run_in_s
    for angle, lead_in in ((turn_in, True), (turn_out, False)):
        if angle <= 0:
            continue
        hold = deg(angle) / r_max - turn_roll_s
        if hold < 0:
            raise ValueError(f"a {angle} deg turn at {turn_bank_deg} deg bank is shorter than its roll-in and "
                             f"roll-out (turn_roll_s={turn_roll_s}); reduce turn_roll_s")
        dur = 2 * turn_roll_s + hold
        tr = TurnRate(lo - dur if lead_in else hi, turn_roll_s, hold)
        turns.append((tr, r_max, lead_in))
        lo, hi = (lo - dur, hi) if lead_in else (lo, hi + dur)
    tau_start, tau_end = lo - lead_s, hi + lead_s
    path = CoordinatedTurnPath(p0[:2], hd, speed_m_s, turns, turn_side, g, tau_start - 5.0, tau_end + 5.0)
    crab = deg(turb.crab_deg)

    # nominal height surface over the flown area (+ margin for the wander)
    tt = np.linspace(tau_start - 5.0, tau_end + 5.0, 2001)
    pp = path.position(tt)
    zval, zgrad, zhess, fit_res = _height_surface(frame, pp.min(axis=0) - 300.0, pp.max(axis=0) + 300.0, height_m)

    def kinematics(tau):
        x0, x1, x2 = bank(tau)
        c, dc, ddc = x0[:, 3], x1[:, 3], x2[:, 3]
        a, da, dda = x0[:, 4], x1[:, 4], x2[:, 4]
        w, dw, ddw = x0[:, 5], x1[:, 5], x2[:, 5]
        chi, k1, k2 = path.chi(tau, 0), path.chi(tau, 1), path.chi(tau, 2)
        t_ = np.column_stack([np.sin(chi), np.cos(chi)])            # along track
        n_ = np.column_stack([np.cos(chi), -np.sin(chi)])           # right of track
        V = speed_m_s
        ph = path.position(tau) + a[:, None] * t_ + c[:, None] * n_
        # t' = chi' n, n' = -chi' t
        vh = ((V + da - c * k1)[:, None] * t_ + (dc + a * k1)[:, None] * n_)
        ah = ((dda - a * k1 ** 2 - 2 * dc * k1 - c * k2)[:, None] * t_
              + (V * k1 + 2 * da * k1 + a * k2 + ddc - c * k1 ** 2)[:, None] * n_)
        zx, zy = zgrad(ph[:, 0], ph[:, 1])
        hxx, hxy, hyy = zhess(ph[:, 0], ph[:, 1])
        z = zval(ph[:, 0], ph[:, 1]) + w
        vz = zx * vh[:, 0] + zy * vh[:, 1] + dw
        az = (hxx * vh[:, 0] ** 2 + 2 * hxy * vh[:, 0] * vh[:, 1] + hyy * vh[:, 1] ** 2
              + zx * ah[:, 0] + zy * ah[:, 1] + ddw)
        pos = np.column_stack([ph, z])
        vel = np.column_stack([vh, vz])
        acc = np.column_stack([ah, az])
        ang, dang, ddang = _with_manoeuvres(bumps, tau, x0, x1, x2)
        phi, dphi, ddphi = path.bank(tau)
        ang[:, 0] += phi
        dang[:, 0] += dphi
        ddang[:, 0] += ddphi
        ang[:, 1] += pitch0
        # yaw = chi + crab cos(chi - chi_line): crosswind perpendicular to the line
        dl = chi - hd
        sn, cs = np.sin(dl), np.cos(dl)
        ang[:, 2] += chi + crab * cs
        dang[:, 2] += k1 * (1 - crab * sn)
        ddang[:, 2] += k2 * (1 - crab * sn) - crab * cs * k1 ** 2
        return pos, vel, acc, ang, dang, ddang

    t_line = t0 - tau_start
    meta = {"kind": "straight_line", "start_en_m": [float(p0[0]), float(p0[1])],
            "heading_deg": float(np.degrees(hd)), "length_m": float(length_m), "height_m": float(height_m),
            "speed_m_s": float(speed_m_s), "seed": seed, "t0": float(t0), "lead_s": float(lead_s),
            "t_line_start": t_line, "t_line_end": t_line + line_s, "turbulence": turb.to_dict(),
            "manoeuvres": [vars(m) for m in man], "height_fit_residual_m": fit_res,
            "turns": {"lead_turn_deg": turn_in, "lead_out_turn_deg": turn_out, "bank_deg": float(turn_bank_deg),
                      "roll_s": float(turn_roll_s), "run_in_s": float(run_in_s), "side": int(turn_side),
                      "turn_rate_deg_s": float(np.degrees(r_max)), "radius_m": float(speed_m_s / r_max),
                      "intervals": [[t_line + tr.t_start, t_line + tr.t_end] for tr, _, _ in turns]}}
    fl = TrueFlight(frame, t0, t_line + tau_end, t_line, kinematics, meta, t_line, t_line + line_s)
    fl.height_fit_residual_m = fit_res
    fl.path = path
    return fl
