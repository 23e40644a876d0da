"""threeline:validatemission through the qgis_process.bin executable (--json)."""

import json
import subprocess

import pytest

pytestmark = [pytest.mark.qgis, pytest.mark.slow]

QGIS_PROCESS = "/usr/bin/qgis_process.bin"


def _run(env, *args):
    return subprocess.run([QGIS_PROCESS, *args], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, timeout=300)


def test_algorithm_is_listed(qgis_process_env):
    proc = _run(qgis_process_env, "--json", "list")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    provider = doc["providers"]["threeline"]
    assert provider["name"] == "ThreeLine"
    assert "threeline:validatemission" in provider["algorithms"]


def test_good_mission_folder(qgis_process_env, good_mission, tmp_path):
    out = tmp_path / "report.json"
    proc = _run(qgis_process_env, "--json", "run", "threeline:validatemission", "--",
                "MISSION={}".format(good_mission.parent), "OUTPUT={}".format(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["algorithm_details"]["id"] == "threeline:validatemission"
    assert doc["results"]["OK"] is True
    assert doc["results"]["OUTPUT"] == str(out)
    report = json.loads(out.read_text(encoding="utf-8"))
    assert report["ok"] is True
    assert doc["results"]["N_PROBLEMS"] == len(report["problems"])


def test_broken_mission_fails(qgis_process_env, broken_mission, tmp_path):
    mission, damaged = broken_mission
    out = tmp_path / "report.json"
    proc = _run(qgis_process_env, "--json", "run", "threeline:validatemission", "--",
                "MISSION={}".format(mission), "OUTPUT={}".format(out))
    assert proc.returncode != 0
    assert "error" in proc.stderr
    report = json.loads(out.read_text(encoding="utf-8"))
    assert report["ok"] is False
    assert any(p["severity"] == "error" for p in report["problems"])


def test_folder_without_mission_is_rejected(qgis_process_env, tmp_path):
    proc = _run(qgis_process_env, "run", "threeline:validatemission", "--",
                "MISSION={}".format(tmp_path), "OUTPUT={}".format(tmp_path / "r.json"))
    assert proc.returncode != 0
    assert "mission.json" in proc.stderr + proc.stdout
    # issue 15: the report is written in every case
    report = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert report["ok"] is False and "no mission.json" in report["problems"][0]["message"]
