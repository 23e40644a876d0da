"""Plain file names: the names that become folders of the outputs.

A strip's ``name`` (docs/formats.md, section 5) names the folders ``OUTPUT_FOLDER/<strip>/`` of
``threeline:mechanize`` and ``strips/<strip>/`` of the adjustment results, so it must
be a plain file name on every platform the plugin runs on: not empty, no path
separator (``/`` or ``\\``), not ``.`` or ``..``, no drive or absolute path, no control
characters, none of the characters Windows forbids (``<>:"|?*``), no trailing dot or
space, not a Windows reserved device name (``CON``, ``NUL``, ``COM1``...), at most 255
bytes in UTF-8. Unicode letters are fine.
"""
from __future__ import annotations

import os

from ..errors import OutputError

_FORBIDDEN = set('<>:"|?*')
_RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}


def file_name_problem(name) -> str | None:
    """Why ``name`` is not a plain file name (module docstring), or None when it is."""
    if not isinstance(name, str):
        return f"{name!r} is not a text"
    if not name.strip():
        return "the name is empty"
    if name in (".", ".."):
        return f"'{name}' is not a file name"
    if "/" in name or "\\" in name:
        return f"'{name}' contains a path separator"
    if os.path.isabs(name) or (len(name) >= 2 and name[1] == ":"):
        return f"'{name}' is a path, not a file name"
    bad = sorted({c for c in name if ord(c) < 32 or ord(c) == 127})
    if bad:
        return f"{name!r} contains control character(s) " + ", ".join(f"U+{ord(c):04X}" for c in bad)
    bad = sorted(_FORBIDDEN & set(name))
    if bad:
        return f"'{name}' contains the character(s) {' '.join(bad)} that file names cannot hold"
    if name[-1] in ". " or name[0] == " ":
        return f"'{name}' starts with a space or ends with a dot or space"
    if name.split(".")[0].upper() in _RESERVED:
        return f"'{name}' is a reserved device name on Windows"
    if len(name.encode("utf-8")) > 255:
        return "the name is longer than 255 bytes"
    return None


def join_name(folder, name, *more) -> str:
    """``os.path.join(folder, name, *more)`` for a ``name`` that must be a plain file name
    (a strip's name); raises :class:`OutputError` otherwise, so that nothing is ever
    written outside ``folder``."""
    why = file_name_problem(name)
    if why:
        raise OutputError(f"cannot write into {folder}: {why} (strip names must be plain file names)")
    return os.path.join(os.fspath(folder), name, *more)
