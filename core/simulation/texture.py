"""Ground texture of the simulated scene: a mosaic of real aerial photos in the m frame.

The photos (CC0 near-infrared drone images of farm fields, the shipped ``data/texture/``)
are read once; their NIR band (the first band of the false-colour JPEGs) is taken as
ground reflectance ``rho = brightness + contrast (photo - mean) / 255`` (stored as 8 bit).
The photos are laid out into one *super tile* (a grid of photos in shifted orders and
flip variants, :func:`_super_tile`) and the super tile repeats over the plane by
mirroring (period 2 W x 2 H), so the texture is continuous at the super tile's
borders; the joins between different photos are edges, like field boundaries. The
super tile is rotated by ``rotation_deg`` (counter-clockwise from m-east) and scaled to
``resolution_m`` per photo pixel, about ``offset_m`` (the m-frame E, N of the super
tile's origin).

Sampling is bilinear (OpenCV ``remap``) at m-frame (E, N) positions, which is the
ground-fixed parameterization used by the renderer and the truth ortho: a texture
point keeps its (E, N) whatever the terrain height under it (the texture is draped
vertically in m onto the terrain).
"""
from __future__ import annotations

import functools
import os

import cv2
import numpy as np
from osgeo import gdal

gdal.UseExceptions()


def read_photo_band(path, band=1):
    """One band of a photo as float32 (rows, cols), values 0..255."""
    try:
        ds = gdal.Open(os.fspath(path))
    except RuntimeError as exc:
        raise ValueError(f"{path}: cannot open texture photo: {exc}") from None
    if band > ds.RasterCount:
        raise ValueError(f"{path}: has {ds.RasterCount} band(s), band {band} requested")
    return ds.GetRasterBand(band).ReadAsArray().astype(np.float32)


class TextureMosaic:
    """Ground reflectance rho(E, N) in [0, 1] from a mosaic of photos (see module doc).

    ``photo_paths``: the photos (all the same height; cropped to the smallest);
    ``resolution_m``: ground size of one photo pixel (m); ``rotation_deg``: rotation of
    the photo axes against m-east (counter-clockwise); ``offset_m``: (E, N) of the
    mosaic origin; ``contrast``: factor on deviations from the mean reflectance;
    ``brightness``: the mean reflectance after scaling; ``band``: photo band (1 = NIR).
    """

    def __init__(self, photo_paths, resolution_m, rotation_deg=30.0, offset_m=(0.0, 0.0), contrast=0.8,
                 brightness=0.42, band=1):
        if not photo_paths:
            raise ValueError("the texture needs at least one photo")
        if not resolution_m > 0:
            raise ValueError(f"texture resolution must be positive, got {resolution_m}")
        self.photo_paths = [os.path.abspath(os.fspath(p)) for p in photo_paths]
        self.tile = _super_tile(tuple(self.photo_paths), int(band), float(contrast), float(brightness))
        self.height_px, self.width_px = self.tile.shape
        self.resolution_m = float(resolution_m)
        self.rotation_deg = float(rotation_deg)
        self.offset_m = (float(offset_m[0]), float(offset_m[1]))
        self.contrast, self.brightness, self.band = float(contrast), float(brightness), int(band)
        a = np.radians(self.rotation_deg)
        self._c, self._s = np.cos(a), np.sin(a)

    def describe(self) -> dict:
        """Parameters and data sources (for simulation.json)."""
        return {"photos": self.photo_paths, "band": self.band, "resolution_m": self.resolution_m,
                "rotation_deg": self.rotation_deg, "offset_m": list(self.offset_m),
                "contrast": self.contrast, "brightness": self.brightness,
                "super_tile_px": [self.width_px, self.height_px],
                "layout": "grid of photos x 4 rows, row r: photo order shifted by r, flip variant "
                          "(none, lr, ud, both) r + k; repeated over the plane by mirroring"}

    def pixel_coordinates(self, e, n):
        """Fractional (col, row) in the super tile of m-frame (E, N), folded into the
        tile by mirror repetition; float32 arrays for ``cv2.remap``."""
        de = np.asarray(e, float) - self.offset_m[0]
        dn = np.asarray(n, float) - self.offset_m[1]
        u = (self._c * de + self._s * dn) / self.resolution_m
        v = (self._s * de - self._c * dn) / self.resolution_m    # rows grow "south" of the rotated axis
        return _fold(u, self.width_px).astype(np.float32), _fold(v, self.height_px).astype(np.float32)

    def sample(self, e, n, chunk=65536):
        """Reflectance (float32, shape of ``e``) at m-frame (E, N), bilinear (OpenCV
        remap: sub-pixel positions to 1/32 of a texture pixel). Processed in chunks
        that stay in the CPU cache."""
        e = np.asarray(e, float)
        ef, nf = e.ravel(), np.broadcast_to(np.asarray(n, float), e.shape).ravel()
        out = np.empty(ef.size, np.uint8)
        w = 16384       # remap maps: 2-D, at most 32767 columns
        for a in range(0, ef.size, chunk):
            b = min(ef.size, a + chunk)
            col, row = self.pixel_coordinates(ef[a:b], nf[a:b])
            m = (b - a) // w * w
            if m:
                out[a:a + m] = cv2.remap(self.tile, col[:m].reshape(-1, w), row[:m].reshape(-1, w),
                                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT).ravel()
            if m < b - a:
                out[a + m:b] = cv2.remap(self.tile, col[m:, None], row[m:, None], cv2.INTER_LINEAR,
                                         borderMode=cv2.BORDER_REFLECT).ravel()
        return (out.reshape(e.shape) * np.float32(1.0 / 255.0)).astype(np.float32)


_VARIANTS = (lambda a: a, lambda a: a[:, ::-1], lambda a: a[::-1], lambda a: a[::-1, ::-1])


@functools.lru_cache(maxsize=2)
def _super_tile(paths, band, contrast, brightness):
    """The reflectance super tile as uint8 (255 = reflectance 1), cached per process:
    a grid of len(paths) columns x 4 rows of the photos (cropped to a common size),
    row r shifting the photo order by r and using the r-th of four flip variants
    (none, left-right, up-down, both) in turn, so 12 distinct tiles before repetition."""
    photos = [read_photo_band(p, band) for p in paths]
    h = min(p.shape[0] for p in photos)
    w = min(p.shape[1] for p in photos)
    mean = float(np.mean([p[:h, :w].mean(dtype=np.float64) for p in photos]))
    # reflectance as 8 bit, photo by photo (keeps the peak memory near the tile's size)
    photos = [np.clip(np.rint((p[:h, :w] - mean) * contrast + 255.0 * brightness), 0, 255).astype(np.uint8)
              for p in photos]
    n = len(photos)
    out = np.empty((4 * h, n * w), np.uint8)
    for r in range(4):
        for k in range(n):
            out[r * h:(r + 1) * h, k * w:(k + 1) * w] = _VARIANTS[(r + k) % 4](photos[(r + k) % n])
    out.setflags(write=False)
    return out


def _fold(x, size):
    """Mirror repetition of pixel coordinate x (pixel centres at 0..size-1) into
    [-0.5, size - 0.5]: period 2 size, reflection about the outer pixel edges."""
    p = np.mod(x + 0.5, 2.0 * size)
    return np.where(p < size, p, 2.0 * size - p) - 0.5
