"""The refinement levels of rectify's indirect map against the exact per-pixel
back-projection (simulated ``mini`` mission, truth calibration): the finer
along-track level where the motion is rougher than the node step, and the strip's
ends (grid columns no scan line reaches)."""
from __future__ import annotations

import numpy as np
import pytest
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.geometry.projection import DOUBLE
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.products import rectify as R
from threeline.core.products.rectified_grid import rectified_grid

_CACHE = {}


def _geometry(folder, channel):
    key = (str(folder), channel)
    if key not in _CACHE:
        m = load_mission(folder)
        model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
        crs = m.mission_crs()
        H = R.default_height(m)
        grid = rectified_grid(model, H, R.nadir_gsd(model, crs, H), crs)
        _CACHE[key] = (model, crs, grid, R.ChannelGeometry(model, channel, grid, crs))
    return _CACHE[key]


def _errors(model, channel, grid, crs, geom, lines, samples, c0, cols, rows, double):
    """Distances (px) of the map at (cols, rows) from the exact solution, at the pixels
    inside the image whose exact solution is clean (``double``: only those imaged more
    than once, else only those imaged once)."""
    el, es, flags = R.exact_map(model, channel, grid, crs, cols, rows)
    keep = geom.valid(el, es) & ((flags & ~(1 | DOUBLE)) == 0)
    keep &= ((flags & DOUBLE) != 0) if double else ((flags & DOUBLE) == 0)
    il, is_ = lines[rows, cols - c0], samples[rows, cols - c0]
    return np.hypot(il - el, is_ - es)[keep], np.mean(geom.valid(il, is_)[keep])


@pytest.mark.parametrize("channel", ["forward", "nadir"])
def test_finer_level_keeps_the_accuracy_where_the_step_is_too_coarse(mini_mission, channel):
    """A node step twice the motion's (8 instead of 4 on the turbulent mini strip): many
    cells fail the check and go to the finer level (step 2), whose map still meets
    0.02 px RMS and 0.05 px max against the exact solution."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, channel)
    assert geom.step_cols(0.02) <= 4
    c0, c1 = 0, min(grid.cols, 1536)
    stats = {}
    lines, samples = R.indirect_map(geom, c0, c1, 0, grid.rows, R.RectifySettings(step_cols=8), stats)
    assert stats["cells_finer"] > 0.05 * stats["cells"], stats
    rng = np.random.default_rng(7)
    cols, rows = rng.integers(c0, c1, 5000), rng.integers(0, grid.rows, 5000)
    d, _ = _errors(model, channel, grid, crs, geom, lines, samples, c0, cols, rows, double=False)
    assert d.size > 2000
    assert np.sqrt(np.mean(d ** 2)) <= 0.02, np.sqrt(np.mean(d ** 2))
    assert d.max() <= 0.05, d.max()


def test_columns_no_scan_line_reaches_are_empty_without_solving(mini_mission):
    """The grid covers the footprint of all channels, so the nadir channel reaches
    none of its first columns: the map is empty there (the exact search finds no pixel
    of the strip either) and no pixel is solved one by one."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, "nadir")
    c1 = 96
    assert geom.hopeless(geom.predict_lines(np.full(50, c1), np.linspace(0, grid.rows, 50))).all()
    rng = np.random.default_rng(5)
    cols, rows = rng.integers(0, c1, 300), rng.integers(0, grid.rows, 300)
    el, es, flags = R.exact_map(model, "nadir", grid, crs, cols, rows)
    assert not geom.valid(el, es).any()
    stats = {}
    lines, samples = R.indirect_map(geom, 0, c1, 0, grid.rows, None, stats)
    assert not np.isfinite(lines).any() and not np.isfinite(samples).any()
    assert stats.get("pixels_exact", 0) == 0
    m = load_mission(folder)
    data, valid = R.rectify_window(geom, R.SourceLines(m.strip("strip01").images["nadir"]), 0, c1, 0, grid.rows)
    assert data.shape == (grid.rows, c1) and not valid.any()


