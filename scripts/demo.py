#!/usr/bin/env python3
"""make demo: a simulated mission through the whole pipeline, headless via qgis_process.

Steps (each one a `qgis_process.bin --json run threeline:<id>` call):
  1. simulatemission  mini preset (DPA geometry, binned detectors), navigation IMU
  2. validatemission  checks every file and cross-reference
  3. mechanize        GPS/INS integration (EKF + RTS smoother), graded against truth/
  4. tiepoints        automatic tie points and signalized-point detection (if installed)
  5. aerotriangulate  bundle adjustment with system calibration on the signalized points and
                      the tie points, the paper's mechanization/adjustment loop, graded
                      against truth/
  6. rectify          the three channels of the strip onto the mean ground-point height
                      with the adjusted calibration (flight-aligned grid, indirect method)
  7. intersect        the check points measured in rectified images (truth projections onto
                      the plane h = mean ground height + 0.3 px), intersected with the
                      adjusted calibration, 3-D RMS against truth
  8. ortho            the nadir channel on the truth DEM (indirect and direct), NCC with the
                      truth ortho and the signalized targets' offsets against it
  9. dtm              threeline:dtm of the strip with the adjusted calibration: RMSE against
                      the truth DEM (open terrain, steep slopes, low contrast) and coverage
 10. the paper        the reference paper's experiment (dpa preset: 10 km strip, 25 cm GSD,
                      6 control points, raw IMU/GPS, offset/drift model, 3 loops) with its
                      faulty Sagem IMU (sagem-faulty) and the nominal unit (sagem), geometry
                      only (--no-paper skips it)

Outputs (under --out, default build/demo/): mission/ (with truth/), validation.json,
mechanization/, tiepoints.csv, adjustment/ (calibration.json, summary.json, report.html,
residuals.gpkg, points.csv), rectified/<strip>_<channel>.tif, rectified_measurements.csv,
intersected_points.csv, intersection_residuals.csv, ortho/<strip>_nadir_<method>.tif, dtm/<strip>_dtm.tif,
paper_<grade>/ (mission and adjustment),
qgis_process_<step>.json, and demo_summary.json with the key figures printed at the end.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import import_threeline  # noqa: E402


class Runner:
    def __init__(self, qgis_process, out):
        self.qgis_process = qgis_process
        self.out = out
        self.algorithms = None

    def available(self, alg_id):
        if self.algorithms is None:
            proc = subprocess.run([self.qgis_process, "list"], stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True, env=_env())
            self.algorithms = proc.stdout
        return alg_id in self.algorithms

    def run(self, step, alg_id, **params):
        cmd = [self.qgis_process, "--json", "run", alg_id, "--"]
        cmd += ["{}={}".format(k, v) for k, v in params.items()]
        t0 = time.time()
        proc = subprocess.run(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        dt = time.time() - t0
        with open(os.path.join(self.out, "qgis_process_{}.json".format(step)), "w", encoding="utf-8") as f:
            f.write(proc.stdout)
        if proc.returncode != 0:
            sys.stderr.write(proc.stderr[-4000:])
            raise SystemExit("demo: {} ({}) failed with exit code {}".format(step, alg_id, proc.returncode))
        print("demo: {:<16} {:<28} {:6.1f} s".format(step, alg_id, dt))
        return json.loads(proc.stdout)["results"], dt


def _env():
    env = dict(os.environ)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    return env


def _grade_mechanization(mission_json, mech_folder):
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.trajectory_io import read_trajectory
    from threeline.core.ins.trajectory_comparison import compare_trajectories

    mission = load_mission(mission_json)
    frame = mission.frame()
    truth_folder = os.path.join(os.path.dirname(mission_json), "truth")
    rows = {}
    for strip in mission.strips:
        est = read_trajectory(os.path.join(mech_folder, strip.name, "trajectory.csv"))
        ref = read_trajectory(os.path.join(truth_folder, strip.name, "trajectory.csv"))
        t0, t1 = strip.line_times.time_span()
        d = compare_trajectories(est, ref, frame, t0, t1)
        rows[strip.name] = {"position_rms_m": d["position_rms_m"],
                            "roll_rms_deg": math.degrees(d["attitude_rms_rad"][0]),
                            "pitch_rms_deg": math.degrees(d["attitude_rms_rad"][1]),
                            "heading_rms_deg": math.degrees(d["attitude_rms_rad"][2])}
    return rows


PAPER_FIGURES = "3-4 px, 0.7-1.0 m planimetry, 1.5-2.0 m height"


def _intersect(run, out, mission_json, adj, check, sigma_px=0.3, seed=12):
    """Step 5b: the check points measured in the rectified images (their truth
    projections onto the plane h = mean ground-point height, plus 0.3 px of a rectified
    image's pixel, the nadir GSD on the plane), intersected with the adjusted
    calibration by threeline:intersect; 3-D RMS against truth beside the adjustment's."""
    import numpy as np

    from threeline.core.io.ground_points_io import read_ground_points
    from threeline.core.io.intersected_points_io import read_intersected_points
    from threeline.core.io.measurements_io import read_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.rectified_measurements_io import write_rectified_measurements
    from threeline.core.simulation.measurements import plane_points, rectified_measurements, truth_models

    mission = load_mission(mission_json)
    truth = os.path.join(os.path.dirname(mission_json), "truth")
    gp = read_ground_points(os.path.join(truth, "ground_points.csv"))
    checks = set(gp.ids[gp.role == "check"])
    meas = read_measurements(os.path.join(truth, "measurements.csv"))
    meas = meas.subset(np.array([p in checks for p in meas.ids], bool))
    height = float(np.mean(gp.xyz[:, 2]))
    models, crs = truth_models(mission, truth), mission.mission_crs()
    _, foot = plane_points(models, crs, meas.subset(meas.channel == "nadir"), height)
    pixel = float(np.nanmedian(foot))
    rect, _ = rectified_measurements(models, crs, meas, height, sigma_px=sigma_px,
                                     rng=np.random.default_rng(seed), pixel_size_m=pixel)
    path = os.path.join(out, "rectified_measurements.csv")
    write_rectified_measurements(path, rect)
    points = os.path.join(out, "intersected_points.csv")
    res, _ = run.run("intersect", "threeline:intersect", MISSION=mission_json, CALIBRATION=adj, MEASUREMENTS=path,
                     OUTPUT=points, RESIDUALS=os.path.join(out, "intersection_residuals.csv"))
    pts = read_intersected_points(points)
    idx = {p: k for k, p in enumerate(gp.ids)}
    err = pts.xyz - gp.xyz[[idx[p] for p in pts.ids]]
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    row = {"n": len(pts), "plane_h_m": height, "pixel_m": pixel, "sigma_px": sigma_px,
           "rmse_x_m": rms[0], "rmse_y_m": rms[1], "rmse_z_m": rms[2],
           "rmse_3d_m": float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)))),
           "median_sigma_m": np.median(pts.sigma, axis=0).tolist(),
           "error_over_sigma_rms": np.sqrt(np.mean((err / pts.sigma) ** 2, axis=0)).tolist(),
           "median_rmse_px": float(np.median(pts.rmse_px)), "left_out": res["N_LEFT_OUT"],
           "rejected_rays": res["N_REJECTED"]}
    print("demo:   intersect: {} check points measured in the rectified images (plane h = {:.1f} m, "
          "{:.2f} px noise of {:.2f} m): RMS x/y/z {:.3f}/{:.3f}/{:.3f} m, 3-D {:.3f} m; median sigma "
          "x/y/z {:.3f}/{:.3f}/{:.3f} m, error/sigma RMS {:.2f}/{:.2f}/{:.2f}; {} left out, {} rays rejected".format(
              row["n"], height, sigma_px, pixel, *rms, row["rmse_3d_m"], *row["median_sigma_m"],
              *row["error_over_sigma_rms"], row["left_out"], row["rejected_rays"]))
    if check:
        print("demo:   beside the adjustment's check points (n={}): RMS x/y/z {:.3f}/{:.3f}/{:.3f} m, 3-D {:.3f} m"
              .format(check.get("n"), check.get("rmse_x_m", float("nan")), check.get("rmse_y_m", float("nan")),
                      check.get("rmse_z_m", float("nan")),
                      math.sqrt(sum(check.get(k, float("nan")) ** 2 for k in ("rmse_x_m", "rmse_y_m", "rmse_z_m")))))
    return row


