"""Automatic tie points of a mission (reference paper, section 3.2): the driver.

For every selected strip S, Förstner points on a grid of cells of its reference
channel (nadir) are projected to the ground with the a priori model (direct
georeferencing) and predicted in every other selected channel of S and of the other
strips (`prediction`). Each (S, target) pair is matched in two passes:

1. the strongest points (``coarse_points``) with the full a priori search radius
   (boresight sigma, height sigma); their offsets from the prediction show the
   systematic error of the a priori model (boresight, INS offsets, terrain);
2. all points, with the prediction corrected by the median offset of the nearest
   pass-1 matches (in the reference image) and a radius from their spread.

Every match is NCC + LSM (`matcher`), then back-matched; forward/backward pairs of one
strip are checked by closure (`consistency`). A point left with two rays has no
redundancy (its along-track parallax error goes into its height unseen), so its match
must also survive a restart from its own solution (`consistency.restart`). A tie point
keeps the reference observation and its accepted matches when it has at least
``min_rays`` rays.
Measurement ids are ``<prefix><6 digits>``, unique in the mission; ``source=tie``.
Cells where nothing could be matched are reported (`coverage`) instead of being
filled with weak matches.
"""
from __future__ import annotations

import os
import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..executor import open_executor, scheduler_address
from ..io.measurements_io import Measurements
from ..io.image_io import read_image
from ..geometry.footprint import dem_region
from ..geometry.terrain import Dem, HorizontalPlane, TerrainSurface, dem_datum_warning
from ..progress import Progress
from ..ins.orientation import strip_models
from .consistency import back_match, closure, restart
from .interest_points import grid_interest_points
from .matcher import REASONS, MatchSettings, match_batch, templates_at
from .prediction import (ChannelMap, cached_pose_model, PointSurface, ground_of_pixels, refine_boresight,
                         search_radius, with_boresight)

# coverage cell states
NO_TEXTURE, NOT_MATCHED, TWO_RAYS, MULTI_RAY = 0, 1, 2, 3


@dataclass
class TiePointSettings:
    """``cell``: grid cell size (px) of the reference channel, one point per cell
    (``per_cell``); ``reference_channel``; ``strips`` / ``channels``: selections
    (None = all); ``boresight_sigma_deg`` and ``height_sigma_m``: a priori
    uncertainty for the pass-1 search radius; ``back_tol_px``, ``closure_tol_px``;
    ``min_rays``; ``restart_tol_px``: a match of a point with only two rays is
    kept only if the restart of its matching at its own solution returns within this
    (px; `consistency.restart` with the search radius ``min_radius_px``; None: no
    restart test); ``sigma_floor_px``: lowest sigma_px written; ``coarse_points``:
    points in pass 1; ``min_radius_px`` / ``max_radius_px``: bounds of the search
    radius; ``map_line_step`` / ``map_sample_step``: node spacing of the prediction
    maps (`prediction.ChannelMap`; None: `map_steps` from the strip's line period and
    width); ``refine_boresight``: correct the prediction's
    boresight per strip from pass-1 matches first (then the search radius uses
    ``refined_sigma_deg``); ``id_prefix``, ``first_id``."""

    cell: int = 96
    per_cell: int = 1
    reference_channel: str = "nadir"
    strips: list | None = None
    channels: list | None = None
    match: MatchSettings = field(default_factory=MatchSettings)
    boresight_sigma_deg: float = 0.3
    height_sigma_m: float = 30.0
    back_tol_px: float = 0.3
    closure_tol_px: float = 0.5
    min_rays: int = 2
    restart_tol_px: float | None = 0.1
    sigma_floor_px: float = 0.05
    coarse_points: int = 200
    min_radius_px: float = 3.0
    max_radius_px: float = 60.0
    map_line_step: float | None = None
    map_sample_step: float | None = None
    refine_boresight: bool = True
    refined_sigma_deg: float = 0.05
    smooth_px: float = 0.0
    id_prefix: str = "T"
    first_id: int = 1


@dataclass
class TiePoints:
    """Result: ``measurements`` (source=tie); per tie point ``ids``, ``ground_m``
    (approximate, from the prediction), ``rays``, ``strip`` (reference strip);
    ``coverage``: strip -> cell-state array (NO_TEXTURE .. MULTI_RAY), ``cell`` px;
    ``stats``: counts and rejection reasons per (strip, target); ``models``: the
    strip models used for the prediction (boresight refined, `refine_boresight`)."""

    measurements: Measurements
    ids: np.ndarray
    ground_m: np.ndarray
    rays: np.ndarray
    strip: np.ndarray
    coverage: dict
    cell: int
    stats: dict
    models: dict = field(default_factory=dict)