@pytest.mark.parametrize("channel", ["forward", "backward"])
def test_fold_pixels_find_the_roots_of_the_window_search(mini_mission, channel):
    """The vectorized solution of the fold pixels (offsets interpolated in lattice cells,
    exact near zero, secant refinement) against the window search it replaces
    (ground_to_image bracketed at every line of the fold window, the sensor model's
    own offsets): same pixels with a root, the same first root in time to 1e-4 px, and
    DOUBLE (a second sign change) only where the search flags it too."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, channel)
    rng = np.random.default_rng(3)
    n_multi = 0
    for lo, hi, l0, l1 in geom.fold_windows[:4]:
        cols = rng.uniform(max(lo, 0), min(hi, grid.cols - 1), 6000).round()
        rows = rng.integers(0, grid.rows, 6000).astype(float)
        X = geom.lattice.points(cols, rows)
        lines, samples, double, done = geom.fold_pixels(cols, rows, X, l0, l1)
        assert done.mean() > 0.99, done.mean()
        el, es, ed = geom.window_search(X[done], l0, l1)
        assert np.array_equal(np.isfinite(lines[done]), np.isfinite(el))
        d = np.hypot(lines[done] - el, samples[done] - es)
        assert np.nanmax(d) <= 1e-4, np.nanmax(d)
        # the search's DOUBLE also flags touches without a sign change: ours is a subset
        assert not (double[done] & ~ed).any()
        n_multi += int(double.sum())
    assert n_multi > 100, n_multi


def test_fold_cells_beside_the_swath_are_not_solved(mini_mission):
    """Grid rows of a fold that no detector reaches (the grid covers the footprint of
    all channels and of the wavy flight): the map is empty there, as the window
    search says, and no pixel is solved one by one."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, "nadir")
    det, pad, edge = geom.detectors, geom.step_rows(0.02) + 4, 160
    best = (0, None)
    for lo, hi, l0, l1 in geom.fold_windows:
        c0, c1 = max(0, int(lo)), min(grid.cols, int(np.ceil(hi)))
        for r0, r1, flip in ((0, edge, False), (grid.rows - edge, grid.rows, True)):
            # every 2nd column of the fold, the rows at one edge: the first image's sample
            C, Rr = np.meshgrid(np.arange(c0, c1, 2, dtype=float), np.arange(r0, r1, dtype=float))
            _, s, _ = geom.window_search(geom.lattice.points(C.ravel(), Rr.ravel()), l0, l1)
            s = s.reshape(C.shape)[::-1] if flip else s.reshape(C.shape)
            with np.errstate(invalid="ignore"):
                far = np.all(np.isfinite(s) & ((s > det + 32) | (s < -32)), axis=1)
            # the rows beside the swath from the edge, less the lattice cells that reach inside
            n = (int(np.argmin(far)) if not far.all() else edge) - pad
            if n > best[0]:
                best = (n, (c0, c1, grid.rows - n, grid.rows) if flip else (c0, c1, 0, n))
    assert best[0] >= 16, "no fold of the nadir channel reaches 16 rows beside the swath"
    c0, c1, r0, r1 = best[1]
    stats = {}
    lines, samples = R.indirect_map(geom, c0, c1, r0, r1, None, stats)
    assert stats["cells"] > 0 and stats.get("pixels_exact", 0) == 0, stats
    assert not geom.valid(lines, samples).any()


