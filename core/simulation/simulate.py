"""The mission simulator's top level: :func:`simulate_mission` writes a mission folder
in the docs/formats.md, section 5 formats, with ``truth/``.

Layout of the output folder::

    mission.json  camera.json (+ camera_<channel>_detectors.csv)  simulation.json
    ground_points.csv   (surveyed: truth + N(0, sigma) of the stated sigmas)
    measurements.csv    (truth + N(0, 0.3 px), source manual)
    strips/<name>/strip.json forward.tif nadir.tif backward.tif imu.csv gps.csv
                  [trajectory.csv: an external GNSS/INS solution with attitude errors]
    truth/<name>/trajectory.csv  truth/calibration.json  truth/ground_points.csv
    truth/measurements.csv  truth/dem.tif  truth/ortho.tif

What is true and what is nominal:

* The images, ``truth/measurements.csv`` and the IMU/GPS records come from the TRUE
  geometry: the flight of :mod:`.flight` sampled at ``truth_rate_hz`` into
  ``truth/<strip>/trajectory.csv`` (rendering and truth projections use exactly that
  file's content through :class:`~threeline.core.geometry.trajectory.TrajectoryInterpolator`),
  the true boresight and lever arms of ``truth/calibration.json``, the camera of
  ``camera.json`` (including its butted-array detector tables: interior orientation
  has no error).
* ``strip.json`` carries the a priori calibration: boresight 0 and the lever arms as
  surveyed (truth + N(0, ``lever_arm_survey_sigma_m``) per axis).
* ``strips/<s>/trajectory.csv`` (``store_trajectory``) is the true trajectory with
  the attitude errors of paper eq. 2 (offsets and drifts per strip, drawn from
  ``ins_offset_sigma_deg`` and ``ins_drift_sigma_deg_s``) and the GPS offset and
  drift in its positions: stored = true - correction (docs/formats.md, section 3), so
  ``truth/calibration.json`` holds these corrections per strip (t_ref = mid-strip).
  The GPS record has the same offset and drift (ENU, m frame, t_ref = mid-strip).

Ground points: a jittered grid over every strip's triple-overlap area (thinned so the
plates stay apart), kept when all three channels of a strip see them (OK flag of
``ground_to_image`` and 1.5 px inside the raster); control points nearest to the
area's corners and long-side middles. ``ground_points.csv`` holds surveyed values
(truth + N(0, sigma)), ``truth/ground_points.csv`` the truth, both with the stated
sigmas.

``render_images=False`` (for runs that only need the geometry, e.g. the bundle
adjustment of the full ``dpa`` preset, whose rendering takes ~22 min): the strip images
are written blank (sparse DEFLATE GeoTIFFs of the right size, every pixel 0, no pixel
written), the truth ortho only at the DEM pixel, and ``simulation.json`` says
``"images": "not rendered"`` (else ``"rendered"``); everything else is identical.

Output is written into a temporary folder beside ``output_folder`` and renamed at the
end, so a failure or a cancel leaves nothing half-written. Deterministic per seed:
files do not contain timings or the output path (timings are in the returned summary);
image coordinates are rounded to 1e-7 px and ground coordinates to 1e-6 m so that a
last-bit difference of a threaded BLAS cannot change a file.
"""
from __future__ import annotations

import os
import time as _time

import numpy as np
from osgeo import gdal

from ..errors import InputError, OutputError
from ..geometry.calibration import Calibration, StripCorrection
from ..geodesy.crs import MissionCrs
from ..geodesy.local_frame import LocalFrame
from ..io.atomic import atomic_folder
from ..io.calibration_io import write_calibration
from ..io.camera_io import write_camera
from ..io.ground_points_io import GroundPoints, write_ground_points
from ..io.jsonfile import write_json
from ..io.measurements_io import write_measurements
from ..io.mission_io import StripData, write_mission_json, write_strip_data
from ..io.trajectory_io import write_trajectory
from ..geometry.line_times import LineTimes
from ..geometry.sensor_model import PushbroomModel
from ..geometry.trajectory import Trajectory, TrajectoryInterpolator
from ..progress import Progress
from .flight import Manoeuvre, Turbulence, straight_line_flight
from .gps import synthesize_gps
from .imu import synthesize_imu
from .measurements import noisy_measurements, seen_in_all_channels, truth_measurements
from .presets import CHANNELS, dpa_camera, resolve_options
from .render import SensorRadiometry, StripRenderer
from .scene import (Radiance, choose_control, crs_box_of_m_bounds, jittered_points, place_terrain, strip_frame,
                    thin_points, write_truth_rasters)
