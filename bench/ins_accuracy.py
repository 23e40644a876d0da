"""GPS/INS accuracy table on simulated 10 km lines (figures of docs/ins.md).

For every IMU grade of the simulator (navigation, sagem, sagem-faulty, sagem-noisy,
sagem-faulty-undithered, tactical) and both
methods (ekf = filter + RTS smoother, reset = the paper's scheme): RMS errors of the IMU
centre position and of roll/pitch/heading over the imaged 10 km line against the
simulator's truth, the median a posteriori sigmas, and the share of the attitude error a
per-strip offset + drift (paper eq. 2) absorbs: a line fitted per angle over the strip,
residual RMS beside the total RMS. Also: a 30 s GPS outage (ekf, navigation), the
heading with yaw manoeuvres before and after the line (observability), the straight-line
heading against the turbulence's horizontal accelerations (issue 15: what a straight
line gives without turns), and a 60 s trailing outage (GPS ends 60 s before the IMU
record: the free-inertial bridge, its error against its reported 3 sigma), and issue
15's record: a calm run-in into a 150 s turbulent straight line without any turn
(``--straight-heading`` runs only that part: :func:`straight_heading_rows`), the filter's
heading beside the independent bound of :mod:`threeline.core.ins.observability`.

Scenario: 48.9 N, line heading 60 deg, 1500 m, 70 m/s, default turbulence (3 deg crab),
200 Hz IMU, GPS 2 Hz with 1 cm / 1 cm / 2 cm (N, E, U) white noise, lever arm
(0.1, 0, -1.2) m. Two flight patterns per grade: "straight" (20 s of the same straight
flight before and after the line: heading observable by gyrocompassing only) and "turn"
(a real line: 20 s straight, a 180 deg coordinated procedure turn onto the line at 25 deg
bank, 20 s run-in, the line, 20 s run-out, a 180 deg racetrack turn out, 20 s straight;
statistics still over the imaged 10 km only). The paper's reset scheme assumes a
straight record (its alignment takes the mean acceleration as zero and roll = pitch = 0),
so on the turning flight it is run on the straight part run-in .. run-out, cut from the
record as the paper's per-line processing does.

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/ins_accuracy.py [--json out.json]
[--straight-heading]
"""
from __future__ import annotations

import argparse
import json

import numpy as np

LEVER = np.array([0.1, 0.0, -1.2])


TURN = {"lead_turn_deg": 180.0, "turn_bank_deg": 25.0, "run_in_s": 20.0}


def scenario(grade, seed=3, manoeuvres=(), outage=None, lead=20.0, turn=False, length=10000.0, lead_out=True,
             turbulence=None, trailing_outage=None):
    from threeline.core.geodesy.local_frame import LocalFrame
    from threeline.core.simulation.flight import straight_line_flight
    from threeline.core.simulation.gps import synthesize_gps
    from threeline.core.simulation.imu import synthesize_imu
    frame = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)
    fl = straight_line_flight(frame, (0.0, 0.0), 60.0, length, 1500.0, 70.0, seed=seed,
                              lead_s=lead, manoeuvres=manoeuvres, turbulence=turbulence,
                              **(dict(TURN, lead_out_turn_deg=None if lead_out else 0.0) if turn else {}))
    imu = synthesize_imu(fl, 200.0, grade, seed=1)
    outages = [] if outage is None else [(fl.t_line_start + outage[0], fl.t_line_start + outage[0] + outage[1])]
    if trailing_outage is not None:
        outages.append((imu.time[-1] - trailing_outage, imu.time[-1] + 1.0))
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2, outages=outages)
    return fl, imu, sg


def straight_part(imu, gps, fl):
    """IMU and GPS records cut to the straight flight of a turning line (run-in, imaged
    line, run-out): what the paper's per-line processing sees."""
    from threeline.core.io.imu_io import ImuRecord
    run_in = fl.metadata["turns"]["run_in_s"]
    lo, hi = fl.t_line_start - run_in, fl.t_line_end + run_in
    k = (imu.time >= lo) & (imu.time <= hi)
    ir = ImuRecord(imu.time[k], imu.gyro[k], imu.accel[k], imu.kind)
    return ir, gps.subset((gps.time >= lo) & (gps.time <= hi))


