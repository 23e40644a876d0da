"""gps.csv (docs/formats.md, section 5) <-> :class:`GpsRecord`: antenna phase centre positions.

Geodetic form ``time,lat,lon,h`` (deg, deg, m; optional ``sigma_n,sigma_e,sigma_u``
in m) or ECEF form ``time,x,y,z`` (m, EPSG:4978; optional ``sigma_x,sigma_y,sigma_z``).
The record holds both representations: lat/lon in radians, h and ecef in metres.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..geodesy.ellipsoid import A, ecef_to_geodetic, geodetic_to_ecef
from ._checks import check_gaps, check_increasing
from .csv_table import read_csv, read_header, write_csv
from .errors import MissionFileError, add_problem

GEODETIC_SIGMAS = ("sigma_n", "sigma_e", "sigma_u")
ECEF_SIGMAS = ("sigma_x", "sigma_y", "sigma_z")


@dataclass
class GpsRecord:
    """Antenna positions. ``kind``: "geodetic" | "ecef" (the file's form);
    ``lat``, ``lon`` (rad), ``h`` (m, ellipsoidal); ``ecef`` (N,3) m; ``sigmas`` (N,3) m
    or None, in the frame ``sigma_frame`` ("neu" for geodetic files: north, east, up;
    "ecef" for ECEF files); ``lines``: physical line of every row or None."""

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    ecef: np.ndarray
    kind: str = "geodetic"
    sigmas: np.ndarray | None = None
    sigma_frame: str | None = None
    path: str | None = None
    lines: np.ndarray | None = None
    problems: list = field(default_factory=list)

    def __len__(self):
        return self.time.size

    def subset(self, mask) -> "GpsRecord":
        """The rows selected by ``mask`` (boolean or indices), same kind and frames."""
        return dataclasses.replace(
            self, time=self.time[mask], lat=self.lat[mask], lon=self.lon[mask], h=self.h[mask],
            ecef=self.ecef[mask], sigmas=None if self.sigmas is None else self.sigmas[mask],
            lines=None if self.lines is None else self.lines[mask], problems=list(self.problems))

    @classmethod
    def from_geodetic(cls, time, lat, lon, h, sigmas_neu=None, **kw):
        """Record from lat, lon (rad), h (m); ``sigmas_neu`` (N,3) m or None."""
        lat, lon, h = (np.asarray(v, float) for v in (lat, lon, h))
        return cls(np.asarray(time, float), lat, lon, h, geodetic_to_ecef(lat, lon, h), "geodetic",
                   None if sigmas_neu is None else np.asarray(sigmas_neu, float).reshape(-1, 3),
                   None if sigmas_neu is None else "neu", **kw)

    @classmethod
    def from_ecef(cls, time, ecef, sigmas_ecef=None, **kw):
        """Record from ECEF (N,3) m; ``sigmas_ecef`` (N,3) m or None."""
        ecef = np.asarray(ecef, float).reshape(-1, 3)
        lat, lon, h = ecef_to_geodetic(ecef)
        return cls(np.asarray(time, float), lat, lon, h, ecef, "ecef",
                   None if sigmas_ecef is None else np.asarray(sigmas_ecef, float).reshape(-1, 3),
                   None if sigmas_ecef is None else "ecef", **kw)


def looks_like_radians(lat_values, lon_values, time=None, origin=None):
    """Reason string when lat/lon *read as degrees* are probably radians, else None.

    Values beyond +-pi/2 / +-pi cannot be radians. Otherwise, with an ``origin``
    (lat, lon in rad) the degrees reading must lie within 2 degrees of it while the
    radians reading would; without one, the track speed is used: read as degrees an
    aircraft track moving at 20..400 m/s when read as radians but < 3 m/s as degrees.
    """
    lat = np.asarray(lat_values, float)
    lon = np.asarray(lon_values, float)
    if lat.size == 0 or np.any(np.abs(lat) > np.pi / 2) or np.any(np.abs(lon) > np.pi):
        return None
    mlat, mlon = float(np.mean(lat)), float(np.mean(lon))
    if origin is not None:
        olat, olon = np.degrees(origin[0]), np.degrees(origin[1])
        far_deg = abs(mlat - olat) > 2 or abs(((mlon - olon) + 180) % 360 - 180) > 2
        near_rad = (abs(np.degrees(mlat) - olat) < 2
                    and abs(((np.degrees(mlon) - olon) + 180) % 360 - 180) < 2)
        if far_deg and near_rad:
            return (f"mean position ({mlat:.6f}, {mlon:.6f}) is {mlat:.3g}/{mlon:.3g} deg, far from "
                    f"the mission origin ({olat:.4f}, {olon:.4f}) deg, but matches it as radians")
        return None
    if time is not None and lat.size >= 2:
        t = np.asarray(time, float)
        span = t[-1] - t[0]
        if span > 0:
            d = np.hypot(np.diff(lat), np.diff(lon) * np.cos(np.radians(mlat)))
            speed_deg = float(np.sum(d)) * np.pi / 180 * A / span
            speed_rad = float(np.sum(np.hypot(np.diff(lat), np.diff(lon) * np.cos(mlat)))) * A / span
            if speed_deg < 3.0 and 20.0 <= speed_rad <= 400.0:
                return (f"read as degrees the track moves at {speed_deg:.3g} m/s, as radians at "
                        f"{speed_rad:.3g} m/s")
    return None


def read_gps(path, problems=None, origin=None) -> GpsRecord:
    """Read gps.csv (geodetic or ECEF form). Format errors raise MissionFileError;
    findings (latitude/longitude that look like radians: error; time gaps: warning) go
    to ``problems`` and ``record.problems``. ``origin``: mission origin (lat, lon rad)
    for the radians check, if known."""
    header, hline = read_header(path)
    geo = all(c in header for c in ("lat", "lon", "h"))
    xyz = all(c in header for c in ("x", "y", "z"))
    if geo and xyz:
        raise MissionFileError(path, "both lat,lon,h and x,y,z columns: ambiguous GPS form", line=hline)
    if not (geo or xyz):
        raise MissionFileError(path, "not a GPS file: needs time,lat,lon,h or time,x,y,z "
                               f"(header: {','.join(header)})", line=hline)
    local = []
    if geo:
        t = read_csv(path, required=("time", "lat", "lon", "h"), optional=GEODETIC_SIGMAS)
    else:
        t = read_csv(path, required=("time", "x", "y", "z"), optional=ECEF_SIGMAS)
    check_increasing(t)
    names = GEODETIC_SIGMAS if geo else ECEF_SIGMAS
    sig = None
    if any(t.has_column(c) for c in names):
        miss = [c for c in names if not t.has_column(c)]
        if miss:
            raise t.error(None, miss[0], "sigma columns come as a set: " + ",".join(names))
        for c in names:
            if np.any(t[c] < 0):
                i = int(np.argmax(t[c] < 0))
                raise t.error(i, c, f"negative sigma {t[c][i]!r}")
        sig = np.column_stack([t[c] for c in names])
    if geo:
        lat, lon = t["lat"], t["lon"]
        if np.any(np.abs(lat) > 90):
            i = int(np.argmax(np.abs(lat) > 90))
            raise t.error(i, "lat", f"latitude {lat[i]!r} outside -90..90 degrees")
        if np.any(np.abs(lon) > 360):
            i = int(np.argmax(np.abs(lon) > 360))
            raise t.error(i, "lon", f"longitude {lon[i]!r} outside -360..360 degrees")
        why = looks_like_radians(lat, lon, t["time"], origin)
        if why:
            add_problem(local, "error", path, "latitude/longitude look like radians, the file must "
                        f"give degrees: {why}", line=int(t.lines[0]), column="lat")
        rec = GpsRecord.from_geodetic(t["time"], np.radians(lat), np.radians(lon), t["h"], sig,
                                      path=path, lines=t.lines, problems=local)
    else:
        e = np.column_stack([t["x"], t["y"], t["z"]])
        r = np.linalg.norm(e, axis=1)
        if np.any((r < 6.0e6) | (r > 7.0e6)):
            i = int(np.argmax((r < 6.0e6) | (r > 7.0e6)))
            add_problem(local, "error", path, f"ECEF position {r[i]:.6g} m from the Earth's centre: "
                        "not an ECEF position near the Earth's surface", line=int(t.lines[i]), column="x")
        rec = GpsRecord.from_ecef(t["time"], e, sig, path=path, lines=t.lines, problems=local)
    check_gaps(t, local, "GPS")
    if problems is not None:
        problems.extend(local)
    return rec


def write_gps(path, gps: GpsRecord, kind=None):
    """Write gps.csv atomically, in ``kind`` ("geodetic" | "ecef", default the record's
    form). Sigmas are written when present in a matching frame."""
    kind = kind or gps.kind
    if kind == "geodetic":
        header = ["time", "lat", "lon", "h"]
        cols = [gps.time, np.degrees(gps.lat), np.degrees(gps.lon), gps.h]
        if gps.sigmas is not None and gps.sigma_frame == "neu":
            header += list(GEODETIC_SIGMAS)
            cols += [gps.sigmas[:, k] for k in range(3)]
    elif kind == "ecef":
        header = ["time", "x", "y", "z"]
        cols = [gps.time, gps.ecef[:, 0], gps.ecef[:, 1], gps.ecef[:, 2]]
        if gps.sigmas is not None and gps.sigma_frame == "ecef":
            header += list(ECEF_SIGMAS)
            cols += [gps.sigmas[:, k] for k in range(3)]
    else:
        raise ValueError(f"GPS kind must be 'geodetic' or 'ecef', got {kind!r}")
    write_csv(path, header, cols)
