"""core/executor.py: results in task order, one retry, failures naming the task, cancel,
the message without dask.distributed; and (with ``distributed`` installed) rectify and
ortho of a short simulated ``mini`` mission (800 lines) through a LocalCluster of 2 worker processes
against the in-process products, a worker killed in the middle of a run (retried, or
named and nothing left), mechanization per strip, and the tie points of a small 2-strip
block per strip (core/matching/tie_tasks.py) against the in-process run."""
from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from osgeo import gdal
from sim_fixtures import make_mission

import dask_tasks
from threeline.core import executor as E
from threeline.core.errors import Canceled, ThreeLineError
from threeline.core.products import ortho as O
from threeline.core.products import rectify as R
from threeline.core.products import tiled
from threeline.core.progress import Progress

HERE = Path(__file__).resolve().parent
# small windows: the short strip becomes 8 tasks
RSET = R.RectifySettings(band_cols=512, window_rows=256)


def test_local_executor_keeps_order_retries_once_and_names_the_failure(tmp_path):
    with E.LocalExecutor(threads=2) as ex:
        assert ex.map(dask_tasks.square, [(i,) for i in range(7)]) == [i * i for i in range(7)]
        warnings = []

        class Feedback:
            def pushWarning(self, m):  # noqa: N802
                warnings.append(m)

        flag = str(tmp_path / "flag")
        assert ex.map(dask_tasks.fail_once, [(flag, 3)], ["strip07"], Feedback(), what="mechanization") == [9]
        assert "mechanization strip07 failed (OSError: transient failure)" in warnings[0]
        with pytest.raises(ThreeLineError, match=r"tile 2\.\.4 failed after 2 attempts .*ValueError: bad value 5"):
            ex.map(dask_tasks.always_fail, [(5,)], ["tile 2..4"])


def test_cancel_stops_the_map():
    p = Progress()
    p.cancel()
    with E.LocalExecutor(threads=1) as ex, pytest.raises(Canceled):
        ex.map(dask_tasks.square, [(1,), (2,)], progress=p)


def test_scheduler_without_distributed_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)     # import distributed -> ImportError
    monkeypatch.setenv(E.SCHEDULER_ENV, "tcp://cluster:8786")
    assert E.scheduler_address("") == "tcp://cluster:8786"
    with pytest.raises(ThreeLineError, match=r"SCHEDULER tcp://cluster:8786: dask.distributed is not installed.*"
                                             r"pip install \"dask\[distributed\]\""):
        E.open_executor("")
    monkeypatch.delenv(E.SCHEDULER_ENV)
    assert isinstance(E.open_executor(""), E.LocalExecutor)


# --------------------------------------------------------------------------- Dask
def _real_dask():
    """Drop a ``dask`` that is this checkout (pytest's importlib mode names the repo root
    package after its folder, and a worktree may be called dask)."""
    m = sys.modules.get("dask")
    if m is not None and Path(getattr(m, "__file__", "") or "").resolve().parent == HERE.parents[1]:
        del sys.modules["dask"]


@pytest.fixture(scope="module")
def cluster():
    """The address of a LocalCluster of 2 worker processes, run by a Python of its own
    (tests/core/dask_tasks.py) so that no scheduler or nanny lives in this process."""
    _real_dask()
    pytest.importorskip("distributed")
    # the workers import threeline (the Makefile's PYTHONPATH) and dask_tasks (this folder)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE)] + [p for p in sys.path if p.endswith("plugins")]
                                                     + [os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, str(HERE / "dask_tasks.py"), "2", "1.5GiB"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, env=env, text=True)
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://"), address
        yield address
    finally:
        proc.stdin.close()
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            proc.kill()
        proc.stdout.close()


def _read(path):
    ds = gdal.Open(str(path))
    out = ds.ReadAsArray(), ds.GetGeoTransform(), ds.GetMetadata()
    ds = None
    return out


