"""Per-strip GPS/INS integration driver: IMU + GPS (+ lever arm, + fed-back calibration)
-> documented trajectory of the IMU centre at the IMU rate with sigma_* columns, and the
exterior orientation of every scan line (paper figure 1: "strapdown INS mechanization
... supported by the GPS measurement", then "after integration for each scan line k of
the image strips the parameters of exterior orientation are available").

Methods: ``ekf`` (default; :mod:`.ekf`, forward filter + RTS smoother) and ``reset``
(the paper's decentralized scheme, :mod:`.reset`). Alignments: ``paper``, ``level``
(accelerometer levelling) and ``motion`` (levelling, then a second filter pass started
from the smoothed initial state and sensor errors: in-motion alignment; ekf only).
"""
from __future__ import annotations

import dataclasses
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.sensor_model import PushbroomModel
from ..geometry.trajectory import Trajectory, TrajectoryInterpolator
from .alignment import (ALIGNMENTS, Alignment, align_level, align_paper, apply_corrections,
                        gyrocompass_sigma, straight_part)
from .ekf import (EkfResult, FilterOptions, ImuErrorModel, SensorErrors, backward_free_inertial,
                  gps_distance, run_ekf)
from .mechanization import NavSolution, increments_from_imu
from ..progress import Progress
from .reset import run_reset

METHODS = ("ekf", "reset")
STRAIGHT_TRACK_DEG = 10.0     # GPS track range beyond which the paper's alignment is warned about
UNFIT_INNOVATION_M = 50.0     # GPS innovation RMS (m) beyond which IMU and GPS do not belong together
NIS_WARN = 4.5                # mean innovation NIS (3 dof, expected 3) beyond which the models are warned about
OFFSET_WARN_SIGMA = 3.0       # reset alignment offsets beyond this many sigmas of the IMU grade are warned about


@dataclass
class IntegrationResult:
    """Result of one strip: ``trajectory`` (documented content, IMU centre, IMU rate, sigmas),
    ``solution`` (NavSolution in e), ``method``, ``alignment``, ``sensor_errors``
    (SensorErrors or None for reset), ``rejected`` GPS epochs, ``summary`` (JSON-able),
    ``gps_aided`` (N,) bool: the epoch lies within GPS coverage (:func:`gps_coverage`),
    False on the free-inertial spans."""

    trajectory: Trajectory
    solution: NavSolution
    method: str
    alignment: Alignment
    sensor_errors: SensorErrors | None = None
    rejected: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    ekf: EkfResult | None = None
    gps_aided: np.ndarray | None = None


def _check_overlap(t_imu, gps):
    if len(gps.time) < 5:
        raise InputError(f"GPS record has {len(gps.time)} epochs; at least 5 are needed")
    lo, hi = max(t_imu[0], gps.time[0]), min(t_imu[-1], gps.time[-1])
    if hi - lo < 2.0:
        raise InputError(f"IMU ({t_imu[0]:.3f}..{t_imu[-1]:.3f} s) and GPS ({gps.time[0]:.3f}.."
                         f"{gps.time[-1]:.3f} s) records do not overlap (time scales?)")
    return lo, hi


def gps_coverage(t, gps_time):
    """(aided (N,) bool, spans): an IMU epoch is GPS-aided when a GPS epoch lies within
    max(1 s, 1.5 GPS intervals) of it; spans: the free-inertial runs as dicts ``from``,
    ``to`` (s), ``kind`` ("before the first GPS fix", "after the last GPS fix",
    "GPS gap")."""
    t = np.asarray(t, float)
    gt = np.asarray(gps_time, float)
    tol = max(1.0, 1.5 * float(np.median(np.diff(gt)))) if gt.size > 1 else 1.0
    aided = gps_distance(t, gt) <= tol
    free = np.r_[False, ~aided, False].astype(np.int8)
    d = np.diff(free)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    spans = []
    for a, b in zip(starts, ends):
        kind = ("before the first GPS fix" if t[a] < gt[0] else
                "after the last GPS fix" if t[b] > gt[-1] else "GPS gap")
        spans.append({"from": float(t[a]), "to": float(t[b]), "kind": kind})
    return aided, spans


