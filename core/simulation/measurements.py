"""Image measurements of the simulated ground points: truth and noisy.

Truth: every ground point projected into every channel of every strip with
:func:`~threeline.core.geometry.projection.ground_to_image` on the TRUE model (true trajectory,
lever arms and boresight, no corrections) and the truth surface; only points with flag
OK (inside the strip, not hidden, converged, imaged once) are kept. Noisy: the truth
plus independent Gaussian noise of ``sigma_px`` in line and sample (manual measurement
of signalized points; the paper quotes 0.3 px as the usual precision).
"""
from __future__ import annotations

import numpy as np

from ..io.measurements_io import Measurements
from ..geometry.projection import OK, ground_to_image


def truth_measurements(models, ids, X_m, surface, sigma_px=0.3, edge_px=1.5):
    """(Measurements with source ``truth``, dict of counts per flag) of ground points
    ``X_m`` (N,3) in m with ``ids`` (N,) in the strips of ``models`` (strip name ->
    true PushbroomModel). Projections closer than ``edge_px`` to the raster's border
    are left out (a measured point must stay inside the image with its noise)."""
    ids = np.asarray(ids, dtype=object)
    rows = {k: [] for k in ("ids", "strip", "channel", "line", "sample")}
    flags = {}
    for strip, model in models.items():
        for ch in model.camera.channel_names:
            ln, sm, fl = ground_to_image(model, ch, X_m, surface=surface)
            for f in np.unique(fl):
                flags[int(f)] = flags.get(int(f), 0) + int(np.count_nonzero(fl == f))
            n_l, n_s = model.n_lines, model.camera.channel(ch).detectors
            with np.errstate(invalid="ignore"):
                inner = ((ln >= edge_px - 0.5) & (ln <= n_l - 0.5 - edge_px)
                         & (sm >= edge_px - 0.5) & (sm <= n_s - 0.5 - edge_px))
            k = np.flatnonzero((fl == OK) & inner)
            rows["ids"] += list(ids[k])
            rows["strip"] += [strip] * k.size
            rows["channel"] += [ch] * k.size
            rows["line"] += list(ln[k])
            rows["sample"] += list(sm[k])
    n = len(rows["ids"])
    m = Measurements(rows["ids"], rows["strip"], rows["channel"], np.asarray(rows["line"], float),
                     np.asarray(rows["sample"], float), np.full(n, float(sigma_px)),
                     np.full(n, "truth", dtype=object))
    return m, flags


def noisy_measurements(truth: Measurements, sigma_px, rng, source="manual", max_sigma=4.0):
    """The truth measurements plus N(0, sigma_px^2) in line and sample, truncated at
    ``max_sigma`` sigma (so that, with :func:`truth_measurements`' edge margin, every
    measurement stays inside its raster)."""
    n = len(truth.ids)
    noise = np.clip(rng.standard_normal((n, 2)), -max_sigma, max_sigma) * float(sigma_px)
    return Measurements(truth.ids.copy(), truth.strip.copy(), truth.channel.copy(), truth.line + noise[:, 0],
                        truth.sample + noise[:, 1], np.full(n, float(sigma_px)),
                        np.full(n, source, dtype=object))


def seen_in_all_channels(m: Measurements, ids):
    """Boolean (len(ids),): the point has OK measurements in all three channels of at
    least one strip."""
    need = {}
    for i, s, c in zip(m.ids, m.strip, m.channel):
        need.setdefault((i, s), set()).add(c)
    full = {i for (i, s), chans in need.items() if len(chans) >= 3}
    return np.array([i in full for i in ids])
