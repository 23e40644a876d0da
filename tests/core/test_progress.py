"""The one progress/cancel protocol (core/progress.py)."""
import pytest

from threeline.core.errors import Canceled, ThreeLineError
from threeline.core.progress import Progress


class Feedback:
    """The QgsProcessingFeedback methods Progress calls."""

    def __init__(self, cancel_after=None):
        self.values, self.texts, self.infos, self.warnings = [], [], [], []
        self.cancel_after = cancel_after

    def setProgress(self, p):  # noqa: N802
        self.values.append(p)

    def isCanceled(self):  # noqa: N802
        return self.cancel_after is not None and len(self.values) >= self.cancel_after

    def setProgressText(self, t):  # noqa: N802
        self.texts.append(t)

    def pushInfo(self, m):  # noqa: N802
        self.infos.append(m)

    def pushWarning(self, m):  # noqa: N802
        self.warnings.append(m)


def test_nested_ranges_map_to_percent():
    fb = Feedback()
    p = Progress(fb)
    a, b = p.split(1, 3)
    a.set(1.0)
    assert fb.values[-1] == pytest.approx(25.0)
    b.sub(0.5, 1.0).set(0.5)            # 25 + 75 * 0.75
    assert fb.values[-1] == pytest.approx(81.25)
    assert fb.values == sorted(fb.values)


def test_steps_check_cancel_and_report():
    fb = Feedback(cancel_after=2)
    p = Progress(fb)
    seen = []
    with pytest.raises(Canceled):
        for item, sub in p.steps(range(10), "strip"):
            seen.append(item)
    assert seen == [0, 1]
    assert fb.texts[:2] == ["strip 1/10", "strip 2/10"]
    assert isinstance(Canceled(), ThreeLineError)


def test_duck_compatible_with_feedback_and_wrap():
    fb = Feedback()
    p = Progress.wrap(fb)
    assert Progress.wrap(p) is p
    inner = p.sub(0.0, 0.5)
    inner.setProgress(50)                # percent of its own range
    assert fb.values[-1] == pytest.approx(25.0)
    inner.pushWarning("w")
    inner.pushInfo("i")
    assert fb.warnings == ["w"] and fb.infos == ["i"]
    assert not inner.isCanceled()
    inner.cancel()
    assert p.canceled and fb.values[-1] == pytest.approx(25.0)
    silent = Progress.wrap(None)
    silent.set(0.3, "x")
    silent.check()


def test_atomic_folder_moves_whole_outputs_or_nothing(tmp_path):
    import os

    from threeline.core.io.atomic import atomic_folder

    from threeline.core.errors import OutputError
    from threeline.core.io.atomic import RESULTS_MARKER

    out = tmp_path / "out"
    with atomic_folder(out) as tmp:                      # a first run: the folder appears whole
        os.makedirs(os.path.join(tmp, "strip01"))
        open(os.path.join(tmp, "strip01", "old.csv"), "w").close()
    assert sorted(os.listdir(out)) == [RESULTS_MARKER, "strip01"]
    with pytest.raises(Canceled):
        with atomic_folder(out) as tmp:
            open(os.path.join(tmp, "summary.json"), "w").close()
            Progress(Feedback(cancel_after=0)).check()
    # canceled: the earlier results are untouched, no temporary sibling or lock is left
    assert sorted(os.listdir(out)) == [RESULTS_MARKER, "strip01"] and os.listdir(out / "strip01") == ["old.csv"]
    assert sorted(os.listdir(tmp_path)) == ["out"]
    with atomic_folder(out) as tmp:
        os.makedirs(os.path.join(tmp, "strip02"))
        open(os.path.join(tmp, "strip02", "trajectory.csv"), "w").close()
    # a re-run replaces the folder whole: no stale strip01/ of the old run
    assert sorted(os.listdir(out)) == [RESULTS_MARKER, "strip02"]
    user = tmp_path / "user"
    user.mkdir()
    (user / "keep.txt").write_text("a user's file")
    with pytest.raises(OutputError, match="not empty"):
        with atomic_folder(user):
            pass
    assert os.listdir(user) == ["keep.txt"]
    with atomic_folder(user, replace=True) as tmp:       # the user agreed (OVERWRITE)
        open(os.path.join(tmp, "a"), "w").close()
    assert sorted(os.listdir(user)) == [RESULTS_MARKER, "a"]
    assert sorted(os.listdir(tmp_path)) == ["out", "user"]


def test_the_one_json_writer_writes_nan_as_null(tmp_path):
    import json

    import numpy as np

    from threeline.core.io.jsonfile import read_json, write_json

    p = tmp_path / "s.json"
    write_json(p, {"a": np.float64("nan"), "b": [1.5, float("inf"), np.int64(3)], 4: np.array([np.nan, 2.0]),
                   "ok": np.bool_(True)})
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard constant {c}"))
    assert data == {"a": None, "b": [1.5, None, 3], "4": [None, 2.0], "ok": True}
    assert read_json(str(p)).data == data


def test_printing_feedback_and_report_error(capsys):
    from threeline.core.progress import PrintFeedback

    p = Progress(PrintFeedback())
    p.info("routine")
    p.warning("problem")
    p.reportError("an error")
    assert capsys.readouterr().out.splitlines() == ["routine", "Warning: problem", "Warning: an error"]
    fb = Feedback()
    fb.errors = []
    fb.reportError = lambda m, fatal=False: fb.errors.append((m, fatal))
    Progress(fb).sub(0.2, 0.4).reportError("bad line", True)
    assert fb.errors == [("bad line", True)]
