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


def main():
    """``python dask_tasks.py N MEMORY``: a LocalCluster of N worker processes (one thread
    each) in this process; prints its scheduler address and runs until stdin closes.
    The tests start it apart so that no scheduler or nanny lives in the pytest process."""
    import sys

    import dask
    import distributed
    n, memory = int(sys.argv[1]), sys.argv[2]
    # a worker that dies fails its task at once (KilledWorker): the executor's own retry is tested
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=memory,
                                     dashboard_address=None) as cluster:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()


if __name__ == "__main__":
    main()