def prediction_surface(mission, dem=None, height=None):
    """The surface for the prediction: a DEM (path or Dem) resampled to the m frame,
    else the horizontal plane (m frame) at the ellipsoidal ``height`` (m) taken at the
    mission origin, else the terrain interpolated from the mission's ground points
    (`prediction.PointSurface`; one point or two: the plane at their mean U)."""
    if dem is not None:
        try:
            d = dem if isinstance(dem, Dem) else Dem.open(dem, region=dem_region(mission, dem))
        except ValueError as exc:
            raise InputError(f"DEM {dem}: {exc}") from None
        return TerrainSurface(d, mission.frame())
    if height is not None:
        lat0, lon0, _ = mission.origin
        return HorizontalPlane(float(np.atleast_2d(mission.frame().geodetic_to_m(lat0, lon0, float(height)))[0, 2]))
    gp = mission.ground_points
    if gp is None or len(gp.ids) == 0:
        raise InputError("tie points need a DEM, a mean terrain height or ground points "
                         "to predict corresponding points")
    X = mission.mission_crs().crs_to_m(gp.xyz)
    if len(X) >= 3:
        return PointSurface(X)
    return HorizontalPlane(float(np.mean(X[:, 2])))


def _pass1(ref_img, pix, w, T_ref, tgt_img, fmap, imap, rad, st):
    """Pass 1: the strongest points with the full radius, back-matched. Returns
    (indices into pix, positions) of the accepted matches."""
    order = np.argsort(-w)[:st.coarse_points]
    r1 = match_batch(ref_img, pix[order], tgt_img, fmap, 0.0, rad[order], st.match, templates=T_ref[order])
    b1, _ = back_match(ref_img, pix[order], tgt_img, r1, imap, rad[order], st.match, st.back_tol_px)
    return order[b1], r1.position[b1]


def _refined_model(mission, S, channels, model, surface, st, images, progress):
    """The strip's model with its boresight corrected from pass-1 matches of the
    reference channel in the other channels of the strip (`prediction.refine_boresight`),
    so that the prediction maps follow the DEM at the right place."""
    ref_img = _load(mission, S, st.reference_channel, images, st.smooth_px)
    m = st.match.half + 3
    ip = _interest_points(S, ref_img, st, images)
    pix = ip.pixel
    T_ref = templates_at(ref_img, pix, st.match.half)
    X, hit = ground_of_pixels(model, st.reference_channel, pix[:, 0].astype(float), pix[:, 1].astype(float), surface)
    matches = {}
    bs = np.radians(st.boresight_sigma_deg)
    for c in channels:
        if c == st.reference_channel:
            continue
        progress.check()
        tgt_img = _load(mission, S, c, images, st.smooth_px)
        # pass 1 searches whole pixels: maps twice as coarse as for the matching
        steps = tuple(2.0 * v for v in map_steps(mission, S, st))
        fmap = ChannelMap(model, st.reference_channel, model, c, surface, ref_img.shape, *steps)
        imap = ChannelMap(model, c, model, st.reference_channel, surface, tgt_img.shape, *steps)
        pl, ps = fmap(pix[:, 0].astype(float), pix[:, 1].astype(float))
        Ht, Wt = tgt_img.shape
        k = np.flatnonzero(np.isfinite(pl) & np.isfinite(ps) & hit & (pl >= m) & (pl <= Ht - 1 - m)
                           & (ps >= m) & (ps <= Wt - 1 - m))
        if not k.size:
            continue
        rad = search_radius(model, st.reference_channel, pix[k, 0].astype(float), pix[k, 1].astype(float),
                            model, c, surface, np.column_stack([pl[k], ps[k]]), boresight_sigma=bs,
                            height_sigma=st.height_sigma_m, minimum=st.min_radius_px)
        rad = np.minimum(rad, st.max_radius_px)
        idx, pos = _pass1(ref_img, pix[k], ip.w[k], T_ref[k], tgt_img, fmap, imap, rad, st)
        ok = np.zeros(len(pix), bool)
        P = np.full((len(pix), 2), np.nan)
        ok[k[idx]] = True
        P[k[idx]] = pos
        matches[c] = (ok, P)
    n = sum(int(v[0].sum()) for v in matches.values())
    if n < 10:
        progress.warning(f"{S}: too few pass-1 matches ({n}) to refine the boresight for the prediction")
        return model
    delta, rms0, rms1, used = refine_boresight(model, st.reference_channel, pix, matches, surface,
                                               prior_sigma=bs)
    progress.info(f"{S}: prediction boresight correction {np.degrees(delta).round(4).tolist()} deg from {used} "
        f"coordinates: prediction rms {rms0:.2f} -> {rms1:.2f} px")
    return with_boresight(model, model.boresight + delta)