def test_window_search_in_the_lines_crossing_each_point_finds_the_same_roots(mini_mission):
    """The window search restricted to the lines whose footprint passes near each point
    (ChannelGeometry.crossing_lines) against the search over the whole fold window:
    the same first root, the same DOUBLE flags, the same points without a root, over
    random points of every fold window (columns widened, rows beyond the swath)."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, "forward")
    rng = np.random.default_rng(5)
    n_double = n_lines = n_window = 0
    for lo, hi, l0, l1 in geom.fold_windows:
        cols = rng.uniform(lo - 40, hi + 40, 3000)
        rows = rng.uniform(-30, grid.rows + 30, 3000)
        X = geom.lattice.points(cols, rows)
        full = geom.window_search(X, l0, l1)
        near = geom.window_search(X, l0, l1, cols, rows)
        np.testing.assert_array_equal(np.isnan(near[0]), np.isnan(full[0]))
        np.testing.assert_array_equal(near[2], full[2])
        ok = np.isfinite(full[0])
        np.testing.assert_allclose(near[0][ok], full[0][ok], rtol=0, atol=1e-6)
        np.testing.assert_allclose(near[1][ok], full[1][ok], rtol=0, atol=1e-6)
        la, lb = geom.crossing_lines(cols, rows, l0, l1)
        n_double += int(full[2].sum())
        n_lines += float(np.clip(lb - la + 1, 0, None).sum())
        n_window += 3000 * (l1 - l0 + 1)
    assert n_double > 50                          # the folds' multiple images are in the sample
    assert n_lines < 0.7 * n_window               # and the restriction does restrict


def test_node_step_is_in_pixels_whatever_the_tracks_sampling(mini_mission):
    """Strips of more than 20000 lines are tracked every 2 lines: the along-track node
    step found on those tracks is the same number of pixels as on tracks of every line
    (it was the number of track samples, half the spacing the motion allows)."""
    import copy
    folder, _ = mini_mission
    _, _, _, geom = _geometry(folder, "nadir")
    every = geom.node_step(0.02)
    half = copy.copy(geom)
    half.track_lines, half.track_a, half.track_b = geom.track_lines[::2], geom.track_a[:, ::2], geom.track_b[:, ::2]
    half.track_a_mono = geom.track_a_mono[:, ::2]
    assert every >= 2                          # a stride of 1 sample would be 2 px
    assert half.node_step(0.02) == every


def test_window_mask_and_crops_match_their_numpy_definitions():
    """The window's valid mask (two cv2.inRange passes) is the pixels with line in
    [-0.5, n - 0.5] and sample in [-0.5, d - 0.5] (NaN never), and the source crop the
    [floor(min) - pad, ceil(max) + pad + 1) of the valid ones, with or without a mask."""
    rng = np.random.default_rng(2)
    lines = rng.uniform(-40.0, 140.0, (300, 200)).astype(np.float32)
    samples = rng.uniform(-30.0, 90.0, (300, 200)).astype(np.float32)
    lines[:7, :9] = np.nan
    lines[10, 10], samples[11, 11] = -0.5 - 20.0, 63.5 - 5.0     # on the bounds (offsets 20, 5)
    valid = R._valid_mask(lines, samples, 100, 64, 20.0, 5.0)
    l, s = lines.astype(float) + 20.0, samples.astype(float) + 5.0
    with np.errstate(invalid="ignore"):
        ref = (l >= -0.5) & (l <= 99.5) & (s >= -0.5) & (s <= 63.5)
    assert valid.dtype == bool and 0 < ref.sum() < ref.size
    np.testing.assert_array_equal(valid, ref)
    for values, size, off in ((lines, 100, 20.0), (samples, 64, 5.0)):
        v = values[ref].astype(float) + off
        expect = (max(0, int(np.floor(v.min())) - 3), min(size, int(np.ceil(v.max())) + 3 + 1))
        assert R._crop_range(values, valid, size, 3, off) == expect
        inner = values[100:, 50:60] if values is samples else values[200:, :]
        w = inner.astype(float) + off
        assert R._crop_range(np.ascontiguousarray(inner), None, size, 3, off) == (
            max(0, int(np.floor(w.min())) - 3), min(size, int(np.ceil(w.max())) + 3 + 1))


@pytest.mark.parametrize("channel", ["nadir", "backward"])
def test_pixels_at_the_butt_joint_take_the_map_of_their_own_array(mini_mission, channel):
    """At the butt joint of the detector arrays (a jump in the detector table) the map
    is discontinuous. Each piece of the table (an array, the segment bridging the
    joint) extended linearly is a smooth camera of its own, the channel's inside the
    piece's detectors; near the joint a pixel takes the interpolated map of the piece
    whose detectors it falls on. Against the exact solution: 0.02 px RMS, 0.05 px max
    at the pixels within 3 detectors of the joint, with next to no pixel of the joint's
    cells left to the per-pixel solution (the row-wise level it replaces solved every
    row segment crossing the joint pixel by pixel)."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, channel)
    ch = model.camera.channel(channel)
    assert geom.joints.size == 1
    pieces = geom.joint_pieces()
    assert [(lo, hi) for lo, hi, _ in pieces][1:-1] == [(np.floor(geom.joints[0]), np.ceil(geom.joints[0]))]
    s = np.arange(ch.detectors, dtype=float)
    for lo, hi, g in pieces:
        x, y = g.table.camera.channel(channel).detector_xy(s)
        inside = (s >= lo) & (s <= hi)
        assert np.array_equal(np.column_stack([x, y])[inside], ch.table[inside])
        assert np.abs(np.diff(x, 2)[~inside[1:-1]]).max() < 1e-12     # linear beyond the piece
    # a window away from the folds, across the whole swath
    c0 = next(c for c in range(0, grid.cols - 768, 128) if not geom.in_fold([c, c + 768], pad=64).any()
              and np.isfinite(geom.solve([c, c + 768], [grid.rows / 2] * 2)[0]).all())
    stats = {}
    lines, samples = R.indirect_map(geom, c0, c0 + 768, 0, grid.rows, None, stats)
    assert stats["cells_rows"] > 0
    sc, sr = geom.step_cols(0.02), geom.step_rows(0.02)
    # the pixels no piece claims (rounding at a piece's end), solved one by one
    assert stats.get("pixels_rows", 0) <= 0.01 * stats["cells_rows"] * sc * sr, stats
    rr, cc = np.nonzero(np.abs(samples - geom.joints[0]) < 3.0)
    k = np.random.default_rng(11).choice(rr.size, min(3000, rr.size), replace=False)
    d, inside = _errors(model, channel, grid, crs, geom, lines, samples, c0, cc[k] + c0, rr[k], double=False)
    assert d.size > 1000 and inside > 0.999
    assert np.sqrt(np.mean(d ** 2)) <= 0.02, np.sqrt(np.mean(d ** 2))
    assert d.max() <= 0.05, d.max()