def _paper(run, out):
    """Step 6: the paper's DPA run (section 3.3) for the faulty and the nominal Sagem
    unit; check point figures beside the paper's."""
    rows = {}
    for grade in ("sagem-faulty", "sagem"):
        folder = os.path.join(out, "paper_" + grade)
        mission = os.path.join(folder, "mission")
        run.run("paper-sim-" + grade, "threeline:simulatemission", PRESET="dpa", SEED=1, IMU_GRADE=grade,
                RENDER_IMAGES="false", STORE_TRAJECTORY="false", OVERWRITE="true", OUTPUT_FOLDER=mission)
        adj = os.path.join(folder, "adjustment")
        run.run("paper-at-" + grade, "threeline:aerotriangulate", MISSION=mission, OUTPUT_FOLDER=adj, LOOPS=3,
                INS_METHOD="ekf", IMU_GRADE=grade, ATTITUDE_MODEL="offset-drift", BLUNDER_HANDLING="none")
        with open(os.path.join(adj, "summary.json"), encoding="utf-8") as f:
            c = json.load(f)["check"]
        rows[grade] = {"n_check": c["n"], "image_rmse_px": c["rmse_image_px"],
                       "image_rmse_radial_px": math.hypot(c["rmse_image_line_px"], c["rmse_image_sample_px"]),
                       "planimetry_rmse_m": c["rmse_planimetry_m"], "height_rmse_m": c["rmse_z_m"]}
        print("demo:   paper, {:<13} check points (n={}): image {:.2f} px per coordinate ({:.2f} radial), "
              "planimetry {:.2f} m, height {:.2f} m".format(grade, c["n"], c["rmse_image_px"],
                                                           rows[grade]["image_rmse_radial_px"],
                                                           c["rmse_planimetry_m"], c["rmse_z_m"]))
    print("demo:   paper (faulty Sagem, Vaihingen/Enz): " + PAPER_FIGURES)
    return rows


