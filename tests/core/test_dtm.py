"""threeline:dtm in core: dense matching primitives on synthetic pairs, the per-cell
median, hole filling, and the DTM of a ``mini`` mission (1200 lines: 1.7 km of triple
overlap, to keep the suite's time) with its truth calibration
against the truth DEM (open terrain, steep slopes and low-contrast cells apart),
coverage of the triple overlap derived on the truth terrain, band 2 against the
errors, the POINTS layer, errors and cancel."""
from __future__ import annotations

import tempfile

import cv2
import numpy as np
import pytest
from osgeo import gdal, ogr
from feedback import Feedback
from sim_fixtures import SMOOTH, make_mission, simulation_json

from threeline.core.errors import Canceled, InputError, OutputError
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.matching.dense import SgbmSettings, chain_disparity, match_pair
from threeline.core.products import dtm as D
from threeline.core.products.dtm_check import dtm_against_reference, triple_overlap_on_terrain
from threeline.core.products.ortho import OrthoGrid

_CACHE = {}


def _mini_dtm(folder, out_dir):
    if "mini" not in _CACHE:
        out, pts = out_dir / "mini_dtm.tif", out_dir / "mini_points.gpkg"
        s = D.dtm(folder, out, calibration=str(folder / "truth" / "calibration.json"), points=pts)
        _CACHE["mini"] = (out, pts, s)
    return _CACHE["mini"]


@pytest.fixture(scope="module")
def dtm_mission(tmp_path_factory):
    """The ``mini`` preset (seed 7, turbulent flight) cut to 1200 lines."""
    return make_mission(tmp_path_factory, "dtm", n_lines=1200, n_points=40)


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("dtm")


# --------------------------------------------------------------------------- primitives
def _texture(rows, cols, seed=3):
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.uniform(0, 255, (rows, cols)).astype(np.float32), (0, 0), 1.2)
    return t


def _shifted_pair(rows, cols, d_true):
    """(left, right) 8-bit textures with right(x - d_true) = left(x)."""
    base = _texture(rows, cols + 40)
    x = np.arange(cols, dtype=np.float32)
    # left(x) = base(x + 20), right(x) = base(x + 20 + d): right(x - d) = left(x)
    mx_l = np.broadcast_to(x + 20, (rows, cols)).astype(np.float32)
    my = np.broadcast_to(np.arange(rows, dtype=np.float32)[:, None], (rows, cols)).astype(np.float32)
    left = cv2.remap(base, mx_l, my, cv2.INTER_CUBIC)
    right = cv2.remap(base, mx_l + d_true, my, cv2.INTER_CUBIC)
    return np.clip(left, 0, 255).astype(np.uint8), np.clip(right, 0, 255).astype(np.uint8)


def test_match_pair_with_opencvs_left_right_check():
    """lr_check="sgbm" (OpenCV's disp12MaxDiff, one SGBM run): the same sub-pixel
    disparity; a range without the true disparity lets more through than the mirrored
    second run does (a weaker mismatch filter, docs/dtm.md), but still rejects most."""
    rows, cols, d_true = 200, 300, 7.4
    l8, r8 = _shifted_pair(rows, cols, d_true)
    valid = np.ones((rows, cols), bool)
    d = match_pair(l8, r8, valid, valid, 0.0, 20.0, SgbmSettings(lr_check="sgbm"))
    inner = d[20:-20, 40:-20]
    assert np.isfinite(inner).mean() > 0.95
    assert abs(np.nanmedian(inner) - d_true) < 0.15
    bad = [np.isfinite(match_pair(l8, r8, valid, valid, 12.0, 30.0, SgbmSettings(lr_check=c))[20:-20, 40:-20]).mean()
           for c in ("sgbm", "mirrored")]
    assert bad[1] < bad[0] < 0.3
    with pytest.raises(ValueError, match="lr_check"):
        match_pair(l8, r8, valid, valid, 0.0, 20.0, SgbmSettings(lr_check="both"))


