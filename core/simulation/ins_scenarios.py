"""GPS/INS test records that the accuracy checks fly (bench/ins_accuracy.py, tests).

:func:`quiet_run_in_line`: issue 15's straight-line heading record. A straight,
level, calm run-in along the line (constant crab: the wind), turbulence setting in over
``ramp_s`` at the start of the imaged line, the turbulent line, and nothing after it
but a few seconds: no turn anywhere in the record. 48.9 N, line heading 60 deg, 1500 m,
70 m/s, IMU 200 Hz, GPS 2 Hz with white noise (north, east, up), lever arm
LEVER_ARM_M - the scenario of docs/ins.md's tables.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geodesy.local_frame import LocalFrame
from .flight import TrueFlight, Turbulence, quiet_run_in, straight_line_flight
from .gps import synthesize_gps
from .imu import synthesize_imu

LEVER_ARM_M = (0.1, 0.0, -1.2)
LATITUDE_DEG, LONGITUDE_DEG, GROUND_M = 48.9, 8.9, 300.0


@dataclass
class InsRecord:
    """A simulated strip record: the true ``flight``, the ``imu`` (ImuRecord) and ``gps``
    (GpsRecord) records, the ``lever_arm`` (3,) m, and the imaged line [t_line_start,
    t_line_end] (GPS s) on which the figures are taken."""

    flight: TrueFlight
    imu: object
    gps: object
    lever_arm: np.ndarray
    t_line_start: float
    t_line_end: float


def quiet_run_in_line(run_in_s=30.0, line_s=150.0, turbulence: Turbulence | None = None, ramp_s=10.0,
                      tail_s=5.0, grade="navigation", gps_noise_m=(0.01, 0.01, 0.02), gps_rate_hz=2.0,
                      seed=3, imu_seed=1, gps_seed=2) -> InsRecord:
    """The record of module docstring: ``run_in_s`` of calm straight flight (the
    turbulence's crab angle kept, everything else still), the turbulence (default
    :class:`.flight.Turbulence`) setting in over the ``ramp_s`` before the line
    (:func:`.flight.quiet_run_in`), a ``line_s`` line, ``tail_s`` after it. ``grade``:
    IMU grade name or ImuGrade; seeds: flight motion, IMU errors, GPS noise."""
    turb = Turbulence() if turbulence is None else turbulence
    calm = dataclasses.replace(Turbulence.none(), crab_deg=turb.crab_deg)
    frame = LocalFrame(np.radians(LATITUDE_DEG), np.radians(LONGITUDE_DEG), GROUND_M)
    speed = 70.0
    args = (frame, (0.0, 0.0), 60.0, speed * float(line_s), 1500.0, speed)
    rough = straight_line_flight(*args, turbulence=turb, seed=seed, lead_s=max(run_in_s, tail_s))
    still = straight_line_flight(*args, turbulence=calm, seed=seed, lead_s=max(run_in_s, tail_s))
    fl = quiet_run_in(rough, still, rough.t_line_start, ramp_s)
    t0, t1 = fl.t_line_start - run_in_s, fl.t_line_end + tail_s
    lever = np.asarray(LEVER_ARM_M, float)
    imu = synthesize_imu(fl, 200.0, grade, seed=imu_seed, t_start=t0, t_end=t1)
    gps = synthesize_gps(fl, lever, gps_rate_hz, noise_m=gps_noise_m, seed=gps_seed, t_start=t0, t_end=t1)
    return InsRecord(fl, imu.to_record(), gps.to_record(), lever, fl.t_line_start, fl.t_line_end)
