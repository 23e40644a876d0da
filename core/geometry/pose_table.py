"""A sensor model whose poses are tabulated at every scan line (fast product geometry).

:class:`PoseTable` evaluates :meth:`PushbroomModel.pose` once at the integer lines
``first .. last`` and answers ``pose(lines)`` for fractional lines by linear
interpolation of the perspective centre and of the elements of ``R_c^m`` between the
two neighbouring lines. The model itself interpolates the trajectory (200 Hz records)
by Hermite/slerp, so between two scan lines (3.6 ms) the linear interpolation differs
from it by the second-order term of the motion: below 1e-8 rad and a millimetre for
airborne motion, far below a pixel (rectify's tests compare against the model itself).
It is duck-compatible with :class:`PushbroomModel` for :mod:`.projection`
(``pose``, ``rays_m``, ``camera``, ``n_lines``, ``frame``), about ten times faster
per evaluation than the trajectory interpolation.
"""
from __future__ import annotations

import numpy as np

from .sensor_model import PushbroomModel


class PoseTable:
    """Poses of ``model`` tabulated every ``step`` lines over ``first .. last`` (clamped
    outside); default step: 1 line, finer when a line lasts longer than
    ``max_interval_s`` (slow line rates see more attitude change per line)."""

    def __init__(self, model, first=None, last=None, margin=64, step=None, max_interval_s=0.01):
        n = model.n_lines
        self.model = model
        self.camera = model.camera
        self.n_lines = n
        self.frame = model.frame
        self.name = getattr(model, "name", "strip")
        self.line_times = model.line_times
        self.first = int(np.floor(-margin if first is None else first))
        last = n - 1 + margin if last is None else last
        if step is None:
            t = model.line_times.time(np.array([0.0, float(max(n - 1, 1))]))
            dt = abs(t[1] - t[0]) / max(n - 1, 1)
            step = 1.0 / max(1, int(np.ceil(dt / max_interval_s))) if dt > 0 else 1.0
        self.step = float(step)
        k = int(np.ceil((np.ceil(last) + 1 - self.first) / self.step)) + 1
        self.lines = self.first + self.step * np.arange(k + 1, dtype=float)
        X0, R = model.pose(self.lines)
        table = np.concatenate([X0, R.reshape(-1, 9)], axis=1)
        self._t = table[:-1]                       # value at line i ...
        self._d = np.diff(table, axis=0)           # ... and its change to line i + 1

    def pose(self, lines):
        """Perspective centres X0 (N,3) and R_c^m (N,3,3) of fractional lines, linear
        between the tabulated lines."""
        lines = np.atleast_1d(np.asarray(lines, float))
        u = np.clip((lines - self.first) / self.step, 0.0, self.lines.size - 1.0)
        u = np.where(np.isfinite(u), u, 0.0)
        i = np.minimum(u.astype(np.int64), self._t.shape[0] - 1)
        p = np.take(self._t, i, axis=0)            # np.take: ~2x faster than fancy indexing
        p += (u - i)[:, None] * np.take(self._d, i, axis=0)
        return p[:, :3], p[:, 3:].reshape(-1, 3, 3)

    # the sensor model's rays from this table's poses (it needs only pose() and camera)
    rays_m = PushbroomModel.rays_m
