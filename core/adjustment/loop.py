"""The paper's loop (section 3, figure 1): strapdown mechanization and aerotriangulation
repeated, the estimated INS terms and calibration fed back into the next mechanization,
until the corrections stop changing.

``remechanize(calibration) -> {strip: Trajectory}`` is the mechanization driver (core/ins;
any callable with that signature): called first with ``None`` (a priori terms), then
with the :class:`Calibration` of the previous passes (the cumulative INS terms), and it
returns trajectories that already carry those terms: their attitude differs from the
unfed mechanization by the terms of paper eq. 2. How they get there depends on the
integration method (core/ins/integration.integrate_strip, docs/ins.md):

* ``reset`` (the paper's scheme, free-running attitude): the terms go into the
  mechanization, initial attitude + offsets, drifts removed from the gyro output;
* ``ekf``: the filter estimates attitude from GPS itself; the terms only move its
  initial alignment (its smoothed solution stays within its own sigmas of the unfed
  one) and are then added to the Euler angles of the filter's trajectory, the reading
  of docs/formats.md, section 3 ("added to the Euler angles of the stored (measured) trajectory").

Either way the next adjustment estimates the residual per-strip offset and drift
relative to the fed trajectory, i.e. relative to the EKF trajectory plus the terms of
the earlier passes; the loop stops when the largest change of the INS terms (deg,
deg/s times the strip half duration) is below ``tol_deg`` or after ``loops`` passes.
The INS terms written to calibration.json are those of the final pass, relative to the
final loop's trajectory (also written corrected as strips/<name>/trajectory.csv);
``result.loop`` records the cumulative terms and the change of every loop.

Measured on the simulator's ``mini`` mission (seed 7, navigation IMU, 5 loops):
``ekf`` (the default) converges in three passes (largest change 3.9e-5 deg, then
3.4e-8 deg; check points 0.30 px, 0.90 m planimetry, 1.48 m height), ``reset`` in four
(8.8e-3, 2.3e-4, 4.7e-6 deg; 0.80 px, 2.28 m, 3.61 m). Before the fix the EKF took the
fed-back drifts as gyro biases, which the filter explains as heading errors
(gyrocompassing: 0.0015 deg/s of roll drift gave 11 deg of heading), and ignored the
offsets, so the loop diverged (0.6, 1.9, 2.2 deg).
Models beyond equation 2 (orientation fixes, polynomials) cannot be fed into a
mechanization: the loop then runs with offset-drift and a final pass applies the chosen
model to the last mechanized trajectories.
"""
from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..progress import Progress
from .bundle import AdjustmentError, AdjustmentSettings, Bundle, DatumDefectError
from .outputs import calibration_from_result


# threeline:aerotriangulate INS_METHOD, in the index order older callers used
INS_METHODS = ("reset", "ekf")

def _ins_vector(cal, problem):
    out = []
    for name, sc in cal.strips.items():
        st = problem.strips[name]
        half = 0.5 * (st.t_span[1] - st.t_span[0])
        out += [sc.ins.get(k, 0.0) for k in ("r0", "p0", "h0")]
        out += [sc.ins.get(k, 0.0) * half for k in ("r1", "p1", "h1")]
        fx = sc.extra.get("orientation_fixes")
        if fx:
            for n in ("roll_deg", "pitch_deg", "heading_deg"):
                out += list(np.radians(fx[n]))
    return np.array(out)


def _accumulate(total, step):
    """Calibration with the INS terms of ``step`` added to those of ``total`` (same
    models and t_ref: the loop's passes share them); boresight, lever arm, camera and
    GPS terms from ``step`` (estimated afresh, warm-started)."""
    import copy
    out = copy.deepcopy(step)
    for name, sc in out.strips.items():
        prev = total.strips.get(name)
        if prev is None:
            continue
        dt = prev.t_ref - sc.t_ref
        for a in "rph":
            sc.ins[a + "0"] = sc.ins.get(a + "0", 0.0) + prev.ins.get(a + "0", 0.0) - prev.ins.get(a + "1", 0.0) * dt
            sc.ins[a + "1"] = sc.ins.get(a + "1", 0.0) + prev.ins.get(a + "1", 0.0)
        for key, names in (("orientation_fixes", ("roll_deg", "pitch_deg", "heading_deg")),
                           ("polynomial", ("roll_deg", "pitch_deg", "heading_deg"))):
            a, b = sc.extra.get(key), prev.extra.get(key)
            if a and b and len(a[names[0]]) == len(b[names[0]]):
                for nm in names:
                    a[nm] = [x + y for x, y in zip(a[nm], b[nm])]
        sc.gps_d0 = sc.gps_d0 + prev.gps_d0
        sc.gps_d1 = sc.gps_d1 + prev.gps_d1
    return out