def map_steps(mission, strip, st):
    """(line, sample) node spacing of the strip's prediction maps: the settings' values,
    else about 30 ms of flight (at least 2 lines: the attitude oscillations a map must
    follow have periods of 0.2 s and more) and 1/96 of the swath (at least 16 px)."""
    s = mission.strip(strip)
    ls, ss = st.map_line_step, st.map_sample_step
    if ls is None:
        lt = s.line_times
        n = lt.n_lines
        dt = float(np.diff(lt.time(np.array([0.0, n - 1.0])))[0]) / max(1, n - 1)
        ls = float(max(2, int(round(0.03 / dt)))) if dt > 0 else 2.0
    if ss is None:
        ss = float(max(16, int(round(s.camera.channel(st.reference_channel).detectors / 96))))
    return float(ls), float(ss)


def _interest_points(strip, ref_img, st, cache):
    """Förstner points of the strip's reference image on the settings' grid, computed
    once (boresight refinement and matching use the same points)."""
    key = (strip, "interest", st.cell, st.per_cell, st.match.half, st.smooth_px)
    if key not in cache:
        cache[key] = grid_interest_points(ref_img, cell=st.cell, per_cell=st.per_cell, margin=st.match.half + 3)
    return cache[key]


def _load(mission, strip, channel, cache, smooth_px=0.0):
    key = (strip, channel)
    if key not in cache:
        img = read_image(mission.strip(strip).images[channel])
        if img.dtype != np.uint8:
            img = img.astype(np.float32)
        cache[key] = img
    if smooth_px:
        skey = (strip, channel, "smooth", smooth_px)
        if skey not in cache:
            import cv2
            cache[skey] = cv2.GaussianBlur(cache[key].astype(np.float32), (0, 0), smooth_px)
        return cache[skey]
    return cache[key]


def _resolved(camera, channel):
    try:
        return camera.resolve_channel(channel)
    except KeyError:
        return None


def plan_tie_points(mission, settings, surface):
    """The work of a tie-point run: (settings with ``match.curvature`` resolved for
    ``surface``, selected strips, their selected channels, the (S, T, channel) pairs to
    match). Errors name an empty selection."""
    st = settings
    if st.match.curvature is None:
        # without a DEM the windows carry the relief the surface misses (MatchSettings)
        st = dataclasses.replace(st, match=dataclasses.replace(
            st.match, curvature=not isinstance(surface, TerrainSurface)))
    strips = [s for s in mission.strip_names if st.strips is None or s in st.strips]
    if not strips:
        raise InputError(f"no strip selected (mission strips: {', '.join(mission.strip_names)})")
    # the reference channel given by its view (nadir) on a camera whose channels are
    # named otherwise: the camera's channel of that view (Camera.roles)
    names = {_resolved(mission.strip(s).camera, st.reference_channel) for s in strips}
    if len(names) == 1 and None not in names and names != {st.reference_channel}:
        st = dataclasses.replace(st, reference_channel=names.pop())
    chans = {s: [c for c in mission.strip(s).channel_names if st.channels is None or c in st.channels]
             for s in strips}
    jobs = [(S, T, c) for S in strips if st.reference_channel in chans[S]
            for T in strips for c in chans[T] if not (T == S and c == st.reference_channel)]
    if not jobs:
        raise InputError(f"no channel pairs to match: the reference channel "
                         f"{st.reference_channel!r} must be selected with at least one other")
    return st, strips, chans, jobs


def cached_models(models):
    """The strip models wrapped once in `prediction.cached_pose_model` (a new dict)."""
    return {k: cached_pose_model(v) for k, v in models.items()}