def _same_product(a, b):
    (da, gta, mda), (db, gtb, mdb) = _read(a), _read(b)
    assert da.shape == db.shape
    np.testing.assert_allclose(gta, gtb, rtol=0, atol=1e-6)
    assert np.abs(da.astype(int) - db.astype(int)).max() <= 1
    assert (da[-1] > 0).sum() > 0.3 * da[-1].size          # the alpha band covers the strip
    assert mda == mdb


@pytest.fixture(scope="module")
def products(tmp_path_factory):
    """A short mission and its in-process rectified and ortho products (the reference
    of the Dask runs)."""
    folder, _ = make_mission(tmp_path_factory, "dask", n_lines=800)
    out = tmp_path_factory.mktemp("local")
    cal = str(folder / "truth" / "calibration.json")
    R.rectify(folder, out / "rect.tif", calibration=cal, settings=RSET)
    O.ortho(folder, out / "ortho.tif", str(folder / "truth" / "dem.tif"), calibration=cal, pixel_size=4.0)
    return folder, cal, out


# a minute on a free machine; the margin is for a machine shared with other jobs
@pytest.mark.timeout(1800)
def test_dask_products_equal_the_local_ones(cluster, products, tmp_path):
    folder, cal, out = products
    s = tiled.rectify(folder, tmp_path / "rect.tif", calibration=cal, settings=RSET,
                      scheduler=cluster)
    assert s["tiles"] >= 8 and "Dask" in s["executor"]
    _same_product(out / "rect.tif", tmp_path / "rect.tif")
    s = tiled.ortho(folder, tmp_path / "ortho.tif", str(folder / "truth" / "dem.tif"), calibration=cal,
                    pixel_size=4.0, scheduler=cluster)
    assert s["tiles"] >= 2 and s["cells"] > 0
    assert s["dtm_heights_per_tile"]          # the workers' own heights (DtmOnGrid), no warped grid
    _same_product(out / "ortho.tif", tmp_path / "ortho.tif")
    assert sorted(os.listdir(tmp_path)) == ["ortho.tif", "rect.tif"]     # no tiles left beside them


@pytest.mark.timeout(1800)
def test_a_killed_worker_is_retried_or_named_and_leaves_nothing(cluster, products, tmp_path, monkeypatch):
    folder, cal, out = products
    cols = gdal.Open(str(out / "rect.tif")).RasterXSize
    target = (0, min(cols, 512), 256, 512)          # the second window of the first band
    flag = str(tmp_path / "killed")
    monkeypatch.setattr(tiled, "rectify_tile", functools.partial(dask_tasks.kill_worker_once, tiled.rectify_tile,
                                                                 flag, target))
    runs = tmp_path / "runs"
    runs.mkdir()
    s = tiled.rectify(folder, runs / "rect.tif", calibration=cal, settings=RSET, scheduler=cluster)
    assert os.path.exists(flag) and s["tiles"] >= 8
    _same_product(out / "rect.tif", runs / "rect.tif")
    # a tile that kills its worker every time: named, and neither product nor tiles left
    monkeypatch.setattr(tiled, "rectify_tile", functools.partial(dask_tasks.kill_worker_once, tiled.rectify_tile,
                                                                 None, target))
    with pytest.raises(ThreeLineError, match=rf"rectification strip01 nadir tile 0\.\.{target[1]} x 256\.\.512 "
                                             r"failed after 2 attempts"):
        tiled.rectify(folder, runs / "again.tif", calibration=cal, settings=RSET, scheduler=cluster)
    assert sorted(os.listdir(runs)) == ["rect.tif"]


