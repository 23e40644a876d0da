"""Loading a mission for a run: every error the readers find stops it.

The readers raise :class:`~..io.errors.MissionFileError` for unreadable files and
collect plausibility findings (GPS latitude/longitude in radians, IMU increments in
degrees, ...) as problems of severity "error" or "warning". Validation reports them;
an algorithm must not run on them (issue 15: radians GPS gave a "successful" run with
an 18 862 km check error). :func:`load_for_run` loads the mission, reads the records
the run uses, adds the cross-checks of :mod:`..io.cross_checks` and raises one
:class:`~..errors.InputError` naming each bad file by its path (the first problem per
file, the number of further ones).
"""
from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..io.errors import MissionFileError, Problem


def describe(exc: MissionFileError) -> str:
    """``<full path>, line L, column 'c': message`` (validation uses the basename)."""
    where = [exc.file] if exc.file else []
    if exc.line is not None:
        where.append(f"line {exc.line}")
    if exc.column is not None:
        where.append(f"column '{exc.column}'")
    return (", ".join(where) + ": " if where else "") + exc.message


def describe_problem(p: Problem) -> str:
    return describe(MissionFileError(p.file, p.message, p.line, p.column))


def summarize_problems(problems, limit=8) -> str:
    """The first problem per file and kind (:func:`..io.validation.collapse`), with the
    number of further ones, one per line."""
    from ..io.validation import collapse
    groups = collapse(problems)
    lines = [describe_problem(p) + (f" (and {n} more like it in this file)" if n else "")
             for p, n in groups[:limit]]
    if len(groups) > limit:
        lines.append(f"... and {len(groups) - limit} more kind(s) of problem")
    return "\n".join(lines)


def raise_on_errors(problems, what="the mission"):
    """InputError listing the problems of severity "error" (none: nothing happens)."""
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        raise InputError(f"{what} has {len(errors)} error(s); fix them (threeline:validatemission "
                         "lists every problem):\n" + summarize_problems(errors))


def load_for_run(mission_path, names=None, extra_measurements=(), records=("imu", "gps", "trajectory"),
                 cross_check=True, progress=None):
    """A loaded Mission whose records (``records`` of the strips ``names``, default all)
    were read without error; ``extra_measurements`` (more measurements.csv) joined to the
    mission's own, each file once and each (strip, id, channel) once across all files.
    Raises InputError (reader errors, duplicates, cross-check errors); the warnings stay
    in ``mission.problems``."""
    from ..io.measurements_io import Measurements, read_measurements
    from ..io.mission_io import load_mission
    try:
        mission = load_mission(mission_path)
        extra = [read_measurements(p) for p in extra_measurements or ()]
        for s in mission.strips:
            if names is not None and s.name not in names:
                continue
            for kind in records:
                getattr(mission, kind)(s.name)
    except MissionFileError as exc:
        raise InputError(describe(exc)) from None
    if extra:
        mission.measurements = Measurements.concatenate([mission.measurements] + extra)
        mission.measurement_paths = list(mission.measurement_paths) + [os.path.abspath(os.fspath(p))
                                                                       for p in extra_measurements]
    found = duplicate_measurements(mission)
    if cross_check:
        from ..io.cross_checks import mission_cross_checks
        try:
            found += mission_cross_checks(mission, names)     # may read more records (their findings too)
        except MissionFileError as exc:
            raise InputError(describe(exc)) from None
    mission.problems.extend(found)
    problems = mission.problems
    raise_on_errors(problems, f"mission {mission.path}")
    return mission


# two measurements of one point closer than this (px) in line and sample are one observation
SAME_PX = 1e-6


def duplicate_measurements(mission) -> list:
    """Errors for a measurement file listed twice and for the same (strip, id, channel)
    in two files (the readers catch repeats inside one file): observations must not be
    counted twice. Measurements of one point by different sources (an operator's
    ``manual`` one and a plate detected by threeline:tiepoints, ``auto``) are two
    observations and both count, as the adjustment has always used them; but an
    ``auto`` row with the very same line and sample as the other one is a copy of it
    (a file relabelled): it is left out with a warning (``mission.measurements`` loses
    those rows)."""
    out = []
    seen = {}
    for p in mission.measurement_paths:
        rp = os.path.realpath(p)
        if rp in seen:
            out.append(Problem("error", p, None, f"measurement file listed twice (also as {seen[rp]}): "
                               "its observations would count twice"))
        seen.setdefault(rp, p)
    if out:
        return out
    m = mission.measurements
    if m.files is None or not len(m):
        return out
    first = {}
    drop = []
    for i, key in enumerate(zip(m.strip, m.ids, m.channel)):
        j = first.get(key)
        if j is None:
            first[key] = i
            continue
        where = f"{m.files[j]} line {int(m.lines[j])}"
        same_values = abs(m.line[i] - m.line[j]) <= SAME_PX and abs(m.sample[i] - m.sample[j]) <= SAME_PX
        if m.source[i] != m.source[j] and not same_values:
            continue                     # e.g. a detected plate beside the operator's measurement
        if (m.source[i] == "auto") != (m.source[j] == "auto"):
            auto = i if m.source[i] == "auto" else j
            drop.append(auto)
            first[key] = j if auto == i else i
            out.append(Problem("warning", m.files[auto], int(m.lines[auto]),
                               f"point '{key[1]}' in strip '{key[0]}' channel '{key[2]}' is measured in "
                               f"{m.files[first[key]]} too, at the same line and sample: the source=auto copy "
                               "is left out", "id"))
            continue
        out.append(Problem("error", m.files[i], int(m.lines[i]),
                           f"point '{key[1]}' in strip '{key[0]}' channel '{key[2]}' is measured again "
                           f"(also {where}): an observation counts once", "id"))
    if drop:
        keep = np.ones(len(m), bool)
        keep[drop] = False
        mission.measurements = m.subset(keep)
    return out
