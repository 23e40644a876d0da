"""One progress and cancel protocol for every long core function.

A :class:`Progress` reports a fraction of its range and a message, opens sub-ranges
for nested steps (:meth:`Progress.sub`, :meth:`Progress.steps`) and raises the one
:class:`~threeline.core.errors.Canceled` from :meth:`Progress.check`. It wraps any
object with the ``QgsProcessingFeedback`` methods it uses (``setProgress`` in percent,
``isCanceled``, ``pushInfo``, ``pushWarning``, ``setProgressText``; all optional) and
is itself duck-compatible with ``QgsProcessingFeedback`` for those methods, so a core
function can hand it to code written against a feedback. ``core/`` never imports
``qgis``: the feedback is only called, never constructed here.

Usage::

    def long_job(items, progress=None):
        progress = Progress.wrap(progress)
        for item, step in progress.steps(items, "matching"):
            step.check()                      # raises Canceled
            work(item, step)                  # nested progress inside the item's range
"""
from __future__ import annotations

import threading
from typing import Iterable, Iterator

from .errors import Canceled


class _Root:
    """Shared state of a progress tree: the feedback, the cancel flag, the last value."""

    def __init__(self, feedback):
        self.feedback = feedback
        self.canceled = threading.Event()
        self.lock = threading.Lock()
        self.last_percent = -1.0

    def is_canceled(self) -> bool:
        if self.canceled.is_set():
            return True
        fb = self.feedback
        if fb is not None and hasattr(fb, "isCanceled") and fb.isCanceled():
            self.canceled.set()
            return True
        return False

    def report(self, fraction: float):
        fb = self.feedback
        if fb is None or not hasattr(fb, "setProgress"):
            return
        percent = 100.0 * min(max(fraction, 0.0), 1.0)
        with self.lock:
            # monotonic, and at most one call per 0.1 % (threads report concurrently)
            if percent < self.last_percent + 0.1 and percent < 100.0:
                return
            self.last_percent = percent
        fb.setProgress(percent)


class Progress:
    """A range [start, end] of the whole run's progress (fractions of 1)."""

    def __init__(self, feedback=None, start: float = 0.0, end: float = 1.0, _root: _Root | None = None):
        self._root = _root if _root is not None else _Root(feedback)
        self.start = float(start)
        self.end = float(end)

    @classmethod
    def wrap(cls, progress=None) -> "Progress":
        """``progress`` itself if it is a Progress, else a new root around a feedback-like
        object (or a silent one for None)."""
        return progress if isinstance(progress, Progress) else cls(progress)

    # --- reporting
    def set(self, fraction: float, message: str | None = None):
        """Report ``fraction`` (0..1) of this range; an optional message as progress text."""
        if message:
            self.text(message)
        self._root.report(self.start + (self.end - self.start) * float(fraction))

    def text(self, message: str):
        fb = self._root.feedback
        if fb is not None and hasattr(fb, "setProgressText"):
            fb.setProgressText(message)

    def info(self, message: str):
        fb = self._root.feedback
        if fb is not None and hasattr(fb, "pushInfo"):
            fb.pushInfo(message)

    def warning(self, message: str):
        fb = self._root.feedback
        if fb is not None and hasattr(fb, "pushWarning"):
            fb.pushWarning(message)
        elif fb is not None and hasattr(fb, "pushInfo"):
            fb.pushInfo("Warning: " + message)

    # --- nesting
    def sub(self, start: float, end: float) -> "Progress":
        """The part [start, end] (fractions of this range) as a Progress of its own."""
        span = self.end - self.start
        return Progress(start=self.start + span * start, end=self.start + span * end, _root=self._root)

    def split(self, *weights: float) -> list["Progress"]:
        """Consecutive sub-ranges in proportion to ``weights``."""
        total = float(sum(weights))
        out, acc = [], 0.0
        for w in weights:
            out.append(self.sub(acc / total, (acc + w) / total))
            acc += w
        return out

    def steps(self, items: Iterable, message: str | None = None, total: int | None = None) -> Iterator[tuple]:
        """Yield ``(item, sub_progress)`` over ``items``, checking cancel before each
        item and reporting the end of each; ``message`` is shown as "message i/n"."""
        items = list(items) if total is None and not hasattr(items, "__len__") else items
        n = total if total is not None else len(items)
        for i, item in enumerate(items):
            self.check()
            if message:
                self.text(f"{message} {i + 1}/{n}")
            yield item, self.sub(i / max(n, 1), (i + 1) / max(n, 1))
            self.set((i + 1) / max(n, 1))

    # --- cancel
    @property
    def canceled(self) -> bool:
        return self._root.is_canceled()

    def cancel(self):
        """Cancel the whole tree (from another thread, a test or a worker's failure)."""
        self._root.canceled.set()

    def check(self):
        """Raise :class:`Canceled` when the run was canceled."""
        if self._root.is_canceled():
            raise Canceled()

    # --- QgsProcessingFeedback duck methods (fractions reported in percent)
    def isCanceled(self) -> bool:  # noqa: N802
        return self.canceled

    def setProgress(self, percent: float):  # noqa: N802
        self.set(float(percent) / 100.0)

    def setProgressText(self, text: str):  # noqa: N802
        self.text(text)

    def pushInfo(self, message: str):  # noqa: N802
        self.info(message)

    def pushWarning(self, message: str):  # noqa: N802
        self.warning(message)

    def reportError(self, message: str, fatalError: bool = False):  # noqa: N802, N803
        """A problem reported as an error (e.g. one validation finding); not an exception."""
        fb = self._root.feedback
        if fb is not None and hasattr(fb, "reportError"):
            fb.reportError(message, fatalError)
        else:
            self.warning(message)

    def pushDebugInfo(self, message: str):  # noqa: N802
        fb = self._root.feedback
        if fb is not None and hasattr(fb, "pushDebugInfo"):
            fb.pushDebugInfo(message)


class PrintFeedback:
    """A feedback for scripts and benches: messages and warnings printed (flushed)."""

    def pushInfo(self, message: str):  # noqa: N802
        print(message, flush=True)

    def pushWarning(self, message: str):  # noqa: N802
        print("Warning: " + message, flush=True)
