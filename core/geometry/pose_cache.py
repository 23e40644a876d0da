"""A pushbroom model whose scan-line poses come from a table: interactive speed.

`CachedPoseModel` evaluates the strip's exterior orientation (`PushbroomModel.pose`,
docs/formats.md, section 3) once on a grid of lines over the strip and a margin and interpolates
linearly in between: perspective centre and the elements of R_c^m. The grid step
(default) is the trajectory's sample interval in lines, at most one line, so the
table resolves every trajectory sample; between samples the attitude turns by far
less than 1e-3 rad and the linear interpolation differs from the model's slerp by
~ angle^2 / 8 (below 1e-6 rad). Lines outside the table use the model itself.
Everything else (camera, rays, ground_to_image) is the wrapped model's.
"""
from __future__ import annotations

import numpy as np


class CachedPoseModel:
    """``model`` (PushbroomModel) with tabulated poses; same interface for
    `projection.image_to_ground` / `ground_to_image`."""

    def __init__(self, model, step=None, margin_lines=60):
        self.model = model
        n = model.n_lines
        if step is None:
            t = np.asarray(getattr(model.interpolator, "time", [0.0, 1.0]), float)
            dt_traj = float(np.median(np.diff(t))) if t.size > 1 else 1.0
            dt_line = abs(float(model.line_times.time(np.array([1.0]))[0] - model.line_times.time(np.array([0.0]))[0]))
            step = min(1.0, dt_traj / dt_line) if dt_line > 0 else 1.0
        self.step = float(step)
        self.first = -float(margin_lines)
        grid = np.arange(self.first, n - 1 + margin_lines + step, step)
        self.last = float(grid[-1])
        X0, R = model.pose(grid)
        self._X0 = X0
        self._R = R.reshape(-1, 9)

    def __getattr__(self, name):          # camera, n_lines, name, frame, boresight, ...
        model = self.__dict__.get("model")
        if model is None:                 # copy/pickle probing an uninitialized instance
            raise AttributeError(name)
        return getattr(model, name)

    def pose(self, lines):
        """Perspective centre X0 (N,3) and R_c^m (N,3,3) of fractional scan lines."""
        lines = np.atleast_1d(np.asarray(lines, float))
        inside = (lines >= self.first) & (lines <= self.last)
        X0 = np.empty((lines.size, 3))
        R = np.empty((lines.size, 9))
        if inside.any():
            u = (lines[inside] - self.first) / self.step
            i = np.minimum(np.floor(u).astype(np.int64), len(self._X0) - 2)
            f = (u - i)[:, None]
            X0[inside] = self._X0[i] * (1 - f) + self._X0[i + 1] * f
            R[inside] = self._R[i] * (1 - f) + self._R[i + 1] * f
        if not inside.all():
            X0o, Ro = self.model.pose(lines[~inside])
            X0[~inside], R[~inside] = X0o, Ro.reshape(-1, 9)
        return X0, R.reshape(-1, 3, 3)

    def rays_m(self, channel, lines, samples):
        """Ray origins X0 (N,3) and directions R_c^m x_c (N,3) (not normalized, m)."""
        lines, samples = np.broadcast_arrays(np.atleast_1d(np.asarray(lines, float)),
                                             np.atleast_1d(np.asarray(samples, float)))
        X0, R = self.pose(lines)
        d = np.einsum("nij,nj->ni", R, self.model.camera.ray_c(channel, samples))
        return X0, d
