"""Interior orientation of a line camera (docs/formats.md, section 5, camera.json).

Focal-plane coordinates (x along flight, y to the left, positive image) in mm.
Detector s of a channel sits at ``(x_mm, y_first_mm + s * y_step_mm)`` or at the row
of its detector table; fractional detectors interpolate linearly between neighbours.
Distortion (Brown, photogrammetric sign): the correction computed at the detector's
measured coordinates is *added* to give the ideal coordinates,
    dx = x'(k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 x'^2) + 2 p2 x' y'
    dy = y'(k1 r^2 + k2 r^4 + k3 r^6) + p2 (r^2 + 2 y'^2) + 2 p1 x' y'
with x' = x - x0, y' = y - y0, r in mm (Brown 1971, the Fraser/Australis form).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


# the channels of a three-line camera (docs/formats.md, section 5: camera.json), in the
# order the algorithms offer them
CHANNELS = ("forward", "nadir", "backward")

@dataclass(frozen=True)
class Distortion:
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0

    @property
    def is_zero(self) -> bool:
        return not any((self.k1, self.k2, self.k3, self.p1, self.p2))

    def correction(self, xp, yp):
        """(dx, dy) mm at reduced coordinates x' = x - x0, y' = y - y0 (mm)."""
        r2 = xp * xp + yp * yp
        radial = self.k1 * r2 + self.k2 * r2 * r2 + self.k3 * r2 ** 3
        dx = xp * radial + self.p1 * (r2 + 2 * xp * xp) + 2 * self.p2 * xp * yp
        dy = yp * radial + self.p2 * (r2 + 2 * yp * yp) + 2 * self.p1 * xp * yp
        return dx, dy

    def jacobian(self, xp, yp):
        """(..., 2, 2) d(x' + dx, y' + dy) / d(x', y'): the derivative of the ideal
        coordinates with respect to the measured ones (:meth:`correction` differentiated)."""
        r2 = xp * xp + yp * yp
        radial = self.k1 * r2 + self.k2 * r2 * r2 + self.k3 * r2 ** 3
        dr = self.k1 + 2 * self.k2 * r2 + 3 * self.k3 * r2 * r2          # d radial / d r^2
        cross = 2 * xp * yp * dr
        J = np.empty(np.shape(xp) + (2, 2))
        J[..., 0, 0] = 1 + radial + 2 * xp * xp * dr + 6 * self.p1 * xp + 2 * self.p2 * yp
        J[..., 0, 1] = cross + 2 * self.p1 * yp + 2 * self.p2 * xp
        J[..., 1, 0] = cross + 2 * self.p2 * xp + 2 * self.p1 * yp
        J[..., 1, 1] = 1 + radial + 2 * yp * yp * dr + 6 * self.p2 * yp + 2 * self.p1 * xp
        return J


@dataclass
class Channel:
    """One CCD line. ``table``: optional (detectors, 2) array of measured x_mm, y_mm."""

    name: str
    detectors: int
    x_mm: float = 0.0
    y_first_mm: float = 0.0
    y_step_mm: float = 0.01
    table: np.ndarray | None = None

    def __post_init__(self):
        if self.table is not None:
            self.table = np.asarray(self.table, float)
            if self.table.shape != (self.detectors, 2):
                raise ValueError(f"channel {self.name}: detector table must have "
                                 f"{self.detectors} rows of x_mm,y_mm, got {self.table.shape}")
            dy = np.diff(self.table[:, 1])
            if not (np.all(dy > 0) or np.all(dy < 0)):
                raise ValueError(f"channel {self.name}: detector table y_mm must be monotonic")

    def detector_xy(self, sample):
        """Measured focal-plane (x, y) mm of fractional detector indices."""
        s = np.asarray(sample, float)
        if self.table is None:
            return np.full_like(s, self.x_mm), self.y_first_mm + s * self.y_step_mm
        idx = np.arange(self.detectors, dtype=float)
        return _interp_lin(s, idx, self.table[:, 0]), _interp_lin(s, idx, self.table[:, 1])

    def sample_of_y(self, y_mm):
        """Fractional detector index and line x (mm) at measured focal-plane y (mm)."""
        y = np.asarray(y_mm, float)
        if self.table is None:
            return (y - self.y_first_mm) / self.y_step_mm, np.full_like(y, self.x_mm)
        ty = self.table[:, 1]
        idx = np.arange(self.detectors, dtype=float)
        if ty[0] > ty[-1]:
            s = _interp_lin(y, ty[::-1], idx[::-1])
        else:
            s = _interp_lin(y, ty, idx)
        return s, _interp_lin(s, idx, self.table[:, 0])

    def slopes(self, sample):
        """(dy/ds mm, dx/ds mm) of the detector layout at fractional detectors: the
        linear layout's, or those of the detector table's segment holding ``sample`` (the
        end segments beyond the table, as its linear extrapolation); the derivatives of
        :meth:`detector_xy` and, inverted, of :meth:`sample_of_y`."""
        s = np.asarray(sample, float)
        if self.table is None:
            return np.full_like(s, self.y_step_mm), np.zeros_like(s)
        i = np.clip(np.floor(np.nan_to_num(s)).astype(np.int64), 0, self.detectors - 2)
        d = self.table[i + 1] - self.table[i]
        return d[..., 1], d[..., 0]

def _interp_lin(x, xp, fp):
    """np.interp with linear extrapolation at both ends."""
    y = np.interp(x, xp, fp)
    lo, hi = x < xp[0], x > xp[-1]
    if np.any(lo):
        y = np.where(lo, fp[0] + (x - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0]), y)
    if np.any(hi):
        y = np.where(hi, fp[-1] + (x - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2]), y)
    return y


@dataclass
class Camera:
    name: str
    focal_length_mm: float
    principal_point_mm: tuple = (0.0, 0.0)
    pixel_size_mm: float = 0.01
    channels: dict = field(default_factory=dict)
    distortion: Distortion = field(default_factory=Distortion)

    def __post_init__(self):
        self.principal_point_mm = tuple(float(v) for v in self.principal_point_mm)
        if isinstance(self.channels, (list, tuple)):
            self.channels = {c.name: c for c in self.channels}

    @property
    def channel_names(self):
        return list(self.channels)

    def channel(self, name) -> Channel:
        """The channel ``name``, or the channel of the view ``name`` names when the camera
        has no channel of that name (:meth:`resolve_channel`)."""
        return self.channels[self.resolve_channel(name)]

    def roles(self) -> dict:
        """{view: channel name} for the views of a three-line camera (``CHANNELS``): a
        channel named for its view is that view; the others take the views left by their
        focal-plane position along track (x, the mean over the detector table): the channel
        nearest x = 0 nadir, the one farthest ahead (x > 0) forward, the one farthest
        behind backward (a camera whose channels are named otherwise, e.g. 'fwd_vnir',
        or a single-line scanner: its one channel is nadir)."""
        return dict(self._role_map())

    def _role_map(self):
        # cached per channel set, not copied: Camera.channel resolves a view per call
        cached = self.__dict__.get("_roles")
        if cached is None or cached[0] != tuple(self.channels):
            cached = self.__dict__["_roles"] = (tuple(self.channels), self._roles_of_channels())
        return cached[1]

    def _roles_of_channels(self):
        roles = {v: v for v in CHANNELS if v in self.channels}
        rest = [n for n in self.channels if n not in roles.values()]
        if not rest:
            return roles
        x = {n: float(np.mean(self.channels[n].detector_xy(np.arange(self.channels[n].detectors))[0]))
             for n in self.channels}
        if "nadir" not in roles:
            roles["nadir"] = min(rest, key=lambda n: abs(x[n]))
            rest.remove(roles["nadir"])
        x0 = x[roles["nadir"]]
        ahead = [n for n in rest if x[n] > x0]
        behind = [n for n in rest if x[n] < x0]
        if "forward" not in roles and ahead:
            roles["forward"] = max(ahead, key=lambda n: x[n])
        if "backward" not in roles and behind:
            roles["backward"] = min(behind, key=lambda n: x[n])
        return roles

    def resolve_channel(self, name) -> str:
        """The camera's channel name for ``name``: itself when the camera has a channel
        of that name, else the channel of the view ``name`` (forward, nadir, backward;
        :meth:`roles`); a KeyError naming the camera's channels otherwise."""
        if name in self.channels:
            return name
        role = self._role_map().get(name) if name in CHANNELS else None
        if role is None:
            raise KeyError(f"camera {self.name!r} has no channel {name!r} "
                           f"(channels: {', '.join(self.channels)})")
        return role

    def with_interior(self, focal_length_mm=None, principal_point_mm=None) -> "Camera":
        """A copy with overridden focal length / principal point (calibration results)."""
        return replace(self,
                       focal_length_mm=self.focal_length_mm if focal_length_mm is None else float(focal_length_mm),
                       principal_point_mm=self.principal_point_mm if principal_point_mm is None
                       else tuple(principal_point_mm))

    # detector -> ideal focal plane -------------------------------------------------
    def focal_plane(self, channel, sample):
        """Ideal (distortion-corrected) focal-plane (x, y) mm of fractional detectors."""
        xd, yd = self.channel(channel).detector_xy(sample)
        if self.distortion.is_zero:
            return xd, yd
        x0, y0 = self.principal_point_mm
        dx, dy = self.distortion.correction(xd - x0, yd - y0)
        return xd + dx, yd + dy

    def ray_c(self, channel, sample):
        """Image vector x_c = (x - x0, y - y0, -f) in metres (N,3), camera frame c."""
        x, y = self.focal_plane(channel, sample)
        x0, y0 = self.principal_point_mm
        return np.stack([x - x0, y - y0, np.full_like(x, -self.focal_length_mm)], axis=-1) * 1e-3

    # ideal focal plane -> detector -------------------------------------------------
    def distort(self, x_mm, y_mm, iterations=8):
        """Measured (detector) coordinates whose ideal coordinates are (x_mm, y_mm)."""
        x, y = np.asarray(x_mm, float), np.asarray(y_mm, float)
        if self.distortion.is_zero:
            return x, y
        x0, y0 = self.principal_point_mm
        xd, yd = x, y
        for _ in range(iterations):   # fixed point: converges fast for |grad d| << 1
            dx, dy = self.distortion.correction(xd - x0, yd - y0)
            xd, yd = x - dx, y - dy
        return xd, yd

    def detector_from_focal_plane(self, channel, x_mm, y_mm):
        """Fractional detector and along-track offset (mm) from the CCD line.

        (x_mm, y_mm) are ideal focal-plane coordinates; the offset dx is measured in
        the detector plane: ``dx = x_measured - x_line(sample)`` (0 on the line).
        """
        xd, yd = self.distort(x_mm, y_mm)
        s, xline = self.channel(channel).sample_of_y(yd)
        return s, xd - xline

    def detector_jacobian(self, channel, x_mm, y_mm):
        """(sample, dx, J) of :meth:`detector_from_focal_plane` with J (..., 2, 2) =
        d(dx, sample) / d(x, y) (rows dx in mm, sample in px; per mm of the ideal
        coordinates): the inverse of the distortion's Jacobian at the measured
        coordinates (they are the ideal ones minus the correction), then the channel's
        slopes (:meth:`Channel.slopes`)."""
        xd, yd = self.distort(x_mm, y_mm)
        ch = self.channel(channel)
        s, xline = ch.sample_of_y(yd)
        dyds, dxds = ch.slopes(s)
        dsdy = 1.0 / dyds
        J = np.zeros(np.shape(xd) + (2, 2))
        if self.distortion.is_zero:
            # d(xd, yd)/d(x, y) = I
            J[..., 0, 0], J[..., 0, 1] = 1.0, -dxds * dsdy
            J[..., 1, 1] = dsdy
            return s, xd - xline, J
        x0, y0 = self.principal_point_mm
        D = self.distortion.jacobian(xd - x0, yd - y0)
        det = D[..., 0, 0] * D[..., 1, 1] - D[..., 0, 1] * D[..., 1, 0]
        # d(xd, yd)/d(x, y) = D^-1 (2 x 2 adjugate)
        ixx, ixy, iyx, iyy = D[..., 1, 1] / det, -D[..., 0, 1] / det, -D[..., 1, 0] / det, D[..., 0, 0] / det
        J[..., 1, 0], J[..., 1, 1] = dsdy * iyx, dsdy * iyy
        J[..., 0, 0], J[..., 0, 1] = ixx - dxds * J[..., 1, 0], ixy - dxds * J[..., 1, 1]
        return s, xd - xline, J

    def project_c(self, xc):
        """Ideal focal-plane (x, y) mm of vectors in c (N,3); NaN where z_c >= 0."""
        xc = np.asarray(xc, float)
        z = np.where(xc[..., 2] < 0, xc[..., 2], np.nan)
        x0, y0 = self.principal_point_mm
        return (x0 - self.focal_length_mm * xc[..., 0] / z,
                y0 - self.focal_length_mm * xc[..., 1] / z)
