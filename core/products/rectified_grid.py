"""The flight-aligned grid of a rectified image (docs/formats.md, section 5, "Rectified image").

The grid lies on the surface of constant ellipsoidal height ``plane_h`` and is
described in the mission CRS (x, y): the pixel whose centre is at (x, y) shows the
ground point (x, y, plane_h) (docs/conventions.md). Its column axis has the azimuth
``track`` (clockwise from grid north) of the least-squares line through the strip's
perspective centres, columns increase in the flight direction and rows to the right
of it, so with u = (sin t, cos t), v = (cos t, -sin t):

    (x, y) = origin + (col * u + row * v) * pixel_size        (pixel-is-area corners)
    GT = (x0, p sin t, p cos t, y0, p cos t, -p sin t)

(a strip flown due east gives the ordinary north-up geotransform). The extent is the
footprint on the plane of all channels of the strip, with the origin snapped to
multiples of the pixel size in the rotated (along, across) coordinates, so every
channel of one strip rectified with the same height and pixel size gets the same grid.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError
from ..geometry.projection import image_to_ground
from ..geometry.terrain import EllipsoidalHeightSurface


@dataclasses.dataclass(frozen=True)
class RectifiedGrid:
    """``cols`` x ``rows`` pixels of ``pixel_size`` m; ``track`` (rad, clockwise from grid
    north); ``origin`` (x, y) of the corner of pixel (0, 0) in the mission CRS;
    ``plane_h`` (m, ellipsoidal)."""

    cols: int
    rows: int
    pixel_size: float
    track: float
    origin: tuple
    plane_h: float

    @property
    def u(self):
        """Unit vector (x, y) of the column axis (flight direction)."""
        return np.array([np.sin(self.track), np.cos(self.track)])

    @property
    def v(self):
        """Unit vector (x, y) of the row axis (to the right of the flight)."""
        return np.array([np.cos(self.track), -np.sin(self.track)])

    @property
    def geotransform(self):
        p, u, v = self.pixel_size, self.u, self.v
        return (float(self.origin[0]), p * u[0], p * v[0], float(self.origin[1]), p * u[1], p * v[1])

    @property
    def track_deg(self):
        return float(np.degrees(self.track) % 360.0)

    def xy(self, cols, rows):
        """Mission-CRS (x, y) of fractional pixel coordinates (cols, rows) in GDAL's
        pixel-is-area convention (a pixel centre is at col + 0.5, row + 0.5)."""
        cols, rows = np.broadcast_arrays(np.asarray(cols, float), np.asarray(rows, float))
        p, u, v = self.pixel_size, self.u, self.v
        x = self.origin[0] + p * (cols * u[0] + rows * v[0])
        y = self.origin[1] + p * (cols * u[1] + rows * v[1])
        return x, y

    def pixel(self, x, y):
        """Fractional (col, row) of mission-CRS (x, y) (pixel-is-area)."""
        dx = np.asarray(x, float) - self.origin[0]
        dy = np.asarray(y, float) - self.origin[1]
        u, v = self.u, self.v
        return (dx * u[0] + dy * u[1]) / self.pixel_size, (dx * v[0] + dy * v[1]) / self.pixel_size

    def plane_points_m(self, crs, cols, rows):
        """m-frame points (N,3) of the plane at pixel coordinates (exact, through OSR)."""
        x, y = self.xy(cols, rows)
        x, y = np.ravel(x), np.ravel(y)
        return crs.crs_to_m(np.column_stack([x, y, np.full(x.size, self.plane_h)]))


def strip_track(model, crs, samples=400):
    """(track azimuth rad, mean perspective-centre height m) of a strip: the principal
    axis of its perspective centres' mission-CRS (x, y) (total least squares), oriented
    from the first to the last line."""
    lines = np.linspace(0, model.n_lines - 1, min(samples, model.n_lines))
    X0, _ = model.pose(lines)
    xyz = crs.m_to_crs(X0)
    xy = xyz[:, :2] - xyz[:, :2].mean(axis=0)
    _, _, vt = np.linalg.svd(xy, full_matrices=False)
    d = vt[0]
    if np.dot(xy[-1] - xy[0], d) < 0:
        d = -d
    return float(np.arctan2(d[0], d[1]) % (2 * np.pi)), float(np.mean(xyz[:, 2]))


def footprint_xy(model, crs, plane_h, channels=None, n_edge=200):
    """Mission-CRS (x, y) (N,2) of the outline on the plane of the given channels (default
    all): their first and last lines and first and last detectors, pixel edges."""
    surface = EllipsoidalHeightSurface(plane_h, model.frame)
    out = []
    n = model.n_lines
    for name in channels or list(model.camera.channels):
        det = model.camera.channel(name).detectors
        el = np.linspace(-0.5, n - 0.5, n_edge)
        es = np.linspace(-0.5, det - 0.5, n_edge)
        lines = np.concatenate([el, el, np.full(n_edge, -0.5), np.full(n_edge, n - 0.5)])
        samples = np.concatenate([np.full(n_edge, -0.5), np.full(n_edge, det - 0.5), es, es])
        X, ok = image_to_ground(model, name, lines, samples, surface)
        if not np.all(ok):
            raise InputError(f"strip {model.name}, channel {name}: some rays do not reach the plane "
                             f"h = {plane_h:.1f} m (is HEIGHT above the aircraft?)")
        out.append(crs.m_to_crs(X)[:, :2])
    return np.concatenate(out)


def rectified_grid(model, plane_h, pixel_size, crs, channels=None) -> RectifiedGrid:
    """The grid of the strip ``model`` on the plane h = ``plane_h`` with square pixels of
    ``pixel_size`` m (see the module docstring); ``crs`` the mission's MissionCrs."""
    if not pixel_size > 0:
        raise InputError(f"PIXEL_SIZE must be > 0, got {pixel_size}")
    track, _ = strip_track(model, crs)
    g = RectifiedGrid(1, 1, float(pixel_size), track, (0.0, 0.0), float(plane_h))
    xy = footprint_xy(model, crs, plane_h, channels)
    a, b = g.pixel(xy[:, 0], xy[:, 1])               # in pixels from the CRS origin
    a0, b0 = np.floor(a.min()), np.floor(b.min())
    cols, rows = int(np.ceil(a.max() - a0)), int(np.ceil(b.max() - b0))
    if cols * rows > 4e9:
        raise InputError(f"PIXEL_SIZE {pixel_size} m gives a {cols} x {rows} grid; choose a larger pixel")
    x0, y0 = g.xy(a0, b0)
    return dataclasses.replace(g, cols=cols, rows=rows, origin=(float(x0), float(y0)))


