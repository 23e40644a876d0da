"""``threeline:aerotriangulate``: bundle adjustment with system calibration.

:func:`aerotriangulate` loads the mission and the extra measurement files (reader,
duplicate and cross-check errors stop the run, :func:`.inputs.load_for_run`), refuses
an output folder in the mission, takes the results folder (:func:`..io.atomic.atomic_folder`:
a lock, a temporary sibling moved into place at the end, nothing half-written on a
failure), leaves out the observations of lines inside gaps of the orienting record
(:func:`..io.cross_checks.gap_spans`), adjusts (:func:`..adjustment.loop.adjust_mission`)
and refuses a result that lost its datum or most of its observations (data snooping
rejecting every control point, or more than :data:`MAX_REJECTED_FRACTION` of the image
observations): such a run says what the likely causes are instead of writing results,
with the specific one where :func:`.diagnosis.likely_causes` finds it.
"""
from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_folder
from ..io.cross_checks import gap_spans
from ..io.output_guard import check_output
from ..progress import Progress
from .inputs import load_for_run

MAX_REJECTED_FRACTION = 0.5

LIKELY_CAUSES = ("units (trajectory angles in radians, heights in feet, GPS latitude/longitude in radians), "
                 "heights of another datum (orthometric heights above a geoid, tens of metres off the ellipsoidal "
                 "ones asked, in the GPS, trajectory or ground points), "
                 "a time offset between the line times and the trajectory or GPS, or a wrong file "
                 "(measurements, ground points or trajectory of another mission or CRS)")


def leave_out_gap_lines(mission, progress):
    """Remove the measurements on lines inside record gaps; returns the left-out
    entries ``{"key": "strip/id/channel", "line", "gap_s": [a, b]}``."""
    m = mission.measurements
    keep = np.ones(len(m), bool)
    out = []
    for s in mission.strips:
        problems, spans = gap_spans(mission, s)
        for p in problems:
            progress.warning(str(p))
        mine = m.strip == s.name
        t = np.full(len(m), np.nan)
        if spans and mine.any():
            t[mine] = s.line_times.time(m.line[mine])
        for a, b, la, lb in spans:
            sel = mine & (t > a) & (t < b)
            for i in np.flatnonzero(sel & keep):
                out.append({"key": f"{m.strip[i]}/{m.ids[i]}/{m.channel[i]}", "line": float(m.line[i]),
                            "gap_s": [a, b]})
            keep &= ~sel
    if out:
        mission.measurements = m.subset(keep)
        progress.warning(f"{len(out)} observation(s) on lines inside trajectory gaps left out of the adjustment: "
                         + ", ".join(e["key"] for e in out[:10]) + (" ..." if len(out) > 10 else ""))
    return out


def with_causes(message, mission) -> str:
    """``message`` followed by the specific causes :func:`.diagnosis.likely_causes` finds."""
    from .diagnosis import likely_causes
    causes = likely_causes(mission)
    return message + ("\nFound: " + "; ".join(causes) if causes else "")


def used_trajectories(mission, folder, progress):
    """({strip: Trajectory}, {strip: file}) of the trajectories the adjustment starts from:
    those of ``folder`` (threeline:mechanize's output) when given, else the mission's
    stored trajectories (strips without one are mechanized by the loop). The log says which."""
    from ..ins.orientation import read_trajectories_folder
    from ..io.names import join_name
    if folder:
        folder = os.path.abspath(os.fspath(folder))
        trajs = read_trajectories_folder(mission, folder)
        files = {n: join_name(folder, n, "trajectory.csv") for n in trajs}
        progress.info(f"trajectories from {folder} (threeline:mechanize output) for "
                      f"{', '.join(files)}: not mechanized again")
        return trajs, files
    files = {s.name: s.trajectory_path for s in mission.strips if s.trajectory_path}
    if files:
        progress.info(f"stored trajectories of the mission for {', '.join(files)}")
    return {}, files


