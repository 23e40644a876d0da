"""Mechanization of every strip of a mission (behind ``threeline:mechanize``).

For each strip with ``imu`` and ``gps`` (docs/formats.md, section 5): integrate
(:func:`.integration.integrate_strip`), then write into ``OUTPUT_FOLDER/<strip>/``:

* ``trajectory.csv`` (IMU centre at the IMU rate over the whole IMU record, sigma_*
  columns, ``gps_aided`` 1/0: 0 on the free-inertial spans without GPS) and the SBET copy
  ``trajectory.out`` (docs/formats.md, section 5, core/io/trajectory_io writers);
* ``sensor_errors.csv``: estimated gyro biases (deg/h) and accelerometer biases
  (micro-g) with sigmas at the filter nodes (ekf);
* ``exterior_orientation.csv``: line, time, X0 (m frame, m) and omega/phi/kappa (deg)
  of R_c^m for every scan line (when the number of lines is known);
* ``mechanization.png``: trajectory and estimated sensor errors (matplotlib, if
  installed);

and ``OUTPUT_FOLDER/summary.json`` with the per-strip summaries. Strips holding only an
external trajectory are skipped (reported). ``calibration``: a calibration.json (or its
folder) of a previous aerotriangulation: its lever arm of the antenna replaces the
strip's, and the strip's INS terms are fed back (paper figure 1).

Everything is written into a temporary sibling of ``OUTPUT_FOLDER`` and moved into it
at the end: a cancel or a failure leaves no half-written strip folder.
"""
from __future__ import annotations

import numpy as np

from ..io.csv_table import write_csv
from ..geometry.rotations import matrix_to_opk


def write_sensor_errors(path, sens):
    """sensor_errors.csv: time, gyro bias (deg/h) and accel bias (micro-g) with sigmas."""
    cols, header = [sens.time], ["time"]
    units = {"gyro_bias": np.degrees(1.0) * 3600.0, "accel_bias": 1.0 / 9.80665e-6,
             "gyro_scale": 1e6, "accel_scale": 1e6, "gps_offset": 1.0}
    suffix = {"gyro_bias": "deg_h", "accel_bias": "ug", "gyro_scale": "ppm", "accel_scale": "ppm",
              "gps_offset": "m"}
    for key, val in sens.values.items():
        for i, ax in enumerate("xyz"):
            header.append(f"{key}_{ax}_{suffix[key]}")
            cols.append(val[:, i] * units[key])
        for i, ax in enumerate("xyz"):
            header.append(f"sigma_{key}_{ax}_{suffix[key]}")
            cols.append(sens.sigmas[key][:, i] * units[key])
    write_csv(path, header, cols)     # estimated sensor errors (core/ins/ekf.py), b frame


def write_exterior_orientation(path, eo):
    o, p, k = matrix_to_opk(eo["R_c_m"])
    X = eo["X0_m"]
    # perspective centre in the m frame (ENU at the mission origin, m), R_c^m = Rx(omega) Ry(phi) Rz(kappa), deg
    write_csv(path, ["line", "time", "x_m", "y_m", "z_m", "omega", "phi", "kappa"],
              [eo["line"], eo["time"], X[:, 0], X[:, 1], X[:, 2], np.degrees(o), np.degrees(p),
               np.degrees(k)])


def plot_strip(path, result, frame):
    """PNG with the trajectory (m frame), attitude and its sigmas, and the estimated
    sensor errors. Returns False when matplotlib is missing."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return False
    tr = result.trajectory
    t = tr.time - tr.time[0]
    xm = frame.geodetic_to_m(tr.lat, tr.lon, tr.h)
    # matplotlib's object API: no pyplot, no global backend switch in the QGIS process
    fig = Figure(figsize=(12, 8))
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 2)
    ax[0, 0].plot(xm[:, 0], xm[:, 1], lw=0.8)
    ax[0, 0].set_xlabel("east (m)"), ax[0, 0].set_ylabel("north (m)")
    ax[0, 0].set_title(f"trajectory ({result.method})"), ax[0, 0].axis("equal")
    for i, name in enumerate(("roll", "pitch", "heading")):
        ax[0, 1].plot(t, np.degrees(tr.rph[:, i] - np.median(tr.rph[:, i])), lw=0.6,
                      label=f"{name} - median")
    ax[0, 1].set_xlabel("t (s)"), ax[0, 1].set_ylabel("deg"), ax[0, 1].legend(fontsize=8)
    ax[0, 1].set_title("attitude")
    for k in ("sigma_roll", "sigma_pitch", "sigma_heading", "sigma_n", "sigma_e", "sigma_u"):
        if k in tr.sigmas:
            is_ang = k in ("sigma_roll", "sigma_pitch", "sigma_heading")
            ax[1, 0].semilogy(t, np.degrees(tr.sigmas[k]) if is_ang else tr.sigmas[k], lw=0.8,
                       label=k + (" (deg)" if is_ang else " (m)"))
    ax[1, 0].set_xlabel("t (s)"), ax[1, 0].set_title("a posteriori sigmas"), ax[1, 0].legend(fontsize=7)
    s = result.sensor_errors
    if s is not None:
        ts = s.time - tr.time[0]
        for i, axn in enumerate("xyz"):
            ax[1, 1].plot(ts, np.degrees(s.values["gyro_bias"][:, i]) * 3600, lw=0.8, label=f"gyro {axn} (deg/h)")
        a2 = ax[1, 1].twinx()
        for i, axn in enumerate("xyz"):
            a2.plot(ts, s.values["accel_bias"][:, i] / 9.80665e-6, "--", lw=0.8, label=f"accel {axn} (ug)")
        ax[1, 1].legend(fontsize=7, loc="upper left"), a2.legend(fontsize=7, loc="upper right")
    else:
        al = result.alignment
        ax[1, 1].bar(range(6), np.r_[np.degrees(al.gyro_bias) * 3600, al.accel_bias / 9.80665e-6])
        ax[1, 1].set_xticks(range(6), ["bg x", "bg y", "bg z", "ba x", "ba y", "ba z"])
        ax[1, 1].set_ylabel("deg/h | micro-g")
    ax[1, 1].set_title("estimated sensor errors")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return True