def find_tie_points(mission, settings: TiePointSettings | None = None, surface=None, models=None,
                    progress=None, images=None) -> TiePoints:
    """Tie points of ``mission`` (a loaded Mission). ``surface`` from
    `prediction_surface` (default: the spline surface of the ground points);
    ``models`` from `ins.orientation.strip_models` (default: direct georeferencing);
    ``progress``: a :class:`..progress.Progress` or feedback (messages; canceled
    between channel pairs, raises :class:`..errors.Canceled`); ``images``: a dict
    cache (strip, channel) -> array. The same per-strip steps run as tasks on an
    executor in `tie_tasks.find_tie_points_on`."""
    progress = Progress.wrap(progress)
    models = cached_models(models or strip_models(mission))
    surface = surface or prediction_surface(mission)
    st, strips, chans, jobs = plan_tie_points(mission, settings or TiePointSettings(), surface)
    images = {} if images is None else images
    bs = np.radians(st.boresight_sigma_deg)
    p_refine, p_match = progress.split(1 if st.refine_boresight else 0, 4)
    reference = [S for S in strips if st.reference_channel in chans[S]]
    if st.refine_boresight:
        for S, p_strip in p_refine.steps(reference, "refining the prediction boresight of strip"):
            models[S] = _refined_model(mission, S, chans[S], models[S], surface, st, images, p_strip)
        bs = np.radians(st.refined_sigma_deg)
    ties = TieCollector(st)
    for S in reference:
        part = match_strip(mission, S, strips, chans, jobs, models, surface, st, bs, images, p_match,
                           first_job=ties.jobs_done)
        ties.add(S, part)
    return ties.result(models)


