"""issue 15, "Hostile input": broken missions through processing.run. Each test failed
before the fix (the defect it names is quoted from the issue)."""
import json
import os
import shutil

import numpy as np
import pytest
from qgis.core import QgsProcessingException

pytestmark = pytest.mark.qgis


def _run(alg, **params):
    import processing
    return processing.run(f"threeline:{alg}", {k: (str(v) if isinstance(v, os.PathLike) else v)
                                               for k, v in params.items()})


def _fails(alg, **params):
    with pytest.raises(QgsProcessingException) as excinfo:
        _run(alg, **params)
    return str(excinfo.value)


def _edit_json(path, **changes):
    doc = json.loads(path.read_text(encoding="utf-8"))
    for k, v in changes.items():
        if v is None:
            doc.pop(k, None)
        else:
            doc[k] = v
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")


def _edit_csv(path, fn):
    """Apply ``fn(header, rows)`` (rows: lists of str) to a CSV without comments."""
    lines = path.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:] if ln and not ln.startswith("#")]
    header, rows = fn(header, rows)
    path.write_text("\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n", encoding="utf-8")


def _scale_columns(path, columns, factor):
    def fn(header, rows):
        idx = [header.index(c) for c in columns]
        for r in rows:
            for i in idx:
                r[i] = repr(float(r[i]) * factor)
        return header, rows
    _edit_csv(path, fn)


def _snapshot(folder):
    return {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


AT = dict(ATTITUDE_MODEL="offset-drift", BLUNDER_HANDLING="data-snooping", SELF_CALIBRATION="none")


def test_strip_name_that_is_a_path_writes_nothing(threeline_provider, good_mission, tmp_path):
    """'A strip name such as ../../../x makes mechanize and aerotriangulate write outside
    OUTPUT_FOLDER'."""
    _edit_json(good_mission.parent / "strip01" / "strip.json", name="../../x")
    out = tmp_path / "deep" / "er" / "out"
    for alg, extra in (("mechanize", {"METHOD": "ekf"}), ("aerotriangulate", AT)):
        msg = _fails(alg, MISSION=good_mission, OUTPUT_FOLDER=out, **extra)
        assert "strip.json" in msg and "name" in msg and "plain file name" in msg, msg
    assert not (tmp_path / "deep" / "x").exists() and not out.exists()


def test_output_folder_in_or_around_the_mission_is_refused(threeline_provider, good_mission, tmp_path):
    """'aerotriangulate with OUTPUT_FOLDER = the mission folder replaces the mission's
    strips/<name>/trajectory.csv'."""
    folder = good_mission.parent
    before = _snapshot(folder)
    for out in (folder, folder / "results", tmp_path):
        msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
        assert "mission" in msg and ("inside" in msg or "is the mission folder" in msg or "contains" in msg), msg
    msg = _fails("mechanize", MISSION=good_mission, OUTPUT_FOLDER=folder / "strip01", METHOD="ekf")
    assert "mission folder" in msg
    assert _snapshot(folder) == before


def test_gps_in_radians_stops_mechanize_and_aerotriangulate(threeline_provider, good_mission, tmp_path):
    """'GPS latitude/longitude in radians gives a "successful" run with an 18 862 km
    check error'; the file is named by its path, not its basename only."""
    gps = good_mission.parent / "strip01" / "gps.csv"
    _scale_columns(gps, ("lat", "lon"), np.pi / 180)
    for alg, extra in (("mechanize", {"METHOD": "ekf"}), ("aerotriangulate", AT)):
        out = tmp_path / alg
        msg = _fails(alg, MISSION=good_mission, OUTPUT_FOLDER=out, **extra)
        assert str(gps) in msg and "radians" in msg, msg
        assert not out.exists(), "a failed run left a folder"


def test_imu_increments_in_degrees_stop_mechanize(threeline_provider, good_mission, tmp_path):
    """'IMU increments in degrees give km innovations and only a warning'."""
    imu = good_mission.parent / "strip01" / "imu.csv"
    _scale_columns(imu, ("dtheta_x", "dtheta_y", "dtheta_z"), 180 / np.pi)
    msg = _fails("mechanize", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "m", METHOD="ekf")
    assert str(imu) in msg and "degrees" in msg, msg


def test_rerun_replaces_the_results_folder_whole(threeline_provider, good_mission, tmp_path):
    """'a re-run leaves stale strips/<old>/ folders'; two runs never mix."""
    out = tmp_path / "at"
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    stale = out / "strips" / "old" / "trajectory.csv"
    stale.parent.mkdir()
    stale.write_text("stale")
    first = json.loads((out / "summary.json").read_text())
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    assert not stale.exists() and (out / "residuals.gpkg").is_file()
    assert json.loads((out / "summary.json").read_text())["sigma0"] == pytest.approx(first["sigma0"])
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".at.")], os.listdir(tmp_path)
    # a run holding the folder's lock: the second fails cleanly and leaves the first's
    lock = tmp_path / ".at.lock"
    lock.write_text(f"{os.getppid()}\n")
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    assert "another run" in msg and str(lock) in msg
    assert (out / "summary.json").is_file()
    # a lock left by a process that died is taken over
    lock.write_text("999999999\n")
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    assert not lock.exists()


