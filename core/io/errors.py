"""Errors and problems of mission files.

:class:`MissionFileError` is raised by the strict readers; :class:`Problem` is a
non-fatal finding (warning, or an error that does not prevent reading, such as
implausible units) collected into a ``problems`` list by readers and validation.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from ..errors import InputError


def _where(file, line, column, display=None):
    parts = []
    if file:
        parts.append(display or os.path.basename(str(file)))
    if line is not None:
        parts.append(f"line {line}")
    if column is not None:
        parts.append(f"column '{column}'")
    return ", ".join(parts)


class MissionFileError(InputError):
    """A mission file that cannot be read as docs/formats.md, section 5 describes.

    Attributes: ``file`` (path as given to the reader), ``line`` (1-based physical
    line counting header and comment lines, or None), ``column`` (CSV column or JSON
    key, or None), ``message``. ``str()`` reads e.g.
    ``gps.csv, line 17, column 'lat': value 'abc' is not a number``.
    """

    def __init__(self, file, message, line=None, column=None, display=None):
        self.file = None if file is None else str(file)
        self.line = None if line is None else int(line)
        self.column = column
        self.message = str(message)
        self.display = display
        super().__init__(str(self))

    def __str__(self):
        where = _where(self.file, self.line, self.column, self.display)
        return f"{where}: {self.message}" if where else self.message

    def to_problem(self, severity="error") -> "Problem":
        return Problem(severity, self.file, self.line, self.message, self.column)


@dataclass
class Problem:
    """One finding: severity "error" | "warning", file, line (or None), message, column."""

    severity: str
    file: str | None
    line: int | None
    message: str
    column: str | None = None

    def __str__(self):
        where = _where(self.file, self.line, self.column)
        return f"{self.severity}: {where}: {self.message}" if where else f"{self.severity}: {self.message}"

    def to_dict(self, relative_to=None) -> dict:
        """``{"severity", "file", "line", "message"}`` (validatemission OUTPUT entry).

        ``file`` is made relative to ``relative_to`` (a folder) when given; the column,
        if any, is named in the message.
        """
        f = self.file
        if f and relative_to:
            try:
                f = os.path.relpath(f, relative_to)
            except ValueError:
                pass
        msg = self.message if self.column is None else f"column '{self.column}': {self.message}"
        return {"severity": self.severity, "file": f, "line": self.line, "message": msg}


def add_problem(problems, severity, file, message, line=None, column=None):
    """Append a :class:`Problem` to ``problems`` (ignored when ``problems`` is None)."""
    if problems is not None:
        problems.append(Problem(severity, None if file is None else str(file), line, message, column))
