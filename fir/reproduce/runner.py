"""Run every experiment of the reproduction and write the report.

Each experiment is a module of :mod:`fir.reproduce` with a ``TITLE`` and a
function ``run(ctx) -> list[Claim]``; it draws its figures through
``ctx.figure_path`` and builds its rigs through ``ctx.rig``, whose camera films
each field once a process (:class:`fir.reproduce.film.Film`).  Each experiment
gets a :class:`Context` of its own, so none depends on another: the runner
runs them in this process one after another, or on several processes at once
(``jobs``), and merges their claims, figures and scenes in report order.  It
reports progress as each finishes, and writes ``results.json`` and
``report.md`` into the output folder, each through a temporary file so that a
failed run leaves no half-written report.

An experiment too long to leave to one process is split into parts: its module
also has ``parts(ctx)``, the keys of parts that depend only on the run's
settings, and ``part(ctx, key)``, which computes one; its ``run`` asks for each
through :meth:`Context.part`.  In one process ``run`` computes them itself; on
several, each part is a task of its own, and once all are back one more task
runs the experiment over them, handed to it by key.  So the blur claim's six
exposures and the capacity claim's bisections, FIR runs and lattices are spread
over the processes, and the files are the same whatever ``jobs`` is.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from vme_sim.costs import OPERATIONS, CostTable
from vme_sim.files import atomic_path
from vme_sim.video import FIELD_NS

from .context import Context
from .figsave import FIGURE_STYLE
from .film import Film
from .plans import plan_table
from .report import render_report

__all__ = ["EXPERIMENTS", "MAX_JOBS", "TIMING_KEYS", "default_jobs", "reproduce", "result_differences"]

EXPERIMENTS: tuple[str, ...] = (
    "budget",
    "cpu_costs",
    "spacing",
    "capacity",
    "matrices",
    "rotation",
    "chords", "hidden", "startpoint", "gait_rotation",   # 3.1, Fig. 3, 3.4, 3.6, Discussion
    "blur",
    "sync",
    "interference",
    "tracking",
    "figures_rig",
)
"""Experiment modules of :mod:`fir.reproduce`, in report order."""


def reproduce(out_dir: Path, costs: CostTable | None = None, quick: bool = False,
              seed: int = 1, say: Callable[[str], None] = lambda text: None,
              only: tuple[str, ...] | None = None, jobs: int = 1) -> dict[str, Any]:
    """Run the experiments and write ``report.md``, ``results.json`` and the figures.

    Parameters
    ----------
    out_dir : Path
        Output folder; created if missing.
    costs : CostTable, optional
        The host's cost table (default: the paper's figures and documented extras).
    quick : bool
        Smaller samples and traces.
    seed : int
        Seed of every random draw.
    say : callable
        Progress reporting, ``say(text)``: each experiment's title and what it said, as it
        finishes.
    only : tuple of str, optional
        Run only these experiment modules (for tests).
    jobs : int
        Processes that run experiments at the same time, 1 to :data:`MAX_JOBS` (1: all in
        this process).  Every experiment is independent of the others and the results are
        merged in report order, so the files written are the same whatever ``jobs`` is
        (but for ``experiment_seconds``: of a split experiment, the seconds of its parts
        and of its run over them added up, whichever processes ran them).

    Returns
    -------
    dict
        The content of ``results.json``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise ValueError(f"jobs must be a whole number 1..{MAX_JOBS}, got {jobs!r}")
    costs = costs if costs is not None else CostTable()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = EXPERIMENTS if only is None else tuple(only)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"only: unknown experiment {', '.join(unknown)}; known: "
                         f"{', '.join(EXPERIMENTS)}")
    settings = _Settings(costs, out_dir, quick, seed)
    done: dict[str, _Outcome] = {}

    def finished(outcome: _Outcome) -> None:
        done[outcome.name] = outcome
        say(f"[{len(done)}/{len(names)}] {outcome.title} ({outcome.seconds:.1f} s)")
        for line in outcome.said:
            say(line)

    jobs = min(jobs, len(names))
    if jobs == 1:
        film = Film()
        for name in names:
            finished(_experiment(settings, film, name))
    else:
        _in_parallel(settings, _start_order(names), jobs, finished)
    figures: dict[str, str] = {}
    scene: dict[str, Any] = {}
    claims: list[dict[str, Any]] = []
    for name in names:                         # report order, whatever order they finished in
        o = done[name]
        claims += o.claims
        figures.update(o.figures)
        scene.update(o.scene)
    results = {
        "format": "fir-rig-reproduction",
        "version": 1,
        "quick": quick,
        "seed": seed,
        "costs_ms": costs.as_ms(),
        "cost_entries": dict(OPERATIONS),
        "budget_ms": FIELD_NS / 1e6,
        "scene": scene,
        "plans": plan_table(costs),
        "claims": claims,
        "figures": figures,
        "experiment_seconds": {name: done[name].seconds for name in names},
        "software": {"python": platform.python_version(), "numpy": np.__version__},
    }
    with atomic_path(out_dir / "results.json") as tmp:
        tmp.write_text(json.dumps(results, indent=2, default=_json_default) + "\n")
    with atomic_path(out_dir / "report.md") as tmp:
        tmp.write_text(render_report(results))
    return results


