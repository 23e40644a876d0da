"""Simulator rendering: exact first-hit ray casting, re-projection of rendered pixels,
radiometry, block-wise writing, determinism and cancel."""
import numpy as np
import pytest
from osgeo import gdal, osr

from threeline.core.geodesy.crs import MissionCrs
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.line_times import LineTimes
from threeline.core.geometry.projection import OK, ground_to_image
from threeline.core.geometry.sensor_model import PushbroomModel
from threeline.core.errors import Canceled
from feedback import Feedback
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.presets import DATA_DIR, dpa_camera
from threeline.core.simulation.render import RayCaster, SensorRadiometry, StripRenderer
from threeline.core.simulation.scene import Radiance, place_terrain
from threeline.core.simulation.targets import TargetField
from threeline.core.simulation.texture import TextureMosaic
from threeline.core.geometry.terrain import Dem, TerrainSurface
from threeline.core.geometry.trajectory import TrajectoryInterpolator

PHOTOS = [f"{DATA_DIR}/texture/seneca_IMG_04{k}.jpg" for k in ("47", "50", "52")]
BINNING = 24            # 500 detectors of 240 um: the DPA field of view at 6 m GSD
GSD = 6.0
N_LINES = 600


def _frame():
    crs = MissionCrs("EPSG:32611")
    lat, lon, _ = crs.crs_to_geodetic(394000.0, 3798000.0, 0.0)
    return LocalFrame(lat[0], lon[0], 300.0)


def _model(frame, surface_height=300.0, seed=3):
    cam = dpa_camera(BINNING)
    L = N_LINES * GSD
    fl = straight_line_flight(frame, (-L / 2, 0.0), 90.0, L, surface_height + 2000.0, 70.0, Turbulence(), seed=seed)
    lt = LineTimes(t0=fl.t_line_start, dt=GSD / 70.0, n_lines=N_LINES)
    return PushbroomModel(cam, lt, TrajectoryInterpolator(fl.trajectory(rate_hz=200.0), frame), (0.1, 0.0, 0.15),
                          (0.3, 0.0, -1.5), np.radians([0.2, -0.15, 0.3]), n_lines=N_LINES)


@pytest.fixture(scope="module")
def scene():
    frame = _frame()
    _, surface, _ = place_terrain(f"{DATA_DIR}/dem/bigtujunga.tif", frame, (-4000, -3000, 4000, 3000), 300.0, 1.0)
    return frame, surface, _model(frame)


def _rays(model, ch, l0, l1):
    lines = np.arange(l0, l1, dtype=float)
    samples = np.arange(model.camera.channel(ch).detectors, dtype=float)
    X0, R = model.pose(lines)
    D = np.matmul(model.camera.ray_c(ch, samples)[None], np.swapaxes(R, 1, 2))
    return lines, samples, X0, D


def _brute_first_hit(surface, O, D, step=0.25):
    """Independent reference: sample every ray in 0.25 m steps from above the terrain's
    top to below its bottom, take the first sample below the surface, then bisect."""
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    lo = (O[:, 2] - surface.u_max - 1.0) / -D[:, 2]
    hi = (O[:, 2] - surface.u_min + 1.0) / -D[:, 2]
    n = int(np.ceil(np.max(hi - lo) / step)) + 1
    lam = lo[:, None] + step * np.arange(n)[None, :]
    P = O[:, None, :] + lam[..., None] * D[:, None, :]
    f = P[..., 2] - surface.height_m(P[..., 0], P[..., 1])
    below = (f <= 0) & (lam <= hi[:, None])
    found = below.any(axis=1)
    i = np.argmax(below, axis=1)
    a, b = lam[np.arange(len(O)), np.maximum(i - 1, 0)], lam[np.arange(len(O)), i]
    for _ in range(50):
        c = 0.5 * (a + b)
        p = O + c[:, None] * D
        above = p[:, 2] - surface.height_m(p[:, 0], p[:, 1]) > 0
        a, b = np.where(above, c, a), np.where(above, b, c)
    X = O + (0.5 * (a + b))[:, None] * D
    X[~found] = np.nan
    # the ray comes out of the terrain again behind its first hit: what lies there is hidden
    after = np.arange(n)[None, :] > i[:, None]
    hidden_behind = found & np.any(after & (f > 0) & (lam <= hi[:, None]), axis=1)
    return X, hidden_behind


@pytest.mark.parametrize("channel", ["forward", "nadir", "backward"])
def test_cast_block_equals_the_robust_marcher(scene, channel):
    frame, surface, model = scene
    _, _, X0, D = _rays(model, channel, 200, 260)
    caster = RayCaster(surface)
    X, ok = caster.cast_block(X0, D, model.camera.pixel_size_mm / model.camera.focal_length_mm)
    Xr, okr = surface.intersect(np.broadcast_to(X0[:, None], D.shape).reshape(-1, 3), D.reshape(-1, 3))
    assert ok.all() and okr.all()
    d = np.linalg.norm(X.reshape(-1, 3) - Xr, axis=1)
    assert np.max(d) < 1e-5
    # most rays were solved from the lattice guess in closed form, not marched (at this
    # coarse GSD the lattice itself is every second ray in both directions: 1/4)
    assert caster.stats["robust"] < 0.3 * caster.stats["rays"]
    # every hit lies on the surface
    np.testing.assert_allclose(X[..., 2], surface.height_m(X[..., 0], X[..., 1]), atol=1e-6)