def test_user_folder_and_file_outputs_are_clear_errors(threeline_provider, good_mission, tmp_path):
    """'Tracebacks instead of messages: aerotriangulate into an OUTPUT_FOLDER that is a
    file'; a user's non-empty folder is never replaced."""
    f = tmp_path / "a_file"
    f.write_text("x")
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=f, **AT)
    assert str(f) in msg and "not a folder" in msg, msg
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=mine, **AT)
    assert "not empty" in msg and (mine / "notes.txt").read_text() == "keep me"


def test_huge_detector_count_names_the_camera_field(threeline_provider, good_mission, tmp_path):
    """'a huge detector count (MemoryError)'."""
    cam = good_mission.parent / "camera.json"
    doc = json.loads(cam.read_text())
    doc["channels"][0]["detectors"] = 10 ** 12
    cam.write_text(json.dumps(doc, indent=1))
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "at", **AT)
    assert "camera.json" in msg and "detectors" in msg and "line" in msg, msg


def test_tiepoints_on_a_bad_mission_file(threeline_provider, good_mission, tmp_path):
    """'tie points on any bad mission file' gave a traceback."""
    gp = good_mission.parent / "ground_points.csv"
    _edit_csv(gp, lambda h, rows: (h, [rows[0][:3] + ["abc"] + rows[0][4:]] + rows[1:]))
    msg = _fails("tiepoints", MISSION=good_mission, OUTPUT=tmp_path / "tp.csv")
    assert str(gp) in msg and "line 2" in msg and "'z'" in msg, msg


def test_the_same_measurements_twice_is_an_error(threeline_provider, good_mission, tmp_path):
    """'the same measurement file listed twice doubles the observations silently'."""
    meas = good_mission.parent / "measurements.csv"
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "a", MEASUREMENTS=[str(meas)],
                 **AT)
    assert "listed twice" in msg and str(meas) in msg, msg
    copy = tmp_path / "copy.csv"
    shutil.copy(meas, copy)
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "b", MEASUREMENTS=[str(copy)],
                 **AT)
    assert "measured again" in msg and str(copy) in msg and str(meas) in msg, msg
    # detected plates (source=auto, as threeline:tiepoints writes them) of measured points
    # are left out, not doubled
    def to_auto(header, rows):
        k = header.index("source")
        return header, [r[:k] + ["auto"] + r[k + 1:] for r in rows]
    _edit_csv(copy, to_auto)
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "d", MEASUREMENTS=[str(copy)], **AT)
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "e", **AT)
    sd, se = (json.loads((tmp_path / n / "summary.json").read_text()) for n in "de")
    assert sd["image_observations"] == se["image_observations"] and sd["sigma0"] == pytest.approx(se["sigma0"])
    _edit_json(good_mission, measurements=["measurements.csv", "./measurements.csv"])
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "c", **AT)
    assert "listed twice" in msg


def test_lines_inside_a_trajectory_gap_are_left_out(threeline_provider, good_mission, tmp_path):
    """'a 10 s gap in a stored trajectory inside the strip only warns, and the adjustment
    interpolates across it'. Lines 0..799 at 20 Hz from 302460 s: the gap 302475..302485 s
    holds lines 300..500."""
    traj = good_mission.parent / "strip01" / "trajectory.csv"
    _edit_csv(traj, lambda h, rows: (h, [r for r in rows if not 302475.0 < float(r[0]) < 302485.0]))
    out = tmp_path / "at"
    _run("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    summ = json.loads((out / "summary.json").read_text())
    left = summ["left_out_in_trajectory_gaps"]
    assert left and all(300 < e["line"] < 500 for e in left)
    assert all(e["gap_s"][1] - e["gap_s"][0] > 9.9 for e in left)
    from threeline.core.io.measurements_io import read_measurements
    m = read_measurements(good_mission.parent / "measurements.csv")
    inside = {f"{s}/{i}/{c}" for s, i, c, ln in zip(m.strip, m.ids, m.channel, m.line) if 300 < ln < 500}
    assert {e["key"] for e in left} == inside and inside
    assert summ["image_observations"] + len(inside) <= len(m)
    assert any("trajectory gaps" in w for w in summ["warnings"])


def _trajectory_only(mission):
    _edit_json(mission.parent / "strip01" / "strip.json", imu=None, gps=None)


def test_trajectory_angles_in_radians_are_named(threeline_provider, good_mission, tmp_path):
    """'Trajectory angles in radians are reported as "datum defect ... add control points"'."""
    _trajectory_only(good_mission)
    traj = good_mission.parent / "strip01" / "trajectory.csv"
    _scale_columns(traj, ("roll", "pitch", "heading"), np.pi / 180)
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "at", **AT)
    assert "radians" in msg and str(traj) in msg and "datum defect" not in msg, msg
    _fails("validatemission", MISSION=good_mission, OUTPUT=tmp_path / "r.json")
    errs = [p for p in json.loads((tmp_path / "r.json").read_text())["problems"] if p["severity"] == "error"]
    assert any("radians" in p["message"] and p["file"].endswith("trajectory.csv") for p in errs), errs


