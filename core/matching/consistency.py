"""Consistency checks of matches (the rejection of weak and ambiguous matches -- low
NCC peak, high second/first peak ratio, low LSM correlation, imprecise LSM -- is done
by `matcher.match_batch`).

- Back-matching: the target window at the match (rounded to the pixel) is searched
  again in the reference image through the inverse prediction map (NCC over the same
  radius, then LSM); it must return to the reference point within ``tol`` px.
  One-sided matches (the reference patch resembles several target places, or the
  other way round) fail.
- Closure: with matches of one reference point in two channels a and b (forward and
  backward of a strip), the a-window is matched directly into b, started at the
  position implied by the two matches; the direct match must agree within ``tol`` px
  (the forward-nadir-backward triangle closes).
- Restart: a match is made again from its own solution (the prediction moved onto it:
  a new NCC window and a new resampling phase of the LSM window) and must come back
  within ``tol`` px. A well-determined LSM solution does not depend on its start; one
  whose window holds a displacement the LSM geometry cannot model (relief that the
  prediction surface misses, an along-track parallax error that two rays cannot
  reveal) lands elsewhere or fails; a wrong match whose search window now also
  holds the true place finds an ambiguous peak. Used for the tie points with two rays, which
  neither closure nor the intersection can check.
"""
from __future__ import annotations

import numpy as np

from .matcher import MatchSettings, match_batch


def _implied(map_ab, q, pos_a, pos_b):
    """Position in b of the a-pixels q given the pair (pos_a, pos_b): the map's
    increment from pos_a to q added to pos_b."""
    ql, qs = map_ab(q[:, 0], q[:, 1])
    pl, ps = map_ab(pos_a[:, 0], pos_a[:, 1])
    return pos_b + np.column_stack([ql - pl, qs - ps])


def back_match(ref_image, ref_pixels, target_image, result, inverse_map, radius,
               settings: MatchSettings, tol=0.3):
    """Bool (N,) where the back-match returns to the reference point within ``tol``
    px, and the distance (N,) px (NaN where it failed). ``inverse_map``: target ->
    reference prediction map. Only ``result.ok`` rows are tested."""
    N = len(ref_pixels)
    passed = np.zeros(N, bool)
    dist = np.full(N, np.nan)
    k = np.flatnonzero(result.ok)
    if not k.size:
        return passed, dist
    pos = result.position[k]
    q = np.round(pos)
    ref = np.asarray(ref_pixels, float)[k]
    expected = _implied(inverse_map, q, pos, ref)
    il, is_ = inverse_map(q[:, 0], q[:, 1])
    corr = expected - np.column_stack([il, is_])
    back = match_batch(target_image, q, ref_image, inverse_map, corr, np.asarray(radius, float)[k],
                       settings)
    d = np.hypot(*(back.position - expected).T)
    dist[k] = np.where(back.ok, d, np.nan)
    passed[k] = back.ok & (d <= tol)
    return passed, dist


def closure(image_a, pos_a, image_b, pos_b, map_ab, settings: MatchSettings, tol=0.5, radius=2.0):
    """Bool (N,) where matching channel a directly into channel b (through the
    prediction map a -> b) reproduces the pair of matches (pos_a, pos_b) of the same
    reference points within ``tol`` px; and the closure error (N,) px."""
    N = len(pos_a)
    passed = np.zeros(N, bool)
    err = np.full(N, np.nan)
    k = np.flatnonzero(np.isfinite(pos_a).all(axis=1) & np.isfinite(pos_b).all(axis=1))
    if not k.size:
        return passed, err
    qa = np.round(pos_a[k])
    expected = _implied(map_ab, qa, pos_a[k], pos_b[k])
    ml, ms = map_ab(qa[:, 0], qa[:, 1])
    corr = expected - np.column_stack([ml, ms])
    r = match_batch(image_a, qa, image_b, map_ab, corr, np.full(k.size, radius), settings)
    e = np.hypot(*(r.position - expected).T)
    err[k] = np.where(r.ok, e, np.nan)
    passed[k] = r.ok & (e <= tol)
    return passed, err


def restart(ref_image, ref_pixels, target_image, positions, cmap, settings: MatchSettings, tol=0.1, radius=3.0):
    """Bool (N,) where matching the reference pixels (N,2) again in ``target_image``,
    with the prediction ``cmap`` (reference -> target) corrected onto the accepted
    ``positions`` (N,2) and a search radius of ``radius`` px, returns within ``tol``
    px of them; and the distance (N,) px (NaN where the restart failed or the
    position is not finite)."""
    N = len(ref_pixels)
    passed = np.zeros(N, bool)
    dist = np.full(N, np.nan)
    pos = np.asarray(positions, float)
    k = np.flatnonzero(np.isfinite(pos).all(axis=1))
    if not k.size:
        return passed, dist
    p = np.asarray(ref_pixels, float)[k]
    ml, ms = cmap(p[:, 0], p[:, 1])
    corr = pos[k] - np.column_stack([ml, ms])
    r = match_batch(ref_image, p.astype(int), target_image, cmap, corr, np.full(k.size, radius), settings)
    d = np.hypot(*(r.position - pos[k]).T)
    dist[k] = np.where(r.ok, d, np.nan)
    passed[k] = r.ok & (d <= tol)
    return passed, dist
