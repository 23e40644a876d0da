"""A process-local cap of the BLAS library's threads around batched small-matrix work.

numpy's batched ``inv`` / ``solve`` / ``cond`` of (n, 3, 3) stacks call LAPACK once per
matrix; with OpenBLAS's thread pool each call synchronizes its threads, which on a
loaded 2-core machine costs several times the arithmetic (200 000 3 x 3 solves, inverses
and condition numbers: 28.7 s wall with the default threads against 8.1 s with one, load
7; docs/dtm.md). :func:`blas_threads` sets the thread count for the duration of a
``with`` block and restores it after: through ``threadpoolctl`` when it is installed,
else through OpenBLAS's own ``openblas_set_num_threads`` of the libraries this process
has loaded (Linux: /proc/self/maps). Where neither is available it does nothing (the
results are the same; only the speed differs).
"""
from __future__ import annotations

import contextlib
import ctypes
import threading

_LOCK = threading.Lock()
_STATE = {"depth": 0, "restore": None}


def _openblas_libraries():
    """[(get, set) ctypes functions] of the OpenBLAS libraries mapped into this process."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            paths = sorted({line.split()[-1] for line in f if "openblas" in line.lower() and "/" in line})
    except OSError:
        return []
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("openblas", "scipy_openblas"):
            for suffix in ("", "64_"):
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
                    out.append((get, put))
    return out


@contextlib.contextmanager
def blas_threads(n=1):
    """Run the block with at most ``n`` BLAS threads in this process (nested or
    concurrent blocks: the first to enter sets the limit, the last to leave restores)."""
    with _LOCK:
        if _STATE["depth"] == 0:
            _STATE["restore"] = _limit(int(n))
        _STATE["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] -= 1
            if _STATE["depth"] == 0 and _STATE["restore"] is not None:
                _STATE["restore"]()
                _STATE["restore"] = None


def _limit(n):
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        libs = _openblas_libraries()
        before = [get() for get, _ in libs]
        for _, put in libs:
            put(n)
        return lambda: [put(b) for (_, put), b in zip(libs, before)]
    ctl = threadpool_limits(limits=n, user_api="blas")
    return ctl.restore_original_limits


def current_blas_threads():
    """Threads of the first OpenBLAS library of this process (None: none found)."""
    libs = _openblas_libraries()
    return libs[0][0]() if libs else None


__all__ = ["blas_threads", "current_blas_threads"]
