"""Quality of an adjustment, like production triangulation software.

- sigma0 a posteriori = sqrt(v^T P v / r), r = observations - unknowns (image
  coordinates, control coordinates and constrained parameters count as observations).
- Cofactors: Q_tt = S^-1 of the reduced system; point blocks Q_XX,p = D_p^-1 +
  G_p Q_tt G_p^T with G = D^-1 N_Xt; sigmas = sigma0 sqrt(diag Q).
- Redundancy numbers r_i = 1 - p_i (a Q a^T)_i with the full inverse, computed from the
  reduced row a_t - a_X G_p:  a Q a^T = (a_t - a_X G_p) Q_tt (...)^T + a_X D_p^-1 a_X^T.
- Baarda's w-test w_i = v_i / (sigma_i sqrt(r_i)) with the a priori sigmas (sigma0 = 1);
  data snooping rejects, per point, the observation with the largest |w| above the
  critical value (3.29, alpha = 0.1 %) and repeats; robust reweighting (a redescending
  weight function of |w|) down-weights gross errors first.
- The along-track single-redundancy case: a point seen once per channel in one strip
  has 3 line coordinates for 2 unknowns (along track and height): the three line
  residuals are proportional and their w-values equal, so a line blunder cannot be
  pinned to a channel. Detected as a point whose line redundancy numbers sum to < 1.5;
  such a point is rejected whole and the report says so. Sample blunders (2
  redundancies among 3 coordinates) and points with more rays are pinned to the
  observation.
- Check points: adjusted minus reference in object space (mission CRS x, y, z when a
  CRS is known, else m) and in image space (the reference point projected with the
  adjusted orientation minus the measurement, first-order in px).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..progress import Progress
from .observations import CHECK, CONTROL, images_per_point

CORRELATION_WARNING = 0.9


def _row_quadratic(Jhat, Qtt, chunk=50000):
    """diag(Jhat Q Jhat^T) for a sparse (m, nf) Jhat."""
    out = np.zeros(Jhat.shape[0])
    for a in range(0, Jhat.shape[0], chunk):
        Jc = Jhat[a:a + chunk]
        out[a:a + chunk] = np.asarray((Jc @ Qtt) * Jc.toarray()).sum(axis=1) if Jc.shape[1] else 0.0
    return out


def reduced_cofactor(S):
    nf = S.shape[0]
    if nf == 0:
        return np.zeros((0, 0))
    d = np.sqrt(np.maximum(np.diag(S), 1e-300))
    Q = np.linalg.inv(S / d[:, None] / d[None, :])
    return Q / d[:, None] / d[None, :]


def redundancy(normal, Qtt):
    """Redundancy numbers (2n,) of the image coordinate rows and q_aa = (a Q a^T) diag."""
    n = normal.res.shape[0]
    pidx = normal.pidx
    npnt = normal.Dinv.shape[0]
    rr = np.repeat(np.arange(2 * n), 3)
    cc = (3 * pidx[:, None, None] + np.arange(3)[None, None, :]).repeat(2, axis=1).ravel()
    JXs = sp.csr_matrix((normal.JX.ravel(), (rr, cc)), shape=(2 * n, 3 * npnt))
    Jhat = (normal.J - JXs @ normal.G).tocsr()
    q = _row_quadratic(Jhat, Qtt)
    DX = normal.Dinv[pidx]                               # (n,3,3)
    q += np.einsum("nki,nij,nkj->nk", normal.JX, DX, normal.JX).ravel()
    r = 1.0 - normal.w * q
    return np.clip(r, 0.0, 1.0), q


def w_tests(bundle, normal, Qtt):
    """(w (n,2), r (n,2)) for the active observations with unit (non-robust) weights."""
    act = np.flatnonzero(bundle.active)
    sig = bundle.problem.observations.sigma_px[act]
    r, q = redundancy(normal, Qtt)
    p0 = np.repeat(1.0 / sig ** 2, 2)
    # redundancy with the unit weights: r = 1 - p q (q from the weighted system)
    rr = np.clip(1.0 - p0 * q, 1e-12, 1.0)
    v = normal.res.ravel()
    w = v * np.sqrt(p0) / np.sqrt(rr)
    # an observation without redundancy (r ~ 0) cannot be tested
    w = np.where(rr < 1e-3, 0.0, w)
    return w.reshape(-1, 2), rr.reshape(-1, 2), act


def _line_redundancy_per_point(pidx_all, act, rr, n_points):
    s = np.zeros(n_points)
    np.add.at(s, pidx_all[act], rr[:, 0])
    return s


def handle_blunders(bundle, progress=None):
    """Data snooping (and first robust reweighting if settings.blunders == 'robust').
    Rejected observations become inactive; returns (converged, iterations, rejected).
    ``progress``: a :class:`..progress.Progress` or feedback (canceled between rounds)."""
    progress = Progress.wrap(progress)
    p_robust, p_snoop = progress.split(20, 15) if bundle.settings.blunders == "robust" else progress.split(0, 1)
    st = bundle.settings
    obs = bundle.problem.observations
    keys = obs.keys()
    rejected = []
    converged, its = True, 0
    if st.blunders == "robust":
        c = 2.5
        for k in range(st.robust_rounds):
            normal, _ = bundle.final_system()
            Qtt = reduced_cofactor(normal.S)
            w, rr, act = w_tests(bundle, normal, Qtt)
            aw = np.max(np.abs(w), axis=1)
            f = np.where(aw <= c, 1.0, np.exp(-((aw - c) / c) ** 2))
            bundle.robust_w[act] = np.maximum(f, 1e-8)
            converged, its = bundle.iterate(p_robust.sub(k / st.robust_rounds, (k + 1) / st.robust_rounds))
        # observations the robust weights removed: reject them, then snoop the rest
        normal, _ = bundle.final_system()
        Qtt = reduced_cofactor(normal.S)
        w, rr, act = w_tests(bundle, normal, Qtt)
        weak = act[bundle.robust_w[act] < 0.05]
        bundle.robust_w[:] = 1.0
        if weak.size:
            rejected += _reject(bundle, weak, w, rr, act, keys, "robust weight < 0.05")
            converged, its = bundle.iterate(p_robust)
    for rnd in range(st.max_snooping_rounds):
        p_round = p_snoop.sub(rnd / st.max_snooping_rounds, (rnd + 1) / st.max_snooping_rounds)
        p_round.check()
        normal, _ = bundle.final_system()
        Qtt = reduced_cofactor(normal.S)
        w, rr, act = w_tests(bundle, normal, Qtt)
        aw = np.max(np.abs(w), axis=1)
        # the largest |w| first: a blunder also raises the w of good observations
        # elsewhere through the shared unknowns, so test only the clearly largest
        cand = aw > max(st.w_critical, 0.5 * float(np.max(aw, initial=0.0)))
        if not (aw > st.w_critical).any():
            break
        pid = bundle.points.pidx[act]
        # the largest |w| per point
        order = np.lexsort((-aw, pid))
        first = np.ones(order.size, bool)
        first[1:] = pid[order][1:] != pid[order][:-1]
        best = order[first]
        best = best[cand[best]]
        rejected += _reject(bundle, act[best], w, rr, act, keys, "w-test")
        converged, its = bundle.iterate(p_round)
    progress.set(1.0)
    return converged, its, rejected


def _reject(bundle, obs_rows, w, rr, act, keys, reason):
    """Deactivate observations (global rows); along-track single-redundancy points whole."""
    pos = {int(a): i for i, a in enumerate(act)}
    pts = bundle.points
    lred = _line_redundancy_per_point(pts.pidx, act, rr, pts.ids.size)
    out = []
    aw = np.max(np.abs(w), axis=1)
    pid_act = pts.pidx[act]
    for g in obs_rows:
        i = pos[int(g)]
        p = pts.pidx[g]
        along = abs(w[i, 0]) >= abs(w[i, 1])
        # ambiguous: another observation of the point tests (almost) as high, so the
        # test cannot tell which one is wrong (equal w of proportional residuals)
        mine = np.flatnonzero(pid_act == p)
        others = aw[mine[mine != i]]
        ambiguous = others.size > 0 and np.max(others) >= 0.8 * aw[i]
        if (along and lred[p] < 1.5 or ambiguous) and pts.role[p] != CONTROL:
            rows = np.flatnonzero((pts.pidx == p) & bundle.active)
            for k in rows:
                j = pos.get(int(k))
                out.append({"key": keys[k], "w_line": None if j is None else float(w[j, 0]),
                            "w_sample": None if j is None else float(w[j, 1]),
                            "reason": f"{reason}: along-track blunder in a point with a single line "
                                      f"redundancy (cannot be pinned to a channel): point rejected whole",
                            "point": str(pts.ids[p]), "whole_point": True})
            bundle.active[rows] = False
            bundle.dropped[str(pts.ids[p])] = "rejected whole (along-track blunder, single line redundancy)"
        else:
            out.append({"key": keys[g], "w_line": float(w[i, 0]), "w_sample": float(w[i, 1]),
                        "reason": reason, "point": str(pts.ids[p]), "whole_point": False})
            bundle.active[g] = False
    # points left with too few rays
    n_rays = images_per_point(bundle.problem.observations, pts.pidx, pts.ids.size, bundle.active)
    few = (n_rays < bundle.settings.min_rays) & (pts.role != CONTROL) & (n_rays > 0)
    for k in np.flatnonzero(few):
        bundle.dropped[str(pts.ids[k])] = "too few rays after rejections"
    bundle.active &= ~few[pts.pidx]
    return out


def _rms(a, axis=0):
    a = np.asarray(a, float)
    return np.sqrt(np.mean(a ** 2, axis=axis)) if a.size else np.full(a.shape[1:] if a.ndim > 1 else (), np.nan)


def compute_quality(bundle, res, s):
    """Dict of statistics (summary.json keys and more) for a finished adjustment."""
    normal = res.normal
    params = bundle.params
    pts = bundle.points
    act = np.flatnonzero(bundle.active)
    used = s["used"]
    nf = params.n_free
    cols, psig, _, _ = params.prior_terms()
    n_ctrl_used = int(np.sum(np.all(np.isfinite(pts.ctrl_sigma[used]), axis=1)))
    n_eq = 2 * act.size + 3 * n_ctrl_used + cols.size
    n_unk = nf + 3 * used.size
    redund = n_eq - n_unk
    vpv = normal.cost
    sigma0 = float(np.sqrt(vpv / redund)) if redund > 0 else float("nan")
    Qtt = reduced_cofactor(normal.S)
    sd = sigma0 * np.sqrt(np.maximum(np.diag(Qtt), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = Qtt / np.sqrt(np.outer(np.diag(Qtt), np.diag(Qtt)))
    labels = params.labels_of_columns()
    # parameter sigmas per block (0 for fixed scalars)
    for b in params.blocks.values():
        c = params.cols(b.name)
        b.posterior_sigma = np.where(c >= 0, sd[np.maximum(c, 0)], 0.0)
    warnings = []
    pairs = []
    for i in range(nf):
        for j in range(i + 1, nf):
            if abs(corr[i, j]) > CORRELATION_WARNING:
                pairs.append((labels[i], labels[j], float(corr[i, j])))
    for a, b, c in pairs:
        kind = _pair_kind(a, b)
        if kind:
            warnings.append(f"high correlation {c:+.3f} between {a} and {b} ({kind})")
    # point covariances (3x3 per used point)
    Qp = normal.Dinv.copy()
    if nf:
        # Q_XX,p = D_p^-1 + G_p Q_tt G_p^T, in chunks of points (G is sparse, 3np x nf)
        step = max(1, int(2e6 // max(nf, 1)))
        for a in range(0, used.size, step):
            Gc = normal.G[3 * a:3 * (a + step)].toarray().reshape(-1, 3, nf)
            Qp[a:a + step] += np.einsum("pik,kl,pjl->pij", Gc, Qtt, Gc, optimize=True)
    point_sigma = np.full((pts.ids.size, 3), np.nan)
    point_sigma[used] = sigma0 * np.sqrt(np.maximum(np.einsum("pii->pi", Qp), 0.0))
    # redundancy and w-tests at the final solution
    w, rr, _ = w_tests(bundle, normal, Qtt)
    v = normal.res
    n_rays = np.bincount(pts.pidx[act], minlength=pts.ids.size)
    # object space: control and check points
    crs = bundle.problem.crs

    def to_user(X):
        return crs.m_to_crs(X) if crs is not None and crs.frame is not None else X

    out = {"sigma0": sigma0, "redundancy": int(redund), "observations": int(n_eq),
           "image_observations": int(act.size), "unknowns": int(n_unk), "vtpv": float(vpv),
           "image_rmse_px": float(_rms(v.ravel())), "image_rmse_line_px": float(_rms(v[:, 0])),
           "image_rmse_sample_px": float(_rms(v[:, 1])), "warnings": warnings,
           "high_correlations": pairs[:200], "labels": labels, "Qtt": Qtt, "corr": corr,
           "param_sigma": sd, "point_sigma": point_sigma, "rays": n_rays,
           "w": w, "r": rr, "active_rows": act}
    for role in (CONTROL, CHECK):
        m = (pts.role == role) & (n_rays > 0)
        if not m.any():
            out[role] = {"n": 0}
            continue
        d = to_user(pts.X[m]) - to_user(pts.ref_xyz[m])
        ent = {"n": int(m.sum()), "rmse_x_m": float(_rms(d[:, 0])), "rmse_y_m": float(_rms(d[:, 1])),
               "rmse_z_m": float(_rms(d[:, 2])), "max_x_m": float(np.max(np.abs(d[:, 0]))),
               "max_y_m": float(np.max(np.abs(d[:, 1]))), "max_z_m": float(np.max(np.abs(d[:, 2]))),
               "rmse_planimetry_m": float(np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2))),
               "ids": [str(p) for p in pts.ids[m]], "differences": d.tolist()}
        if role == CHECK:
            img = image_check(bundle, np.flatnonzero(m))
            ent.update(img)
            # against the a priori sigmas: a misfit inflates sigma0 and with it the a posteriori ones
            bias = check_bias(d, point_sigma[m] / sigma0 if sigma0 > 0 else point_sigma[m])
            if bias:
                warnings.append(bias)
        out[role] = ent
    out["determinability"] = determinability(normal.S, cols, psig, labels)
    out["global_test"] = global_test(vpv, redund)
    return out


# check points off by more than this many times their sigmas (RMS, at least 1 m) are a
# systematic error the adjustment absorbed at the control points
CHECK_BIAS_RATIO = 10.0


def check_bias(d, sigma):
    """A warning (str) when the check points' differences ``d`` (n, 3) (mission CRS, m)
    exceed their a priori adjusted sigmas ``sigma`` (n, 3) by more than ``CHECK_BIAS_RATIO``
    (RMS) and 1 m on some axis, most of it a common offset: the strips fit the control
    points, not the check points (a height datum, a unit or a time offset the unknowns
    bent around). None otherwise."""
    if len(d) < 3:
        return None
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.sqrt(np.nanmean((d / np.maximum(sigma, 1e-3)) ** 2, axis=0))
    rms, mean = np.sqrt(np.mean(d ** 2, axis=0)), np.mean(d, axis=0)
    bad = [k for k in range(3) if ratio[k] > CHECK_BIAS_RATIO and rms[k] > 1.0]
    if not bad:
        return None
    k = max(bad, key=lambda i: ratio[i])
    axis = "xyz"[k]
    offset = abs(mean[k]) > 0.7 * rms[k]
    text = (f"check points are {rms[k]:.2f} m off in {axis} (RMS, {ratio[k]:.0f} times their sigmas"
            + (f"; mean {mean[k]:+.2f} m" if offset else "") + "): the strips fit the control points but not the "
            "check points, a systematic error the unknowns bent around at the control points")
    if offset and k == 2:
        text += ("; a common height offset: heights of another datum (orthometric heights above a geoid in the "
                 "GPS, trajectory or ground points where ellipsoidal ones are asked) or a GPS height bias "
                 "(estimating the GPS offsets shows it)")
    return text


def global_test(vtpv, redundancy, alpha=0.05):
    """Chi-square test of v^T P v against its redundancy (a priori sigma0 = 1): does the
    functional model (the chosen attitude model) fit the data at the level of the
    measurement sigmas?"""
    from scipy.stats import chi2
    if redundancy <= 0:
        return {"passed": None, "note": "no redundancy"}
    lim = float(chi2.ppf(1 - alpha, redundancy))
    ok = bool(vtpv <= lim)
    return {"passed": ok, "vtpv": float(vtpv), "limit": lim, "alpha": alpha,
            "note": "the data support the model" if ok else
            "the data reject the model at the measurement sigmas: unmodelled systematic errors "
            "(e.g. INS errors a line cannot absorb: try orientation fixes) or wrong sigmas"}


NEAR_FOLD = 0.1


def image_check(bundle, point_rows):
    """Image-space differences of reference points (check points) projected with the
    adjusted orientation: (line, sample) px, first order (module :mod:`jacobians`).
    Observations where the channel's image nearly stands still along track (|dx/dl|
    below ``NEAR_FOLD`` of the median: the turning point of a fold, docs/formats.md,
    section 4) are left out and counted (``n_image_near_fold``): there the first-order
    line offset of a point a metre off is tens of pixels."""
    pts = bundle.points
    sel = np.isin(pts.pidx, point_rows) & bundle.active
    dxdl = np.abs(bundle.geom.dxdl)
    near_fold = sel & (dxdl < NEAR_FOLD * np.median(dxdl[bundle.active]))
    sel &= ~near_fold
    if not sel.any():
        return {"rmse_image_px": float("nan"), "n_image_near_fold": int(near_fold.sum())}
    geom = bundle.geom.subset(sel)
    X = pts.ref_xyz
    ev = geom.evaluate(bundle.params, np.where(np.isfinite(X), X, 0.0), pts.pidx[sel], jac=False)
    v = ev.res
    return {"rmse_image_px": float(_rms(v.ravel())), "rmse_image_line_px": float(_rms(v[:, 0])),
            "rmse_image_sample_px": float(_rms(v[:, 1])), "max_image_px": float(np.max(np.abs(v))),
            "image_differences_px": v.tolist(), "image_obs_rows": np.flatnonzero(sel).tolist(),
            "n_image_near_fold": int(near_fold.sum())}


def _pair_kind(a, b):
    def cls(lab):
        tail = lab.split(".")[-1]
        if lab.startswith("boresight"):
            return "boresight"
        if ".gps.d0" in lab:
            return "gps-offset"
        if ".gps.d1" in lab:
            return "gps-drift"
        if tail in ("r0", "p0", "h0"):
            return "offset"
        if tail in ("r1", "p1", "h1"):
            return "drift"
        return None
    ka, kb = cls(a), cls(b)
    if {ka, kb} == {"offset", "drift"} and a.split(".")[0] == b.split(".")[0]:
        return "offset/drift"
    if {ka, kb} == {"boresight", "gps-offset"}:
        return "boresight/GPS offset"
    if {ka, kb} == {"boresight", "offset"}:
        return "boresight/INS offset: only their combination is well determined"
    if {ka, kb} == {"gps-offset", "gps-drift"}:
        return "GPS offset/drift"
    return None


def determinability(S, prior_cols, prior_sigma, labels, rel=1e-6):
    """Which combinations the data alone determine: eigen-analysis of the reduced normal
    matrix without the a priori constraints (scaled to unit diagonal). Directions with
    relative eigenvalue < ``rel`` are held only by the constraints; they are listed as
    {label: coefficient} (e.g. boresight.bw and strip.r0: only bw + r0 is observable)."""
    nf = S.shape[0]
    if nf == 0:
        return {"undetermined": [], "note": "no free parameters"}
    Sd = S.copy()
    Sd[prior_cols, prior_cols] -= 1.0 / prior_sigma ** 2
    d = np.sqrt(np.maximum(np.diag(Sd), 1e-300))
    Ss = Sd / d[:, None] / d[None, :]
    ev, V = np.linalg.eigh(0.5 * (Ss + Ss.T))
    top = max(ev[-1], 1e-300)
    und = []
    for k in np.flatnonzero(ev < rel * top)[:20]:
        v = V[:, k] / d
        v = v / np.max(np.abs(v))
        big = np.argsort(-np.abs(v))[:6]
        und.append({"eigenvalue_rel": float(ev[k] / top),
                    "combination": {labels[i]: float(v[i]) for i in big if abs(v[i]) > 0.05}})
    return {"undetermined": und,
            "note": "combinations listed are not determined by the image data and are held by "
                    "the a priori constraints (their split is the prior's); all others are"}
