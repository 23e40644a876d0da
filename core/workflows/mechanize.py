"""``threeline:mechanize``: GPS/INS integration of every strip with raw IMU and GPS.

:func:`mechanize` loads the mission (reader and cross-check errors stop the run,
:func:`.inputs.load_for_run`), refuses an output folder in the mission
(:func:`..io.output_guard.check_output`), integrates the strips with the one
mission-level loop :func:`..ins.integration.integrate_strips` and writes, into a
temporary sibling of ``output_folder`` moved into place at the end
(:func:`..io.atomic.atomic_folder`), the files of :mod:`..ins.mission_run`:
``<strip>/trajectory.csv``, ``trajectory.out``, ``sensor_errors.csv``,
``exterior_orientation.csv``, ``mechanization.png`` and ``summary.json``.

With a ``scheduler`` (SCHEDULER or ``THREELINE_SCHEDULER``, :mod:`..executor`) each
strip is one task, :func:`mechanize_strip` (mission path, strip name and the plain
parameters; it writes the strip's folder into the temporary sibling, which the workers
must see), on a Dask cluster; without one the strips run one after the other here.
"""
from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..executor import TaskMessages, open_executor, scheduler_address
from ..ins.alignment import ALIGNMENTS
from ..ins.integration import METHODS, integrate_strips, scan_line_orientation
from ..ins.mission_run import plot_strip, write_exterior_orientation, write_sensor_errors
from ..io.atomic import atomic_folder, check_replaceable_folder
from ..io.jsonfile import write_json
from ..io.errors import MissionFileError
from ..io.names import join_name
from ..io.output_guard import check_output
from ..io.trajectory_io import write_sbet, write_trajectory_csv
from ..progress import Progress
from .inputs import describe, load_for_run

HEADING_WEAK = 5.0     # heading sigma beyond this many times the roll/pitch sigma: reported as weakly observable


def mechanize(mission_path, output_folder, method="ekf", calibration=None, grade="navigation",
              alignment="motion", progress=None, scheduler=None) -> dict:
    """Integrate all strips and write the outputs (module docstring). Returns the summary
    (also written as summary.json); ``progress``: Progress or a feedback."""
    from ..io.calibration_io import read_calibration
    progress = Progress.wrap(progress)
    for name, value, options in (("METHOD", method, METHODS), ("ALIGNMENT", alignment, ALIGNMENTS)):
        if value not in options:
            raise InputError(f"{name} {value!r} is not one of {', '.join(options)}")
    mission = load_for_run(mission_path, records=("imu", "gps"))
    check_output(output_folder, mission, inputs=[calibration] if calibration else ())
    check_replaceable_folder(os.path.abspath(os.fspath(output_folder)))
    for p in mission.problems:
        progress.warning(str(p))
    try:
        cal = read_calibration(calibration) if calibration else None
    except MissionFileError as exc:
        raise InputError(describe(exc)) from None
    frame = mission.frame()
    out = {"mission": mission.path, "method": method, "grade": grade, "alignment": alignment,
           "calibration": None if cal is None else os.path.abspath(os.fspath(calibration)),
           "strips": {}, "skipped": {}}
    for s in mission.strips:
        if s.imu_path is None or s.gps_path is None:
            out["skipped"][s.name] = "no imu/gps (an external trajectory is used as it is)"
            progress.info(f"{s.name}: skipped (no imu and gps)")
    with atomic_folder(output_folder) as tmp:
        if scheduler_address(scheduler) is None:
            for s, res in integrate_strips(mission, method, grade, cal, alignment=alignment, progress=progress):
                progress.check()
                _write_strip(join_name(tmp, s.name), s, res, out, frame, cal, method, progress)
        else:
            names = [s.name for s in mission.strips if s.imu_path is not None and s.gps_path is not None]
            cal_path = None if cal is None else os.path.abspath(os.fspath(calibration))
            with open_executor(scheduler) as ex:
                progress.info(f"mechanization: {len(names)} strips on {ex.name}")
                results = ex.map(mechanize_strip, [(mission.path, n, method, grade, cal_path, alignment,
                                                    join_name(tmp, n)) for n in names],
                                 [f"strip {n}" for n in names], progress, what="mechanization")
            for n, (summ, messages) in zip(names, results):
                TaskMessages.replay(messages, progress)
                out["strips"][n] = summ
        progress.check()
        write_json(os.path.join(tmp, "summary.json"), out)
    out["output_folder"] = os.path.abspath(os.fspath(output_folder))
    out["summary"] = os.path.join(out["output_folder"], "summary.json")
    return out