def reset_offset_warnings(al: Alignment, model: ImuErrorModel):
    """Warnings about the paper's alignment offsets (METHOD=reset) beyond
    OFFSET_WARN_SIGMA x the grade's bias sigmas (turn-on + instability). The straight-line
    assumption turns the line's mean roll and pitch into accelerometer offsets
    (b_a ~ g (pitch, -roll) for x forward, y right: 0.66 deg mean pitch reads as 11 mg)
    and its mean turn rate into gyro drifts; the attitude starts with that error, which
    the aerotriangulation's per-strip offset and drift absorbs (paper eq. 2)."""
    out = []
    g = 9.80665
    ba_ug = al.accel_bias / 9.80665e-6
    lim_a = OFFSET_WARN_SIGMA * model.accel_bias_sigma / 9.80665e-6
    if np.any(np.abs(ba_ug) > lim_a):
        tilt = np.degrees(np.arcsin(np.clip(al.accel_bias[:2] / g, -1, 1)))
        out.append(f"METHOD=reset: the paper's alignment estimated accelerometer offsets of "
                   f"({ba_ug[0]:.0f}, {ba_ug[1]:.0f}, {ba_ug[2]:.0f}) micro-g, beyond {OFFSET_WARN_SIGMA:g} sigma "
                   f"({lim_a:.0f} micro-g) of the IMU grade '{model.name}': the line's mean attitude (about "
                   f"{tilt[0]:.2f} deg pitch, {-tilt[1]:.2f} deg roll) is taken for sensor offsets, and the "
                   "trajectory starts with that attitude error (the aerotriangulation's INS offset/drift absorbs "
                   "most of it; METHOD=ekf estimates the attitude instead)")
    bg_dh = np.degrees(al.gyro_bias) * 3600.0
    lim_g = OFFSET_WARN_SIGMA * np.degrees(model.gyro_bias_sigma) * 3600.0
    if np.any(np.abs(bg_dh) > lim_g):
        out.append(f"METHOD=reset: the paper's alignment estimated gyro drifts of ({bg_dh[0]:.3g}, {bg_dh[1]:.3g}, "
                   f"{bg_dh[2]:.3g}) deg/h, beyond {OFFSET_WARN_SIGMA:g} sigma ({lim_g:.3g} deg/h) of the IMU grade "
                   f"'{model.name}': the line is not straight (its mean turn rate is read as a drift)")
    return out


def _concat(lead: NavSolution, sol: NavSolution) -> NavSolution:
    """The leading free-inertial solution (its last row is sol's first) before sol."""
    cat = lambda a, b: np.concatenate([a[:-1], b])   # noqa: E731
    sig = {k: cat(lead.sigmas[k], v) if k in lead.sigmas else cat(np.full(lead.time.size, v[0]), v)
           for k, v in sol.sigmas.items()}
    return NavSolution(cat(lead.time, sol.time), cat(lead.r, sol.r), cat(lead.v, sol.v), cat(lead.q, sol.q), sig)


