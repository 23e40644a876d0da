"""Terrain surfaces in the m frame and the intersection of image rays with them.

`Dem` holds a GeoTIFF in its own CRS (ellipsoidal heights, docs/formats.md, section 1).
`TerrainSurface` resamples it once onto a regular grid of the m frame,
U = g(E, N), rigorously (each node is the DEM surface point whose m-frame horizontal
coordinates are the node's), so ray casting needs no CRS transforms.
`HorizontalPlane` is U = const in m.
"""
from __future__ import annotations

import numpy as np
from osgeo import gdal

from ..geodesy.crs import MissionCrs
from .roots import illinois

gdal.UseExceptions()


# the most DEM pixels a product holds in memory (float64: 2.4 GB), whole or its window
MAX_CELLS = 3e8
# TerrainSurface nodes transformed at once (bounded temporaries)
NODES_PER_BLOCK = 1_000_000


def approx_height_range(path):
    """(lo, hi) of a DEM's heights from GDAL's approximate minimum and maximum (its
    overviews or a sample of its blocks: no whole read of a large DEM); (NaN, NaN)
    when the sample holds no valid height (a sparse mosaic); ValueError when GDAL
    cannot open it."""
    try:
        ds = gdal.Open(str(path))          # held: a band outlives no dataset
    except RuntimeError as exc:
        raise ValueError(f"{path}: cannot open DEM: {str(exc).strip()}") from None
    try:
        lo, hi = ds.GetRasterBand(1).ComputeRasterMinMax(True)
    except RuntimeError:
        return float("nan"), float("nan")
    return float(lo), float(hi)


# a DEM whose heights differ from the ground points' by more than this (median) is
# reported: orthometric heights (above a geoid, N = -106 .. +85 m) where ellipsoidal
# ones are asked (docs/formats.md, section 1)
DATUM_OFFSET_M = 10.0


def dem_datum_offset(path, xyz, crs_text):
    """(median, robust spread, n) of the ground points' heights minus the DEM's at
    their positions (``xyz`` (N, 3) in ``crs_text``, ellipsoidal heights), from the DEM's
    window under them; n = 0 when none lies on a DEM height."""
    xyz = np.asarray(xyz, float).reshape(-1, 3)
    if not len(xyz):
        return float("nan"), float("nan"), 0
    dem = Dem.open(path, region=(crs_text, xyz[:, :2], 100.0))
    mcrs, dcrs = MissionCrs(crs_text), MissionCrs(dem.crs_wkt)
    lat, lon, h = mcrs.crs_to_geodetic(xyz[:, 0], xyz[:, 1], xyz[:, 2])
    x, y, _ = dcrs.geodetic_to_crs(lat, lon, h)
    d = xyz[:, 2] - dem.height_at(x, y)
    d = d[np.isfinite(d)]
    if not d.size:
        return float("nan"), float("nan"), 0
    med = float(np.median(d))
    return med, float(1.4826 * np.median(np.abs(d - med))), int(d.size)


def dem_datum_warning(path, ground_points, crs_text, what="DEM", consequence=""):
    """A warning (str) when the heights of the DEM ``path`` differ from the ground
    points' (ellipsoidal) by more than ``DATUM_OFFSET_M`` (median of at least 3 points,
    well beyond their spread): orthometric heights shift every ray's ground point by the
    offset times the tangent of its angle off nadir (47 m in Germany: ~20 m at 25 deg).
    None when it agrees, there are fewer than 3 points on it or none under it.
    ``what``: the parameter's name; ``consequence``: what the run does with it."""
    if ground_points is None or len(ground_points.ids) < 3:
        return None
    try:
        med, spread, n = dem_datum_offset(path, ground_points.xyz, crs_text)
    except ValueError:
        return None            # no DEM under the points: nothing to compare
    if n < 3 or not (abs(med) > DATUM_OFFSET_M and abs(med) > 3.0 * spread / np.sqrt(n)):
        return None
    return (f"{what} {path}: its heights lie {abs(med):.1f} m {'below' if med > 0 else 'above'} the mission's "
            f"ground points (median of {n}, spread {spread:.1f} m). Are they orthometric heights (above a geoid) "
            "instead of ellipsoidal ones? A height offset shifts every ray's ground point by the offset times "
            f"the tangent of its angle off nadir{'; ' + consequence if consequence else ''}. Convert the {what} "
            "to ellipsoidal heights (e.g. gdalwarp with the geoid model of its vertical datum).")


