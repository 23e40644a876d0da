"""``threeline:simulatemission``: write a simulated mission folder.

:func:`simulate` runs :func:`..simulation.simulate.simulate_mission`, which writes the
whole mission into a temporary sibling folder and moves it into place at the end (a
failure or a cancel leaves nothing half-written), after refusing an output folder that
is a file or (without ``overwrite``) a non-empty folder.
"""
from __future__ import annotations

import os

from ..errors import InputError, OutputError
from ..progress import Progress


def simulate(preset="mini", seed=0, output_folder=None, overwrite=False, progress=None, **options) -> dict:
    """Simulate a mission (``options``: see :func:`..simulation.presets.resolve_options`).
    Returns the simulator's summary; ``progress``: Progress or a feedback."""
    from ..simulation.simulate import simulate_mission
    progress = Progress.wrap(progress)
    if not output_folder:
        raise OutputError("OUTPUT_FOLDER: no output folder given")
    out = os.path.abspath(os.fspath(output_folder))
    if os.path.exists(out) and not os.path.isdir(out):
        raise OutputError(f"OUTPUT_FOLDER {out} exists and is a file, not a folder")
    if os.path.isdir(out) and os.listdir(out) and not overwrite:
        raise OutputError(f"OUTPUT_FOLDER {out} is not empty (set OVERWRITE to replace it)")
    try:
        return simulate_mission(preset, seed, out, progress=progress, overwrite=overwrite, **options)
    except PermissionError as exc:
        raise OutputError(f"OUTPUT_FOLDER {out}: {exc.strerror or exc}") from None
    except (KeyError, ValueError) as exc:
        raise InputError(str(exc)) from None
