"""rectified_measurements.csv (docs/formats.md, section 5) <-> :class:`RectifiedMeasurements`.

``id,strip,channel,x,y,h,sigma_m``: a point measured in a rectified image of channel
``channel`` of strip ``strip``, given as the point (x, y, h) of the image's plane in the
mission CRS (h = the image's ``THREELINE_PLANE_H``, ellipsoidal, m). ``sigma_m``
(optional, CRS units, > 0) is the standard deviation of x and of y; an empty cell or
no column means "0.3 px of the original strip at that point" (NaN here).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .csv_table import read_csv, write_csv

HEADER = ("id", "strip", "channel", "x", "y", "h")
_EMPTY = "\x00"          # read_csv default of empty sigma_m cells (no file holds a NUL)


@dataclass
class RectifiedMeasurements:
    """Plane measurements: ``ids``, ``strip``, ``channel`` (N,) str; ``xyz`` (N,3) mission
    CRS; ``sigma_m`` (N,) (NaN: not given); ``files`` / ``lines``: where each row came
    from (None when built in memory)."""

    ids: np.ndarray
    strip: np.ndarray
    channel: np.ndarray
    xyz: np.ndarray
    sigma_m: np.ndarray | None = None
    files: np.ndarray | None = None
    lines: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.ids)
        for k in ("ids", "strip", "channel"):
            setattr(self, k, np.asarray(getattr(self, k), dtype=object))
        self.xyz = np.asarray(self.xyz, float).reshape(-1, 3)
        self.sigma_m = (np.full(n, np.nan) if self.sigma_m is None
                        else np.broadcast_to(np.asarray(self.sigma_m, float), (n,)).copy())
        for k in ("strip", "channel", "xyz", "sigma_m"):
            if len(getattr(self, k)) != n:
                raise ValueError(f"rectified measurements: {k} has {len(getattr(self, k))} rows, ids has {n}")

    def __len__(self):
        return len(self.ids)

    def subset(self, mask) -> "RectifiedMeasurements":
        return subset_rows(self, mask)


def subset_rows(table, mask):
    """A copy of a dataclass of per-row arrays (None fields stay None) with the rows ``mask``."""
    return type(table)(**{f.name: None if getattr(table, f.name) is None else getattr(table, f.name)[mask]
                          for f in fields(table)})


def read_rectified_measurements(path) -> RectifiedMeasurements:
    """Read rectified_measurements.csv strictly (errors name file, physical line and
    column): numbers finite, ``sigma_m`` positive where given, the same
    (strip, id, channel) only once."""
    t = read_csv(path, required=HEADER, optional=("sigma_m",), text=("id", "strip", "channel", "sigma_m"),
                 defaults={"sigma_m": _EMPTY}, min_rows=0)
    sig = np.full(len(t), np.nan)
    for i, v in enumerate(t["sigma_m"]):
        if v == _EMPTY:                   # empty cell or no column: the default weight
            continue
        try:
            sig[i] = float(v)
        except ValueError:
            raise t.error(i, "sigma_m", f"value '{v}' is not a number") from None
        if not np.isfinite(sig[i]) or sig[i] <= 0:
            raise t.error(i, "sigma_m", f"sigma_m must be a positive number, got '{v}'")
    seen = {}
    for i in range(len(t)):
        key = (t["strip"][i], t["id"][i], t["channel"][i])
        if key in seen:
            raise t.error(i, "id", f"point '{key[1]}' measured twice in strip '{key[0]}' channel "
                          f"'{key[2]}' (first on line {seen[key]})")
        seen[key] = int(t.lines[i])
    xyz = np.column_stack([t["x"], t["y"], t["h"]]) if len(t) else np.zeros((0, 3))
    return RectifiedMeasurements(t["id"], t["strip"], t["channel"], xyz, sig,
                                 np.full(len(t), path, dtype=object), t.lines)


def write_rectified_measurements(path, m: RectifiedMeasurements, sigma_format=".6g"):
    """Write rectified_measurements.csv atomically (no comment line; the ``sigma_m``
    column only when some sigma is given, empty cells where none is)."""
    header = list(HEADER)
    cols = [list(m.ids), list(m.strip), list(m.channel), *m.xyz.T]
    if np.isfinite(m.sigma_m).any():
        header.append("sigma_m")
        cols.append(["" if not np.isfinite(s) else format(float(s), sigma_format) for s in m.sigma_m])
    write_csv(path, header, cols)
