"""Strict readers and writers of the docs/formats.md, section 5 files (mission I/O).

Files carry degrees, the objects returned here radians (ARCHITECTURE "Units inside
core"). Every reader reports problems as :class:`MissionFileError` naming the file,
the 1-based physical line (header and comments counted) and the column or key.
Writers are atomic (temporary file in the target folder, then ``os.replace``).
"""
from .errors import MissionFileError, Problem

__all__ = ["MissionFileError", "Problem"]
