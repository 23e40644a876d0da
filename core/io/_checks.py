"""Shared checks of time-tagged records (times strictly increasing, gaps)."""
from __future__ import annotations

import numpy as np

from .errors import add_problem


def check_increasing(table, column="time"):
    """Raise at the first row whose ``column`` is not after the previous row's."""
    t = table[column]
    d = np.diff(t)
    if np.any(d <= 0):
        i = int(np.argmax(d <= 0)) + 1
        if d[i - 1] == 0:
            msg = (f"duplicate time {t[i]!r} (same as line {table.lines[i - 1]}); "
                   "times must increase strictly")
        else:
            msg = (f"time {t[i]!r} is before the previous row's {t[i - 1]!r} "
                   f"(line {table.lines[i - 1]}); rows must be sorted by time")
        raise table.error(i, column, msg)


def check_gaps(table, problems, what, factor=5.0, column="time"):
    """Warn about intervals longer than ``factor`` times the median interval."""
    t = table[column]
    if t.size < 3:
        return
    d = np.diff(t)
    med = float(np.median(d))
    gaps = np.nonzero(d > factor * med)[0]
    if gaps.size:
        k = int(gaps[0])
        more = f"; {gaps.size - 1} more gap(s)" if gaps.size > 1 else ""
        add_problem(problems, "warning", table.path,
                    f"{what} gap of {d[k]:.6g} s between {t[k]!r} and {t[k + 1]!r} "
                    f"(median interval {med:.6g} s){more}", line=int(table.lines[k + 1]),
                    column=column)
