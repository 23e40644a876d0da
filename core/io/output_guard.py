"""No algorithm writes into its input mission (docs/formats.md, section 5: "No algorithm modifies
the mission's own files").

:func:`check_output` refuses an output file or folder that is the mission folder, lies
inside it, is one of the mission's input files, or (for folders) contains the mission
or any of its input files (a results folder is replaced whole, :func:`.atomic.atomic_folder`,
so it must not hold anything the run reads). Paths are compared after resolving
symbolic links.
"""
from __future__ import annotations

import os

from ..errors import OutputError


def _real(p):
    return os.path.realpath(os.path.abspath(os.fspath(p)))


def _inside(path, folder):
    """``path`` is ``folder`` or lies below it (both resolved)."""
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def mission_inputs(mission) -> list[str]:
    """Every file a loaded mission reads (mission.json, cameras, strip files, rasters,
    records, line-time tables, ground points, measurements)."""
    files = [mission.path, mission.camera_path, mission.ground_points_path, *mission.measurement_paths]
    for s in mission.strips:
        files += [s.path, s.camera_path, s.line_times_path, s.imu_path, s.gps_path, s.trajectory_path,
                  *s.images.values()]
    return [f for f in files if f]


def check_output(output, mission=None, name="OUTPUT_FOLDER", folder=True, inputs=()):
    """Raise :class:`OutputError` when writing ``output`` (a folder when ``folder``, else
    a file) could touch the input ``mission`` (a loaded Mission, or the path of its
    mission.json / folder) or any of ``inputs`` (more input files). ``name``: the
    parameter, for the message."""
    if not output:
        raise OutputError(f"{name}: no output given")
    out = _real(output)
    files = [_real(p) for p in inputs if p]
    mfolder = None
    if mission is not None:
        if isinstance(mission, (str, os.PathLike)):
            mp = _real(mission)
            mfolder = mp if os.path.isdir(mp) else os.path.dirname(mp)
            files.append(mp)
        else:
            mfolder = _real(mission.folder)
            files += [_real(p) for p in mission_inputs(mission)]
    if mfolder is not None and _inside(out, mfolder):
        where = "is the mission folder" if out == mfolder else "lies inside the mission folder"
        raise OutputError(f"{name} {output} {where} {mfolder}: no algorithm writes into its input "
                          "mission; choose a folder outside it")
    if folder and mfolder is not None and _inside(mfolder, out):
        raise OutputError(f"{name} {output} contains the mission folder {mfolder}; a results folder is "
                          "replaced whole, choose one that holds no input")
    for f in files:
        if f == out or (folder and _inside(f, out)):
            raise OutputError(f"{name} {output} " + ("is" if f == out else "contains")
                              + f" the input file {f}; choose an output that is not an input")
    if folder and os.path.exists(out) and not os.path.isdir(out):
        raise OutputError(f"{name} {output} exists and is a file, not a folder")
    if not folder and os.path.isdir(out):
        raise OutputError(f"{name} {output} is a folder; give a file name")
