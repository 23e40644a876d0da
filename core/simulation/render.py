"""Pushbroom image rendering: every pixel's ray cast onto the terrain with the true pose
of its scan line (docs/formats.md, section 3, the rigorous model of
:class:`~threeline.core.geometry.sensor_model.PushbroomModel`), texture integrated over the
detector footprint, optics PSF, photon and read noise, 8-bit quantization.

Ray casting (:class:`RayCaster`). The first hit of every pixel-centre ray with the
truth :class:`~threeline.core.geometry.terrain.TerrainSurface` (U = g(E, N), bilinear between
grid nodes) in a block of lines is found in three steps:

1. a coarse lattice of rays (every ``k`` lines and detectors, ``k`` chosen so the
   lattice spacing on the ground is at most half the terrain grid spacing) is cast
   exactly by :meth:`RayCaster.first_hit`: a walk through the grid cells under the
   ray's horizontal track from where it enters the terrain's height range, solving the
   ray/bilinear-patch intersection in closed form (a quadratic) in each cell; the first
   root is the first hit, occlusions included;
2. every other ray starts from the ray parameter interpolated bilinearly between its
   lattice neighbours; the hit is the closed-form root in the cell under that guess
   (or, failing that, in the cell of one Newton step from it): exact to rounding;
3. rays in lattice cells where the terrain may hide something - a lattice neighbour
   pair whose hits are more than ``irregular_factor`` times their nominal ground spacing
   apart (grazing incidence, an occlusion edge or a miss) - and rays whose guess failed
   are cast by :meth:`RayCaster.first_hit` too.

Since the terrain varies on the scale of its grid spacing, a feature that hides a ray
spans several lattice cells and makes their hits jump, so step 3 catches occlusions
(tests: agreement with a brute-force first hit on a 250 m high, 60 m wide ridge).
Note: ``TerrainSurface.intersect`` (half-cell marching) can step over a thin ridge
in extreme relief; the cell walk cannot.

Footprint integration. The detector integrates the radiance over its footprint: the
texture is sampled at ``n_sub x n_sub`` sub-pixel positions (lines and detectors
offset by (i + 1/2)/n_sub - 1/2), whose ground points are interpolated bilinearly
between the exact hits of neighbouring pixel centres (the terrain is smooth over a
pixel; time within a line is linear, docs/formats.md, section 4); pixels near a signalized plate get
8 x 8 sub-samples so the plate edges are integrated finely. The optics PSF is a Gaussian of
``psf_sigma_px`` applied in image space; it is the same whatever the terrain. Then
electrons = DN * e_per_dn with photon (Poisson, as Gaussian) and read noise, and
rounding to 8 bits.

Lines are rendered in blocks written straight to a GeoTIFF so memory stays bounded.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass

import cv2
import numpy as np
from osgeo import gdal

from ..errors import Canceled
from ..progress import Progress
from .scene import height_gradient

gdal.UseExceptions()


@dataclass
class SensorRadiometry:
    """Radiometric model of a CCD line (8-bit output).

    DN = dark_dn + gain_dn * radiance (radiance = reflectance x illumination, 1 for a
    white plate on level ground); noise in electrons: sqrt(DN e_per_dn + read_noise_e^2).
    """

    dark_dn: float = 8.0
    gain_dn: float = 240.0
    e_per_dn: float = 40.0
    read_noise_e: float = 25.0
    psf_sigma_px: float = 0.5
    n_sub: int = 2

    def to_dict(self):
        return dict(vars(self))


class RayCaster:
    """First-hit intersections of blocks of rays with a TerrainSurface (module doc).

    Inside one grid cell the bilinear surface along a ray is a quadratic in the ray
    parameter, so intersections are solved in closed form (:meth:`cell_hit`).
    :meth:`first_hit` walks the cells under the ray's horizontal track from where it
    enters the terrain's height range (a 2-D DDA, Amanatides & Woo 1987) and returns the
    first root: the exact first hit of the bilinear surface, occlusions included.
    """

    def __init__(self, surface, irregular_factor=3.0, lattice_fraction=0.5):
        self.surface = surface
        self.irregular_factor = float(irregular_factor)
        self.lattice_fraction = float(lattice_fraction)
        self.stats = {"rays": 0, "robust": 0, "guess_failed": 0}
        g = surface.grid
        # bilinear coefficients per cell: u = z00 + a fc + b fr + d fr fc
        self._coef = np.stack([g[:-1, :-1], g[:-1, 1:] - g[:-1, :-1], g[1:, :-1] - g[:-1, :-1],
                               g[:-1, :-1] - g[:-1, 1:] - g[1:, :-1] + g[1:, 1:]], axis=-1).reshape(-1, 4)
        self._ncell = g.shape[1] - 1

    def cell_hit(self, O, D, r, c, lam_min=None, lam_max=None, first_only=True):
        """Ray parameter where rays O + lam D meet the bilinear surface inside cell
        (r, c) (valid cell indices), NaN where they do not. O, D: tuples of the three
        components (broadcastable arrays). The root is the one that tends to -C/B as
        the surface's twist vanishes (the other lies far outside any cell); with
        ``first_only=False`` both roots are tried and the smallest valid one, entering
        the terrain, in [lam_min, lam_max] is returned (exact first hit in the cell)."""
        sp = self.surface.spacing
        oe, on, oz = O
        de, dn, dz = D
        ac = (oe - self.surface.e0) / sp - c
        bc = de / sp
        ar = (on - self.surface.n0) / sp - r
        br = dn / sp
        z00, a, b, d = np.moveaxis(self._coef[r * self._ncell + c], -1, 0)
        A = -d * br * bc
        B = dz - a * bc - b * br - d * (ar * bc + ac * br)
        C = oz - z00 - a * ac - b * ar - d * ar * ac
        with np.errstate(invalid="ignore", divide="ignore"):
            sq = np.sqrt(B * B - 4.0 * A * C)
            q = -0.5 * (B + np.copysign(sq, B))
            roots = [C / q] if first_only else [C / q, np.where(A != 0, q / A, np.nan)]
        best = None
        eps = 1e-9
        for root in roots:
            fc = ac + bc * root
            fr = ar + br * root
            ok = (fc >= -eps) & (fc <= 1 + eps) & (fr >= -eps) & (fr <= 1 + eps)
            # entering the terrain: the ray's height falls faster than the surface's
            ok &= (dz - (a + d * fr) * bc - (b + d * fc) * br) < 0
            if lam_min is not None:
                ok &= root >= lam_min - 1e-6
            if lam_max is not None:
                ok &= root <= lam_max + 1e-6
            root = np.where(ok, root, np.nan)
            best = root if best is None else np.fmin(best, root)
        return best

    def first_hit(self, O, D):
        """Exact first hits (X (N,3), ok (N,)) of rays O + lam D with the surface."""
        O = np.atleast_2d(np.asarray(O, float))
        D = np.atleast_2d(np.asarray(D, float))
        D = D / np.linalg.norm(D, axis=1, keepdims=True)
        surf = self.surface
        n = O.shape[0]
        lam = np.full(n, np.nan)
        nr, nc = surf.grid.shape
        down = D[:, 2] < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = np.where(O[:, 2] > surf.u_max, (surf.u_max + 1e-6 - O[:, 2]) / D[:, 2], 0.0)
            t1 = (surf.u_min - 1e-6 - O[:, 2]) / D[:, 2]
        act = np.flatnonzero(down & (t1 > t0))
        cur = t0.copy()
        sp = surf.spacing
        for _ in range(4 * (nr + nc)):
            if not act.size:
                break
            o, d, tc = O[act], D[act], cur[act]
            P = o + (tc + 1e-7)[:, None] * d
            c = np.floor((P[:, 0] - surf.e0) / sp).astype(np.int64)
            r = np.floor((P[:, 1] - surf.n0) / sp).astype(np.int64)
            inside = (c >= 0) & (c < nc - 1) & (r >= 0) & (r < nr - 1)
            # parameter where the ray leaves the cell horizontally
            with np.errstate(divide="ignore", invalid="ignore"):
                ce = surf.e0 + (c + (d[:, 0] > 0)) * sp
                cn = surf.n0 + (r + (d[:, 1] > 0)) * sp
                te = np.where(d[:, 0] != 0, (ce - o[:, 0]) / d[:, 0], np.inf)
                tn = np.where(d[:, 1] != 0, (cn - o[:, 1]) / d[:, 1], np.inf)
            texit = np.minimum(np.minimum(te, tn), t1[act])
            hit = np.full(act.size, np.nan)
            k = np.flatnonzero(inside)
            if k.size:
                # re-based at the cell entry: roots 0 <= mu <= texit - tc
                hit[k] = tc[k] + 1e-7 + self.cell_hit(P[k].T, d[k].T, r[k], c[k], -2e-7, texit[k] - tc[k],
                                               first_only=False)
            found = np.isfinite(hit)
            lam[act[found]] = hit[found]
            cur[act] = np.maximum(texit, tc + 1e-7)
            # rays leaving the grid or the height range are misses
            keep = ~found & inside & (texit < t1[act])
            act = act[keep]
        ok = np.isfinite(lam)
        X = O + np.where(ok, lam, np.nan)[:, None] * D
        return X, ok

    def cast_block(self, O, D, spacing_px):
        """Hits of a block of rays: origins O (L,3) per line, directions D (L,S,3).

        ``spacing_px``: nominal ground distance per pixel step per metre of range
        (pixel size / focal length), for the irregularity test. Returns X (L,S,3) m
        (NaN where no hit) and ok (L,S).
        """
        L, S = D.shape[:2]
        surf = self.surface
        gsd_nom = spacing_px * max(float(np.median(O[:, 2])) - 0.5 * (surf.u_min + surf.u_max), 1.0)
        k = int(max(1, min(64, np.floor(self.lattice_fraction * surf.spacing / max(gsd_nom, 1e-6)))))
        il = np.unique(np.r_[np.arange(0, L, k), L - 1])
        js = np.unique(np.r_[np.arange(0, S, k), S - 1])
        Oc = np.broadcast_to(O[il][:, None, :], (il.size, js.size, 3)).reshape(-1, 3)
        Dc = D[np.ix_(il, js)].reshape(-1, 3)
        Xc, okc = self.first_hit(Oc, Dc)
        Xc = Xc.reshape(il.size, js.size, 3)
        okc = okc.reshape(il.size, js.size)
        Dl = D[np.ix_(il, js)]
        lamc = np.where(okc, np.sum((Xc - O[il][:, None, :]) * Dl, axis=-1) / np.sum(Dl * Dl, axis=-1), np.nan)
        rng_c = lamc * np.linalg.norm(Dl, axis=-1)
        # irregular lattice cells: neighbour hits farther apart than expected, or misses
        cell_bad = np.zeros((max(il.size - 1, 1), max(js.size - 1, 1)), bool)
        if il.size > 1:
            dist = np.linalg.norm(Xc[1:] - Xc[:-1], axis=-1)
            nom = np.diff(il)[:, None] * spacing_px * np.fmax(rng_c[1:], rng_c[:-1])
            bad = ~(dist <= self.irregular_factor * nom)
            edge = bad if js.size == 1 else bad[:, :-1] | bad[:, 1:]
            cell_bad[: edge.shape[0], : edge.shape[1]] |= edge
        if js.size > 1:
            dist = np.linalg.norm(Xc[:, 1:] - Xc[:, :-1], axis=-1)
            nom = np.diff(js)[None, :] * spacing_px * np.fmax(rng_c[:, 1:], rng_c[:, :-1])
            bad = ~(dist <= self.irregular_factor * nom)
            edge = bad if il.size == 1 else bad[:-1] | bad[1:]
            cell_bad[: edge.shape[0], : edge.shape[1]] |= edge
        # initial parameters: bilinear interpolation of the lattice's
        ci, wl = _lattice_weights(il, L)
        cj, ws = _lattice_weights(js, S)
        lam_s = lamc[:, cj] * (1.0 - ws) + lamc[:, np.minimum(cj + 1, js.size - 1)] * ws
        lam0 = lam_s[ci] * (1.0 - wl[:, None]) + lam_s[np.minimum(ci + 1, il.size - 1)] * wl[:, None]
        ci = np.minimum(ci, cell_bad.shape[0] - 1)
        cj = np.minimum(cj, cell_bad.shape[1] - 1)
        irregular = cell_bad[ci][:, cj] | ~np.isfinite(lam0)
        Ob = (O[:, 0:1], O[:, 1:2], O[:, 2:3])
        Db = (D[..., 0], D[..., 1], D[..., 2])
        lam = self._refine(Ob, Db, np.where(irregular, np.nan, lam0))
        failed = ~irregular & ~np.isfinite(lam)
        robust = np.flatnonzero((irregular | failed).ravel())
        X = np.stack([Ob[k] + lam * Db[k] for k in range(3)], axis=-1).reshape(-1, 3)
        if robust.size:
            Of = np.broadcast_to(O[:, None, :], (L, S, 3)).reshape(-1, 3)
            Xr, _ = self.first_hit(Of[robust], D.reshape(-1, 3)[robust])
            X[robust] = Xr
        ok = np.isfinite(X[:, 2])
        self.stats["rays"] += L * S + il.size * js.size
        self.stats["robust"] += int(robust.size) + il.size * js.size
        self.stats["guess_failed"] += int(np.count_nonzero(failed))
        return X.reshape(L, S, 3), ok.reshape(L, S)

    def _refine(self, O, D, lam0):
        """Hits near the guesses lam0 ((L,S), NaN: skip) of rays O + lam D (component
        tuples, broadcastable to (L,S)): the closed-form root in the guess's cell, else
        in the cell of one Newton step from it; NaN where both fail."""
        surf = self.surface
        nr, nc = surf.grid.shape
        oe, on, oz = O
        de, dn, dz = D
        lam = self._try_cell(O, D, lam0)
        redo = np.isfinite(lam0) & ~np.isfinite(lam)
        if redo.any():
            ii, jj = np.nonzero(redo)
            o1 = tuple(np.broadcast_to(x, lam0.shape)[ii, jj] for x in O)
            d1 = tuple(np.broadcast_to(x, lam0.shape)[ii, jj] for x in D)
            l = lam0[ii, jj]
            g, ge, gn = height_gradient(surf, o1[0] + l * d1[0], o1[1] + l * d1[1])
            l = l - (o1[2] + l * d1[2] - g) / (d1[2] - ge * d1[0] - gn * d1[1])
            lam[ii, jj] = self._try_cell(o1, d1, l)
        return lam

    def _try_cell(self, O, D, lam0, chunk=32768):
        """lam0 + the root of the ray re-based at lam0, in the cell holding P(lam0)
        (re-basing keeps the quadratic's extrapolation short: its small root is the
        hit). Processed in chunks that stay in the CPU cache."""
        surf = self.surface
        nr, nc = surf.grid.shape
        shape = np.shape(lam0)
        flat = [np.ascontiguousarray(np.broadcast_to(x, shape)).ravel() for x in (*O, *D, lam0)]
        oe, on, oz, de, dn, dz, l0 = flat
        out = np.full(l0.size, np.nan)
        for a in range(0, l0.size, chunk):
            b = min(l0.size, a + chunk)
            l = l0[a:b]
            d = (de[a:b], dn[a:b], dz[a:b])
            e = oe[a:b] + l * d[0]
            n = on[a:b] + l * d[1]
            z = oz[a:b] + l * d[2]
            with np.errstate(invalid="ignore"):
                c = np.floor((e - surf.e0) / surf.spacing)
                r = np.floor((n - surf.n0) / surf.spacing)
                inside = (c >= 0) & (c < nc - 1) & (r >= 0) & (r < nr - 1)
            c = np.where(inside, c, 0).astype(np.int64)
            r = np.where(inside, r, 0).astype(np.int64)
            mu = self.cell_hit((e, n, z), d, r, c)
            out[a:b] = np.where(inside, l + mu, np.nan)
        return out.reshape(shape)


def _lattice_weights(nodes, n):
    """Cell index and linear weight of every index 0..n-1 between sorted lattice nodes."""
    x = np.arange(n)
    if nodes.size == 1:
        return np.zeros(n, int), np.zeros(n)
    c = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    return c, (x - nodes[c]) / (nodes[c + 1] - nodes[c])


def _shift(G, a, axis):
    """Linear interpolation of G (with one halo element on both ends of ``axis``) at
    offsets a in [-1, 1] from the inner elements."""
    sl = [slice(None)] * G.ndim
    sl[axis] = slice(1, -1)
    inner = G[tuple(sl)]
    if a == 0:
        return inner
    sl[axis] = slice(2, None) if a > 0 else slice(0, -2)
    return (1.0 - abs(a)) * inner + abs(a) * G[tuple(sl)]


class StripRenderer:
    """Renders the channels of one strip (see module doc).

    ``model``: the TRUE PushbroomModel (true trajectory, lever arms, boresight, no
    corrections); ``surface``: truth TerrainSurface; ``radiance``: scene
    :class:`~threeline.core.simulation.scene.Radiance`; ``radiometry``:
    :class:`SensorRadiometry`; ``seed``: noise stream (with strip and channel index).
    """

    HALO = 3     # 2 lines for the PSF, 1 for footprint interpolation

    def __init__(self, model, surface, radiance, radiometry=None, seed=0, strip_index=0, block_lines=128,
                 caster=None, threads=2):
        self.model = model
        self.surface = surface
        self.radiance = radiance
        self.radiometry = radiometry or SensorRadiometry()
        self.seed = int(seed)
        self.strip_index = int(strip_index)
        self.block_lines = int(block_lines)
        self.caster = caster or RayCaster(surface)
        self.threads = threads
        self.n_fine = 8
        cam = model.camera
        self.spacing_px = cam.pixel_size_mm / cam.focal_length_mm

    def radiance_block(self, channel, l0, l1, caster=None):
        """Noise-free, PSF-blurred radiance (float32, (l1 - l0, detectors)) of lines
        l0..l1-1 of ``channel``."""
        cam = self.model.camera
        S = cam.channel(channel).detectors
        h = self.HALO
        lines = np.arange(l0 - h, l1 + h, dtype=float)
        samples = np.arange(-1, S + 1, dtype=float)
        X0, R = self.model.pose(lines)
        D = np.matmul(cam.ray_c(channel, samples)[None], np.swapaxes(R, 1, 2))
        X, ok = (caster or self.caster).cast_block(X0, D, self.spacing_px)
        GE, GN = np.ascontiguousarray(X[..., 0]), np.ascontiguousarray(X[..., 1])   # with halo
        rs = self.radiometry
        offs = (np.arange(rs.n_sub) + 0.5) / rs.n_sub - 0.5
        acc = np.zeros((GE.shape[0] - 2, S), np.float32)
        core = X[1:-1, 1:-1]
        tg = self.radiance.targets
        cand = None if tg is None else tg.candidates(core[..., 0], core[..., 1])
        for a in offs:
            Ea, Na = _shift(GE, a, 0), _shift(GN, a, 0)
            for b in offs:
                acc += self.radiance.reflectance(_shift(Ea, b, 1), _shift(Na, b, 1), cand)
        acc /= rs.n_sub ** 2
        if cand is not None and cand.any():
            # pixels near a plate: a fine footprint quadrature, so that the plate's edges
            # are integrated to 1/n_fine pixel (the centroid then follows the geometry)
            ii, jj = np.nonzero(cand)
            fine = (np.arange(self.n_fine) + 0.5) / self.n_fine - 0.5
            val = np.zeros(ii.size, np.float32)
            for a in fine:
                ra = ii + 1 + (1 if a > 0 else -1)
                for b in fine:
                    cb = jj + 1 + (1 if b > 0 else -1)
                    wa, wb = abs(a), abs(b)
                    e = ((1 - wa) * (1 - wb) * GE[ii + 1, jj + 1] + wa * (1 - wb) * GE[ra, jj + 1]
                         + (1 - wa) * wb * GE[ii + 1, cb] + wa * wb * GE[ra, cb])
                    n = ((1 - wa) * (1 - wb) * GN[ii + 1, jj + 1] + wa * (1 - wb) * GN[ra, jj + 1]
                         + (1 - wa) * wb * GN[ii + 1, cb] + wa * wb * GN[ra, cb])
                    val += self.radiance.reflectance(e, n)
            acc[ii, jj] = val / self.n_fine ** 2
        acc *= self.radiance.shading_at(self.surface, core[..., 0], core[..., 1])
        if rs.psf_sigma_px > 0:
            acc = cv2.GaussianBlur(acc, (0, 0), rs.psf_sigma_px, borderType=cv2.BORDER_REFLECT)
        return acc[h - 1: h - 1 + (l1 - l0)]

    def render_block(self, channel, l0, l1, channel_index=0, caster=None):
        """8-bit image (uint8, (l1 - l0, detectors)) of lines l0..l1-1, with noise."""
        rad = self.radiance_block(channel, l0, l1, caster)
        rs = self.radiometry
        dn = rs.dark_dn + rs.gain_dn * rad
        rng = np.random.default_rng([self.seed, self.strip_index, channel_index, l0])
        sigma = np.sqrt(np.maximum(dn, 0.0) * rs.e_per_dn + rs.read_noise_e ** 2) / rs.e_per_dn
        dn = dn + sigma * rng.standard_normal(dn.shape, dtype=np.float32)
        return np.clip(np.rint(dn), 0, 255).astype(np.uint8)

    def render(self, paths, n_lines=None, progress=None, compress="DEFLATE"):
        """Render every channel of ``paths`` (channel -> GeoTIFF path) for lines
        0..n_lines-1 (default the model's), block by block straight to disk, channels
        in ``threads`` parallel threads (numpy and OpenCV release the GIL; the noise of
        every block has its own seed, so the result does not depend on the order).
        ``progress``: a :class:`..progress.Progress` or feedback, polled while rendering
        (raises :class:`..errors.Canceled`; the partial files are removed). Returns the
        ray casting statistics."""
        progress = Progress.wrap(progress)
        n_lines = int(n_lines or self.model.n_lines)
        cam = self.model.camera
        names = list(paths)
        total = len(names) * n_lines
        done = [0]
        lock = threading.Lock()
        stop = threading.Event()
        casters = {ch: RayCaster(self.surface, self.caster.irregular_factor, self.caster.lattice_fraction)
                   for ch in names}

        def one_channel(ch):
            S = cam.channel(ch).detectors
            writer = BlockWriter(paths[ch], S, n_lines, compress=compress)
            try:
                for l0 in range(0, n_lines, self.block_lines):
                    if stop.is_set():
                        raise Canceled()
                    l1 = min(n_lines, l0 + self.block_lines)
                    writer.write(l0, self.render_block(ch, l0, l1, cam.channel_names.index(ch), casters[ch]))
                    with lock:
                        done[0] += l1 - l0
            except BaseException:
                writer.abort()
                raise
            writer.close()

        workers = max(1, min(int(self.threads), len(names)))
        with ThreadPoolExecutor(workers) as pool:
            futures = [pool.submit(one_channel, ch) for ch in names]
            try:
                while not all(f.done() for f in futures):
                    wait(futures, timeout=0.2, return_when=FIRST_EXCEPTION)
                    if any(f.done() and f.exception() is not None for f in futures):
                        stop.set()
                    if progress.canceled:
                        stop.set()
                        wait(futures)
                        progress.check()
                    with lock:
                        fraction = done[0] / total
                    progress.set(fraction)
                for f in futures:
                    f.result()
            except BaseException:
                stop.set()
                wait(futures)
                for p in paths.values():
                    for q in (p, p + ".aux.xml"):
                        if os.path.exists(q):
                            os.remove(q)
                raise
        stats = {"rays": 0, "robust": 0, "guess_failed": 0}
        for c in casters.values():
            for k in stats:
                stats[k] += c.stats[k]
        return stats


class BlockWriter:
    """A single-band Byte GeoTIFF (no georeference: rows = scan lines, docs/formats.md, section 4)
    written in row blocks."""

    def __init__(self, path, width, height, compress="DEFLATE"):
        self.path = os.fspath(path)
        opts = ["BIGTIFF=IF_SAFER", "BLOCKYSIZE=16"]
        if compress:
            opts += [f"COMPRESS={compress}", "PREDICTOR=2", "ZLEVEL=4"]
        self.ds = gdal.GetDriverByName("GTiff").Create(self.path, int(width), int(height), 1, gdal.GDT_Byte, opts)
        self.band = self.ds.GetRasterBand(1)

    def write(self, row, block):
        self.band.WriteArray(block, 0, int(row))

    def close(self):
        self.ds.FlushCache()
        self.band = self.ds = None

    def abort(self):
        self.band = self.ds = None
        for p in (self.path, self.path + ".aux.xml"):
            if os.path.exists(p):
                os.remove(p)