def match_strip(mission, S, strips, chans, jobs, models, surface, st, bs, images, progress, first_job=0):
    """The matching of reference strip ``S`` against every target of ``jobs`` (both
    passes, back-matching, closure, restart; module docstring): a dict of plain
    values (``pix`` (N,2), ``ground`` (N,3), ``accepted`` (T, c) -> [ok, position,
    sigma], ``nray``, the interest cells ``cell`` / ``cell_w``, ``stats``, ``jobs``)
    that `TieCollector.add` turns into tie points. ``bs``: the boresight sigma (rad) of
    the search radius; ``first_job``: pairs done before (progress)."""
    ref_img = _load(mission, S, st.reference_channel, images, st.smooth_px)
    m = st.match.half + 3
    ip = _interest_points(S, ref_img, st, images)
    pix = ip.pixel
    N = len(pix)
    progress.info(f"{S}: {N} interest points in {ip.cell_w.size} cells of {st.cell} px")
    T_ref = templates_at(ref_img, pix, st.match.half)
    model_S = models[S]
    X, hit = ground_of_pixels(model_S, st.reference_channel, pix[:, 0].astype(float),
                              pix[:, 1].astype(float), surface)
    accepted = {}   # (T, c) -> [ok (N,), position (N,2), sigma (N,)]
    maps = {}       # (T, c) -> the reference -> target prediction map
    stats = {}
    done = first_job
    mine = [j for j in jobs if j[0] == S]
    for (S_, T, c) in mine:
        progress.check()
        progress.text(f"matching {S} -> {T}/{c} ({done + 1}/{len(jobs)})")
        t0 = time.time()
        tgt_img = _load(mission, T, c, images, st.smooth_px)
        model_T = models[T]
        steps = map_steps(mission, S, st)
        fmap = ChannelMap(model_S, st.reference_channel, model_T, c, surface, ref_img.shape, *steps)
        pl, ps = fmap(pix[:, 0].astype(float), pix[:, 1].astype(float))
        pos_pred = np.column_stack([pl, ps])
        Ht, Wt = tgt_img.shape
        inside = (np.isfinite(pos_pred).all(axis=1) & (pl >= m) & (pl <= Ht - 1 - m)
                  & (ps >= m) & (ps <= Wt - 1 - m) & hit)
        k = np.flatnonzero(inside)
        res_ok = np.zeros(N, bool)
        res_pos = np.full((N, 2), np.nan)
        res_sig = np.full(N, np.nan)
        reasons = np.zeros(10, int)
        if k.size:
            imap = ChannelMap(model_T, c, model_S, st.reference_channel, surface, tgt_img.shape,
                              *map_steps(mission, T, st))
            rad = search_radius(model_S, st.reference_channel, pix[k, 0].astype(float),
                                pix[k, 1].astype(float), model_T, c, surface, pos_pred[k],
                                boresight_sigma=bs, height_sigma=st.height_sigma_m,
                                minimum=st.min_radius_px)
            rad = np.minimum(rad, st.max_radius_px)
            # pass 1: strongest points, full radius
            order = np.argsort(-ip.w[k])[:st.coarse_points]
            r1 = match_batch(ref_img, pix[k[order]], tgt_img, fmap, 0.0, rad[order], st.match,
                             templates=T_ref[k[order]])
            b1, _ = back_match(ref_img, pix[k[order]], tgt_img, r1, imap, rad[order], st.match,
                               st.back_tol_px)
            good1 = order[b1]
            radius2 = rad.copy()
            corr = np.zeros((k.size, 2))
            if good1.size >= 5:
                d1 = r1.position[b1] - pos_pred[k[good1]]
                tree = cKDTree(pix[k[good1]].astype(float))
                nn = min(7, good1.size)
                _, idx = tree.query(pix[k].astype(float), k=nn)
                dn = d1[idx.reshape(k.size, nn)]                    # (M, nn, 2)
                corr = np.median(dn, axis=1)
                spread = 1.4826 * np.median(np.abs(dn - corr[:, None, :]), axis=1).max(axis=1)
                radius2 = np.minimum(rad, np.maximum(st.min_radius_px, 4.0 * spread + 2.0))
            r2 = match_batch(ref_img, pix[k], tgt_img, fmap, corr, radius2, st.match, templates=T_ref[k])
            b2, _ = back_match(ref_img, pix[k], tgt_img, r2, imap, radius2, st.match, st.back_tol_px)
            reasons += np.bincount(r2.reason, minlength=10)[:10]
            reasons[8] += int(np.sum(r2.ok & ~b2))
            okk = r2.ok & b2
            res_ok[k] = okk
            res_pos[k] = r2.position
            with np.errstate(invalid="ignore"):
                res_sig[k] = np.nanmax(np.where(np.isfinite(r2.sigma), r2.sigma, -1.0), axis=1)
        accepted[(T, c)] = [res_ok, res_pos, res_sig]
        maps[(T, c)] = fmap
        stats[f"{S}->{T}/{c}"] = {"predicted": int(k.size), "matched": int(res_ok.sum()),
                                  "rejected": {REASONS[i]: int(v) for i, v in enumerate(reasons) if v and i},
                                  "seconds": round(time.time() - t0, 2)}
        progress.info(f"{S} -> {T}/{c}: {int(res_ok.sum())} of {k.size} predicted points matched")
        done += 1
        progress.set(done / len(jobs))
    # closure between every pair of non-reference channels of one strip
    for T in strips:
        cs = [c for c in chans[T] if (T, c) in accepted]
        for i in range(len(cs)):
            for j in range(i + 1, len(cs)):
                a, b = accepted[(T, cs[i])], accepted[(T, cs[j])]
                both = a[0] & b[0]
                if not both.any():
                    continue
                progress.check()
                img_a = _load(mission, T, cs[i], images, st.smooth_px)
                img_b = _load(mission, T, cs[j], images, st.smooth_px)
                mab = ChannelMap(models[T], cs[i], models[T], cs[j], surface, img_a.shape,
                                 *map_steps(mission, T, st))
                passed, _ = closure(img_a, np.where(both[:, None], a[1], np.nan), img_b,
                                    np.where(both[:, None], b[1], np.nan), mab, st.match,
                                    st.closure_tol_px)
                fail = both & ~passed
                a[0] &= ~fail
                b[0] &= ~fail
                stats[f"{S}->{T}/{cs[i]}+{cs[j]}"] = {"closure_tested": int(both.sum()),
                                                      "closure_failed": int(fail.sum())}
    nray = 1 + sum(v[0].astype(int) for v in accepted.values()) if accepted else np.ones(N, int)
    if st.restart_tol_px is not None:
        # two rays: nothing else can check the match's along-track parallax
        for (T, c), v in accepted.items():
            two = np.flatnonzero(v[0] & (nray == 2))
            if not two.size:
                continue
            progress.check()
            t0 = time.time()
            passed, _ = restart(ref_img, pix[two], _load(mission, T, c, images, st.smooth_px), v[1][two],
                                maps[(T, c)], st.match, st.restart_tol_px, radius=st.min_radius_px)
            v[0][two[~passed]] = False
            nray[two[~passed]] -= 1
            stats[f"{S}->{T}/{c}"].update(restart_tested=int(two.size), restart_failed=int((~passed).sum()),
                                          restart_seconds=round(time.time() - t0, 2))
    return {"pix": pix, "ground": X, "accepted": accepted, "nray": nray, "cell": ip.cell, "cell_w": ip.cell_w,
            "stats": stats, "jobs": len(mine)}


