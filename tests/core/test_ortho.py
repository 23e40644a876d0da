"""threeline:ortho and threeline:mosaic in core on simulated missions (``mini`` with its
truth calibration, DEM and ortho; a small ``block`` for the mosaic): the indirect map
against the exact per-pixel back-projection, signalized targets and NCC against the
truth ortho for both methods, cells hidden by a tower masked, seamlines, feathering,
radiometric balancing, errors."""
from __future__ import annotations

import tempfile

import numpy as np
import pytest
from osgeo import gdal
from sim_fixtures import make_mission, mini_mission  # noqa: F401

from threeline.core.errors import InputError, OutputError
from threeline.core.ins.orientation import strip_models
from threeline.core.io.ground_points_io import read_ground_points
from threeline.core.io.mission_io import load_mission
from threeline.core.products import mosaic as MO
from threeline.core.products import ortho as O
from threeline.core.products.ortho_check import ortho_against_reference
from threeline.core.products.rectify import SourceLines

_CACHE = {}


def _ortho(folder, out_dir, method="indirect", channel="nadir", dtm=None, pixel_size=None, strip=None):
    key = (str(folder), method, channel, str(dtm), pixel_size, strip)
    if key not in _CACHE:
        out = out_dir / f"{strip or 's'}_{channel}_{method}_{pixel_size}_{len(_CACHE)}.tif"
        s = O.ortho(folder, out, dtm or str(folder / "truth" / "dem.tif"), strip=strip, channel=channel,
                    calibration=str(folder / "truth" / "calibration.json"), method=method, pixel_size=pixel_size)
        _CACHE[key] = (out, s)
    return _CACHE[key]


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("ortho")


def _against_truth(path, folder):
    """(NCC with the truth ortho, (n, 2) target offsets in px against it)."""
    xyz = read_ground_points(str(folder / "truth" / "ground_points.csv")).xyz
    return ortho_against_reference(path, folder / "truth" / "ortho.tif", xyz[:, :2])


def test_indirect_map_agrees_with_exact_solution(mini_mission):
    folder, _ = mini_mission
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    for channel in ("nadir", "forward"):
        dem = O.open_dtm(folder / "truth" / "dem.tif")
        surface = O.terrain_surface(dem, model, channel, crs)
        grid = O.ortho_grid(model, channel, crs, surface, 3.0)
        geom = O.OrthoGeometry(model, channel, grid, crs, surface, O.OrthoSettings())
        with tempfile.TemporaryDirectory() as d:
            H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
                grid.cols // 2 - 128, grid.rows // 2 - 128, 256, 256).astype(float)
        c0, r0 = grid.cols // 2 - 128, grid.rows // 2 - 128
        lines, samples = geom.indirect_map(c0, c0 + 256, r0, r0 + 256, H)
        i, j = np.random.default_rng(1).integers(0, 256, (2, 1500))
        # exact: scan-line search over the whole strip, no predictor
        from threeline.core.geometry.projection import ground_to_image
        el, es, _ = ground_to_image(model, channel, geom.points_m(c0 + j, r0 + i, H[i, j]))
        err = np.hypot(lines[i, j] - el, samples[i, j] - es)
        assert np.isfinite(err).all() and H.max() - H.min() > 50     # real relief in the tile
        assert err.max() <= 0.05, (channel, err.max())


def _mini_geometry(folder, channel):
    """(model, crs, surface, grid, geometry) of ``channel`` of the mini strip on its truth
    DEM, with the truth calibration, at 3 m cells."""
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    surface = O.terrain_surface(O.open_dtm(folder / "truth" / "dem.tif"), model, channel, crs)
    grid = O.ortho_grid(model, channel, crs, surface, 3.0)
    return model, crs, surface, grid, O.OrthoGeometry(model, channel, grid, crs, surface, O.OrthoSettings())


def _tile_against_exact(folder, channel):
    """(error px of every cell of the 256 x 256 tile in the middle of ``channel``'s mini
    ortho grid against the exact solution, the tile's heights, the geometry)."""
    from threeline.core.geometry.projection import ground_to_image
    model, crs, surface, grid, geom = _mini_geometry(folder, channel)
    c0, r0 = grid.cols // 2 - 128, grid.rows // 2 - 128
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
            c0, r0, 256, 256).astype(float)
    lines, samples = geom.indirect_map(c0, c0 + 256, r0, r0 + 256, H)
    i, j = (a.ravel() for a in np.mgrid[0:256, 0:256])
    el, es, _ = ground_to_image(model, channel, geom.points_m(c0 + j, r0 + i, H[i, j]))
    return np.hypot(lines[i, j] - el, samples[i, j] - es), H, geom


