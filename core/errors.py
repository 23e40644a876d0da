"""The one exception hierarchy of ThreeLine.

Every error a user can cause or meet derives from :class:`ThreeLineError`; the
Processing base class turns it into a ``QgsProcessingException`` carrying the message,
so no user error reaches QGIS as a traceback. :class:`Canceled` is the one
cancellation exception, raised by :meth:`threeline.core.progress.Progress.check`.
"""
from __future__ import annotations


class ThreeLineError(Exception):
    """Base of every ThreeLine error; its message is meant for the user."""


class InputError(ThreeLineError, ValueError):
    """Bad input: a file, a parameter value or a combination of them (a ValueError
    too, so code that guards a computation with ``except ValueError`` still does)."""


class OutputError(ThreeLineError, OSError):
    """An output cannot be written where it was asked for (read-only, inside the mission...)."""


class Canceled(ThreeLineError):
    """The user canceled the run; whatever was half written has been removed."""

    def __init__(self, message: str = "canceled"):
        super().__init__(message)