from .targets import TargetField
from .texture import TextureMosaic

FORMAT = "threeline-simulation/1"
TURN_S = 120.0          # time between strips (procedure turn)


def _rng(seed, *tag):
    return np.random.default_rng([int(seed), *tag])


def turn_duration_s(cfg):
    """Upper bound of the time of one lead-in turn plus its run-in (s): 180 deg at 25 deg
    bank and 70 m/s takes 56 s (tan(bank) = V turn_rate / g), roll-in/out included."""
    turn = float(cfg.get("lead_turn_deg") or 0.0)
    if turn <= 0:
        return 0.0
    rate = 9.81 * np.tan(np.radians(cfg["turn_bank_deg"])) / cfg["speed_m_s"]
    return np.radians(turn) / rate + 16.0 + cfg["run_in_s"]


def plan_strips(cfg, frame):
    """Strip plans: dicts with name, heading_deg, start_en (m), across offset (m),
    t0, manoeuvre; strips side by side, alternating directions."""
    n = cfg["n_strips"]
    ua, uc = strip_frame(cfg["heading_deg"])
    spacing = cfg["swath_m"] * (1.0 - cfg["side_overlap"])
    L = cfg["strip_length_m"]
    duration = L / cfg["speed_m_s"] + 2 * cfg["lead_s"] + 2 * turn_duration_s(cfg)
    plans = []
    for k in range(n):
        off = (k - (n - 1) / 2) * spacing
        rev = cfg["alternate_directions"] and k % 2 == 1
        centre = off * uc
        start = centre + (0.5 * L if rev else -0.5 * L) * ua
        man = None
        if cfg["roll_manoeuvre_deg"] and k == (n // 2 if n > 1 else 0):
            man = Manoeuvre("roll", float(cfg["roll_manoeuvre_deg"]), 20.0)
        plans.append({"name": f"strip{k + 1:02d}",
                      "heading_deg": (cfg["heading_deg"] + (180.0 if rev else 0.0)) % 360.0,
                      "start_en_m": start, "across_offset_m": off, "reversed": bool(rev),
                      "t0": cfg["t0"] + k * (duration + TURN_S), "manoeuvre": man})
    return plans


def mission_bounds(cfg, plans, margin=800.0):
    """m-frame (emin, nmin, emax, nmax) covering every channel's ground coverage."""
    ua, uc = strip_frame(cfg["heading_deg"])
    H = cfg["height_above_terrain_m"]
    reach = H * np.tan(np.radians(cfg["view_angle_deg"])) + margin
    half = 0.5 * cfg["strip_length_m"] + reach
    offs = [p["across_offset_m"] for p in plans]
    c_lo, c_hi = min(offs) - 0.5 * cfg["swath_m"] - margin, max(offs) + 0.5 * cfg["swath_m"] + margin
    pts = np.array([a * ua + c * uc for a in (-half, half) for c in (c_lo, c_hi)])
    return (float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max()))


def _draw_boresight(rng):
    mag = rng.uniform(0.1, 0.5, 3)
    return np.radians(mag * rng.choice([-1.0, 1.0], 3))


def _write_blank_images(paths, camera, n_lines):
    """Strip images of the right size (detectors x n_lines, Byte, docs/formats.md, section 4) with
    no pixel written (``render_images=False``): sparse DEFLATE GeoTIFFs whose every
    pixel reads 0, for runs that only need the geometry (measurements, navigation).
    Returns the render statistics entry ``{"images": "not rendered"}``."""
    drv = gdal.GetDriverByName("GTiff")
    for ch, path in paths.items():
        ds = drv.Create(path, int(camera.channel(ch).detectors), int(n_lines), 1, gdal.GDT_Byte,
                        ["SPARSE_OK=TRUE", "COMPRESS=DEFLATE", "TILED=YES", "BIGTIFF=IF_SAFER"])
        if ds is None:
            raise OSError(f"cannot create {path}: {gdal.GetLastErrorMsg()}")
        ds = None
    return {"images": "not rendered"}


