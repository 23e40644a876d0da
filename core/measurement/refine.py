"""Sub-pixel refinement of an operator's click (the measurement dock's refine key).

* Signalized points (`refine_target`): the plate near the click is found and centred
  as in the automatic target measurement (`matching.targets`, paper section 3.2):
  NCC of the synthetic plate within the pick radius, the intensity-weighted centroid
  of the upper half of its contrast, and, when the point's ground coordinates are
  known, LSM of the plate rendered with the sensor model (`fit_rendered_plate`),
  which follows the attitude changes between the plate's scan lines.
* Any point measured in another channel (`refine_lsm`): least-squares matching
  (`matching.lsm.lsm_mapped`) of a patch of the measured channel, mapped pixel by
  pixel into this channel through the surface and the sensor model
  (image_to_ground -> ground_to_image), so that LSM only estimates the residual
  shift, affinity and radiometry.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.projection import OK, ground_to_image, image_to_ground
from ..geometry.terrain import HorizontalPlane
from ..matching.lsm import lsm_mapped
from ..matching.patches import bicubic, patch_grid
from ..matching.targets import TargetSettings, centroid_plate, fit_rendered_plate, ground_jacobian


@dataclass
class Refined:
    """``position`` (line, sample) px; ``sigma`` (2,) px; ``ok``; ``method``
    ("centroid", "model" or "lsm"); ``info``: the matcher's figures."""

    position: np.ndarray
    sigma: np.ndarray
    ok: bool
    method: str
    info: dict


def _failed(method, info=None):
    return Refined(np.full(2, np.nan), np.full(2, np.nan), False, method, info or {})


def refine_target(image, model, channel, click, surface, plate_size_m, radius_px=3.0, X_m=None,
                  settings: TargetSettings | None = None) -> Refined:
    """Centre of the plate nearest ``click`` (line, sample) within ``radius_px``.

    ``surface``: where the click's ground point is taken for the plate's shape (the
    local map ground -> image); ``plate_size_m``: side of the square plate; ``X_m``
    (3,) m: the point's ground coordinates when known (control, check): then the
    rendered plate's LSM gives the centre, else the centroid.
    """
    click = np.asarray(click, float)
    st = TargetSettings(**{**(settings or TargetSettings()).__dict__, "plate_size_m": float(plate_size_m)})
    if X_m is not None:
        X = np.asarray(X_m, float)[None]
    else:
        X, ok = image_to_ground(model, channel, [click[0]], [click[1]], surface)
        if not ok[0]:
            return _failed("centroid", {"reason": "the click's ray misses the surface"})
    J = ground_jacobian(model, channel, X, np.array([click[0]]))[0]
    pos, sig, ok, info = centroid_plate(image, click, J, radius_px, st, compare_lsm=False)
    if not ok:
        return Refined(pos, sig, False, "centroid", info)
    if X_m is None:
        return Refined(pos, sig, True, "centroid", info)
    pl, ps, fl = ground_to_image(model, channel, X, line_guess=np.array([pos[0]]), search=False)
    if fl[0] != OK:
        return Refined(pos, sig, True, "centroid", info)
    pred = np.array([pl[0], ps[0]])
    pos2, sig2, ok2 = fit_rendered_plate(image, model, channel, X[0], pred, pos, J, st, HorizontalPlane(X[0, 2]))
    if ok2 and np.hypot(*(pos2 - pos)) <= 1.0 and np.nanmax(sig2) <= st.sigma_max:
        return Refined(pos2, sig2, True, "model", {**info, "centroid": pos})
    return Refined(pos, sig, True, "centroid", info)


def refine_lsm(ref_image, ref_model, ref_channel, ref_pos, image, model, channel, approx, surface,
               half=7, max_shift_px=3.0) -> Refined:
    """LSM of the patch around ``ref_pos`` (line, sample) in ``ref_channel`` (image
    ``ref_image``) in ``channel`` of ``image``, started at ``approx`` (line, sample).
    Both channels may belong to different strips (``ref_model``, ``model``)."""
    ref_pos, approx = np.asarray(ref_pos, float), np.asarray(approx, float)
    dl, ds = patch_grid(half)
    rl, rs = ref_pos[0] + dl.ravel(), ref_pos[1] + ds.ravel()
    tmpl = bicubic(np.asarray(ref_image, float), rl, rs)
    if not np.isfinite(tmpl).all():
        return _failed("lsm", {"reason": "the reference patch leaves the image"})
    X, ok = image_to_ground(ref_model, ref_channel, rl, rs, surface)
    if not ok.all():
        return _failed("lsm", {"reason": "the reference patch does not reach the surface"})
    l, s, fl = ground_to_image(model, channel, X, line_guess=np.full(len(X), approx[0]), search=False)
    if np.any(~np.isfinite(l)) or np.any(~np.isfinite(s)):
        return _failed("lsm", {"reason": "the patch does not map into the channel"})
    c = (2 * half + 1) ** 2 // 2
    shift = approx - np.array([l[c], s[c]])
    n = 2 * half + 1
    res = lsm_mapped(tmpl.reshape(1, n, n), image, l.reshape(1, n, n), s.reshape(1, n, n), shift=shift[None],
                     affine=True, max_shift_px=max_shift_px)
    return Refined(res.position[0], res.sigma[0], bool(res.ok[0]), "lsm",
                   {"rho": float(res.rho[0]), "iterations": int(res.iterations[0])})