def test_mechanize_on_dask_equals_the_local_run(cluster, tmp_path):
    import json

    from threeline.core.io.sample_mission import write_sample_mission
    from threeline.core.workflows.mechanize import mechanize
    m = write_sample_mission(tmp_path / "mission")
    local = mechanize(m, tmp_path / "local", "ekf", alignment="level")
    remote = mechanize(m, tmp_path / "dask", "ekf", alignment="level", scheduler=cluster)
    for name in ("trajectory.csv", "sensor_errors.csv", "exterior_orientation.csv"):
        assert (tmp_path / "dask" / "strip01" / name).read_bytes() == \
            (tmp_path / "local" / "strip01" / name).read_bytes()

    def same(summary):             # all but the run time
        return {k: v for k, v in summary["strips"]["strip01"].items() if k != "runtime_s"}

    assert same(remote) == same(local)
    assert same(json.loads((tmp_path / "dask" / "summary.json").read_text())) == \
        same(json.loads((tmp_path / "local" / "summary.json").read_text()))


@pytest.fixture(scope="module")
def two_strips(tmp_path_factory):
    """A small 2-strip block (side overlap 30 %, 400 lines, binning 24) and its tie points
    found in this process: the reference of the Dask run."""
    from threeline.core.workflows.tiepoints import tiepoints
    folder, _ = make_mission(tmp_path_factory, "ties2", preset="block", n_strips=2, binning=24, n_lines=400,
                             n_points=20)
    out = tmp_path_factory.mktemp("ties_local")
    summary = tiepoints(folder, str(out / "measurements.csv"), settings=_tie_settings(), signalized=False)
    return folder, out, summary


def _tie_settings():
    """Small cells, two channels and coarse prediction maps: a short run."""
    from threeline.core.matching.tiepoints import TiePointSettings
    return TiePointSettings(cell=48, channels=["nadir", "forward"], map_line_step=6.0, map_sample_step=32.0)


def _without_times(stats):
    return {k: {n: v for n, v in s.items() if not n.endswith("seconds")} for k, s in stats.items()}


@pytest.mark.timeout(1800)
def test_tiepoints_on_dask_equal_the_local_ones(cluster, two_strips, tmp_path):
    """The per-strip tasks (boresight refinement, matching) on 2 worker processes give
    the tie points of the in-process run: the same points and rays, positions and sigmas
    equal to 1e-6 px (Dask's workers run BLAS on one thread, so the last bits of the
    least-squares matching may differ: about 1e-12 px)."""
    from threeline.core.io.measurements_io import read_measurements
    from threeline.core.workflows.tiepoints import tiepoints
    folder, out, local = two_strips
    messages = []

    class Feedback:
        def pushInfo(self, m):  # noqa: N802
            messages.append(m)

    remote = tiepoints(folder, str(tmp_path / "measurements.csv"), settings=_tie_settings(), signalized=False,
                       scheduler=cluster, progress=Feedback())
    assert any("2 strips on Dask scheduler" in m for m in messages)
    # the tasks' messages come back: one boresight refinement and one matching per strip
    assert sum("prediction boresight correction" in m or "to refine the boresight" in m for m in messages) == 2
    assert sum(m.startswith(("strip01: ", "strip02: ")) and "interest points" in m for m in messages) == 2
    a, b = read_measurements(str(out / "measurements.csv")), read_measurements(str(tmp_path / "measurements.csv"))
    for f in ("ids", "strip", "channel", "source"):
        assert list(getattr(a, f)) == list(getattr(b, f)), f
    for f in ("line", "sample", "sigma_px"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=1e-6, err_msg=f)
    assert remote["tie_points"] == local["tie_points"] >= 10
    np.testing.assert_allclose([remote["prediction_boresight_deg"][s] for s in ("strip01", "strip02")],
                               [local["prediction_boresight_deg"][s] for s in ("strip01", "strip02")], atol=1e-12)
    assert _without_times(remote["stats"]) == _without_times(local["stats"])
    # points of one strip measured in the other: the strips' tasks match across strips
    strips_of = {}
    for i, s in zip(a.ids, a.strip):
        strips_of.setdefault(i, set()).add(s)
    assert sum(len(v) == 2 for v in strips_of.values()) >= 3
