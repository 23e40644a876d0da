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


def test_missing_mission_is_rejected(threeline_provider, tmp_path):
    with pytest.raises(QgsProcessingException):
        _run(tmp_path / "does-not-exist" / "mission.json", tmp_path / "r.json")
    assert not (tmp_path / "r.json").exists()
