"""Products of a strip flown south-west (heading 235 deg), not along a grid axis: the
rectified grid's rotated geotransform (columns in the flight direction, rows to its
right), plates where the true rays meet the plane, and the north-up ortho, whose corners
lie beyond the strip's ends (:meth:`.ortho.OrthoGeometry.beyond_ends`): there the
back-projection gives up at once, and the product is unchanged (the exact per-pixel
solution at a strip end, the targets and the NCC against the truth ortho)."""
from __future__ import annotations

import math
import tempfile

import numpy as np
import pytest
from osgeo import gdal
from sim_fixtures import make_mission
from test_rectify import _plate_positions

from threeline.core.geometry.projection import ground_to_image, image_to_ground
from threeline.core.ins.orientation import strip_models
from threeline.core.io.ground_points_io import read_ground_points
from threeline.core.io.mission_io import load_mission
from threeline.core.products import ortho as O
from threeline.core.products import rectify as R
from threeline.core.products.ortho_check import ortho_against_reference
from threeline.core.products.rectified_grid import rectified_grid

HEADING = 235.0


@pytest.fixture(scope="module")
def diagonal(tmp_path_factory):
    """(folder, model with the truth calibration, mission CRS) of a 1200-line mini strip
    flown at 235 deg."""
    folder, _ = make_mission(tmp_path_factory, "diagonal", heading_deg=HEADING, n_lines=1200, n_points=80)
    m = load_mission(folder)
    model = strip_models(m, str(folder / "truth" / "calibration.json"))["strip01"]
    return folder, model, m.mission_crs()


def test_rectified_grid_follows_a_south_west_track(diagonal, tmp_path):
    folder, model, crs = diagonal
    out = tmp_path / "nadir.tif"
    R.rectify(folder, out, channel="nadir", calibration=str(folder / "truth" / "calibration.json"))
    ds = gdal.Open(str(out))
    gt = ds.GetGeoTransform()
    p = math.hypot(gt[1], gt[4])
    t = math.radians(float(ds.GetMetadataItem("THREELINE_TRACK_DEG")))
    assert abs(math.degrees(t) - HEADING) < 3.0
    # SPEC: the column axis has the track's azimuth (clockwise from grid north), the rows
    # point to the right of the flight (azimuth + 90 deg)
    # (the metadata item is written to 1e-6 deg)
    axes = [(1, t), (4, t), (2, t + math.pi / 2), (5, t + math.pi / 2)]
    for k, a in axes:
        f = math.sin(a) if k in (1, 2) else math.cos(a)
        assert gt[k] == pytest.approx(p * f, abs=1e-6 * p), k
    m = load_mission(folder)
    H = float(ds.GetMetadataItem("THREELINE_PLANE_H"))
    grid = rectified_grid(model, H, R.nadir_gsd(model, crs, R.default_height(m)), crs)
    assert grid.geotransform == pytest.approx(gt)
    found = _plate_positions(folder, ds.GetRasterBand(1).ReadAsArray(), ds.GetRasterBand(2).ReadAsArray(),
                             grid, model, "nadir", crs)
    assert len(found) > 25
    d = np.array([f[0] - f[1] for f in found.values()])
    assert np.all(np.sqrt(np.mean(d ** 2, axis=0)) <= 0.3)


