"""ground_points.csv (docs/formats.md, section 5) <-> :class:`GroundPoints`.

``id,x,y,z,sigma_x,sigma_y,sigma_z,role`` in the mission CRS (z ellipsoidal height, m;
sigmas in the CRS units, m for projected CRSs), role ``control`` or ``check``.
The same reader reads adjustment ``points.csv`` (extra ``rays`` column, other roles)
with ``roles=None``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .csv_table import read_csv, write_csv

ROLES = ("control", "check")


@dataclass
class GroundPoints:
    """Points in the mission CRS. ``ids`` (N,) str, ``xyz`` (N,3), ``sigma`` (N,3),
    ``role`` (N,) str; ``lines``: physical line per point (None if not read);
    ``extra``: other columns of the file, name -> array of str."""

    ids: np.ndarray
    xyz: np.ndarray
    sigma: np.ndarray
    role: np.ndarray
    path: str | None = None
    lines: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.ids = np.asarray(self.ids, dtype=object)
        self.xyz = np.asarray(self.xyz, float).reshape(-1, 3)
        self.sigma = np.asarray(self.sigma, float).reshape(-1, 3)
        self.role = np.asarray(self.role, dtype=object)

    def __len__(self):
        return len(self.ids)

    def index(self, point_id) -> int:
        """Row of ``point_id`` (KeyError if absent)."""
        if not hasattr(self, "_index") or len(self._index) != len(self.ids):
            self._index = {p: i for i, p in enumerate(self.ids)}
        return self._index[point_id]

    def __contains__(self, point_id):
        try:
            self.index(point_id)
            return True
        except KeyError:
            return False

    def mask(self, role):
        return self.role == role

    @classmethod
    def empty(cls):
        return cls(np.array([], dtype=object), np.zeros((0, 3)), np.zeros((0, 3)),
                   np.array([], dtype=object))


def read_ground_points(path, roles=ROLES, extra_columns=()) -> GroundPoints:
    """Read ground_points.csv strictly: duplicate ids, unknown roles and negative sigmas
    are errors. ``roles=None`` accepts any role; ``extra_columns`` are read as text."""
    t = read_csv(path, required=("id", "x", "y", "z", "sigma_x", "sigma_y", "sigma_z", "role"),
                 optional=tuple(extra_columns), text=("id", "role") + tuple(extra_columns), min_rows=0)
    ids, role = t["id"], t["role"]
    seen = {}
    for i, p in enumerate(ids):
        if p in seen:
            raise t.error(i, "id", f"duplicate point id '{p}' (first on line {seen[p]})")
        seen[p] = int(t.lines[i])
        if roles is not None and role[i] not in roles:
            raise t.error(i, "role", f"role '{role[i]}' is not one of " + ", ".join(roles))
    for c in ("sigma_x", "sigma_y", "sigma_z"):
        if np.any(t[c] < 0):
            i = int(np.argmax(t[c] < 0))
            raise t.error(i, c, f"negative sigma {t[c][i]!r}")
    return GroundPoints(ids, np.column_stack([t["x"], t["y"], t["z"]]),
                        np.column_stack([t["sigma_x"], t["sigma_y"], t["sigma_z"]]), role,
                        path=path, lines=t.lines,
                        extra={c: t[c] for c in extra_columns if t.has_column(c)})


def write_ground_points(path, points: GroundPoints, extra=None):
    """Write ground_points.csv (or points.csv with ``extra={"rays": [...]}``) atomically."""
    extra = dict(points.extra if extra is None else extra)
    header = ["id", "x", "y", "z", "sigma_x", "sigma_y", "sigma_z", "role", *extra]
    cols = [list(points.ids), *points.xyz.T, *points.sigma.T, list(points.role),
            *[list(v) for v in extra.values()]]
    write_csv(path, header, cols)
