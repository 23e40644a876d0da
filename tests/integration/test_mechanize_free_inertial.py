"""threeline:mechanize covers the whole IMU record (issue 15): a stationary record with GPS
for its first 10 s shows the Schuler oscillation through the algorithm itself."""
import json
import os

import numpy as np
import pytest

pytestmark = pytest.mark.qgis

GPS_S = 10.0
DRIFT_N = 0.1          # m/s: the GPS antenna creeps north while the IMU stands still


def _stationary_flight(frame, t0, duration, rph_deg=(0.4, -0.3, 40.0)):
    """A TrueFlight at rest at the m-frame origin (level body, given attitude)."""
    from threeline.core.simulation.flight import TrueFlight

    ang0 = np.radians(rph_deg)

    def kinematics(tau):
        z = np.zeros((np.size(tau), 3))
        return z, z, z, z + ang0, z, z

    return TrueFlight(frame, t0, t0 + duration, t0, kinematics, {"kind": "stationary"})


def _run(params):
    from qgis.core import QgsApplication, QgsProcessingContext, QgsProcessingFeedback

    from threeline.processing.algorithms.mechanize import MechanizeAlgorithm

    if QgsApplication.processingRegistry().algorithmById("threeline:mechanize") is not None:
        import processing
        return processing.run("threeline:mechanize", params)
    alg = MechanizeAlgorithm().create()
    ctx, fb = QgsProcessingContext(), QgsProcessingFeedback()
    ok, msg = alg.checkParameterValues(params, ctx)
    assert ok, msg
    res, ok = alg.run(params, ctx, fb)
    assert ok
    return res


def _schuler_run(good_mission, tmp_path, duration):
    """Mechanize a record at rest of ``duration`` s through the algorithm; returns (t since
    the last fix, north, east displacement from it (m), dv0 (m/s), omega_s, trajectory,
    gps_aided, summary, t0)."""
    from threeline.core.geodesy.ellipsoid import meridian_radius, prime_vertical_radius
    from threeline.core.geodesy.gravity import normal_gravity
    from threeline.core.io.csv_table import read_csv
    from threeline.core.io.gps_io import write_gps
    from threeline.core.io.imu_io import write_imu
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.trajectory_io import read_trajectory_csv
    from threeline.core.simulation.gps import synthesize_gps
    from threeline.core.simulation.imu import synthesize_imu

    strip_dir = good_mission.parent / "strip01"
    meta = json.loads((strip_dir / "strip.json").read_text())
    del meta["trajectory"]
    (strip_dir / "strip.json").write_text(json.dumps(meta))
    (strip_dir / "trajectory.csv").unlink()
    frame = load_mission(good_mission).frame()
    t0 = meta["line_times"]["t0"] - 60.0
    fl = _stationary_flight(frame, t0, duration)
    write_imu(strip_dir / "imu.csv", synthesize_imu(fl, 10.0, "perfect", seed=1).to_record())
    sg = synthesize_gps(fl, np.asarray(meta["lever_arm_gps_m"]), 1.0, noise_m=(0.0, 0.0, 0.0),
                        drift_m_s=(0.0, DRIFT_N, 0.0), t_end=t0 + GPS_S, seed=2)
    write_gps(strip_dir / "gps.csv", sg.to_record())
    out = tmp_path / "mech"
    res = _run({"MISSION": str(good_mission), "METHOD": "ekf", "IMU_GRADE": "perfect",
                "OUTPUT_FOLDER": str(out)})
    assert res["N_STRIPS"] == 1
    path = out / "strip01" / "trajectory.csv"
    tr = read_trajectory_csv(path)
    aided = read_csv(path, required=("time", "gps_aided"))["gps_aided"]
    summary = json.loads((out / "summary.json").read_text())
    lat0, lon0, h0 = frame.lat0, frame.lon0, frame.h0
    R = np.sqrt(meridian_radius(lat0) * prime_vertical_radius(lat0)) + h0
    w_s = np.sqrt(float(normal_gravity(lat0, h0)) / R)
    free = tr.time > t0 + GPS_S
    t = tr.time[free] - tr.time[free][0]
    north = (tr.lat[free] - lat0) * (meridian_radius(lat0) + h0)
    east = (tr.lon[free] - lon0) * (prime_vertical_radius(lat0) + h0) * np.cos(lat0)
    dv0 = float(np.hypot(tr.v_ned[free][0, 0], tr.v_ned[free][0, 1]))   # the truth is at rest
    return t, north - north[0], east - east[0], dv0, w_s, tr, aided, summary, t0


def test_schuler_rise_through_mechanize(qgis_app, good_mission, tmp_path):
    """25 min at rest, error-free IMU at 10 Hz, GPS for the first 10 s only, creeping north
    at 0.1 m/s (the velocity error the filter takes over): the output covers the record,
    flagged free inertial after the fix, and the north error follows the first quarter
    of the Schuler oscillation dv0 / omega_s sin(omega t): frequency and amplitude (from
    the velocity error at the last fix) fitted within 1 % / 2 %."""
    from scipy.optimize import curve_fit

    t, north, east, dv0, w_s, tr, aided, summary, t0 = _schuler_run(good_mission, tmp_path, 1500.0)
    assert tr.time[0] == pytest.approx(t0) and tr.time[-1] == pytest.approx(t0 + 1500.0)
    assert np.all(aided[tr.time > t0 + GPS_S + 1.5] == 0) and np.all(aided[tr.time < t0 + GPS_S - 1] == 1)
    warn = " ".join(summary["strips"]["strip01"]["warnings"])
    assert "after the last GPS fix" in warn and f"{t0 + 1500.0:.3f}" in warn
    assert abs(dv0 - DRIFT_N) < 0.005
    (amp, w, c), _ = curve_fit(lambda x, a, w, c: a * np.sin(w * x) + c * (1 - np.cos(w * x)), t, north,
                               p0=(dv0 / w_s, w_s, 0.0))
    assert abs(w / w_s - 1.0) < 0.01
    assert abs(amp / (dv0 / w_s) - 1.0) < 0.02
    assert np.max(np.abs(east)) < 0.05 * amp
    # the sigmas grow with the free-inertial span
    assert tr.sigmas["sigma_n"][-1] > 10 * tr.sigmas["sigma_n"][tr.time <= t0 + GPS_S][-1]


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("THREELINE_SLOW"), reason="slow (about 2-3 min): set THREELINE_SLOW=1")
def test_schuler_period_through_mechanize(qgis_app, good_mission, tmp_path):
    """95 min at rest (as the 25 min test): the full Schuler period 2 pi sqrt(R/g) =
    84.4 min from the zero crossings of the north error, within 1 %, and the amplitude over
    the first period from the velocity error at the last fix, within 3 %."""
    t, north, east, dv0, w_s, tr, aided, summary, t0 = _schuler_run(good_mission, tmp_path, 5700.0)
    cross = np.flatnonzero(np.diff(np.sign(north[1:])) != 0)
    period = 2.0 * np.mean(np.diff(t[1:][cross]))
    assert cross.size >= 2
    assert abs(period - 2 * np.pi / w_s) / (2 * np.pi / w_s) < 0.01
    assert abs(period / 60.0 - 84.4) < 1.0
    first = t < 70 * 60
    amp = np.max(np.hypot(north, east)[first])
    assert abs(amp - dv0 / w_s) / (dv0 / w_s) < 0.03
