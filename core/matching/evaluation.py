"""Accuracy of tie points against a truth model (simulated missions).

The ground point of a tie point is the truth ray of its reference observation (the
first row of its id, the reference channel written by `tiepoints`) intersected with
the truth surface (truth/dem.tif); it is projected with the truth model into every
other channel it was measured in (`projection.ground_to_image`, Newton from the
measured line). The difference measured - projected (px) is the matching error.

Heights (`tie_point_heights`): the rays of all observations of a tie point built with
the truth models and intersected; the intersection's height above the truth surface
is the matching's height error, which the image-space figures of a two-ray point
cannot show (its along-track parallax has no redundancy).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.projection import OK, ground_to_image, image_to_ground


def tie_point_errors(measurements, truth_models, surface):
    """Per non-reference observation: (ids (M,), strip (M,), channel (M,),
    error (M,2) line/sample px, ok (M,) projection succeeded)."""
    m = measurements
    ids = np.asarray(m.ids)
    _, first = np.unique(ids, return_index=True)
    is_ref = np.zeros(len(ids), bool)
    is_ref[first] = True
    ref_of = {ids[i]: i for i in first}
    ground = {}
    for s in np.unique(m.strip[first]):
        for c in np.unique(m.channel[first][m.strip[first] == s]):
            k = first[(m.strip[first] == s) & (m.channel[first] == c)]
            X, ok = image_to_ground(truth_models[s], c, m.line[k], m.sample[k], surface)
            for i, x, o in zip(k, X, ok):
                ground[ids[i]] = x if o else np.full(3, np.nan)
    rows = np.flatnonzero(~is_ref)
    err = np.full((rows.size, 2), np.nan)
    good = np.zeros(rows.size, bool)
    for s in np.unique(m.strip[rows]):
        for c in np.unique(m.channel[rows][m.strip[rows] == s]):
            sel = np.flatnonzero((m.strip[rows] == s) & (m.channel[rows] == c))
            k = rows[sel]
            X = np.array([ground[ids[i]] for i in k])
            fin = np.isfinite(X).all(axis=1)
            l = np.full(k.size, np.nan)
            smp = np.full(k.size, np.nan)
            fl = np.full(k.size, -1)
            if fin.any():
                l[fin], smp[fin], fl[fin] = ground_to_image(truth_models[s], c, X[fin],
                                                            line_guess=m.line[k[fin]], search=False)
            err[sel, 0] = m.line[k] - l
            err[sel, 1] = m.sample[k] - smp
            good[sel] = fin & (fl == OK)
    assert all(ids[r] in ref_of for r in rows)
    return ids[rows], np.asarray(m.strip)[rows], np.asarray(m.channel)[rows], err, good


def summarize(err, ok, wrong_px=1.0):
    """RMS (px, radial) of correct matches, fraction of wrong matches (> wrong_px),
    counts."""
    e = np.hypot(err[ok, 0], err[ok, 1])
    wrong = e > wrong_px
    return {"n": int(e.size), "wrong": int(wrong.sum()),
            "wrong_fraction": float(wrong.mean()) if e.size else float("nan"),
            "rms_px": float(np.sqrt(np.mean(e[~wrong] ** 2))) if (~wrong).any() else float("nan"),
            "rms_line_px": float(np.sqrt(np.mean(err[ok][~wrong, 0] ** 2))) if (~wrong).any() else float("nan"),
            "rms_sample_px": float(np.sqrt(np.mean(err[ok][~wrong, 1] ** 2))) if (~wrong).any() else float("nan"),
            "rms_all_px": float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan"),
            "median_px": float(np.median(e)) if e.size else float("nan")}


@dataclass
class TieHeights:
    """Per tie point (sorted ids): ``ids``; ``ground`` (N,3) m frame, the least-squares
    intersection of all its rays with the truth models; ``dh`` (N,) m, its height
    above the truth surface at its (E, N); ``slope_deg`` (N,) of the truth surface
    there (over ``slope_base_m``); ``rays`` (N,); ``channels`` (N,) the channels of
    its rays joined by '+' (sorted; 'strip/channel' across strips)."""

    ids: np.ndarray
    ground: np.ndarray
    dh: np.ndarray
    slope_deg: np.ndarray
    rays: np.ndarray
    channels: np.ndarray


def surface_slope_deg(surface, e, n, base_m=15.0):
    """Terrain slope (deg) at m-frame (E, N) by central differences over +-base_m."""
    e, n = np.asarray(e, float), np.asarray(n, float)
    ge = (surface.height_m(e + base_m, n) - surface.height_m(e - base_m, n)) / (2 * base_m)
    gn = (surface.height_m(e, n + base_m) - surface.height_m(e, n - base_m)) / (2 * base_m)
    return np.degrees(np.arctan(np.hypot(ge, gn)))


def tie_point_heights(measurements, truth_models, surface, slope_base_m=15.0) -> TieHeights:
    """Intersected heights of tie points against the truth surface (simulated missions).

    Every observation's ray is built with the truth model of its strip
    (`PushbroomModel.rays_m`) and the rays of a point are intersected by least squares
    (`adjustment.bundle.forward_intersection`), so the height error is the matching's
    alone: along-track parallax errors, which a two-ray point's residuals cannot show,
    come out as heights off the surface."""
    from ..adjustment.bundle import forward_intersection
    m = measurements
    ids = np.asarray(m.ids)
    u, pidx = np.unique(ids, return_inverse=True)
    X0 = np.full((len(ids), 3), np.nan)
    d = np.full((len(ids), 3), np.nan)
    strip, channel = np.asarray(m.strip), np.asarray(m.channel)
    for s in np.unique(strip):
        for c in np.unique(channel[strip == s]):
            k = np.flatnonzero((strip == s) & (channel == c))
            X0[k], d[k] = truth_models[s].rays_m(c, m.line[k], m.sample[k])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    X, _ = forward_intersection(X0, d, pidx, u.size)
    dh = X[:, 2] - surface.height_m(X[:, 0], X[:, 1])
    rays = np.bincount(pidx, minlength=u.size)
    one_strip = np.unique(strip).size == 1
    names = {}
    for i, s, c in zip(pidx, strip, channel):
        names.setdefault(i, set()).add(c if one_strip else f"{s}/{c}")
    combo = np.array(["+".join(sorted(names[i])) for i in range(u.size)], object)
    return TieHeights(u, X, dh, surface_slope_deg(surface, X[:, 0], X[:, 1], slope_base_m), rays, combo)


SLOPE_CLASSES_DEG = ((0.0, 10.0), (10.0, 20.0), (20.0, 30.0), (30.0, 90.0))


def summarize_heights(h: TieHeights, gsd_m, slope_classes=SLOPE_CLASSES_DEG):
    """Height-error distribution of tie points: |dh| percentiles (m), the share within
    GSD/3, mean and RMS of dh, by slope class, by channel combination and by number of
    rays."""
    tol = gsd_m / 3.0

    def one(sel):
        a = np.abs(h.dh[sel])
        a = a[np.isfinite(a)]
        if not a.size:
            return {"n": 0}
        p = np.percentile(a, [50, 90, 95, 99])
        return {"n": int(a.size), "within_gsd_3": float(np.mean(a <= tol)),
                "abs_p50_m": float(p[0]), "abs_p90_m": float(p[1]), "abs_p95_m": float(p[2]),
                "abs_p99_m": float(p[3]), "abs_max_m": float(a.max()),
                "mean_m": float(np.nanmean(h.dh[sel])), "rms_m": float(np.sqrt(np.nanmean(h.dh[sel] ** 2)))}

    out = {"gsd_m": float(gsd_m), "tolerance_m": tol, "all": one(np.ones(h.dh.size, bool))}
    out["by_slope_deg"] = {f"{lo:g}-{hi:g}": one((h.slope_deg >= lo) & (h.slope_deg < hi))
                           for lo, hi in slope_classes}
    out["by_channels"] = {c: one(h.channels == c) for c in np.unique(h.channels)}
    out["by_rays"] = {str(r): one(h.rays == r) for r in np.unique(h.rays)}
    return out
