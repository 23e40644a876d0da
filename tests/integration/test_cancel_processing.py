"""Cancel and error protocol of the long algorithms through processing.run (issue 10,
issue 15): a cancel after about a second, or at a named step, stops the run within 2 s
with a QgsProcessingException, and the output holds no file, whole or half-written;
a bad mission file is reported by name, not as a traceback."""
import json
import os
import time

import pytest
from qgis.core import QgsProcessingException, QgsProcessingFeedback

pytestmark = pytest.mark.qgis

STOP_WITHIN_S = 2.0


class CancelingFeedback(QgsProcessingFeedback):
    """Cancels ``after_s`` seconds after it is created, or when a progress text
    containing ``on_text`` is shown; records when, and every text shown."""

    def __init__(self, after_s=None, on_text=None):
        super().__init__()
        self.deadline = None if after_s is None else time.monotonic() + after_s
        self.on_text = on_text
        self.canceled_at = None
        self.texts = []

    def _cancel(self):
        if self.canceled_at is None:
            self.canceled_at = time.monotonic()
            self.cancel()

    def isCanceled(self):  # noqa: N802
        if self.deadline is not None and time.monotonic() >= self.deadline:
            self._cancel()
        return super().isCanceled()

    def setProgressText(self, text):  # noqa: N802
        self.texts.append(text)
        super().setProgressText(text)
        if self.on_text is not None and self.on_text in text:
            self._cancel()


def _files(folder):
    """Every file below ``folder`` (relative paths)."""
    out = []
    for root, _, names in os.walk(folder):
        out += [os.path.relpath(os.path.join(root, n), folder) for n in names]
    return sorted(out)


def _run_canceled(alg, params, feedback, outputs):
    """Run, expect the cancel; it must come within STOP_WITHIN_S of the cancel request
    and leave none of ``outputs`` (files or folders) nor temporary siblings."""
    import processing

    with pytest.raises(QgsProcessingException, match="cancel"):
        processing.run(alg, params, feedback=feedback)
    stopped = time.monotonic()
    assert feedback.canceled_at is not None, "the run ended before the cancel: make the test's mission longer"
    print(f"{alg}: stopped {stopped - feedback.canceled_at:.2f} s after the cancel")   # shown with -rP
    late = stopped - feedback.canceled_at
    assert late < STOP_WITHIN_S, f"stopped {late:.1f} s after the cancel"
    for out in outputs:
        out = str(out)
        assert not os.path.exists(out) or (os.path.isdir(out) and not _files(out)), (out, _files(out))
        parent = os.path.dirname(out)
        if os.path.isdir(parent):
            leftovers = [n for n in os.listdir(parent) if n.startswith("." + os.path.basename(out) + ".")]
            assert not leftovers, leftovers


@pytest.fixture(scope="module")
def raw_mission(tmp_path_factory):
    """A simulated mini mission with raw IMU/GPS only (no stored trajectory, images not
    rendered): every long algorithm mechanizes it."""
    from threeline.core.simulation.simulate import simulate_mission

    folder = tmp_path_factory.mktemp("raw") / "mission"
    sim = simulate_mission("mini", seed=4, output_folder=str(folder), render_images=False,
                           store_trajectory=False)
    return sim["mission"]


def test_simulatemission_cancel_after_a_second(threeline_provider, tmp_path):
    out = tmp_path / "sim"
    _run_canceled("threeline:simulatemission", {"PRESET": "mini", "SEED": 2, "OUTPUT_FOLDER": str(out)},
                  CancelingFeedback(after_s=1.0), [out])


def test_mechanize_cancel_after_a_second(threeline_provider, raw_mission, tmp_path):
    out = tmp_path / "mech"
    _run_canceled("threeline:mechanize", {"MISSION": raw_mission, "METHOD": "ekf", "OUTPUT_FOLDER": str(out)},
                  CancelingFeedback(after_s=1.0), [out])


def test_tiepoints_cancel_during_its_mechanization(threeline_provider, raw_mission, tmp_path):
    """Raw-only strips are mechanized for the prediction: that step follows the
    progress and stops on a cancel."""
    out = tmp_path / "ties"
    fb = CancelingFeedback(on_text="mechanizing strip")
    _run_canceled("threeline:tiepoints", {"MISSION": raw_mission, "OUTPUT": str(out / "measurements.csv"),
                                          "POINTS": str(out / "tie_points.gpkg"), "COVERAGE": str(out / "coverage"),
                                          "REPORT": str(out / "summary.json")}, fb, [out])
    assert any("mechanizing strip" in t for t in fb.texts)