def _stored_trajectory(truth: Trajectory, frame, corr: StripCorrection, gps_offset, gps_drift):
    """The external navigation solution: true - correction (docs/formats.md, section 3)."""
    rph = truth.rph - corr.attitude_correction(truth.time)
    rph[:, 2] = np.angle(np.exp(1j * rph[:, 2]))
    pos = frame.geodetic_to_m(truth.lat, truth.lon, truth.h)
    dt = (truth.time - corr.t_ref)[:, None]
    pos = pos + np.asarray(gps_offset, float) + np.asarray(gps_drift, float) * dt
    lat, lon, h = frame.m_to_geodetic(pos)
    R_n_m = frame.R_n_m(lat, lon)
    v_m = np.einsum("nij,nj->ni", frame.R_n_m(truth.lat, truth.lon), truth.v_ned) + np.asarray(gps_drift, float)
    v_ned = np.einsum("nji,nj->ni", R_n_m, v_m)
    return Trajectory(truth.time, lat, lon, h, v_ned, rph)


def _check_output(output_folder, overwrite):
    out = os.path.abspath(os.fspath(output_folder))
    if os.path.exists(out):
        if not os.path.isdir(out):
            raise OutputError(f"output folder {out} exists and is not a folder")
        if os.listdir(out) and not overwrite:
            raise OutputError(f"output folder {out} is not empty (pass overwrite=True to replace it)")
    return out


def simulate_mission(preset="mini", seed=0, output_folder=None, progress=None, overwrite=False,
                     **options) -> dict:
    """Simulate a mission (module doc) and write it to ``output_folder``.

    ``preset``: "mini", "dpa" or "block" (:mod:`.presets`); ``seed``: every random
    draw derives from it; ``options``: any key of :func:`.presets.resolve_options`
    (e.g. ``imu_grade``, ``gps_offset_m``, ``gps_drift_m_s``, ``gps_noise_m``: all three
    east, north, up,
    ``n_lines`` / ``strip_length_m``, ``n_strips``, ``n_control``, ``binning``,
    ``render_images``); ``progress``: a :class:`..progress.Progress` or feedback
    (fraction and step messages; raises :class:`..errors.Canceled`). The mission is
    written into a temporary sibling folder and moved into place at the end, so a
    cancel or a failure leaves nothing behind. Returns a summary dict (paths,
    counts, timings in seconds, renderer statistics).
    """
    if output_folder is None:
        raise InputError("simulate_mission needs an output_folder")
    progress = Progress.wrap(progress)
    t_all = _time.perf_counter()
    cfg = resolve_options(preset, **options)
    cfg["seed"] = int(seed)
    out = _check_output(output_folder, overwrite)
    timings = {}
    with atomic_folder(out, replace=True) as tmp:
        summary = _simulate(cfg, tmp, progress, timings)
        progress.check()
    timings["total_s"] = _time.perf_counter() - t_all
    summary.update({"output_folder": out, "mission": os.path.join(out, "mission.json"), "timings": timings})
    progress.set(1.0, "done")
    return summary