class PlaneLattice:
    """m-frame plane points of a grid, exact (OSR) at a lattice of every ``step`` pixels
    and bilinear in between.

    The map CRS -> m on the constant-height surface is smooth: its second derivative is
    that of the Earth's curvature (1/R) and of the projection's scale, so the bilinear
    error over a cell of s metres is ~ s^2 / (8 R): 2e-4 m for s = 100 m.
    """

    def __init__(self, grid: RectifiedGrid, crs, step=32):
        self.grid, self.step = grid, int(step)
        self.cn = np.arange(0, grid.cols + 2 * step, step, dtype=float)
        self.rn = np.arange(0, grid.rows + 2 * step, step, dtype=float)
        C, R = np.meshgrid(self.cn + 0.5, self.rn + 0.5)
        self.nodes = grid.plane_points_m(crs, C, R).reshape(self.rn.size, self.cn.size, 3)

    def points(self, cols, rows):
        """m-frame points (N,3) of pixel centres (integer or fractional cols, rows)."""
        cols, rows = np.ravel(np.asarray(cols, float)), np.ravel(np.asarray(rows, float))
        fc, fr = cols / self.step, rows / self.step
        i = np.clip(np.floor(fr).astype(np.int64), 0, self.rn.size - 2)
        j = np.clip(np.floor(fc).astype(np.int64), 0, self.cn.size - 2)
        wr, wc = (fr - i)[:, None], (fc - j)[:, None]
        n = self.nodes
        return ((n[i, j] * (1 - wc) + n[i, j + 1] * wc) * (1 - wr)
                + (n[i + 1, j] * (1 - wc) + n[i + 1, j + 1] * wc) * wr)
