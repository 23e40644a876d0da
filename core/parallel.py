"""Threads over independent pieces of vectorized work.

numpy's large array operations and OpenCV release the GIL, so splitting a vectorized
job into a few pieces and running them in a thread pool uses the machine's cores
without copying arrays into other processes. Results keep the order of the pieces.
"""
from __future__ import annotations

import collections
import itertools
import os
from concurrent.futures import ThreadPoolExecutor


def workers():
    """Threads to use: THREELINE_THREADS if set, else the CPU count."""
    env = os.environ.get("THREELINE_THREADS", "")
    return max(1, int(env)) if env.isdigit() else (os.cpu_count() or 1)


def thread_map(fn, items):
    """[fn(item) for item in items], in a thread pool when there is more than one
    item and more than one worker; exceptions propagate."""
    items = list(items)
    n = min(len(items), workers())
    if n <= 1:
        return [fn(x) for x in items]
    with ThreadPoolExecutor(max_workers=n) as pool:
        return list(pool.map(fn, items))


def slices(n, pieces=None, minimum=1):
    """Up to ``pieces`` (default: workers) contiguous slices covering range(n), each at
    least ``minimum`` long."""
    pieces = pieces or workers()
    k = max(1, min(pieces, n // max(1, minimum)))
    bounds = [round(i * n / k) for i in range(k + 1)]
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def ordered_imap(fn, items, ahead=None):
    """``fn(item)`` for the items, yielded in order, computed in a thread pool with at
    most ``ahead`` (default 3 x :func:`workers`) items submitted and not yet consumed:
    the workers go on with the next items while the caller handles a result (writes a
    tile), with no barrier between groups, and memory stays bounded. ``items`` is
    consumed lazily in the caller's thread (it may read shared state). When the caller
    stops early (an exception, a cancel, ``close()``) the items still queued are not run;
    an exception of ``fn`` propagates where its result is taken."""
    n = workers()
    if n <= 1:
        for x in items:
            yield fn(x)
        return
    ahead = max(1, ahead or 3 * n)
    it = iter(items)
    queue = collections.deque()
    with ThreadPoolExecutor(max_workers=n) as pool:
        try:
            for x in itertools.islice(it, ahead):
                queue.append(pool.submit(fn, x))
            while queue:
                result = queue.popleft().result()
                for x in itertools.islice(it, 1):
                    queue.append(pool.submit(fn, x))
                yield result
        finally:
            for f in queue:
                f.cancel()