def prepare_scene(cfg):
    """Frame, mission CRS, strip plans, bounds, terrain, texture and camera of a
    resolved configuration (:func:`.presets.resolve_options`): a dict."""
    crs0 = MissionCrs(cfg["crs"])
    lat0, lon0, _ = crs0.crs_to_geodetic(*cfg["centre_xy"], 0.0)
    frame = LocalFrame(float(lat0[0]), float(lon0[0]), float(cfg["base_height_m"]))
    mcrs = MissionCrs(cfg["crs"], frame)
    plans = plan_strips(cfg, frame)
    bounds = mission_bounds(cfg, plans)
    dem, surface, terrain_info = place_terrain(cfg["dem_path"], frame, bounds, cfg["base_height_m"],
                                               cfg["relief_scale"], cfg["surface_spacing_m"])
    gsd = cfg["gsd_m"]
    texture = TextureMosaic(cfg["texture_paths"], cfg["texture_resolution_gsd"] * gsd, cfg["texture_rotation_deg"],
                            (bounds[0], bounds[3]), cfg["texture_contrast"])
    camera = dpa_camera(cfg["binning"], cfg["butting_offset_um"])
    return {"frame": frame, "mcrs": mcrs, "plans": plans, "bounds": bounds, "dem": dem, "surface": surface,
            "terrain_info": terrain_info, "texture": texture, "camera": camera}


def true_strip(cfg, scene, k, boresight, la_cam, la_gps):
    """Flight, truth trajectory, line times and TRUE PushbroomModel of strip k."""
    p = scene["plans"][k]
    turb = Turbulence(**cfg["turbulence"])
    H_fly = cfg["base_height_m"] + cfg["height_above_terrain_m"]
    fl = straight_line_flight(scene["frame"], p["start_en_m"], p["heading_deg"], cfg["strip_length_m"], H_fly,
                              cfg["speed_m_s"], turb, seed=[cfg["seed"], 2, k], t0=p["t0"], lead_s=cfg["lead_s"],
                              roll_manoeuvre=p["manoeuvre"], lead_turn_deg=cfg["lead_turn_deg"],
                              turn_bank_deg=cfg["turn_bank_deg"], run_in_s=cfg["run_in_s"],
                              turn_side=-1 if p["reversed"] else 1)
    truth_traj = fl.trajectory(rate_hz=cfg["truth_rate_hz"])
    lt = LineTimes(t0=fl.t_line_start, dt=cfg["dt_line_s"], n_lines=cfg["n_lines"])
    model = PushbroomModel(scene["camera"], lt, TrajectoryInterpolator(truth_traj, scene["frame"]), la_cam, la_gps,
                           boresight, None, n_lines=cfg["n_lines"], name=p["name"])
    t_ref = float(lt.time(0.5 * (cfg["n_lines"] - 1)))
    return {"plan": p, "flight": fl, "truth": truth_traj, "line_times": lt, "model": model, "t_ref": t_ref}


