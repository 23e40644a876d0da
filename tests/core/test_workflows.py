"""core/workflows and their helpers without QGIS: atomic results folders, the output
guard, plain names, the one mechanization loop."""
import os

import pytest

from threeline.core.errors import InputError, OutputError
from threeline.core.io.atomic import RESULTS_MARKER, atomic_folder
from threeline.core.io.names import file_name_problem, join_name
from threeline.core.io.output_guard import check_output


def test_plain_names():
    for ok in ("strip01", "Streifen_ä", "a.b", "x-1"):
        assert file_name_problem(ok) is None, ok
    for bad in ("", " ", ".", "..", "../x", "a/b", "a\\b", "/abs", "C:x", "NUL", "com1.txt", "a\x00b",
                "bell\x07", "x.", "a|b", "é" * 200):
        assert file_name_problem(bad), bad
    with pytest.raises(OutputError) as e:
        join_name("/out", "../../etc")
    assert "path separator" in str(e.value)


def test_atomic_folder_replaces_whole_and_cleans_up(tmp_path):
    out = tmp_path / "res"
    with atomic_folder(out) as tmp:
        (open(os.path.join(tmp, "a.txt"), "w")).write("1")
        assert not out.exists()                        # nothing visible before the end
    assert (out / "a.txt").read_text() == "1" and (out / RESULTS_MARKER).is_file()
    with atomic_folder(out) as tmp:
        open(os.path.join(tmp, "b.txt"), "w").write("2")
    assert not (out / "a.txt").exists() and (out / "b.txt").is_file()
    with pytest.raises(RuntimeError):
        with atomic_folder(out) as tmp:
            open(os.path.join(tmp, "c.txt"), "w").write("3")
            raise RuntimeError("late failure")
    assert sorted(os.listdir(out)) == sorted(["b.txt", RESULTS_MARKER])   # the earlier run intact
    assert sorted(os.listdir(tmp_path)) == ["res"]                        # no temporary or lock left


def test_atomic_folder_errors_name_the_folder(tmp_path):
    with pytest.raises(OutputError) as e:
        with atomic_folder("/proc/threeline-test/out"):
            pass
    assert "/proc" in str(e.value)
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError) as e:
        with atomic_folder(tmp_path / "f"):
            pass
    assert "not a folder" in str(e.value)


def test_output_guard(tmp_path, good_mission):
    m = good_mission.parent
    for out in (m, m / "sub", m / "strip01" / "x", tmp_path):
        with pytest.raises(OutputError):
            check_output(out, good_mission)
    check_output(tmp_path / "elsewhere", good_mission)
    with pytest.raises(OutputError):
        check_output(m / "report.json", m, folder=False)
    extra = tmp_path / "extra" / "m.csv"
    with pytest.raises(OutputError) as e:
        check_output(tmp_path / "extra", good_mission, inputs=[extra])
    assert "input file" in str(e.value)


def test_late_aerotriangulation_failure_leaves_nothing(tmp_path, good_mission, monkeypatch):
    """'A late failure leaves a half-written folder (calibration and points without a
    summary)'."""
    from threeline.core.adjustment import report
    from threeline.core.adjustment.bundle import AdjustmentSettings
    from threeline.core.workflows.aerotriangulate import aerotriangulate

    out = tmp_path / "at"

    def broken(path, result, **kwargs):
        raise OSError("disk full (simulated)")
    monkeypatch.setattr(report, "write_report", broken)
    with pytest.raises(OSError):
        aerotriangulate(good_mission, out, AdjustmentSettings(blunders="none"))
    assert os.listdir(tmp_path) == [good_mission.parent.name]


def test_mechanize_workflow_and_the_old_entry_point_share_the_loop(tmp_path, good_mission):
    """One mission-level loop: integrate_strips behind the workflow and mechanize_strips."""
    import numpy as np

    from threeline.core.ins.integration import mechanize_strips
    from threeline.core.io.mission_io import load_mission
    from threeline.core.io.trajectory_io import read_trajectory_csv
    from threeline.core.workflows.mechanize import mechanize

    summary = mechanize(good_mission, tmp_path / "m", "ekf", alignment="level")
    tr = read_trajectory_csv(tmp_path / "m" / "strip01" / "trajectory.csv")
    tr2 = mechanize_strips(load_mission(good_mission), "ekf", alignment="level")["strip01"]
    assert summary["strips"]["strip01"]["imu_epochs"] == len(tr.time) == len(tr2.time)
    assert np.allclose(tr.h, tr2.h, atol=1e-3)
    with pytest.raises(InputError):
        mechanize(good_mission, tmp_path / "m2", "nonsense-method")
    assert not (tmp_path / "m2").exists()


def test_a_detected_plate_beside_a_manual_measurement_counts_a_relabelled_copy_does_not(tmp_path, good_mission):
    """Two sources of one point (manual and a plate detected by threeline:tiepoints,
    source=auto) are two observations, as the adjustment always used them (the demo's
    check-point figures depend on it); an auto row at the very same line and sample is
    a relabelled copy and is left out with a warning."""
    import json

    from threeline.core.io.measurements_io import read_measurements
    from threeline.core.io.mission_io import load_mission
    from threeline.core.workflows.inputs import duplicate_measurements

    folder = good_mission.parent
    doc = json.loads(good_mission.read_text(encoding="utf-8"))
    base = folder / doc["measurements"][0]
    manual = read_measurements(base)
    lines = base.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:] if ln and not ln.startswith("#")]
    k_src, k_line = header.index("source"), header.index("line")

    def write(name, shift):
        out = [",".join(header)]
        for r in rows:
            r = list(r)
            r[k_src] = "auto"
            r[k_line] = repr(float(r[k_line]) + shift)
            out.append(",".join(r))
        (folder / name).write_text("\n".join(out) + "\n", encoding="utf-8")

    write("detected.csv", 0.07)
    doc["measurements"] = [doc["measurements"][0], "detected.csv"]
    good_mission.write_text(json.dumps(doc), encoding="utf-8")
    mission = load_mission(good_mission, open_images=False)
    assert duplicate_measurements(mission) == []
    assert len(mission.measurements) == 2 * len(manual)

    write("detected.csv", 0.0)
    mission = load_mission(good_mission, open_images=False)
    problems = duplicate_measurements(mission)
    assert len(problems) == len(manual) and all(p.severity == "warning" for p in problems)
    assert "same line and sample" in str(problems[0]) and len(mission.measurements) == len(manual)


def test_mechanize_reports_the_attitude_sigmas_and_a_weak_heading(tmp_path, good_mission):
    """The log names each strip's median attitude sigmas and, when the heading sigma is
    above HEADING_WEAK times the roll/pitch sigma (a record without a turn, issue 15),
    says what to fly."""
    from feedback import Feedback

    from threeline.core.workflows.mechanize import HEADING_WEAK, mechanize

    fb = Feedback()
    summary = mechanize(good_mission, tmp_path / "m", "ekf", alignment="level", progress=fb)
    for name, st in summary["strips"].items():
        r, p, h = (st[f"median_sigma_{k}_deg"] for k in ("roll", "pitch", "heading"))
        line = [m for m in fb.infos if m.startswith(f"{name}: attitude sigma")]
        assert line == [f"{name}: attitude sigma (median) roll {r:.4f}, pitch {p:.4f}, heading {h:.4f} deg"]
        weak = [m for m in fb.infos if m.startswith(f"{name}: the heading is weakly observable")]
        # the good mission's strip is a straight line without a turn: heading sigma 0.28 deg
        assert h > HEADING_WEAK * max(r, p)
        assert len(weak) == 1 and "docs/ins.md" in weak[0]