def _rectify(run, mission_dir, adj, out):
    """Step 6: threeline:rectify of the three channels of the first strip with the
    adjusted calibration; their grid, pixel size, plane height and time."""
    from threeline.core.io.mission_io import load_mission

    strip = load_mission(mission_dir, open_images=False).strips[0].name
    figures = {}
    for channel in ("forward", "nadir", "backward"):
        tif = os.path.join(out, "rectified", "{}_{}.tif".format(strip, channel))
        res, dt = run.run("rectify-" + channel, "threeline:rectify", MISSION=mission_dir, STRIP=strip,
                          CHANNEL=channel, CALIBRATION=adj, METHOD="indirect", OUTPUT=tif)
        from osgeo import gdal
        ds = gdal.Open(tif)
        gt = ds.GetGeoTransform()
        figures[channel] = {"file": tif, "cols": ds.RasterXSize, "rows": ds.RasterYSize,
                            "pixel_size_m": math.hypot(gt[1], gt[4]), "plane_h_m": res["PLANE_H"],
                            "track_deg": res["TRACK_DEG"], "seconds": round(dt, 1)}
        f = figures[channel]
        print("demo:   rectified {} {}: {} x {} px of {:.3f} m on h = {:.2f} m, track {:.2f} deg, "
              "{:.1f} s".format(strip, channel, f["cols"], f["rows"], f["pixel_size_m"], f["plane_h_m"],
                                f["track_deg"], f["seconds"]))
    return figures


