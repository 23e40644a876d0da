"""WGS84 normal gravity: Somigliana's closed formula with the second-order height term.

NIMA TR8350.2, eq. 4-1 and 4-3. Latitude in radians, h ellipsoidal (m), result m/s^2.
"""
from __future__ import annotations

import numpy as np

from .ellipsoid import A, B, E2, F, GM, OMEGA_E, ned_to_ecef_matrix

GAMMA_E = 9.7803253359             # normal gravity at the equator (m/s^2)
GAMMA_P = 9.8321849378             # at the poles
K_SOMIGLIANA = (B * GAMMA_P) / (A * GAMMA_E) - 1.0
M_RATIO = OMEGA_E ** 2 * A ** 2 * B / GM


def normal_gravity(lat, h=0.0):
    """Magnitude of normal gravity (m/s^2) at geodetic latitude lat and height h."""
    s2 = np.sin(np.asarray(lat, float)) ** 2
    h = np.asarray(h, float)
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h ** 2 / A ** 2)


def gravity_ned(lat, h=0.0):
    """Normal gravity vector in n (N,3): (0, 0, gamma) along the geodetic normal, down.

    The deflection of normal gravity from the ellipsoid normal with height (order
    1e-9 h sin 2 lat rad) is neglected.
    """
    g = normal_gravity(lat, h)
    out = np.zeros(np.shape(g) + (3,))
    out[..., 2] = g
    return out


def gravity_ecef(lat, lon, h=0.0):
    """Normal gravity vector in e (N,3): R_n^e (0, 0, gamma)."""
    return np.einsum("...ij,...j->...i", ned_to_ecef_matrix(lat, lon), gravity_ned(lat, h))
