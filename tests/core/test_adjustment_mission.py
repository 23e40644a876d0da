"""The thin mission layer: problem_from_mission + aerotriangulate_mission on the sample mission."""
import json

from threeline.core.adjustment.bundle import AdjustmentSettings
from threeline.core.adjustment.loop import aerotriangulate_mission


def test_sample_mission_end_to_end(tmp_path):
    from threeline.core.io.sample_mission import write_sample_mission
    mission = write_sample_mission(str(tmp_path / "mission"))
    res, paths = aerotriangulate_mission(mission, str(tmp_path / "out"), AdjustmentSettings(blunders="data-snooping"))
    summ = json.loads(open(paths["summary"]).read())
    assert summ["converged"]
    # the sample mission's measurements are noise-free: the check points fit exactly
    assert summ["check"]["n"] >= 1 and summ["check"]["rmse_image_px"] < 1e-3
    assert summ["rejected_observations"] == []