def _pixel_window(ds, gt, wkt, crs_text, xy, margin_m):
    """(col0, row0, cols, rows) of ``ds``'s pixels within the bounding box of the
    points ``xy`` of ``crs_text`` (the box's edges densified before the transform)
    plus ``margin_m`` (converted to degrees for a geographic DEM), clipped to the
    raster; a window of no pixels when they miss it."""
    from osgeo import osr
    xy = np.asarray(xy, float).reshape(-1, 2)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if not xy.size or gt[2] != 0 or gt[4] != 0:
        return 0, 0, ds.RasterXSize, ds.RasterYSize
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    t = np.linspace(0.0, 1.0, 17)
    box = np.column_stack([np.r_[x0 + t * (x1 - x0), x0 + t * (x1 - x0), np.full(17, x0), np.full(17, x1)],
                           np.r_[np.full(17, y0), np.full(17, y1), y0 + t * (y1 - y0), y0 + t * (y1 - y0)]])
    src, dst = osr.SpatialReference(), osr.SpatialReference()
    src.SetFromUserInput(str(crs_text))
    dst.SetFromUserInput(wkt)
    for r in (src, dst):
        r.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    pts = np.asarray(osr.CoordinateTransformation(src, dst).TransformPoints(box))[:, :2]
    margin = np.array([margin_m, margin_m])
    if dst.IsGeographic():          # degrees: a degree of longitude shrinks with cos(lat)
        margin = margin / 111320.0 / np.array([max(np.cos(np.radians(np.mean(pts[:, 1]))), 0.05), 1.0])
    (u0, v0), (u1, v1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    ca, cb = sorted(((u0 - gt[0]) / gt[1], (u1 - gt[0]) / gt[1]))
    ra, rb = sorted(((v0 - gt[3]) / gt[5], (v1 - gt[3]) / gt[5]))
    c0, c1 = max(0, int(np.floor(ca)) - 1), min(ds.RasterXSize, int(np.ceil(cb)) + 1)
    r0, r1 = max(0, int(np.floor(ra)) - 1), min(ds.RasterYSize, int(np.ceil(rb)) + 1)
    return c0, r0, c1 - c0, r1 - r0


class Dem:
    """A single-band elevation raster: ``array`` (rows, cols) float64 with NaN for nodata,
    GDAL ``geotransform`` and CRS text (WKT)."""

    def __init__(self, array, geotransform, crs_wkt, path=None):
        self.array = np.asarray(array, float)
        self.geotransform = tuple(geotransform)
        self.crs_wkt = crs_wkt
        self.path = path
        if self.geotransform[2] != 0 or self.geotransform[4] != 0:
            raise ValueError(f"{path or 'DEM'}: rotated geotransforms are not supported")

    @classmethod
    def open(cls, path, region=None, max_cells=MAX_CELLS):
        """The DEM of ``path``, whole or, with ``region`` = (crs_text, xy (N, 2) in that
        CRS, margin_m), only its pixels within the bounding box of those points plus
        ``margin_m`` (a national DTM under one strip: the window, not the country).
        More than ``max_cells`` pixels to hold is an error naming the size (a float64
        array of that size would not fit the memory a product may use)."""
        try:
            ds = gdal.Open(str(path))
        except RuntimeError as exc:
            raise ValueError(f"{path}: cannot open DEM: {exc}") from None
        wkt = ds.GetProjection()
        if not wkt:
            raise ValueError(f"{path}: DEM has no CRS")
        gt = ds.GetGeoTransform()
        c0, r0, nc, nr = 0, 0, ds.RasterXSize, ds.RasterYSize
        if region is not None:
            c0, r0, nc, nr = _pixel_window(ds, gt, wkt, *region)
            if nc <= 0 or nr <= 0:
                raise ValueError(f"{path}: the DEM does not cover the area of the strip(s) "
                                 f"({ds.RasterXSize} x {ds.RasterYSize} pixels, none under it)")
        if nc * nr > max_cells:
            raise ValueError(f"{path}: {nc} x {nr} DEM pixels under the area ({nc * nr * 8 / 2 ** 30:.1f} GB as "
                             f"float64, more than {max_cells:.0f} pixels): resample the DEM to a coarser "
                             "grid (e.g. gdalwarp -tr) or cut it to the block")
        band = ds.GetRasterBand(1)
        arr = band.ReadAsArray(c0, r0, nc, nr).astype(float)
        nodata = band.GetNoDataValue()
        if nodata is not None:
            arr[arr == nodata] = np.nan
        gt = (gt[0] + c0 * gt[1] + r0 * gt[2], gt[1], gt[2], gt[3] + c0 * gt[4] + r0 * gt[5], gt[4], gt[5])
        return cls(arr, gt, wkt, path)

    def height_at(self, x, y):
        """Bilinear height at CRS coordinates (NaN outside)."""
        gt = self.geotransform
        col = (np.asarray(x, float) - gt[0]) / gt[1] - 0.5
        row = (np.asarray(y, float) - gt[3]) / gt[5] - 0.5
        return bilinear(self.array, row, col)

    def node_coordinates(self):
        gt = self.geotransform
        rows, cols = self.array.shape
        x = gt[0] + (np.arange(cols) + 0.5) * gt[1]
        y = gt[3] + (np.arange(rows) + 0.5) * gt[5]
        return x, y


def bilinear(grid, row, col):
    """Bilinear interpolation of ``grid`` at fractional (row, col); NaN outside."""
    row, col = np.broadcast_arrays(np.asarray(row, float), np.asarray(col, float))
    nr, nc = grid.shape
    ok = (row >= 0) & (row <= nr - 1) & (col >= 0) & (col <= nc - 1)
    r = np.where(ok, row, 0.0)
    c = np.where(ok, col, 0.0)
    r0 = np.minimum(np.floor(r).astype(np.int64), nr - 2)
    c0 = np.minimum(np.floor(c).astype(np.int64), nc - 2)
    fr, fc = r - r0, c - c0
    z = (grid[r0, c0] * (1 - fr) * (1 - fc) + grid[r0, c0 + 1] * (1 - fr) * fc
         + grid[r0 + 1, c0] * fr * (1 - fc) + grid[r0 + 1, c0 + 1] * fr * fc)
    return np.where(ok, z, np.nan)


class HorizontalPlane:
    """The plane U = height in the m frame."""

    def __init__(self, height):
        self.height = float(height)
        self.u_min = self.u_max = self.height

    def height_m(self, e, n):
        return np.full(np.broadcast(np.asarray(e), np.asarray(n)).shape, self.height)

    def intersect(self, origins, directions):
        """First intersection of rays with the plane: (X (N,3), ok (N,))."""
        O, D = np.atleast_2d(origins), np.atleast_2d(directions)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (self.height - O[:, 2]) / D[:, 2]
        ok = np.isfinite(lam) & (lam > 0)
        X = O + np.where(ok, lam, np.nan)[:, None] * D
        return X, ok


class TerrainSurface:
    """A DEM resampled onto a regular (E, N) grid of the m frame: U = g(E, N).

    ``spacing``: grid step (m); default the DEM's ground resolution. The grid covers
    the DEM's extent (or ``bounds_m`` = (emin, nmin, emax, nmax)).
    """

    def __init__(self, dem: Dem, frame, spacing=None, bounds_m=None, iterations=4):
        self.dem = dem
        self.frame = frame
        crs = MissionCrs(dem.crs_wkt, frame)
        xs, ys = dem.node_coordinates()
        if spacing is None:
            spacing = abs(dem.geotransform[1])
            if crs.is_geographic:
                spacing *= 111320.0 * np.cos(frame.lat0)
        self.spacing = float(spacing)
        if bounds_m is None:
            X, Y = np.meshgrid(xs[[0, -1]], ys[[0, -1]])
            corners = crs.crs_to_m(np.column_stack([X.ravel(), Y.ravel(), np.zeros(4)]))
            # inner bounds so that the grid stays inside the DEM
            emin, emax = np.sort(corners[:, 0])[[1, 2]]
            nmin, nmax = np.sort(corners[:, 1])[[1, 2]]
        else:
            emin, nmin, emax, nmax = bounds_m
        self.e0, self.n0 = float(emin), float(nmin)
        ne = int(np.floor((emax - emin) / self.spacing)) + 1
        nn = int(np.floor((nmax - nmin) / self.spacing)) + 1
        es = self.e0 + np.arange(ne) * self.spacing
        self.grid = np.empty((nn, ne))
        # rows in blocks of about NODES_PER_BLOCK nodes: a lidar DTM under a strip has
        # tens of millions of nodes, and each pass holds ~10 arrays of the block's size
        rows_per = max(1, int(NODES_PER_BLOCK // max(ne, 1)))
        for r0 in range(0, nn, rows_per):
            r1 = min(nn, r0 + rows_per)
            E, N = np.meshgrid(es, self.n0 + np.arange(r0, r1) * self.spacing)
            e, n = E.ravel(), N.ravel()
            u = np.zeros_like(e)
            for _ in range(iterations):
                lat, lon, h = frame.m_to_geodetic(np.column_stack([e, n, u]))
                x, y, _ = crs.geodetic_to_crs(lat, lon, h)
                hd = dem.height_at(x, y)
                # move along the ellipsoid normal to the DEM height, keep the node's E, N:
                # the normal's tilt against m changes U by (hd - h) / cos(tilt) ~ (hd - h)
                u = u + (hd - h) * self._up_cosine(lat, lon)
            self.grid[r0:r1] = u.reshape(r1 - r0, ne)
        self.u_min = float(np.nanmin(self.grid))
        self.u_max = float(np.nanmax(self.grid))

    def _up_cosine(self, lat, lon):
        up_e = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)
        return 1.0 / (up_e @ self.frame.R_e_m[2])

    @property
    def shape(self):
        return self.grid.shape

    def height_m(self, e, n):
        """U of the terrain at m-frame (E, N) (NaN outside)."""
        return bilinear(self.grid, (np.asarray(n, float) - self.n0) / self.spacing,
                        (np.asarray(e, float) - self.e0) / self.spacing)

    def intersect(self, origins, directions, chunk=200_000):
        """First intersection of rays with the terrain seen from the ray origins.

        March along each ray from where it enters the terrain's height range, with
        steps of half a grid cell horizontally, to the first sign change of
        (ray height - terrain height); refine by the Illinois regula falsi to < 1e-6 m.
        Returns (X (N,3), ok (N,)); rays leaving the grid before a hit are not ok.
        """
        O = np.atleast_2d(np.asarray(origins, float))
        D = np.atleast_2d(np.asarray(directions, float))
        X = np.full(O.shape, np.nan)
        ok = np.zeros(O.shape[0], bool)
        for a in range(0, O.shape[0], chunk):
            X[a:a + chunk], ok[a:a + chunk] = self._intersect_chunk(O[a:a + chunk], D[a:a + chunk])
        return X, ok

    def _f(self, O, D, lam):
        p = O + lam[:, None] * D
        return p[:, 2] - self.height_m(p[:, 0], p[:, 1])

    def _intersect_chunk(self, O, D):
        n = O.shape[0]
        X = np.full((n, 3), np.nan)
        ok = np.zeros(n, bool)
        down = D[:, 2] < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            lam_top = np.where(O[:, 2] > self.u_max, (self.u_max + 1e-3 - O[:, 2]) / D[:, 2], 0.0)
            lam_bot = (self.u_min - 1e-3 - O[:, 2]) / D[:, 2]
        horiz = np.hypot(D[:, 0], D[:, 1])
        step = np.where(horiz > 0, 0.5 * self.spacing / np.maximum(horiz, 1e-12), np.inf)
        step = np.minimum(step, np.where(down, lam_bot - lam_top, np.inf))
        active = down & np.isfinite(lam_bot) & (lam_bot > lam_top)
        lo = lam_top.copy()
        f_lo = np.where(active, self._f(O, D, np.where(active, lo, 0.0)), np.nan)
        # a ray that starts below the terrain or outside the grid has no valid start
        bad = active & ~(f_lo > 0)
        start_nan = active & np.isnan(f_lo)
        active &= ~bad | start_nan
        hi = lo.copy()
        f_hi = f_lo.copy()
        found = np.zeros(n, bool)
        idx = np.flatnonzero(active)
        while idx.size:
            lam = np.minimum(lo[idx] + step[idx], lam_bot[idx])
            f = self._f(O[idx], D[idx], lam)
            prev = f_lo[idx]
            hit = (f <= 0) & np.isfinite(prev)
            hi[idx[hit]], f_hi[idx[hit]] = lam[hit], f[hit]
            found[idx[hit]] = True
            # entering the grid from outside: accept a finite value above ground as new start
            lo[idx], f_lo[idx] = lam, np.where(np.isnan(prev) & np.isfinite(f) & (f <= 0), np.nan, f)
            left = np.isnan(f) & np.isfinite(prev)     # ray left the grid: lost
            done = hit | left | (lam >= lam_bot[idx])
            idx = idx[~done]
        # lo/hi bracket: f(lo) > 0 >= f(hi); lo was overwritten on the hit step, restore it
        k = np.flatnonzero(found)
        if k.size:
            a = hi[k] - np.minimum(step[k], hi[k] - lam_top[k])
            fa = self._f(O[k], D[k], a)
            b, fb = hi[k], f_hi[k]
            Ok, Dk = O[k], D[k]
            lam = illinois(lambda c: self._f(Ok, Dk, c), a, fa, b, fb, 1e-7 / np.linalg.norm(Dk, axis=1), 60)
            lam = np.where(np.isfinite(lam), lam, b)
            X[k] = O[k] + lam[:, None] * D[k]
            ok[k] = np.isfinite(X[k, 2])
        return X, ok


class EllipsoidalHeightSurface:
    """The surface of constant WGS84 ellipsoidal height h = ``height`` in the m frame.

    This is the "horizontal plane h = HEIGHT" of docs/formats.md, section 5 (rectified images,
    rectified_measurements.csv) as docs/conventions.md reads it: a plane point (x, y, h)
    of the mission CRS is the mission-CRS point (x, y, h). Unlike :class:`HorizontalPlane`
    (U = const, a tangent plane of m) it follows the ellipsoid's curvature (about 0.3 m
    over 2 km). Rays are intersected by Newton's method on the ray parameter with the
    ellipsoid normal as the height gradient (converges to < 1e-6 m in 3 steps).
    """

    def __init__(self, height, frame, iterations=4):
        self.height = float(height)
        self.frame = frame
        self.iterations = int(iterations)
        self.u_min = self.u_max = self.height - frame.h0

    def _up_m(self, lat, lon):
        """Ellipsoid normal (up) in m at geodetic lat, lon: R_n^m (0, 0, -1)."""
        return -self.frame.R_n_m(lat, lon)[..., :, 2]

    def height_m(self, e, n):
        """U (m frame) of the surface at m-frame (E, N)."""
        e, n = np.broadcast_arrays(np.asarray(e, float), np.asarray(n, float))
        X = np.stack([e.ravel(), n.ravel(), np.full(e.size, self.height - self.frame.h0)], axis=1)
        for _ in range(self.iterations):
            lat, lon, h = self.frame.m_to_geodetic(X)
            X[:, 2] -= (h - self.height) / self._up_m(lat, lon)[:, 2]
        return X[:, 2].reshape(e.shape)

    def intersect(self, origins, directions):
        """First intersection of rays (origins X0 (N,3), directions d (N,3), m) with the
        surface: (X (N,3), ok (N,)); ok is False for rays that do not point towards it."""
        O, D = np.atleast_2d(np.asarray(origins, float)), np.atleast_2d(np.asarray(directions, float))
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (self.height - self.frame.h0 - O[:, 2]) / D[:, 2]
            for _ in range(self.iterations):
                X = O + lam[:, None] * D
                lat, lon, h = self.frame.m_to_geodetic(X)
                lam = lam - (h - self.height) / np.einsum("ni,ni->n", self._up_m(lat, lon), D)
        ok = np.isfinite(lam) & (lam > 0)
        X = O + np.where(ok, lam, np.nan)[:, None] * D
        return X, ok