def test_tiepoints_cancel_after_a_second_while_matching(threeline_provider, tmp_path):
    import sys
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))
    from matching_synth import write_rendered_mission

    path, _, _ = write_rendered_mission(tmp_path / "m", noise=1.0, n_lines=700)
    out = tmp_path / "ties"
    fb = CancelingFeedback(after_s=1.0)
    _run_canceled("threeline:tiepoints", {"MISSION": path, "OUTPUT": str(out / "measurements.csv"), "DENSITY": 64,
                                          "SIGNALIZED": False, "POINTS": str(out / "tie_points.gpkg"),
                                          "COVERAGE": str(out / "coverage")}, fb, [out])


AT = {"LOOPS": 2, "INS_METHOD": "ekf", "IMU_GRADE": "navigation", "BLUNDER_HANDLING": "data-snooping"}


@pytest.mark.parametrize("step", ["mechanizing strip", "bundle adjustment", "adjustment loop 2/2",
                                  "writing the adjustment results", "writing the report"])
def test_aerotriangulate_cancel_at_every_step(threeline_provider, raw_mission, tmp_path, step):
    """Issue 15: a cancel in the mechanization loops, in the iterations and in the
    second half (output writing, report) stops the run within 2 s and writes nothing."""
    out = tmp_path / "at"
    fb = CancelingFeedback(on_text=step)
    _run_canceled("threeline:aerotriangulate", dict(AT, MISSION=raw_mission, OUTPUT_FOLDER=str(out)), fb, [out])
    assert any(step in t for t in fb.texts)


def test_aerotriangulate_cancel_after_a_second(threeline_provider, raw_mission, tmp_path):
    out = tmp_path / "at"
    _run_canceled("threeline:aerotriangulate", dict(AT, MISSION=raw_mission, OUTPUT_FOLDER=str(out)),
                  CancelingFeedback(after_s=1.0), [out])


def test_aerotriangulate_uncanceled_writes_every_output(threeline_provider, raw_mission, tmp_path):
    """The same run without a cancel: every output, and no temporary folder left."""
    import processing

    out = tmp_path / "at"
    res = processing.run("threeline:aerotriangulate", dict(AT, MISSION=raw_mission, OUTPUT_FOLDER=str(out)))
    files = set(_files(out))
    assert {"calibration.json", "points.csv", "residuals.gpkg", "summary.json", "report.html",
            os.path.join("strips", "strip01", "trajectory.csv")} <= files
    assert json.loads((out / "summary.json").read_text())["loop"]["loops"] == 2
    assert res["REPORT"] == str(out / "report.html")
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]


@pytest.mark.parametrize("alg", ["threeline:tiepoints", "threeline:mechanize", "threeline:aerotriangulate"])
def test_bad_mission_file_is_named_not_a_traceback(threeline_provider, good_mission, tmp_path, alg):
    """A mission.json that is not JSON: the error names the file and the line."""
    import processing

    good_mission.write_text('{"format": "threeline-mission-1",\n  "strips": [\n', encoding="utf-8")
    params = {"MISSION": str(good_mission)}
    params.update({"threeline:tiepoints": {"OUTPUT": str(tmp_path / "t.csv")},
                   "threeline:mechanize": {"OUTPUT_FOLDER": str(tmp_path / "m")},
                   "threeline:aerotriangulate": {"OUTPUT_FOLDER": str(tmp_path / "a")}}[alg])
    with pytest.raises(QgsProcessingException, match=r"mission\.json, line \d+: invalid JSON") as err:
        processing.run(alg, params)
    assert "Traceback" not in str(err.value)
    assert not (tmp_path / "t.csv").exists()


def test_the_base_class_maps_errors_to_messages(qgis_processing):
    """ThreeLineAlgorithm.processAlgorithm: a ThreeLineError keeps its message, Canceled
    says so, a bug names its exception type; none reaches QGIS as a traceback."""
    import processing

    from threeline.core.errors import Canceled, InputError
    from threeline.processing.algorithms.base import ThreeLineAlgorithm

    class Failing(ThreeLineAlgorithm):
        NAME, DISPLAY_NAME = "failing", "Failing"
        raised = None

        def initAlgorithm(self, config=None):  # noqa: N802
            pass

        def createInstance(self):  # noqa: N802
            inst = Failing()
            inst.raised = self.raised
            return inst

        def process(self, parameters, context, progress):
            progress.info("about to fail")
            raise self.raised

    for exc, pattern in ((InputError("gps.csv, line 4, column 'lat': value 'x' is not a number"),
                          r"gps\.csv, line 4, column 'lat': value 'x' is not a number"),
                         (Canceled(), r"Failing: canceled; no output was written"),
                         (ZeroDivisionError("division by zero"), r"Failing: ZeroDivisionError: division by zero")):
        alg = Failing()
        alg.raised = exc
        alg.initAlgorithm()
        with pytest.raises(QgsProcessingException, match=pattern):
            processing.run(alg, {})
