"""Engines that run a sweep's points: a local process pool, or a Dask distributed cluster.

What travels
------------
A sweep has one *payload* (everything every point shares: the base options and
the trace file it films) and many *chunks* of points.  The payload goes to each
worker once: pickled as the initialiser's argument of a local pool's
processes (started by a fork server that has imported the work's module), or
``scatter``-ed to every Dask worker, where the tasks find it already in
memory.  ``setup(payload)`` runs once per worker and makes its *state* (for
example the trace loaded as a scene); ``work(state, chunk)`` runs a chunk and
returns ``(results, busy_s)``, its results and the seconds it took.

Chunks
------
:func:`drive` sends chunks sized so that a task lasts about ``target_s``
(one second): the first chunk of each worker holds one point, and later ones
as many as the mean time of the points done so far allows, but never more
than a share of what is left (``ceil(left / (2 * slots))``), so that the
workers finish together.  At most two chunks per worker are in flight: the
points are taken from a lazy iterator and the results handed on as they
arrive, so memory does not grow with the grid.

A worker process that dies (a local pool's) or an engine that stops
answering ends :func:`drive` with :class:`LostWorker`; the results handed on
before it stay valid.  Dask itself moves a lost worker's tasks to the others.
"""

from __future__ import annotations

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import itertools
import math
import multiprocessing
import signal
from typing import Any, Callable, Iterable, Iterator

__all__ = ["LocalEngine", "DaskEngine", "LostWorker", "drive", "dask_available"]

Setup = Callable[[Any], Any]
Work = Callable[[Any, list], "tuple[list, float]"]


class LostWorker(RuntimeError):
    """A worker or the engine went away; the chunks in flight are lost."""


# -- local process pool -------------------------------------------------------------------------

_LOCAL_STATE: Any = None

_START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
"""Workers start from a clean server process, not as forks of the caller: forking a process
that may hold threads (a Dask client, a plotting back end) is unsafe, and Python 3.14 makes
the fork server its default.  On a busy two-core machine forked workers also measured more CPU
time a 500-field gait6 point (0.40 s in each of four points, against 0.26-0.32 s in fork-server
workers and 0.26-0.43 s in the caller)."""


def _local_init(setup: Setup, payload: Any) -> None:
    """Worker process start: ignore Ctrl-C (the parent handles it), make the worker's state."""
    global _LOCAL_STATE
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _LOCAL_STATE = setup(payload)


def _local_call(work: Work, chunk: list) -> tuple[list, float]:
    return work(_LOCAL_STATE, chunk)


class LocalEngine:
    """A pool of ``workers`` processes on this machine.

    Parameters
    ----------
    workers : int
        Processes, >= 1.
    setup, payload
        ``setup(payload)`` runs once in each process (see the module notes).
    """

    def __init__(self, workers: int, setup: Setup, payload: Any) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
        ctx = multiprocessing.get_context(_START_METHOD)
        if _START_METHOD == "forkserver":
            ctx.set_forkserver_preload([setup.__module__, __name__])
        self._pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                            initializer=_local_init, initargs=(setup, payload))
        self.slots = workers
        self.name = f"{workers} local worker{'s' if workers != 1 else ''}"

    def submit(self, work: Work, chunk: list) -> cf.Future:
        """Queue a chunk; :class:`LostWorker` when a worker has already died.

        A worker that dies breaks the whole pool, and the pool refuses new work from then on:
        that may be seen here, before :func:`drive` has waited on the chunk that killed it.
        """
        try:
            return self._pool.submit(_local_call, work, chunk)
        except BrokenProcessPool as exc:
            raise LostWorker(f"BrokenProcessPool: {exc}") from None

    @staticmethod
    def wait(futures: set) -> tuple[set, set]:
        done, pending = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return set(done), set(pending)

    def close(self) -> None:
        """Cancel what has not started; wait for the chunks running (about a second)."""
        self._pool.shutdown(wait=True, cancel_futures=True)


# -- Dask distributed ---------------------------------------------------------------------------

_DASK_STATE: tuple[Any, Any] | None = None


def _dask_call(work: Work, setup: Setup, chunk: list, payload: Any) -> tuple[list, float]:
    """A Dask task: the worker's state is made from the scattered payload once, then reused."""
    global _DASK_STATE
    state = _DASK_STATE
    if state is None or state[0] is not payload:
        state = _DASK_STATE = (payload, setup(payload))
    return work(state[1], chunk)