def integrate_strip(imu, gps, lever_arm_gps=(0, 0, 0), method="ekf", model=None,
                    options: FilterOptions | None = None, alignment="motion", correction=None,
                    gyro_bias=None, accel_bias=None, progress=None, lines_span=None
                    ) -> IntegrationResult:
    """Integrate one strip.

    ``imu``: ImuRecord (increments or rates); ``gps``: GpsRecord of the antenna;
    ``lever_arm_gps`` (3,) m in b; ``method``: "ekf" | "reset"; ``model``: ImuErrorModel
    or a grade name (default "navigation"); ``alignment``: "paper" | "level" | "motion"
    ("reset" always uses "paper" unless "level" is asked); ``correction``: a
    StripCorrection of a previous aerotriangulation (INS offsets and drifts, paper
    eq. 2; the paper's loop). In both methods the returned ``trajectory`` carries the
    terms, i.e. its attitude differs from the unfed one by the correction:

    * ``reset``: the paper's scheme; the attitude runs free, so the terms are fed into
      the mechanization itself: initial attitude + offsets (and drift at t0), drifts
      removed from the gyro output (:func:`.alignment.apply_corrections`);
    * ``ekf``: the filter estimates the attitude from GPS itself, so the terms only move
      its initial alignment (offsets; no gyro bias change, the filter's a priori sigmas
      unchanged) and the smoothed solution (``solution``, ``ekf``) stays the filter's
      own, within its sigmas of the unfed one; ``trajectory`` is that solution with the
      terms added to its Euler angles (docs/formats.md, section 3, :func:`apply_attitude_correction`).

    ``gyro_bias`` / ``accel_bias``: known
    sensor offsets (rad/s, m/s^2) added to the alignment's. The output covers the
    whole IMU record: the alignment uses the GPS time span, the filter runs from the
    first fix to the end of the IMU record (free inertial after the last fix, its
    covariance predicted; the smoother leaves that span at the forward prediction, no
    measurement follows it), and epochs before the first fix are mechanized backward
    from the smoothed state at the first fix (:func:`.ekf.backward_free_inertial`, the
    covariance propagated backward likewise). ``gps_aided`` and summary
    ``free_inertial_spans`` / ``warnings`` name the spans without GPS.
    ``lines_span``: (first, last) time of the strip's scan lines; with ``reset`` (the
    paper's straight-line alignment) both records are then cut to the straight flight
    around them (:func:`.alignment.straight_part`: the paper processes each line on its
    own, and its alignment fails across turns); summary ``straight_part_s``.
    ``progress``: a :class:`..progress.Progress` or feedback (raises
    :class:`..errors.Canceled`).
    """
    if method not in METHODS:
        raise InputError(f"unknown METHOD {method!r}; choose one of {', '.join(METHODS)}")
    if alignment not in ALIGNMENTS:
        raise InputError(f"unknown alignment {alignment!r}; choose one of {', '.join(ALIGNMENTS)}")
    progress = Progress.wrap(progress)
    progress.check()
    wall = _time.perf_counter()
    t, dth, dv = increments_from_imu(imu)
    cut = None
    if lines_span is not None and method == "reset" and alignment != "level":
        cut = straight_part(gps, float(lines_span[0]), float(lines_span[1]))
        gps = gps.subset((gps.time >= cut[0] - 1e-9) & (gps.time <= cut[1] + 1e-9))
        keep = (t >= cut[0] - 1e-9) & (t <= cut[1] + 1e-9)
        t, dth, dv = t[keep], dth[keep], dv[keep]
    lo, hi = _check_overlap(t, gps)
    inside = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    if inside.sum() < 10:
        raise InputError("fewer than 10 IMU epochs inside the GPS time span")
    k0, k1 = int(np.argmax(inside)), int(inside.size - 1 - np.argmax(inside[::-1]))
    t_lead, dth_lead, dv_lead = t[:k0 + 1], dth[:k0 + 1], dv[:k0 + 1]
    # from the first fix on: row 0 only starts the record
    t, dth, dv = t[k0:], dth[k0:].copy(), dv[k0:].copy()
    dth[0] = 0.0
    dv[0] = 0.0
    span = slice(0, k1 - k0 + 1)                    # the alignment sees the GPS time span only
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    if isinstance(model, str) or model is None:
        model = ImuErrorModel.preset(model or "navigation")
    if method == "reset" or alignment == "paper":
        al = align_paper(t[span], dth[span], dv[span], gps, lever)
    else:
        al = align_level(t[span], dth[span], dv[span], gps, lever)
    if al.info.get("heading_from") == "gyrocompass":
        # a stationary start: the heading is as good as the gyros make it (a 1 deg prior
        # would let the filter trade heading for velocity through the Earth rate)
        al.sigma["heading"] = min(al.sigma["heading"], 3.0 * gyrocompass_sigma(
            model.gyro_bias_sigma, model.arw, al.info["window_s"], al.info["latitude"]))
    al = apply_corrections(al, correction, drift_to_gyro=(method == "reset"))
    if gyro_bias is not None:
        al.gyro_bias = al.gyro_bias + np.asarray(gyro_bias, float)
    if accel_bias is not None:
        al.accel_bias = al.accel_bias + np.asarray(accel_bias, float)

    ekf = None
    if method == "reset":
        sol = run_reset(t, dth, dv, gps, lever, al.state, al.gyro_bias, al.accel_bias, progress=progress)
        sens, rejected = None, []
    else:
        opts = options or FilterOptions()
        passes = 2 if alignment == "motion" else 1
        state0, bg0, ba0, sig = al.state, al.gyro_bias, al.accel_bias, dict(al.sigma)
        for p, p_pass in enumerate(progress.split(*[1] * passes)):
            ekf = run_ekf(t, dth, dv, gps, lever, state0, model, opts, bg0, ba0, sig, progress=p_pass)
            if p + 1 < passes:
                # in-motion alignment: restart from the smoothed initial state; the a priori
                # sigmas stay wide (no double counting), only the linearization improves
                state0 = ekf.solution.state(0)
                bg0 = ekf.sensor_errors.values["gyro_bias"][0]
                ba0 = ekf.sensor_errors.values["accel_bias"][0]
                sig = dict(sig)
                sig["heading"] = max(min(np.radians(1.0), al.sigma["heading"]),
                                     10 * float(ekf.solution.sigmas["sigma_heading"][0]))
        sol, sens, rejected = ekf.solution, ekf.sensor_errors, ekf.rejected
    if k0 > 0:
        # leading span without GPS: backward from the (smoothed) first-fix state
        if ekf is not None:
            v0 = {k: x[0] for k, x in sens.values.items()}
            lead = backward_free_inertial(t_lead, dth_lead, dv_lead, sol.state(0), model, opts,
                                          v0["gyro_bias"], v0["accel_bias"], v0.get("gyro_scale"),
                                          v0.get("accel_scale"), ekf.P[0], progress)
        else:
            lead = backward_free_inertial(t_lead, dth_lead, dv_lead, sol.state(0), model, None,
                                          al.gyro_bias, al.accel_bias, progress=progress)
        sol = _concat(lead, sol)
    aided, free_spans = gps_coverage(sol.time, gps.time)
    traj = sol.to_trajectory()
    if method == "ekf" and correction is not None:
        # the filter's attitude is its own GPS-aided estimate (the fed-back terms only
        # moved its initial alignment); the terms are applied as docs/formats.md, section 3 reads
        # them, added to the Euler angles of the filter's (measured) trajectory
        traj = apply_attitude_correction(traj, correction)
    summary = {
        "method": method, "alignment": al.method, "imu_epochs": int(t.size),
        "imu_rate_hz": float(1.0 / np.median(np.diff(t))), "gps_epochs": int(len(gps.time)),
        "time_span": [float(sol.time[0]), float(sol.time[-1])], "lever_arm_gps_m": lever.tolist(),
        "gps_time_span": [float(lo), float(hi)],
        "initial_rph_deg": np.degrees(al.rph).tolist(),
        "initial_gyro_bias_deg_h": (np.degrees(al.gyro_bias) * 3600).tolist(),
        "initial_accel_bias_ug": (al.accel_bias / 9.80665e-6).tolist(),
        "imu_model": model.name if method == "ekf" else None,
        "rejected_gps_epochs": rejected, "n_rejected": len(rejected),
        "filter_reinitialized_at": [] if ekf is None else ekf.reinitialized,
        "runtime_s": round(_time.perf_counter() - wall, 3),
    }
    if cut is not None:
        summary["straight_part_s"] = [float(cut[0]), float(cut[1])]
    track_range = al.info.get("track_range_deg", 0.0)
    summary["warnings"] = []
    if method == "reset":
        summary["warnings"].extend(reset_offset_warnings(al, model))
    for sp in free_spans:
        k = (sol.time >= sp["from"]) & (sol.time <= sp["to"])
        if "sigma_n" in sol.sigmas and method == "ekf":
            sp["max_sigma_horizontal_m"] = float(np.max(np.hypot(sol.sigmas["sigma_n"][k], sol.sigmas["sigma_e"][k])))
            sig = f"; its horizontal position sigma grows to {sp['max_sigma_horizontal_m']:.3g} m"
        else:
            sig = " (METHOD=reset has no covariance: its sigmas there are the GPS's and mean nothing)"
        how = {"before the first GPS fix": "mechanized backward from the first fix",
               "after the last GPS fix": "mechanized forward from the last fix"}.get(sp["kind"], "bridged")
        summary["warnings"].append(
            f"no GPS for {sp['to'] - sp['from']:.1f} s, t = {sp['from']:.3f} .. {sp['to']:.3f} s "
            f"({sp['kind']}): free inertial, {how}, flagged gps_aided = 0{sig}")
    summary["free_inertial_spans"] = free_spans
    if al.method == "paper" and track_range > STRAIGHT_TRACK_DEG:
        # the paper's alignment takes the mean acceleration as zero: false across turns
        summary["warnings"].append(
            f"the paper's alignment assumes a straight line, but the GPS track turns by {track_range:.0f} deg "
            "in this record: give the strip's line times (lines_span; threeline:mechanize and the "
            "adjustment loop do) to cut it to the straight flight, or use METHOD=ekf")
    if ekf is not None and ekf.innovations.size:
        summary["innovation_rms_m"] = np.sqrt(np.mean(ekf.innovations ** 2, axis=0)).tolist()
        nis = float(np.mean(ekf.innovation_nis)) if ekf.innovation_nis.size else float("nan")
        summary["innovation_nis_mean"] = nis
        n_nis = ekf.innovation_nis.size
        if ekf.reinitialized:
            summary["warnings"].append(
                f"the filter was re-opened {len(ekf.reinitialized)} time(s) after consecutive rejected GPS "
                f"epochs: the IMU drifts faster than its stochastic model '{model.name}' allows")
        if nis > NIS_WARN and (nis - 3.0) > 5.0 * np.sqrt(6.0 / n_nis):
            summary["warnings"].append(
                f"the GPS innovations are {np.sqrt(nis / 3.0):.1f} times their predicted size (mean "
                f"normalized innovation squared {nis:.1f}, expected 3): the IMU stochastic model "
                f"'{model.name}' is too optimistic for this unit (choose its IMU grade), or the GPS "
                "sigmas are too small; the attitude will be poor")
    if sens is not None:
        summary["final_gyro_bias_deg_h"] = (np.degrees(sens.values["gyro_bias"][-1]) * 3600).tolist()
        summary["final_accel_bias_ug"] = (sens.values["accel_bias"][-1] / 9.80665e-6).tolist()
    for k in ("sigma_roll", "sigma_pitch", "sigma_heading"):
        if k in traj.sigmas:
            summary[f"median_{k}_deg"] = float(np.degrees(np.median(traj.sigmas[k])))
    for k in ("sigma_n", "sigma_e", "sigma_u"):
        if k in traj.sigmas:
            summary[f"median_{k}_m"] = float(np.median(traj.sigmas[k]))
    return IntegrationResult(traj, sol, method, al, sens, rejected, summary, ekf, aided)


