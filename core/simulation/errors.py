"""Exceptions of the mission simulator."""


class SimulationCanceled(RuntimeError):
    """The caller's ``is_canceled()`` returned True; no output was left behind."""
