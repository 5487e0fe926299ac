"""Sweep engines: chunks sized to about a second, results as they come, a lost worker named."""

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import os

import pytest

from fir.sweep.engine import LocalEngine, LostWorker, drive


class _Inline:
    """An engine that runs each chunk at once in this process and records its size."""

    def __init__(self, slots):
        self.slots = slots
        self.sizes = []

    def submit(self, work, chunk):
        self.sizes.append(len(chunk))
        f = cf.Future()
        f.set_result(work(None, chunk))
        return f

    @staticmethod
    def wait(futures):
        return set(futures), set()


def _quarter_second_each(state, chunk):
    """Work whose items each report 0.25 s busy (no time really spent)."""
    return [x * 10 for x in chunk], 0.25 * len(chunk)


def test_chunks_last_about_a_second_and_share_the_tail():
    """One item first, then 1 s / 0.25 s = 4 a chunk, then at most left / (2 * slots)."""
    engine = _Inline(slots=2)
    got = []
    drive(engine, _quarter_second_each, range(40), 40, got.extend)
    assert sorted(got) == [x * 10 for x in range(40)]
    assert engine.sizes[:4] == [1, 1, 1, 1]
    assert engine.sizes[4:9] == [4, 4, 4, 4, 4]
    assert sum(engine.sizes) == 40
    tail = engine.sizes[-4:]
    assert max(tail) <= 2 and tail[-1] == 1


def test_target_must_be_positive():
    """target_s <= 0 is refused, naming it."""
    with pytest.raises(ValueError, match="target_s"):
        drive(_Inline(1), _quarter_second_each, [1], 1, print, target_s=0)


def _setup(payload):
    return payload * 2


def _add_state(state, chunk):
    return [state + x for x in chunk], 0.0


def _die_on_seven(state, chunk):
    if 7 in chunk:
        os._exit(3)
    return list(chunk), 0.0


def test_local_pool_runs_setup_once_per_worker_and_returns_everything():
    """Every item comes back once, computed with the state made from the payload."""
    engine = LocalEngine(2, _setup, 50)
    got = []
    try:
        drive(engine, _add_state, range(30), 30, got.extend)
    finally:
        engine.close()
    assert sorted(got) == [100 + x for x in range(30)]


def test_a_dead_worker_process_is_a_lost_worker_not_a_crash():
    """A worker that dies ends the drive with LostWorker; what came back before is kept."""
    engine = LocalEngine(2, _setup, 0)
    got = []
    try:
        with pytest.raises(LostWorker):
            drive(engine, _die_on_seven, range(20), 20, got.extend)
    finally:
        engine.close()
    assert 7 not in got and set(got) <= set(range(20))


def test_a_pool_broken_before_a_submit_is_a_lost_worker():
    """Once a worker has died, queueing more work is LostWorker too, not BrokenProcessPool.

    The pool can notice the death before the drive waits on the chunk that caused it, so the
    next submit is where it shows (as it did on a busy machine).
    """
    engine = LocalEngine(1, _setup, 0)
    try:
        with pytest.raises(BrokenProcessPool):
            engine.submit(_die_on_seven, [7]).result()
        with pytest.raises(LostWorker, match="BrokenProcessPool"):
            engine.submit(_add_state, [1])
    finally:
        engine.close()


def test_workers_must_be_a_whole_number():
    """LocalEngine(0) is refused, naming workers."""
    with pytest.raises(ValueError, match="workers"):
        LocalEngine(0, _setup, 0)