def _ortho(run, mission_dir, adj, out):
    """Step 7: threeline:ortho of the strip's nadir channel on the truth DEM with the
    adjusted calibration, both methods; NCC with the truth ortho and the signalized
    targets' RMS offset (GSD) against it."""
    from threeline.core.io.ground_points_io import read_ground_points
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products.ortho_check import ortho_against_reference

    strip = load_mission(mission_dir, open_images=False).strips[0].name
    truth = os.path.join(mission_dir, "truth")
    xyz = read_ground_points(os.path.join(truth, "ground_points.csv")).xyz
    figures = {}
    for method in ("indirect", "direct"):
        tif = os.path.join(out, "ortho", "{}_nadir_{}.tif".format(strip, method))
        res, dt = run.run("ortho-" + method, "threeline:ortho", MISSION=mission_dir, STRIP=strip, CHANNEL="nadir",
                          CALIBRATION=adj, DTM=os.path.join(truth, "dem.tif"), METHOD=method, OUTPUT=tif)
        ncc, offs = ortho_against_reference(tif, os.path.join(truth, "ortho.tif"), xyz[:, :2])
        rms = [float(v) for v in (offs ** 2).mean(axis=0) ** 0.5] if len(offs) else [float("nan")] * 2
        figures[method] = {"file": tif, "ncc_truth": ncc, "targets": len(offs), "target_rms_gsd_xy": rms,
                           "hidden_cells": res.get("HIDDEN_CELLS"), "seconds": round(dt, 1)}
        print("demo:   ortho {} nadir {}: NCC with truth {:.3f}, {} targets RMS x/y {:.2f}/{:.2f} GSD, "
              "{:.1f} s".format(strip, method, ncc, len(offs), rms[0], rms[1], dt))
    return figures