def test_occlusion_first_hit_on_a_steep_ridge():
    """A 250 m high, 60 m wide ridge across the track: the backward view is partly
    hidden behind it; the caster must return the first hit (independent brute force)."""
    frame = _frame()
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32611)
    crs = MissionCrs("EPSG:32611", frame)
    x0, y0 = crs.m_to_crs(np.array([[0.0, 0.0, 0.0]]))[0, :2]
    xs = np.arange(-3000, 3000, 20.0)
    X, Y = np.meshgrid(xs, xs[::-1])
    ridge = 250.0 * np.exp(-0.5 * ((X - 300.0) / 25.0) ** 2)
    arr = 300.0 + ridge + 0.01 * Y
    dem = Dem(arr, (x0 + xs[0] - 10.0, 20.0, 0.0, y0 + xs[-1] + 10.0, 0.0, -20.0), srs.ExportToWkt())
    surface = TerrainSurface(dem, frame, spacing=20.0, bounds_m=(-2500, -2000, 2500, 2000))
    model = _model(frame, seed=5)
    caster = RayCaster(surface)
    hidden = 0
    for ch in ("backward", "forward", "nadir"):
        for l0 in range(0, N_LINES, 120):
            _, _, X0, D = _rays(model, ch, l0, l0 + 60)
            Xc, ok = caster.cast_block(X0, D, model.camera.pixel_size_mm / model.camera.focal_length_mm)
            # rays near the ridge (where occlusion can happen): compare with brute force
            near = np.abs(Xc[..., 0] - 300.0) < 800.0
            idx = np.flatnonzero(near.ravel())[::17]
            if not idx.size:
                continue
            O = np.broadcast_to(X0[:, None], D.shape).reshape(-1, 3)[idx]
            ref, behind = _brute_first_hit(surface, O, D.reshape(-1, 3)[idx])
            got = Xc.reshape(-1, 3)[idx]
            err = np.linalg.norm(got - ref, axis=1)
            if not np.nanmax(err) < 1e-4:
                k = int(np.nanargmax(err))
                raise AssertionError(f"{ch}: {err[k]} m, got {got[k]} ref {ref[k]} origin {O[k]} "
                                     f"dir {D.reshape(-1, 3)[idx][k]}")
            hidden += int(np.count_nonzero(behind))
    assert hidden > 20       # the scene really has occlusions


def test_rendered_pixels_reproject_to_their_own_line_and_detector(scene):
    frame, surface, model = scene
    caster = RayCaster(surface)
    for ch in ("forward", "nadir", "backward"):
        lines, samples, X0, D = _rays(model, ch, 300, 310)
        X, ok = caster.cast_block(X0, D, model.camera.pixel_size_mm / model.camera.focal_length_mm)
        L, S = np.meshgrid(lines, samples, indexing="ij")
        pick = (slice(None, None, 3), slice(None, None, 17))
        Xp, Lp, Sp = X[pick].reshape(-1, 3), L[pick].ravel(), S[pick].ravel()
        ln, sm, fl = ground_to_image(model, ch, Xp, line_guess=Lp + 2.0, surface=surface)
        assert np.all(fl == OK)
        assert np.max(np.abs(ln - Lp)) < 1e-6 and np.max(np.abs(sm - Sp)) < 1e-6


@pytest.fixture(scope="module")
def renderer(scene):
    frame, surface, model = scene
    tex = TextureMosaic(PHOTOS, GSD / 2)
    pts = np.array([[-800.0, 0.0], [0.0, 300.0], [600.0, -400.0]])
    rad = Radiance(tex, TargetField(pts, 3 * GSD, margin_m=3 * GSD))
    return StripRenderer(model, surface, rad, SensorRadiometry(), seed=11, block_lines=50, threads=2)


def test_render_block_radiometry_and_determinism(renderer):
    a = renderer.render_block("nadir", 100, 150, 1)
    b = renderer.render_block("nadir", 100, 150, 1)
    d = np.abs(a.astype(int) - b.astype(int))      # a last-bit ray difference may flip a rounding
    assert d.max() <= 1 and np.count_nonzero(d) <= 2
    assert a.dtype == np.uint8 and a.shape == (50, 500)
    rs = renderer.radiometry
    clean = rs.dark_dn + rs.gain_dn * renderer.radiance_block("nadir", 100, 150)
    resid = a.astype(float) - clean
    sigma = np.sqrt(clean * rs.e_per_dn + rs.read_noise_e ** 2) / rs.e_per_dn
    # photon + read noise (plus 1/12 DN^2 quantization), unbiased
    assert abs(resid.mean()) < 0.05
    assert np.std(resid / np.sqrt(sigma ** 2 + 1 / 12.0)) == pytest.approx(1.0, abs=0.05)
    other = StripRenderer(renderer.model, renderer.surface, renderer.radiance, rs, seed=12)
    assert np.any(other.render_block("nadir", 100, 150, 1) != a)
    # airborne-image statistics: mid-grey scene with texture, no clipping
    assert 60 < a.mean() < 170 and a.std() > 8 and (a == 255).mean() < 0.01


def test_render_writes_blocks_to_disk_and_cancel_removes_files(renderer, tmp_path):
    paths = {ch: str(tmp_path / f"{ch}.tif") for ch in ("forward", "nadir")}
    fb = Feedback()
    renderer.render(paths, n_lines=120, progress=fb)
    assert fb.values and fb.values[-1] == pytest.approx(100.0)
    ds = gdal.Open(paths["nadir"])
    assert (ds.RasterYSize, ds.RasterXSize) == (120, 500)
    np.testing.assert_array_equal(ds.GetRasterBand(1).ReadAsArray()[50:100], renderer.render_block("nadir", 50, 100, 1))
    ds = None
    paths2 = {ch: str(tmp_path / f"c_{ch}.tif") for ch in ("forward", "nadir")}
    with pytest.raises(Canceled):
        renderer.render(paths2, n_lines=600, progress=Feedback(cancel_after_polls=1))
    assert not any((tmp_path / f"c_{ch}.tif").exists() for ch in ("forward", "nadir"))