def mechanize_strip(mission_path, name, method, grade, calibration, alignment, folder):
    """Task: mechanize strip ``name`` of the mission at ``mission_path`` (plain
    parameters of :func:`mechanize`; ``calibration`` a path or None) and write its files
    into ``folder``. Returns (the strip's summary, its messages)."""
    from ..io.calibration_io import read_calibration
    from ..io.mission_io import load_mission
    mission = load_mission(mission_path)
    cal = read_calibration(calibration) if calibration else None
    messages = TaskMessages()
    out = {"strips": {}}
    for s, res in integrate_strips(mission, method, grade, cal, names=[name], alignment=alignment):
        _write_strip(folder, s, res, out, mission.frame(), cal, method, Progress.wrap(messages))
    return out["strips"][name], messages.lines


def _write_strip(folder, s, res, out, frame, cal, method, progress):
    """The files of one strip into ``folder``; its summary into ``out["strips"]``."""
    imu_n, gps_n = res.summary.get("imu_epochs"), res.summary.get("gps_epochs")
    progress.info(f"{s.name}: {imu_n} IMU epochs, {gps_n} GPS epochs, METHOD={method}")
    if method == "reset":
        progress.info(f"{s.name}: METHOD=reset alignment offsets: gyro drift "
                      f"({', '.join(f'{x:.4g}' for x in res.summary['initial_gyro_bias_deg_h'])}) deg/h, "
                      f"accelerometer ({', '.join(f'{x:.0f}' for x in res.summary['initial_accel_bias_ug'])}) "
                      "micro-g")
    if "straight_part_s" in res.summary:
        a, b = res.summary["straight_part_s"]
        progress.info(f"{s.name}: METHOD=reset on the straight flight {a:.2f}..{b:.2f} s (the paper's "
                      "alignment assumes a straight line; the turns are left out)")
    sig = [res.summary.get(f"median_sigma_{k}_deg") for k in ("roll", "pitch", "heading")]
    if method == "ekf" and None not in sig:
        progress.info(f"{s.name}: attitude sigma (median) roll {sig[0]:.4f}, pitch {sig[1]:.4f}, "
                      f"heading {sig[2]:.4f} deg")
        if sig[2] > HEADING_WEAK * max(sig[0], sig[1]):
            # a straight record: the heading is seen through the lateral motion only (issue 15)
            progress.info(f"{s.name}: the heading is weakly observable in this record (no turn in it): "
                          "keep the turn onto the line in the record, or see docs/ins.md, 'Heading on a "
                          "straight line: what to fly'")
    os.makedirs(folder, exist_ok=True)
    # IMU centre; gps_aided = 0: free inertial (no GPS within reach)
    write_trajectory_csv(os.path.join(folder, "trajectory.csv"), res.trajectory,
                         extra={"gps_aided": res.gps_aided.astype(np.int8)})
    write_sbet(os.path.join(folder, "trajectory.out"), res.trajectory)
    summ = dict(res.summary)
    if res.sensor_errors is not None:
        write_sensor_errors(os.path.join(folder, "sensor_errors.csv"), res.sensor_errors)
    try:
        # the strip's INS terms are in res.trajectory already (fed into the mechanization)
        eo = scan_line_orientation(res.trajectory, s, frame, cal, strip_correction=False)
        write_exterior_orientation(os.path.join(folder, "exterior_orientation.csv"), eo)
        summ["scan_lines"] = int(eo["line"].size)
    except ValueError as exc:
        summ["scan_lines"] = 0
        progress.warning(f"{s.name}: no scan-line orientation ({exc})")
    summ["plot"] = plot_strip(os.path.join(folder, "mechanization.png"), res, frame)
    for r in res.rejected:
        progress.info(f"{s.name}: GPS epoch t={r['time']:.3f} rejected (NIS {r['nis']:.1f}, "
                      f"|innovation| {r['innovation_m']:.3f} m)")
    out["strips"][s.name] = summ
