"""Matching of a batch of reference points in one target image: NCC search in windows
resampled by the predicted geometry, then least-squares matching (LSM).

For reference point p (integer pixel of the reference image), the template is the
unresampled reference window at p. The target image is resampled in reference
geometry through the predicted map m (`prediction.ChannelMap`, the dense
reference -> target prediction) plus a correction d (the systematic error of the a
priori model estimated from other matches): window pixel x shows the target at
m(p + x) + d (cv2.remap, bicubic). The NCC peak offset o (reference px) starts LSM
with b(x) = m(p + o + x) + d, which estimates the remaining translation and affine
correction and the radiometry (`lsm.lsm_mapped`).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..parallel import thread_map
from .lsm import lsm_mapped
from .ncc import ncc_match
from .patches import crop, patch_grid


@dataclass
class MatchResult:
    """Per point: ``position`` (N,2) target (line, sample); ``sigma`` (N,2) LSM std
    (px); ``rho`` (N,) LSM correlation; ``peak``, ``ratio`` (N,) NCC peak and
    second/first ratio; ``ok`` (N,) passed every test; ``reason`` (N,) code of the
    first failed test (see REASONS)."""

    position: np.ndarray
    sigma: np.ndarray
    rho: np.ndarray
    peak: np.ndarray
    ratio: np.ndarray
    ok: np.ndarray
    reason: np.ndarray


REASONS = {0: "ok", 1: "no prediction", 2: "window outside image", 3: "weak NCC peak",
           4: "ambiguous NCC peak", 5: "LSM failed", 6: "LSM correlation low",
           7: "LSM imprecise", 8: "back-matching failed", 9: "closure failed"}


@dataclass
class MatchSettings:
    """Thresholds. ``half``: template half size (px); ``ncc_min``: minimum NCC peak;
    ``ratio_max``: maximum second/first NCC peak ratio; ``rho_min``: minimum LSM
    correlation; ``sigma_max``: maximum LSM position std (px); ``affine``: estimate
    the affine correction in LSM (else translation + radiometry only);
    ``max_shift_px``: largest LSM translation from the NCC start; ``lsm_tol_px``: LSM
    stops when its step is below this (5e-3 px: a tenth of the matching precision;
    1e-3 costs a third more time and loses points to the iteration limit);
    ``exact_windows``: LSM windows through the map's rigorous ``exact`` (the DEM's
    kinks), else through its interpolation; ``curvature``: estimate the second-order
    displacement along the parallax direction in LSM (`lsm.lsm_mapped`; the map's
    ``parallax_direction``), which removes the height bias of the affine fit where
    the terrain is curved inside the window relative to the prediction surface; None
    (the default): `tiepoints.find_tie_points` turns it on for a prediction surface
    that is not a DEM (ground points or a plane: the windows carry the relief), off
    with a DEM (the maps follow the relief and the three terms would only add noise:
    on the mini preset 0.085 instead of 0.070 px); ``curvature_chi2``: the terms are
    kept only where their test statistic exceeds this (chi-square, 3 degrees of
    freedom, 7.81 = 95 %), elsewhere the affine solution is used (None: always
    kept)."""

    half: int = 10
    ncc_min: float = 0.6
    ratio_max: float = 0.85
    rho_min: float = 0.75
    sigma_max: float = 0.25
    affine: bool = True
    max_shift_px: float = 1.5
    lsm_tol_px: float = 5e-3
    exact_windows: bool = True
    curvature: bool | None = None
    curvature_chi2: float | None = 7.81


def templates_at(image, pixels, half):
    """Reference windows (N, n, n) float32 at integer pixels (N,2); NaN where they do
    not fit in the image."""
    n = 2 * half + 1
    out = np.full((len(pixels), n, n), np.nan, np.float32)
    for i, p in enumerate(np.asarray(pixels)):
        w = crop(image, p, half)
        if w is not None:
            out[i] = w
    return out


def _remap(image, rows, cols):
    """Bicubic samples of ``image`` at (rows, cols) (cv2.remap) from the crop that holds
    them: OpenCV's remap takes at most 32767 rows (a DPA strip has 40000 lines), and the
    crop keeps the source small."""
    H, W = image.shape
    r0 = int(np.clip(np.floor(np.nanmin(rows)) - 2, 0, H - 1))
    r1 = int(np.clip(np.ceil(np.nanmax(rows)) + 3, r0 + 1, H))
    c0 = int(np.clip(np.floor(np.nanmin(cols)) - 2, 0, W - 1))
    c1 = int(np.clip(np.ceil(np.nanmax(cols)) + 3, c0 + 1, W))
    src = image[r0:r1, c0:c1]
    src = np.ascontiguousarray(src if src.dtype in (np.uint8, np.float32) else src.astype(np.float32))
    return cv2.remap(src, (cols - c0).astype(np.float32), (rows - r0).astype(np.float32), cv2.INTER_CUBIC,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(np.float32)


def match_batch(ref_image, ref_pixels, target_image, cmap, corrections, radius,
                settings: MatchSettings | None = None, templates=None, chunk=512):
    """Match reference points (integer pixels (N,2)) in ``target_image``.

    ``cmap``: callable (lines, samples) -> (target lines, samples), the predicted map
    (with an ``exact`` method for the LSM windows if it has one);
    ``corrections`` (N,2) px added to it; ``radius`` (N,) search radius px (NaN: skip).
    The LSM window's reference offsets stay integer (the NCC offset is rounded and
    its fraction starts the LSM translation). Points are matched ``chunk`` at a time,
    so the search windows and LSM arrays stay bounded however many points there are.
    """
    st = settings or MatchSettings()
    p = np.asarray(ref_pixels, float)
    N = len(p)
    h = st.half
    T = templates_at(ref_image, p.astype(int), h) if templates is None else templates
    corr = np.broadcast_to(np.asarray(corrections, float), (N, 2))
    radius = np.broadcast_to(np.asarray(radius, float), (N,))
    if N > chunk:
        # chunks in threads: the heavy numpy / OpenCV steps release the GIL
        parts = thread_map(lambda a: _match_chunk(p[a:a + chunk], target_image, cmap, corr[a:a + chunk],
                                                  radius[a:a + chunk], st, T[a:a + chunk]), range(0, N, chunk))
        return MatchResult(*(np.concatenate([getattr(r, f) for r in parts])
                             for f in ("position", "sigma", "rho", "peak", "ratio", "ok", "reason")))
    return _match_chunk(p, target_image, cmap, corr, radius, st, T)


def _match_chunk(p, target_image, cmap, corr, radius, st, T):
    """`match_batch` on one chunk of points (float pixels p (N,2), templates T)."""
    N = len(p)
    h = st.half
    H, W = target_image.shape
    peak = np.full(N, np.nan)
    ratio = np.full(N, np.nan)
    reason = np.zeros(N, np.int64)
    offset = np.full((N, 2), np.nan)
    R = np.where(np.isfinite(radius), np.ceil(np.asarray(radius, float)), -1).astype(int)
    reason[R < 0] = 1
    reason[(R >= 0) & ~np.isfinite(T).all(axis=(1, 2))] = 2
    for r in np.unique(R[reason == 0]):
        idx = np.flatnonzero((R == r) & (reason == 0))
        dl, ds = patch_grid(h + r)
        on_grid = getattr(cmap, "on_grid", None)
        if on_grid is not None:           # separable: the window is a tensor grid
            tl, ts = on_grid(p[idx, 0, None] + dl[:, 0], p[idx, 1, None] + ds[0])
        else:
            tl, ts = cmap(p[idx, 0, None, None] + dl, p[idx, 1, None, None] + ds)
        tl = tl + corr[idx, 0, None, None]
        ts = ts + corr[idx, 1, None, None]
        fin = np.isfinite(tl).all(axis=(1, 2)) & np.isfinite(ts).all(axis=(1, 2))
        tl0, ts0 = np.where(np.isfinite(tl), tl, -1.0), np.where(np.isfinite(ts), ts, -1.0)
        inside = (fin & (tl0.min(axis=(1, 2)) >= 1) & (tl0.max(axis=(1, 2)) <= H - 2)
                  & (ts0.min(axis=(1, 2)) >= 1) & (ts0.max(axis=(1, 2)) <= W - 2))
        for j, i in enumerate(idx):
            if not inside[j]:
                reason[i] = 2
                continue
            win = _remap(target_image, tl[j], ts[j])
            res = ncc_match(T[i], win)
            peak[i], ratio[i] = res.peak, res.ratio
            if not res.ok or res.peak < st.ncc_min:
                reason[i] = 3
            elif res.ratio > st.ratio_max:
                reason[i] = 4
            else:
                offset[i] = res.offset
    pos = np.full((N, 2), np.nan)
    sigma = np.full((N, 2), np.nan)
    rho = np.full(N, np.nan)
    k = np.flatnonzero(reason == 0)
    if k.size:
        dl, ds = patch_grid(h)
        io = np.round(offset[k])
        frac = offset[k] - io
        exact = getattr(cmap, "exact", cmap) if st.exact_windows else cmap
        br, bc = exact(p[k, 0, None, None] + io[:, 0, None, None] + dl,
                       p[k, 1, None, None] + io[:, 1, None, None] + ds)
        br = br + corr[k, 0, None, None]
        bc = bc + corr[k, 1, None, None]
        # fractional NCC offset mapped by the local geometry (centre differences)
        J = np.stack([np.stack([(br[:, h + 1, h] - br[:, h - 1, h]) / 2, (br[:, h, h + 1] - br[:, h, h - 1]) / 2], -1),
                      np.stack([(bc[:, h + 1, h] - bc[:, h - 1, h]) / 2, (bc[:, h, h + 1] - bc[:, h, h - 1]) / 2], -1)],
                     axis=1)
        shift0 = np.einsum("nij,nj->ni", J, frac)
        shift0 = np.where(np.isfinite(shift0), shift0, 0.0)
        e = None
        if st.curvature and hasattr(cmap, "parallax_direction"):
            e = cmap.parallax_direction(p[k, 0] + io[:, 0], p[k, 1] + io[:, 1])
            e = np.where(np.isfinite(e), e, [1.0, 0.0])
        res = lsm_mapped(T[k], target_image, br, bc, shift=shift0, affine=st.affine,
                         max_shift_px=st.max_shift_px, tol_px=st.lsm_tol_px, curvature=e)
        if e is not None and st.curvature_chi2 is not None:
            # model selection: the curvature terms cost precision; keep them where significant
            flat = ~(res.curvature_chi2 > st.curvature_chi2)
            if flat.any():
                f = np.flatnonzero(flat)
                ra = lsm_mapped(T[k[f]], target_image, br[f], bc[f], shift=shift0[f], affine=st.affine,
                                max_shift_px=st.max_shift_px, tol_px=st.lsm_tol_px)
                for name in ("position", "sigma", "rho", "ok"):
                    getattr(res, name)[f] = getattr(ra, name)
        pos[k] = res.position
        sigma[k] = res.sigma
        rho[k] = res.rho
        fail = ~res.ok
        reason[k[fail]] = 5
        reason[k[~fail & (res.rho < st.rho_min)]] = 6
        worst = np.where(np.isfinite(res.sigma), res.sigma, np.inf).max(axis=1)
        reason[k[~fail & (res.rho >= st.rho_min) & (worst > st.sigma_max)]] = 7
    return MatchResult(pos, sigma, rho, peak, ratio, reason == 0, reason)
