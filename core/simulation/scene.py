"""The simulated scene: terrain placement, radiance, ground points, truth rasters.

Terrain. The real DEM (SRTM, the shipped ``data/dem/bigtujunga.tif``, EPSG:32611) stays at
its own horizontal position; its heights are taken as ellipsoidal after the transform

    h = base_height_m + relief_scale * (h_dem - h_ref)

with h_ref the mean DEM height inside the mission area (recorded in simulation.json).
The mission CRS is the DEM's CRS. The *truth surface* is the
:class:`~threeline.core.geometry.terrain.TerrainSurface` built from that DEM on a grid of the
m frame (bilinear between its nodes): rays are cast against it, ground points lie on
it, and ``truth/dem.tif`` holds its heights at the nodes of a grid of the mission CRS.

Radiance. Ground reflectance is the photo mosaic (:mod:`.texture`) with the plates of
:mod:`.targets` painted on it, both functions of m-frame (E, N). Images see it through
Lambertian shading by a sun at ``sun_azimuth_deg``/``sun_elevation_deg`` with an
``ambient`` share (normalized to 1 on level ground), which makes the relief visible;
``truth/ortho.tif`` holds the reflectance itself (no shading).
"""
from __future__ import annotations

import os

import numpy as np
from osgeo import gdal

from ..errors import InputError
from ..geodesy.crs import MissionCrs
from ..geometry.terrain import Dem, TerrainSurface
from ..progress import Progress

gdal.UseExceptions()


# ----------------------------------------------------------------------------- terrain
def dem_placement(dem_path):
    """(crs, centre_xy) of a mission flown over a user's DEM: the DEM's own CRS
    ("EPSG:<code>" where GDAL identifies one, else its WKT) and the centre of its
    extent in that CRS (m). The DEM must be a GDAL raster with a projected CRS in
    metres (its heights are taken as ellipsoidal, docs/formats.md section 1);
    an :class:`~threeline.core.errors.InputError` names the file and the problem."""
    path = os.fspath(dem_path)
    if not os.path.isfile(path):
        raise InputError(f"DEM {path}: no such file")
    try:
        ds = gdal.Open(path)
    except RuntimeError as exc:
        raise InputError(f"DEM {path}: GDAL cannot read it as a raster ({exc})") from None
    wkt = ds.GetProjection()
    if not wkt:
        raise InputError(f"DEM {path}: the raster has no CRS; assign its projected CRS (e.g. UTM) first")
    from osgeo import osr
    srs = osr.SpatialReference(wkt=wkt)
    if not srs.IsProjected() or abs(srs.GetLinearUnits() - 1.0) > 1e-9:
        raise InputError(f"DEM {path}: its CRS must be projected with metre units (got "
                         f"{srs.GetName() or 'an unnamed CRS'}); reproject it, e.g. to UTM")
    gt = ds.GetGeoTransform()
    if gt[2] or gt[4]:
        raise InputError(f"DEM {path}: rotated geotransforms are not supported; warp it north-up first")
    srs.AutoIdentifyEPSG()
    code = srs.GetAuthorityCode(None) if srs.GetAuthorityName(None) == "EPSG" else None
    crs = f"EPSG:{code}" if code else srs.ExportToWkt()
    centre = [gt[0] + 0.5 * ds.RasterXSize * gt[1], gt[3] + 0.5 * ds.RasterYSize * gt[5]]
    return crs, [float(v) for v in centre]


