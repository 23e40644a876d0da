"""The shipped model models/threeline_chain.model3 (``threeline:chain``) run headless by
qgis_process.bin on a small simulated mission given as raw IMU/GPS only: each step
consumes the previous one's outputs and the mechanization runs once (issue 14, issue 12
"In QGIS")."""
import hashlib
import json
import os
import subprocess
import sys

import pytest
from osgeo import gdal

pytestmark = [pytest.mark.qgis, pytest.mark.slow]

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))

QGIS_PROCESS = "/usr/bin/qgis_process.bin"


@pytest.fixture(scope="module")
def raw_mission(tmp_path_factory):
    """A short mission without stored trajectories: every consumer would mechanize."""
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "chain_raw", n_lines=800, n_points=30, store_trajectory=False)


def test_chain_model_runs_headless_with_one_mechanization(qgis_process_env, raw_mission, tmp_path):
    folder, _ = raw_mission
    assert not any((folder / "strips").glob("*/trajectory.csv"))
    adj, ortho, rect = tmp_path / "adjustment", tmp_path / "ortho.tif", tmp_path / "rectified.tif"
    dtm = tmp_path / "dtm.tif"
    proc = subprocess.run(
        [QGIS_PROCESS, "run", "threeline:chain", "--", f"MISSION={folder / 'mission.json'}",
         "CHANNEL=nadir", f"aerotriangulate:ADJUSTMENT={adj}", f"dtm:DTM={dtm}",
         f"ortho:ORTHO={ortho}", f"rectify:RECTIFIED={rect}"],
        env=qgis_process_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=1800)
    log = proc.stdout
    assert proc.returncode == 0, log[-3000:]
    assert "Executed 6 algorithms" in log
    # one mechanization: threeline:mechanize's; tie points and adjustment take its trajectories
    assert log.count("Mechanizing ") == 1 and log.count("mechanizing strip 1/1") == 1
    assert "no trajectory; mechanizing the raw IMU/GPS" not in log
    assert "mechanizing every strip" not in log
    used = [line for line in log.splitlines() if "(threeline:mechanize output) for strip01: not mechanized again"
            in line]
    assert len(used) == 1
    # the adjustment took the tie points of the model's tie-point step
    assert any(line.startswith("more image observations from ") and line.endswith(".csv") for line in log.splitlines())
    summary = json.loads((adj / "summary.json").read_text(encoding="utf-8"))
    assert set(summary["trajectories"]) == {"strip01"}
    assert summary["trajectories"]["strip01"].endswith(os.path.join("strip01", "trajectory.csv"))
    assert "mechanization" not in summary.get("loop", {})
    for name in ("calibration.json", "points.csv", "residuals.gpkg", "report.html"):
        assert (adj / name).is_file(), name
    for path, product in ((ortho, "ortho"), (rect, "rectified"), (dtm, "dtm")):
        ds = gdal.Open(str(path))
        assert ds is not None and ds.RasterCount == 2, path
        assert ds.GetMetadataItem("THREELINE_PRODUCT") == product
        # both images on the adjusted orientation, not direct georeferencing
        digest = hashlib.sha256((adj / "calibration.json").read_bytes()).hexdigest()
        assert ds.GetMetadataItem("THREELINE_CALIBRATION") == "calibration.json sha256=" + digest
