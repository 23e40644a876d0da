"""Synthetic band-limited images for the matching tests.

A crop of the real low-contrast NIR texture (the shipped data/texture) is blurred
with a Gaussian PSF in the Fourier domain (periodic), which makes it an exact
trigonometric polynomial: it can be sampled at any real coordinates without
interpolation error, so warped and shifted images are known analytically.
"""
from __future__ import annotations

import glob
import os

import cv2
import numpy as np

from threeline.core.simulation.presets import DATA_DIR

TEXTURE_DIR = os.path.join(DATA_DIR, "texture")


def texture_files():
    return sorted(glob.glob(os.path.join(TEXTURE_DIR, "*.jpg")))


def load_texture(index=0, scale=1.0):
    files = texture_files()
    assert files, f"the shipped texture photos are missing from {TEXTURE_DIR}"
    img = cv2.imread(files[index], cv2.IMREAD_GRAYSCALE)
    if scale != 1.0:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return img.astype(float)


class BandLimited:
    """Periodic trigonometric interpolant of a tile blurred by a Gaussian PSF (sigma px)."""

    def __init__(self, tile, psf_sigma=0.8):
        tile = np.asarray(tile, float)
        self.shape = tile.shape
        N, M = tile.shape
        self.kr = np.fft.fftfreq(N) * N
        self.kc = np.fft.fftfreq(M) * M
        F = np.fft.fft2(tile)
        g = np.exp(-2 * np.pi ** 2 * psf_sigma ** 2 * ((self.kr[:, None] / N) ** 2 + (self.kc[None, :] / M) ** 2))
        self.F = F * g / (N * M)

    def grid(self):
        return np.real(np.fft.ifft2(self.F * self.F.size))

    def sample(self, rows, cols, chunk=4096):
        rows, cols = np.broadcast_arrays(np.asarray(rows, float), np.asarray(cols, float))
        shp = rows.shape
        r, c = rows.ravel(), cols.ravel()
        N, M = self.shape
        out = np.empty(r.size)
        for a in range(0, r.size, chunk):
            Er = np.exp(2j * np.pi * np.outer(r[a:a + chunk], self.kr) / N)
            Ec = np.exp(2j * np.pi * np.outer(c[a:a + chunk], self.kc) / M)
            out[a:a + chunk] = np.real(((Er @ self.F) * Ec).sum(axis=1))
        return out.reshape(shp)


def warped_pair(rng, tile_size=96, half=30, affine=None, shift=(0.0, 0.0), noise=0.0,
                psf_sigma=0.8, texture=None, gain=1.0, offset=0.0):
    """(reference image, target image, truth) on one random texture tile.

    The target is ``g2(c + A x) = g1(x)`` i.e. the reference content at reference
    offset x appears at target position c_t + A x, with c_t = centre + shift.
    Returns ref (2h+1)^2 window, tgt (2h+1)^2 window, and a dict with the exact
    target position of the reference centre.
    """
    tex = load_texture() if texture is None else texture
    r0 = rng.integers(0, tex.shape[0] - tile_size)
    c0 = rng.integers(0, tex.shape[1] - tile_size)
    bl = BandLimited(tex[r0:r0 + tile_size, c0:c0 + tile_size], psf_sigma)
    n = 2 * half + 1
    ctr = tile_size / 2.0
    A = np.eye(2) if affine is None else np.asarray(affine, float)
    o = np.arange(n) - half
    L, S = np.meshgrid(o, o, indexing="ij")
    ref = bl.sample(ctr + L, ctr + S)
    # target pixel y shows the reference content at x = A^-1 (y - c_t)
    ct = np.array([half, half], float) + np.asarray(shift, float)
    Ai = np.linalg.inv(A)
    dy = np.stack([L + half - ct[0], S + half - ct[1]], axis=-1)
    x = dy @ Ai.T
    tgt = offset + gain * bl.sample(ctr + x[..., 0], ctr + x[..., 1])
    if noise:
        ref = ref + rng.normal(0, noise, ref.shape)
        tgt = tgt + rng.normal(0, noise, tgt.shape)
    return ref, tgt, {"target_centre": ct, "affine": A}