def lines_span(strip):
    """(first, last) scan-line time of a StripDefinition, or None when the number of
    lines is unknown (no image)."""
    try:
        return strip.line_times.time_span()
    except (ValueError, TypeError, AttributeError):
        return None


def integrate_strips(mission, method="ekf", model="navigation", calibration=None, names=None,
                     alignment="motion", progress=None):
    """The one mission-level mechanization loop: yields ``(strip, IntegrationResult)``
    for the strips of a loaded mission that have raw IMU and GPS (``names``: only those),
    each integrated by :func:`integrate_strip` with the GPS lever arm and the per-strip
    INS terms of ``calibration`` (a Calibration; None: the strips' a priori lever arms,
    no terms) and the strip's line times (``lines_span``). ``progress``: a Progress (or
    a feedback), one sub-range per strip, checked for cancel before each strip."""
    from ..progress import Progress
    progress = Progress.wrap(progress)
    todo = [s for s in mission.strips
            if (names is None or s.name in names) and s.imu_path is not None and s.gps_path is not None]
    for s, step in progress.steps(todo, "mechanizing strip"):
        lever = s.lever_arm_gps if calibration is None else calibration.lever_arm_gps
        corr = None if calibration is None else calibration.strips.get(s.name)
        res = integrate_strip(mission.imu(s.name), mission.gps(s.name), lever, method=method, model=model,
                              alignment=alignment, correction=corr, lines_span=lines_span(s),
                              progress=step)
        check_innovations(s, res)
        yield s, res


