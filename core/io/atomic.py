"""Atomic writers: write a temporary file in the target's folder, then ``os.replace``;
whole results folders likewise (:func:`atomic_folder`).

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


RESULTS_MARKER = ".threeline-results"     # written into every results folder by atomic_folder


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _take_lock(lock):
    """Create the lock file ``lock`` (holding our pid) or raise OutputError when a live
    run holds it; a lock left by a process that no longer exists is taken over."""
    from ..errors import OutputError
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                with open(lock, encoding="utf-8") as f:
                    pid = int(f.read().split()[0])
            except (OSError, ValueError, IndexError):
                pid = None
            if pid is not None and pid != os.getpid() and not _pid_alive(pid):
                with contextlib.suppress(OSError):
                    os.remove(lock)           # stale: its run died
                continue
            raise OutputError(f"{os.path.dirname(lock)}: another run is writing "
                              f"{os.path.basename(lock)[1:-5]} (lock file {lock}"
                              + (f", process {pid}" if pid else "") + "); wait for it or choose another "
                              "output folder") from None
        except OSError as exc:
            raise OutputError(f"cannot write into {os.path.dirname(lock)}: {exc.strerror or exc}") from None
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(f"{os.getpid()}\n")
        return
    raise OutputError(f"cannot take the lock {lock}")


def check_replaceable_folder(path, replace_foreign=False):
    """Raise OutputError unless ``path`` is absent, an empty folder, or a results folder
    written by :func:`atomic_folder` (it holds :data:`RESULTS_MARKER`); a file, or a folder
    with other content (a user's folder), is never replaced unless ``replace_foreign``."""
    from ..errors import OutputError
    if not os.path.lexists(path):
        return
    if not os.path.isdir(path) or os.path.islink(path):
        raise OutputError(f"output folder {path} exists and is not a folder")
    try:
        content = os.listdir(path)
    except OSError as exc:
        raise OutputError(f"output folder {path} cannot be read: {exc.strerror or exc}") from None
    if content and RESULTS_MARKER not in content and not replace_foreign:
        raise OutputError(f"output folder {path} is not empty and holds no ThreeLine results "
                          f"({len(content)} entries, e.g. {sorted(content)[0]}): choose a new or empty "
                          "folder (a results folder of an earlier run is replaced whole)")


def replace_folder(tmp, path):
    """Move the finished folder ``tmp`` to ``path`` (a sibling), replacing an existing
    ``path`` whole: it is moved aside first, then removed."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)
    if os.path.lexists(path):
        parent, base = os.path.split(os.path.abspath(path))
        old = tempfile.mkdtemp(prefix=f".{base}.old-", dir=parent)
        os.rmdir(old)
        os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, path)


@contextlib.contextmanager
def atomic_folder(path, replace_foreign=False, replace=None):
    """Yield a temporary sibling folder of ``path`` to write a whole run into; on
    success it replaces ``path`` whole (``os.replace``; an earlier results folder is
    moved aside and removed: no stale files of the old run stay), on an exception or a
    cancel it is removed and ``path`` is untouched. A lock file ``.<name>.lock`` beside
    ``path`` keeps two runs from writing the same folder at once (the second fails
    with an OutputError naming the lock). ``path`` must be absent, empty or an earlier
    results folder (:func:`check_replaceable_folder`), unless ``replace_foreign`` (or
    ``replace``) says the user agreed to replace it. Errors of the file system
    (read-only, ``path`` a file) are :class:`OutputError` with the folder in the message.
    """
    from ..errors import OutputError
    if replace:                  # the caller checked the user's consent (e.g. OVERWRITE)
        replace_foreign = True
    path = os.path.abspath(os.fspath(path))
    parent, base = os.path.split(path)
    check_replaceable_folder(path, replace_foreign)
    try:
        os.makedirs(parent, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {parent}: {exc.strerror or exc}") from None
    lock = os.path.join(parent, f".{base}.lock")
    _take_lock(lock)
    tmp = None
    try:
        check_replaceable_folder(path, replace_foreign)    # again, now under the lock
        try:
            tmp = tempfile.mkdtemp(prefix=f".{base}.tmp-", dir=parent)
        except OSError as exc:
            raise OutputError(f"cannot write into {parent}: {exc.strerror or exc}") from None
        with open(os.path.join(tmp, RESULTS_MARKER), "w", encoding="utf-8") as f:
            f.write("written by ThreeLine; this folder is replaced whole by the next run into it\n")
        yield tmp
        try:
            replace_folder(tmp, path)
        except OSError as exc:
            raise OutputError(f"cannot move the results into {path}: {exc.strerror or exc}") from None
        tmp = None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        with contextlib.suppress(OSError):
            os.remove(lock)