def place_terrain(dem_path, frame, bounds_m, base_height_m, relief_scale=1.0, spacing_m=None):
    """(Dem as used, TerrainSurface in m over ``bounds_m``, info dict).

    ``bounds_m`` = (emin, nmin, emax, nmax) in the m frame of ``frame``; the reference
    height h_ref is the mean of the DEM nodes inside the CRS box that covers the bounds.
    """
    src = Dem.open(dem_path)
    crs = MissionCrs(src.crs_wkt, frame)
    emin, nmin, emax, nmax = bounds_m
    corners = np.array([[emin, nmin, 0], [emax, nmin, 0], [emin, nmax, 0], [emax, nmax, 0]], float)
    cx = crs.m_to_crs(corners)
    xs, ys = src.node_coordinates()
    inx = (xs >= cx[:, 0].min()) & (xs <= cx[:, 0].max())
    iny = (ys >= cx[:, 1].min()) & (ys <= cx[:, 1].max())
    if inx.sum() < 2 or iny.sum() < 2:
        raise ValueError(f"mission area {bounds_m} (m) lies outside the DEM {dem_path}")
    window = src.array[np.ix_(iny, inx)]
    if np.isnan(window).any():
        raise ValueError(f"the DEM {dem_path} has nodata inside the mission area")
    gx0, gx1 = xs[0] - 0.5 * src.geotransform[1], xs[-1] + 0.5 * src.geotransform[1]
    gy0, gy1 = ys[-1] + 0.5 * src.geotransform[5], ys[0] - 0.5 * src.geotransform[5]
    if cx[:, 0].min() < gx0 + 60 or cx[:, 0].max() > gx1 - 60 or cx[:, 1].min() < gy0 + 60 or cx[:, 1].max() > gy1 - 60:
        raise ValueError(f"mission area (CRS x {cx[:, 0].min():.0f}..{cx[:, 0].max():.0f}, y "
                         f"{cx[:, 1].min():.0f}..{cx[:, 1].max():.0f}) reaches beyond the DEM {dem_path} "
                         f"({gx0:.0f}..{gx1:.0f}, {gy0:.0f}..{gy1:.0f}); move the centre or shorten the strips")
    h_ref = float(window.mean())
    arr = base_height_m + relief_scale * (src.array - h_ref)
    dem = Dem(arr, src.geotransform, src.crs_wkt, path=src.path)
    surface = TerrainSurface(dem, frame, spacing=spacing_m, bounds_m=bounds_m)
    info = {"dem": os.path.abspath(os.fspath(dem_path)),
            "dem_crs": "EPSG:32611" if "32611" in src.crs_wkt else src.crs_wkt,
            "transform": "h = base_height_m + relief_scale * (h_dem - h_ref), heights taken as ellipsoidal",
            "base_height_m": float(base_height_m), "relief_scale": float(relief_scale), "h_ref_m": h_ref,
            "surface_spacing_m": surface.spacing, "surface_bounds_m": [float(v) for v in bounds_m],
            "height_range_m": [surface.u_min, surface.u_max]}
    return dem, surface, info


def height_gradient(surface, e, n):
    """Bilinear height U and its gradient (dU/dE, dU/dN) of a TerrainSurface at m-frame
    (E, N) (NaN outside the grid)."""
    grid, sp = surface.grid, surface.spacing
    col = (np.asarray(e, float) - surface.e0) / sp
    row = (np.asarray(n, float) - surface.n0) / sp
    nr, nc = grid.shape
    ok = (row >= 0) & (row <= nr - 1) & (col >= 0) & (col <= nc - 1)
    r = np.where(ok, row, 0.0)
    c = np.where(ok, col, 0.0)
    r0 = np.minimum(r.astype(np.int64), nr - 2)
    c0 = np.minimum(c.astype(np.int64), nc - 2)
    fr, fc = r - r0, c - c0
    z00, z01 = grid[r0, c0], grid[r0, c0 + 1]
    z10, z11 = grid[r0 + 1, c0], grid[r0 + 1, c0 + 1]
    a = z01 - z00
    b = z10 - z00
    d = z00 - z01 - z10 + z11
    u = z00 + a * fc + b * fr + d * fr * fc
    ge = (a + d * fr) / sp
    gn = (b + d * fc) / sp
    nan = np.where(ok, 0.0, np.nan)
    return u + nan, ge + nan, gn + nan