class TieCollector:
    """The tie points of the reference strips, added one strip after the other in the
    order of the run (`match_strip`'s results): points numbered in that order, ids
    ``<id_prefix><first_id + n:06d>``, coverage per strip."""

    def __init__(self, st):
        self.st = st
        self.rows = []          # (point index, strip, channel, line, sample, sigma)
        self.ground, self.ref_strip, self.coverage, self.stats = [], [], {}, {}
        self.n_points = 0
        self.jobs_done = 0

    def add(self, S, part):
        st, pix, nray, accepted = self.st, part["pix"], part["nray"], part["accepted"]
        self.stats.update(part["stats"])
        self.jobs_done += part["jobs"]
        keep = np.flatnonzero(nray >= st.min_rays)
        for kk, i in enumerate(keep):
            pid = self.n_points + kk
            self.rows.append((pid, S, st.reference_channel, float(pix[i, 0]), float(pix[i, 1]), st.sigma_floor_px))
            for (T, c), v in accepted.items():
                if v[0][i]:
                    self.rows.append((pid, T, c, v[1][i, 0], v[1][i, 1], max(st.sigma_floor_px, float(v[2][i]))))
        self.ground.append(part["ground"][keep])
        self.ref_strip += [S] * keep.size
        self.n_points += keep.size
        cov = np.where(part["cell_w"] > 0, NOT_MATCHED, NO_TEXTURE).astype(np.uint8)
        if keep.size:
            cr, cc = part["cell"][keep, 0], part["cell"][keep, 1]
            cov[cr, cc] = np.maximum(cov[cr, cc], np.where(nray[keep] >= 3, MULTI_RAY, TWO_RAYS))
        self.coverage[S] = cov

    def result(self, models) -> TiePoints:
        st, n_points = self.st, self.n_points
        ids = np.array([f"{st.id_prefix}{st.first_id + i:06d}" for i in range(n_points)], object)
        if self.rows:
            r = list(zip(*self.rows))
            pidx = np.asarray(r[0], int)
            meas = Measurements(ids[pidx], np.array(r[1], object), np.array(r[2], object),
                                np.asarray(r[3], float), np.asarray(r[4], float), np.asarray(r[5], float),
                                np.full(len(pidx), "tie", object))
            rays = np.bincount(pidx, minlength=n_points)
        else:
            meas, rays = Measurements.empty(), np.zeros(0, int)
        g = np.concatenate(self.ground) if self.ground else np.zeros((0, 3))
        return TiePoints(meas, ids, g, rays, np.array(self.ref_strip, object), self.coverage, st.cell, self.stats,
                         models)


def free_id_start(mission, prefix="T"):
    """First number n such that ``<prefix><n:06d>`` and above clash with no id of the
    mission's ground points or measurements."""
    used = list(getattr(mission.ground_points, "ids", [])) + list(mission.measurements.ids)
    nums = [int(u[len(prefix):]) for u in map(str, used) if u.startswith(prefix) and u[len(prefix):].isdigit()]
    return max(nums, default=0) + 1


