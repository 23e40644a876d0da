"""Atomic writers: write a temporary file in the target's folder, then ``os.replace``.

A reader never sees a half-written file, and a failed write leaves the old file intact.
Parent folders are created as needed.
"""
from __future__ import annotations

import contextlib
import os
import shutil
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


def _replace_entry(src, dst):
    """Move ``src`` onto ``dst``; an existing folder ``dst`` is swapped out first
    (os.replace cannot overwrite a non-empty folder) and removed afterwards."""
    if os.path.isdir(dst) and not os.path.islink(dst):
        old = tempfile.mkdtemp(prefix=f".{os.path.basename(dst)}.old-", dir=os.path.dirname(dst))
        os.rmdir(old)
        os.replace(dst, old)
        os.replace(src, dst)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(src, dst)


@contextlib.contextmanager
def atomic_folder(path, replace=False):
    """Yield a temporary sibling folder of ``path`` for a run's outputs.

    On success its entries are moved into ``path`` (created as needed), each one
    replacing the entry of the same name, so every output file or sub-folder appears
    whole or not at all and other files of ``path`` stay; with ``replace`` the whole
    folder ``path`` is replaced. On an exception (a failure or
    :class:`..errors.Canceled`) the temporary folder is removed and ``path`` is left
    as it was.
    """
    path = os.path.abspath(os.fspath(path))
    parent = os.path.dirname(path)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=f".{os.path.basename(path)}.tmp-", dir=parent)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)           # mkdtemp makes 0700; use the usual mode
        if replace or not os.path.isdir(path):
            _replace_entry(tmp, path)
        else:
            for name in sorted(os.listdir(tmp)):
                _replace_entry(os.path.join(tmp, name), os.path.join(path, name))
            os.rmdir(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
