"""Linked views: where a point seen in one channel of a strip is imaged in the others,
through the rigorous sensor model, and the rectified image <-> original strip link.

Original strip (L0): a pixel (line, sample) is cast onto the surface (DEM, mission
terrain or mean plane; `projection.image_to_ground`), and the ground point is brought
into the other channels by `projection.ground_to_image` with Newton iterations started
at the line where the channel saw the strip centre's ground point (``line_offsets``),
or at the previous answer: a few pose evaluations per cursor move.

Rectified image (L1, docs/formats.md "Rectified image"): a map position (x, y) on it is the
mission-CRS point (x, y, THREELINE_PLANE_H); `ground_to_image` brings it into the
original strip, and a strip pixel is shown on the image as its ray's point at that
ellipsoidal height.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.projection import OK, along_track_offset, ground_to_image, image_to_ground


class LinkedViews:
    """The channels of one strip (``model``: PushbroomModel) linked over ``surface``."""

    def __init__(self, model, surface):
        self.model = model
        self.surface = surface
        self.channels = list(model.camera.channel_names)
        self._offsets = self.line_offsets()
        self._rates = self.offset_rates()

    def line_offsets(self):
        """{(from, to): lines} between the channels' views of the ground point that the
        first channel images at the strip's centre pixel (on the surface)."""
        cam = self.model.camera
        mid = 0.5 * (self.model.n_lines - 1)
        out = {}
        for a in self.channels:
            s = 0.5 * (cam.channel(a).detectors - 1)
            X, ok = image_to_ground(self.model, a, [mid], [s], self.surface)
            for b in self.channels:
                if b == a:
                    out[(a, b)] = 0.0
                    continue
                lb = np.nan
                if ok[0]:
                    lb, _, _ = ground_to_image(self.model, b, X)
                    lb = float(lb[0])
                out[(a, b)] = lb - mid if np.isfinite(lb) else 0.0
        return out

    def offset_rates(self):
        """{channel: d(along-track offset, mm)/d(line)} at the strip's centre: the
        focal-plane motion of a ground point per scan line (about one pixel)."""
        cam = self.model.camera
        mid = 0.5 * (self.model.n_lines - 1)
        out = {}
        for c in self.channels:
            X, ok = image_to_ground(self.model, c, [mid], [0.5 * (cam.channel(c).detectors - 1)], self.surface)
            rate = np.nan
            if ok[0]:
                f, _ = along_track_offset(self.model, c, np.array([mid - 1.0, mid + 1.0]), np.repeat(X, 2, axis=0))
                rate = 0.5 * float(f[1] - f[0])
            out[c] = rate if np.isfinite(rate) and rate != 0 else np.nan
        return out

    def better_guess(self, X_m, channel, line_guess, steps=5):
        """Line guesses improved by unclipped secant steps on the along-track offset,
        the first with the channel's offset rate: the attitude swings the forward and
        backward views by hundreds of lines on a dpa strip, more than the clipped
        steps of `ground_to_image`'s Newton cover quickly. Newton then polishes."""
        rate = self._rates.get(channel, np.nan)
        g = np.asarray(line_guess, float).copy()
        if not np.isfinite(rate):
            return g
        lo, hi = 0.0, self.model.n_lines - 1.0
        f, _ = along_track_offset(self.model, channel, g, X_m)
        for _ in range(steps - 1):
            g1 = np.clip(np.where(np.isfinite(f), g - f / rate, g), lo, hi)
            f1, _ = along_track_offset(self.model, channel, g1, X_m)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = (f1 - f) / (g1 - g)
            ok = np.isfinite(r) & (np.sign(r) == np.sign(self._rates[channel])) & (np.abs(g1 - g) > 1e-3)
            rate = np.where(ok, r, rate)
            g, f = g1, f1
        return g

    def ground(self, channel, lines, samples):
        """Ground points (N,3) m of pixels of ``channel`` on the surface, ok (N,)."""
        return image_to_ground(self.model, channel, np.atleast_1d(lines), np.atleast_1d(samples), self.surface)

    def predict(self, X_m, channel, line_guess=None):
        """(lines, samples, flags) of ground points X_m (N,3) in ``channel``; Newton from
        ``line_guess`` where given (fast), else the strip-wide search."""
        X_m = np.atleast_2d(X_m)
        if line_guess is None:
            return ground_to_image(self.model, channel, X_m)
        l, s, f = ground_to_image(self.model, channel, X_m, line_guess=line_guess, search=False)
        bad = f != OK
        if np.any(bad):          # Newton lost (far guess, double image): search these
            l2, s2, f2 = ground_to_image(self.model, channel, X_m[bad], line_guess=line_guess[bad]
                                         if np.ndim(line_guess) else line_guess)
            l[bad], s[bad], f[bad] = l2, s2, f2
        return l, s, f

    def transfer(self, channel, line, sample, targets=None):
        """(X_m (3,) or None, {channel: (line, sample, flag)}) of the pixel (line,
        sample) of ``channel`` in the ``targets`` channels (default: the others)."""
        targets = [c for c in (targets or self.channels) if c != channel]
        X, ok = self.ground(channel, line, sample)
        if not ok[0]:
            return None, {}
        out = {}
        for c in targets:
            guess = self.better_guess(X, c, np.array([line + self._offsets[(channel, c)]]))
            l, s, f = self.predict(X, c, guess)
            out[c] = (float(l[0]), float(s[0]), int(f[0]))
        return X[0], out