def check_innovations(strip, res):
    """Raise InputError when the GPS innovations are beyond any IMU grade
    (:data:`UNFIT_INNOVATION_M`): the records do not fit together (issue 15: IMU
    increments in degrees gave km innovations and a warning that blamed the IMU grade)."""
    from ..errors import InputError
    rms = res.summary.get("innovation_rms_m")
    if rms is None or max(rms) <= UNFIT_INNOVATION_M:
        return
    raise InputError(f"strip {strip.name}: the GPS innovations of the mechanization are "
                     f"{max(rms):.4g} m RMS, beyond what any IMU grade explains: {strip.imu_path} and "
                     f"{strip.gps_path} do not fit together (IMU increments in degrees or rates in deg/s, "
                     "accelerations in g, another time scale, or another flight's file)")


def mechanize_strips(mission, method="ekf", model="navigation", calibration=None, names=None, warnings=None,
                     progress=None, alignment="motion"):
    """{strip: Trajectory} of :func:`integrate_strips` (the strips with raw IMU and GPS).
    ``warnings``: a list that receives the integrations' warnings as "strip: text"."""
    out = {}
    for s, res in integrate_strips(mission, method, model, calibration, names, alignment, progress):
        out[s.name] = res.trajectory
        if warnings is not None:
            warnings.extend(f"{s.name}: {w}" for w in res.summary.get("warnings", ()))
    return out


