"""WGS84 ellipsoid: geodetic <-> ECEF (EPSG:4978) and the local level rotations.

Latitude and longitude in radians, heights ellipsoidal in metres. Reference:
NIMA TR8350.2 (WGS84 constants); Bowring (1976) for the inverse.
"""
from __future__ import annotations

import numpy as np

A = 6378137.0                      # semi-major axis (m)
F = 1.0 / 298.257223563            # flattening
B = A * (1.0 - F)                  # semi-minor axis (m)
E2 = F * (2.0 - F)                 # first eccentricity squared
EP2 = E2 / (1.0 - E2)              # second eccentricity squared
OMEGA_E = 7.292115e-5              # Earth rotation rate (rad/s)
GM = 3.986004418e14                # gravitational constant (m^3/s^2)


def prime_vertical_radius(lat):
    """N(lat), the radius of curvature in the prime vertical (m)."""
    return A / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)


def meridian_radius(lat):
    """M(lat), the radius of curvature in the meridian (m)."""
    return A * (1.0 - E2) / (1.0 - E2 * np.sin(lat) ** 2) ** 1.5


def geodetic_to_ecef(lat, lon, h):
    """ECEF (N,3) of geodetic lat, lon (rad) and ellipsoidal height h (m)."""
    lat, lon, h = np.broadcast_arrays(*(np.asarray(v, float) for v in (lat, lon, h)))
    n = prime_vertical_radius(lat)
    cl = np.cos(lat)
    return np.stack([(n + h) * cl * np.cos(lon), (n + h) * cl * np.sin(lon),
                     (n * (1.0 - E2) + h) * np.sin(lat)], axis=-1)


def ecef_to_geodetic(xyz):
    """Geodetic (lat, lon, h) of ECEF points (...,3); sub-micrometre for |h| < 100 km.

    Bowring's parametric-latitude formula, iterated twice (Bowring 1976).
    """
    xyz = np.asarray(xyz, float)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    beta = np.arctan2(z, (1.0 - F) * p)
    for _ in range(3):
        lat = np.arctan2(z + EP2 * B * np.sin(beta) ** 3, p - E2 * A * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - F) * np.sin(lat), np.cos(lat))
    sl, cl = np.sin(lat), np.cos(lat)
    h = p * cl + z * sl - A * np.sqrt(1.0 - E2 * sl * sl)
    return lat, lon, h


def ned_to_ecef_matrix(lat, lon):
    """R_n^e (...,3,3): columns are north, east, down unit vectors in e."""
    lat, lon = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float))
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    R = np.empty(lat.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = -sl * co, -so, -cl * co
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = -sl * so, co, -cl * so
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = cl, 0.0, -sl
    return R


def enu_to_ecef_matrix(lat, lon):
    """R_enu^e (...,3,3): columns are east, north, up unit vectors in e."""
    R = ned_to_ecef_matrix(lat, lon)
    return np.stack([R[..., 1], R[..., 0], -R[..., 2]], axis=-1)
