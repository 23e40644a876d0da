"""TRAJECTORIES of threeline:aerotriangulate (issue 14, chaining): the mechanization
output is adjusted instead of the stored trajectories or a repeated mechanization."""
import json
import shutil

import pytest

from threeline.core.errors import InputError, OutputError
from threeline.core.io.mission_io import load_mission
from threeline.core.workflows.aerotriangulate import aerotriangulate


def _trajectory_folder(mission_path, folder):
    """A mechanize-like OUTPUT_FOLDER: <strip>/trajectory.csv, a copy of the stored one."""
    mission = load_mission(str(mission_path))
    for s in mission.strips:
        (folder / s.name).mkdir(parents=True)
        shutil.copy(s.trajectory_path, folder / s.name / "trajectory.csv")
    return [s.name for s in mission.strips]


def test_given_trajectories_are_adjusted_and_named(tmp_path, good_mission):
    trajs = tmp_path / "mech"
    names = _trajectory_folder(good_mission, trajs)
    res_a, _ = aerotriangulate(good_mission, tmp_path / "a")
    res_b, paths = aerotriangulate(good_mission, tmp_path / "b", trajectories=trajs)
    # the same trajectory data, read from the mechanization folder: the same adjustment
    assert res_b.quality["sigma0"] == pytest.approx(res_a.quality["sigma0"], rel=1e-9)
    summary = json.loads((tmp_path / "b" / "summary.json").read_text(encoding="utf-8"))
    assert summary["trajectories"] == {n: str(trajs / n / "trajectory.csv") for n in names}
    stored = json.loads((tmp_path / "a" / "summary.json").read_text(encoding="utf-8"))["trajectories"]
    assert stored == {s.name: s.trajectory_path for s in load_mission(str(good_mission)).strips}


def test_given_trajectories_change_the_adjustment(tmp_path, good_mission):
    """The folder's trajectories are really used: shifted heights move the result."""
    trajs = tmp_path / "mech"
    names = _trajectory_folder(good_mission, trajs)
    path = trajs / names[0] / "trajectory.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    col = lines[0].split(",").index("h")
    rows = [row.split(",") for row in lines[1:]]
    for row in rows:
        row[col] = repr(float(row[col]) + 3.0)
    path.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n", encoding="utf-8")
    res_a, _ = aerotriangulate(good_mission, tmp_path / "a")
    res_b, _ = aerotriangulate(good_mission, tmp_path / "b", trajectories=trajs)
    assert res_b.quality["sigma0"] != pytest.approx(res_a.quality["sigma0"], rel=1e-6)


def test_missing_strip_and_output_over_the_trajectories_are_errors(tmp_path, good_mission):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError) as e:
        aerotriangulate(good_mission, tmp_path / "out", trajectories=empty)
    assert str(empty) in str(e.value) and "trajectory.csv" in str(e.value)
    trajs = tmp_path / "x" / "mech"
    _trajectory_folder(good_mission, trajs)
    with pytest.raises(OutputError) as e:
        aerotriangulate(good_mission, tmp_path / "x", trajectories=trajs)     # would replace the input folder
    assert "trajectory.csv" in str(e.value)
    assert trajs.is_dir() and not (tmp_path / "out").exists()
