"""Where a strip lies on the ground: the footprint of each channel and the flight line.

Footprint: the image border (first and last scan line, first and last detector,
sampled along each edge) cast onto a surface with `projection.image_to_ground`
(docs/formats.md, section 3), in the m frame; the caller converts to the mission CRS
(`MissionCrs.m_to_crs`). Flight line: the perspective centres of the scan lines
(`PushbroomModel.pose`), or the trajectory / GPS record of the whole flight.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .projection import image_to_ground
from .terrain import Dem, HorizontalPlane, TerrainSurface, approx_height_range


def border_pixels(n_lines, n_detectors, per_edge=24):
    """(lines, samples) of the image border, counter-clockwise in (sample, -line):
    the first detector down the strip, the last line across, the last detector back,
    the first line across; ``per_edge`` points per long edge, pixel centres."""
    L = np.linspace(0.0, n_lines - 1.0, per_edge)
    S = np.linspace(0.0, n_detectors - 1.0, max(2, per_edge // 4))
    lines = np.concatenate([L, np.full(S.size, L[-1]), L[::-1], np.full(S.size, L[0])])
    samples = np.concatenate([np.full(L.size, S[0]), S, np.full(L.size, S[-1]), S[::-1]])
    return lines, samples


def footprint_m(model, channel, surface, per_edge=24):
    """Closed ring (K,3) in m of the channel's image border on ``surface``; border
    points whose ray misses the surface (beyond a DEM's extent) are left out."""
    n_det = model.camera.channel(channel).detectors
    lines, samples = border_pixels(model.n_lines, n_det, per_edge)
    X, ok = image_to_ground(model, channel, lines, samples, surface)
    ring = X[ok]
    if len(ring) < 3:
        raise InputError(f"strip {model.name} channel {channel}: the image border does not reach the surface")
    return np.vstack([ring, ring[:1]])


def perspective_centres_m(model, step_lines=None):
    """Perspective centres (K,3) in m of every ``step_lines``-th scan line (default:
    about 200 points over the strip) and the last line."""
    n = model.n_lines
    step = step_lines or max(1, n // 200)
    lines = np.unique(np.append(np.arange(0, n, step), n - 1)).astype(float)
    X0, _ = model.pose(lines)
    return X0


def mean_ground_height_m(mission):
    """Mean U (m frame) of the mission's ground points, or None when it has none."""
    gp = mission.ground_points
    if not len(gp):
        return None
    return float(np.mean(mission.mission_crs().crs_to_m(gp.xyz)[:, 2]))


def dem_region(mission, dem_path):
    """The region of the DEM ``dem_path`` a mission uses (for
    :meth:`.terrain.Dem.open`): the flights of its strips (trajectory or GPS) in the
    mission CRS, with a margin of 1.2 times the largest flying height above the DEM's
    (approximate) lowest point, 500 m .. 20 km: rays up to 50 deg off nadir. None
    (the whole DEM) when no strip has a flight record."""
    tracks = [flight_track_crs(mission, s) for s in mission.strip_names]
    pts = [t[1] for t in tracks if t is not None]
    if not pts:
        return None
    xyz = np.concatenate(pts)
    lo, _ = approx_height_range(dem_path)
    lo = lo if np.isfinite(lo) else -500.0
    margin = float(np.clip(1.2 * (np.nanmax(xyz[:, 2]) - lo), 500.0, 20_000.0))
    return mission.crs, xyz[:, :2], margin


def mission_surface(mission, dem_path=None):
    """The surface the desktop casts rays on: a DEM (any GDAL raster of ellipsoidal
    heights, resampled into the m frame, `TerrainSurface`), else the horizontal plane
    through the mean of the ground points, else the plane U = 0 (the mission origin's
    height)."""
    if dem_path:
        try:
            dem = Dem.open(dem_path, region=dem_region(mission, dem_path))
        except ValueError as exc:
            raise InputError(str(exc)) from None
        return TerrainSurface(dem, mission.frame())
    u = mean_ground_height_m(mission)
    return HorizontalPlane(0.0 if u is None else u)


def flight_track_crs(mission, strip, max_points=2000):
    """(times (K,), points (K,3)) of a strip's whole flight in the mission CRS: the
    stored trajectory of the IMU centre, else the GPS antenna record; decimated to at
    most ``max_points``. None when the strip has neither."""
    rec = mission.trajectory(strip)
    if rec is None:
        rec = mission.gps(strip)
    if rec is None:
        return None
    step = max(1, len(rec.time) // max_points)
    idx = np.unique(np.append(np.arange(0, len(rec.time), step), len(rec.time) - 1))
    x, y, h = mission.mission_crs().geodetic_to_crs(rec.lat[idx], rec.lon[idx], rec.h[idx])
    return np.asarray(rec.time[idx], float), np.column_stack([x, y, h])