# ----------------------------------------------------------------------------- radiance
class Radiance:
    """Ground reflectance (texture + plates) and its Lambertian illumination."""

    def __init__(self, texture, targets, sun_azimuth_deg=135.0, sun_elevation_deg=45.0, ambient=0.5):
        self.texture = texture
        self.targets = targets
        az, el = np.radians(sun_azimuth_deg), np.radians(sun_elevation_deg)
        self.sun = np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])
        self.ambient = float(ambient)
        self.sun_azimuth_deg, self.sun_elevation_deg = float(sun_azimuth_deg), float(sun_elevation_deg)
        self._flat = self.ambient + (1.0 - self.ambient) * self.sun[2]

    def reflectance(self, e, n, candidates=None):
        """Reflectance (float32) at m-frame (E, N); 0 where E or N is NaN.
        ``candidates``: optional bool mask outside of which no plate can lie
        (:meth:`TargetField.candidates`), to paint plates only there."""
        e, n = np.asarray(e, float), np.asarray(n, float)
        bad = ~(np.isfinite(e) & np.isfinite(n))
        if bad.any():
            e, n = np.where(bad, 0.0, e), np.where(bad, 0.0, n)
        rho = self.texture.sample(e, n)
        if self.targets is not None:
            if candidates is None:
                self.targets.paint(e, n, rho)
            elif candidates.any():
                sub = rho[candidates]
                self.targets.paint(e[candidates], n[candidates], sub)
                rho[candidates] = sub
        if bad.any():
            rho[bad] = 0.0
        return rho

    def shading(self, ge, gn):
        """Illumination factor (1 on level ground) of terrain with gradient (ge, gn)."""
        nz = 1.0 / np.sqrt(1.0 + ge * ge + gn * gn)
        cosi = (-ge * self.sun[0] - gn * self.sun[1] + self.sun[2]) * nz
        s = (self.ambient + (1.0 - self.ambient) * np.maximum(cosi, 0.0)) / self._flat
        return np.where(np.isfinite(s), s, 1.0).astype(np.float32)

    def shading_at(self, surface, e, n):
        """Illumination factor at m-frame (E, N) of ``surface``: :meth:`shading` of the
        node gradients (central differences), interpolated bilinearly (smooth shading)."""
        if getattr(self, "_shade_surface", None) is not surface:
            gn, ge = np.gradient(surface.grid, surface.spacing)
            self._shade_grid = self.shading(ge, gn).astype(np.float32)
            self._shade_surface = surface
        col = ((np.asarray(e, float) - surface.e0) / surface.spacing).astype(np.float32)
        row = ((np.asarray(n, float) - surface.n0) / surface.spacing).astype(np.float32)
        col[~np.isfinite(col)] = -1e6
        row[~np.isfinite(row)] = -1e6
        return _remap(self._shade_grid, col, row, border_value=1.0)

    def describe(self):
        return {"texture": self.texture.describe(),
                "plates": None if self.targets is None else {
                    "size_m": self.targets.size, "reflectance": self.targets.reflectance,
                    "surround_m": self.targets.surround, "surround_reflectance": self.targets.surround_reflectance},
                "shading": {"model": "Lambert, normalized to 1 on level ground",
                            "sun_azimuth_deg": self.sun_azimuth_deg,
                            "sun_elevation_deg": self.sun_elevation_deg, "ambient": self.ambient}}


# ----------------------------------------------------------------------------- ground points
def strip_frame(heading_deg):
    """Unit vectors (along, across-right) in m of a line flown at ``heading_deg``."""
    hd = np.radians(heading_deg)
    return np.array([np.sin(hd), np.cos(hd)]), np.array([np.cos(hd), -np.sin(hd)])


