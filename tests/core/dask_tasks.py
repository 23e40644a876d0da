"""Tasks for the executor tests that misbehave on purpose; a module of their own so that
Dask worker processes can import them (the tests put this folder on their PYTHONPATH)."""
from __future__ import annotations

import os


def square(x):
    return x * x


def fail_once(flag, x):
    """x * x, after failing on the first call (``flag``: a file marking that call)."""
    if not os.path.exists(flag):
        open(flag, "w").close()
        raise OSError("transient failure")
    return x * x


def always_fail(x):
    raise ValueError(f"bad value {x}")


def kill_worker_once(task, flag, target, *args):
    """``task(*args)``, except that the call whose window is ``target`` first kills the
    worker process running it (once: ``flag`` marks it; ``flag`` None: every time)."""
    if tuple(args[1]) == tuple(target) and (flag is None or not os.path.exists(flag)):
        if flag is not None:
            open(flag, "w").close()
        os._exit(3)
    return task(*args)
