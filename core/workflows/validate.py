"""``threeline:validatemission``: check a mission and write the report.

:func:`validate` refuses an ``output`` that is a folder or lies in the mission, runs
:func:`..io.validation.validate_mission` (which never raises on bad input: a missing
mission.json is a problem of the report) and writes the report ``{"ok", "problems"}``
atomically in every case. A mission that passes adds the direct-georeferencing check
of :mod:`.diagnosis` (ground points projected with the a priori orientation against
their measurements; units of a trajectory that fit only another reading are an error).
"""
from __future__ import annotations

import json
import os

from ..io.atomic import atomic_write_text
from ..io.output_guard import check_output
from ..io.validation import validate_mission
from ..progress import Progress


def validate(mission_path, output, progress=None) -> dict:
    """The validation report of ``mission_path`` (mission.json or its folder), also
    written to ``output``. Raises OutputError for an unusable ``output``."""
    progress = Progress.wrap(progress)
    mission = os.path.abspath(os.fspath(mission_path))
    mfile = os.path.join(mission, "mission.json") if os.path.isdir(mission) else mission
    # a folder without mission.json is no mission: its report may go anywhere
    check_output(output, mfile if os.path.isfile(mfile) else None, name="OUTPUT", folder=False)
    progress.set(0.0, "validating")
    report = validate_mission(mission)
    if report["ok"]:
        report = _add_misfit(report, mfile)
    atomic_write_text(output, json.dumps(report, indent=2, ensure_ascii=False) + "\n")
    progress.set(1.0)
    return report


def _add_misfit(report, mfile):
    """The direct-georeferencing check of :mod:`.diagnosis` (units of a trajectory that
    pass every single-file check: heights in feet) on a mission that validated."""
    from ..io.errors import MissionFileError
    from ..io.mission_io import load_mission
    from .diagnosis import misfit_problems
    try:
        problems = misfit_problems(load_mission(mfile))
    except (MissionFileError, ValueError, ArithmeticError):
        return report
    if not problems:
        return report
    folder = os.path.dirname(mfile)
    entries = [p.to_dict(relative_to=folder) for p in problems]
    report = dict(report, problems=list(report["problems"]) + entries)
    report["ok"] = not any(p["severity"] == "error" for p in report["problems"])
    counts = dict(report.get("counts", {}))
    for p in problems:
        counts[p.severity] = counts.get(p.severity, 0) + 1
    report["counts"] = counts
    return report
