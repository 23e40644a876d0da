"""Scan lines the recorder lost: a strip whose line-time table jumps (60 lines of the
mini strip's 2000 missing from its images). Validation names the gap; the ortho leaves
the ground those lines imaged empty and is the original's elsewhere (it blended the
lines either side across 150 m of ground); a plane point there is left out of the
intersection; a plate cut by the seam is not measured."""
import json
import os
import shutil

import numpy as np
import pytest
from osgeo import gdal

from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.geometry.line_times import LineTimes
from threeline.core.geometry.projection import ground_to_image, image_to_ground
from threeline.core.geometry.terrain import HorizontalPlane
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.io.validation import validate_mission
from threeline.core.matching.targets import next_to_gap
from threeline.core.products import ortho as O
from threeline.core.products.intersect import back_project
from threeline.core.io.rectified_measurements_io import RectifiedMeasurements

LOST = (500, 560)          # lines 500 .. 559 lost


def test_gaps_of_a_line_time_table():
    dt = 0.01
    keep = np.r_[0:500, 560:1000]
    lt = LineTimes(table_lines=np.arange(keep.size), table_times=100.0 + keep * dt)
    g = lt.gaps()
    assert g.shape == (1, 3) and tuple(g[0, :2]) == (499, 500) and g[0, 2] == pytest.approx(61 * dt)
    eps = 0.5 / 61                                   # half a line interval in the gap's line units
    assert list(lt.in_gap([498.0, 499.0, 499.0 + 0.9 * eps, 499.5, 500.0 - 0.9 * eps, 500.0, 700.0])) == \
        [False, False, False, True, False, False, False]
    assert not LineTimes(t0=100.0, dt=dt).gaps().size
    # jitter of a few percent is no gap
    rng = np.random.default_rng(0)
    t = 100.0 + np.cumsum(dt * (1 + 0.05 * rng.standard_normal(1000)))
    assert not LineTimes(table_lines=np.arange(1000), table_times=t).gaps().size
    # a plate of 2 lines' half extent within 3 lines of the seam is cut
    J = np.array([[0.5, 0.0], [0.0, 0.5]])           # px per m: a 4 m plate is 2 px
    assert next_to_gap(lt, 497.6, J, 4.0) and next_to_gap(lt, 501.4, J, 4.0)
    assert not next_to_gap(lt, 496.0, J, 4.0) and not next_to_gap(lt, 503.0, J, 4.0)


@pytest.fixture(scope="module")
def gap_mission(mini_mission, tmp_path_factory):
    folder, _ = mini_mission
    dst = tmp_path_factory.mktemp("gap") / "mission"
    shutil.copytree(folder, dst, ignore=shutil.ignore_patterns("strip02"))
    d = dst / "strips" / "strip01"
    sj = json.loads((d / "strip.json").read_text(encoding="utf-8"))
    n = None
    for ch in ("forward", "nadir", "backward"):
        p = d / f"{ch}.tif"
        a = gdal.Open(str(p)).ReadAsArray()
        n = a.shape[0]
        b = np.concatenate([a[:LOST[0]], a[LOST[1]:]])
        ds = gdal.GetDriverByName("GTiff").Create(str(p) + ".tmp.tif", b.shape[1], b.shape[0], 1, gdal.GDT_Byte,
                                                  ["TILED=YES", "COMPRESS=DEFLATE"])
        ds.GetRasterBand(1).WriteArray(b)
        ds = None
        os.replace(str(p) + ".tmp.tif", p)
    keep = np.r_[0:LOST[0], LOST[1]:n]
    lt = sj["line_times"]
    (d / "line_times.csv").write_text("line,time\n" + "".join(f"{k},{lt['t0'] + o * lt['dt']!r}\n"
                                                               for k, o in enumerate(keep)), encoding="utf-8")
    sj["line_times"] = "line_times.csv"
    (d / "strip.json").write_text(json.dumps(sj), encoding="utf-8")
    for name in ("measurements.csv", "truth/measurements.csv"):       # strip01's rows on kept lines
        path = dst / name
        rows = path.read_text(encoding="utf-8").splitlines()
        hdr = rows[0].split(",")
        li, si = hdr.index("line"), hdr.index("strip")
        out = [rows[0]]
        for r in rows[1:]:
            p = r.split(",")
            if p[si] == "strip02":
                continue
            v = float(p[li])
            if LOST[0] - 0.5 <= v < LOST[1] - 0.5:
                continue
            if v >= LOST[1] - 0.5:
                p[li] = repr(v - (LOST[1] - LOST[0]))
            out.append(",".join(p))
        path.write_text("\n".join(out) + "\n", encoding="utf-8")
    mj = json.loads((dst / "mission.json").read_text(encoding="utf-8"))
    mj["strips"] = [s for s in mj["strips"] if "strip02" not in s]
    (dst / "mission.json").write_text(json.dumps(mj), encoding="utf-8")
    return folder, dst


def _model(folder):
    m = load_mission(folder)
    return m, strip_models(m, str(folder / "truth" / "calibration.json"), names=["strip01"])["strip01"]


