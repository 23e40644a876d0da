"""GPS/INS accuracy table on simulated 10 km lines (figures of docs/ins.md).

For every IMU grade of the simulator (navigation, sagem, sagem-faulty, tactical) and both
methods (ekf = filter + RTS smoother, reset = the paper's scheme): RMS errors of the IMU
centre position and of roll/pitch/heading over the imaged 10 km line against the
simulator's truth, the median a posteriori sigmas, and the share of the attitude error a
per-strip offset + drift (paper eq. 2) absorbs: a line fitted per angle over the strip,
residual RMS beside the total RMS. Also: a 30 s GPS outage (ekf, navigation) and the
heading with yaw manoeuvres before and after the line (observability).

Scenario: 48.9 N, line heading 60 deg, 1500 m, 70 m/s, default turbulence (3 deg crab),
200 Hz IMU, GPS 2 Hz with 1 cm / 1 cm / 2 cm (N, E, U) white noise, lever arm
(0.1, 0, -1.2) m.

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/ins_accuracy.py [--json out.json]
"""
from __future__ import annotations

import argparse
import json

import numpy as np

LEVER = np.array([0.1, 0.0, -1.2])


def scenario(grade, seed=3, manoeuvres=(), outage=None, lead=20.0):
    from threeline.core.geodesy.local_frame import LocalFrame
    from threeline.core.simulation.flight import straight_line_flight
    from threeline.core.simulation.gps import synthesize_gps
    from threeline.core.simulation.imu import synthesize_imu
    frame = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)
    fl = straight_line_flight(frame, (0.0, 0.0), 60.0, 10000.0, 1500.0, 70.0, seed=seed,
                              lead_s=lead, manoeuvres=manoeuvres)
    imu = synthesize_imu(fl, 200.0, grade, seed=1)
    outages = [] if outage is None else [(fl.t_line_start + outage[0], fl.t_line_start + outage[0] + outage[1])]
    sg = synthesize_gps(fl, LEVER, 2.0, noise_m=(0.01, 0.01, 0.02), seed=2, outages=outages)
    return fl, imu, sg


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--grades", default="navigation,sagem,sagem-faulty,tactical")
    a = ap.parse_args(argv)
    from threeline.core.ins.integration import integrate_strip
    from threeline.core.simulation.flight import Manoeuvre
    rows = {}
    for grade in a.grades.split(","):
        fl, imu, sg = scenario(grade)
        for method in ("ekf", "reset"):
            res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, method, grade)
            rows[f"{grade}/{method}"] = evaluate(res, fl)
            print(f"{grade}/{method}", json.dumps(rows[f"{grade}/{method}"]), flush=True)
    # 30 s outage in the line (navigation, ekf)
    fl, imu, sg = scenario("navigation", outage=(60.0, 30.0))
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
    w = (fl.t_line_start + 60.0, fl.t_line_start + 90.0)
    rows["navigation/ekf outage 30 s (in the outage)"] = evaluate(res, fl, w)
    from types import SimpleNamespace
    fwd = SimpleNamespace(trajectory=res.ekf.forward.to_trajectory(), solution=res.ekf.forward)
    rows["navigation/ekf outage 30 s, forward filter only (in the outage)"] = evaluate(fwd, fl, w)
    print("outage", json.dumps(rows["navigation/ekf outage 30 s (in the outage)"]), flush=True)
    # heading observability: yaw swings of +-30 deg before and after the line
    man = [Manoeuvre("yaw", 30.0, 20.0, -20.0, "swing"), Manoeuvre("yaw", 30.0, 20.0, 10000 / 70 + 20.0, "swing")]
    fl, imu, sg = scenario("navigation", manoeuvres=man, lead=40.0)
    res = integrate_strip(imu.to_record(), sg.to_record(), LEVER, "ekf", "navigation")
    rows["navigation/ekf, yaw manoeuvres"] = evaluate(res, fl)
    print("manoeuvre", json.dumps(rows["navigation/ekf, yaw manoeuvres"]), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=2)
    print(markdown(rows))
    return rows


def markdown(rows):
    """The docs/ins.md table of the figures."""
    f = lambda v, d=4: "-" if v is None else f"{v:.{d}f}"   # noqa: E731
    lines = ["| case | pos RMS (m) | pos max (m) | roll RMS (deg) | pitch RMS (deg) | heading RMS (deg) "
             "| sigma r/p/h (deg, median) | residual after offset+drift r/p/h (deg) |",
             "|---|---|---|---|---|---|---|---|"]
    for k, r in rows.items():
        sig = "/".join(f(r[f"{n}_sigma_deg"]) for n in ("roll", "pitch", "heading"))
        res = "/".join(f(r[f"{n}_resid_after_offset_drift_deg"]) for n in ("roll", "pitch", "heading"))
        lines.append(f"| {k} | {f(r['pos_rms_m'])} | {f(r['pos_max_m'])} | {f(r['roll_rms_deg'])} | "
                     f"{f(r['pitch_rms_deg'])} | {f(r['heading_rms_deg'])} | {sig} | {res} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