def test_match_pair_recovers_a_known_subpixel_disparity():
    rows, cols, d_true = 200, 300, 7.4
    l8, r8 = _shifted_pair(rows, cols, d_true)
    valid = np.ones((rows, cols), bool)
    d = match_pair(l8, r8, valid, valid, 0.0, 20.0)
    inner = d[20:-20, 40:-20]
    assert np.isfinite(inner).mean() > 0.95
    assert abs(np.nanmedian(inner) - d_true) < 0.15
    # a range that excludes the true disparity gives (almost) nothing that passes
    d_bad = match_pair(l8, r8, valid, valid, 12.0, 30.0)
    assert np.isfinite(d_bad[20:-20, 40:-20]).mean() < 0.2


def test_chain_disparity_adds_along_the_row():
    d_ab = np.full((2, 10), 2.0, np.float32)
    d_bc = np.tile(np.arange(10, dtype=np.float32), (2, 1))
    c = chain_disparity(d_ab, d_bc)
    # at x, b's column x - 2, d_bc there = x - 2
    assert np.allclose(c[:, 2:], 2.0 + np.arange(8))
    assert np.isnan(c[:, :2]).all()


def test_cell_medians_match_numpy():
    rng = np.random.default_rng(0)
    cell = rng.integers(0, 50, 2000)
    z, s = rng.normal(100, 5, 2000), rng.uniform(0.1, 1, 2000)
    H, S = D.cell_medians(cell, z, s, 60)
    for k in range(60):
        sel = cell == k
        if sel.any():
            assert H[k] == pytest.approx(np.median(z[sel]), abs=1e-4)
            assert S[k] == pytest.approx(np.median(s[sel]), abs=1e-5)
        else:
            assert H[k] == D.NODATA and S[k] == D.NODATA


def test_fill_holes_marks_filled_cells(tmp_path):
    grid = OrthoGrid(1000.0, 2000.0, 2.0, 40, 30)
    wkt = _utm_wkt()
    raw = tmp_path / "raw.tif"
    ds = gdal.GetDriverByName("GTiff").Create(str(raw), grid.cols, grid.rows, 2, gdal.GDT_Float32)
    ds.SetGeoTransform(grid.geotransform)
    ds.SetProjection(wkt)
    yy, xx = np.mgrid[0:grid.rows, 0:grid.cols]
    H = (100 + 0.5 * xx + 0.2 * yy).astype(np.float32)
    S = np.full(H.shape, 0.3, np.float32)
    hole = (abs(xx - 20) < 4) & (abs(yy - 15) < 3)
    H[hole] = S[hole] = D.NODATA
    for b, a in ((1, H), (2, S)):
        ds.GetRasterBand(b).SetNoDataValue(D.NODATA)
        ds.GetRasterBand(b).WriteArray(a)
    ds = None
    # the area: the left three quarters of the grid (the hole lies inside)
    area = ogr.CreateGeometryFromWkt("POLYGON ((1000 2000, 1060 2000, 1060 1940, 1000 1940, 1000 2000))")
    out = tmp_path / "dtm.tif"
    filled, covered, inside, spikes = D._publish(str(raw), grid, wkt, str(out), area, True,
                                                 {"THREELINE_PRODUCT": "dtm"}, D.DtmSettings(), None)
    o = gdal.Open(str(out))
    H2, S2 = o.GetRasterBand(1).ReadAsArray(), o.GetRasterBand(2).ReadAsArray()
    assert filled == hole.sum() and (S2 == D.FILLED).sum() == hole.sum()
    assert np.all(S2[hole] == D.FILLED) and np.all(S2[~hole] == 0.3)
    # inverse-distance fill of a plane: close to it
    assert np.max(np.abs(H2[hole] - (100 + 0.5 * xx + 0.2 * yy)[hole])) < 2.0
    assert inside == 30 * 30 and covered == inside - hole.sum() and spikes == 0


