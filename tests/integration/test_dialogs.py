"""The algorithms as the Processing dialog shows them: the plugin's message for a bad
mission (checkParameterValues), advanced parameters folded, file filters, workflow
groups, one icon and one installed help page per algorithm, and one axis order for the
GPS vectors of the simulator."""

import json
import os
import xml.dom.minidom
from pathlib import Path

import pytest
from qgis.core import QgsProcessingContext
from qgis.PyQt.QtCore import QUrl

pytestmark = pytest.mark.qgis

REPO = Path(__file__).resolve().parents[2]


def _alg(threeline_provider, name):
    from qgis.core import QgsApplication

    alg = QgsApplication.processingRegistry().algorithmById("threeline:" + name).create()
    return alg


def _check(alg, params):
    return alg.checkParameterValues(params, QgsProcessingContext())


# --- checkParameterValues: the plugin's message, not "Wrong or missing parameter value"
def test_missing_mission_names_the_parameter_and_the_path(threeline_provider, tmp_path):
    alg = _alg(threeline_provider, "mechanize")
    missing = tmp_path / "nowhere" / "mission.json"
    ok, message = _check(alg, {"MISSION": str(missing), "OUTPUT_FOLDER": str(tmp_path / "out")})
    assert not ok
    assert message == "Mission (MISSION): {} does not exist".format(missing)


def test_mission_that_does_not_parse_names_file_and_line(threeline_provider, good_mission, tmp_path):
    good_mission.write_text('{\n  "format": "threeline-mission/1",\n  "crs" "EPSG:32611"\n}\n', encoding="utf-8")
    alg = _alg(threeline_provider, "aerotriangulate")
    ok, message = _check(alg, {"MISSION": str(good_mission), "OUTPUT_FOLDER": str(tmp_path / "out")})
    assert not ok
    assert message.startswith("Mission (MISSION): ")
    assert str(good_mission) + ", line 3" in message, message


def test_missing_strip_file_is_named(threeline_provider, broken_mission, tmp_path):
    mission, damaged = broken_mission
    alg = _alg(threeline_provider, "tiepoints")
    ok, message = _check(alg, {"MISSION": str(mission), "OUTPUT": str(tmp_path / "m.csv")})
    assert not ok
    assert "strip.json" in message and "Mission (MISSION)" in message, message


def test_unknown_strip_and_channel_are_named(threeline_provider, good_mission, tmp_path):
    alg = _alg(threeline_provider, "rectify")
    base = {"MISSION": str(good_mission), "OUTPUT": str(tmp_path / "r.tif")}
    assert _check(alg, dict(base, STRIP="strip01", CHANNEL="nadir")) == (True, "")
    ok, message = _check(alg, dict(base, STRIP="strip07", CHANNEL="nadir"))
    assert not ok and message == "Strip (STRIP): the mission has no strip 'strip07' (strips: strip01)", message
    # a channel the camera has but the strip has no image of
    strip_json = good_mission.parent / "strip01" / "strip.json"
    doc = json.loads(strip_json.read_text(encoding="utf-8"))
    removed = next(c for c in ("forward", "backward") if c in doc["images"])
    del doc["images"][removed]
    strip_json.write_text(json.dumps(doc), encoding="utf-8")
    ok, message = _check(alg, dict(base, STRIP="", CHANNEL=removed))
    assert not ok and "has no image of channel {!r}".format(removed) in message, message
    # tie points: every strip of STRIPS must exist
    ok, message = _check(_alg(threeline_provider, "tiepoints"),
                         {"MISSION": str(good_mission), "OUTPUT": str(tmp_path / "m.csv"), "STRIPS": "strip01, x9"})
    assert not ok and message.startswith("Strips (STRIPS): the mission has no strip 'x9'"), message


def test_mission_folder_and_calibration_folder_still_accepted(threeline_provider, good_mission, tmp_path):
    alg = _alg(threeline_provider, "ortho")
    params = {"MISSION": str(good_mission.parent), "DTM": str(good_mission.parent / "dem.tif"),
              "OUTPUT": str(tmp_path / "o.tif")}
    ok, message = _check(alg, dict(params, CALIBRATION=str(tmp_path)))
    assert not ok and message == "Calibration (CALIBRATION): folder {} holds no calibration.json".format(tmp_path)


def test_validate_mission_reports_a_missing_mission_in_its_report(threeline_provider, tmp_path):
    """validatemission writes every problem into its report, a missing mission too: its
    dialog check leaves MISSION alone."""
    alg = _alg(threeline_provider, "validatemission")
    ok, _ = _check(alg, {"MISSION": str(tmp_path / "none" / "mission.json"), "OUTPUT": str(tmp_path / "r.json")})
    assert ok


# --- parameters, groups, icons, help pages
ADVANCED = {
    "aerotriangulate": {"POLY_DEGREE", "FIX_INTERVAL_LINES", "FIX_SIGMA_FROM_TRAJECTORY", "OFFSET_SIGMA_DEG",
                        "ESTIMATE_LEVER_ARMS", "ESTIMATE_GPS_OFFSET", "LOOPS", "INS_METHOD", "IMU_GRADE"},
    "mechanize": {"CALIBRATION", "ALIGNMENT"},
    "tiepoints": {"DENSITY", "STRIPS", "CHANNELS", "REFERENCE_CHANNEL", "HEIGHT", "CALIBRATION", "IMU_GRADE",
                  "PLATE_SIZE", "REPORT"},
    "rectify": {"HEIGHT", "PIXEL_SIZE", "METHOD", "RESAMPLING", "DEM", "IMU_GRADE"},
    "ortho": {"PIXEL_SIZE", "METHOD", "RESAMPLING", "IMU_GRADE"},
    "dtm": {"PIXEL_SIZE", "FILL_HOLES", "IMU_GRADE"},
}
GROUPS = {"validatemission": "mission", "simulatemission": "mission", "mechanize": "gpsins",
          "tiepoints": "aerotriangulation", "aerotriangulate": "aerotriangulation", "intersect": "products",
          "rectify": "products", "ortho": "products", "mosaic": "products", "dtm": "products"}


