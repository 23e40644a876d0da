"""imu.csv (docs/formats.md, section 5) <-> :class:`ImuRecord`.

Two forms, recognised by the header:

* ``increments``: ``time,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z`` - angle (rad) and
  velocity (m/s) increments in b over the interval from the previous row's time to
  this row's time; the first row only starts the record (its increments are ignored).
* ``rates``: ``time,wx,wy,wz,fx,fy,fz`` - angular rate (rad/s) and specific force
  (m/s^2) samples in b.

Plausibility (reported as problems, the record is still returned): angular rates above
10 rad/s (deg/s given as rad/s, or increments that are rates), specific force whose
median magnitude is far from g (units of g, or increments that are accelerations),
time gaps longer than 5 median intervals (warning).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._checks import check_gaps, check_increasing
from .csv_table import read_csv, read_header, write_csv
from .errors import MissionFileError, add_problem

INCREMENT_COLUMNS = ("dtheta_x", "dtheta_y", "dtheta_z", "dv_x", "dv_y", "dv_z")
RATE_COLUMNS = ("wx", "wy", "wz", "fx", "fy", "fz")
MAX_RATE = 10.0          # rad/s; aircraft do not rotate faster
G = 9.80665


@dataclass
class ImuRecord:
    """IMU data in b (FRD). ``kind`` "increments": ``gyro`` = dtheta (rad), ``accel`` =
    dv (m/s), row i covering (time[i-1], time[i]]; "rates": ``gyro`` = w (rad/s),
    ``accel`` = f (m/s^2) at time[i]. ``lines``: physical line of every row (or None).
    """

    time: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    kind: str = "increments"
    path: str | None = None
    lines: np.ndarray | None = None
    problems: list = field(default_factory=list)

    def __post_init__(self):
        if self.kind not in ("increments", "rates"):
            raise ValueError(f"ImuRecord kind must be 'increments' or 'rates', got {self.kind!r}")
        self.time = np.asarray(self.time, float)
        self.gyro = np.asarray(self.gyro, float).reshape(-1, 3)
        self.accel = np.asarray(self.accel, float).reshape(-1, 3)

    def __len__(self):
        return self.time.size

    def mean_rates(self):
        """(time_mid (N-1,), w (N-1,3) rad/s, f (N-1,3) m/s^2): increments divided by
        their interval (midpoint times); for "rates", interval means of the samples."""
        dt = np.diff(self.time)[:, None]
        tm = 0.5 * (self.time[1:] + self.time[:-1])
        if self.kind == "increments":
            return tm, self.gyro[1:] / dt, self.accel[1:] / dt
        return tm, 0.5 * (self.gyro[1:] + self.gyro[:-1]), 0.5 * (self.accel[1:] + self.accel[:-1])


def read_imu(path, problems=None) -> ImuRecord:
    """Read imu.csv (either form). Format errors raise MissionFileError; plausibility
    findings go to ``problems`` (a list of Problem) and to ``record.problems``."""
    local = []
    header, hdr_line = read_header(path)
    has_inc = all(c in header for c in INCREMENT_COLUMNS)
    has_rate = all(c in header for c in RATE_COLUMNS)
    if has_inc and has_rate:
        raise MissionFileError(path, "both increment (dtheta_*, dv_*) and rate (w*, f*) "
                               "columns: ambiguous IMU form", line=hdr_line)
    if not (has_inc or has_rate):
        mi = [c for c in INCREMENT_COLUMNS if c not in header]
        mr = [c for c in RATE_COLUMNS if c not in header]
        raise MissionFileError(path, "not an IMU file: needs time," + ",".join(INCREMENT_COLUMNS)
                               + " or time," + ",".join(RATE_COLUMNS) + " (missing "
                               + ", ".join(mi if len(mi) <= len(mr) else mr) + ")", line=hdr_line)
    kind = "increments" if has_inc else "rates"
    cols = INCREMENT_COLUMNS if has_inc else RATE_COLUMNS
    t = read_csv(path, required=("time",) + cols, min_rows=2)
    check_increasing(t)
    time = t["time"]
    gyro = np.column_stack([t[c] for c in cols[:3]])
    accel = np.column_stack([t[c] for c in cols[3:]])
    if kind == "increments":
        dt = np.diff(time)[:, None]
        w, f = gyro[1:] / dt, accel[1:] / dt
        rows = np.arange(1, time.size)
    else:
        w, f = gyro, accel
        rows = np.arange(time.size)
    wn = np.linalg.norm(w, axis=1)
    if np.any(wn > MAX_RATE):
        i = int(np.argmax(wn > MAX_RATE))
        hint = ("increments look like rates (rad/s) or degrees" if kind == "increments"
                else "rates look like deg/s")
        add_problem(local, "error", path, f"angular rate {wn[i]:.4g} rad/s exceeds {MAX_RATE:g} "
                    f"rad/s: {hint}", line=int(t.lines[rows[i]]), column=cols[0])
    fmed = float(np.median(np.linalg.norm(f, axis=1)))
    if not 0.3 * G < fmed < 3 * G:
        hint = ("increments may be accelerations (m/s^2) rather than m/s" if kind == "increments"
                and fmed > 3 * G else "units of g?" if fmed < 0.3 * G else "units?")
        add_problem(local, "error", path, f"median specific force {fmed:.4g} m/s^2, expected about "
                    f"{G:.2f} m/s^2 ({hint})", line=int(t.lines[rows[0]]), column=cols[3])
    check_gaps(t, local, "IMU")
    if problems is not None:
        problems.extend(local)
    return ImuRecord(time, gyro, accel, kind, path, t.lines, local)


def write_imu(path, imu: ImuRecord):
    """Write imu.csv atomically in the record's form (SI units, b frame)."""
    cols = INCREMENT_COLUMNS if imu.kind == "increments" else RATE_COLUMNS
    write_csv(path, ["time", *cols],
              [imu.time, *[imu.gyro[:, k] for k in range(3)], *[imu.accel[:, k] for k in range(3)]])
