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
from ..geometry.projection import OK, ground_to_image, image_to_ground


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


def truth_models(mission, truth_folder, names=None):
    """{strip: PushbroomModel} of the TRUE geometry of a simulated mission: the true
    trajectories (``truth/<strip>/trajectory.csv``) with the truth calibration's
    boresight, lever arms and interior orientation and no per-strip corrections (the
    corrections of ``truth/calibration.json`` belong to the stored trajectories)."""
    import dataclasses
    import os

    from ..ins.orientation import strip_models
    from ..io.calibration_io import read_calibration

    cal = read_calibration(os.path.join(os.fspath(truth_folder), "calibration.json"))
    cal = dataclasses.replace(cal, strips={})
    return strip_models(mission, cal, trajectories=os.fspath(truth_folder), names=names)


def plane_points(models, mission_crs, meas: Measurements, height):
    """(xyz (N,3) mission CRS, footprint (N,) m) of original-pixel measurements on the
    plane h = ``height`` (mission CRS ellipsoidal height; docs/conventions.md): where the
    ray of each pixel (``models``, e.g. :func:`truth_models`) meets the plane, and the
    size of that pixel there, sqrt|det d(x, y)/d(line, sample)|. NaN where a ray misses."""
    from ..geometry.terrain import EllipsoidalHeightSurface

    surface = EllipsoidalHeightSurface(height, mission_crs.frame)
    n = len(meas)
    xyz = np.full((n, 3), np.nan)
    foot = np.full(n, np.nan)
    for s, c in sorted({(a, b) for a, b in zip(meas.strip, meas.channel)}):
        k = np.flatnonzero((meas.strip == s) & (meas.channel == c))
        l, sm = meas.line[k], meas.sample[k]
        pts = []
        for dl, ds in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):
            X, ok = image_to_ground(models[s], c, l + dl, sm + ds, surface)
            pts.append(np.where(ok[:, None], mission_crs.m_to_crs(X), np.nan))
        xyz[k] = pts[0]
        a, b = pts[1][:, :2] - pts[0][:, :2], pts[2][:, :2] - pts[0][:, :2]
        foot[k] = np.sqrt(np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    return xyz, foot


def rectified_measurements(models, mission_crs, meas: Measurements, height, sigma_px=0.0, rng=None,
                           pixel_size_m=None):
    """Original-pixel measurements -> rectified_measurements on the plane h = ``height``
    (:func:`plane_points`), as an operator would measure them in rectified images.

    With ``sigma_px`` > 0, isotropic Gaussian noise of ``sigma_px`` pixels of size
    ``pixel_size_m`` (a rectified image's pixel; default: the footprint of the original
    pixel on the plane) is added to x and y, and that sigma is written as ``sigma_m``;
    without, ``sigma_m`` is left empty (0.3 px of the original strip). Returns
    (RectifiedMeasurements of the rays that meet the plane, mask of those rays)."""
    from ..io.rectified_measurements_io import RectifiedMeasurements

    xyz, foot = plane_points(models, mission_crs, meas, height)
    n = len(meas)
    hit = np.all(np.isfinite(xyz), axis=1)
    xyz[:, 2] = float(height)
    sigma = np.full(n, np.nan)
    if sigma_px and sigma_px > 0:
        size = foot if pixel_size_m is None else np.full(n, float(pixel_size_m))
        sigma = float(sigma_px) * size
        rng = rng or np.random.default_rng(0)
        xyz[:, :2] += rng.standard_normal((n, 2)) * sigma[:, None]
    rm = RectifiedMeasurements(meas.ids, meas.strip, meas.channel, xyz, sigma)
    return rm.subset(hit), hit