def render_strip(model, channel, surface, texture, texture_gsd_m, origin_en=(0.0, 0.0), noise=0.0,
                 rng=None, blur_px=1.0, chunk_lines=200):
    """uint8 image (n_lines, detectors) of ``channel``: each pixel's ray cast on
    ``surface``, the ground texture (``texture`` array, ``texture_gsd_m`` m per texture
    pixel, centred at ``origin_en``) sampled bicubically at the hit (point sampling of
    a texture pre-blurred by ``blur_px`` texture px). Pure geometry: the image
    position of a ground feature is exactly its projection by ``model``."""
    from threeline.core.geometry.projection import image_to_ground
    tex = cv2.GaussianBlur(np.asarray(texture, np.float32), (0, 0), blur_px) if blur_px else \
        np.asarray(texture, np.float32)
    H, W = model.n_lines, model.camera.channel(channel).detectors
    out = np.zeros((H, W), np.float32)
    s = np.arange(W, dtype=float)
    for a in range(0, H, chunk_lines):
        ln = np.arange(a, min(H, a + chunk_lines), dtype=float)
        L, S = np.meshgrid(ln, s, indexing="ij")
        X, ok = image_to_ground(model, channel, L.ravel(), S.ravel(), surface)
        col = ((X[:, 0] - origin_en[0]) / texture_gsd_m + tex.shape[1] / 2).reshape(L.shape)
        row = ((origin_en[1] - X[:, 1]) / texture_gsd_m + tex.shape[0] / 2).reshape(L.shape)
        out[a:a + ln.size] = cv2.remap(tex, col.astype(np.float32), row.astype(np.float32),
                                       cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    if noise:
        out = out + (rng or np.random.default_rng(0)).normal(0, noise, out.shape)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def write_rendered_mission(folder, noise=0.0, boresight_error_deg=(0.2, -0.15, 0.25), n_lines=500,
                           pitch_amp_deg=0.25, flat_field=None, seed=5, plates=None, plate_size_m=9.0):
    """A one-strip mission (geometry_fixtures camera and turbulent flight, ground the
    plane U = 1200 m) with images rendered by `render_strip` from the real texture,
    written with core.io.mission_io.write_mission. The strip.json boresight is the
    truth plus ``boresight_error_deg`` (the a priori error). ``flat_field``:
    (E0, E1) m-frame east range where the texture is replaced by a constant (a
    featureless field). Returns (mission.json path, truth model, surface)."""
    from geometry_fixtures import ORIGIN, make_model
    from threeline.core.io.ground_points_io import GroundPoints
    from threeline.core.io.mission_io import StripData, write_mission
    from threeline.core.geometry.terrain import HorizontalPlane
    from threeline.core.geodesy.crs import MissionCrs
    from threeline.core.geodesy.local_frame import LocalFrame
    truth = make_model(turbulent=True, n_lines=n_lines, pitch_amp_deg=pitch_amp_deg, correction=False)
    surface = HorizontalPlane(1200.0)
    tex = load_texture(0)
    if flat_field is not None:
        # texture columns of the east range (texture centred on E = 0, 1.5 m per px)
        c0 = int(flat_field[0] / 1.5 + tex.shape[1] / 2)
        c1 = int(flat_field[1] / 1.5 + tex.shape[1] / 2)
        tex = tex.copy()
        tex[:, c0:c1] = tex.mean()
    if plates is not None:
        # white squares painted into the ground texture (1.5 m per texture px, E right,
        # N up, centred on E = N = 0); 4x supersampled edges
        tex = tex.copy()
        H, W = tex.shape
        for e, n in plates:
            c0, r0 = e / 1.5 + W / 2, -n / 1.5 + H / 2
            half = plate_size_m / 1.5 / 2
            rr = np.arange(int(r0 - half) - 2, int(r0 + half) + 3)
            cc = np.arange(int(c0 - half) - 2, int(c0 + half) + 3)
            o = (np.arange(4) + 0.5) / 4 - 0.5
            R = rr[:, None, None, None] + o[None, None, :, None]
            C = cc[None, :, None, None] + o[None, None, None, :]
            cover = ((np.abs(R - r0) <= half) & (np.abs(C - c0) <= half)).mean(axis=(2, 3))
            tex[np.ix_(rr, cc)] = tex[np.ix_(rr, cc)] * (1 - cover) + 245.0 * cover
    rng = np.random.default_rng(seed)
    blur = 0.0 if plates is not None else 1.0
    images = {c: render_strip(truth, c, surface, tex, 1.5, noise=noise, rng=rng, blur_px=blur)
              for c in ("forward", "nadir", "backward")}
    frame = LocalFrame(*ORIGIN)
    crs = MissionCrs("EPSG:32611", frame)
    X, ok = surface.intersect(*truth.rays_m("nadir", np.array([100.0, 250.0, 400.0, 250.0]),
                                              np.array([200.0, 500.0, 800.0, 100.0])))
    xyz = crs.m_to_crs(X)
    gp = GroundPoints(np.array(["G1", "G2", "G3", "G4"], object), xyz, np.full((4, 3), 0.05),
                      np.array(["control", "check", "check", "control"], object))
    strip = StripData("strip01", images, truth.line_times, trajectory=truth.interpolator.trajectory,
                      lever_arm_camera=truth.lever_arm_camera, lever_arm_gps=truth.lever_arm_gps,
                      boresight=truth.boresight + np.radians(boresight_error_deg))
    path = write_mission(folder, crs="EPSG:32611", camera=truth.camera, strips=[strip], ground_points=gp,
                         origin=ORIGIN)
    return path, truth, surface
