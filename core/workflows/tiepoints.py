"""``threeline:tiepoints``: automatic tie points and signalized-point detection.

:func:`tiepoints` loads the mission (reader errors stop the run,
:func:`.inputs.load_for_run`), refuses outputs in the mission, and runs
:func:`..matching.tiepoints.run_tiepoints`, with the coverage maps written into a
temporary sibling folder moved into place at the end (:func:`..io.atomic.atomic_folder`);
measurements.csv is written atomically by its writer. Any bad file read on the way is
an :class:`~..errors.InputError` naming it.
"""
from __future__ import annotations

import contextlib
import os

from ..errors import InputError
from ..io.atomic import atomic_folder
from ..io.errors import MissionFileError
from ..io.output_guard import check_output
from ..progress import Progress
from .inputs import describe, load_for_run


def tiepoints(mission_path, output_csv, gpkg=None, coverage_folder=None, dem=None, height=None, settings=None,
              signalized=True, target_settings=None, calibration=None, trajectories=None,
              ins_grade="navigation", progress=None, report=None, scheduler=None) -> dict:
    """Tie points of the mission written to ``output_csv`` (and the optional GeoPackage
    layer and coverage maps); returns the summary of run_tiepoints. ``scheduler``: the
    per-strip matching on a Dask cluster (SCHEDULER, :mod:`..executor`; empty: here)."""
    from ..matching.tiepoints import run_tiepoints
    progress = Progress.wrap(progress)
    names = settings.strips if settings is not None else None
    mission = load_for_run(mission_path, names=names)
    inputs = [p for p in (dem, calibration) if p and os.path.isfile(p)]
    check_output(output_csv, mission, name="OUTPUT", folder=False, inputs=inputs)
    if gpkg:
        check_output(gpkg, mission, name="POINTS", folder=False, inputs=inputs)
    if coverage_folder:
        check_output(coverage_folder, mission, name="COVERAGE", inputs=inputs)
    if report:
        check_output(report, mission, name="REPORT", folder=False, inputs=inputs)
    for p in mission.problems:
        progress.warning(str(p))
    cov = atomic_folder(coverage_folder) if coverage_folder else contextlib.nullcontext(None)
    try:
        with cov as tmp:
            summary = run_tiepoints(mission.path, output_csv, gpkg=gpkg, coverage_folder=tmp, dem=dem,
                                    height=height, settings=settings, signalized=signalized,
                                    target_settings=target_settings, calibration=calibration,
                                    trajectories=trajectories, ins_grade=ins_grade, progress=progress,
                                    report=report, scheduler=scheduler)
    except MissionFileError as exc:
        raise InputError(describe(exc)) from None
    if coverage_folder and "coverage_files" in summary:
        final = os.path.abspath(os.fspath(coverage_folder))
        summary["coverage_files"] = {k: [os.path.join(final, os.path.basename(p)) for p in v]
                                     for k, v in summary["coverage_files"].items()}
    return summary