def evaluate(res, fl, window=None):
    tr = res.trajectory
    truth = fl.trajectory(tr.time)
    st = fl.state(tr.time)
    sel = (tr.time >= fl.t_line_start) & (tr.time <= fl.t_line_end)
    if window is not None:
        sel &= (tr.time >= window[0]) & (tr.time < window[1])
    dr = (res.solution.r - st.pos_e)[sel]
    da = ((tr.rph - truth.rph + np.pi) % (2 * np.pi) - np.pi)[sel]
    t = tr.time[sel] - tr.time[sel][0]
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))   # noqa: E731
    out = {"pos_rms_m": float(np.sqrt(np.mean(np.sum(dr ** 2, axis=1)))),
           "pos_max_m": float(np.max(np.linalg.norm(dr, axis=1)))}
    for i, name in enumerate(("roll", "pitch", "heading")):
        e = da[:, i]
        resid = e - np.polyval(np.polyfit(t, e, 1), t)
        out[f"{name}_rms_deg"] = float(np.degrees(rms(e)))
        out[f"{name}_resid_after_offset_drift_deg"] = float(np.degrees(rms(resid)))
        s = tr.sigmas.get(f"sigma_{name}")
        out[f"{name}_sigma_deg"] = None if s is None else float(np.degrees(np.median(s[sel])))
    s = tr.sigmas.get("sigma_n")
    out["sigma_n_m"] = None if s is None else float(np.median(s[sel]))
    return out