MAX_JOBS = 64
"""Most processes :func:`reproduce` runs at once (there are fewer experiments than that)."""


def default_jobs() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity``), at most :data:`MAX_JOBS`."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                     # not on every system
        n = os.cpu_count() or 1
    return max(1, min(n, MAX_JOBS))


LONGEST_FIRST: tuple[str, ...] = ("blur", "capacity", "spacing", "rotation", "figures_rig",
                                  "sync", "chords", "matrices", "interference")
"""Experiments started first when several run at once, the longest first (as measured in
``experiment_seconds`` of a run on two processes), so that the short ones fill in around them
and the processes finish together (a split experiment's parts start in its place).  Only the
order in which they start: never the results."""


def _start_order(names: tuple[str, ...]) -> list[str]:
    first = [n for n in LONGEST_FIRST if n in names]
    return first + [n for n in names if n not in first]


@dataclass(frozen=True)
class _Settings:
    """What every experiment of one run is given (sent to each process)."""

    costs: CostTable
    out_dir: Path
    quick: bool
    seed: int


@dataclass(frozen=True)
class _Outcome:
    """One experiment's part of the results, in the JSON form that crosses processes."""

    name: str
    title: str
    claims: list
    figures: dict
    scene: dict
    seconds: float
    said: tuple


def _context(settings: _Settings, film: Film, said: list, parts: dict | None = None) -> Context:
    return Context(costs=settings.costs, out_dir=settings.out_dir, quick=settings.quick,
                   seed=settings.seed, say=said.append, film=film, parts=dict(parts or {}))


def _experiment(settings: _Settings, film: Film, name: str, parts: dict | None = None,
                part_seconds: float = 0.0, part_said: tuple = ()) -> _Outcome:
    """Run experiment ``name`` with its own :class:`Context` over the run's film, given the
    ``parts`` of it already computed (:meth:`Context.part`), which took ``part_seconds``."""
    import matplotlib

    module = importlib.import_module(f"fir.reproduce.{name}")
    said: list[str] = []
    ctx = _context(settings, film, said, parts)
    t0 = time.perf_counter()
    with matplotlib.rc_context(FIGURE_STYLE):
        claims = [c.to_json() for c in module.run(ctx)]
    seconds = round(time.perf_counter() - t0 + part_seconds, 2)
    return _Outcome(name, module.TITLE, claims, dict(ctx.figures), dict(ctx.scene), seconds,
                    tuple(said) + tuple(part_said))


def _part_keys(settings: _Settings, name: str) -> tuple[str, ...]:
    """The keys of experiment ``name``'s independent parts (none if it is not split)."""
    module = importlib.import_module(f"fir.reproduce.{name}")
    if not hasattr(module, "parts"):
        return ()
    return tuple(module.parts(_context(settings, Film(), [])))


def _part(settings: _Settings, film: Film, name: str, key: str) -> tuple[Any, float, tuple]:
    """Part ``key`` of experiment ``name``: its value, the seconds it took and what it said."""
    module = importlib.import_module(f"fir.reproduce.{name}")
    said: list[str] = []
    ctx = _context(settings, film, said)
    t0 = time.perf_counter()
    value = module.part(ctx, key)
    if ctx.figures or ctx.scene:
        raise RuntimeError(f"part {key!r} of {name} wrote a figure or a scene: only run() may")
    return value, time.perf_counter() - t0, tuple(said)


