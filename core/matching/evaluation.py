"""Accuracy of tie points against a truth model (simulated missions).

The ground point of a tie point is the truth ray of its reference observation (the
first row of its id, the reference channel written by `tiepoints`) intersected with
the truth surface (truth/dem.tif); it is projected with the truth model into every
other channel it was measured in (`projection.ground_to_image`, Newton from the
measured line). The difference measured - projected (px) is the matching error.
"""
from __future__ import annotations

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
