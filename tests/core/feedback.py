"""A feedback for core tests: the QgsProcessingFeedback methods Progress calls, recorded,
with a cancel after a number of isCanceled() polls, after a time, or when a progress
text containing a given word is shown."""
import time


class Feedback:
    def __init__(self, cancel_after_polls=None, cancel_after_s=None, cancel_on_text=None):
        self.values, self.texts, self.infos, self.warnings, self.errors = [], [], [], [], []
        self.polls = 0
        self.cancel_after_polls = cancel_after_polls
        self.deadline = None if cancel_after_s is None else time.monotonic() + cancel_after_s
        self.cancel_on_text = cancel_on_text
        self.canceled_at = None

    def cancel(self):
        if self.canceled_at is None:
            self.canceled_at = time.monotonic()

    def isCanceled(self):  # noqa: N802
        self.polls += 1
        if self.cancel_after_polls is not None and self.polls > self.cancel_after_polls:
            self.cancel()
        if self.deadline is not None and time.monotonic() >= self.deadline:
            self.cancel()
        return self.canceled_at is not None

    def setProgress(self, p):  # noqa: N802
        self.values.append(p)

    def setProgressText(self, t):  # noqa: N802
        self.texts.append(t)
        if self.cancel_on_text is not None and self.cancel_on_text in t:
            self.cancel()

    def pushInfo(self, m):  # noqa: N802
        self.infos.append(m)

    def pushWarning(self, m):  # noqa: N802
        self.warnings.append(m)

    def reportError(self, m, fatal=False):  # noqa: N802
        self.errors.append(m)