def test_indirect_map_every_cell_between_the_height_layers(mini_mission):
    """Every cell of a 256 x 256 forward tile of the turbulent mini flight (relief > 50 m,
    7 height layers) against the exact solution: max <= 0.025 px (0.018 with the
    piecewise quadratic in height; the polynomial through all 7 layers there rang by
    0.041 px between them, which 1500 random cells of the test above let through)."""
    folder, _ = mini_mission
    err, H, _ = _tile_against_exact(folder, "forward")
    assert np.isfinite(err).all() and H.max() - H.min() > 50
    assert err.max() <= 0.025, err.max()


def test_height_layers_widen_where_the_image_follows_the_height_smoothly(mini_mission):
    """The nadir channel's image moves with the height only by the relief displacement:
    its layers are set wider than ``layer_m`` (fewer nodes), and every cell of a 256 x 256
    nadir tile of the turbulent mini flight still meets the exact solution to 0.025 px;
    the forward channel (height into lines through the attitude's turbulence) keeps
    ``layer_m``."""
    folder, _ = mini_mission
    err, H, geom = _tile_against_exact(folder, "nadir")
    assert geom.layer_m >= 2 * O.OrthoSettings().layer_m
    assert _mini_geometry(folder, "forward")[-1].layer_m == O.OrthoSettings().layer_m
    assert np.isfinite(err).all() and H.max() - H.min() > 2 * geom.layer_m    # three layers or more
    assert err.max() <= 0.025, err.max()


@pytest.mark.parametrize("channel", ["nadir", "backward"])
def test_cells_at_the_butt_joint_take_the_map_of_their_own_array(mini_mission, channel):
    """The mini camera's detector table has a butt joint: its map jumps there and a
    spline through the jump rings over several node intervals. Each array of the table,
    extended linearly, is a smooth camera of its own (the channel's on its detectors);
    a window across the joint takes, cell by cell, the map of the array its sample falls
    on. Against the exact solution every cell within 3 detectors of the joint is within
    0.025 px, and under 10 % of the window is left to the per-pixel solution (2 % nadir,
    9 % backward; before, on square 4 px cells without the arrays' maps or a finer
    level: 18 % and 26 %, the cells the ringing and the turbulent motion spoiled)."""
    from threeline.core.geometry.projection import ground_to_image
    folder, _ = mini_mission
    model, crs, surface, grid, geom = _mini_geometry(folder, channel)
    assert geom.joints.size == 1 and len(geom.pieces) == 2
    # a window whose middle row crosses the joint, in the middle of the strip
    cols = np.arange(32, grid.cols - 32, 8.0)
    rows = np.full(cols.size, grid.rows / 2)
    X = geom.points_m(cols, rows, np.full(cols.size, geom.terrain_h))
    ok = np.isfinite(geom.solve(X, cols=cols, rows=rows)[0])
    mid = cols[ok][ok.sum() // 2]
    rr = np.arange(0, grid.rows, 4.0)
    _, smp = geom.solve(geom.points_m(np.full(rr.size, mid), rr, np.full(rr.size, geom.terrain_h)),
                        cols=np.full(rr.size, mid), rows=rr)
    r_joint = rr[np.nanargmin(np.abs(smp - geom.joints[0]))]
    c0, r0 = int(mid) - 128, int(r_joint) - 128
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
            c0, r0, 256, 256).astype(float)
    stats = {}
    lines, samples = geom.indirect_map(c0, c0 + 256, r0, r0 + 256, H, stats)
    assert stats.get("windows_pieces", 0) >= 1, stats
    assert stats.get("pixels_exact", 0) <= 0.1 * 256 * 256, stats
    i, j = np.nonzero(np.abs(samples - geom.joints[0]) < 3.0)
    assert i.size > 200
    el, es, _ = ground_to_image(model, channel, geom.points_m(c0 + j, r0 + i, H[i, j]))
    err = np.hypot(lines[i, j] - el, samples[i, j] - es)
    assert np.isfinite(err).all() and err.max() <= 0.025, err.max()