class RectifiedLink:
    """The link of one rectified GeoTIFF (docs/formats.md "Rectified image") with its strip:
    ``plane_h`` (THREELINE_PLANE_H, ellipsoidal, mission CRS), ``strip``, ``channel``
    from the metadata; ``mission_crs``: the mission's MissionCrs; ``model``: the
    strip's PushbroomModel."""

    def __init__(self, path, model, mission_crs):
        from osgeo import gdal
        gdal.UseExceptions()
        try:
            ds = gdal.Open(str(path))
        except RuntimeError as exc:
            raise InputError(f"{path}: cannot open the rectified image: {exc}") from None
        md = ds.GetMetadata() or {}
        missing = [k for k in ("THREELINE_PLANE_H", "THREELINE_STRIP", "THREELINE_CHANNEL") if k not in md]
        if missing:
            raise InputError(f"{path}: not a rectified image (no {', '.join(missing)} metadata)")
        try:
            self.plane_h = float(md["THREELINE_PLANE_H"])
        except ValueError:
            raise InputError(f"{path}: THREELINE_PLANE_H '{md['THREELINE_PLANE_H']}' is not a number") from None
        self.path = str(path)
        self.strip = md["THREELINE_STRIP"]
        self.channel = md["THREELINE_CHANNEL"]
        self.calibration = md.get("THREELINE_CALIBRATION", "")    # the orientation it was made with
        self.geotransform = ds.GetGeoTransform()
        self.size = (ds.RasterYSize, ds.RasterXSize)
        self.model = model
        self.crs = mission_crs
        self._last_line = None

    def to_strip(self, xy, line_guess=None):
        """(lines, samples, flags) in the original strip of map points (N,2) on the
        plane (mission CRS)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        X = self.crs.crs_to_m(np.column_stack([xy, np.full(len(xy), self.plane_h)]))
        if line_guess is None:
            return ground_to_image(self.model, self.channel, X)
        l, s, f = ground_to_image(self.model, self.channel, X, line_guess=line_guess, search=False)
        if np.any(f != OK):
            return ground_to_image(self.model, self.channel, X, line_guess=line_guess)
        return l, s, f

    def from_strip(self, lines, samples, iterations=4):
        """Map points (N,2) on the plane (mission CRS) of strip pixels: the ray's point
        at ellipsoidal height THREELINE_PLANE_H (the plane U = const is re-levelled per
        point until the CRS height matches, < 1 mm)."""
        lines, samples = np.atleast_1d(lines).astype(float), np.atleast_1d(samples).astype(float)
        X0, d = self.model.rays_m(self.channel, lines, samples)
        u = np.full(len(lines), float(self.crs.crs_to_m(np.array([[*self._centre(), self.plane_h]]))[0, 2]))
        for _ in range(iterations):
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = (u - X0[:, 2]) / d[:, 2]
            X = X0 + lam[:, None] * d
            h = self.crs.m_to_crs(X)[:, 2]
            u = u + (self.plane_h - h)
        return self.crs.m_to_crs(X)[:, :2]

    def _centre(self):
        gt = self.geotransform
        r, c = 0.5 * self.size[0], 0.5 * self.size[1]
        return gt[0] + c * gt[1] + r * gt[2], gt[3] + c * gt[4] + r * gt[5]