def adjust_with_loop(make_problem, remechanize=None, settings: AdjustmentSettings | None = None,
                     loops=1, tol_deg=1e-5, progress=None):
    """Run the loop. ``make_problem(trajectories or None) -> Problem``;
    ``remechanize(calibration, progress)``. Returns the last AdjustmentResult with
    ``result.loop = {"history": [...], "loops": k, "cumulative": {...}}``. ``progress``:
    a :class:`..progress.Progress` or feedback, one sub-range per loop (mechanization,
    then adjustment); raises :class:`..errors.Canceled`."""
    import dataclasses
    settings = settings or AdjustmentSettings()
    progress = Progress.wrap(progress)
    loops = max(1, int(loops))
    if remechanize is None:
        loops = 1
    final_settings = settings
    if loops > 1 and settings.attitude_model != "offset-drift":
        # a mechanization can take back only the equation 2 terms (initial attitude,
        # gyro drift): loop with them, then one pass of the finer model on the result
        settings = dataclasses.replace(settings, attitude_model="offset-drift")
    history = []
    cal = None
    cumulative = None
    result = None
    applied = {}
    final_pass = final_settings is not settings
    p_loops, p_final = progress.split(loops, 1 if final_pass else 0)
    for k, p_loop in p_loops.steps(range(loops), "adjustment loop"):
        p_mech, p_adjust = p_loop.split(1, 1) if remechanize is not None else (p_loop.sub(0, 0), p_loop)
        trajs = remechanize(cal, p_mech) if remechanize is not None else None
        problem = make_problem(trajs)
        bundle = Bundle(problem, settings)
        if result is not None:
            # the a priori constraints refer to the first mechanization: the corrections
            # already fed back are subtracted from the priors, so that a weakly
            # determined split (p0/bp, h0/bk) does not drift from loop to loop
            for name in problem.strips:
                bn = bundle.blocks["attitude"][name]
                if name in applied and applied[name].shape == bundle.params[bn].prior.shape:
                    bundle.params[bn].prior -= applied[name]
            for cn, bn in bundle.blocks["boresight"].items():
                bundle.params[bn].value = result.params[result.blocks["boresight"][cn]].value.copy()
        result = bundle.run(p_adjust)
        for name in problem.strips:
            v = result.params[result.blocks["attitude"][name]].value
            applied[name] = applied.get(name, 0.0) + v
        step_cal = calibration_from_result(result)
        cal = step_cal if cal is None else _accumulate(cal, step_cal)
        vec = _ins_vector(step_cal, problem)
        cumulative = vec if cumulative is None or cumulative.shape != vec.shape else cumulative + vec
        change = float(np.degrees(np.max(np.abs(vec)))) if k > 0 and vec.size else float("inf")
        history.append({"loop": k + 1, "max_change_deg": change if k > 0 else None,
                        "sigma0": result.quality["sigma0"],
                        "max_ins_term_deg": float(np.degrees(np.max(np.abs(vec)))) if vec.size else 0.0})
        if k > 0 and change < tol_deg:
            break
    if final_pass:
        p_mech, p_adjust = p_final.split(1, 1)
        problem = make_problem(remechanize(cal, p_mech))
        result = Bundle(problem, final_settings).run(p_adjust)
        history.append({"loop": len(history) + 1, "max_change_deg": None, "sigma0": result.quality["sigma0"],
                        "model": final_settings.attitude_model, "note": "final pass on the last mechanization"})
    result.loop = {"loops": len(history), "history": history, "remechanized": remechanize is not None}
    return result


def find_mechanization_driver(method="ekf", grade="navigation"):
    """A driver ``driver(mission, calibration=None) -> {strip: Trajectory}`` built on the
    core/ins integration (issue 4: ``integrate_strip`` with the calibration's INS
    offsets and drifts fed back; the returned trajectories carry them, module
    docstring), or None when core/ins is not available. Strips without raw imu/gps are
    left out."""
    try:
        from ..ins.integration import mechanize_strips
    except ImportError:
        return None

    def driver(mission, calibration=None, warnings=None, progress=None):
        return mechanize_strips(mission, method=method, model=grade, calibration=calibration, warnings=warnings,
                                progress=progress)
    return driver


