"""rectified_measurements.csv (SPEC section 5) <-> :class:`RectifiedMeasurements`.

``id,strip,channel,x,y,h,sigma_m``: the measured point on the rectified image's
plane in the mission CRS (h = the image's ``THREELINE_PLANE_H``); ``sigma_m``
optional (empty: weighted as 0.3 px of the original strip, recorded here as NaN).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .csv_table import read_csv, write_csv

_NONE = "\x00none"     # marks an empty sigma_m cell (the reader's default)


@dataclass
class RectifiedMeasurements:
    """``ids``, ``strip``, ``channel`` (N,) str; ``xyz`` (N,3) mission CRS; ``sigma_m``
    (N,) m or NaN (not given)."""

    ids: np.ndarray
    strip: np.ndarray
    channel: np.ndarray
    xyz: np.ndarray
    sigma_m: np.ndarray

    def __len__(self):
        return len(self.ids)


def read_rectified_measurements(path) -> RectifiedMeasurements:
    """Read rectified_measurements.csv strictly (a positive ``sigma_m`` where given,
    the same (strip, id, channel) only once)."""
    t = read_csv(path, required=("id", "strip", "channel", "x", "y", "h"), optional=("sigma_m",),
                 text=("id", "strip", "channel", "sigma_m"), defaults={"sigma_m": _NONE}, min_rows=0)
    sig = np.full(len(t), np.nan)
    for i, v in enumerate(t["sigma_m"]):
        if v == _NONE:
            continue
        try:
            sig[i] = float(v)
        except ValueError:
            raise t.error(i, "sigma_m", f"sigma_m '{v}' is not a number") from None
        if not (np.isfinite(sig[i]) and sig[i] > 0):
            raise t.error(i, "sigma_m", f"sigma_m must be a positive number, got '{v}'")
    seen = {}
    for i in range(len(t)):
        key = (t["strip"][i], t["id"][i], t["channel"][i])
        if key in seen:
            raise t.error(i, "id", f"point '{key[1]}' measured twice in strip '{key[0]}' channel "
                          f"'{key[2]}' (first on line {seen[key]})")
        seen[key] = int(t.lines[i])
    return RectifiedMeasurements(np.asarray(t["id"], object), np.asarray(t["strip"], object),
                                 np.asarray(t["channel"], object),
                                 np.column_stack([t["x"], t["y"], t["h"]]), sig)


def write_rectified_measurements(path, m: RectifiedMeasurements, comments=()):
    """Write rectified_measurements.csv atomically (``sigma_m`` empty where NaN)."""
    sig = ["" if not np.isfinite(s) else repr(float(s)) for s in m.sigma_m]
    write_csv(path, ["id", "strip", "channel", "x", "y", "h", "sigma_m"],
              [list(m.ids), list(m.strip), list(m.channel), m.xyz[:, 0], m.xyz[:, 1], m.xyz[:, 2], sig],
              comments=comments)