def check_result(result, mission):
    """Raise InputError when the adjustment lost its datum or most of its observations."""
    # observations left out before adjusting (points seen in one image: outside a single-line
    # scanner's side overlap) are geometry, not a misfit
    usable = ~result.unusable if result.unusable is not None else np.ones(result.active.size, bool)
    n = int(np.count_nonzero(usable))
    lost = int(np.count_nonzero(~result.active & usable))
    pts = result.points
    q = result.quality
    ctrl_given = int(np.count_nonzero(pts.role == "control"))
    ctrl_left = int(q.get("control", {}).get("n", 0))
    rejected = result.rejected
    med = [max(abs(r.get("w_line") or 0.0), abs(r.get("w_sample") or 0.0)) for r in rejected]
    detail = f" (median |w| of the rejected {np.median(med):.0f})" if med else ""
    if ctrl_given and not ctrl_left:
        raise InputError(with_causes(f"the adjustment of {mission.path} lost its datum: data snooping rejected the "
                         f"observations of all {ctrl_given} control point(s){detail}. The control points do "
                         f"not fit the strips' orientation; likely causes: {LIKELY_CAUSES}. No results were "
                         "written.", mission))
    if n and lost > MAX_REJECTED_FRACTION * n:
        raise InputError(with_causes(f"the adjustment of {mission.path} rejected or dropped {lost} of its {n} image "
                         f"observations ({100.0 * lost / n:.0f} %){detail}: the data do not fit together; likely "
                         f"causes: {LIKELY_CAUSES}. No results were written.", mission))


def aerotriangulate(mission_path, output_folder, settings=None, loops=1, progress=None, ins_method="ekf",
                    ins_grade="navigation", extra_measurements=(), trajectories=None) -> tuple:
    """Adjust the mission and write the documented results into ``output_folder`` (module
    docstring). Returns ``(result, paths)``; ``progress``: Progress or a feedback.
    ``trajectories``: threeline:mechanize's OUTPUT_FOLDER (``<folder>/<strip>/trajectory.csv``
    of every strip, read by :func:`..ins.orientation.read_trajectories_folder`, as
    threeline:tiepoints reads it): adjusted instead of mechanizing again; the log and
    summary.json ``trajectories`` name the files used."""
    from ..adjustment.bundle import AdjustmentError
    from ..adjustment.loop import adjust_mission
    from ..adjustment.outputs import write_results
    progress = Progress.wrap(progress)
    extra_measurements = [os.fspath(p) for p in extra_measurements or ()]
    mission = load_for_run(mission_path, extra_measurements=extra_measurements)
    given = used_trajectories(mission, trajectories, progress)
    check_output(output_folder, mission, inputs=list(extra_measurements) + (list(given[1].values()) if trajectories
                                                                              else []))
    for p in mission.problems:
        progress.warning(str(p))
    if extra_measurements:
        progress.info(f"more image observations from {', '.join(extra_measurements)}")
    final = os.path.abspath(os.fspath(output_folder))
    with atomic_folder(final) as tmp:
        left_out = leave_out_gap_lines(mission, progress)
        p_adjust, p_write = progress.split(85, 15)
        try:
            result = adjust_mission(mission, settings, loops, progress=p_adjust, ins_method=ins_method,
                                    ins_grade=ins_grade, trajectories=given[0])
        except AdjustmentError as exc:
            raise InputError(with_causes(f"{mission.path}: {exc}\nIf the data should determine the adjustment, the "
                                         f"likely causes are {LIKELY_CAUSES}; threeline:validatemission checks "
                                         "for them.", mission)) from None
        progress.check()
        check_result(result, mission)
        result.extra_summary = {"trajectories": given[1]}
        if left_out:
            result.extra_summary["left_out_in_trajectory_gaps"] = left_out
            result.quality.setdefault("warnings", []).append(
                f"{len(left_out)} observation(s) on lines inside trajectory gaps were left out")
        paths = write_results(tmp, result, progress=p_write)
        progress.check()
    paths = {k: os.path.join(final, os.path.relpath(p, tmp)) for k, p in paths.items()}
    progress.set(1.0)
    return result, paths