def test_cells_at_the_strip_start_are_kept_whatever_the_lattice(mini_mission):
    """Nodes before the strip's first line have no solution and spoil the cells within
    two node intervals; those cells are mapped again on a 4x finer lattice. On a lattice
    of 32 x 128 px (dpa's is 16 x 128, with 12x finer pixels along track) every cell of
    the windows at the strip's start whose exact image point lies on the image is in
    the map (dropping the spoiled cells lost 4 643 of them there), 99.9 % within 0.025
    px, the rest (at the first two lines) within 0.25 px. (The first window, rows 0-255,
    holds a fold of the turbulent start: cells imaged twice, off the first root by up to
    35 px on any lattice; it is left out.)"""
    from threeline.core.geometry.projection import ground_to_image
    folder, _ = mini_mission
    model, crs, surface, grid, geom = _mini_geometry(folder, "nadir")
    geom.steps = (32, 128)
    with tempfile.TemporaryDirectory() as d:
        Hall = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray().astype(float)
    stats, n_on, missing, errors = {}, 0, 0, []
    i, j = (a.ravel() for a in np.mgrid[0:256, 0:256])
    for r0 in range(256, grid.rows - 256, 256):
        H = Hall[r0:r0 + 256, :256]
        ml, ms = geom.indirect_map(0, 256, r0, r0 + 256, H, stats)
        el, es, fl = ground_to_image(model, "nadir", geom.points_m(j, r0 + i, H[i, j]))
        on = (np.isfinite(el) & ((fl & ~1) == 0) & (el > 1) & (el < model.n_lines - 2) & (es > 1)
              & (es < geom.detectors - 2) & np.isfinite(H[i, j]))
        n_on += on.sum()
        missing += (~np.isfinite(ml[i, j]) & on).sum()
        errors.append(np.hypot(ml[i, j] - el, ms[i, j] - es)[on & np.isfinite(ml[i, j])])
    err = np.concatenate(errors)
    assert stats.get("cells_near_unsolved_nodes", 0) > 10000 and n_on > 100000
    assert missing == 0, missing
    assert np.percentile(err, 99.9) <= 0.025 and err.max() <= 0.25, (np.percentile(err, 99.9), err.max())


