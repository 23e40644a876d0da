"""core.parallel.ordered_imap: results in order, a bounded number of items in flight,
an early stop that leaves the queued items unrun, a worker's exception where its result
is taken."""
from __future__ import annotations

import threading
import time

import pytest

from threeline.core import parallel


@pytest.fixture
def two_workers(monkeypatch):
    monkeypatch.setenv("THREELINE_THREADS", "2")


def test_results_come_in_order_with_a_bounded_queue(two_workers):
    lock, state = threading.Lock(), {"pulled": 0, "taken": 0, "ahead": 0}

    def items():
        for i in range(40):
            with lock:
                state["pulled"] += 1
                state["ahead"] = max(state["ahead"], state["pulled"] - state["taken"])
            yield i

    def work(i):
        time.sleep(0.002 * (i % 3))       # out-of-order completion
        return i * i

    out = []
    for r in parallel.ordered_imap(work, items(), ahead=4):
        out.append(r)
        with lock:
            state["taken"] += 1
    assert out == [i * i for i in range(40)]
    # never more than 4 submitted and not yet consumed, +1 for the one being handed over
    assert state["ahead"] <= 5


def test_an_early_stop_leaves_the_queued_items_unrun(two_workers):
    ran = []

    def work(i):
        time.sleep(0.01)
        ran.append(i)
        return i

    gen = parallel.ordered_imap(work, range(100), ahead=20)
    assert next(gen) == 0
    gen.close()
    time.sleep(0.05)
    # the first item and the two running when it stopped; without the cancel the 20
    # submitted ones would all run
    assert len(ran) <= 4, ran


def test_an_exception_of_a_worker_propagates_and_stops_the_rest(two_workers):
    ran = []

    def work(i):
        ran.append(i)
        if i == 3:
            raise ValueError("window 3")
        time.sleep(0.01)
        return i

    with pytest.raises(ValueError, match="window 3"):
        list(parallel.ordered_imap(work, range(200), ahead=20))
    time.sleep(0.05)
    # items 0..3 and the two running then (without the cancel: the 23 submitted by then)
    assert len(ran) <= 8, ran


def test_one_worker_runs_in_the_callers_thread(monkeypatch):
    monkeypatch.setenv("THREELINE_THREADS", "1")
    threads = set()

    def work(i):
        threads.add(threading.get_ident())
        return i

    assert list(parallel.ordered_imap(work, range(5))) == list(range(5))
    assert threads == {threading.get_ident()}
