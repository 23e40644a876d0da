"""Tie points as per-strip tasks on an executor (issue 16, docs/scaling.md).

The work of :func:`.tiepoints.find_tie_points` splits by reference strip: the
refinement of the strip's prediction boresight (:func:`refine_task`) and the matching
of its interest points in every other channel and strip (:func:`match_task`, both
passes, back-matching, closure and restart: :func:`.tiepoints.match_strip`). The tasks
are module-level functions of a :class:`TieSource` (paths and plain values), the
resolved :class:`.tiepoints.TiePointSettings` (a dataclass of plain values) and strip
names; each rebuilds the mission, the strip models and the prediction surface from the
files once per worker process (:func:`_context`, cached), reads the images it needs
with GDAL and returns plain values (the refined boresight; the strip's matches as
numpy arrays) with its messages. No file is written by a task: the driver numbers the
tie points in strip order (:class:`.tiepoints.TieCollector`), so the result is that of
the in-process run, point for point.

A worker needs the images of the reference strip and of every target strip of it
(today every selected strip, as in the in-process run). Strips given as raw IMU/GPS
without ``trajectories`` are mechanized by every worker (once per process): give
threeline:mechanize's output folder on a cluster.
"""
from __future__ import annotations

import dataclasses
import functools
import os
import threading

import numpy as np

from ..executor import TaskMessages
from ..progress import Progress
from .prediction import with_boresight
from .tiepoints import (TieCollector, _refined_model, cached_models, match_strip, plan_tie_points,
                        prediction_surface)


@dataclasses.dataclass(frozen=True)
class TieSource:
    """Where a task finds its inputs (absolute paths, the same on every worker) and how
    the strips are oriented (`ins.orientation.strip_models`): ``calibration`` a
    calibration.json or adjustment folder, ``trajectories`` threeline:mechanize's output
    folder, ``ins_grade``; the prediction surface (`tiepoints.prediction_surface`):
    ``dem`` path or ``height`` (m, ellipsoidal), else the mission's ground points."""

    mission: str
    calibration: str | None = None
    trajectories: str | None = None
    ins_grade: str = "navigation"
    dem: str | None = None
    height: float | None = None

    @classmethod
    def of(cls, mission, calibration=None, trajectories=None, ins_grade="navigation", dem=None, height=None):
        """A source with absolute paths (None and empty stay None)."""
        def path(p):
            return os.path.abspath(os.fspath(p)) if p else None
        return cls(path(mission), path(calibration), path(trajectories), ins_grade, path(getattr(dem, "path", dem)),
                   None if height is None else float(height))


_LOCK = threading.Lock()


@functools.lru_cache(maxsize=2)
def _cached_context(source: TieSource):
    from ..ins.orientation import strip_models
    from ..io.mission_io import load_mission
    mission = load_mission(source.mission)
    models = strip_models(mission, calibration=source.calibration, trajectories=source.trajectories,
                          ins_grade=source.ins_grade)
    return mission, cached_models(models), prediction_surface(mission, dem=source.dem, height=source.height)


def _context(source):
    """(mission, cached strip models, prediction surface) of ``source``, built once per
    process (the lock keeps two threads from building it twice)."""
    with _LOCK:
        return _cached_context(source)


def refine_task(source: TieSource, st, strip):
    """Task: the prediction boresight (3,) rad of ``strip`` refined from its pass-1
    matches (`tiepoints._refined_model`); returns (boresight, messages)."""
    mission, models, surface = _context(source)
    _, _, chans, _ = plan_tie_points(mission, st, surface)
    log = TaskMessages()
    model = _refined_model(mission, strip, chans[strip], models[strip], surface, st, {}, Progress.wrap(log))
    return np.asarray(model.boresight, float), log.lines


def match_task(source: TieSource, st, strip, boresights, boresight_sigma):
    """Task: the matches of reference strip ``strip`` (`tiepoints.match_strip`) with the
    prediction boresights ``boresights`` (strip -> (3,) rad, from :func:`refine_task`;
    strips left out keep their model's) and the search radius's ``boresight_sigma``
    (rad); returns (the strip's matches, messages)."""
    mission, models, surface = _context(source)
    models = dict(models)
    for name, b in boresights.items():
        models[name] = with_boresight(models[name], b)
    _, strips, chans, jobs = plan_tie_points(mission, st, surface)
    log = TaskMessages()
    part = match_strip(mission, strip, strips, chans, jobs, models, surface, st, boresight_sigma, {},
                       Progress.wrap(log))
    return part, log.lines


def find_tie_points_on(executor, source: TieSource, mission, settings, models, surface, progress=None):
    """:func:`.tiepoints.find_tie_points` of the loaded ``mission`` with its per-strip work
    on ``executor`` (:mod:`..executor`): first one :func:`refine_task` per reference
    strip (``settings.refine_boresight``), then one :func:`match_task` per reference
    strip; ``models`` and ``surface`` are this process's (the prediction models of the
    result, the settings' curvature), the tasks rebuild theirs from ``source``. A task
    that fails twice stops the run naming its strip; cancel between tasks."""
    progress = Progress.wrap(progress)
    models = cached_models(models)
    st, strips, chans, jobs = plan_tie_points(mission, settings, surface)
    reference = [S for S in strips if st.reference_channel in chans[S]]
    labels = [f"strip {S}" for S in reference]
    p_refine, p_match = progress.split(1 if st.refine_boresight else 0, 4)
    boresights = {}
    bs = np.radians(st.boresight_sigma_deg)
    if st.refine_boresight:
        p_refine.text(f"refining the prediction boresight of {len(reference)} strips on {executor.name}")
        for S, (b, lines) in zip(reference, executor.map(refine_task, [(source, st, S) for S in reference], labels,
                                                         p_refine, what="tie-point boresight refinement")):
            TaskMessages.replay(lines, progress)
            boresights[S] = b
            models[S] = with_boresight(models[S], b)
        bs = np.radians(st.refined_sigma_deg)
    p_match.text(f"matching {len(reference)} strips ({len(jobs)} channel pairs) on {executor.name}")
    parts = executor.map(match_task, [(source, st, S, boresights, bs) for S in reference], labels, p_match,
                         what="tie-point matching")
    ties = TieCollector(st)
    for S, (part, lines) in zip(reference, parts):
        TaskMessages.replay(lines, progress)
        ties.add(S, part)
    return ties.result(models)


__all__ = ["TieSource", "find_tie_points_on", "match_task", "refine_task"]
