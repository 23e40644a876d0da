"""The measurement store: a GeoPackage (SQLite) holding the operator's image measurements.

Table ``measurements`` (a GeoPackage attributes table): ``point_id, strip, channel,
line, sample, sigma_px, source`` (the columns of measurements.csv, docs/formats.md, section 5),
``plane_x, plane_y, plane_h`` (the point on the rectified image's plane in the
mission CRS when it was measured in a rectified view, else NULL) and ``updated``
(UTC, ISO 8601); (strip, point_id, channel) is unique. Table ``threeline_points``:
the ids of tie and new points the operator created (``point_id, role``), which the
mission's ground_points.csv does not know.

The store runs in WAL mode and every change is one committed transaction
(``synchronous=FULL``): a measurement is on disk when :meth:`put` returns, whatever
happens to the process afterwards. Plain ``sqlite3``; the GeoPackage frame (its
system tables) is written once by OGR so that QGIS opens the file as a layer.

Default place (:func:`default_store_path`): ``<mission name>.threeline.gpkg`` beside
the QGIS project file, or in the user's profile data folder when the project is not
saved; never inside the mission folder unless the user chooses that path.
"""
from __future__ import annotations

import datetime as _dt
import os
import sqlite3
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, OutputError
from ..io.measurements_io import DEFAULT_SIGMA_PX, SOURCES, Measurements, read_measurements, write_measurements
from ..io.rectified_measurements_io import (RectifiedMeasurements, read_rectified_measurements,
                                            write_rectified_measurements)

TABLE = "measurements"
POINTS_TABLE = "threeline_points"
SUFFIX = ".threeline.gpkg"
_COLUMNS = ("point_id", "strip", "channel", "line", "sample", "sigma_px", "source", "plane_x", "plane_y",
            "plane_h", "updated")


@dataclass(frozen=True)
class Measurement:
    """One image observation: ``point_id`` in ``strip``/``channel`` at (``line``,
    ``sample``) px of the original strip (docs/formats.md, section 4); ``plane``: (x, y, h) in
    the mission CRS when measured in a rectified image, else None."""

    point_id: str
    strip: str
    channel: str
    line: float
    sample: float
    sigma_px: float = DEFAULT_SIGMA_PX
    source: str = "manual"
    plane: tuple | None = None

    @property
    def key(self):
        return (self.strip, self.point_id, self.channel)


def default_store_path(mission_path, project_path=None, profile_folder=None) -> str:
    """``<mission name>.threeline.gpkg`` beside ``project_path`` (a saved .qgz/.qgs),
    else in ``profile_folder``/threeline; the mission name is the name of the folder
    holding mission.json."""
    mission_path = os.path.abspath(os.fspath(mission_path))
    folder = os.path.dirname(mission_path) if mission_path.lower().endswith(".json") else mission_path
    name = os.path.basename(folder.rstrip(os.sep)) or "mission"
    if project_path:
        base = os.path.dirname(os.path.abspath(os.fspath(project_path)))
    elif profile_folder:
        base = os.path.join(os.fspath(profile_folder), "threeline")
    else:
        raise OutputError("no place for the measurement store: save the project or choose a file")
    return os.path.join(base, name + SUFFIX)


def _create_geopackage(path):
    """An empty GeoPackage with the two attribute tables (OGR writes the system tables)."""
    from osgeo import gdal, ogr
    gdal.UseExceptions()
    tmp = path + ".creating.gpkg"
    if os.path.exists(tmp):
        os.remove(tmp)
    try:
        ds = ogr.GetDriverByName("GPKG").CreateDataSource(tmp)
    except RuntimeError as exc:
        raise OutputError(f"{path}: cannot create the measurement store: {exc}") from None
    lyr = ds.CreateLayer(TABLE, geom_type=ogr.wkbNone)
    for name, kind in (("point_id", ogr.OFTString), ("strip", ogr.OFTString), ("channel", ogr.OFTString),
                       ("line", ogr.OFTReal), ("sample", ogr.OFTReal), ("sigma_px", ogr.OFTReal),
                       ("source", ogr.OFTString), ("plane_x", ogr.OFTReal), ("plane_y", ogr.OFTReal),
                       ("plane_h", ogr.OFTReal), ("updated", ogr.OFTString)):
        lyr.CreateField(ogr.FieldDefn(name, kind))
    pts = ds.CreateLayer(POINTS_TABLE, geom_type=ogr.wkbNone)
    pts.CreateField(ogr.FieldDefn("point_id", ogr.OFTString))
    pts.CreateField(ogr.FieldDefn("role", ogr.OFTString))
    ds = None
    con = sqlite3.connect(tmp)
    with con:
        con.execute(f"CREATE UNIQUE INDEX IF NOT EXISTS {TABLE}_key ON {TABLE} (strip, point_id, channel)")
        con.execute(f"CREATE UNIQUE INDEX IF NOT EXISTS {POINTS_TABLE}_key ON {POINTS_TABLE} (point_id)")
    con.close()
    os.replace(tmp, path)


