"""threeline:validatemission through processing.run (in-process)."""

import json
import os

import pytest
from qgis.core import QgsProcessingException

pytestmark = pytest.mark.qgis

ALG = "threeline:validatemission"


def _run(mission, output):
    import processing

    return processing.run(ALG, {"MISSION": str(mission), "OUTPUT": str(output)})


def _errors(doc):
    return [p for p in doc["problems"] if p["severity"] == "error"]


def _check_problem_shape(doc):
    assert set(doc) >= {"ok", "problems"}
    assert isinstance(doc["ok"], bool)
    for p in doc["problems"]:
        assert set(p) >= {"severity", "file", "line", "message"}, p
        assert p["severity"] in ("error", "warning", "info"), p
        assert isinstance(p["message"], str) and p["message"], p


def test_good_mission_passes(threeline_provider, good_mission, tmp_path):
    out = tmp_path / "report.json"
    result = _run(good_mission, out)
    assert result["OUTPUT"] == str(out)
    assert result["OK"] is True
    doc = json.loads(out.read_text(encoding="utf-8"))
    _check_problem_shape(doc)
    assert doc["ok"] is True
    assert _errors(doc) == []
    assert result["N_PROBLEMS"] == len(doc["problems"])
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".tmp-")], "temporary file left behind"


def test_folder_is_accepted(threeline_provider, good_mission, tmp_path):
    out = tmp_path / "report.json"
    result = _run(good_mission.parent, out)
    assert result["OK"] is True
    assert json.loads(out.read_text(encoding="utf-8"))["ok"] is True


def test_broken_mission_fails_and_writes_report(threeline_provider, broken_mission, tmp_path):
    mission, damaged = broken_mission
    out = tmp_path / "report.json"
    with pytest.raises(QgsProcessingException) as excinfo:
        _run(mission, out)
    assert "error" in str(excinfo.value)
    doc = json.loads(out.read_text(encoding="utf-8"))
    _check_problem_shape(doc)
    assert doc["ok"] is False
    errors = _errors(doc)
    assert errors
    # the missing strip file is named by an error
    missing = damaged[0]
    assert any(missing.name in (str(p["file"]) + " " + p["message"]) for p in errors), errors


def test_report_is_replaced_not_appended(threeline_provider, good_mission, tmp_path):
    out = tmp_path / "report.json"
    out.write_text("stale content that is not JSON", encoding="utf-8")
    _run(good_mission, out)
    assert json.loads(out.read_text(encoding="utf-8"))["ok"] is True


def test_missing_mission_is_rejected_with_a_report(threeline_provider, tmp_path):
    """issue 15: a missing mission.json fails the run and is reported in OUTPUT (before,
    no report was written)."""
    with pytest.raises(QgsProcessingException):
        _run(tmp_path / "does-not-exist" / "mission.json", tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert doc["ok"] is False and "not found" in _errors(doc)[0]["message"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(QgsProcessingException):
        _run(tmp_path / "empty", tmp_path / "r2.json")
    doc = json.loads((tmp_path / "r2.json").read_text(encoding="utf-8"))
    assert "no mission.json" in _errors(doc)[0]["message"]


def test_output_that_is_a_folder_is_a_clear_error(threeline_provider, good_mission, tmp_path):
    """issue 15: OUTPUT a folder gave a traceback."""
    (tmp_path / "dir").mkdir()
    with pytest.raises(QgsProcessingException) as excinfo:
        _run(good_mission, tmp_path / "dir")
    assert "OUTPUT" in str(excinfo.value) and "is a folder" in str(excinfo.value)


def test_report_inside_the_mission_is_refused(threeline_provider, good_mission):
    """No algorithm writes into its input mission."""
    with pytest.raises(QgsProcessingException) as excinfo:
        _run(good_mission, good_mission.parent / "report.json")
    assert "mission folder" in str(excinfo.value)
    assert not (good_mission.parent / "report.json").exists()


def test_unsafe_strip_name_is_an_error(threeline_provider, good_mission, tmp_path):
    """issue 15: a strip name like ../../../x made mechanize/aerotriangulate write outside
    OUTPUT_FOLDER and validated ok."""
    strip = good_mission.parent / "strip01" / "strip.json"
    for bad in ("../../../x", "/tmp/abs", "a/b", "..", "", "con", "tab\tname"):
        doc = json.loads(strip.read_text(encoding="utf-8"))
        doc["name"] = bad
        strip.write_text(json.dumps(doc, indent=1), encoding="utf-8")
        out = tmp_path / "r.json"
        with pytest.raises(QgsProcessingException):
            _run(good_mission, out)
        errs = _errors(json.loads(out.read_text(encoding="utf-8")))
        named = [p for p in errs if p["file"].endswith("strip.json") and "name" in p["message"]]
        assert named and named[0]["line"] >= 1, (bad, errs)