def _dtm(run, mission_dir, adj, out):
    """Step 9: threeline:dtm of the strip with the adjusted calibration; its RMSE against
    the truth DEM over open terrain and steep slopes (> 30 deg), low-contrast cells apart,
    and its coverage of the triple overlap (docs/dtm.md)."""
    from threeline.core.io.mission_io import load_mission
    from threeline.core.products.dtm_check import dtm_against_reference

    strip = load_mission(mission_dir, open_images=False).strips[0].name
    truth = os.path.join(mission_dir, "truth")
    os.makedirs(os.path.join(out, "dtm"), exist_ok=True)
    tif = os.path.join(out, "dtm", "{}_dtm.tif".format(strip))
    res, dt = run.run("dtm", "threeline:dtm", MISSION=mission_dir, STRIP=strip, CALIBRATION=adj, OUTPUT=tif)
    r = dtm_against_reference(tif, os.path.join(truth, "dem.tif"), os.path.join(truth, "ortho.tif"))
    figures = {"file": tif, "seconds": round(dt, 1), "points": res.get("N_POINTS"), **r}

    def f(v):
        return "n/a" if v is None else "{:.2f}".format(v)
    print("demo:   dtm {}: RMSE vs truth DEM open {} m (n={}), steep > 30 deg {} m (n={}), low contrast {} m "
          "(n={}), mean {} m; coverage of the triple overlap {:.1f} %; RMS(error/sigma) {}; {:.1f} s".format(
              strip, f(r["open"]["rmse_m"]), r["open"]["n"], f(r["steep"]["rmse_m"]), r["steep"]["n"],
              f(r["low_contrast"]["rmse_m"]), r["low_contrast"]["n"], f(r["all"]["mean_m"]), 100 * r["coverage"],
              f(r["normalized_rms"]), dt))
    return figures


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(REPO, "build", "demo"))
    ap.add_argument("--qgis-process", default="/usr/bin/qgis_process.bin")
    ap.add_argument("--preset", default="mini")
    ap.add_argument("--imu-grade", default="navigation")
    ap.add_argument("--seed", default=7, type=int)
    ap.add_argument("--no-paper", action="store_true", help="skip step 7 (the paper's experiment)")
    args = ap.parse_args(argv)
    import_threeline()

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    run = Runner(args.qgis_process, out)
    figures = {"preset": args.preset, "imu_grade": args.imu_grade, "seed": args.seed}

    mission_dir = os.path.join(out, "mission")
    res, dt = run.run("simulate", "threeline:simulatemission", PRESET=args.preset, SEED=args.seed,
                      IMU_GRADE=args.imu_grade, OUTPUT_FOLDER=mission_dir)
    mission_json = os.path.join(mission_dir, "mission.json")
    figures["simulate_s"] = round(dt, 1)

    report = os.path.join(out, "validation.json")
    res, _ = run.run("validate", "threeline:validatemission", MISSION=mission_dir, OUTPUT=report)
    figures["validation_ok"] = bool(res["OK"])
    figures["validation_problems"] = int(res["N_PROBLEMS"])
    print("demo:   mission valid: {} ({} problem(s), report {})".format(res["OK"], res["N_PROBLEMS"], report))

    mech = os.path.join(out, "mechanization")
    run.run("mechanize", "threeline:mechanize", MISSION=mission_dir, METHOD="ekf", OUTPUT_FOLDER=mech)
    figures["mechanization_vs_truth"] = _grade_mechanization(mission_json, mech)
    for name, r in figures["mechanization_vs_truth"].items():
        print("demo:   {} EKF vs truth: position RMS {:.3f} m, roll/pitch/heading RMS "
              "{:.4f}/{:.4f}/{:.4f} deg".format(name, r["position_rms_m"], r["roll_rms_deg"],
                                                r["pitch_rms_deg"], r["heading_rms_deg"]))

    ties = None
    if run.available("threeline:tiepoints"):
        ties = os.path.join(out, "tiepoints.csv")
        res, _ = run.run("tiepoints", "threeline:tiepoints", MISSION=mission_dir, OUTPUT=ties, SIGNALIZED="true")
        figures["tiepoints"] = {k: v for k, v in res.items() if isinstance(v, (int, float))}
        print("demo:   tie points: {}".format(figures["tiepoints"]))

    adj = os.path.join(out, "adjustment")
    extra = {"MEASUREMENTS": ties} if ties else {}
    res, _ = run.run("aerotriangulate", "threeline:aerotriangulate", MISSION=mission_dir, OUTPUT_FOLDER=adj,
                     LOOPS=3, INS_METHOD="ekf", **extra)
    with open(os.path.join(adj, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    with open(os.path.join(adj, "calibration.json"), encoding="utf-8") as f:
        cal = json.load(f)
    with open(os.path.join(mission_dir, "truth", "calibration.json"), encoding="utf-8") as f:
        truth = json.load(f)
    check = summary.get("check", {})
    figures["adjustment"] = {
        "converged": summary.get("converged"), "iterations": summary.get("iterations"),
        "sigma0": summary.get("sigma0"), "image_rmse_px": summary.get("image_rmse_px"),
        "check": check, "rejected": len(summary.get("rejected_observations", [])),
        "boresight_deg": cal.get("boresight_deg"), "boresight_truth_deg": truth.get("boresight_deg"),
        "boresight_sigma_deg": cal.get("boresight_sigma_deg")}
    print("demo:   adjustment: converged {} in {} iterations, sigma0 {:.3f}, image RMS {:.3f} px, "
          "{} rejected".format(summary.get("converged"), summary.get("iterations"), summary["sigma0"],
                                summary["image_rmse_px"], figures["adjustment"]["rejected"]))
    if check:
        print("demo:   check points (n={}): RMS x/y/z {:.3f}/{:.3f}/{:.3f} m, image {:.3f} px".format(
            check.get("n"), check.get("rmse_x_m", float("nan")), check.get("rmse_y_m", float("nan")),
            check.get("rmse_z_m", float("nan")), check.get("rmse_image_px", float("nan"))))
    print("demo:   boresight (deg): estimated {} truth {}".format(
        [round(v, 4) for v in cal.get("boresight_deg", [])], [round(v, 4) for v in truth.get("boresight_deg", [])]))
    print("demo:   report: {}".format(os.path.join(adj, "report.html")))

    if run.available("threeline:rectify"):
        figures["rectified"] = _rectify(run, mission_dir, adj, out)
    if run.available("threeline:intersect"):
        figures["intersect"] = _intersect(run, out, mission_json, adj, check)

    if run.available("threeline:ortho"):
        figures["ortho"] = _ortho(run, mission_dir, adj, out)
    if run.available("threeline:dtm"):
        figures["dtm"] = _dtm(run, mission_dir, adj, out)

    if not args.no_paper:
        figures["paper"] = _paper(run, out)

    with open(os.path.join(out, "demo_summary.json"), "w", encoding="utf-8") as f:
        json.dump(figures, f, indent=2, default=float)
    print("demo: key figures in {}".format(os.path.join(out, "demo_summary.json")))
    if not figures["validation_ok"]:
        print("demo: the simulated mission is not valid")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