def _simulate(cfg, tmp, progress, timings):
    seed = cfg["seed"]

    def report(pct, msg):
        progress.set(pct / 100.0, msg)
    check_cancel = progress.check
    t = _time.perf_counter()
    report(0.0, "scene")
    sc = prepare_scene(cfg)
    frame, mcrs, plans, bounds = sc["frame"], sc["mcrs"], sc["plans"], sc["bounds"]
    surface, terrain_info, texture, camera = sc["surface"], sc["terrain_info"], sc["texture"], sc["camera"]
    gsd = cfg["gsd_m"]
    timings["scene_s"] = _time.perf_counter() - t
    check_cancel()

    # ---- calibration truth -----------------------------------------------------------
    rng_cal = _rng(seed, 1)
    boresight = (np.radians(cfg["boresight_deg"]) if cfg["boresight_deg"] is not None else _draw_boresight(rng_cal))
    la_cam = np.asarray(cfg["lever_arm_camera_m"], float)
    la_gps = np.asarray(cfg["lever_arm_gps_m"], float)
    sig_la = float(cfg["lever_arm_survey_sigma_m"])
    la_cam_apriori = la_cam + rng_cal.normal(0.0, sig_la, 3)
    la_gps_apriori = la_gps + rng_cal.normal(0.0, sig_la, 3)

    # ---- flights and true models -----------------------------------------------------
    t = _time.perf_counter()
    strips = [true_strip(cfg, sc, k, boresight, la_cam, la_gps) for k in range(len(plans))]
    timings["flights_s"] = _time.perf_counter() - t
    check_cancel()
    report(3.0, "ground points")

    # ---- ground points ----------------------------------------------------------------
    t = _time.perf_counter()
    H = cfg["height_above_terrain_m"]
    reach = H * np.tan(np.radians(cfg["view_angle_deg"])) + cfg["point_margin_m"]
    L = cfg["strip_length_m"]
    half_w = 0.5 * cfg["swath_m"] - cfg["point_margin_m"]
    rects = []
    for s in strips:
        p = s["plan"]
        ua, uc = strip_frame(p["heading_deg"])
        rects.append((p["start_en_m"], ua, uc, (reach, L - reach), (-half_w, half_w)))
    if reach >= L - reach:
        raise ValueError(f"strip of {L:.0f} m too short for points seen by all three channels "
                         f"(needs more than {2 * reach:.0f} m)")
    rng_pts = _rng(seed, 3)
    en, _, _ = jittered_points(rng_pts, rects, int(cfg["n_points"]))
    en = en[thin_points(en, TargetField.min_spacing(cfg["plate_size_m"], 3.0 * gsd))]
    X_all = np.column_stack([en, surface.height_m(en[:, 0], en[:, 1])])
    X_all = X_all[np.isfinite(X_all[:, 2])]
    models = {s["plan"]["name"]: s["model"] for s in strips}
    ids_all = np.array([f"C{k:04d}" for k in range(len(X_all))], dtype=object)
    meas_all, _ = truth_measurements(models, ids_all, X_all, surface, cfg["measurement_sigma_px"])
    keep = seen_in_all_channels(meas_all, ids_all)
    X_m = X_all[keep]
    ids = np.array([f"P{k + 1:03d}" for k in range(len(X_m))], dtype=object)
    rename = dict(zip(ids_all[keep], ids))
    sel = np.array([i in rename for i in meas_all.ids])
    truth_meas = meas_all.subset(sel)
    truth_meas.ids = np.array([rename[i] for i in truth_meas.ids], dtype=object)
    ua0, uc0 = strip_frame(cfg["heading_deg"])
    A, C = X_m[:, :2] @ ua0, X_m[:, :2] @ uc0
    box = (A.min(), A.max(), C.min(), C.max()) if len(A) else (0, 0, 0, 0)
    ctrl = choose_control((A, C), int(cfg["n_control"]), box)
    role = np.array(["check"] * len(X_m), dtype=object)
    role[ctrl] = "control"
    sig = np.array([cfg["control_sigma_m"] if r == "control" else cfg["check_sigma_m"] for r in role],
                   float).reshape(-1, 3)
    xyz_true = np.round(mcrs.m_to_crs(X_m), 6) if len(X_m) else np.zeros((0, 3))
    xyz_survey = np.round(xyz_true + rng_pts.standard_normal(xyz_true.shape) * sig, 6)
    # 1e-7 px rounding: the files stay identical across runs even if a threaded BLAS
    # changes the last bit of a projection
    truth_meas.line, truth_meas.sample = np.round(truth_meas.line, 7), np.round(truth_meas.sample, 7)
    noisy = noisy_measurements(truth_meas, cfg["measurement_sigma_px"], _rng(seed, 4))
    noisy.line, noisy.sample = np.round(noisy.line, 7), np.round(noisy.sample, 7)
    timings["points_s"] = _time.perf_counter() - t
    check_cancel()

    # ---- rendering -----------------------------------------------------------------------
    t = _time.perf_counter()
    targets = TargetField(X_m[:, :2], cfg["plate_size_m"], margin_m=3.0 * gsd)
    radiance = Radiance(texture, targets, cfg["sun_azimuth_deg"], cfg["sun_elevation_deg"], cfg["ambient"])
    radiometry = SensorRadiometry(cfg["dark_dn"], cfg["gain_dn"], cfg["e_per_dn"], cfg["read_noise_e"],
                                  cfg["psf_sigma_px"], int(cfg["n_sub"]))
    render_stats = {}
    image_paths = {}
    n_s = len(strips)
    for k, s in enumerate(strips):
        name = s["plan"]["name"]
        folder = os.path.join(tmp, "strips", name)
        os.makedirs(folder, exist_ok=True)
        paths = {ch: os.path.join(folder, f"{ch}.tif") for ch in CHANNELS}
        if cfg["render_images"]:
            r = StripRenderer(s["model"], surface, radiance, radiometry, seed=seed, strip_index=k,
                              block_lines=cfg["block_lines"], threads=cfg["threads"])
            p_render = progress.sub((5.0 + 80.0 * k / n_s) / 100.0, (5.0 + 80.0 * (k + 1) / n_s) / 100.0)
            p_render.text(f"rendering strip {k + 1}/{n_s}")
            render_stats[name] = r.render(paths, progress=p_render, compress=cfg["compress"])
        else:
            render_stats[name] = _write_blank_images(paths, camera, cfg["n_lines"])
        image_paths[name] = paths
    timings["render_s"] = _time.perf_counter() - t
    timings["render_mpix_s"] = n_s * 3 * cfg["detectors"] * cfg["n_lines"] / 1e6 / max(timings["render_s"], 1e-9)
    check_cancel()

    # ---- IMU, GPS, stored trajectories ----------------------------------------------------
    t = _time.perf_counter()
    report(86.0, "IMU and GPS")
    cal_truth = Calibration(boresight=boresight, lever_arm_camera=la_cam, lever_arm_gps=la_gps)
    cal_truth.parameters = {"boresight": "truth", "lever_arms": "truth"}
    strip_paths, strip_info = [], []
    rng_ins = _rng(seed, 5)
    for k, s in enumerate(strips):
        name = s["plan"]["name"]
        fl = s["flight"]
        imu = synthesize_imu(fl, cfg["imu_rate_hz"], cfg["imu_grade"], seed=[seed, 6, k])
        # gps_noise_m is east, north, up like the offset and drift; synthesize_gps takes the
        # north, east, up order of gps.csv's sigmas
        noise_neu = np.asarray(cfg["gps_noise_m"], float)[[1, 0, 2]]
        gps = synthesize_gps(fl, la_gps, cfg["gps_rate_hz"], noise_neu, cfg["gps_offset_m"],
                             cfg["gps_drift_m_s"], cfg["gps_outages"], seed=[seed, 7, k], t_ref=s["t_ref"])
        stored = None
        if cfg["store_trajectory"]:
            off = np.radians(np.asarray(cfg["ins_offset_sigma_deg"], float)) * rng_ins.standard_normal(3)
            drf = np.radians(np.asarray(cfg["ins_drift_sigma_deg_s"], float)) * rng_ins.standard_normal(3)
            corr = StripCorrection(t_ref=s["t_ref"], ins=dict(r0=off[0], p0=off[1], h0=off[2], r1=drf[0], p1=drf[1],
                                                               h1=drf[2]),
                                   gps_d0=-np.asarray(cfg["gps_offset_m"], float),
                                   gps_d1=-np.asarray(cfg["gps_drift_m_s"], float))
            stored = _stored_trajectory(s["truth"], frame, corr, cfg["gps_offset_m"], cfg["gps_drift_m_s"])
            cal_truth.strips[name] = corr
        write_trajectory(os.path.join(tmp, "truth", name, "trajectory.csv"), s["truth"])
        sd = StripData(name, dict(image_paths[name]), s["line_times"], imu=imu.to_record(), gps=gps.to_record(),
                       trajectory=stored, lever_arm_camera=la_cam_apriori, lever_arm_gps=la_gps_apriori,
                       boresight=np.zeros(3))
        strip_paths.append((name, sd))
        strip_info.append({"name": name, "plan": s["plan"], "flight": s["flight"].metadata,
                           "line_times": {"t0": s["line_times"].t0, "dt": s["line_times"].dt,
                                          "n_lines": cfg["n_lines"]},
                           "t_ref": s["t_ref"], "imu": imu.truth_dict(), "gps": gps.params,
                           "render": render_stats[name]})
        check_cancel()
    timings["navigation_s"] = _time.perf_counter() - t

    # ---- files ------------------------------------------------------------------------------
    t = _time.perf_counter()
    report(90.0, "writing files")
    cam_path = write_camera(os.path.join(tmp, "camera.json"), camera)
    sj = [write_strip_data(os.path.join(tmp, "strips", name), sd, cam_path) for name, sd in strip_paths]
    write_calibration(os.path.join(tmp, "truth", "calibration.json"), cal_truth)
    gp_true = GroundPoints(ids, xyz_true, sig, role)
    gp_survey = GroundPoints(ids, xyz_survey, sig, role)
    write_ground_points(os.path.join(tmp, "truth", "ground_points.csv"), gp_true)   # truth, mission CRS
    gp_path = os.path.join(tmp, "ground_points.csv")
    write_ground_points(gp_path, gp_survey)                 # surveyed: truth + N(0, sigma)
    write_measurements(os.path.join(tmp, "truth", "measurements.csv"), truth_meas)   # noise-free projections
    m_path = os.path.join(tmp, "measurements.csv")
    write_measurements(m_path, noisy)                       # truth + N(0, measurement_sigma_px)
    write_mission_json(os.path.join(tmp, "mission.json"), cfg["crs"], sj, cam_path, gp_path, [m_path],
                       origin=(frame.lat0, frame.lon0, frame.h0), extra={"simulation": "simulation.json"})
    check_cancel()
    report(92.0, "truth rasters")
    inner = (bounds[0] + 500, bounds[1] + 500, bounds[2] - 500, bounds[3] - 500)
    # without rendered images the truth ortho is only written at the DEM pixel (a preview)
    ortho_pixel = cfg["ortho_pixel_m"] if cfg["render_images"] else max(cfg["ortho_pixel_m"], cfg["dem_pixel_m"])
    box_crs = crs_box_of_m_bounds(mcrs, inner, max(cfg["dem_pixel_m"], ortho_pixel))
    write_truth_rasters(os.path.join(tmp, "truth", "dem.tif"), os.path.join(tmp, "truth", "ortho.tif"), surface, mcrs,
                        radiance, box_crs, cfg["dem_pixel_m"], ortho_pixel, progress=progress.sub(0.92, 0.99))
    sim = {"format": FORMAT, "preset": cfg["preset"], "seed": seed, "parameters": cfg,
           "images": "rendered" if cfg["render_images"] else "not rendered",
           "frame": {"origin_deg_m": [float(np.degrees(frame.lat0)), float(np.degrees(frame.lon0)), frame.h0],
                     "definition": "ENU tangent plane at the origin (docs/formats.md, section 1)"},
           "terrain": terrain_info, "radiance": radiance.describe(), "radiometry": radiometry.to_dict(),
           "camera": {"name": camera.name, "butting": "detector tables: second half of each line shifted by "
                      f"{cfg['butting_offset_um']} um (along, across)"},
           "calibration_truth": {"boresight_deg": np.degrees(boresight), "lever_arm_camera_m": la_cam,
                                 "lever_arm_gps_m": la_gps, "lever_arm_camera_apriori_m": la_cam_apriori,
                                 "lever_arm_gps_apriori_m": la_gps_apriori},
           "strips": strip_info,
           "ground_points": {"n": int(len(ids)), "n_control": int(len(ctrl)), "candidates": int(len(X_all)),
                             "plate_size_m": cfg["plate_size_m"], "measurements": int(len(truth_meas.ids)),
                             "rule": "jittered grid over each strip's triple-overlap area; kept when seen by all "
                                     "three channels of a strip; control nearest to the area's corners, "
                                     "long-side middles, centre"},
           "truth_rasters": {"box_crs": box_crs, "dem_pixel_m": cfg["dem_pixel_m"],
                             "ortho_pixel_m": ortho_pixel,
                             "dem": "ellipsoidal heights of the truth surface at the pixel centres",
                             "ortho": "255 x reflectance (texture and plates, no shading), 2 x 2 samples/pixel"}}
    write_json(os.path.join(tmp, "simulation.json"), sim)
    timings["files_s"] = _time.perf_counter() - t
    return {"preset": cfg["preset"], "seed": seed, "strips": [s["plan"]["name"] for s in strips],
            "crs": cfg["crs"], "n_points": int(len(ids)), "n_control": int(len(ctrl)),
            "n_measurements": int(len(truth_meas.ids)),
            "lines": cfg["n_lines"], "detectors": cfg["detectors"], "gsd_m": gsd, "render": render_stats}