def jittered_points(rng, rectangles, n_points, jitter=0.35):
    """About ``n_points`` m-frame (E, N) points on a jittered grid covering the union of
    ``rectangles`` [(origin_en, along_unit, across_unit, along_range, across_range)],
    all sharing the first rectangle's axes."""
    o, ua, uc, _, _ = rectangles[0]
    o, ua, uc = (np.asarray(v, float) for v in (o, ua, uc))
    boxes = []
    for (ro, rua, ruc, ar, cr) in rectangles:
        rel = np.asarray(ro, float) - o
        a0, c0 = rel @ ua, rel @ uc
        sgn = float(np.sign(np.asarray(rua) @ ua)) or 1.0        # strips flown the other way
        a = sorted([a0 + sgn * ar[0], a0 + sgn * ar[1]])
        c = sorted([c0 + sgn * cr[0], c0 + sgn * cr[1]])
        boxes.append((a, c))
    amin = min(b[0][0] for b in boxes)
    amax = max(b[0][1] for b in boxes)
    cmin = min(b[1][0] for b in boxes)
    cmax = max(b[1][1] for b in boxes)

    def inside(a, c):
        m = np.zeros(a.shape, bool)
        for (aa, cc) in boxes:
            m |= (a >= aa[0]) & (a <= aa[1]) & (c >= cc[0]) & (c <= cc[1])
        return m

    # union area by a fine raster, then grid spacing for n_points over it
    ta, tc = np.meshgrid(np.linspace(amin, amax, 200), np.linspace(cmin, cmax, 200))
    area = inside(ta, tc).mean() * (amax - amin) * (cmax - cmin)
    step = np.sqrt(area / max(n_points, 1))
    na, nc = max(int(np.ceil((amax - amin) / step)), 1), max(int(np.ceil((cmax - cmin) / step)), 1)
    ga = amin + (np.arange(na) + 0.5) * (amax - amin) / na
    gc = cmin + (np.arange(nc) + 0.5) * (cmax - cmin) / nc
    A, C = np.meshgrid(ga, gc)
    A = A.ravel() + rng.uniform(-jitter, jitter, A.size) * (amax - amin) / na
    C = C.ravel() + rng.uniform(-jitter, jitter, C.size) * (cmax - cmin) / nc
    keep = inside(A, C)
    A, C = A[keep], C[keep]
    en = o + A[:, None] * ua + C[:, None] * uc
    return en, (A, C), (amin, amax, cmin, cmax)


def thin_points(en, min_distance):
    """Indices of points kept by a greedy pass (in order) that drops every point closer
    than ``min_distance`` to one already kept."""
    from scipy.spatial import cKDTree
    keep = []
    tree = cKDTree(en)
    dropped = np.zeros(len(en), bool)
    for i in range(len(en)):
        if dropped[i]:
            continue
        keep.append(i)
        for j in tree.query_ball_point(en[i], min_distance):
            if j > i:
                dropped[j] = True
    return np.array(keep, int)


def choose_control(along_across, n_control, box):
    """Indices of ``n_control`` well-distributed points: those nearest to the corners of
    the area, then to the middles of its long sides, then the centre, then farthest-point
    sampling (the usual block-corner + side control of aerotriangulation)."""
    A, C = along_across
    n = len(A)
    if n_control <= 0:
        return np.array([], int)
    if n_control > n:
        raise ValueError(f"{n_control} control points requested but only {n} ground points")
    amin, amax, cmin, cmax = box
    am, cm = 0.5 * (amin + amax), 0.5 * (cmin + cmax)
    anchors = [(amin, cmin), (amax, cmax), (amin, cmax), (amax, cmin), (am, cmin), (am, cmax), (am, cm)]
    P = np.column_stack([A, C])
    chosen = []
    for a, c in anchors[:n_control]:
        d = np.hypot(A - a, C - c)
        d[chosen] = np.inf
        chosen.append(int(np.argmin(d)))
    while len(chosen) < n_control:
        d = np.min(np.linalg.norm(P[:, None, :] - P[chosen][None], axis=2), axis=1)
        chosen.append(int(np.argmax(d)))
    return np.array(chosen, int)