@pytest.mark.parametrize("channel", ["forward", "backward"])
def test_cells_are_right_at_their_row_edges_not_only_at_their_centre(mini_mission, channel):
    """On the turbulent mini strip a cell's along-track interpolation error can be small
    at its centre and grow towards its first or last row (0.003 px at a centre, 0.15 px
    at the row edge before the row-edge checks): the map at the centre column of every
    cell's first and last rows, the pixels farthest from the nodes and the centre
    check, agrees with the exact solution to 0.05 px over the first 1024 columns (the
    strip start, folds and the rough motion between them)."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, channel)
    c0, c1 = 0, min(grid.cols, 1024)
    stats = {}
    lines, samples = R.indirect_map(geom, c0, c1, 0, grid.rows, None, stats)
    sc, sr = geom.step_cols(0.02), geom.step_rows(0.02)
    # nodes every sc columns from c0 and every sr rows from 0: cell centres at sc // 2
    cols = np.arange(c0 + sc // 2, c1, sc)
    rows = np.concatenate([np.arange(0, grid.rows, sr), np.arange(sr - 1, grid.rows, sr)])
    C, Rw = np.meshgrid(cols, rows)
    d, inside = _errors(model, channel, grid, crs, geom, lines, samples, c0, C.ravel(), Rw.ravel(), double=False)
    assert d.size > 20000 and inside > 0.999
    assert stats["cells_edge_failed"] > 0, stats
    assert np.sqrt(np.mean(d ** 2)) <= 0.02, np.sqrt(np.mean(d ** 2))
    assert d.max() <= 0.05, (d.max(), np.sum(d > 0.05))


def test_a_start_far_off_is_solved_again_from_the_predictor(mini_mission):
    """Where the scan lines crowd on the plane without folding back (over 10 lines per
    grid column on the turbulent mini strip), an interpolated start a few lines off
    leaves Newton unconverged (the product had holes there, 34 pixels in one column);
    ChannelGeometry.solve then starts those points again from the line predictor: the
    same solutions as without a start."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, "nadir")
    cols, rows = np.arange(grid.cols, dtype=float), np.arange(16, grid.rows, 32, dtype=float)
    lines = geom.solve(*np.meshgrid(cols, rows))[0].reshape(rows.size, cols.size)
    rate = np.abs(np.diff(lines, axis=1))
    rate[:, geom.in_fold(cols[1:], pad=8)] = 0
    r, c = np.unravel_index(np.argmax(np.nan_to_num(rate)), rate.shape)
    assert rate[r, c] > 10, rate[r, c]
    C, Rw = np.meshgrid(np.arange(c - 3, c + 5, dtype=float), np.arange(max(0, rows[r] - 64), rows[r] + 64))
    ref, ref_s, _ = geom.solve(C, Rw)
    ok = np.isfinite(ref)
    assert ok.sum() > 500
    stats = {}
    got, got_s, _ = geom.solve(C, Rw, guess=ref + 8.0, stats=stats)
    assert stats.get("points_guess_failed", 0) > 0, stats
    assert np.isfinite(got[ok]).all(), np.sum(~np.isfinite(got[ok]))
    assert np.abs(got - ref)[ok].max() < 1e-4 and np.abs(got_s - ref_s)[ok].max() < 1e-3


