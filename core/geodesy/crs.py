"""The mission CRS (x, y and ellipsoidal height) <-> geodetic WGS84 <-> m, through OSR.

Reading of docs/formats.md, section 1: user coordinates are in the mission CRS with ellipsoidal
heights. The plane coordinates are converted to latitude/longitude of the CRS's own
geographic base CRS (no datum shift is applied: docs/formats.md treats its heights as WGS84
ellipsoidal heights, so the geographic base is taken as WGS84-compatible, which for
ETRS89/GRS80 holds to well below a millimetre in the ellipsoid and at the decimetre
level in realisation, the usual convention of GNSS-based photogrammetry).
"""
from __future__ import annotations

import numpy as np
from osgeo import osr

from .local_frame import LocalFrame

osr.UseExceptions()


def spatial_reference(crs_text: str) -> osr.SpatialReference:
    """OSR SpatialReference from "EPSG:nnnn", WKT or PROJ text, traditional x/y order."""
    srs = osr.SpatialReference()
    try:
        srs.SetFromUserInput(str(crs_text))
    except RuntimeError as exc:
        raise ValueError(f"unknown CRS {crs_text!r}: {exc}") from None
    srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    return srs


class MissionCrs:
    """Transforms between the mission CRS and the m frame of ``frame``."""

    def __init__(self, crs_text: str, frame: LocalFrame | None = None):
        self.crs_text = str(crs_text)
        self.srs = spatial_reference(crs_text)
        geog = self.srs.CloneGeogCS()
        geog.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
        self.is_geographic = bool(self.srs.IsGeographic())
        self._to_geog = osr.CoordinateTransformation(self.srs, geog)
        self._from_geog = osr.CoordinateTransformation(geog, self.srs)
        self.frame = frame

    def wkt(self) -> str:
        return self.srs.ExportToWkt()

    def crs_to_geodetic(self, x, y, h):
        """(lat, lon, h) in rad/m of mission CRS coordinates."""
        x, y, h = (np.atleast_1d(np.asarray(v, float)) for v in np.broadcast_arrays(x, y, h))
        if self.is_geographic:
            return np.radians(y), np.radians(x), h
        pts = np.asarray(self._to_geog.TransformPoints(np.column_stack([x, y]).tolist()))
        return np.radians(pts[:, 1]), np.radians(pts[:, 0]), h

    def geodetic_to_crs(self, lat, lon, h):
        """Mission CRS (x, y, h) of geodetic lat, lon (rad) and height."""
        lat, lon, h = (np.atleast_1d(np.asarray(v, float)) for v in np.broadcast_arrays(lat, lon, h))
        if self.is_geographic:
            return np.degrees(lon), np.degrees(lat), h
        pts = np.asarray(self._from_geog.TransformPoints(
            np.column_stack([np.degrees(lon), np.degrees(lat)]).tolist()))
        return pts[:, 0], pts[:, 1], h

    def crs_to_m(self, xyz):
        """m-frame coordinates (N,3) of mission CRS points (N,3)."""
        xyz = np.atleast_2d(np.asarray(xyz, float))
        return self._need_frame().geodetic_to_m(*self.crs_to_geodetic(xyz[:, 0], xyz[:, 1], xyz[:, 2]))

    def m_to_crs(self, xm):
        """Mission CRS points (N,3) of m-frame coordinates (N,3)."""
        lat, lon, h = self._need_frame().m_to_geodetic(np.atleast_2d(np.asarray(xm, float)))
        return np.column_stack(self.geodetic_to_crs(lat, lon, h))

    def _need_frame(self) -> LocalFrame:
        if self.frame is None:
            raise ValueError("MissionCrs has no local frame (mission origin) set")
        return self.frame