def _surface_with_spikes(rows=120, cols=160, seed=5):
    """(heights, valid, spikes) of a 6 m-cell DTM: a plane, a slope of 55 deg along both
    axes (8.6 m per cell along each, 64 deg down its fall line), 0.3 m noise, a hole;
    spikes: one cell +300 m, a pair +50 m, a 3 x 3 patch +40 m, an island of 4 cells in
    the hole -280 m, and one lone cell in the hole at the surface's height (no neighbour
    vouches for it: removed too). Not spikes: a 5 x 5 patch +40 m (25 cells: a blob of
    the surface's size to the filter)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    h = 300 + 0.1 * 6 * xx + np.where(xx > 100, (xx - 100 + yy) * 6 * np.tan(np.radians(55)), 0.0)
    h += rng.normal(0, 0.3, h.shape)
    valid = np.ones(h.shape, bool)
    valid[60:80, 20:40] = False
    spikes = np.zeros(h.shape, bool)
    for (r, c, dr, dc, dh) in ((10, 10, 1, 1, 300), (20, 30, 1, 2, 50), (40, 50, 3, 3, 40), (65, 25, 2, 2, -280)):
        h[r:r + dr, c:c + dc] += dh
        spikes[r:r + dr, c:c + dc] = True
        valid[r:r + dr, c:c + dc] = True
    valid[75, 35] = spikes[75, 35] = True
    h[90:95, 60:65] += 40
    return h, valid, spikes


def test_spike_mask_removes_blobs_off_the_surface():
    from threeline.core.products.dtm_spikes import max_step_m, spike_mask
    h, valid, spikes = _surface_with_spikes()
    step = max_step_m(6.0, 0.3)
    assert step == pytest.approx(12.0)
    m = spike_mask(h, valid, step)
    assert np.array_equal(m, spikes), (np.argwhere(m & ~spikes), np.argwhere(spikes & ~m))
    # the steep slope and the 25-cell patch stand; a step bound below the slope's breaks it up
    assert not m[:, 100:].any() and not m[90:95, 60:65].any()
    assert spike_mask(h, valid, 8.0)[:, 101:].mean() > 0.9


def test_remove_spikes_by_windows_equals_the_whole_grid(tmp_path):
    """remove_spikes on a tiled raster in 64-cell windows (halo 32) removes exactly the
    cells spike_mask finds on the whole array, in both bands, and counts them."""
    from threeline.core.products.dtm_spikes import max_step_m, remove_spikes, spike_mask
    h, valid, spikes = _surface_with_spikes(rows=300, cols=230, seed=8)
    rng = np.random.default_rng(2)
    r, c = rng.integers(0, 300, 60), rng.integers(0, 230, 60)
    h[r, c] += rng.choice([-1, 1], 60) * rng.uniform(20, 400, 60)        # lone spikes across window edges
    H = np.where(valid, h, D.NODATA).astype(np.float32)
    S = np.where(valid, 0.3, D.NODATA).astype(np.float32)
    path = tmp_path / "raw.tif"
    ds = gdal.GetDriverByName("GTiff").Create(str(path), 230, 300, 2, gdal.GDT_Float32, ["TILED=YES"])
    for b, a in ((1, H), (2, S)):
        ds.GetRasterBand(b).SetNoDataValue(D.NODATA)
        ds.GetRasterBand(b).WriteArray(a)
    expect = spike_mask(H.astype(float), valid, max_step_m(6.0, 0.3))
    assert expect.sum() >= spikes.sum() + 40
    n = remove_spikes(ds, D.NODATA, 6.0, block=64)
    H2, S2 = ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray()
    ds = None
    assert n == expect.sum()
    assert np.array_equal(H2 == D.NODATA, ~valid | expect) and np.array_equal(S2 == D.NODATA, ~valid | expect)
    assert np.array_equal(H2[valid & ~expect], H[valid & ~expect])


def _utm_wkt():
    from osgeo import osr
    s = osr.SpatialReference()
    s.ImportFromEPSG(32611)
    return s.ExportToWkt()


# --------------------------------------------------------------------------- the mini DTM
@pytest.mark.timeout(1500)
def test_dtm_against_truth(dtm_mission, out_dir):
    folder, _ = dtm_mission
    out, pts, s = _mini_dtm(folder, out_dir)
    gsd = simulation_json(folder)["parameters"]["gsd_m"]
    ds = gdal.Open(str(out))
    md = ds.GetMetadata()
    assert md["THREELINE_PRODUCT"] == "dtm" and md["THREELINE_STRIP"] == "strip01"
    assert md["THREELINE_CALIBRATION"].startswith("calibration.json sha256=")
    gt = ds.GetGeoTransform()
    assert gt[2] == 0 and gt[4] == 0 and gt[1] == pytest.approx(2 * s["rectified_pixel_m"]) and gt[5] == -gt[1]
    assert ds.RasterCount == 2 and ds.GetRasterBand(1).DataType == gdal.GDT_Float32
    assert ds.GetRasterBand(1).GetNoDataValue() == D.NODATA and ds.GetRasterBand(2).GetNoDataValue() == D.NODATA
    assert "32611" in ds.GetSpatialRef().GetAuthorityCode(None)
    ds = None
    r = dtm_against_reference(out, folder / "truth" / "dem.tif", folder / "truth" / "ortho.tif")
    m = load_mission(folder)
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    area = triple_overlap_on_terrain(model, m.mission_crs(), out, folder / "truth" / "dem.tif")
    cov = dtm_against_reference(out, folder / "truth" / "dem.tif", area=area)["coverage"]
    print("mini DTM:", {k: r[k] for k in ("open", "steep", "low_contrast", "coverage", "normalized_rms")},
          "coverage on the truth terrain", cov, "gsd", gsd)
    assert r["open"]["n"] > 10000
    assert r["open"]["rmse_m"] <= 0.3 * gsd
    assert abs(r["open"]["mean_m"]) < 0.1 * gsd
    # few cells of this terrain (SRTM 30 m) are steeper than 30 deg: reported, not graded
    assert r["steep"]["n"] >= 10 and r["steep"]["rmse_m"] is not None
    # issue 12: 90 % of the triple overlap (on the truth terrain; the metadata's is conservative)
    assert cov >= 0.90 and r["coverage"] >= 0.90
    assert 0.5 <= r["normalized_rms"] <= 2.0
    assert r["filled"] == 0 and s["filled_cells"] == 0
    # each tile searched the heights of the ground points near it (margin 30 m, not 50 m:
    # this terrain spans 350 m under every tile of the mini strip), narrower than the strip's
    g_lo, g_hi = s["height_range_m"]
    assert s["tiles"] == len(s["tile_height_ranges_m"]) >= 2
    for (lo, hi), fb in zip(s["tile_height_ranges_m"], s["tile_disparities_fb"]):
        assert g_lo <= lo < hi <= g_hi and hi - lo < g_hi - g_lo - 20.0


def test_dtm_points_layer_reopens_with_z(dtm_mission, out_dir):
    folder, _ = dtm_mission
    out, pts, s = _mini_dtm(folder, out_dir)
    ds = ogr.Open(str(pts))          # kept alive while its layer is read
    lyr = ds.GetLayer(0)
    n = lyr.GetFeatureCount()
    assert 0.1 * s["cells"] < n <= s["points"]
    dds = gdal.Open(str(out))
    H, gt = dds.ReadAsArray()[0], dds.GetGeoTransform()
    dz = []
    for i, f in enumerate(lyr):
        if i > 5000:
            break
        g = f.GetGeometryRef()
        assert g.GetZ() == pytest.approx(f.GetField("z")) and f.GetField("sigma_z") > 0
        c, r = int((g.GetX() - gt[0]) / gt[1]), int((g.GetY() - gt[3]) / gt[5])
        # points beyond the DTM's extent (the triple overlap's envelope) are in the layer too
        if 0 <= r < H.shape[0] and 0 <= c < H.shape[1] and H[r, c] != D.NODATA:
            dz.append(g.GetZ() - H[r, c])
    assert len(dz) > 100 and np.median(np.abs(dz)) < 1.0          # a point near its cell's median


# --------------------------------------------------------------------------- errors, cancel
def test_dtm_bad_inputs_name_the_problem(dtm_mission, tmp_path):
    folder, _ = dtm_mission
    with pytest.raises(InputError, match="no strip 'nope'"):
        D.dtm(folder, tmp_path / "a.tif", strip="nope")
    with pytest.raises(Exception, match="missing: mission file not found"):
        D.dtm(tmp_path / "missing", tmp_path / "a.tif")
    with pytest.raises(OutputError, match="inside the mission"):
        D.dtm(folder, folder / "dtm.tif")
    with pytest.raises(OutputError, match="POINTS"):
        D.dtm(folder, tmp_path / "a.tif", points=tmp_path / "p.csv")
    with pytest.raises(InputError, match="PIXEL_SIZE"):
        D.dtm(folder, tmp_path / "a.tif", pixel_size=-1.0)
    assert not (tmp_path / "a.tif").exists()


def test_cancel_leaves_no_file(dtm_mission, tmp_path, monkeypatch):
    folder, _ = dtm_mission
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = tmp_path / "out"
    out.mkdir()
    fb = Feedback(cancel_on_text="DTM: rectifying nadir")
    with pytest.raises(Canceled):
        D.dtm(folder, out / "c.tif", points=out / "p.gpkg", pixel_size=12.0, progress=fb)
    assert any("rectifying forward" in t for t in fb.texts)
    assert list(out.iterdir()) == []
    assert list(scratch.iterdir()) == []


def test_tile_height_range_from_the_points_near_the_tile():
    from threeline.core.products.rectified_grid import RectifiedGrid
    grid = RectifiedGrid(cols=400, rows=400, pixel_size=1.0, track=0.7, origin=(1000.0, 2000.0), plane_h=0.0)
    st = D.DtmSettings(tile_margin_m=10.0, height_margin_rel=0.25, tile_near=0.5, tile_min_points=3)
    x, y = grid.xy(np.array([50.0, 60.0, 70.0, 300.0]), np.array([50.0, 60.0, 70.0, 300.0]))
    pts = np.column_stack([x, y, [100.0, 120.0, 110.0, 500.0]])
    # the tile 0..100 x 0..100: the first three points (100..120 m) +- (10 + 0.25 * 20) m;
    # the fourth is 200 px away (near = 50 px)
    lo, hi, src = D.tile_height_range(grid, (0, 100, 0, 100), pts, (0.0, 1000.0), st)
    assert (lo, hi) == pytest.approx((85.0, 135.0)) and src.startswith("3 ")
    # cut to the strip's range
    assert D.tile_height_range(grid, (0, 100, 0, 100), pts, (90.0, 130.0), st)[:2] == (90.0, 130.0)
    # too few points near: the strip's range, said so
    lo, hi, src = D.tile_height_range(grid, (280, 320, 280, 320), pts, (0.0, 1000.0), st)
    assert (lo, hi) == (0.0, 1000.0) and "strip's range" in src and "1 points" in src


def _tile_context(folder):
    from threeline.core.products.rectified_grid import rectified_grid
    from threeline.core.products.rectify import nadir_gsd
    m = load_mission(folder)
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    crs = m.mission_crs()
    plane_h = float(np.mean(D.height_range(m)))
    grid = rectified_grid(model, plane_h, nadir_gsd(model, crs, plane_h), crs)
    return D._TileContext(model, crs, grid, {})


def test_map_start_starts_the_back_projection_at_the_exact_lines(tmp_path_factory, dtm_mission):
    """MapStart (the rectification's line map, rectify.indirect_map32, interpolated
    bilinearly at sub-pixel positions) against the exact lines of random plane points: on a
    smooth flight and on the turbulent mini strip (whose map the node spline of the former
    LineGuess found 2-5 lines rough) far closer than the line predictor, NaN in the folds
    (where the back-projection runs the window search) and outside its window, and Newton
    from it reaches the same roots. (On the mini strip the line map
    bends within a pixel near its folds: the bilinear start is then a few hundredths of a
    line off, at whole pixels 0.002-0.01.)"""
    folder, _ = make_mission(tmp_path_factory, "smooth_geometry", n_lines=1100, n_points=60, turbulence=SMOOTH,
                             render_images=False)
    rng = np.random.default_rng(5)
    for name, ctx, p99 in (("smooth", _tile_context(folder), 0.01), ("mini", _tile_context(dtm_mission[0]), 0.1)):
        for ch in D.CHANNELS:
            geom = ctx.geoms[ch]
            cols = rng.uniform(0.3 * ctx.grid.cols, 0.7 * ctx.grid.cols, 4000)
            rows = rng.uniform(0.1 * ctx.grid.rows, 0.9 * ctx.grid.rows, 4000)
            exact, samples, double = geom.solve(cols, rows)
            ok = geom.valid(exact, samples) & ~double
            ms = D.MapStart(geom, cols, rows)
            guess = ms(cols, rows)
            # none in the folds (the window search's there), one wherever more than 2 px from a fold
            fold = geom.in_fold(cols)
            assert np.isnan(guess[fold]).all() and (name == "mini") == fold.any(), (name, ch)
            has = ok & ~fold & np.isfinite(guess)
            assert not (ok & ~has & ~geom.in_fold(cols, pad=2.0)).any() and has.sum() > 1500, (name, ch)
            err = np.abs(guess[has] - exact[has])
            pred = np.abs(geom.predict_lines(cols[has], rows[has]) - exact[has])
            assert np.percentile(err, 99) < p99 and np.median(err) < 0.01 * np.median(pred), (name, ch)
            lines, samples2, _ = geom.solve(cols, rows, guess=guess)
            np.testing.assert_allclose(lines[ok], exact[ok], rtol=0, atol=1e-7)
            np.testing.assert_allclose(samples2[ok], samples[ok], rtol=0, atol=1e-6)
            # outside the window of the points it was made for: no start (the predictor)
            assert np.isnan(ms(np.array([cols.min() - 2, cols.mean()]), np.array([rows.mean(), rows.max() + 2]))).all()


def test_intersection_from_the_map_starts_gives_the_newton_points(tmp_path_factory, dtm_mission):
    """intersect_matches with the MapStart lines (one secant step where it is short, else
    Newton) against the same matches back-projected by Newton from the line predictor:
    plane points seen by all three channels (the same pixel in each rectified image) give
    the same points to 0.1 mm (the secant step's 1e-5 line on the 3 m pixels of the turbulent
    mini strip; the intersection's own tolerance is 1 mm) and the plane point itself to 1 mm,
    on a smooth flight and on the mini strip (folds: Newton and the fold search), and the
    same again with the fold rays solved beforehand (:func:`dtm.fold_rays`)."""
    folder, _ = make_mission(tmp_path_factory, "smooth_geometry", n_lines=1100, n_points=60, turbulence=SMOOTH,
                             render_images=False)
    rng = np.random.default_rng(11)
    st = D.DtmSettings()
    for name, ctx in (("smooth", _tile_context(folder)), ("mini", _tile_context(dtm_mission[0]))):
        cols = np.round(rng.uniform(0.2 * ctx.grid.cols, 0.8 * ctx.grid.cols, 6000))
        rows = np.round(rng.uniform(0.1 * ctx.grid.rows, 0.9 * ctx.grid.rows, 6000))
        seen = np.ones(cols.size, bool)
        for ch in D.CHANNELS:
            lines, samples, double = ctx.geoms[ch].solve(cols, rows)
            seen &= ctx.geoms[ch].valid(lines, samples) & ~double
        cols, rows = cols[seen], rows[seen]
        assert cols.size > 500, name
        starts = {ch: D.MapStart(ctx.geoms[ch], cols, rows) for ch in D.CHANNELS}
        args = (ctx.models, ctx.model.name, ctx.geoms, cols, rows, cols, cols, st, ctx.crs)
        xyz, sz, rmse = D.intersect_matches(*args, guesses=starts)
        ref, sz_ref, _ = D.intersect_matches(*args)
        assert np.isfinite(sz).all() and np.isfinite(sz_ref).all(), name
        assert np.abs(xyz - ref).max() < 1e-4 and np.abs(sz - sz_ref).max() < 1e-4, name
        # the rays in folds solved beforehand for all the points (tile_points' way): the same
        folds = {ch: D.fold_rays(ctx.geoms[ch], cols, rows) for ch in D.CHANNELS}
        assert (name == "mini") == any(f["fold"].any() for f in folds.values()), name
        xyz_f, sz_f, _ = D.intersect_matches(*args, guesses=starts, folds=folds)
        np.testing.assert_array_equal(xyz_f, xyz)
        np.testing.assert_array_equal(sz_f, sz)
        truth = ctx.crs.m_to_crs(ctx.geoms["nadir"].lattice.points(cols, rows))
        assert np.abs(xyz - truth).max() < 1e-3 and rmse.max() < 0.01, name


def test_block_medians_pick_the_median_match():
    d = np.array([[1.0, 5.0, np.nan, 2.0], [3.0, np.nan, np.nan, np.nan], [7.0, 8.0, 9.0, 6.0]], np.float32)
    r, c = D.block_medians(d, 2)
    got = {(int(a) // 2, int(b) // 2): float(d[a, b]) for a, b in zip(r, c)}
    assert got == {(0, 0): 3.0, (0, 1): 2.0, (1, 0): 7.0, (1, 1): 6.0}
    r1, c1 = D.block_medians(d, 1)
    assert r1.size == np.isfinite(d).sum()
    r2, c2 = D.block_medians(d, 2, 1)
    assert sorted(zip(r2.tolist(), c2.tolist())) == [(0, 0), (0, 1), (0, 3), (2, 0), (2, 1), (2, 2), (2, 3)]


# --------------------------------------------------------------------------- tiles on an executor
# a 512 x 512 window of the rectified grid inside the triple overlap (columns 673..1210), 4 tiles
_SECTION = dict(tile=256, section=(700, 1212, 250, 762))


def _bands(path):
    ds = gdal.Open(str(path))
    return ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray()


@pytest.mark.timeout(600)
def test_dtm_tiles_on_a_dask_cluster_give_the_local_dtm(dtm_mission, tmp_path):
    pytest.importorskip("distributed")
    folder, _ = dtm_mission
    cal = str(folder / "truth" / "calibration.json")
    local = D.dtm(folder, tmp_path / "local.tif", calibration=cal, settings=D.DtmSettings(**_SECTION))
    fb = Feedback()
    dask = D.dtm(folder, tmp_path / "dask.tif", calibration=cal, settings=D.DtmSettings(**_SECTION),
                 scheduler="local", progress=fb)
    assert local["tiles"] == dask["tiles"] == 4
    assert any("4 tiles on Dask scheduler" in t for t in fb.infos)
    H1, S1 = _bands(tmp_path / "local.tif")
    H2, S2 = _bands(tmp_path / "dask.tif")
    assert (H1 != D.NODATA).sum() > 5000 and local["points"] == dask["points"] > 10000
    assert np.array_equal(H1 == D.NODATA, H2 == D.NODATA)
    ok = H1 != D.NODATA
    assert np.max(np.abs(H1[ok] - H2[ok])) <= 1e-6 and np.max(np.abs(S1[ok] - S2[ok])) <= 1e-6
    # no run folder left beside the outputs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dask.tif", "local.tif"]


def test_a_failing_dtm_tile_is_named_and_leaves_nothing(dtm_mission, tmp_path, monkeypatch):
    from threeline.core.executor import LocalExecutor
    folder, _ = dtm_mission
    # the tasks on threads (no cluster needed); every tile fails to read its rectified images
    monkeypatch.setattr(D, "open_executor", lambda scheduler: LocalExecutor(2))
    monkeypatch.setattr(D, "_job_context", lambda job: (_ for _ in ()).throw(OSError(f"{job.rectified[0]} gone")))
    fb = Feedback()
    with pytest.raises(Exception, match=r"DTM matching strip01 tile \d+\.\.\d+ x \d+\.\.\d+ failed after 2 attempts"):
        D.dtm(folder, tmp_path / "f.tif", calibration=str(folder / "truth" / "calibration.json"),
              settings=D.DtmSettings(**_SECTION), scheduler="tcp://127.0.0.1:1", progress=fb)
    assert any("submitted once more" in t for t in fb.warnings)
    assert list(tmp_path.iterdir()) == []
