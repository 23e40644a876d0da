"""Figures of the simulator's motion part (core/simulation/{flight,imu,imu_errors,gps}).

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/bench_sim_motion.py [duration_s]

1. IMU synthesis time and peak memory for a straight line of ``duration_s`` (default
   3600 s = 720k epochs at 200 Hz), sagem grade.
2. Consistency: error-free increments of a 10 km line integrated by the two reference
   integrators (core/simulation/reference_integration.py) against the true flight.
3. Error models: measured ARW / VRW (overlapping Allan deviation at 2 s, one hour of
   noise), sagem-faulty / sagem increment-noise ratio on a turbulent line, and the
   free-inertial drift of every grade over the 10 km line (no GPS).
"""
import resource
import sys
import time
import tracemalloc

import numpy as np

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.simulation import reference_integration as ri
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.imu import synthesize_imu
from threeline.core.simulation.imu_errors import DEG_SQRT_H, IMU_GRADES, apply_imu_errors

FRAME = LocalFrame(np.radians(48.93), np.radians(8.95), 250.0)


def synthesis_timing(duration):
    speed = 70.0
    fl = straight_line_flight(FRAME, (-0.5 * speed * duration, 0.0), 30.0, speed * (duration - 40.0), 2300.0,
                              speed, Turbulence(), seed=1)
    tracemalloc.start()
    t0 = time.perf_counter()
    imu = synthesize_imu(fl, 200.0, "sagem", seed=3)
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    print(f"synthesis: {imu.time.size} epochs ({fl.duration:.0f} s at 200 Hz) in {dt:.1f} s, "
          f"peak traced memory {peak:.0f} MiB, "
          f"max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


def consistency():
    fl = straight_line_flight(FRAME, (-5000.0, 1000.0), 62.0, 10000.0, 2300.0, 70.0, Turbulence(), seed=21,
                              roll_manoeuvre=10.0)
    imu = synthesize_imu(fl, 200.0, "perfect")
    st0 = fl.state(imu.time[:1])
    for fn in (ri.integrate_spline, ri.integrate_increments):
        t0 = time.perf_counter()
        sol = fn(imu.time, imu.dtheta, imu.dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
        c = ri.compare(sol, fl)
        print(f"{fn.__name__:22s} ({time.perf_counter() - t0:.1f} s): max position error {c['pos_max_m']:.2e} m, "
              f"velocity {c['vel_max_m_s']:.2e} m/s, attitude {c['att_max_rad']:.2e} rad over {fl.duration:.0f} s")
    return fl, st0


def error_models(fl, st0):
    dt, n = 0.005, 720000
    z = np.zeros((n, 3))
    for name in ("navigation", "sagem", "sagem-noisy", "sagem-faulty", "sagem-faulty-undithered", "tactical"):
        g = IMU_GRADES[name]
        dth, dv, _ = apply_imu_errors(z, z, dt, g, np.random.default_rng(1))
        m = 400
        out = []
        for x in (dth, dv):
            c = np.vstack([np.zeros(3), np.cumsum(x, axis=0)])
            d = c[2 * m:] - 2 * c[m:-m] + c[:-2 * m]
            out.append(np.sqrt(0.5 * np.mean(d ** 2, axis=0)) / 2.0 * np.sqrt(2.0))
        print(f"{name:13s} ARW {np.round(out[0] / DEG_SQRT_H, 4)} deg/sqrt(h) (spec {g.gyro_arw_deg_sqrt_h:.4f}), "
              f"VRW {np.round(out[1] * 60, 4)} m/s/sqrt(h) (spec {g.accel_vrw_m_s_sqrt_h:.4f})"
              + ("  [zero signal: no dither, rounding to 0]"
                 if not g.quantization_carry and g.adc_dither == 0 else ""))
    res = {}
    for name in IMU_GRADES:
        imu = synthesize_imu(fl, 200.0, name, seed=9)
        eg = (imu.dtheta - imu.dtheta_true)[1:]
        ea = (imu.dv - imu.dv_true)[1:]
        res[name] = (eg - eg.mean(0)).std(0), (ea - ea.mean(0)).std(0)
        sol = ri.integrate_increments(imu.time, imu.dtheta, imu.dv, st0.pos_e[0], st0.vel_e[0], st0.R_b_e[0])
        c = ri.compare(sol, fl)
        print(f"{name:13s} free-inertial after {fl.duration:.0f} s: position {c['pos_final_m']:.3g} m, "
              f"attitude {np.degrees(c['att_final_rad']) * 3600:.3g} arcsec; rate noise "
              f"{np.round(np.degrees(res[name][0]) / dt, 4)} deg/s")
    for name in ("sagem-noisy", "sagem-faulty", "sagem-faulty-undithered"):
        print(f"{name} / sagem noise ratio: gyro", np.round(res[name][0] / res["sagem"][0], 3),
              "accel", np.round(res[name][1] / res["sagem"][1], 3))


if __name__ == "__main__":
    synthesis_timing(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0)
    error_models(*consistency())