def test_trajectory_heights_in_feet_fail_with_the_likely_cause(threeline_provider, good_mission, tmp_path):
    """'Aerotriangulate succeeds when data snooping has rejected every control point
    (trajectory heights in feet: control heights 5240 m off)'."""
    _trajectory_only(good_mission)
    _scale_columns(good_mission.parent / "strip01" / "trajectory.csv", ("h",), 1 / 0.3048)
    out = tmp_path / "at"
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=out, **AT)
    assert "No results were written" in msg and "likely causes" in msg, msg
    assert "heights in feet: " in msg and "datum defect" not in msg, msg     # found, not only listed
    assert not out.exists()
    # validation finds it too (every single file is plausible on its own)
    _fails("validatemission", MISSION=good_mission, OUTPUT=tmp_path / "r.json")
    errs = [p for p in json.loads((tmp_path / "r.json").read_text())["problems"] if p["severity"] == "error"]
    assert [p for p in errs if "feet" in p["message"] and p["file"] == "strip01/trajectory.csv"], errs


def test_validation_names_feet_and_time_offsets_against_the_gps(threeline_provider, good_mission, tmp_path):
    """'Validation misses units and offsets that a cross-check would catch: heights in
    feet, an 18 s GPS time offset'."""
    folder = good_mission.parent
    traj, gps = folder / "strip01" / "trajectory.csv", folder / "strip01" / "gps.csv"
    original = traj.read_text()
    _scale_columns(traj, ("h",), 1 / 0.3048)
    _fails("validatemission", MISSION=good_mission, OUTPUT=tmp_path / "r1.json")
    errs = [p for p in json.loads((tmp_path / "r1.json").read_text())["problems"] if p["severity"] == "error"]
    assert any("feet" in p["message"] and p["file"].endswith("trajectory.csv") for p in errs), errs
    traj.write_text(original)

    def shift(header, rows):
        for r in rows:
            r[0] = repr(float(r[0]) + 18.0)
        return header, rows
    _edit_csv(gps, shift)
    _fails("validatemission", MISSION=good_mission, OUTPUT=tmp_path / "r2.json")
    errs = [p for p in json.loads((tmp_path / "r2.json").read_text())["problems"] if p["severity"] == "error"]
    hit = [p for p in errs if "GPS times are" in p["message"]]
    assert hit and "-18.0" in hit[0]["message"] and hit[0]["file"].endswith("gps.csv"), errs


def test_bad_line_times_get_their_own_message(threeline_provider, good_mission, tmp_path):
    """'a bad line-time table [reported] as "normal equations are not finite"'."""
    _edit_json(good_mission.parent / "strip01" / "strip.json", line_times={"t0": 302460.0, "dt": 50.0})
    msg = _fails("aerotriangulate", MISSION=good_mission, OUTPUT_FOLDER=tmp_path / "at", **AT)
    assert "line times" in msg and "per scan line" in msg and "not finite" not in msg, msg


def test_one_bad_file_does_not_cascade(threeline_provider, good_mission, tmp_path):
    """'one bad file cascades into about 595 follow-on errors in the validation report
    (report the first per file and count the rest)'."""
    folder = good_mission.parent
    # every measurement of an unknown strip: one entry with the count of the others
    _edit_csv(folder / "measurements.csv",
              lambda h, rows: (h, [r[:1] + ["nostrip"] + r[2:] for r in rows]))
    _fails("validatemission", MISSION=good_mission, OUTPUT=tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text())
    errs = [p for p in doc["problems"] if p["severity"] == "error" and p["file"] == "measurements.csv"]
    assert len(errs) == 1 and errs[0]["more"] > 10 and "more like it" in errs[0]["message"], errs
    assert doc["counts"]["error"] == errs[0]["more"] + 1
