"""Executors of independent tasks: local threads (default) or a Dask cluster.

A task is a module-level function called with paths and plain parameters (numbers,
strings, tuples, dicts of them); it reads its inputs with GDAL or the readers of
``core/io`` and writes its own outputs atomically, so it can run in this process or on
any worker of a ``dask.distributed`` cluster that sees the same file system. No QGIS
object and no open dataset ever goes into a task.

:meth:`Executor.map` submits ``fn(*args)`` for every argument tuple and returns the
results in the order of the tasks; it reports the finished fraction through a
:class:`~.progress.Progress`, checks for cancel while it waits (remaining tasks are
canceled, :class:`~.errors.Canceled` raised), submits a failed task once more (a
worker that died, a transient I/O error) and raises a :class:`~.errors.ThreeLineError`
naming the task's label (a strip, a tile) when it fails twice.

Executors (:func:`open_executor`):

* :class:`LocalExecutor`: a thread pool in this process (``THREELINE_THREADS`` caps it,
  :func:`.parallel.workers`); numpy, OpenCV and GDAL release the GIL.
* :class:`DaskExecutor`: ``dask.distributed.Client(address)`` for ``tcp://host:8786``
  (the ``SCHEDULER`` parameter, else the ``THREELINE_SCHEDULER`` environment variable);
  ``local`` starts a ``LocalCluster`` of worker processes on this machine (tests,
  benches; ``THREELINE_DASK_WORKERS`` workers, default 2). ``dask[distributed]`` is an
  optional dependency: asking for a scheduler without it is a clear error.
"""
from __future__ import annotations

import concurrent.futures as cf
import os
import time

from .errors import Canceled, InputError, ThreeLineError
from .parallel import workers
from .progress import Progress

SCHEDULER_ENV = "THREELINE_SCHEDULER"
RETRIES = 1


def scheduler_address(value=None):
    """The scheduler asked for: ``value`` (the SCHEDULER parameter) when not empty, else
    ``THREELINE_SCHEDULER``; None for the local executor."""
    text = (value or os.environ.get(SCHEDULER_ENV, "") or "").strip()
    return text or None


def distributed_module(address="local"):
    """``dask.distributed``, or a ThreeLineError saying how to get it."""
    try:
        import distributed
    except ImportError:
        raise ThreeLineError(
            f"SCHEDULER {address}: dask.distributed is not installed in the Python that runs ThreeLine "
            "(install it with: python -m pip install \"dask[distributed]\"), or leave SCHEDULER and "
            f"{SCHEDULER_ENV} empty to run on this machine") from None
    return distributed


class Executor:
    """Common driver of :meth:`map`; subclasses provide ``_submit(fn, args)`` returning a
    future with ``done()``, ``result()``, ``exception()`` and ``cancel()``."""

    name = "executor"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        pass

    def _submit(self, fn, args):
        raise NotImplementedError

    def map(self, fn, tasks, labels=None, progress=None, what="task", poll_s=0.1):
        """[fn(*args) for args in tasks] (see the module docstring); ``labels`` name the
        tasks in errors (default their index)."""
        progress = Progress.wrap(progress)
        tasks = [tuple(t) for t in tasks]
        labels = list(labels) if labels is not None else [str(i) for i in range(len(tasks))]
        if len(labels) != len(tasks):
            raise ValueError("one label per task")
        results, attempts = [None] * len(tasks), [0] * len(tasks)
        pending = {}
        for i, args in enumerate(tasks):
            progress.check()
            pending[self._submit(fn, args)] = i
        done = 0
        try:
            while pending:
                progress.check()
                finished = [f for f in list(pending) if f.done()]
                if not finished:
                    time.sleep(poll_s)
                    continue
                for f in finished:
                    i = pending.pop(f)
                    exc = _exception(f)
                    if exc is None:
                        results[i] = f.result()
                        done += 1
                        progress.set(done / len(tasks))
                        continue
                    if isinstance(exc, Canceled):
                        raise exc
                    attempts[i] += 1
                    if attempts[i] > RETRIES:
                        raise ThreeLineError(f"{what} {labels[i]} failed after {attempts[i]} attempts "
                                             f"({self.name}): {_describe(exc)}") from None
                    progress.warning(f"{what} {labels[i]} failed ({_describe(exc)}); submitted once more")
                    pending[self._submit(fn, tasks[i])] = i
        finally:
            for f in pending:
                f.cancel()
        return results


def _exception(future):
    try:
        return future.exception()
    except BaseException as exc:   # a canceled future, a lost connection
        return exc


def _describe(exc):
    if isinstance(exc, ThreeLineError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


class LocalExecutor(Executor):
    """Tasks in a thread pool of this process (``threads`` default :func:`.parallel.workers`)."""

    name = "local threads"

    def __init__(self, threads=None):
        self.threads = max(1, int(threads or workers()))
        self.pool = cf.ThreadPoolExecutor(max_workers=self.threads)

    def _submit(self, fn, args):
        return self.pool.submit(fn, *args)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Tasks on a ``dask.distributed`` cluster: ``address`` ``tcp://host:port`` (or any
    address Client accepts), or ``local`` for a LocalCluster of ``n_workers`` processes
    of one thread each with ``memory_limit`` per worker."""

    def __init__(self, address, n_workers=None, memory_limit="1GiB"):
        distributed = distributed_module(address)
        self.address, self.cluster = address, None
        try:
            if address == "local":
                n = n_workers or int(os.environ.get("THREELINE_DASK_WORKERS", "2") or 2)
                self.cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                        memory_limit=memory_limit, dashboard_address=None)
                self.client = distributed.Client(self.cluster)
            else:
                self.client = distributed.Client(address, timeout=30)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise InputError(f"SCHEDULER {address}: cannot connect to the Dask scheduler ({exc})") from None
        self.name = f"Dask scheduler {self.client.scheduler.address}"

    def _submit(self, fn, args):
        # pure=False: a resubmitted task is a new task, not the failed one's cached result
        return self.client.submit(fn, *args, pure=False)

    def close(self):
        for obj in (getattr(self, "client", None), self.cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:   # noqa: BLE001 - closing a cluster that is already gone
                    pass
        self.client = self.cluster = None

    @property
    def workers(self):
        """Number of workers the scheduler knows now."""
        return len(self.client.scheduler_info().get("workers", {}))


class TaskMessages:
    """A feedback for a task: keeps its messages, ("info" | "warning", text), to be sent
    back with its result and replayed by the driver (:meth:`replay`)."""

    def __init__(self):
        self.lines = []

    def pushInfo(self, text):  # noqa: N802
        self.lines.append(("info", text))

    def pushWarning(self, text):  # noqa: N802
        self.lines.append(("warning", text))

    @staticmethod
    def replay(lines, progress):
        """The kept ``lines`` into ``progress`` (a Progress)."""
        for kind, text in lines:
            (progress.warning if kind == "warning" else progress.info)(text)


def open_executor(scheduler=None, threads=None):
    """The executor of a run: :class:`DaskExecutor` when a scheduler is asked for
    (:func:`scheduler_address`), else :class:`LocalExecutor`."""
    address = scheduler_address(scheduler)
    if address is None:
        return LocalExecutor(threads)
    return DaskExecutor(address)


__all__ = ["DaskExecutor", "Executor", "LocalExecutor", "SCHEDULER_ENV", "TaskMessages", "distributed_module",
           "open_executor", "scheduler_address"]
