"""A sensor model whose scan-line poses come from a table: THE pose cache.

:class:`PoseTable` evaluates the strip's exterior orientation without the boresight
(:meth:`PushbroomModel.body_pose_at_time`, docs/formats.md, section 3) once on a grid of
lines ``first .. last`` and answers ``pose(lines)`` for fractional lines by linear
interpolation of the perspective centre and of the elements of R_c^m = R_b^m R_c^b
between the two neighbouring grid lines. The model interpolates its trajectory (200 Hz
records) by Hermite/slerp, so over a table step dt the linear interpolation differs from
it by the second-order term of the motion, a dt^2 / 8 in position and w^2 dt^2 / 8 in
attitude: below 1e-8 rad and a millimetre at one line of airborne motion, far below a
pixel (rectify's and the prediction's tests compare against the model itself).

The boresight stays live: R_c^b is applied to the tabulated R_b^m for the table's
current ``boresight`` (recomputed when it changes), so ``prediction.with_boresight``
works on a table. Lines outside the table are clamped to its ends (``outside="clamp"``:
the products, whose searches stay inside a margin) or evaluated by the model itself
(``outside="model"``: the tie-point prediction and the operator's views). Everything
else (camera, line times, name, ...) is the wrapped model's, so the table is duck-
compatible with :class:`PushbroomModel` for :mod:`.projection`, about ten times faster
per evaluation than the trajectory interpolation.
"""
from __future__ import annotations

import numpy as np

from .rotations import boresight_matrix
from .sensor_model import PushbroomModel


class PoseTable:
    """Poses of ``model`` tabulated every ``step`` lines over ``first .. last``
    (default: the strip widened by ``margin`` lines on both sides). Default step:
    1 line, finer when a line lasts longer than ``max_interval_s`` (slow line rates see
    more attitude change per line). ``outside``: "clamp" or "model" (module docstring)."""

    def __init__(self, model, first=None, last=None, margin=64, step=None, max_interval_s=0.01,
                 outside="clamp"):
        if outside not in ("clamp", "model"):
            raise ValueError(f"outside must be 'clamp' or 'model', not {outside!r}")
        n = model.n_lines
        self.model = model
        self.camera = model.camera
        self.n_lines = n
        self.frame = model.frame
        self.name = getattr(model, "name", "strip")
        self.line_times = model.line_times
        self.boresight = np.asarray(model.boresight, float)
        self.R_c_b = boresight_matrix(*self.boresight)
        self.outside = outside
        self.first = float(np.floor(-margin if first is None else first))
        last = n - 1 + margin if last is None else last
        if step is None:
            t = model.line_times.time(np.array([0.0, float(max(n - 1, 1))]))
            dt = abs(t[1] - t[0]) / max(n - 1, 1)
            step = 1.0 / max(1, int(np.ceil(dt / max_interval_s))) if dt > 0 else 1.0
        self.step = float(step)
        k = int(np.ceil((np.ceil(last) + 1 - self.first) / self.step)) + 1
        self.lines = self.first + self.step * np.arange(k + 1, dtype=float)
        self.last = float(self.lines[-1])
        self._X0, self._R_b_m = model.body_pose_at_time(model.line_times.time(self.lines))
        self._cache = (None, None, None, None)

    def __getattr__(self, name):          # lever arms, correction, interpolator, ...
        model = self.__dict__.get("model")
        if model is None:                 # copy/pickle probing an uninitialized instance
            raise AttributeError(name)
        return getattr(model, name)

    def _table(self):
        """Rows [X0 | R_c^m] (K,12) at the table's lines for the current boresight, and
        each row's change to the next line (K-1,12); R_c^b of that boresight is cached
        beside them."""
        key = tuple(self.boresight.tolist())
        if self._cache[0] != key:
            R_c_b = boresight_matrix(*self.boresight)
            table = np.concatenate([self._X0, (self._R_b_m @ R_c_b).reshape(-1, 9)], axis=1)
            self._cache = (key, table[:-1], np.diff(table, axis=0), R_c_b)
        return self._cache[1], self._cache[2]

    def pose(self, lines):
        """Perspective centres X0 (N,3) and R_c^m (N,3,3) of fractional lines, linear
        between the tabulated lines (outside the table: module docstring)."""
        lines = np.atleast_1d(np.asarray(lines, float))
        t, d = self._table()
        u = np.clip((lines - self.first) / self.step, 0.0, self.lines.size - 1.0)
        u = np.where(np.isfinite(u), u, 0.0)
        i = np.minimum(u.astype(np.int64), t.shape[0] - 1)
        p = np.take(t, i, axis=0)                  # np.take: ~2x faster than fancy indexing
        p += (u - i)[:, None] * np.take(d, i, axis=0)
        X0, R = p[:, :3], p[:, 3:].reshape(-1, 3, 3)
        if self.outside == "model":
            out = (lines < self.first) | (lines > self.last)
            if out.any():
                X0e, R_b_m = self.model.body_pose_at_time(self.line_times.time(lines[out]))
                X0[out], R[out] = X0e, R_b_m @ self._cache[3]      # R_c^b of the table's boresight
        return X0, R

    # the sensor model's rays from this table's poses (it needs only pose() and camera)
    rays_m = PushbroomModel.rays_m