class MeasurementStore:
    """Read and change the measurements of one store file (see the module docstring).
    Use as a context manager or call :meth:`close`."""

    def __init__(self, path):
        self.path = os.path.abspath(os.fspath(path))
        if not os.path.exists(self.path):
            os.makedirs(os.path.dirname(self.path), exist_ok=True)
            for side in ("-wal", "-shm"):       # left by a deleted store: they would corrupt the new one
                if os.path.exists(self.path + side):
                    os.remove(self.path + side)
            _create_geopackage(self.path)
        try:
            self._con = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            self._con.execute("PRAGMA journal_mode=WAL")
            self._con.execute("PRAGMA synchronous=FULL")
            names = {r[0] for r in self._con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{self.path}: not a measurement store (SQLite): {exc}") from None
        if TABLE not in names or POINTS_TABLE not in names:
            self._con.close()
            raise InputError(f"{self.path}: not a ThreeLine measurement store (no table '{TABLE}')")

    def close(self):
        if self._con is not None:
            self._con.close()
            self._con = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # reading -------------------------------------------------------------------
    @staticmethod
    def _row(r) -> Measurement:
        plane = None if r[7] is None else (float(r[7]), float(r[8]), float(r[9]))
        return Measurement(r[0], r[1], r[2], float(r[3]), float(r[4]), float(r[5]), r[6], plane)

    def get(self, strip, point_id, channel) -> Measurement | None:
        r = self._con.execute(f"SELECT {', '.join(_COLUMNS)} FROM {TABLE} WHERE strip=? AND point_id=? "
                              "AND channel=?", (strip, point_id, channel)).fetchone()
        return None if r is None else self._row(r)

    def all(self, strip=None) -> list:
        """Every measurement (of ``strip``), ordered by point, strip, channel."""
        sql = f"SELECT {', '.join(_COLUMNS)} FROM {TABLE}"
        args = ()
        if strip is not None:
            sql += " WHERE strip=?"
            args = (strip,)
        return [self._row(r) for r in self._con.execute(sql + " ORDER BY point_id, strip, channel", args)]

    def __len__(self):
        return self._con.execute(f"SELECT COUNT(*) FROM {TABLE}").fetchone()[0]

    def measurements(self) -> Measurements:
        """All measurements as :class:`Measurements` (the adjustment's input)."""
        rows = self.all()
        if not rows:
            return Measurements.empty()
        return Measurements([m.point_id for m in rows], [m.strip for m in rows], [m.channel for m in rows],
                            [m.line for m in rows], [m.sample for m in rows], [m.sigma_px for m in rows],
                            [m.source for m in rows])

    def points(self) -> dict:
        """{point_id: role} of the points created in the store (tie, new)."""
        return dict(self._con.execute(f"SELECT point_id, role FROM {POINTS_TABLE} ORDER BY point_id"))

    # changing: one committed transaction each ---------------------------------------
    def put(self, m: Measurement) -> Measurement | None:
        """Insert or replace the measurement of ``m.key``; returns the one it replaced."""
        if not (np.isfinite(m.line) and np.isfinite(m.sample)):
            raise InputError(f"measurement {m.point_id} {m.strip}/{m.channel}: line and sample must be finite")
        if not (m.sigma_px > 0):
            raise InputError(f"measurement {m.point_id} {m.strip}/{m.channel}: sigma_px must be positive")
        if m.source not in SOURCES:
            raise InputError(f"measurement {m.point_id}: source '{m.source}' is not one of {', '.join(SOURCES)}")
        plane = m.plane if m.plane is not None else (None, None, None)
        now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        with self._transaction():
            old = self.get(*m.key)
            self._con.execute(f"DELETE FROM {TABLE} WHERE strip=? AND point_id=? AND channel=?", m.key)
            self._con.execute(f"INSERT INTO {TABLE} ({', '.join(_COLUMNS)}) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                              (m.point_id, m.strip, m.channel, float(m.line), float(m.sample), float(m.sigma_px),
                               m.source, *[None if v is None else float(v) for v in plane], now))
        return old

    def delete(self, strip, point_id, channel) -> Measurement | None:
        """Remove a measurement; returns it (None when there was none)."""
        with self._transaction():
            old = self.get(strip, point_id, channel)
            self._con.execute(f"DELETE FROM {TABLE} WHERE strip=? AND point_id=? AND channel=?",
                              (strip, point_id, channel))
        return old

    def add_point(self, point_id, role="new"):
        with self._transaction():
            self._con.execute(f"INSERT OR REPLACE INTO {POINTS_TABLE} (point_id, role) VALUES (?, ?)",
                              (point_id, role))

    def remove_point(self, point_id):
        with self._transaction():
            self._con.execute(f"DELETE FROM {POINTS_TABLE} WHERE point_id=?", (point_id,))

    def _transaction(self):
        con = self._con

        class _Tx:
            def __enter__(self):
                con.execute("BEGIN IMMEDIATE")

            def __exit__(self, exc_type, exc, tb):
                con.execute("COMMIT" if exc_type is None else "ROLLBACK")
                return False
        return _Tx()

    # exchange with the documented files --------------------------------------------------------
    def import_csv(self, path, replace=True) -> int:
        """Add the rows of a measurements.csv (strictly read) in one transaction;
        ``replace``: an existing (strip, id, channel) is overwritten, else kept.
        Returns the number of rows written."""
        m = read_measurements(path)
        rows = [Measurement(m.ids[i], m.strip[i], m.channel[i], float(m.line[i]), float(m.sample[i]),
                            float(m.sigma_px[i]), m.source[i]) for i in range(len(m))]
        return self._put_many(rows, replace)

    def import_rectified_csv(self, path, to_strip, replace=True) -> int:
        """Add the rows of a rectified_measurements.csv; ``to_strip(strip, channel,
        xyz (N,3) mission CRS)`` -> (lines, samples, ok) brings the plane points into
        the original strip (ground-to-image). A row that does not project is an error
        naming its line."""
        r = read_rectified_measurements(path)
        rows = []
        for (strip, channel) in sorted(set(zip(r.strip, r.channel))):
            k = np.flatnonzero((r.strip == strip) & (r.channel == channel))
            lines, samples, ok = to_strip(strip, channel, r.xyz[k])
            if not np.all(ok):
                i = k[int(np.argmin(ok))]
                raise InputError(f"{path}: point '{r.ids[i]}' ({strip}/{channel}) does not project into the strip")
            for j, i in enumerate(k):
                rows.append(Measurement(r.ids[i], strip, channel, float(lines[j]), float(samples[j]),
                                        DEFAULT_SIGMA_PX, "manual", tuple(float(v) for v in r.xyz[i])))
        return self._put_many(rows, replace)

    def _put_many(self, rows, replace):
        now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        verb = "INSERT OR REPLACE" if replace else "INSERT OR IGNORE"
        with self._transaction():
            n = 0
            for m in rows:
                plane = m.plane if m.plane is not None else (None, None, None)
                n += self._con.execute(f"{verb} INTO {TABLE} ({', '.join(_COLUMNS)}) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                                  (m.point_id, m.strip, m.channel, m.line, m.sample, m.sigma_px, m.source,
                                   *plane, now)).rowcount
            return n

    def export_csv(self, path) -> int:
        """Write every measurement as measurements.csv (docs/formats.md); returns the row count."""
        m = self.measurements()
        write_measurements(path, m)
        return len(m)

    def export_rectified_csv(self, path) -> int:
        """Write the measurements made in rectified images (those with a plane point)
        as rectified_measurements.csv; returns the row count."""
        rows = [m for m in self.all() if m.plane is not None]
        r = RectifiedMeasurements(np.array([m.point_id for m in rows], object),
                                  np.array([m.strip for m in rows], object),
                                  np.array([m.channel for m in rows], object),
                                  np.array([m.plane for m in rows], float).reshape(-1, 3),
                                  np.full(len(rows), np.nan))
        write_rectified_measurements(path, r)
        return len(rows)