def _worker_setup(settings: _Settings) -> tuple[_Settings, Film]:
    """A process's state: the run's settings and its own film, shared by its experiments."""
    return settings, Film()


def _worker_run(state: tuple[_Settings, Film], chunk: list) -> tuple[list, float]:
    """Each ``(name, key, parts)`` of ``chunk``: part ``key`` of experiment ``name``, or (key
    None) the experiment given its ``parts`` computed so far."""
    settings, film = state
    t0 = time.perf_counter()
    out = []
    for name, key, parts in chunk:
        if key is None:
            out.append(_experiment(settings, film, name, *(parts or ({}, 0.0, ()))))
        else:
            out.append((name, key, _part(settings, film, name, key)))
    return out, time.perf_counter() - t0


def _in_parallel(settings: _Settings, order: list[str], jobs: int,
                 finished: Callable[[_Outcome], None]) -> None:
    """Run the experiments of ``order`` on ``jobs`` processes, one task at a time each; report
    each as it finishes.  An experiment split into parts (:meth:`Context.part`) is one task a
    part, and once every part is back, one more that runs it over them; its parts are handed
    to it by key, so its results do not depend on where or in what order they ran.

    Only ``jobs`` tasks are in flight at once, the rest wait here in ``order``; an
    experiment's run over its parts goes to the head of that queue as soon as its last part
    is back.  Queued behind everything else (as a pool's own queue would hold it) the longest
    experiment's last task -- its figures and claims -- would start only when all the others
    had, and run while the other processes stand idle.  An experiment's error is raised here,
    after the others are stopped; a worker process that dies is
    :class:`fir.sweep.engine.LostWorker`."""
    import collections
    import concurrent.futures as cf
    from concurrent.futures.process import BrokenProcessPool

    from fir.sweep.engine import LocalEngine, LostWorker

    keys = {name: _part_keys(settings, name) for name in order}
    got: dict[str, dict] = {name: {} for name in order}
    spent: dict[str, float] = {name: 0.0 for name in order}
    said: dict[str, dict] = {name: {} for name in order}
    queue = collections.deque(task for name in order
                              for task in ([(name, key, None) for key in keys[name]]
                                           or [(name, None, None)]))
    engine = LocalEngine(jobs, _worker_setup, settings)
    try:
        pending: set = set()
        while queue or pending:
            while queue and len(pending) < jobs:
                pending.add(engine.submit(_worker_run, [queue.popleft()]))
            done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                try:
                    items = fut.result()[0]
                except BrokenProcessPool as exc:   # a worker died (killed, or out of memory)
                    raise LostWorker(f"a worker process died ({exc})") from None
                for item in items:
                    if isinstance(item, _Outcome):
                        finished(item)
                        continue
                    name, key, (value, seconds, words) = item
                    got[name][key], said[name][key] = value, words
                    spent[name] += seconds
                    if len(got[name]) == len(keys[name]):
                        words = tuple(w for k in keys[name] for w in said[name][k])
                        queue.appendleft((name, None, (got[name], spent[name], words)))
    finally:
        engine.close()


TIMING_KEYS: tuple[str, ...] = ("experiment_seconds",)
"""Keys of ``results.json`` that hold wall-clock timings, different in every run."""


def result_differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Every difference between two ``results.json`` contents, :data:`TIMING_KEYS` aside.

    Exact: keys in the same order, values of the same type and equal, floats too.  Meant for
    two runs on one machine; across machines floats need not be equal.  Empty when they agree.
    """
    out: list[str] = []
    _diff({k: v for k, v in old.items() if k not in TIMING_KEYS},
          {k: v for k, v in new.items() if k not in TIMING_KEYS}, "results", out)
    return out


def _diff(a: Any, b: Any, path: str, out: list[str]) -> None:
    if type(a) is not type(b):
        out.append(f"{path}: {type(a).__name__} {a!r:.80} != {type(b).__name__} {b!r:.80}")
    elif isinstance(a, dict):
        if list(a) != list(b):
            out.append(f"{path}: keys {list(a)} != {list(b)}")
        for k in a:
            if k in b:
                _diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} items != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{path}[{i}]", out)
    elif a != b:
        out.append(f"{path}: {a!r:.80} != {b!r:.80}")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")
