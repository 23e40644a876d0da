"""A feedback-like object from plain callbacks, for the older core entry points
(``progress(fraction)``, ``is_canceled()``, ``log(text)``) that now call a workflow
taking a :class:`..progress.Progress`."""
from __future__ import annotations


class CallbackFeedback:
    """The ``QgsProcessingFeedback`` methods :class:`..progress.Progress` uses, mapped to
    callbacks (each optional)."""

    def __init__(self, progress=None, is_canceled=None, log=None):
        self._progress, self._canceled, self._log = progress, is_canceled, log

    def setProgress(self, percent):  # noqa: N802
        if self._progress is not None:
            self._progress(float(percent) / 100.0)

    def isCanceled(self):  # noqa: N802
        return bool(self._canceled is not None and self._canceled())

    def pushInfo(self, text):  # noqa: N802
        if self._log is not None:
            self._log(text)

    def pushWarning(self, text):  # noqa: N802
        self.pushInfo(text)