def run_tiepoints(mission_path, output_csv, gpkg=None, coverage_folder=None, dem=None, height=None,
                  settings: TiePointSettings | None = None, signalized=True, target_settings=None,
                  calibration=None, progress=None, trajectories=None, ins_grade="navigation",
                  report=None, scheduler=None):
    """The whole step behind ``threeline:tiepoints``: load the mission, find the tie
    points, detect the signalized points (``signalized``: the mission's ground points
    as approximate target coordinates), write measurements.csv (``source=tie`` and
    ``auto``), the GeoPackage layer, the coverage maps and (``report``) the summary
    as JSON. Returns the summary dict (counts, per-pair stats,
    ``prediction_boresight_deg`` per strip, targets).

    Without ``dem`` or ``height`` the prediction surface is interpolated from the
    ground points (`prediction_surface`); without ``target_settings.plate_size_m`` the
    plate size is estimated from the images (`targets.estimate_plate_size`).
    ``calibration``, ``trajectories``, ``ins_grade``: the orientation of the strips
    (`ins.orientation.strip_models`: a calibration.json or adjustment folder;
    threeline:mechanize's OUTPUT_FOLDER for strips given as raw IMU/GPS only, without
    it they are mechanized here with the ``ins_grade`` noise model).
    ``progress``: a :class:`..progress.Progress` or feedback: the mechanization, the
    matching and the target detection report into it and are canceled through it
    (:class:`..errors.Canceled`); the outputs are written only after the last check,
    each atomically, so a cancel leaves none of them.
    ``scheduler`` (SCHEDULER, else ``THREELINE_SCHEDULER``; :mod:`..executor`): the
    per-strip work on a Dask cluster (`tie_tasks.find_tie_points_on`: same tie points);
    none: in this process."""
    from ..io.atomic import atomic_folder
    from ..io.jsonfile import write_json
    from ..io.mission_io import load_mission
    from .output import coverage_summary, write_coverage, write_measurements_csv, write_tie_point_layer
    from .targets import TargetSettings, detect_targets
    progress = Progress.wrap(progress)
    mission = load_mission(mission_path)
    st = settings or TiePointSettings()
    if st.first_id == 1:
        st.first_id = free_id_start(mission, st.id_prefix)
    raw = [s for s in mission.strips if s.trajectory_path is None and s.imu_path and s.gps_path]
    p_mech, p_ties, p_targets = progress.split(1 if raw and not trajectories else 0, 85 if signalized else 100,
                                               15 if signalized else 0)
    models = strip_models(mission, calibration=calibration, trajectories=trajectories, ins_grade=ins_grade,
                          progress=p_mech)
    surface = prediction_surface(mission, dem=dem, height=height)
    if dem is not None and not isinstance(dem, Dem):
        warning = dem_datum_warning(dem, mission.ground_points, mission.crs, "DEM",
                                    "the predictions of the tie points and plates are off by that")
        if warning:
            progress.warning(warning)
    images = {}
    if scheduler_address(scheduler) is None:
        res = find_tie_points(mission, st, surface=surface, models=models, images=images, progress=p_ties)
    else:
        from .tie_tasks import TieSource, find_tie_points_on
        source = TieSource.of(mission.path, calibration, trajectories, ins_grade, dem, height)
        with open_executor(scheduler) as ex:
            p_ties.info(f"tie points: {len(mission.strip_names)} strips on {ex.name}")
            res = find_tie_points_on(ex, source, mission, st, models, surface, progress=p_ties)
    auto = None
    summary = {"tie_points": int(len(res.ids)), "observations": int(len(res.measurements)),
               "rays": {str(k): int(v) for k, v in enumerate(np.bincount(res.rays)) if v},
               "coverage": coverage_summary(res), "stats": res.stats,
               "prediction_boresight_deg": {k: np.degrees(m.boresight).tolist() for k, m in res.models.items()}}
    if signalized and len(mission.ground_points.ids):
        tst = target_settings or TargetSettings()
        if st.refine_boresight:
            tst.boresight_sigma_deg = st.refined_sigma_deg
        X = mission.mission_crs().crs_to_m(mission.ground_points.xyz)
        auto, found = detect_targets(res.models, lambda s, c: _load(mission, s, c, images), mission.ground_points.ids,
                                     X, tst, surface=surface, channels=st.channels, progress=p_targets)
        summary["targets_searched"] = len(found)
        summary["targets_found"] = int(len(auto))
        summary["plate_size_m"] = float(tst.plate_size_m)
        progress.info(f"signalized points: {len(auto)} of {len(found)} predicted plate images found "
                      f"(plates of {tst.plate_size_m:.2f} m)")
    progress.check()
    progress.text("writing the tie points")
    write_measurements_csv(output_csv, res.measurements, auto)
    summary["output"] = output_csv
    if gpkg:
        summary["gpkg"] = write_tie_point_layer(gpkg, res, mission)
    if coverage_folder:
        with atomic_folder(coverage_folder) as tmp:
            files = write_coverage(tmp, res)
        summary["coverage_files"] = {s: tuple(os.path.join(coverage_folder, os.path.basename(f)) for f in fs)
                                     for s, fs in files.items()}
    if report:
        write_json(report, summary)
    progress.set(1.0)
    return summary