def dask_available() -> bool:
    """True when ``distributed`` can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _check_reachable(address: str, timeout_s: float) -> None:
    """Fail at once, with OSError, when nothing listens at a ``tcp://HOST:PORT`` address."""
    scheme, _, rest = address.partition("://")
    host, _, port = rest.rpartition(":")
    if scheme != "tcp" or not host or not port.isdigit():
        return   # another transport: let the client try
    import socket

    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise OSError(f"cannot reach the scheduler at {address} ({exc.strerror or exc})") from None


class DaskEngine:
    """The workers of a Dask distributed cluster.

    Parameters
    ----------
    scheduler : str
        The scheduler's address, ``tcp://HOST:PORT``.
    setup, payload
        As for :class:`LocalEngine`; the payload is scattered to every worker once.
    timeout_s : float
        How long to wait for the scheduler and for a first worker (60 s: workers
        started at the same time as the sweep take a while to join on a busy machine).

    Raises
    ------
    ImportError
        When ``distributed`` is not installed.
    OSError
        When the scheduler cannot be reached or has no worker within ``timeout_s``.
    """

    def __init__(self, scheduler: str, setup: Setup, payload: Any, *,
                 timeout_s: float = 60.0) -> None:
        import distributed

        self._distributed = distributed
        _check_reachable(scheduler, timeout_s)
        try:
            self._client = distributed.Client(scheduler, timeout=f"{timeout_s}s",
                                              set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise OSError(f"cannot reach the scheduler at {scheduler} ({exc})") from None
        try:
            self._client.wait_for_workers(1, timeout=timeout_s)
        except (OSError, TimeoutError):
            self._client.close()
            raise OSError(f"the scheduler at {scheduler} has no worker after "
                          f"{timeout_s:g} s") from None
        workers = self._client.scheduler_info()["workers"].values()
        self.slots = max(1, sum(int(w.get("nthreads", 1)) for w in workers))
        self.name = f"Dask at {scheduler} ({self.slots} thread{'s' if self.slots != 1 else ''})"
        self._setup = setup
        self._payload = self._client.scatter(payload, broadcast=True, hash=False)

    def submit(self, work: Work, chunk: list):
        return self._client.submit(_dask_call, work, self._setup, chunk, self._payload,
                                   pure=False)

    def wait(self, futures: set) -> tuple[set, set]:
        with self._client.as_current():
            done, pending = self._distributed.wait(list(futures), return_when="FIRST_COMPLETED")
        return set(done), set(pending)

    def close(self) -> None:
        self._client.close()


# -- the loop -----------------------------------------------------------------------------------

def drive(engine: Any, work: Work, items: Iterable, total: int,
          on_results: Callable[[list], None], *, target_s: float = 1.0) -> None:
    """Run every item through ``engine`` in chunks; hand each chunk's results to ``on_results``.

    Parameters
    ----------
    engine : LocalEngine or DaskEngine
    work : callable
        ``work(state, chunk) -> (results, busy_s)``; a module-level function.
    items : iterable
        The items, taken lazily.
    total : int
        How many items there are (sizes the last chunks).
    on_results : callable
        Called in the caller's process with each chunk's results, as they arrive.
    target_s : float
        The time a chunk should take, > 0 (see the module notes).

    Raises
    ------
    LostWorker
        When a worker or the engine goes away.
    """
    if not target_s > 0:
        raise ValueError(f"target_s must be > 0, got {target_s!r}")
    it: Iterator = iter(items)
    left = total
    done_items = 0
    busy = 0.0
    pending: set = set()

    def next_chunk() -> list:
        nonlocal left
        if done_items == 0:
            size = 1
        else:
            size = max(1, round(target_s / max(busy / done_items, 1e-6)))
            size = min(size, max(1, math.ceil(left / (2 * engine.slots))))
        chunk = list(itertools.islice(it, size))
        left -= len(chunk)
        return chunk

    def fill() -> None:
        while len(pending) < 2 * engine.slots:
            chunk = next_chunk()
            if not chunk:
                return
            pending.add(engine.submit(work, chunk))

    fill()
    while pending:
        try:
            done, pending = engine.wait(pending)
        except Exception as exc:
            raise LostWorker(f"{type(exc).__name__}: {exc}") from None
        for f in done:
            try:
                results, busy_s = f.result()
            except Exception as exc:  # the work catches its own errors: this is the engine's
                raise LostWorker(f"{type(exc).__name__}: {exc}") from None
            done_items += len(results)
            busy += busy_s
            on_results(results)
        fill()
