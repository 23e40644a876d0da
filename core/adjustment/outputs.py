"""docs/formats.md, section 5 'Adjustment results': calibration.json, strips/<name>/trajectory.csv,
points.csv, residuals.gpkg, summary.json and report.html.

residuals.gpkg: layer ``residuals``, one LineString feature per image observation in the
mission CRS, from the adjusted ground point to the ground point displaced by the
residual vector scaled by ``arrow_scale`` (ground metres per pixel of residual, default
so that 1 px is drawn as 50 ground pixels), so QGIS shows arrows with an arrow-line
symbol; attributes strip, point id, channel, line, sample, v_line and v_sample (px,
computed - observed), w-test values, redundancy numbers, status (used/rejected). The
ground position is chosen (not image coordinates) so that the layer overlays the
ortho image and the other strips; the arrow is the residual (computed - observed) mapped
to the ground by the pose of the observed line: +line along the camera x axis (the
flight direction), +sample along the camera y axis (for detector steps y_step > 0),
drawn horizontally. Its default style (``styles/residuals.qml``, the exaggeration in the
legend) is stored in the GeoPackage's ``layer_styles``; the adjusted points with role and
sigmas are points.csv (a delimited-text point layer in QGIS).
"""
from __future__ import annotations

import os

import numpy as np

from ..progress import Progress
from ..geometry.calibration import Calibration, StripCorrection
from ..geometry.sensor_model import PushbroomModel
from ..geometry.trajectory import Trajectory, TrajectoryInterpolator
from ..io.names import join_name
from .observations import CHECK, CONTROL