# ----------------------------------------------------------------------------- CRS <-> m
class CrsToM:
    """Fast mission-CRS (x, y, h) -> m-frame map over a box.

    Exact OSR transforms on a node grid (``step_m``) at two heights are fitted by
    polynomials in the plane coordinates, m = P0(x, y) + h P1(x, y) (degree
    ``degree`` for P0, 2 for P1; the map is smooth: its terms of order k are about
    d^k / R^(k-1), so a cubic leaves ~1e-4 m over 10 km). The fit's largest residual on
    the nodes is ``max_residual_m``; more than 1 mm raises ValueError.
    """

    def __init__(self, mission_crs: MissionCrs, box, h_range, step_m=200.0, degree=4):
        x0, y0, x1, y1 = box
        nx = max(int(np.ceil((x1 - x0) / step_m)), 3) + 1
        ny = max(int(np.ceil((y1 - y0) / step_m)), 3) + 1
        self.xc, self.yc = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        self.scale = max(x1 - x0, y1 - y0, 1.0) / 2.0
        self.h0, self.h1 = float(h_range[0]), float(h_range[1]) + (1.0 if h_range[1] == h_range[0] else 0.0)
        self.degree = int(degree)
        X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
        x, y = X.ravel(), Y.ravel()
        m0 = mission_crs.crs_to_m(np.column_stack([x, y, np.full(x.size, self.h0)]))
        m1 = mission_crs.crs_to_m(np.column_stack([x, y, np.full(x.size, self.h1)]))
        slope = (m1 - m0) / (self.h1 - self.h0)
        self.c1 = np.linalg.lstsq(self._basis(x, y, 2), slope, rcond=None)[0]
        base = m0 - self.h0 * (self._basis(x, y, 2) @ self.c1)
        self.c0 = np.linalg.lstsq(self._basis(x, y, self.degree), base, rcond=None)[0]
        res = max(np.max(np.abs(self(x, y, self.h0) - m0)), np.max(np.abs(self(x, y, self.h1) - m1)))
        self.max_residual_m = float(res)
        if res > 1e-3:
            raise ValueError(f"CRS -> m polynomial misfit {res:.2e} m over the box {box}")

    def _basis(self, x, y, degree):
        u = (np.asarray(x, float) - self.xc) / self.scale
        v = (np.asarray(y, float) - self.yc) / self.scale
        return np.stack([u ** i * v ** (k - i) for k in range(degree + 1) for i in range(k + 1)], axis=-1)

    def _poly(self, u, v, coef, degree):
        pu, pv = [np.ones_like(u)], [np.ones_like(v)]
        for _ in range(degree):
            pu.append(pu[-1] * u)
            pv.append(pv[-1] * v)
        out = np.zeros(u.shape + (3,))
        t = 0
        for k in range(degree + 1):
            for i in range(k + 1):
                term = pu[i] * pv[k - i]
                for j in range(3):
                    out[..., j] += coef[t, j] * term
                t += 1
        return out

    def plane(self, x, y):
        """(P0, P1) (..., 3) at plane coordinates: m = P0 + h P1."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        u, v = (x - self.xc) / self.scale, (y - self.yc) / self.scale
        return self._poly(u, v, self.c0, self.degree), self._poly(u, v, self.c1, 2)

    def __call__(self, x, y, h):
        p0, p1 = self.plane(x, y)
        return p0 + np.asarray(h, float)[..., None] * p1


def terrain_point_of_crs(surface, crs_map, x, y, iterations=4):
    """m-frame terrain points (..., 3) and ellipsoidal heights (...) of mission-CRS
    plane coordinates (x, y): the height h is iterated until the point lies on the
    truth surface (U = g(E, N)); the horizontal m position moves by ~1e-3 m per m of
    height, so a few iterations converge to well below a millimetre."""
    p0, p1 = crs_map.plane(x, y)
    h = np.full(np.shape(x), 0.5 * (surface.u_min + surface.u_max) + surface.frame.h0)
    for _ in range(iterations):
        X = p0 + h[..., None] * p1
        g = surface.height_m(X[..., 0], X[..., 1])
        h = h + (g - X[..., 2]) / p1[..., 2]
    return p0 + h[..., None] * p1, h


def crs_box_of_m_bounds(mission_crs, bounds_m, pixel):
    """Mission-CRS box (x0, y0, x1, y1), snapped to ``pixel``, inside m bounds."""
    emin, nmin, emax, nmax = bounds_m
    c = mission_crs.m_to_crs(np.array([[emin, nmin, 0], [emax, nmin, 0], [emin, nmax, 0], [emax, nmax, 0]], float))
    xs, ys = np.sort(c[:, 0]), np.sort(c[:, 1])
    x0, x1 = np.ceil(xs[1] / pixel) * pixel, np.floor(xs[2] / pixel) * pixel
    y0, y1 = np.ceil(ys[1] / pixel) * pixel, np.floor(ys[2] / pixel) * pixel
    return float(x0), float(y0), float(x1), float(y1)


def write_truth_rasters(dem_path, ortho_path, surface, mission_crs, radiance, box, dem_pixel, ortho_pixel,
                        block_rows=512, progress=None):
    """Write ``truth/dem.tif`` (Float32 ellipsoidal heights of the truth surface at the
    pixel centres of a grid of the mission CRS) and ``truth/ortho.tif`` (Byte,
    255 x reflectance, 2 x 2 samples per pixel) over ``box`` (x0, y0, x1, y1).
    ``progress``: a :class:`..progress.Progress` or feedback, checked per block of
    rows (raises :class:`..errors.Canceled`; the caller removes its folder)."""
    progress = Progress.wrap(progress)
    x0, y0, x1, y1 = box
    frame = surface.frame
    crs_map = CrsToM(mission_crs, (x0 - 500, y0 - 500, x1 + 500, y1 + 500),
                     (surface.u_min + frame.h0 - 50, surface.u_max + frame.h0 + 50))
    wkt = mission_crs.wkt()
    drv = gdal.GetDriverByName("GTiff")
    for (path, pixel, kind), p_raster in zip(((dem_path, dem_pixel, "dem"), (ortho_path, ortho_pixel, "ortho")),
                                             progress.split(1, 3)):
        nx, ny = int(round((x1 - x0) / pixel)), int(round((y1 - y0) / pixel))
        if nx < 1 or ny < 1:
            raise ValueError(f"truth {kind} raster would be empty")
        dtype = gdal.GDT_Float32 if kind == "dem" else gdal.GDT_Byte
        ds = drv.Create(path, nx, ny, 1, dtype, ["COMPRESS=DEFLATE",
                                                 "PREDICTOR=2" if kind == "ortho" else "PREDICTOR=1",
                                                 "TILED=YES", "BIGTIFF=IF_SAFER"])
        ds.SetGeoTransform((x0, pixel, 0.0, y1, 0.0, -pixel))
        ds.SetProjection(wkt)
        band = ds.GetRasterBand(1)
        if kind == "dem":
            band.SetNoDataValue(-9999.0)
        xs = x0 + (np.arange(nx) + 0.5) * pixel
        for r0 in range(0, ny, block_rows):
            if p_raster.canceled:
                ds = None
                p_raster.check()
            p_raster.set(r0 / ny)
            r1 = min(ny, r0 + block_rows)
            ys = y1 - (np.arange(r0, r1) + 0.5) * pixel
            if kind == "dem":
                X, Y = np.meshgrid(xs, ys)
                _, h = terrain_point_of_crs(surface, crs_map, X, Y, iterations=3)
                band.WriteArray(np.where(np.isfinite(h), h, -9999.0).astype(np.float32), 0, r0)
            else:
                X, Y = np.meshgrid(xs, ys)
                P, h = terrain_point_of_crs(surface, crs_map, X, Y, iterations=3)
                # sub-pixel samples: the CRS -> m map is affine over a pixel
                xm, ym = float(xs.mean()), float(ys.mean())
                hm = float(np.nanmean(h)) if np.isfinite(h).any() else frame.h0
                c0 = crs_map(xm, ym, hm)
                jx = crs_map(xm + pixel, ym, hm) - c0
                jy = crs_map(xm, ym + pixel, hm) - c0
                acc = np.zeros((r1 - r0, nx), np.float32)
                tg = radiance.targets
                cand = None if tg is None or tg.margin < 0.4 * pixel else tg.candidates(P[..., 0], P[..., 1])
                for du in (-0.25, 0.25):
                    for dv in (-0.25, 0.25):
                        acc += radiance.reflectance(P[..., 0] + du * jx[0] + dv * jy[0],
                                                    P[..., 1] + du * jx[1] + dv * jy[1], cand)
                band.WriteArray(np.clip(np.rint(acc * (255.0 / 4.0)), 0, 255).astype(np.uint8), 0, r0)
        ds.FlushCache()
        ds = None


def _remap(grid, col, row, border_value=0.0):
    """Bilinear samples of a float32 grid at float32 (col, row) arrays of any shape
    (OpenCV remap, fed in rows of at most 16384 samples)."""
    import cv2
    shape = col.shape
    col, row = col.ravel(), row.ravel()
    out = np.empty(col.size, np.float32)
    w = 16384
    m = col.size // w * w
    kw = dict(interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=border_value)
    if m:
        out[:m] = cv2.remap(grid, col[:m].reshape(-1, w), row[:m].reshape(-1, w), **kw).ravel()
    if m < col.size:
        out[m:] = cv2.remap(grid, col[m:, None], row[m:, None], **kw).ravel()
    return out.reshape(shape)