def test_validation_names_the_gap(gap_mission):
    _, folder = gap_mission
    result = validate_mission(str(folder / "mission.json"))
    gaps = [p for p in result["problems"] if "gap(s) in the line times" in p["message"]]
    assert result["ok"] and len(gaps) == 1 and gaps[0]["severity"] == "warning"
    assert "between lines 499 and 500" in gaps[0]["message"] and "about 60 line(s)" in gaps[0]["message"]


def test_the_ortho_leaves_the_lost_lines_empty(gap_mission, tmp_path):
    orig, folder = gap_mission
    m0, model0 = _model(orig)
    m1, model1 = _model(folder)
    crs = m0.mission_crs()
    dtm = str(orig / "truth" / "dem.tif")
    # a 300 x 300 section of 3 m cells around the lost lines' ground
    X, _ = image_to_ground(model0, "nadir", np.array([530.0]), np.array([500.0]), HorizontalPlane(250.0))
    x, y, _ = crs.m_to_crs(X)[0]
    p = 3.0
    grid = O.OrthoGrid(np.floor(x / p) * p - 450.0, np.floor(y / p) * p + 450.0, p, 300, 300)
    image0, image1 = (m.strip("strip01").images["nadir"] for m in (m0, m1))
    O.ortho_model(model0, "nadir", image0, dtm, crs, tmp_path / "orig.tif", grid=grid)
    O.ortho_model(model1, "nadir", image1, dtm, crs, tmp_path / "gap.tif", grid=grid)
    A, B = (gdal.Open(str(tmp_path / f)).ReadAsArray().astype(int) for f in ("orig.tif", "gap.tif"))
    va, vb = A[1] > 0, B[1] > 0
    # the cells the lost lines imaged: the original model's exact line of each cell's DTM point
    geom = O.ortho_setup(model0, "nadir", dtm, crs, grid=grid)[1]
    H = O.DtmOnGrid(dtm, grid, crs, str(tmp_path)).heights(0, grid.cols, 0, grid.rows)
    C, R = np.meshgrid(np.arange(grid.cols), np.arange(grid.rows))
    ok = np.isfinite(H)
    lines = np.full(H.shape, np.nan)
    lines[ok], _, _ = ground_to_image(model0, "nadir", geom.points_m(C[ok], R[ok], H[ok]))
    lost = (lines > LOST[0] - 0.4) & (lines < LOST[1] - 0.6)
    assert lost.sum() > 2000 and va[lost].all()
    assert not vb[lost].any()                                      # empty, not blended
    near = (lines > LOST[0] - 2.0) & (lines < LOST[1] + 1.0)      # the seam's cells either side
    both = va & vb & ~near
    assert both.sum() > 0.8 * (va & ~near).sum()
    # elsewhere the original's pixels (1 DN where the interpolated map of the lattice
    # cells next to the gap's kink differs within its 0.01 px tolerance: 103 of 76 320)
    d = np.abs(A[0] - B[0])[both]
    assert d.max() <= 1 and np.mean(d == 0) > 0.995
    assert (vb & ~va).sum() == 0


def test_a_plane_point_on_the_lost_lines_is_left_out(gap_mission):
    orig, folder = gap_mission
    m0, model0 = _model(orig)
    m1, model1 = _model(folder)
    crs = m0.mission_crs()
    # plane points under lines 300 (kept) and 530 (lost) of the original strip
    X, _ = image_to_ground(model0, "nadir", np.array([300.0, 530.0]), np.array([400.0, 400.0]),
                           HorizontalPlane(250.0))
    xyz = crs.m_to_crs(X)
    meas = RectifiedMeasurements(np.array(["A", "B"], object), np.array(["strip01"] * 2, object),
                                 np.array(["nadir"] * 2, object), xyz, np.full(2, np.nan))
    rays, left = back_project({"strip01": model1}, crs, meas)
    assert list(rays.ids) == ["A"] and abs(rays.line[0] - 300.0) < 0.01
    assert len(left) == 1 and left[0]["id"] == "B" and "lines missing from strip01" in left[0]["reason"]


def test_validation_tells_a_table_numbered_from_one(mini_mission, tmp_path):
    """A line,time table written 1 .. n for images of n rows (a tool counting from 1):
    every line would take its successor's time; the warning says why."""
    folder, _ = mini_mission
    dst = tmp_path / "mission"
    shutil.copytree(folder, dst, ignore=shutil.ignore_patterns("*.tif"))
    for p in (folder / "strips").glob("*/*.tif"):
        os.symlink(p, dst / p.relative_to(folder))
    d = dst / "strips" / "strip01"
    sj = json.loads((d / "strip.json").read_text(encoding="utf-8"))
    n = gdal.Open(str(d / "nadir.tif")).RasterYSize
    lt = sj["line_times"]
    (d / "line_times.csv").write_text("line,time\n" + "".join(f"{k + 1},{lt['t0'] + k * lt['dt']!r}\n"
                                                               for k in range(n)), encoding="utf-8")
    sj["line_times"] = "line_times.csv"
    (d / "strip.json").write_text(json.dumps(sj), encoding="utf-8")
    result = validate_mission(str(dst / "mission.json"))
    warn = [p for p in result["problems"] if "line,time table covers lines 1.." in p["message"]]
    assert len(warn) == 1 and warn[0]["severity"] == "warning"
    assert "numbered from 1, and lines are numbered from 0" in warn[0]["message"]