def test_solve_near_converges_and_stops_at_solved_points(mini_mission):
    """OrthoGeometry.solve_near from lines 0.4 off the exact solution (ground_to_image
    with scan-line search) ends on it within 1e-3 px; points whose guess already meets
    the acceptance bound are returned as given, not iterated on."""
    from threeline.core.geometry.projection import along_track_offset, ground_to_image
    folder, _ = mini_mission
    model, crs, surface, grid, geom = _mini_geometry(folder, "nadir")
    rng = np.random.default_rng(3)
    cols = rng.integers(grid.cols // 4, 3 * grid.cols // 4, 400)
    rows = rng.integers(grid.rows // 4, 3 * grid.rows // 4, 400)
    X = geom.points_m(cols, rows, float(np.nanmean(surface.dem.array)))
    el, es, fl = ground_to_image(model, "nadir", X)
    ok = np.isfinite(el) & ((fl & ~1) == 0)
    X, el, es = X[ok], el[ok], es[ok]
    assert el.size > 300
    slope = geom._slope(X, el)
    lines, samples = geom.solve_near(X, el + 0.4, slope)
    assert np.abs(lines - el).max() < 1e-3 and np.abs(samples - es).max() < 1e-3
    # its own solutions meet the bound (1e-6 mm of along-track offset): given back as they are
    dx, _ = along_track_offset(geom.table, "nadir", lines, X)
    done = np.abs(dx) <= 1e-6
    assert done.mean() > 0.9, done.mean()
    again, again_s = geom.solve_near(X, lines, slope)
    assert np.array_equal(again[done], lines[done]) and np.array_equal(again_s[done], samples[done])


def test_cell_check_sees_errors_at_the_edge_midpoints(mini_mission):
    """OrthoGeometry.check_cells checks each lattice cell (steps x by y px) at its centre and at the
    midpoints of its edges: an error of 0.1 px put at a left edge's and at a bottom
    edge's midpoint of cells that pass (their centres untouched) is found, the cells on
    both sides of each edge are solved pixel by pixel, and the two points come out
    exact."""
    from threeline.core.geometry.projection import ground_to_image
    folder, _ = mini_mission
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    surface = O.terrain_surface(O.open_dtm(folder / "truth" / "dem.tif"), model, "nadir", crs)
    grid = O.ortho_grid(model, "nadir", crs, surface, 3.0)
    geom = O.OrthoGeometry(model, "nadir", grid, crs, surface, O.OrthoSettings())
    sx, sy = geom.steps
    n = int(np.lcm(sx, sy)) * max(1, -(-96 // int(np.lcm(sx, sy))))
    c0, r0 = grid.cols // 2 - n // 2, grid.rows // 2 - n // 2
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
            c0, r0, n, n).astype(float)
    lines, samples, slope = geom.interpolated_map(c0, c0 + n, r0, r0 + n, H)
    clean, _ = geom.check_cells(lines.copy(), samples.copy(), slope, c0, r0, H)
    shape = (n // sy, sy, n // sx, sx)
    passed = (clean == lines).reshape(shape).all(axis=(1, 3))
    # a cell that passes with its left neighbour, one that passes with the cell below
    left = np.argwhere(passed[:, 1:] & passed[:, :-1])[0] + [0, 1]
    below = np.argwhere(passed[:-1] & passed[1:])[-1]
    pts = [(left[0] * sy + sy // 2, left[1] * sx), ((below[0] + 1) * sy, below[1] * sx + sx // 2)]
    spoiled = lines.copy()
    for r, c in pts:
        spoiled[r, c] += 0.1
    stats = {}
    fixed, fixed_s = geom.check_cells(spoiled, samples.copy(), slope, c0, r0, H, stats)
    rr, cc = np.array(pts).T
    el, es, _ = ground_to_image(model, "nadir", geom.points_m(c0 + cc, r0 + rr, H[rr, cc]))
    assert np.abs(fixed[rr, cc] - el).max() < 0.01 and np.abs(fixed_s[rr, cc] - es).max() < 0.01
    redone = (fixed != lines).reshape(shape).any(axis=(1, 3))
    for a, b in [(tuple(left), (left[0], left[1] - 1)), (tuple(below), (below[0] + 1, below[1]))]:
        assert redone[a] and redone[b], (a, b)


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_ortho_against_truth(mini_mission, out_dir, method):
    folder, _ = mini_mission
    out, s = _ortho(folder, out_dir, method)
    ds = gdal.Open(str(out))
    md = ds.GetMetadata()
    assert md["THREELINE_PRODUCT"] == "ortho" and md["THREELINE_CHANNEL"] == "nadir"
    assert md["THREELINE_METHOD"] == method and md["THREELINE_CALIBRATION"].startswith("calibration.json sha256=")
    assert md["THREELINE_NADIR_TRACK"].startswith("LINESTRING (")
    gt = ds.GetGeoTransform()
    assert gt[2] == 0 and gt[4] == 0 and gt[5] < 0                       # north-up
    assert ds.GetRasterBand(1).DataType == gdal.GDT_Byte
    assert ds.GetRasterBand(2).GetColorInterpretation() == gdal.GCI_AlphaBand
    assert ds.GetRasterBand(1).GetOverviewCount() >= 1
    assert ds.GetRasterBand(1).GetBlockSize() == [512, 512]
    ncc, offs = _against_truth(out, folder)
    assert ncc >= 0.9, ncc
    assert len(offs) >= 50
    rms = np.sqrt(np.mean(offs ** 2, axis=0))
    assert np.all(rms <= 0.5), rms                                      # 0.5 GSD per coordinate
    if method == "direct":
        a = gdal.Open(str(_ortho(folder, out_dir, "indirect")[0])).ReadAsArray().astype(float)
        b = ds.ReadAsArray().astype(float)
        both = (a[1] > 0) & (b[1] > 0)
        assert both.mean() > 0.7
        assert np.corrcoef(a[0][both], b[0][both])[0, 1] > 0.95


def test_cells_hidden_by_a_tower_are_masked(mini_mission, out_dir):
    folder, _ = mini_mission
    ds = gdal.Open(str(folder / "truth" / "dem.tif"))
    dem = ds.ReadAsArray().astype(np.float32)
    gt = ds.GetGeoTransform()
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    X0, _ = model.pose(np.array([1000.0, 1001.0]))
    pc = crs.m_to_crs(X0)
    flight = (pc[1, :2] - pc[0, :2]) / np.linalg.norm(pc[1, :2] - pc[0, :2])
    # a 300 m tower of 60 x 60 m under the middle of the strip, 0.7 km ahead of line 1000
    tx, ty = pc[0, :2] + 700 * flight
    cols = (np.arange(dem.shape[1]) + 0.5) * gt[1] + gt[0]
    rows = (np.arange(dem.shape[0]) + 0.5) * gt[5] + gt[3]
    inside = (np.abs(cols[None] - tx) <= 30) & (np.abs(rows[:, None] - ty) <= 30)
    assert inside.sum() >= 4
    tower_top = float(dem[inside].max()) + 300.0
    dem[inside] = tower_top
    path = out_dir / "dem_tower.tif"
    gdal.Translate(str(path), gdal.Open(str(folder / "truth" / "dem.tif")))
    w = gdal.Open(str(path), gdal.GA_Update)
    w.GetRasterBand(1).WriteArray(dem)
    w = None
    out, s = _ortho(folder, out_dir, "indirect", "forward", dtm=str(path), pixel_size=6.0)
    o = gdal.Open(str(out))
    alpha = o.GetRasterBand(2).ReadAsArray()
    ogt = o.GetGeoTransform()
    X, Y = np.meshgrid((np.arange(o.RasterXSize) + 0.5) * ogt[1] + ogt[0],
                       (np.arange(o.RasterYSize) + 0.5) * ogt[5] + ogt[3])
    rel = np.stack([X - tx, Y - ty], axis=-1)
    along = rel @ flight
    across = rel @ np.array([-flight[1], flight[0]])
    near = (np.abs(across) < 150) & (np.abs(along) < 400)
    holes = near & (alpha == 0)
    # forward channel looks ~26 deg ahead: the tower hides the ground up to 300 tan(26) = 146 m
    # beyond it in the flight direction, over its width
    assert s["hidden_cells"] > 0
    assert holes.sum() > 0.5 * 60 * 110 / 36
    # the tower's walls (one DEM pixel of bilinear ramp around it) may be masked too: the two
    # resamplings of the DTM place a 300 m wall differently; every other hole is in the shadow
    holes &= ~((np.abs(along) <= 40) & (np.abs(across) <= 40))
    assert np.all(along[holes] > 0) and np.all(along[holes] < 30 + 300 * np.tan(np.radians(30)) + 12)
    assert np.all(np.abs(across[holes]) < 30 + 12)
    # the tower's top itself is visible
    top = (np.abs(along) < 20) & (np.abs(across) < 20)
    assert np.all(alpha[top] == 255)


def test_visibility_certificate_never_skips_a_hidden_cell(mini_mission, out_dir):
    """The slope bound that spares the ray tracing (OrthoGeometry._surely_visible) on a
    DEM with a 250 m wall across the strip: no cell it certifies is hidden for
    is_hidden, the wall hides cells, and away from the wall most cells are certified."""
    from threeline.core.geometry.projection import is_hidden
    folder, _ = mini_mission
    src = gdal.Open(str(folder / "truth" / "dem.tif"))
    dem = src.ReadAsArray().astype(np.float32)
    band = slice(dem.shape[0] // 2 - 2, dem.shape[0] // 2 + 2)
    dem[band] += 250.0                                   # a wall of 4 DEM rows, east-west
    path = out_dir / "dem_wall.tif"
    gdal.Translate(str(path), src)
    w = gdal.Open(str(path), gdal.GA_Update)
    w.GetRasterBand(1).WriteArray(dem)
    w = None
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    surface = O.terrain_surface(O.open_dtm(path), model, "forward", crs)
    grid = O.ortho_grid(model, "forward", crs, surface, 6.0)
    geom = O.OrthoGeometry(model, "forward", grid, crs, surface, O.OrthoSettings())
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(path, grid, crs.wkt(), d)).ReadAsArray().astype(float)
    lines, samples = geom.indirect_map(0, grid.cols, 0, grid.rows, H)
    r, c = np.nonzero(geom.valid(lines, samples) & np.isfinite(H))
    X = geom.points_m(c, r, H[r, c])
    tol = max(geom.st.hidden_tolerance_m, geom.st.hidden_tolerance_px * grid.pixel_size)     # as _trace
    sure = geom._surely_visible(lines[r, c], samples[r, c], X, tol)
    hidden = is_hidden(geom.table, "forward", lines[r, c], samples[r, c], X, surface, tol)
    assert hidden.sum() > 50
    assert not (sure & hidden).any()
    ys = grid.xy(c, r)[1]
    wall_y = src.GetGeoTransform()[3] + (dem.shape[0] // 2) * src.GetGeoTransform()[5]
    far = np.abs(ys - wall_y) > 1500
    assert far.sum() > 1000 and sure[far].mean() > 0.5


def test_window_entry_point_reproduces_the_product(mini_mission, out_dir):
    """ortho_window alone (its DTM heights, its own source reads) gives exactly the pixels
    and alpha of that tile in the product."""
    folder, _ = mini_mission
    out, s = _ortho(folder, out_dir, "indirect")
    ds = gdal.Open(str(out))
    img, alpha = ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray()
    m = load_mission(folder)
    crs = m.mission_crs()
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    dem = O.open_dtm(folder / "truth" / "dem.tif")
    surface = O.terrain_surface(dem, model, "nadir", crs)
    grid = O.ortho_grid(model, "nadir", crs, surface, s["pixel_size_m"])
    geom = O.OrthoGeometry(model, "nadir", grid, crs, surface, O.OrthoSettings())
    c0, c1, r0, r1 = 512, min(grid.cols, 1024), 0, min(grid.rows, 512)      # a tile of the loop
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
            c0, r0, c1 - c0, r1 - r0).astype(float)
    source = SourceLines(m.strip("strip01").images["nadir"])
    data, valid = O.ortho_window(geom, source, H, c0, c1, r0, r1)
    assert valid.mean() > 0.3
    assert np.array_equal(valid, alpha[r0:r1, c0:c1] == 255)
    assert np.array_equal(data[valid], img[r0:r1, c0:c1][valid])


def test_ortho_errors(mini_mission, out_dir):
    folder, _ = mini_mission
    dtm = str(folder / "truth" / "dem.tif")
    with pytest.raises(InputError, match="METHOD"):
        O.ortho(folder, out_dir / "x.tif", dtm, method="sideways")
    with pytest.raises(InputError, match="CHANNEL"):
        O.ortho(folder, out_dir / "x.tif", dtm, channel="oblique")
    with pytest.raises(InputError, match="DTM .*nope.tif"):
        O.ortho(folder, out_dir / "x.tif", str(out_dir / "nope.tif"))
    with pytest.raises(OutputError, match="inside the mission folder"):
        O.ortho(folder, folder / "ortho.tif", dtm)
    with pytest.raises(InputError, match="PIXEL_SIZE"):
        O.ortho(folder, out_dir / "x.tif", dtm, pixel_size=-1)
    assert not (out_dir / "x.tif").exists()


def test_dtm_inside_the_footprint_gives_the_ortho_of_its_extent(mini_mission, out_dir):
    """A DTM that covers only the inside of the footprint (threeline:dtm covers the
    triple overlap): the ortho grid is the footprint cut to the DTM's valid cells."""
    folder, _ = mini_mission
    full, _ = _ortho(folder, out_dir, pixel_size=6.0)
    ds = gdal.Open(str(full))
    gt, w, h = ds.GetGeoTransform(), ds.RasterXSize, ds.RasterYSize
    x0, x1 = gt[0] + 0.3 * w * gt[1], gt[0] + 0.7 * w * gt[1]
    y0, y1 = gt[3] + 0.7 * h * gt[5], gt[3] + 0.3 * h * gt[5]
    inner = out_dir / "dtm_inner.tif"
    gdal.Warp(str(inner), str(folder / "truth" / "dem.tif"), dstSRS=ds.GetProjection(),
              outputBounds=(x0, y0, x1, y1), xRes=3.0, yRes=3.0, dstNodata=-9999.0)
    out = out_dir / "ortho_inner.tif"
    O.ortho(folder, out, str(inner), calibration=str(folder / "truth" / "calibration.json"), pixel_size=6.0)
    o = gdal.Open(str(out))
    ogt = o.GetGeoTransform()
    ox1, oy0 = ogt[0] + o.RasterXSize * ogt[1], ogt[3] + o.RasterYSize * ogt[5]
    assert x0 - 6.5 <= ogt[0] and ox1 <= x1 + 6.5 and y0 - 6.5 <= oy0 and ogt[3] <= y1 + 6.5
    assert o.RasterXSize < 0.5 * w and o.RasterYSize < 0.5 * h
    alpha = o.GetRasterBand(o.RasterCount).ReadAsArray()
    assert (alpha > 0).mean() > 0.8
    ncc, _ = _against_truth(out, folder)
    assert ncc > 0.9


@pytest.fixture(scope="module")
def block_orthos(tmp_path_factory, out_dir):
    folder, _ = make_mission(tmp_path_factory, "block_small", preset="block", binning=12, n_lines=900,
                             n_points=30)
    names = load_mission(folder).strip_names
    return folder, [_ortho(folder, out_dir, strip=n, pixel_size=6.0)[0] for n in names]


def test_mosaic_seamlines_and_truth(block_orthos, out_dir):
    folder, orthos = block_orthos
    out = out_dir / "mosaic.tif"
    s = MO.mosaic([str(p) for p in orthos], out, feather_px=0.0)
    ds = gdal.Open(str(out))
    mos = ds.ReadAsArray()
    assert ds.GetMetadata()["THREELINE_PRODUCT"] == "ortho" and s["inputs"] == len(orthos)
    gt = ds.GetGeoTransform()
    X, Y = np.meshgrid((np.arange(ds.RasterXSize) + 0.5) * gt[1] + gt[0],
                       (np.arange(ds.RasterYSize) + 0.5) * gt[5] + gt[3])
    ins = [MO.OrthoInput(p) for p in orthos]
    MO._align(ins)
    vals, dist = [], []
    for o in ins:
        v, m = o.window(0, ds.RasterXSize, 0, ds.RasterYSize)
        vals.append(v[0])                                              # the one data band
        dist.append(np.where(m, MO.distance_to_track(X, Y, o.track), np.inf))
    D = np.stack(dist)
    best = np.argmin(D, axis=0)
    covered = np.isfinite(D).any(axis=0)
    assert np.array_equal(mos[1] > 0, covered)                          # union of the inputs
    overlap = np.isfinite(D).sum(axis=0) >= 2
    assert overlap.sum() > 1000
    expect = np.take_along_axis(np.stack(vals), best[None], 0)[0]
    assert np.array_equal(mos[0][covered], expect[covered].astype(np.uint8))   # nearest nadir wins
    ncc, offs = _against_truth(out, folder)
    assert ncc >= 0.9 and np.all(np.sqrt(np.mean(offs ** 2, axis=0)) <= 0.5)
    # feathering: the seam's step shrinks, cells far from seams unchanged
    out2 = out_dir / "mosaic_feather.tif"
    MO.mosaic([str(p) for p in orthos], out2, feather_px=8.0)
    fe = gdal.Open(str(out2)).ReadAsArray()
    d2 = np.sort(D, axis=0)
    far = covered & ~(np.isfinite(d2[1]) & (d2[1] - d2[0] < 8 * gt[1]))
    assert np.array_equal(fe[0][far], mos[0][far])
    seam = overlap & (d2[1] - d2[0] < 4 * gt[1])
    assert seam.sum() > 50 and not np.array_equal(fe[0][seam], mos[0][seam])


def test_mosaic_radiometric_balance(block_orthos, out_dir):
    folder, orthos = block_orthos
    # the second strip scaled by 1 / 1.25 and shifted by 10: balancing finds the relative gain and offset
    src = gdal.Open(str(orthos[1]))
    bright = out_dir / "bright.tif"
    gdal.Translate(str(bright), src)
    b = gdal.Open(str(bright), gdal.GA_Update)
    a = src.GetRasterBand(1).ReadAsArray().astype(float)
    b.GetRasterBand(1).WriteArray(np.clip(np.rint(a / 1.25 + 10), 0, 255).astype(np.uint8))
    b = None
    inputs = [str(orthos[0]), str(bright)] + [str(p) for p in orthos[2:]]
    s = MO.mosaic(inputs, out_dir / "balanced.tif", radiometric_balance=True)
    g, o = np.array(s["gains"]), np.array(s["offsets"])
    assert s["overlap_pairs"] >= 2
    assert g[1] / g[0] == pytest.approx(1.25, rel=0.03)
    # the balanced value of strip 2 on strip 1's scale: g1 v + o1 = g0 v_orig + o0
    assert (g[1] * 10 + o[1] - o[0]) / g[0] == pytest.approx(0.0, abs=2.0)


def test_mosaic_errors(block_orthos, out_dir):
    folder, orthos = block_orthos
    with pytest.raises(InputError, match="not an ortho image"):
        MO.mosaic([str(orthos[0]), str(folder / "truth" / "dem.tif")], out_dir / "bad.tif")
    src = gdal.Open(str(orthos[1]))
    gt = src.GetGeoTransform()
    shifted = out_dir / "shifted.tif"
    gdal.Translate(str(shifted), src, outputBounds=[gt[0] + gt[1] / 2, gt[3], gt[0] + gt[1] * (src.RasterXSize + 0.5),
                                                    gt[3] + gt[5] * src.RasterYSize])
    with pytest.raises(InputError, match="shifted.tif: its grid is not aligned"):
        MO.mosaic([str(orthos[0]), str(shifted)], out_dir / "bad.tif")
    with pytest.raises(OutputError, match="one of the INPUTS"):
        MO.mosaic([str(orthos[0])], orthos[0])
    assert not (out_dir / "bad.tif").exists()


class _CancelAfter:
    """Feedback that reports a cancel from its ``n``-th isCanceled() call on."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    def isCanceled(self):  # noqa: N802
        self.calls += 1
        return self.calls >= self.n


def test_cancel_leaves_no_file(mini_mission, tmp_path, monkeypatch):
    from threeline.core.errors import Canceled
    folder, _ = mini_mission
    # the temporary DTM goes to a temp folder of this test alone (other runs may share /tmp)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = tmp_path / "out"
    out.mkdir()
    fb = _CancelAfter(4)
    with pytest.raises(Canceled):
        O.ortho(folder, out / "c.tif", str(folder / "truth" / "dem.tif"), pixel_size=6.0, progress=fb)
    assert fb.calls >= 4
    assert list(out.iterdir()) == []
    assert list(scratch.iterdir()) == []


class _Flat:
    """A stand-in ortho input for :func:`mosaic.balance`: one band, value ``g * base + o``."""

    def __init__(self, base, gain, offset, col0):
        self.v, self.col0, self.row0 = gain * base + offset, col0, 0
        self.rows, self.cols = base.shape

    def window(self, c0, c1, r0, r1):
        out = np.zeros((1, r1 - r0, c1 - c0))
        out[0] = self.v[r0 - self.row0:r1 - self.row0, c0 - self.col0:c1 - self.col0]
        return out, np.ones(out.shape[1:], bool)


@pytest.mark.parametrize("level", [100.0, 3000.0])
def test_mosaic_balance_keeps_mean_gain_one_at_any_level(level):
    # the overlaps' misfit (10 % here: views, registration) pulls every gain towards 0
    # by ~ misfit^2 / weight^2: in DN^2, so 16-bit values (thousands of DN) shrank the
    # gains of a multi-band ortho mosaic to a mean of 0.9985 with a fixed weight
    rng = np.random.default_rng(1)
    base = level * (0.2 + 1.6 * rng.random((200, 300)))
    ins = [_Flat(base, 1.0, 0.0, 0), _Flat(base[:, 100:], 1.25, 10.0, 100)]
    ins[1].v = ins[1].v + rng.normal(0, 0.1 * level, ins[1].v.shape)
    g, o, pairs = MO.balance(ins)
    assert pairs == 1
    assert np.mean(g) == pytest.approx(1.0, abs=1e-5) and np.mean(o) == pytest.approx(0.0, abs=1e-3 * level)
    assert g[0] / g[1] == pytest.approx(1.25, rel=0.02)
