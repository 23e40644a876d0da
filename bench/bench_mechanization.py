"""Mechanization throughput: ThreeLine's e-frame mechanization vs python-ins (pyins 1.0.1).

One run, the same increments: a 1 h, 200 Hz record (720 000 epochs) of a straight,
turbulent flight from the simulator (perfect IMU: the increments are exact integrals),
free inertial from the true initial state.

* ThreeLine: ``core.ins.mechanization.mechanize`` (coning/sculling, vectorized attitude by a
  blocked quaternion prefix product, blocked velocity/position), best of 3 runs.
* pyins 1.0.1 (numba loop in the n frame plus pandas): ``compute_increments_from_imu``
  (coning/sculling) + ``Integrator.integrate``, timed after a warm-up call that compiles
  the numba code, best of 3. pyins needs numpy 2 / numba, so it is installed apart
  (``pip install --target /tmp/pyins_bench python-ins==1.0.1``) and runs in a subprocess
  on the increments saved by this script; never in requirements.txt.

Agreement: both against the simulator's truth and against each other (horizontal
position, height, attitude) after 10 min and 1 h. The unaided vertical channel is
unstable (time constant ~9.5 min) and pyins's gravity has only the linear height term,
so ThreeLine is also run with pyins's gravity model for the like-for-like comparison.

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/bench_mechanization.py [--minutes 60]
       [--pyins /tmp/pyins_bench] [--out bench/RESULTS.md]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np

PYINS_RUNNER = textwrap.dedent(r'''
    import json, sys, time
    import numpy as np, pandas as pd
    import pyins
    from pyins import strapdown
    d = np.load(sys.argv[1])
    t, dth, dv = d["time"], d["dtheta"], d["dv"]
    lat, lon, alt = d["lla0"]; vn = d["v_ned0"]; rph = d["rph0_deg"]
    imu = pd.DataFrame(np.hstack([dth, dv]), index=t,
                       columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    pva = pd.Series({"lat": lat, "lon": lon, "alt": alt, "VN": vn[0], "VE": vn[1], "VD": vn[2],
                     "roll": rph[0], "pitch": rph[1], "heading": rph[2]})
    # warm-up: compile the numba loop
    inc = strapdown.compute_increments_from_imu(imu.iloc[:100], "increment")
    strapdown.Integrator(pva).integrate(inc)
    best = cpu = 1e9
    for _ in range(int(sys.argv[3])):
        t0, c0 = time.perf_counter(), time.process_time()
        inc = strapdown.compute_increments_from_imu(imu, "increment")
        integ = strapdown.Integrator(pva)
        traj = integ.integrate(inc)
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    np.savez(sys.argv[2], lat=traj.lat.values, lon=traj.lon.values, alt=traj.alt.values,
             roll=traj.roll.values, pitch=traj.pitch.values, heading=traj.heading.values,
             best_s=best, cpu_s=cpu, version=pyins.__version__ if hasattr(pyins, "__version__") else "1.0.1")
''')


def pyins_gravity_ecef(lat, lon, h):
    """pyins 1.0.1's gravity: Somigliana with the linear height term only, along the normal."""
    from threeline.core.geodesy.ellipsoid import A, ned_to_ecef_matrix
    from threeline.core.geodesy.gravity import normal_gravity
    g = normal_gravity(lat, 0.0) * (1 - 2 * np.asarray(h) / A)
    out = np.zeros(np.shape(g) + (3,))
    out[..., 2] = g
    return np.einsum("...ij,...j->...i", ned_to_ecef_matrix(lat, lon), out)


