"""rectify's indirect map in the strip's folds (scan lines folding back, the plane point
imaged two or more times) against a brute-force reference: the along-track image
coordinate of the plane point evaluated at EVERY line of the fold window (from the
sensor model itself, not rectify's pose table), each sign change refined by bisection
to 1e-4 line, the first root in time taken (docs/conventions.md, "Rectified pixels
imaged twice"). Simulated turbulent ``mini`` mission, truth calibration."""
from __future__ import annotations

import numpy as np
import pytest
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.geometry.projection import along_track_offset
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.products import rectify as R
from threeline.core.products.rectified_grid import rectified_grid


def _roots_by_scan(model, channel, X, l0, l1, pad=16):
    """(first root line (N,), number of roots (N,)) of the along-track offset of the
    points X (N,3) over the lines l0 - pad .. l1 + pad, sampled at every line and each
    bracket bisected to 1e-4 line."""
    L = np.arange(np.floor(l0) - pad, np.ceil(l1) + pad + 1, 1.0)
    n = X.shape[0]
    dx = np.empty((n, L.size))
    for j, line in enumerate(L):
        dx[:, j], _ = along_track_offset(model, channel, np.full(n, line), X)
    s = np.sign(dx)
    change = (s[:, :-1] * s[:, 1:] <= 0) & (s[:, :-1] != 0)
    count = change.sum(axis=1)
    j = np.argmax(change, axis=1)
    lo, hi = L[j].copy(), L[j] + 1.0
    f_lo = dx[np.arange(n), j]
    for _ in range(14):                         # 2^-14 < 1e-4 line
        mid = 0.5 * (lo + hi)
        f_mid, _ = along_track_offset(model, channel, mid, X)
        left = np.sign(f_mid) == np.sign(f_lo)
        lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
        hi = np.where(left, hi, mid)
    root = np.where(count > 0, 0.5 * (lo + hi), np.nan)
    return root, count


def _geometry(mini_mission, channel):
    """(model, crs, grid, ChannelGeometry of ``channel``) of the mini strip on its default plane."""
    folder, _ = mini_mission
    m = load_mission(folder)
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    crs = m.mission_crs()
    H = R.default_height(m)
    grid = rectified_grid(model, H, R.nadir_gsd(model, crs, H), crs)
    return model, crs, grid, R.ChannelGeometry(model, channel, grid, crs)


# forward and backward fold the most (nadir: a few dozen pixels imaged twice); two
# channels keep the test's time down
@pytest.mark.parametrize("channel", ["forward", "backward"])
def test_fold_pixels_take_the_first_root_in_time_exactly(mini_mission, channel):
    model, crs, grid, geom = _geometry(mini_mission, channel)
    assert geom.fold_windows, "the turbulent mini strip folds in every channel"
    lines, samples = R.indirect_map(geom, 0, grid.cols, 0, grid.rows)
    rng = np.random.default_rng(11)
    errors = []
    for lo, hi, l0, l1 in geom.fold_windows:
        c_lo, c_hi = max(int(np.floor(lo)), 0), min(int(np.ceil(hi)), grid.cols - 1)
        cols = rng.integers(c_lo, c_hi + 1, 8000)
        rows = rng.integers(0, grid.rows, 8000)
        X = grid.plane_points_m(crs, cols + 0.5, rows + 0.5)
        root, count = _roots_by_scan(model, channel, X, l0, l1)
        _, s_root = along_track_offset(model, channel, np.where(np.isfinite(root), root, 0.0), X)
        multi = (count >= 2) & geom.valid(root, s_root)
        il, is_ = lines[rows, cols], samples[rows, cols]
        errors.append(np.hypot(il - root, is_ - s_root)[multi])
    d = np.concatenate(errors)
    # dozens to hundreds of the sampled fold pixels are imaged twice or more
    assert d.size > 50, d.size
    assert np.all(np.isfinite(d)), f"{np.sum(~np.isfinite(d))} of {d.size} pixels imaged twice left empty"
    assert d.max() <= 0.05, (d.size, np.sum(d > 0.05), float(np.sqrt(np.mean(d ** 2))), float(d.max()))


def test_the_vectorized_fold_search_is_the_window_search(mini_mission):
    """:meth:`ChannelGeometry.fold_pixels` (the vectorized search the rectification and
    the DTM's back-projection use in folds) against the window search at random sub-pixel
    positions of every fold window of the forward channel: the same first roots and the
    same DOUBLE flags, also for the touches (|dx| at a local minimum below half a pixel
    without a sign change, :func:`projection._bracket`), which it used to miss (about a
    third of the window search's double images on this strip)."""
    _, _, grid, geom = _geometry(mini_mission, "forward")
    rng = np.random.default_rng(5)
    n_double = n_touch = 0
    for lo, hi, l0, l1 in geom.fold_windows:
        cols, rows = rng.uniform(lo, hi, 4000), rng.uniform(0, grid.rows - 1, 4000)
        X = geom.lattice.points(cols, rows)
        wl, ws, wd = geom.window_search(X, l0, l1, cols, rows)
        fl, fs, fd, done = geom.fold_pixels(cols, rows, X, l0, l1)
        assert done.mean() > 0.99
        k = done
        np.testing.assert_array_equal(np.isfinite(fl[k]), np.isfinite(wl[k]))
        both = k & np.isfinite(wl)
        assert np.max(np.abs(fl[both] - wl[both]), initial=0.0) < 1e-4
        assert np.max(np.abs(fs[both] - ws[both]), initial=0.0) < 1e-3
        np.testing.assert_array_equal(fd[k], wd[k])
        n_double += int(wd[k].sum())
        # the doubles that are touches: no second sign change at every line
        L = np.arange(np.floor(l0) - 1, np.ceil(l1) + 2)
        X0, Rm = geom.table.pose(L)
        d = np.flatnonzero(wd & k)
        if d.size:
            dx = geom._dx_all_lines(X[d], X0, Rm)
            s = np.sign(dx)
            n_touch += int(((((s[:, :-1] * s[:, 1:]) <= 0) & (s[:, :-1] != 0)).sum(axis=1) == 1).sum())
    assert n_double > 500 and n_touch > 50, (n_double, n_touch)
