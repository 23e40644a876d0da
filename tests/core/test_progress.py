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
