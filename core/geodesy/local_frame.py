"""The adjustment frame m (docs/formats.md, section 1): East-North-Up tangent plane at the origin."""
from __future__ import annotations

import numpy as np

from .ellipsoid import ecef_to_geodetic, enu_to_ecef_matrix, geodetic_to_ecef, ned_to_ecef_matrix


class LocalFrame:
    """Cartesian ENU frame m tangent to WGS84 at (lat0, lon0, h0) (rad, rad, m).

    ``x_m = R_e^m (x_e - x0_e)``; R_e^m is constant. R_n^m(lat, lon) = R_e^m R_n^e(lat, lon)
    is rigorous (no flat-earth approximation).
    """

    def __init__(self, lat0, lon0, h0):
        self.lat0, self.lon0, self.h0 = float(lat0), float(lon0), float(h0)
        self.origin_ecef = geodetic_to_ecef(self.lat0, self.lon0, self.h0)
        self.R_e_m = enu_to_ecef_matrix(self.lat0, self.lon0).T

    def __repr__(self):
        return (f"LocalFrame(lat0={np.degrees(self.lat0):.9f} deg, "
                f"lon0={np.degrees(self.lon0):.9f} deg, h0={self.h0:.3f} m)")

    # einsum, not BLAS: threaded BLAS kernels may round differently from run to run,
    # and the simulator promises byte-identical files for a seed
    def ecef_to_m(self, xyz):
        return np.einsum("ij,...j->...i", self.R_e_m, np.asarray(xyz, float) - self.origin_ecef)

    def m_to_ecef(self, xm):
        return np.einsum("ji,...j->...i", self.R_e_m, np.asarray(xm, float)) + self.origin_ecef

    def geodetic_to_m(self, lat, lon, h):
        return self.ecef_to_m(geodetic_to_ecef(lat, lon, h))

    def m_to_geodetic(self, xm):
        return ecef_to_geodetic(self.m_to_ecef(xm))

    def R_n_m(self, lat, lon):
        """R_n^m (...,3,3) at geodetic lat, lon (rad)."""
        return self.R_e_m @ ned_to_ecef_matrix(lat, lon)

    def vector_e_to_m(self, v):
        return np.einsum("ij,...j->...i", self.R_e_m, np.asarray(v, float))