def apply_attitude_correction(trajectory: Trajectory, correction) -> Trajectory:
    """``trajectory`` with a StripCorrection's attitude terms added to its Euler angles
    (docs/formats.md, section 3, paper eq. 2: r' = r + r0 + r1 (t - t_ref), likewise p, h; heading
    wrapped to (-pi, pi]); positions, velocities and sigmas unchanged (the filter's
    sigmas; the aerotriangulation reports those of the terms)."""
    rph = trajectory.rph + correction.attitude_correction(trajectory.time)
    rph[:, 2] = np.angle(np.exp(1j * rph[:, 2]))
    return Trajectory(trajectory.time, trajectory.lat, trajectory.lon, trajectory.h, trajectory.v_ned,
                      rph, dict(trajectory.sigmas))


def scan_line_orientation(trajectory: Trajectory, strip, frame, calibration=None, strip_correction=True):
    """Exterior orientation of every scan line of ``strip`` (a StripDefinition with its
    camera and ``line_times.n_lines``) from ``trajectory`` through
    :class:`..sensor_model.PushbroomModel` (docs/formats.md, section 3): dict with ``line``, ``time``,
    ``X0_m`` (N,3) perspective centre in m and ``R_c_m`` (N,3,3). ``calibration``
    (Calibration or None): boresight, lever arms and the strip's correction override the
    strip's values; ``strip_correction=False`` leaves the strip's INS attitude terms out (a
    trajectory mechanized with them already carries them: applying them again would
    count them twice; its GPS terms, never fed into the mechanization, stay). Lines
    outside the trajectory are dropped."""
    lt = strip.line_times
    n_lines = lt.n_lines
    if n_lines is None:
        if lt.is_regular:
            raise ValueError(f"strip {strip.name}: number of scan lines unknown (no image)")
        n_lines = int(lt.table_lines[-1]) + 1
    lines = np.arange(n_lines, dtype=float)
    times = lt.time(lines)
    inside = (times >= trajectory.time[0]) & (times <= trajectory.time[-1])
    lines, times = lines[inside], times[inside]
    la_cam, la_gps, bore, corr = strip.lever_arm_camera, strip.lever_arm_gps, strip.boresight, None
    if calibration is not None:
        la_cam, la_gps, bore = (calibration.lever_arm_camera, calibration.lever_arm_gps,
                                calibration.boresight)
        corr = calibration.strips.get(strip.name)
        if corr is not None and not strip_correction:
            corr = dataclasses.replace(corr, ins={k: 0.0 for k in corr.ins}, extra={})
    model = PushbroomModel(strip.camera, lt, TrajectoryInterpolator(trajectory, frame), la_cam,
                           la_gps, bore, corr, n_lines=n_lines, name=strip.name)
    X0, R = model.pose(lines)
    return {"line": lines, "time": times, "X0_m": X0, "R_c_m": R}