def test_expert_parameters_are_advanced_and_the_essentials_are_not(threeline_provider):
    from threeline.processing.compat import FLAG_ADVANCED

    for name, expected in ADVANCED.items():
        alg = _alg(threeline_provider, name)
        advanced = {d.name() for d in alg.parameterDefinitions() if d.flags() & FLAG_ADVANCED}
        assert expected <= advanced, (name, expected - advanced)
        assert not advanced & {"MISSION", "OUTPUT", "OUTPUT_FOLDER", "STRIP", "CHANNEL", "DTM"}, name
    aero = _alg(threeline_provider, "aerotriangulate")
    basic = [d.name() for d in aero.parameterDefinitions() if not d.flags() & FLAG_ADVANCED]
    assert len(basic) <= 8, basic


def test_file_inputs_have_filters(threeline_provider):
    for name in GROUPS:
        alg = _alg(threeline_provider, name)
        for pname, pattern in (("MISSION", "(mission.json)"), ("CALIBRATION", "(calibration.json)"),
                               ("MEASUREMENTS", "(*.csv)")):
            d = alg.parameterDefinition(pname)
            if d is not None and hasattr(d, "fileFilter"):
                assert pattern in d.fileFilter(), (name, pname, d.fileFilter())


def _algorithms(provider):
    """The provider's algorithms without its shipped models (models/, docs/models.md)."""
    from qgis.core import QgsProcessingModelAlgorithm
    return [a for a in provider.algorithms() if not isinstance(a, QgsProcessingModelAlgorithm)]


def test_groups_follow_the_workflow_and_every_algorithm_has_its_icon(threeline_provider):
    names = {a.name() for a in _algorithms(threeline_provider)}
    assert names == set(GROUPS)
    labels = {"mission": "Mission", "gpsins": "GPS/INS", "aerotriangulation": "Aerotriangulation",
              "products": "Products"}
    icons = set()
    for alg in _algorithms(threeline_provider):
        assert alg.groupId() == GROUPS[alg.name()] and alg.group() == labels[alg.groupId()]
        svg = alg.svgIconPath()
        assert os.path.isfile(svg) and Path(svg).resolve().parent == REPO / "icons", svg
        xml.dom.minidom.parse(svg)          # well-formed
        assert not alg.icon().isNull()
        icons.add(Path(svg).read_bytes())
    assert len(icons) == len(GROUPS)        # one icon each, none shared


def test_help_url_is_the_shipped_page_and_the_page_is_current(threeline_provider):
    from threeline.processing.help_pages import help_page_html

    for alg in _algorithms(threeline_provider):
        url = QUrl(alg.helpUrl())
        assert url.isLocalFile(), alg.helpUrl()
        page = Path(url.toLocalFile())
        assert page.resolve() == REPO / "docs" / "help" / (alg.name() + ".html")
        # the shipped page is what scripts/help_pages.py writes now (rerun it after a change)
        assert page.read_text(encoding="utf-8") == help_page_html(alg), alg.name()
        text = page.read_text(encoding="utf-8")
        assert alg.shortHelpString() in text
        for d in alg.parameterDefinitions():
            assert "<code>{}</code>".format(d.name()) in text


# --- one axis order for the GPS vectors of the simulator
def test_gps_noise_is_east_north_up_like_the_offset(threeline_provider, tmp_path):
    import processing
    from threeline.core.io.gps_io import read_gps

    out = tmp_path / "sim"
    processing.run("threeline:simulatemission", {
        "PRESET": "mini", "SEED": 3, "STRIP_LENGTH": 2700.0, "N_CONTROL": 3, "N_POINTS": 12,
        "RENDER_IMAGES": False, "GPS_NOISE": "0.01,0.05,0.03", "GPS_OFFSET": "0.4,0,0",
        "OUTPUT_FOLDER": str(out)})
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    assert sim["parameters"]["gps_noise_m"] == [0.01, 0.05, 0.03]
    gps_csv = next(out.rglob("gps.csv"))
    rec = read_gps(str(gps_csv))
    # gps.csv stores sigma_n, sigma_e, sigma_u: east 0.01 and north 0.05 as given
    assert rec.sigma_frame == "neu"
    assert rec.sigmas[:, 0] == pytest.approx(0.05) and rec.sigmas[:, 1] == pytest.approx(0.01)
    assert rec.sigmas[:, 2] == pytest.approx(0.03)


def test_help_texts_use_the_dialog_labels_with_the_command_line_name(threeline_provider):
    """Every parameter is named in its algorithm's help by its dialog label, with its
    command-line name inside a parenthesis: "Mission (MISSION): ..."."""
    import re

    for alg in _algorithms(threeline_provider):
        text = type(alg).HELP
        for d in alg.parameterDefinitions():
            label = d.description().split(" (")[0]
            assert label in text, (alg.name(), d.name(), label)
            assert re.search(r"\([^()]*\b{}\b[^()]*\)".format(d.name()), text), (alg.name(), d.name())