class ModelCorrection(StripCorrection):
    """A StripCorrection whose attitude correction is the adjusted model's (any model)
    plus the strip's a priori correction."""

    def __init__(self, model, coef, base: StripCorrection | None, gps):
        super().__init__(t_ref=model.t_ref)
        self.model, self.coef, self.base = model, np.asarray(coef, float), base
        self.gps_d0, self.gps_d1 = np.asarray(gps[:3], float), np.asarray(gps[3:], float)
        K = model.n_coef
        c = self.coef.reshape(3, K)
        if K >= 2 and model.name != "orientation-fixes":
            self.ins = {f"{a}{k}": float(c[i, k]) for i, a in enumerate("rph") for k in range(2)}

    def attitude_correction(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        out = self.model.correction(t, self.coef)
        if self.base is not None:
            out = out + self.base.attitude_correction(t)
        return out

    def gps_correction(self, t):
        t = np.asarray(t, float)
        out = self.gps_d0 + self.gps_d1 * (t[..., None] - self.t_ref)
        if self.base is not None:
            out = out + self.base.gps_correction(t)
        return out


def strip_correction(result, strip) -> ModelCorrection:
    p, b = result.params, result.blocks
    s = result.problem.strips[strip]
    return ModelCorrection(result.models[strip], p[b["attitude"][strip]].value, s.correction,
                           p[b["gps"][strip]].value)


def adjusted_model(result, strip) -> PushbroomModel:
    """PushbroomModel of ``strip`` with the adjusted calibration (any attitude model)."""
    s = result.problem.strips[strip]
    p, b = result.params, result.blocks
    cam = s.camera
    cv = p[b["camera"][cam.name]].value
    if np.any(cv != p[b["camera"][cam.name]].prior):
        cam = adjusted_camera(cam, cv)
    lever = p[b["lever_arm"]]
    la = s.lever_arm_camera if not lever.free.any() else lever.value
    return PushbroomModel(cam, s.line_times, TrajectoryInterpolator(s.trajectory, result.problem.frame),
                          la, s.lever_arm_gps, p[b["boresight"][s.camera.name]].value,
                          strip_correction(result, strip), n_lines=s.n_lines, name=strip)


def adjusted_camera(cam, v):
    """A Camera with the self-calibration values applied (focal length, principal point,
    k1/k2 added, channel line offset/rotation/butting applied through detector tables)."""
    from dataclasses import replace
    from ..geometry.camera import Channel, Distortion
    from .jacobians import CAM_SCALARS, CHANNEL_SCALARS
    d = cam.distortion
    dist = Distortion(d.k1 + v[3], d.k2 + v[4], d.k3, d.p1, d.p2)
    chans = {}
    for k, name in enumerate(cam.channel_names):
        c = cam.channel(name)
        dx, rot, bdx, bdy = v[len(CAM_SCALARS) + len(CHANNEL_SCALARS) * k:][:4]
        if dx == 0 and rot == 0 and bdx == 0 and bdy == 0:
            chans[name] = c
            continue
        s = np.arange(c.detectors, dtype=float)
        x, y = c.detector_xy(s)
        _, yc = c.detector_xy(np.array([0.5 * (c.detectors - 1)]))
        half = (s >= c.detectors / 2.0).astype(float)
        tab = np.column_stack([x + dx + rot * (y - yc[0]) + half * bdx, y + half * bdy])
        chans[name] = Channel(name, c.detectors, c.x_mm, c.y_first_mm, c.y_step_mm, tab)
    return replace(cam, focal_length_mm=float(v[0]), principal_point_mm=(float(v[1]), float(v[2])),
                   channels=chans, distortion=dist)


def calibration_from_result(result) -> Calibration:
    """The :class:`Calibration` (calibration.json content) of an adjustment."""
    p, b = result.params, result.blocks
    cams = list(result.problem.cameras)
    bs = p[b["boresight"][cams[0]]]
    sig = getattr(bs, "posterior_sigma", np.zeros(3))
    cal = Calibration(boresight=bs.value.copy(), boresight_sigma=np.asarray(sig, float))
    lever = p[b["lever_arm"]]
    cal.lever_arm_camera = lever.value.copy()
    first = next(iter(result.problem.strips.values()))
    cal.lever_arm_gps = first.lever_arm_gps.copy()
    cam0 = result.problem.cameras[cams[0]]
    cv = p[b["camera"][cams[0]]]
    cal.camera = {"focal_length_mm": float(cv.value[0]), "principal_point_mm": [float(cv.value[1]), float(cv.value[2])]}
    if cv.free.any():
        csig = getattr(cv, "posterior_sigma", np.zeros(cv.size))
        cal.camera["self_calibration"] = {lab.split(".", 1)[1]: float(val) for lab, val, f in
                                          zip(cv.labels, cv.value, cv.free) if f}
        cal.camera["self_calibration_sigma"] = {lab.split(".", 1)[1]: float(sv) for lab, sv, f in
                                                zip(cv.labels, csig, cv.free) if f}
        cal.camera["self_calibration_units"] = ("mm, rad (rotation), 1/mm^2 (k1), 1/mm^4 (k2); "
                                                "k1/k2 added to camera.json's")
    del cam0
    if len(cams) > 1:
        cal.extra["boresight_per_camera_deg"] = {
            cn: [float(v) for v in np.degrees(p[b["boresight"][cn]].value)] for cn in cams}
    for name in result.problem.strips:
        m = result.models[name]
        blk = p[b["attitude"][name]]
        ins, ins_sig, extra = m.calibration_keys(blk.value, getattr(blk, "posterior_sigma", np.zeros(blk.size)))
        g = p[b["gps"][name]]
        sc = StripCorrection(t_ref=m.t_ref, ins=ins, gps_d0=g.value[:3].copy(), gps_d1=g.value[3:].copy(),
                             ins_sigma=ins_sig, extra=dict(extra))
        sc.extra["attitude_model"] = m.name
        gsig = getattr(g, "posterior_sigma", np.zeros(6))
        if g.free.any():
            sc.extra["gps_sigma"] = {"d0": [float(v) for v in gsig[:3]], "d1": [float(v) for v in gsig[3:]]}
        base = result.problem.strips[name].correction
        if base is not None:
            # a priori corrections already applied to the input trajectory are added
            for k in sc.ins:
                sc.ins[k] += base.ins.get(k, 0.0)
            sc.extra["a_priori_correction_included"] = True
        cal.strips[name] = sc
    cal.parameters = p.status_strings()
    for grp in ("boresight", "lever_arm_camera"):
        st = {v for k, v in cal.parameters.items() if k.startswith(grp + ".")}
        if len(st) == 1:
            cal.parameters[grp] = st.pop()         # the documented short form, e.g. "boresight": "estimated"
    return cal


def corrected_trajectory(result, strip) -> Trajectory:
    """The strip's stored trajectory with the adjusted INS attitude and GPS corrections
    applied at its own epochs (docs/formats.md: r' = r + delta(t); IMU centre moved by d0 + d1 tau)."""
    s = result.problem.strips[strip]
    tr = s.trajectory
    corr = strip_correction(result, strip)
    rph = tr.rph + corr.attitude_correction(tr.time)
    frame = result.problem.frame
    dpos = corr.gps_correction(tr.time)
    if np.any(dpos != 0):
        p = frame.geodetic_to_m(tr.lat, tr.lon, tr.h) + dpos
        lat, lon, h = frame.m_to_geodetic(p)
        R_n_m = frame.R_n_m(lat, lon)
        v = tr.v_ned + np.einsum("nji,nj->ni", R_n_m, np.broadcast_to(corr.gps_d1, dpos.shape))
    else:
        lat, lon, h, v = tr.lat, tr.lon, tr.h, tr.v_ned
    rph[:, 2] = np.angle(np.exp(1j * rph[:, 2]))
    return Trajectory(tr.time, lat, lon, h, v, rph, dict(tr.sigmas))


def summary_dict(result) -> dict:
    """summary.json content (documented keys and more).

    Readings of docs/formats.md: ``observations`` counts every observation equation (2 per image
    measurement, 3 per control point, 1 per constrained parameter) and ``unknowns``
    the free parameters plus 3 per object point, so that observations - unknowns is
    the redundancy; ``image_rmse_px`` and ``check.rmse_image_px`` pool the line and
    sample residuals (RMS over both coordinates; per-coordinate values beside them);
    residuals are computed - observed; ``check``/``control`` differences are adjusted
    minus reference in the mission CRS (m for projected CRSs).
    """
    q = result.quality
    out = {"converged": bool(result.converged), "iterations": int(result.iterations),
           "sigma0": q["sigma0"], "observations": q["observations"], "unknowns": q["unknowns"],
           "redundancy": q["redundancy"], "image_observations": q["image_observations"],
           "image_rmse_px": q["image_rmse_px"], "image_rmse_line_px": q["image_rmse_line_px"],
           "image_rmse_sample_px": q["image_rmse_sample_px"],
           "rejected_observations": [r["key"] for r in result.rejected],
           "rejected_details": result.rejected,
           "dropped_points": result.dropped_points,
           "attitude_model": result.settings.attitude_model, "model_test": q.get("global_test"),
           "warnings": q["warnings"], "determinability": q["determinability"],
           "timing_s": result.timing}
    for role in (CONTROL, CHECK):
        ent = {k: v for k, v in q[role].items() if k not in ("ids", "differences", "image_differences_px",
                                                               "image_obs_rows")}
        out[role] = ent
    if getattr(result, "loop", None):
        out["loop"] = result.loop
    out.update(getattr(result, "extra_summary", None) or {})      # e.g. left_out_in_trajectory_gaps
    return out


def points_table(result):
    """(GroundPoints in the mission CRS (or m), rays) of the adjusted points."""
    from ..io.ground_points_io import GroundPoints
    q = result.quality
    pts = result.points
    used = q["rays"] > 0
    X = pts.X[used]
    crs = result.problem.crs
    if crs is not None and crs.frame is not None:
        X = crs.m_to_crs(X)
    gp = GroundPoints(pts.ids[used], X, q["point_sigma"][used], pts.role[used])
    return gp, q["rays"][used]


def write_residuals_gpkg(path, result, arrow_scale=None):
    """residuals.gpkg (see module docstring). Returns the path."""
    from osgeo import ogr

    from ..geodesy.crs import spatial_reference
    from ..io.gpkg import write_layer
    from ..io.layer_styles import style_qml
    q = result.quality
    obs = result.problem.observations
    pts = result.points
    act = q["active_rows"]
    all_rows = np.arange(len(obs))
    v = np.full((len(obs), 2), np.nan)
    w = np.full((len(obs), 2), np.nan)
    r = np.full((len(obs), 2), np.nan)
    v[act] = result.normal.res
    w[act] = q["w"]
    r[act] = q["r"]
    # rejected observations: residual at the final solution
    inact = np.flatnonzero(~result.active & np.isin(pts.pidx, np.flatnonzero(q["rays"] > 0)))
    if inact.size:
        sub = result.geometry.subset(np.isin(all_rows, inact))
        v[inact] = sub.evaluate(result.params, pts.X, pts.pidx[inact], jac=False).res
    # ground displacement per pixel of line/sample: the pose of the observed line
    crs = result.problem.crs
    Xg = pts.X[pts.pidx]
    ok = np.all(np.isfinite(v), axis=1)
    models = {s: adjusted_model(result, s) for s in result.problem.strips}
    along = np.zeros((len(obs), 3))
    across = np.zeros((len(obs), 3))
    gsd = np.ones(len(obs))
    for s, m in models.items():
        sel = np.flatnonzero(obs.strip == s)
        if not sel.size:
            continue
        X0, R = m.pose(obs.line[sel])
        along[sel] = R[:, :, 0]            # camera x: along flight
        across[sel] = R[:, :, 1]           # camera y (left): detectors with y_step > 0
        h = np.abs(X0[:, 2] - Xg[sel, 2])
        gsd[sel] = h * m.camera.pixel_size_mm / m.camera.focal_length_mm
    scale = arrow_scale if arrow_scale is not None else 50.0 * float(np.median(gsd))
    # a later computed line = a point further along the flight: + line along camera x,
    # + sample along camera y (positive image, y_step > 0); horizontal part only
    dirv = v[:, :1] * along + v[:, 1:] * across
    dirv[:, 2] = 0.0
    tip = Xg + scale * dirv
    srs = None
    if crs is not None and crs.frame is not None:
        A = crs.m_to_crs(Xg[ok])
        B = crs.m_to_crs(tip[ok])
        srs = spatial_reference(crs.crs_text)
    else:
        A, B = Xg[ok], tip[ok]
    rows = np.flatnonzero(ok)
    rej = {x["key"] for x in result.rejected}
    keys = obs.keys()
    status = ["rejected" if keys[i] in rej else ("used" if result.active[i] else "unused") for i in rows]
    fields = [("strip", "str", obs.strip[rows]), ("point", "str", obs.point_id[rows]),
              ("channel", "str", obs.channel[rows]), ("role", "str", pts.role[pts.pidx[rows]]),
              ("line", "real", obs.line[rows]), ("sample", "real", obs.sample[rows]),
              ("v_line_px", "real", v[rows, 0]), ("v_sample_px", "real", v[rows, 1]),
              ("v_px", "real", np.hypot(v[rows, 0], v[rows, 1])),
              ("w_line", "real", w[rows, 0]), ("w_sample", "real", w[rows, 1]),
              ("r_line", "real", r[rows, 0]), ("r_sample", "real", r[rows, 1]),
              ("status", "str", status), ("arrow_scale_m_per_px", "real", np.full(rows.size, float(scale)))]
    style = ("residuals", style_qml("residuals", arrow_scale=f"{scale:.3g}"),
             f"residual arrows, 1 px of residual drawn as {scale:.3g} m on the ground")
    return write_layer(path, "residuals", srs, ogr.wkbLineString25D, np.stack([A, B], axis=1), fields, style=style)


def write_results(folder, result, report=True, progress=None) -> dict:
    """Write every documented adjustment result into ``folder``; returns name -> path.
    The files are written into a temporary sibling and moved into ``folder`` at the
    end (:func:`..io.atomic.atomic_folder`): ``progress`` (a Progress or feedback)
    canceled in between leaves ``folder`` as it was."""
    from ..io.atomic import atomic_folder
    from ..io.calibration_io import write_calibration
    from ..io.ground_points_io import write_ground_points
    from ..io.jsonfile import write_json
    from ..io.trajectory_io import write_trajectory
    progress = Progress.wrap(progress)
    p_files, p_report = progress.split(1, 3) if report else (progress, progress.sub(1, 1))
    rel = {"calibration": "calibration.json", "points": "points.csv", "residuals": "residuals.gpkg",
           "summary": "summary.json"}
    # join_name refuses a strip name that is not a plain file name (no path outside the folder)
    rel.update({f"trajectory:{n}": join_name("strips", n, "trajectory.csv") for n in result.problem.strips})
    if report:
        rel["report"] = "report.html"
    with atomic_folder(folder) as tmp:
        p_files.set(0.0, "writing the adjustment results")
        write_calibration(os.path.join(tmp, rel["calibration"]), calibration_from_result(result))
        for name in result.problem.strips:
            p_files.check()
            p = os.path.join(tmp, rel[f"trajectory:{name}"])
            os.makedirs(os.path.dirname(p), exist_ok=True)
            write_trajectory(p, corrected_trajectory(result, name))
        p_files.check()
        gp, rays = points_table(result)
        # adjusted points: coordinates in the mission CRS, sigmas a posteriori
        write_ground_points(os.path.join(tmp, rel["points"]), gp,
                            extra={"rays": [str(int(x)) for x in rays]})
        p_files.check()
        write_residuals_gpkg(os.path.join(tmp, rel["residuals"]), result)
        p_files.check()
        write_json(os.path.join(tmp, rel["summary"]), summary_dict(result))
        p_files.set(1.0)
        if report:
            from .report import write_report
            write_report(os.path.join(tmp, rel["report"]), result, progress=p_report)
        progress.check()
    progress.set(1.0)
    return {k: os.path.join(folder, v) for k, v in rel.items()}