def trailing_outage_figures(res, fl, gps_end):
    """Free-inertial bridge after the last fix: position error (N, E, U) at the end, its
    maximum over the span in units of the reported sigma, the sigma at the end."""
    from threeline.core.geodesy.ellipsoid import ned_to_ecef_matrix
    tr = res.trajectory
    k = tr.time > gps_end
    st = fl.state(tr.time[k])
    e = np.einsum("nji,nj->ni", ned_to_ecef_matrix(st.lat, st.lon), (res.solution.r[k] - st.pos_e))
    s = np.column_stack([tr.sigmas[c][k] for c in ("sigma_n", "sigma_e", "sigma_u")])
    return {"span_s": float(tr.time[-1] - gps_end), "error_end_neu_m": e[-1].tolist(),
            "sigma_end_neu_m": s[-1].tolist(), "max_error_over_sigma_neu": np.max(np.abs(e) / s, axis=0).tolist(),
            "flagged_free_after_1s": bool(not res.gps_aided[tr.time > gps_end + 1.0].any())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--grades", default="navigation,sagem,sagem-faulty,sagem-noisy,sagem-faulty-undithered,tactical")
    ap.add_argument("--straight-heading", action="store_true",
                    help="only issue 15's quiet run-in + 150 s straight line (straight_heading_rows)")
    a = ap.parse_args(argv)
    if a.straight_heading:
        rows = straight_heading_rows()
        if a.json:
            with open(a.json, "w") as f:
                json.dump(rows, f, indent=2)
        print(straight_heading_markdown(rows))
        return rows
    from threeline.core.ins.integration import integrate_strip
    from threeline.core.simulation.flight import Manoeuvre
    rows = {}
    for grade in a.grades.split(","):
        for turn in (False, True):
            fl, imu, sg = scenario(grade, turn=turn)
            for method in ("ekf", "reset"):
                ir, gr = imu.to_record(), sg.to_record()
                if turn and method == "reset":
                    ir, gr = straight_part(ir, gr, fl)
                res = integrate_strip(ir, gr, LEVER, method, grade)
                key = f"{grade}/{method}" + (", turn" if turn else "")
                rows[key] = evaluate(res, fl)
                print(key, json.dumps(rows[key]), flush=True)
    # straight-only record of the turning flight through the ekf: the turns matter
    fl, imu, sg = scenario("navigation", turn=True)
    ir, gr = straight_part(imu.to_record(), sg.to_record(), fl)
    rows["navigation/ekf, turn flight cut to run-in..run-out"] = evaluate(
        integrate_strip(ir, gr, LEVER, "ekf", "navigation"), fl)
    print("cut", json.dumps(rows["navigation/ekf, turn flight cut to run-in..run-out"]), flush=True)
    # lead-in turn only: the line's end left straight (forward filter sees the turn first)
    fl, imu, sg = scenario("navigation", turn=True, lead_out=False)
    rows["navigation/ekf, lead-in turn only"] = evaluate(
        integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation"), fl)
    print("lead-in only", json.dumps(rows["navigation/ekf, lead-in turn only"]), flush=True)
    # 30 s outage in the line (navigation, ekf), both flight patterns
    from types import SimpleNamespace
    for turn in (False, True):
        tag = ", turn" if turn else ""
        fl, imu, sg = scenario("navigation", outage=(60.0, 30.0), turn=turn)
        res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
        w = (fl.t_line_start + 60.0, fl.t_line_start + 90.0)
        rows[f"navigation/ekf{tag}, outage 30 s (in the outage)"] = evaluate(res, fl, w)
        fwd = SimpleNamespace(trajectory=res.ekf.forward.to_trajectory(), solution=res.ekf.forward)
        rows[f"navigation/ekf{tag}, outage 30 s, forward filter only (in the outage)"] = evaluate(fwd, fl, w)
        print("outage" + tag, json.dumps(rows[f"navigation/ekf{tag}, outage 30 s (in the outage)"]), flush=True)
    # heading observability: yaw swings of +-30 deg before and after the line
    man = [Manoeuvre("yaw", 30.0, 20.0, -20.0, "swing"), Manoeuvre("yaw", 30.0, 20.0, 10000 / 70 + 20.0, "swing")]
    fl, imu, sg = scenario("navigation", manoeuvres=man, lead=40.0)
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
    rows["navigation/ekf, yaw manoeuvres"] = evaluate(res, fl)
    print("manoeuvre", json.dumps(rows["navigation/ekf, yaw manoeuvres"]), flush=True)
    # straight line, no turns: heading against the turbulence's horizontal accelerations
    from threeline.core.simulation.flight import Turbulence
    for gust, wander in ((0.2, 3.0), (0.5, 3.0), (1.0, 3.0), (0.2, 10.0)):
        turb = Turbulence(gust_m_s2=gust, wander_m=wander, along_m=wander / 3.0)
        fl, imu, sg = scenario("navigation", turbulence=turb, length=10500.0)
        key = f"navigation/ekf, straight 150 s, gusts {gust} m/s^2, wander {wander} m"
        rows[key] = evaluate(integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation"), fl)
        print(key, json.dumps(rows[key]), flush=True)
    # 60 s trailing outage: the output goes on free inertial to the end of the IMU record
    fl, imu, sg = scenario("navigation", trailing_outage=60.0)
    gr = sg.to_record()
    res = integrate_strip(imu.to_record(), gr, LEVER, "ekf", "navigation")
    trailing = trailing_outage_figures(res, fl, float(gr.time[-1]))
    print("trailing outage 60 s", json.dumps(trailing), flush=True)
    straight = straight_heading_rows()
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "trailing_outage": trailing, "straight_heading": straight}, f, indent=2)
    print(markdown(rows))
    print()
    print(comparison(rows))
    print()
    print(straight_heading_markdown(straight))
    return rows


def straight_heading_case(run_in_s, wander_m, imu_seed=1, seed=3):
    """One run of issue 15's record (:func:`threeline.core.simulation.ins_scenarios.quiet_run_in_line`,
    navigation grade, the path of threeline:mechanize: integrate_strip, ekf, alignment
    motion): heading RMS and median sigma over the line, the mean heading error, the
    RMS of error / sigma, roll, pitch, position, and the bound
    (:func:`threeline.core.ins.observability.record_heading_sigma`) over the record."""
    from threeline.core.ins.imu_models import ImuErrorModel
    from threeline.core.ins.integration import integrate_strip
    from threeline.core.ins.observability import record_heading_sigma
    from threeline.core.simulation.flight import Turbulence
    from threeline.core.simulation.ins_scenarios import quiet_run_in_line
    turb = Turbulence(wander_m=wander_m, along_m=wander_m / 3.0)
    rec = quiet_run_in_line(run_in_s, turbulence=turb, seed=seed, imu_seed=imu_seed, gps_seed=imu_seed + 1)
    res = integrate_strip(rec.imu, rec.gps, rec.lever_arm, "ekf", "navigation")
    out = evaluate(res, rec.flight)
    tr = res.trajectory
    sel = (tr.time >= rec.t_line_start) & (tr.time <= rec.t_line_end)
    e = ((tr.rph - rec.flight.trajectory(tr.time).rph + np.pi) % (2 * np.pi) - np.pi)[sel, 2]
    s = tr.sigmas["sigma_heading"][sel]
    bound, gyrocompass = record_heading_sigma(rec.gps, ImuErrorModel.preset("navigation"))
    out.update(run_in_s=run_in_s, wander_m=wander_m, imu_seed=imu_seed, heading_mean_deg=float(np.degrees(e.mean())),
               heading_err_over_sigma=float(np.sqrt(np.mean((e / s) ** 2))),
               bound_heading_deg=float(np.degrees(bound)), gyrocompass_deg=float(np.degrees(gyrocompass)))
    return out


def straight_heading_rows(run_ins=(30.0, 60.0), wanders=(3.0, 10.0, 20.0, 30.0), mc_seeds=range(1, 7)):
    """Issue 15's straight line: run-in length x lateral wander (IMU seed 1), then IMU
    (and GPS) seeds ``mc_seeds`` for the 30 s run-in at 10 m wander (the figures'
    spread)."""
    rows = []
    for run_in in run_ins:
        for w in wanders:
            rows.append(straight_heading_case(run_in, w))
            print("straight heading", json.dumps(rows[-1]), flush=True)
    for k in mc_seeds:
        if k == 1:
            continue
        rows.append(straight_heading_case(run_ins[0], 10.0, imu_seed=k))
        print("straight heading", json.dumps(rows[-1]), flush=True)
    return rows


def straight_heading_markdown(rows):
    """The bench/RESULTS.md table of :func:`straight_heading_rows`."""
    lines = ["| run-in (s) | wander (m) | IMU seed | heading RMS (deg) | sigma (deg, median) | bound (deg) "
             "| error / sigma | roll / pitch RMS (deg) | pos RMS (m) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run_in_s']:.0f} | {r['wander_m']:.0f} | {r['imu_seed']} | {r['heading_rms_deg']:.4f} | "
                     f"{r['heading_sigma_deg']:.4f} | {r['bound_heading_deg']:.4f} | "
                     f"{r['heading_err_over_sigma']:.2f} | "
                     f"{r['roll_rms_deg']:.5f} / {r['pitch_rms_deg']:.5f} | {r['pos_rms_m']:.4f} |")
    return "\n".join(lines)


def markdown(rows):
    """The docs/ins.md table of the figures."""
    f = lambda v, d=5: "-" if v is None else f"{v:.{d}f}"   # noqa: E731
    lines = ["| case | pos RMS (m) | pos max (m) | roll RMS (deg) | pitch RMS (deg) | heading RMS (deg) "
             "| sigma r/p/h (deg, median) | residual after offset+drift r/p/h (deg) |",
             "|---|---|---|---|---|---|---|---|"]
    for k, r in rows.items():
        sig = "/".join(f(r[f"{n}_sigma_deg"]) for n in ("roll", "pitch", "heading"))
        res = "/".join(f(r[f"{n}_resid_after_offset_drift_deg"]) for n in ("roll", "pitch", "heading"))
        lines.append(f"| {k} | {f(r['pos_rms_m'], 4)} | {f(r['pos_max_m'], 4)} | {f(r['roll_rms_deg'])} | "
                     f"{f(r['pitch_rms_deg'])} | {f(r['heading_rms_deg'])} | {sig} | {res} |")
    return "\n".join(lines)


def comparison(rows):
    """Straight-only vs with turns, per grade and method: RMS (and median sigma) of the
    imaged line."""
    f = lambda v, d=5: "-" if v is None else f"{v:.{d}f}"   # noqa: E731
    lines = ["| grade/method | pos RMS (m) straight / turn | roll RMS (deg) straight / turn "
             "| pitch RMS (deg) straight / turn | heading RMS (deg) straight / turn "
             "| sigma heading (deg) straight / turn |", "|---|---|---|---|---|---|"]
    for k, a in rows.items():
        b = rows.get(k + ", turn")
        if b is None or "," in k:
            continue
        cell = lambda key, d=5: f"{f(a[key], d)} / {f(b[key], d)}"   # noqa: E731
        lines.append(f"| {k} | {cell('pos_rms_m', 4)} | {cell('roll_rms_deg')} | {cell('pitch_rms_deg')} | "
                     f"{cell('heading_rms_deg')} | {cell('heading_sigma_deg')} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
