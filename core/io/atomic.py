"""Atomic writers: write a temporary file in the target's folder, then ``os.replace``.

A reader never sees a half-written file, and a failed write leaves the old file intact.
Parent folders are created as needed.
"""
from __future__ import annotations

import contextlib
import os
import tempfile


def _tmp_path(path, suffix=None):
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    os.makedirs(folder, exist_ok=True)
    base = os.path.basename(path)
    if suffix is None:
        suffix = os.path.splitext(base)[1]        # keep the extension (GDAL drivers)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=f".tmp{suffix}", dir=folder)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)          # mkstemp makes 0600; use the usual mode
    return path, tmp


@contextlib.contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path next to ``path``; rename it to ``path`` on success.

    For writers that want a file name (GDAL, numpy.tofile). The temporary name keeps
    the extension of ``path`` unless ``suffix`` is given. On an exception the temporary
    file (and GDAL side files like ``.aux.xml``) are removed and the target is untouched.
    """
    path, tmp = _tmp_path(path, suffix)
    try:
        yield tmp
        os.replace(tmp, path)
        aux = tmp + ".aux.xml"
        if os.path.exists(aux):
            os.replace(aux, path + ".aux.xml")
    except BaseException:
        for f in (tmp, tmp + ".aux.xml"):
            with contextlib.suppress(OSError):
                os.remove(f)
        raise


@contextlib.contextmanager
def atomic_open(path, mode="w", encoding="utf-8", newline="\n"):
    """Like ``open(path, mode)`` for writing, but atomic. Text modes default to UTF-8."""
    with atomic_path(path) as tmp:
        if "b" in mode:
            with open(tmp, mode) as f:
                yield f
        else:
            with open(tmp, mode, encoding=encoding, newline=newline) as f:
                yield f


def atomic_write_text(path, text, encoding="utf-8"):
    """Write ``text`` to ``path`` atomically (UTF-8, "\\n" line ends)."""
    with atomic_open(path, "w", encoding=encoding) as f:
        f.write(text)


def atomic_write_bytes(path, data: bytes):
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as f:
        f.write(data)