def test_points_beyond_the_strip_ends_are_given_up_at_once(diagonal, monkeypatch):
    """Ground points on the track's extension, 0 .. 3000 m beyond either end: those more
    than the end margin (64 lines here, ~190 m) away are flagged, have no image point
    by the exact scan-line search either, and reach no ground_to_image in solve; those
    inside the margin go to the full solver as before."""
    folder, model, crs = diagonal
    surface = O.terrain_surface(O.open_dtm(folder / "truth" / "dem.tif"), model, "nadir", crs)
    grid = O.ortho_grid(model, "nadir", crs, surface, 3.0)
    geom = O.OrthoGeometry(model, "nadir", grid, crs, surface, O.OrthoSettings())
    n = model.n_lines
    det = model.camera.channel("nadir").detectors
    X0, _ = model.pose(np.array([0.0, n - 1.0]))
    along = (X0[1] - X0[0]) / np.linalg.norm(X0[1] - X0[0])
    advance = np.linalg.norm(X0[1] - X0[0]) / (n - 1)
    margin_m = geom.end_margin_lines * advance
    assert geom.end_margin_lines == pytest.approx(64.0) and 150.0 < margin_m < 250.0
    ends, _ = image_to_ground(model, "nadir", np.array([0.0, n - 1.0]), np.full(2, det / 2.0), surface)
    dist = np.array([0.0, 20.0, 100.0, 0.6 * margin_m, 1.5 * margin_m, 1000.0, 3000.0])
    X = np.concatenate([ends[0] - dist[:, None] * along, ends[1] + dist[:, None] * along])
    X[:, 2] = ends[:, 2].mean()
    d = np.concatenate([dist, dist])
    flagged = geom.beyond_ends(X)
    assert not flagged[d <= 0.6 * margin_m].any()
    assert flagged[d >= 1.5 * margin_m].all()
    el, es, _ = ground_to_image(model, "nadir", X[flagged])
    assert not geom.valid(el, es).any()
    calls = []
    real = O.ground_to_image
    monkeypatch.setattr(O, "ground_to_image", lambda t, c, P, **k: calls.append(len(P)) or real(t, c, P, **k))
    lines, samples = geom.solve(X)
    assert np.isnan(lines[flagged]).all() and sum(calls) <= 2 * (~flagged).sum()
    assert np.isfinite(lines[d == 0.0]).all()


def test_ortho_of_the_diagonal_strip(diagonal, tmp_path):
    folder, model, crs = diagonal
    out = tmp_path / "ortho.tif"
    s = O.ortho(folder, out, str(folder / "truth" / "dem.tif"), channel="nadir",
                calibration=str(folder / "truth" / "calibration.json"), pixel_size=3.0)
    xyz = read_ground_points(str(folder / "truth" / "ground_points.csv")).xyz
    ncc, offs = ortho_against_reference(out, folder / "truth" / "ortho.tif", xyz[:, :2])
    assert ncc >= 0.9 and len(offs) >= 25
    assert np.all(np.sqrt(np.mean(offs ** 2, axis=0)) <= 0.5)
    # a tile at the strip's first line (its corner beyond the end): the map against the
    # exact per-pixel solution
    surface = O.terrain_surface(O.open_dtm(folder / "truth" / "dem.tif"), model, "nadir", crs)
    grid = O.ortho_grid(model, "nadir", crs, surface, 3.0)
    assert (grid.cols, grid.rows) == (s["cols"], s["rows"])
    geom = O.OrthoGeometry(model, "nadir", grid, crs, surface, O.OrthoSettings())
    start, _ = image_to_ground(model, "nadir", np.array([0.0]), np.array([model.camera.channel("nadir").detectors / 2]),
                               surface)
    gt = grid.geotransform
    x, y = crs.m_to_crs(start)[0, :2]
    c, r = (x - gt[0]) / gt[1], (y - gt[3]) / gt[5]
    c0, r0 = int(np.clip(c - 128, 0, grid.cols - 256)), int(np.clip(r - 128, 0, grid.rows - 256))
    with tempfile.TemporaryDirectory() as d:
        H = gdal.Open(O.warp_dtm(folder / "truth" / "dem.tif", grid, crs.wkt(), d)).ReadAsArray(
            c0, r0, 256, 256).astype(float)
    lines, samples = geom.indirect_map(c0, c0 + 256, r0, r0 + 256, H)
    i, j = (a.ravel() for a in np.mgrid[0:256:2, 0:256:2])
    X = geom.points_m(c0 + j, r0 + i, H[i, j])
    assert geom.beyond_ends(X).mean() > 0.05                  # the tile reaches beyond the start
    el, es, _ = ground_to_image(model, "nadir", X)
    inside = geom.valid(el, es)
    assert inside.mean() > 0.2
    assert np.array_equal(geom.valid(lines[i, j], samples[i, j]), inside)
    err = np.hypot(lines[i, j] - el, samples[i, j] - es)[inside]
    assert err.max() <= 0.05, err.max()