def make_record(minutes, cache):
    from threeline.core.geodesy.local_frame import LocalFrame
    from threeline.core.simulation.flight import straight_line_flight
    from threeline.core.simulation.imu import synthesize_imu
    if cache and os.path.exists(cache):
        d = np.load(cache)
        return {k: d[k] for k in d.files}
    frame = LocalFrame(np.radians(48.9), np.radians(8.9), 300.0)
    length = 70.0 * minutes * 60.0 - 2 * 70.0 * 5.0
    fl = straight_line_flight(frame, (0.0, 0.0), 60.0, length, 1500.0, 70.0, seed=11, lead_s=5.0)
    imu = synthesize_imu(fl, 200.0, "perfect", seed=1)
    t = imu.time
    check = np.linspace(0, t.size - 1, 61).astype(int)
    st = fl.state(t[check])
    tr = fl.trajectory(t[check])
    d = {"time": t, "dtheta": imu.dtheta, "dv": imu.dv, "check": check, "pos_e": st.pos_e,
         "vel_e": st.vel_e, "R_b_e": st.R_b_e, "lat": tr.lat, "lon": tr.lon, "h": tr.h,
         "rph": tr.rph, "v_ned": tr.v_ned}
    if cache:
        np.savez(cache, **d)
    return d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--pyins", default="/tmp/pyins_bench", help="folder with pyins installed (--target)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "threeline_bench_imu.npz"))
    ap.add_argument("--json", default=None, help="write the figures as JSON")
    a = ap.parse_args(argv)
    from threeline.core.geodesy.ellipsoid import geodetic_to_ecef, ned_to_ecef_matrix
    from threeline.core.ins.mechanization import NavState, mechanize
    from threeline.core.geometry.rotations import matrix_to_quaternion, rotation_angle, rph_to_matrix

    d = make_record(a.minutes, a.cache)
    t, dth, dv = d["time"], d["dtheta"], d["dv"]
    n = t.size
    s0 = NavState(t[0], d["pos_e"][0], d["vel_e"][0], matrix_to_quaternion(d["R_b_e"][0]))
    best = cpu = 1e9
    for _ in range(a.repeat):
        w, c = time.perf_counter(), time.process_time()
        sol = mechanize(t, dth, dv, s0)
        best = min(best, time.perf_counter() - w)
        cpu = min(cpu, time.process_time() - c)
    sol_pg = mechanize(t, dth, dv, s0, gravity=pyins_gravity_ecef)
    res = {"epochs": int(n), "duration_s": float(t[-1] - t[0]), "threeline_s": best,
           "threeline_cpu_s": cpu, "threeline_epochs_per_s": n / best}
    chk = d["check"]
    idx10 = int(np.argmin(np.abs(t[chk] - t[0] - 600.0)))

    def errs(r, R_b_e, ref_r, ref_R):
        lat, lon, _ = __import__("threeline.core.geodesy.ellipsoid", fromlist=["x"]).ecef_to_geodetic(ref_r)
        dn = np.einsum("nji,nj->ni", ned_to_ecef_matrix(lat, lon), r - ref_r)
        ang = rotation_angle(ref_R, R_b_e)
        return np.hypot(dn[:, 0], dn[:, 1]), np.abs(dn[:, 2]), ang

    tl = {k: errs(s.r[chk], s.R_b_e[chk], d["pos_e"], d["R_b_e"]) for k, s in
          (("normal", sol), ("pyins_gravity", sol_pg))}
    for k, (hz, vt, an) in tl.items():
        res[f"threeline_{k}_vs_truth"] = {"horizontal_m_10min": float(hz[idx10]), "vertical_m_10min": float(vt[idx10]),
                                          "attitude_rad_10min": float(an[idx10]), "horizontal_m_end": float(hz[-1]),
                                          "vertical_m_end": float(vt[-1]), "attitude_rad_end": float(an[-1])}
    if os.path.isdir(a.pyins):
        with tempfile.TemporaryDirectory() as tmp:
            inp, outp = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
            np.savez(inp, time=t, dtheta=dth, dv=dv,
                     lla0=np.array([np.degrees(d["lat"][0]), np.degrees(d["lon"][0]), d["h"][0]]),
                     v_ned0=d["v_ned"][0], rph0_deg=np.degrees(d["rph"][0]))
            runner = os.path.join(tmp, "run_pyins.py")
            with open(runner, "w") as f:
                f.write(PYINS_RUNNER)
            env = dict(os.environ, PYTHONPATH=a.pyins)
            p = subprocess.run([sys.executable, runner, inp, outp, str(a.repeat)], env=env,
                               capture_output=True, text=True)
            if p.returncode != 0:
                res["pyins_error"] = p.stderr[-2000:]
            else:
                o = np.load(outp)
                res["pyins_s"] = float(o["best_s"])
                res["pyins_epochs_per_s"] = n / float(o["best_s"])
                res["pyins_cpu_s"] = float(o["cpu_s"])
                res["speedup"] = res["pyins_s"] / best
                res["speedup_cpu"] = res["pyins_cpu_s"] / cpu
                # pyins returns n rows (initial + n-1 increments)
                lat, lon, alt = np.radians(o["lat"]), np.radians(o["lon"]), o["alt"]
                rp = geodetic_to_ecef(lat[chk], lon[chk], alt[chk])
                Rp = ned_to_ecef_matrix(lat[chk], lon[chk]) @ rph_to_matrix(
                    *np.radians([o["roll"][chk], o["pitch"][chk], o["heading"][chk]]))
                hz, vt, an = errs(rp, Rp, d["pos_e"], d["R_b_e"])
                res["pyins_vs_truth"] = {"horizontal_m_10min": float(hz[idx10]), "vertical_m_10min": float(vt[idx10]),
                                         "attitude_rad_10min": float(an[idx10]), "horizontal_m_end": float(hz[-1]),
                                         "vertical_m_end": float(vt[-1]), "attitude_rad_end": float(an[-1])}
                hz, vt, an = errs(rp, Rp, sol_pg.r[chk], sol_pg.R_b_e[chk])
                res["pyins_vs_threeline_pyins_gravity"] = {
                    "horizontal_m_10min": float(hz[idx10]), "vertical_m_10min": float(vt[idx10]),
                    "attitude_rad_10min": float(an[idx10]), "horizontal_m_end": float(hz[-1]),
                    "vertical_m_end": float(vt[-1]), "attitude_rad_end": float(an[-1]),
                    "horizontal_m_max": float(hz.max())}
    else:
        res["pyins_error"] = f"pyins not found in {a.pyins} (pip install --target {a.pyins} python-ins==1.0.1)"
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    return res


if __name__ == "__main__":
    main()
