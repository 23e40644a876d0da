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


def test_trajectories_cut_to_the_strip_adjust_the_same(tmp_path):
    """adjust_mission on the stored trajectories cut to the strip's lines (+1 s, as the
    desktop's "Adjust now") estimates what it estimates on the whole record."""
    import numpy as np
    from threeline.core.adjustment.loop import adjust_mission
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.sample_mission import write_sample_mission
    mission = load_mission(write_sample_mission(str(tmp_path / "mission")))
    s = mission.strips[0]
    full = mission.trajectory(s.name)
    t0, t1 = s.line_times.time(np.array([0.0, s.line_times.n_lines - 1.0]))
    cut = full.between(t0 - 1.0, t1 + 1.0)
    assert len(cut) < 0.8 * len(full)
    assert cut.time[0] <= t0 - 1.0 and cut.time[-1] >= t1 + 1.0
    assert cut.time[1] > t0 - 1.0 and cut.time[-2] < t1 + 1.0      # one record beyond each end
    a = adjust_mission(mission, AdjustmentSettings())
    b = adjust_mission(mission, AdjustmentSettings(), trajectories={s.name: cut})
    assert b.problem.strips[s.name].trajectory is cut
    np.testing.assert_allclose(b.params.free_vector(), a.params.free_vector(), rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.points.X, a.points.X, rtol=0, atol=1e-6)
    assert abs(b.quality["sigma0"] - a.quality["sigma0"]) < 1e-9
