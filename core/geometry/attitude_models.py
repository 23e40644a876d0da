"""Attitude correction models of a strip: delta(t) added to roll, pitch, heading.

Every model is linear in its coefficients: ``delta_a(t) = sum_k c[k, a] phi_k(t)`` for
the axes a = roll, pitch, heading, with a basis ``phi`` (N, K) given as a sparse matrix.

- :class:`OffsetDrift`: the paper's equation 2, ``phi = (1, t - t_ref)``; c = (r0, r1)
  etc. in rad and rad/s (docs/formats.md, section 3).
- :class:`Polynomial`: ``phi_k = (t - t_ref)^k``, k = 0..degree (rad/s^k). Degree 1
  is equation 2.
- :class:`OrientationFixes`: the paper's section 2.1: corrections at orientation points
  every ``interval_lines`` lines, interpolated between them by a uniform cubic B-spline
  (smooth, C2) or linearly. For the B-spline the coefficients are the spline's control
  values (de Boor points), not the values at the orientation points; with linear
  interpolation they are the values at the orientation points. Both reproduce an offset
  and a linear drift exactly, so they contain equation 2.

Each model writes its own keys under the strip in calibration.json (docs/formats.md: "other models
add their own keys under each strip") and :func:`attitude_correction_from_keys`
evaluates them again (degrees in the file).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline

AXES = ("r", "p", "h")
AXIS_NAMES = ("roll", "pitch", "heading")
MODEL_NAMES = ("offset-drift", "polynomial", "orientation-fixes")


class AttitudeModel:
    """Base class: ``basis(t)`` (N, K) csr, ``labels`` per (k, axis), ``n_coef`` = K."""

    name = ""
    t_ref = 0.0

    @property
    def n_coef(self) -> int:
        raise NotImplementedError

    def basis(self, t) -> sp.csr_matrix:
        raise NotImplementedError

    def coef_label(self, k, axis) -> str:
        raise NotImplementedError

    def coef_unit(self, k) -> str:
        return "rad"

    def labels(self, strip):
        """Labels in block order (axis-major: all roll terms, then pitch, heading)."""
        return [f"{strip}.{self.coef_label(k, a)}" for a in range(3) for k in range(self.n_coef)]

    def units(self):
        return [self.coef_unit(k) for _ in range(3) for k in range(self.n_coef)]

    def correction(self, t, coef):
        """(N, 3) roll/pitch/heading corrections (rad) for coefficients (K, 3)."""
        return np.asarray(self.basis(t) @ np.asarray(coef, float).reshape(3, self.n_coef).T)

    def calibration_keys(self, coef, sigma):
        """(ins, ins_sigma, extra) for calibration.json: ``ins`` holds the equation 2
        terms (rad, rad/s; the model's constant and linear part), ``extra`` the model's
        own keys (degrees)."""
        raise NotImplementedError


class Polynomial(AttitudeModel):
    """delta_a(t) = sum_k c_k (t - t_ref)^k, k = 0..degree."""

    name = "polynomial"

    def __init__(self, t_ref, degree=1):
        if int(degree) != degree or degree < 0:
            raise ValueError(f"polynomial degree must be a non-negative integer, got {degree}")
        self.t_ref = float(t_ref)
        self.degree = int(degree)

    @property
    def n_coef(self):
        return self.degree + 1

    def basis(self, t):
        tau = np.asarray(t, float) - self.t_ref
        return sp.csr_matrix(tau[:, None] ** np.arange(self.n_coef)[None, :])

    def coef_label(self, k, axis):
        return f"{AXES[axis]}{k}"

    def coef_unit(self, k):
        return "rad" if k == 0 else ("rad/s" if k == 1 else f"rad/s^{k}")

    def calibration_keys(self, coef, sigma):
        c = np.asarray(coef, float).reshape(3, self.n_coef)
        s = np.asarray(sigma, float).reshape(3, self.n_coef)
        ins, ins_sigma = {}, {}
        for a in range(3):
            for k in range(min(2, self.n_coef)):
                ins[f"{AXES[a]}{k}"] = float(c[a, k])
                ins_sigma[f"{AXES[a]}{k}"] = float(s[a, k])
        extra = {}
        if self.degree > 1:
            extra["polynomial"] = {
                "degree": self.degree, "t_ref": self.t_ref,
                "units": "deg/s^k for the coefficient of (t - t_ref)^k",
                **{f"{n}_deg": [float(v) for v in np.degrees(c[a])] for a, n in enumerate(AXIS_NAMES)},
                **{f"{n}_sigma_deg": [float(v) for v in np.degrees(s[a])] for a, n in enumerate(AXIS_NAMES)},
            }
            # terms of degree >= 2 are in "polynomial" only; "ins" keeps the r0/r1 part
            extra["polynomial"]["ins_holds_terms"] = [0, 1]
        return ins, ins_sigma, extra


class OffsetDrift(Polynomial):
    """The paper's equation 2: offset and drift per axis."""

    name = "offset-drift"

    def __init__(self, t_ref):
        super().__init__(t_ref, 1)


class OrientationFixes(AttitudeModel):
    """Corrections at orientation points every ``interval_lines`` lines (paper section 2.1).

    Orientation points sit at times ``t(0), t(N), t(2N), ...`` up to and including the
    first one at or beyond the last line. ``interpolation``: "cubic" (uniform cubic
    B-spline, control values at the orientation points' times extended by one knot
    interval at each end) or "linear" (hat functions, values at the orientation points).
    """

    name = "orientation-fixes"

    def __init__(self, t_ref, t_first, t_last, interval_s, interpolation="cubic", interval_lines=None):
        if not interval_s > 0:
            raise ValueError("orientation fixes need a positive interval")
        if interpolation not in ("cubic", "linear"):
            raise ValueError(f"interpolation must be 'cubic' or 'linear', got {interpolation!r}")
        self.t_ref = float(t_ref)
        self.interval_s = float(interval_s)
        self.interval_lines = interval_lines
        self.interpolation = interpolation
        n_int = max(1, int(np.ceil((t_last - t_first) / interval_s - 1e-9)))
        self.fix_times = t_first + interval_s * np.arange(n_int + 1)
        self.degree = 3 if interpolation == "cubic" else 1
        d = self.degree
        # uniform knots: the spline's domain is [fix_times[0], fix_times[-1]]
        self.knots = t_first + interval_s * np.arange(-d, n_int + d + 1)
        self._n = len(self.knots) - d - 1

    @classmethod
    def every_lines(cls, line_times, n_lines, interval_lines, t_ref=None, interpolation="cubic"):
        if int(interval_lines) < 1:
            raise ValueError(f"FIX_INTERVAL_LINES must be >= 1, got {interval_lines}")
        t0, t1 = float(line_times.time(0.0)), float(line_times.time(n_lines - 1.0))
        dt = (t1 - t0) / max(n_lines - 1, 1)
        return cls(0.5 * (t0 + t1) if t_ref is None else t_ref, t0, t1, interval_lines * dt,
                   interpolation, int(interval_lines))

    @property
    def n_coef(self):
        return self._n

    def basis(self, t):
        t = np.clip(np.asarray(t, float), self.fix_times[0], self.fix_times[-1])
        return BSpline.design_matrix(t, self.knots, self.degree).tocsr()

    def coef_label(self, k, axis):
        return f"fix{k:03d}.{AXES[axis]}"

    def coefficient_times(self):
        """Greville abscissae: the times the coefficients mostly act on."""
        d = self.degree
        return np.array([self.knots[k + 1:k + d + 1].mean() for k in range(self._n)])

    def calibration_keys(self, coef, sigma):
        c = np.asarray(coef, float).reshape(3, self._n)
        s = np.asarray(sigma, float).reshape(3, self._n)
        extra = {"orientation_fixes": {
            "interpolation": "cubic-bspline" if self.degree == 3 else "linear",
            "interval_lines": self.interval_lines, "interval_s": self.interval_s,
            "knots": [float(v) for v in self.knots], "degree": self.degree,
            "note": "delta(t) = sum_k c_k B_k(t) added to roll/pitch/heading (deg), B_k the "
                    "B-spline basis on 'knots' (GPS s), t clamped to the knots' inner span",
            **{f"{n}_deg": [float(v) for v in np.degrees(c[a])] for a, n in enumerate(AXIS_NAMES)},
            **{f"{n}_sigma_deg": [float(v) for v in np.degrees(s[a])] for a, n in enumerate(AXIS_NAMES)},
        }}
        # "ins" stays 0 so that a reader applying only equation 2 does not double the
        # correction; the fixes carry all of it
        ins = {f"{AXES[a]}{k}": 0.0 for a in range(3) for k in range(2)}
        return ins, {}, extra


def make_model(kind, line_times, n_lines, t_ref=None, degree=2, interval_lines=1000,
               interpolation="cubic") -> AttitudeModel:
    """Attitude model by its documented/algorithm name (offset-drift, polynomial, orientation-fixes)."""
    t0, t1 = float(line_times.time(0.0)), float(line_times.time(n_lines - 1.0))
    t_ref = 0.5 * (t0 + t1) if t_ref is None else float(t_ref)
    if kind == "offset-drift":
        return OffsetDrift(t_ref)
    if kind == "polynomial":
        return Polynomial(t_ref, degree)
    if kind == "orientation-fixes":
        return OrientationFixes.every_lines(line_times, n_lines, interval_lines, t_ref, interpolation)
    raise ValueError(f"unknown attitude model {kind!r} (one of {', '.join(MODEL_NAMES)})")


def attitude_correction_from_keys(strip_extra: dict, t) -> np.ndarray:
    """(N, 3) roll/pitch/heading corrections (rad) of the model keys that this module
    writes under a strip of calibration.json (``polynomial`` terms of degree >= 2,
    ``orientation_fixes``), beyond the equation 2 ``ins`` terms. Zero without them."""
    t = np.atleast_1d(np.asarray(t, float))
    out = np.zeros((t.size, 3))
    poly = strip_extra.get("polynomial")
    if poly:
        tau = t - float(poly["t_ref"])
        for a, n in enumerate(AXIS_NAMES):
            c = np.radians(np.asarray(poly[f"{n}_deg"], float))
            for k in range(2, c.size):
                out[:, a] += c[k] * tau ** k
    fixes = strip_extra.get("orientation_fixes")
    if fixes:
        knots = np.asarray(fixes["knots"], float)
        d = int(fixes["degree"])
        tc = np.clip(t, knots[d], knots[-d - 1])
        B = BSpline.design_matrix(tc, knots, d)
        for a, n in enumerate(AXIS_NAMES):
            out[:, a] += B @ np.radians(np.asarray(fixes[f"{n}_deg"], float))
    return out