def test_the_cell_check_finds_the_interpolation_error(mini_mission):
    """ChannelGeometry.check (one secant step of the along-track offset from the
    interpolated line) against the exact solution: the error of a line that is off by
    up to 0.05 line is found to 3 % of it or 5e-4 px, whichever is larger; in folds
    (first root in time) it is the exact solution itself."""
    folder, _ = mini_mission
    model, crs, grid, geom = _geometry(folder, "nadir")
    rng = np.random.default_rng(13)
    cols, rows = rng.uniform(0, grid.cols, 20000), rng.uniform(0, grid.rows, 20000)
    el, es, ed = geom.solve(cols, rows)
    ok = geom.valid(el, es) & ~ed
    cols, rows, el, es = cols[ok], rows[ok], el[ok], es[ok]
    off = rng.uniform(-0.05, 0.05, el.size)
    cl, cs, cd = geom.check(cols, rows, el + off)
    assert np.isfinite(cl).all()
    err = np.abs(cl - (el + off)) - np.abs(off)                 # the error found minus the true one
    assert np.all(np.abs(err) <= np.maximum(0.03 * np.abs(off), 5e-4)), np.abs(err).max()
    assert np.abs(cs - es).max() <= 2e-3
    fold = geom.in_fold(cols)
    if fold.any():
        np.testing.assert_allclose(cl[fold], el[fold], atol=1e-6)


@pytest.mark.parametrize("height,step", [(2048, 48), (1581, 32), (2048, 128), (97, 16)])
def test_spline_rows_by_taps_and_interior_filter_equal_the_dense_spline(height, step):
    """The row expansion of the window splines (the 4 taps per interval, the run of
    interior intervals by one 4-tap filter per offset) against an independent
    evaluation: scipy's not-a-knot cubic spline through the node values, at every
    row; and against the dense float32 matrix of the same spline."""
    from scipy.interpolate import make_interp_spline
    rng = np.random.default_rng(7)
    nodes = np.arange(-2 * step, height - 1 + 3 * step, step, dtype=float)
    values = np.cumsum(rng.normal(0.0, 1.0, (nodes.size, 40)), axis=0) * 30.0     # map-like scale (px)
    Sr = R._SplineRows(nodes, np.arange(height, dtype=float))
    assert (Sr.run is not None) == (height >= 8 * step)
    got = Sr.expand(np.ascontiguousarray((Sr.coef.astype(float) @ values).astype(np.float32)))
    exact = make_interp_spline(nodes, values, k=3, axis=0)(np.arange(height, dtype=float))
    scale = np.abs(exact).max()
    assert np.abs(got - exact).max() <= 2e-6 * scale + 1e-5
    dense = R._spline_matrix(nodes, np.arange(height, dtype=float)) @ values.astype(np.float32)
    assert np.abs(got - dense).max() <= 2e-6 * scale + 1e-5