def aerotriangulate_mission(mission_path, output_folder, settings: AdjustmentSettings | None = None,
                            loops=1, progress=None, ins_method="ekf", ins_grade="navigation",
                            extra_measurements=(), report=True):
    """Load a mission, adjust (with the loop where the strips have raw IMU/GPS and the
    mechanization driver is available), write all documented adjustment results. Returns
    (result, paths). ``extra_measurements``: more documented measurements.csv files (e.g. the
    tie points of threeline:tiepoints) added to the mission's own; the mission's files
    are not modified. ``progress``: a :class:`..progress.Progress` or feedback
    (routine steps as info, the mechanization's and the adjustment's warnings as
    warnings, each once); a cancel at any point (mechanization, iterations, output
    writing, report) raises :class:`..errors.Canceled` and leaves ``output_folder`` as
    it was. ``report=False`` skips report.html (interactive runs write it on demand
    with `report.write_report`)."""
    from ..io.measurements_io import Measurements, read_measurements
    from ..io.mission_io import load_mission
    from .outputs import write_results
    progress = Progress.wrap(progress)
    p_adjust, p_write = progress.split(85, 15)
    mission = load_mission(mission_path)
    extra = [read_measurements(p) for p in extra_measurements or ()]
    if extra:
        mission.measurements = Measurements.concatenate([mission.measurements] + extra)
        progress.info(f"{sum(len(m) for m in extra)} more image observations from "
                      f"{', '.join(os.fspath(p) for p in extra_measurements)}")
    result = adjust_mission(mission, settings, loops, progress=p_adjust, ins_method=ins_method,
                            ins_grade=ins_grade)
    paths = write_results(output_folder, result, report=report, progress=p_write)
    progress.set(1.0)
    return result, paths


def adjust_mission(mission, settings: AdjustmentSettings | None = None, loops=1, progress=None,
                   ins_method="ekf", ins_grade="navigation", trajectories=None):
    """The adjustment of a loaded mission (its measurements as they are), with the loop
    where the strips have raw IMU/GPS and the mechanization driver is available.
    Returns the AdjustmentResult and writes nothing. ``progress``: a Progress or
    feedback (routine steps as info, the mechanization's and the adjustment's warnings
    as warnings, each once; a cancel raises :class:`..errors.Canceled`).
    ``trajectories``: {strip: Trajectory} of an earlier mechanization (threeline:mechanize's
    output, the ``TRAJECTORIES`` of threeline:aerotriangulate) or the desktop's, already
    read and cut to the strips' spans: the first pass adjusts them
    instead of mechanizing again; only loops 2..LOOPS re-mechanize (with the INS terms fed back)."""
    from .observations import problem_from_mission
    progress = Progress.wrap(progress)
    given = dict(trajectories or {})
    driver = find_mechanization_driver(ins_method, ins_grade)
    raw = all(s.imu_path and s.gps_path for s in mission.strips)
    has_trajectory = all(s.trajectory_path or s.name in given for s in mission.strips)
    use_driver = driver is not None and raw and (loops > 1 or not has_trajectory)
    grade_name = str(getattr(ins_grade, "name", ins_grade))
    mech_warnings = []          # the mechanizations' warnings, each once

    def mechanize(cal, p_mech):
        if cal is None and has_trajectory and given:
            return given            # the first pass: the mechanization given, not a repeated one
        w = []
        trajs = driver(mission, calibration=cal, warnings=w, progress=p_mech)
        for x in w:
            if x not in mech_warnings:
                mech_warnings.append(x)
                progress.warning("mechanization: " + x)
        return trajs
    remech = mechanize if use_driver else None
    if use_driver and given and has_trajectory:
        progress.info(f"loop 1 adjusts the given trajectories; loops 2..{loops} re-mechanize every strip "
                      f"(core/ins, METHOD={ins_method})")
    elif use_driver:
        progress.info(f"mechanizing every strip (core/ins, METHOD={ins_method}) in each of up to {loops} loop(s)")
    if not use_driver and not has_trajectory:
        raise InputError("strips without a trajectory need the mechanization first (threeline:mechanize"
                         + (")" if driver is None else "; the strips lack raw imu/gps)"))
    if not use_driver and loops > 1:
        progress.warning("LOOPS > 1 ignored: " + ("the mechanization driver (core/ins) is not available"
                                                  if driver is None else "the strips are given as trajectories only"))
    try:
        result = adjust_with_loop(lambda tr: problem_from_mission(mission, given if tr is None else tr), remech,
                                  settings, loops,
                                  progress=progress)
    except AdjustmentError as e:
        if not mech_warnings:
            raise
        # the likely cause is upstream: say so beside the adjustment's own message
        msg = (f"{e} The mechanization of this run warned: " + " ".join(mech_warnings)
               + f" (METHOD={ins_method}, IMU grade {grade_name}).")
        if isinstance(e, DatumDefectError):
            raise DatumDefectError(msg, e.combinations) from e
        raise AdjustmentError(msg) from e
    if use_driver:
        result.loop["mechanization"] = {"method": ins_method, "imu_grade": grade_name, "warnings": mech_warnings}
        result.quality.setdefault("warnings", []).extend("mechanization: " + w for w in mech_warnings)
    shown = {"mechanization: " + w for w in mech_warnings}
    for w in result.quality.get("warnings", ()):
        if w not in shown:
            shown.add(w)
            progress.warning(w)
    return result
