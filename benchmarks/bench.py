#!/usr/bin/env python3
"""Speed benchmark of the emulated 1991 rig and of FIR, on one core, all in one run.

What it measures (every figure the median of ``--repeat`` repetitions; the
methods of one section are timed in turn within each repetition, so that a
slow patch of a noisy machine hits all of them, and a ratio between two
methods is the median of their ratios within each repetition):

1. FIR analysis alone: the six-marker gait trace is digitised once through
   the real camera and Digimax-7 and the stored fields are kept; then only
   the analysis is timed -- ``FirProgram("gait6")`` through the emulated
   host's port (:class:`vme_sim.host.HostPort`, with its cost table and
   clock, over a Framestore-7 holding those fields), and on
   :class:`fir.ArrayPort` for reference.
2. The full pipeline: ``vme_sim.rig.Rig(TraceScene(trace))`` running
   ``FirProgram("gait6")`` (scene -> camera -> Digimax -> the two memories
   -> FIR), in fields a second and as a multiple of real time (50 fields a
   second); the synthetic ``GaitScene`` too.
3. What a modern user would do on the same stored fields:
   ``scipy.ndimage.label`` + ``center_of_mass``, OpenCV's
   ``connectedComponentsWithStats`` and ``findContours`` + ``moments``
   (optional libraries, see ``benchmarks/requirements.txt``; a method whose
   library is missing is skipped and the output says so), each with its
   centre error against the truth next to FIR's.
4. Peak memory of a long run (90,000 fields, 30 minutes of video;
   ``--long-fields`` shortens it) against a short one (1,000 fields), each in
   a fresh subprocess, with ``--log`` to a temporary file, on the synthetic
   gait scene.  The child's own peak is ``VmHWM`` from ``/proc/self/status``
   (``ru_maxrss`` is reported too, but on Linux it carries the parent's size
   over ``fork`` and ``execve``).
5. How the cost grows with the number of markers (prefixes of gait6) and
   with the marker size (gait scenes with a smaller or larger marker and
   gait6 scaled to match).

Run ``python benchmarks/bench.py --help``; ``--quick`` for a smoke run,
``--json`` for one JSON object.  See ``benchmarks/README.md`` and
``docs/performance.md``.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import gc
import io
import json
import math
import os
import platform
import pstats
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import replace
from pathlib import Path

from machine import cpu_model

# every library on one thread, set before any of them is imported (recorded in the output)
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
for _var in THREAD_VARS:
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
try:
    import vme_sim  # noqa: F401
except ImportError:  # not installed: run from the source tree
    sys.path.insert(0, str(ROOT))

import numpy as np

from vme_sim.costs import CostTable
from vme_sim.replay import replay
from vme_sim.rig import Rig, RunSummary
from vme_sim.scene.gait import GaitParams, GaitScene
from vme_sim.scene.trace import TraceScene
from vme_sim.video import FIELDS_PER_S, FIELD_NS

from fir import burst
from fir.batch import run_batch
from fir.plan import load_plan, parse_plan
from fir.port import ArrayPort
from fir.program import FirProgram

DEFAULT_TRACE = ROOT / "traces" / "gait_seed0.npz"
FULL_LONG_FIELDS = 90_000            # 30 minutes of video at 50 fields a second
PIPELINE_TARGET_FPS = 5_000          # 100 x real time
FIR_RATIO_TARGET = 2.0               # FIR at least twice as fast as findContours + moments
BATCH_TARGET_FPS = 200_000           # the batch path on a stored trace
NOISE_LEVELS = (0.0, 0.001, 0.01, 0.03)   # salt noise: the share of pixels turned white
SIZE_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
QUICK_SIZE_FACTORS = (0.5, 1.0, 2.0)
FLAT_TOLERANCE = 0.05                # memory is "flat" if the long run peaks within 5 % ...
FLAT_TOLERANCE_MB = 5.0              # ... or 5 MB of the short one, whichever is larger
MIN_TIMING_S = 0.25                  # sections 1-3: each timing lasts at least this long
QUICK_MIN_TIMING_S = 0.1             # ... in a --quick run
_EIGHT = np.ones((3, 3), bool)       # 8-connectivity, as OpenCV uses


# ----------------------------------------------------------------------------------------------
# machine
# ----------------------------------------------------------------------------------------------

def _cpu_busy() -> dict[int, tuple[int, int]]:
    """``{cpu: (busy, total)}`` jiffies from /proc/stat (empty where there is none)."""
    out = {}
    try:
        for line in Path("/proc/stat").read_text().splitlines():
            if line.startswith("cpu") and line[3:4].isdigit():
                name, *vals = line.split()
                v = [int(x) for x in vals]
                idle = v[3] + (v[4] if len(v) > 4 else 0)
                out[int(name[3:])] = (sum(v) - idle, sum(v))
    except (OSError, ValueError):
        pass
    return out


def idlest_cpu(allowed: list[int], seconds: float = 0.3) -> tuple[int, dict]:
    """The allowed CPU least busy over ``seconds``, and every allowed CPU's busy share."""
    a = _cpu_busy()
    time.sleep(seconds)
    b = _cpu_busy()
    share = {}
    for cpu in allowed:
        if cpu in a and cpu in b and b[cpu][1] > a[cpu][1]:
            share[cpu] = (b[cpu][0] - a[cpu][0]) / (b[cpu][1] - a[cpu][1])
    if not share:
        return allowed[0], {}
    return min(share, key=lambda c: (share[c], c)), share


def pin_one_core(cpu: int | None = None) -> dict:
    """Pin this process (and its children) to one CPU: ``cpu``, or the idlest allowed one."""
    if not hasattr(os, "sched_setaffinity"):
        return {"pinned": False, "cpu": None, "why": "os.sched_setaffinity not available"}
    allowed = sorted(os.sched_getaffinity(0))
    busy: dict = {}
    if cpu is None:
        cpu, busy = idlest_cpu(allowed)
        how = "the idlest allowed CPU"
    elif cpu not in allowed:
        return {"pinned": False, "cpu": None,
                "why": f"--cpu {cpu} is not one of the allowed CPUs {allowed}"}
    else:
        how = "--cpu"
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        return {"pinned": False, "cpu": None, "why": f"sched_setaffinity failed: {exc}"}
    return {"pinned": True, "cpu": cpu, "chosen_as": how, "cpus_allowed_before": len(allowed),
            "busy_share_before": {str(k): round(v, 3) for k, v in busy.items()}}


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.rstrip("\n") if out.returncode == 0 else None


_SIMD_LEVELS = ("avx512f", "avx2", "avx", "sse4_2", "sse2", "asimd", "neon")


def simd_level() -> dict:
    """The widest SIMD extension the CPU reports, and numpy's view of the same."""
    flags: set = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                flags = set(line.split(":", 1)[1].split())
                break
    except OSError:
        pass
    level = next((f for f in _SIMD_LEVELS if f in flags), None)
    out = {"level": level.upper() if level else None,
           "cpu_flags": [f for f in _SIMD_LEVELS if f in flags]}
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
        out["numpy_features"] = sorted(k for k, v in feats.items() if v)
    except ImportError:
        pass
    return out


def thread_counts() -> dict:
    """Every library's thread count as the benchmark runs (all asked to use one)."""
    out = {var: os.environ.get(var) for var in THREAD_VARS}
    try:
        import cv2
        out["opencv"] = cv2.getNumThreads()
    except ImportError:
        out["opencv"] = None
    try:
        import numba
        out["numba"] = numba.get_num_threads()
    except ImportError:
        out["numba"] = None
    try:
        from threadpoolctl import threadpool_info
        out["blas"] = [{"api": t.get("internal_api"), "threads": t.get("num_threads")}
                       for t in threadpool_info()]
    except ImportError:
        out["blas"] = "threadpoolctl not installed; OMP/OPENBLAS/MKL_NUM_THREADS as above"
    return out


def _cpu_with_children() -> float:
    """CPU seconds of this process and of the child processes it has waited for (the memory
    runs): the parent's own CPU time alone falls while it waits for them, which made every
    run with the memory section look contended."""
    own = time.process_time()
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + kids.ru_utime + kids.ru_stime


def load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def machine_info() -> dict:
    """CPU, SIMD level, cores, load, Python and library versions, and the commit measured."""
    info = {"cpu_model": cpu_model(), "simd": simd_level(), "cores": os.cpu_count(),
            "load_average_start": load_average(), "python": platform.python_version(),
            "platform": platform.platform(), "numpy": np.__version__,
            "scipy": None, "opencv": None, "numba": None, "llvm_cpu": None}
    try:
        import numba
        import llvmlite.binding as llvm
        info["numba"] = numba.__version__
        info["llvm_cpu"] = llvm.get_host_cpu_name()
    except ImportError:
        pass
    info["compiled_path"] = burst.compiled_available()
    try:
        import scipy
        info["scipy"] = scipy.__version__
    except ImportError:
        pass
    try:
        import cv2
        info["opencv"] = cv2.__version__
    except ImportError:
        pass
    import fir
    info["commit"] = _git("rev-parse", "HEAD")
    lib = Path(vme_sim.__file__).resolve().parents[1]
    info["library_from"] = str(lib)
    info["library_modified"] = None
    info["library_tree_clean"] = None
    if lib == ROOT and Path(fir.__file__).resolve().parents[1] == ROOT:
        status = _git("status", "--porcelain", "--", "vme_sim", "fir")
        if status is not None:
            info["library_modified"] = [ln[3:] for ln in status.splitlines()]
            info["library_tree_clean"] = status == ""
    return info


# ----------------------------------------------------------------------------------------------
# timing
# ----------------------------------------------------------------------------------------------

CPU_SECONDS: dict[str, list[float]] = {}
"""The process CPU time of every timing :func:`interleaved` made, by method (last call's)."""


def interleaved(methods: dict, repeat: int, min_seconds: float = 0.0) -> tuple[dict, dict]:
    """Time each callable ``repeat`` times, in turn within each repetition, after one warm-up.

    With ``min_seconds``, a method whose warm-up call took less is called
    several times in a row within each repetition (as many as make up about
    ``min_seconds``) and the time of one call is their mean: a timing of a few
    milliseconds is at the mercy of one busy moment of the machine.

    Returns ``(seconds, outputs)``: the list of wall times (s) of one call of
    each method, one per repetition, and the output of its last call.  The
    process CPU time of the same calls goes to :data:`CPU_SECONDS` (on a
    shared machine it leaves out the time other work had the CPU; wall time
    is what a user waits).

    Every timing starts after a garbage collection of what the timings before it left.  The
    objects alive before the first one (the libraries', this script's, the fields) are frozen
    out of the collector meanwhile (``gc.freeze``): they are not garbage, and rescanning
    them -- numba alone brings over 100,000 -- made each collection take about 60 ms, most
    of a quick run.  The collections the timed code itself triggers skip them too, for every
    method alike.
    """
    outputs, calls = {}, {}
    gc.collect()
    gc.freeze()
    try:
        for name, fn in methods.items():                            # warm-up
            t0 = time.perf_counter_ns()
            outputs[name] = fn()
            took = (time.perf_counter_ns() - t0) / 1e9
            calls[name] = max(1, math.ceil(min_seconds / took)) if took > 0 else 1
        seconds: dict[str, list[float]] = {name: [] for name in methods}
        cpu: dict[str, list[float]] = {name: [] for name in methods}
        for _ in range(repeat):
            for name, fn in methods.items():
                gc.collect()
                c0 = time.process_time_ns()
                t0 = time.perf_counter_ns()
                for _ in range(calls[name]):
                    outputs[name] = fn()
                seconds[name].append((time.perf_counter_ns() - t0) / 1e9 / calls[name])
                cpu[name].append((time.process_time_ns() - c0) / 1e9 / calls[name])
    finally:
        gc.unfreeze()
    CPU_SECONDS.clear()
    CPU_SECONDS.update(cpu)
    return seconds, outputs


def paired_ratio(other: list[float], fir: list[float]) -> float:
    """FIR's speed over another method's: the median over repetitions of their time ratio.

    Each repetition times the methods one after the other, so a ratio taken within one
    repetition sees the machine in one state; its median holds better on a busy machine
    than the ratio of the two medians (which may come from different repetitions).
    """
    return statistics.median(o / f for o, f in zip(other, fir))


def rate(times: list[float], n: int) -> dict:
    """Fields a second: the median, and the slowest and fastest repetition."""
    return {"median": n / statistics.median(times), "min": n / max(times), "max": n / min(times)}


# ----------------------------------------------------------------------------------------------
# stored fields and the ways of analysing them
# ----------------------------------------------------------------------------------------------

def digitise(scene, n: int, seed: int = 0) -> tuple[list[np.ndarray], list[dict]]:
    """Fields 0..n-1 of ``scene`` through the rig's camera and Digimax, as stored, and their truth.

    These are exactly the arrays ``Rig.run`` writes into the Framestore-7
    (``Rig.render``); the truth is the camera's (field coordinates, averaged
    over the exposure).
    """
    rig = Rig(scene, seed=seed)
    fields, truths = [], []
    for k in range(n):
        a = rig.camera.render(scene, k, seed)
        f = rig.digimax.digitise(a)
        f.setflags(write=False)
        fields.append(f)
        truths.append(a.truth)
    return fields, truths


def replay_host(program, fields, costs: CostTable, overrun: str = "abandon"):
    """Run ``program`` on stored fields through the emulated host's port, field by field.

    :func:`vme_sim.replay.replay` without the batch: field ``k`` is written into
    memory ``k % 2`` of a Framestore-7 and analysed from the start of field
    ``k + 1`` to its deadline at the start of field ``k + 2``, through
    :class:`vme_sim.host.HostPort` with the cost table and one clock, exactly
    as the rig does -- without the camera and the digitiser.
    """
    return replay(fields, program, costs, overrun, batch=False)


def replay_batch(program, stack, costs: CostTable, overrun: str = "abandon"):
    """The same replay charged from the program's batch (``replay(..., batch=True)``)."""
    return replay(stack, program, costs, overrun, batch=True)


def replay_array(program, fields) -> list:
    """Run ``program`` on stored fields through :class:`fir.ArrayPort` (nothing charged)."""
    return [program(ArrayPort(f), None) for f in fields]


_GRID: dict = {}


def _grid(shape) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every pixel, flat (float64), made once per shape."""
    g = _GRID.get(shape)
    if g is None:
        rr, cc = np.indices(shape)
        g = _GRID[shape] = (rr.ravel().astype(float), cc.ravel().astype(float))
    return g


def ndimage_centres(field: np.ndarray) -> list:
    """Centroids of the 8-connected white blobs: scipy.ndimage.label + np.bincount.

    ``bincount`` over the labels gives each blob's pixel count and row and
    column sums in three passes (a binary field: the centre of gravity is the
    centroid); about 3 times faster than ``ndimage.center_of_mass``.
    """
    from scipy import ndimage
    labels, n = ndimage.label(field, _EIGHT)
    if n == 0:
        return []
    flat = labels.ravel()
    rr, cc = _grid(field.shape)
    count = np.bincount(flat, minlength=n + 1)[1:]
    rows = np.bincount(flat, weights=rr, minlength=n + 1)[1:] / count
    cols = np.bincount(flat, weights=cc, minlength=n + 1)[1:] / count
    return list(zip(rows.tolist(), cols.tolist()))


def ccstats_centres(field: np.ndarray) -> list:
    """Centroids of the 8-connected white blobs: cv2.connectedComponentsWithStats, CCL_GRANA.

    Spaghetti/Grana labelling (``connectedComponentsWithStatsWithAlgorithm``),
    the fastest of OpenCV's single-thread algorithms; the default (``CCL_DEFAULT``)
    is about 3 times slower on these fields.
    """
    import cv2
    _, _, _, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
        field, 8, cv2.CV_32S, cv2.CCL_GRANA)
    return [(float(y), float(x)) for x, y in centroids[1:]]    # label 0 is the background


def contour_centres(field: np.ndarray) -> list:
    """Centres of the outer contours: cv2.findContours + cv2.moments (polygon moments)."""
    import cv2
    contours, _ = cv2.findContours(field, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = []
    for c in contours:
        m = cv2.moments(c)
        if m["m00"]:
            out.append((m["m01"] / m["m00"], m["m10"] / m["m00"]))
        else:                                     # a one-pixel-wide blob has no area
            p = c.reshape(-1, 2).mean(axis=0)
            out.append((float(p[1]), float(p[0])))
    return out


_OPEN = np.ones((3, 3), np.uint8)


def opened_contour_centres(field: np.ndarray) -> list:
    """findContours + moments after a 3 x 3 morphological opening (which removes salt noise)."""
    import cv2
    return contour_centres(cv2.morphologyEx(field, cv2.MORPH_OPEN, _OPEN))


MODERN = {
    "ndimage": ("scipy", "scipy.ndimage.label + bincount", ndimage_centres),
    "ccstats": ("cv2", "cv2.connectedComponentsWithStats GRANA", ccstats_centres),
    "findcontours": ("cv2", "cv2.findContours + cv2.moments", contour_centres),
}


def available(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


# ----------------------------------------------------------------------------------------------
# accuracy
# ----------------------------------------------------------------------------------------------

def nearest_first(found, truth, tolerance: float) -> list[float]:
    """Match found centres to true ones, closest pair first; the errors of pairs within tolerance."""
    if not found or not truth:
        return []
    f = np.asarray(found, float).reshape(-1, 2)
    t = np.asarray(truth, float).reshape(-1, 2)
    d = np.hypot(f[:, None, 0] - t[None, :, 0], f[:, None, 1] - t[None, :, 1])
    errs = []
    for _ in range(min(len(f), len(t))):
        i, j = np.unravel_index(int(d.argmin()), d.shape)
        if d[i, j] > tolerance:
            break
        errs.append(float(d[i, j]))
        d[i, :] = np.inf
        d[:, j] = np.inf
    return errs


def score(found_per_field, truths, tolerance: float) -> dict:
    """Error of found centres against the truth over all fields, matched nearest first.

    Errors are in (field line, pixel) units as in :mod:`fir.accuracy`;
    ``found_rate`` is matched / visible true markers, ``spurious_per_field``
    the found centres left unmatched.
    """
    errs, visible, found = [], 0, 0
    for centres, truth in zip(found_per_field, truths):
        t = [v for v in truth.values() if v is not None]
        visible += len(t)
        found += len(centres)
        errs += nearest_first(list(centres), t, tolerance)
    e = np.asarray(errs)
    n = len(found_per_field)
    return {"found_rate": len(e) / visible if visible else None,
            "error_rms": float(np.sqrt((e ** 2).mean())) if len(e) else None,
            "error_median": float(np.median(e)) if len(e) else None,
            "error_max": float(e.max()) if len(e) else None,
            "spurious_per_field": (found - len(e)) / n if n else 0.0}


def fir_found(result: dict) -> list:
    return [c for c in (result.get("centres") or {}).values() if c is not None]


def fir_named(results, truths, tolerance: float) -> dict:
    """FIR's own error: each named centre against the true centre of that marker."""
    errs, visible, wrong = [], 0, 0
    for res, truth in zip(results, truths):
        centres = res.get("centres") or {}
        for name, t in truth.items():
            if t is None:
                continue
            visible += 1
            got = centres.get(name)
            if got is None:
                continue
            e = math.hypot(got[0] - t[0], got[1] - t[1])
            if e <= tolerance:
                errs.append(e)
            else:
                wrong += 1
    e = np.asarray(errs)
    return {"found_rate": len(e) / visible if visible else None,
            "error_rms": float(np.sqrt((e ** 2).mean())) if len(e) else None,
            "error_max": float(e.max()) if len(e) else None,
            "wrong_marker_rate": wrong / visible if visible else None}


# ----------------------------------------------------------------------------------------------
# the sections
# ----------------------------------------------------------------------------------------------

def section_analysis(fields, truths, plan, repeat: int, costs: CostTable) -> dict:
    """Sections 1 and 3: FIR on the host port (field by field and as a batch), on ArrayPort,
    and the modern methods."""
    n = len(fields)
    stack = np.stack(fields)
    methods = {
        "fir": lambda: replay_host(FirProgram(plan), fields, costs),
        "fir_batch": lambda: replay_batch(FirProgram(plan), stack, costs),
        "fir_batch_plain": lambda: run_batch(stack, plan),
        "fir_arrayport": lambda: replay_array(FirProgram(plan), fields),
    }
    skipped = {}
    for key, (module, label, fn) in MODERN.items():
        if available(module):
            methods[key] = (lambda fn=fn: [fn(f) for f in fields])
        else:
            skipped[key] = f"{label}: skipped, {module} is not installed " \
                           f"(pip install -r benchmarks/requirements.txt)"
    seconds, outputs = interleaved(methods, repeat, min_seconds=MIN_TIMING_S)
    cpu = dict(CPU_SECONDS)
    tol = plan.marker_diameter / 2
    host = outputs["fir"]
    results = list(host.results)
    acc = {"fir": score([fir_found(r) for r in results], truths, tol),
           "fir_named": fir_named(results, truths, tol),
           "fir_arrayport": score([fir_found(r) for r in outputs["fir_arrayport"]], truths, tol)}
    for key in MODERN:
        if key in outputs:
            acc[key] = score(outputs[key], truths, tol)
    same = all(a.get("centres") == b.get("centres") for a, b in zip(results, outputs["fir_arrayport"]))
    bat = outputs["fir_batch"]
    batch_same = (list(bat.results) == results and all(
        (getattr(bat, k) == getattr(host, k)).all()
        for k in ("start_ns", "elapsed_ns", "probes", "reads", "torn_reads", "deadline_hit")))
    return {"fields": n, "rates": {k: rate(v, n) for k, v in seconds.items()},
            "paired": {k: paired_ratio(seconds[k], seconds["fir"]) for k in seconds},
            "rates_cpu": {k: rate(v, n) for k, v in cpu.items()},
            "paired_cpu": {k: paired_ratio(cpu[k], cpu["fir"]) for k in cpu},
            "accuracy": acc, "tolerance": tol, "skipped": skipped,
            "arrayport_same_centres": same,
            "batch_same_as_field_by_field": batch_same,
            "batch_fields_charged_from_counts": int(bat.batched.sum()),
            "probes_per_field_mean": float(host.probes.mean()),
            "virtual_ms_per_field_mean": float(host.elapsed_ns.mean()) / 1e6,
            "host_results": results}


def section_noise(fields, truths, plan, repeat: int, costs: CostTable, levels, say) -> dict:
    """FIR against findContours on the stored fields with salt noise (a share of pixels white).

    FIR reads the same few hundred pixels whatever the rest of the field holds;
    findContours traces every speck, and after a 3 x 3 opening (which removes
    specks smaller than 3 x 3, and costs a pass of its own) the markers alone.
    """
    rng = np.random.default_rng(0)
    tol = plan.marker_diameter / 2
    cv = available("cv2")
    out = []
    for level in levels:
        say(f"  salt noise {level:.1%} ...")
        noisy = []
        for f in fields:
            g = f.copy()
            g[rng.random(g.shape) < level] = 255
            g.setflags(write=False)
            noisy.append(g)
        stack = np.stack(noisy)
        methods = {"fir": lambda: replay_host(FirProgram(plan), noisy, costs),
                   "fir_batch": lambda: replay_batch(FirProgram(plan), stack, costs)}
        if cv:
            methods["findcontours"] = lambda: [contour_centres(f) for f in noisy]
            methods["findcontours_opened"] = lambda: [opened_contour_centres(f) for f in noisy]
        seconds, outputs = interleaved(methods, repeat, min_seconds=MIN_TIMING_S / 2)
        n = len(noisy)
        row = {"salt": level, "rates": {k: rate(v, n)["median"] for k, v in seconds.items()},
               "ratio_fir_vs": {k: paired_ratio(seconds[k], seconds["fir"]) for k in seconds},
               "found": {"fir": score([fir_found(r) for r in outputs["fir"].results], truths,
                                      tol)["found_rate"]},
               "spurious_per_field": {},
               "probes_per_field": float(outputs["fir"].probes.mean())}
        for k in ("findcontours", "findcontours_opened"):
            if k in outputs:
                sc = score(outputs[k], truths, tol)
                row["found"][k] = sc["found_rate"]
                row["spurious_per_field"][k] = sc["spurious_per_field"]
        out.append(row)
    return {"fields": len(fields), "levels": out, "findcontours": cv}


def section_pipeline(trace_scene, n_trace: int, n_gait: int, repeat: int, plan, costs) -> dict:
    """Section 2: the whole rig on the trace and on the synthetic gait scene."""
    gait = GaitScene(seed=0)
    last: dict = {}

    def run(scene, n, key):
        rig = Rig(scene, costs=costs)
        last[key] = [rec.result for rec in rig.run(FirProgram(plan), n)]
        return n

    seconds, _ = interleaved({"trace": lambda: run(trace_scene, n_trace, "trace"),
                              "gait": lambda: run(gait, n_gait, "gait")}, repeat,
                             min_seconds=MIN_TIMING_S)
    cpu = dict(CPU_SECONDS)
    return {"fields_trace": n_trace, "fields_gait": n_gait,
            "rates": {"trace": rate(seconds["trace"], n_trace),
                      "gait": rate(seconds["gait"], n_gait)},
            "rates_cpu": {"trace": rate(cpu["trace"], n_trace), "gait": rate(cpu["gait"], n_gait)},
            "trace_results": last["trace"]}


def memory_child(n: int, log: str) -> None:
    """In a fresh process: run the rig on the gait scene with a log; print one JSON line."""
    scene = GaitScene(seed=0)
    rig = Rig(scene)
    summary = RunSummary(rig.costs)
    t0 = time.perf_counter()
    for rec in rig.run(FirProgram("gait6"), n, log=log):
        summary.add(rec)
    dt = time.perf_counter() - t0
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ru_mb = maxrss / 2 ** 20 if sys.platform == "darwin" else maxrss / 1024   # bytes vs KiB
    hwm = _vm_hwm_mb()
    s = summary.to_json()
    print(json.dumps({"fields": n, "peak_rss_mb": hwm if hwm is not None else ru_mb,
                      "peak_rss_source": "VmHWM" if hwm is not None else "ru_maxrss",
                      "ru_maxrss_mb": ru_mb, "seconds": dt, "fields_per_s": n / dt,
                      "log_mb": os.path.getsize(log) / 2 ** 20, "overruns": s["overruns"],
                      "errors": s["errors"]}))


def _vm_hwm_mb() -> float | None:
    """This process's own peak RSS (Linux ``VmHWM``), or None where /proc has no such line.

    On Linux ``getrusage(RUSAGE_SELF).ru_maxrss`` is not the child's own peak:
    the high-water mark survives ``fork`` and ``execve``, so a child started
    by this (large) benchmark process reports at least the parent's resident
    size at the fork.  ``VmHWM`` belongs to the memory map made by ``execve``
    and so measures the child alone.  Both are reported.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def run_memory_child(n: int, tmp: str, say) -> dict:
    log = os.path.join(tmp, f"run-{n}.jsonl")
    say(f"  memory run of {n} fields in a fresh process ...")
    p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--memory-child", str(n),
                        "--log", log], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"memory run of {n} fields failed: {p.stderr.strip().splitlines()[-1:]}")
    with contextlib.suppress(OSError):
        os.unlink(log)
    return json.loads(p.stdout.strip().splitlines()[-1])


def section_memory(short: int, long: int, say) -> dict:
    """Section 4: peak RSS of a short and a long run, each in its own process."""
    with tempfile.TemporaryDirectory(prefix="fir-bench-") as tmp:
        s = run_memory_child(short, tmp, say)
        lg = run_memory_child(long, tmp, say)
    growth = lg["peak_rss_mb"] - s["peak_rss_mb"]
    allowed = max(FLAT_TOLERANCE * s["peak_rss_mb"], FLAT_TOLERANCE_MB)
    return {"short": s, "long": lg, "growth_mb": growth, "flat_allowed_mb": allowed,
            "flat": growth <= allowed, "shortened": long < FULL_LONG_FIELDS,
            "growth_kb_per_1000_fields": growth * 1024 / max(long - short, 1) * 1000}


def prefix_plans(plan):
    """gait6 cut after each matrix: (markers, plan) for 1, 2, 3, 4 and 6 markers."""
    return [(len(sub.markers), sub) for sub in
            (replace(plan, name=f"{plan.name}[:{m}]", matrices=plan.matrices[:m])
             for m in range(1, len(plan.matrices) + 1))]


def scaled_plan(factor: float):
    """gait6 for markers ``factor`` times the paper's size, on the same framing.

    The marker diameter is scaled, and with it the lattice spacing and the
    exclusion areas (both in diameters); the matrices keep their extent in
    field lines and pixels (the markers move as far as before), and the rows
    a triangle skips at its apex, counted in lattice rows, are recounted so
    that no more field lines are skipped than before.  Raises ValueError when
    a matrix then holds no lattice point (a coarse lattice in a narrow
    triangle).
    """
    base = load_plan("gait6")
    old_step = base.matrices[0].lattice.row_step
    data = tomllib.loads(_plan_text("gait6"))
    data["name"] = f"gait6x{factor:g}"
    data["marker_diameter"] = data["marker_diameter"] * factor
    skips = [m.pop("skip_rows", None) for m in data["matrix"]]
    new_step = parse_plan(data, source="<probe>").matrices[0].lattice.row_step
    for m, k in zip(data["matrix"], skips):
        if k is not None:
            m["skip_rows"] = int(k * old_step // new_step)
    return parse_plan(data, source=f"<gait6 scaled by {factor:g}>")


def _plan_text(name: str) -> str:
    import fir.plan
    return (Path(fir.plan.__file__).resolve().parent / "plans" / f"{name}.toml").read_text()


SYSTEMATIC_FRACTION = 0.5
"""Part of the picture the systematic scan covers in section 5 (the paper's "half of the picture")."""
SYSTEMATIC_SIZE_MARKERS = 3
"""Markers of the systematic scan in the marker-size family (the paper's three)."""


class _Point:
    """One point of a scaling family: what is filmed, the program, the stored fields."""

    def __init__(self, key: dict, scene, make_program, names, tolerance: float, n: int,
                 overrun: str) -> None:
        self.key, self.scene, self.make_program = key, scene, make_program
        self.names, self.tolerance, self.overrun = tuple(names), tolerance, overrun
        self.fields, truths = digitise(scene, n)
        self.truths = [{k: v for k, v in t.items() if k in self.names} for t in truths]


def _systematic_point(n_markers: int, factor: float, n: int, fields: int) -> _Point:
    """``n_markers`` CellMarkers of ``factor`` x the paper's size in half the picture, scanned
    systematically on a square lattice at d/2 (the paper's baseline, section 4)."""
    from fir.reproduce.capacity import MARKER_FRACTION, CellMarkers, region_for

    from vme_sim.video import PICTURE_HEIGHT_LINES

    region = region_for(SYSTEMATIC_FRACTION)
    d_frame = PICTURE_HEIGHT_LINES / MARKER_FRACTION * factor
    scene = CellMarkers(n_markers, region, seed=0, diameter_frame=d_frame)
    names = [f"m{i}" for i in range(n_markers)]
    plan = parse_plan({
        "name": f"systematic-{n_markers}x{factor:g}", "marker_diameter": d_frame / 2,
        "defaults": {"lattice": "square", "spacing": 0.5, "order": "raster"},
        "matrix": [{"markers": names, "shape": "rectangle", "height": 20, "width": 20,
                    "anchor": "fixed", "offset": [128, 192]}]}, source="<systematic>")
    key = {"markers": n_markers, "factor": factor, "diameter_field_lines": d_frame / 2,
           "fits": bool(scene.fits)}
    return _Point(key, scene, lambda: FirProgram(plan, strategy="systematic", region=region),
                  names, d_frame / 4, fields, "late")


def _gait_point(plan, key: dict, scene, fields, truths, overrun: str) -> _Point:
    pt = _Point.__new__(_Point)
    pt.key, pt.scene, pt.make_program = key, scene, (lambda: FirProgram(plan))
    pt.names, pt.tolerance, pt.overrun = plan.markers, plan.marker_diameter / 2, overrun
    pt.fields = fields
    pt.truths = [{k: v for k, v in t.items() if k in pt.names} for t in truths]
    return pt


def measure_family(points: list[_Point], repeat: int, costs) -> list[dict]:
    """Analysis (stored fields, host port), findContours on the same fields, and pipeline (the
    rig) fields a second of each point.

    The analysis runs in each point's overrun mode; the pipeline in the rig's
    default, ``"abandon"``.
    """
    methods = {}
    cv = available("cv2")
    for i, pt in enumerate(points):
        n = len(pt.fields)
        methods[f"a{i}"] = (lambda pt=pt: replay_host(pt.make_program(), pt.fields, costs,
                                                      pt.overrun))
        if cv:
            methods[f"c{i}"] = (lambda pt=pt: [contour_centres(f) for f in pt.fields])
        methods[f"p{i}"] = (lambda pt=pt, n=n: sum(1 for _ in Rig(pt.scene, costs=costs)
                                                   .run(pt.make_program(), n)))
    seconds, outputs = interleaved(methods, repeat)
    out = []
    for i, pt in enumerate(points):
        n = len(pt.fields)
        res = outputs[f"a{i}"]
        used = res.elapsed_ns
        row = dict(pt.key)
        row.update({
            "analysis_fields_per_s": rate(seconds[f"a{i}"], n)["median"],
            "findcontours_fields_per_s": rate(seconds[f"c{i}"], n)["median"] if cv else None,
            "ratio_fir_vs_findcontours": paired_ratio(seconds[f"c{i}"], seconds[f"a{i}"])
            if cv else None,
            "pipeline_fields_per_s": rate(seconds[f"p{i}"], n)["median"],
            "analysis_overrun_mode": pt.overrun,
            "probes_per_field": float(res.probes.mean()),
            "reads_per_field": float(res.reads.mean()),
            "virtual_ms_per_field": float(used.mean()) / 1e6,
            "fields_over_budget": int((used > FIELD_NS).sum()),
            "accuracy": score([fir_found(r) for r in res.results], pt.truths, pt.tolerance)})
        out.append(row)
    return out


def section_scaling(trace_fields, trace_truths, trace_scene, plan, n: int, repeat: int,
                    factors, costs, say) -> dict:
    """Section 5: fields a second against the number of markers and against the marker size.

    Markers: the prefixes of gait6 on the stored trace fields (analysis in
    the rig's mode, ``"abandon"``), and the systematic scan of 1..6 markers
    in half the picture.  Size: gait scenes whose marker is ``factor`` times
    the paper's, with gait6 scaled to match (:func:`scaled_plan`), and the
    systematic scan of three markers of each size.  The size points and the
    systematic scan are analysed in mode ``"late"`` so that the whole search
    is done and its cost shows, even where it would not fit 20 ms.
    """
    fields, truths = trace_fields[:n], trace_truths[:n]
    n = len(fields)
    say("  markers: gait6 prefixes and the systematic scan ...")
    pts = [_gait_point(p, {"markers": m, "plan": p.name}, trace_scene, fields, truths, "abandon")
           for m, p in prefix_plans(plan)]
    markers_gait = measure_family(pts, repeat, costs)
    pts = [_systematic_point(m, 1.0, m, n) for m in range(1, 7)]
    markers_sys = measure_family(pts, repeat, costs)

    base = GaitScene(seed=0)
    h0, d0 = base.picture_height_m, base.marker_diameter_m
    unscaled, pts = {}, []
    for f in factors:
        try:
            p = scaled_plan(f)
        except ValueError as exc:
            unscaled[f"{f:g}"] = str(exc)
            continue
        say(f"  marker size x{f:g}: digitising {n} fields ...")
        scene = GaitScene(GaitParams(picture_height_m=h0, marker_diameter_m=d0 * f), seed=0)
        key = {"factor": f, "plan": p.name, "diameter_field_lines": p.marker_diameter}
        pts.append(_gait_point(p, key, scene, *digitise(scene, n), "late"))
    sizes_gait = measure_family(pts, repeat, costs)
    say("  marker size: the systematic scan ...")
    pts = [_systematic_point(SYSTEMATIC_SIZE_MARKERS, f, SYSTEMATIC_SIZE_MARKERS, n)
           for f in factors]
    sizes_sys = measure_family(pts, repeat, costs)
    return {"fields": n, "markers_gait": markers_gait, "markers_systematic": markers_sys,
            "sizes_gait": sizes_gait, "sizes_systematic": sizes_sys,
            "sizes_not_scaled": unscaled, "systematic_fraction": SYSTEMATIC_FRACTION}


_COMPILE_CHILD = """
import json, time
t0 = time.perf_counter()
from fir import burst
from fir.plan import load_plan
from fir.search import _ctx
t1 = time.perf_counter()
plan = load_plan("gait6")
lay = burst.compiled(plan, _ctx(plan), 384)
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_use_s": t2 - t1,
                  "kernel_s": burst.compile_seconds(), "compiled": lay is not None}))
"""


def compile_delay(fresh: bool, say) -> dict | None:
    """The compiled path's first-use delay in a new process: loaded from numba's cache, and
    (``fresh``) compiled into an empty cache directory.  None without numba."""
    if not burst.compiled_available():
        return None

    def child(env_extra: dict) -> dict:
        env = dict(os.environ, **env_extra)
        p = subprocess.run([sys.executable, "-c", _COMPILE_CHILD], capture_output=True,
                           text=True, env=env, cwd=str(ROOT))
        if p.returncode != 0:
            return {"error": (p.stderr.strip().splitlines() or ["?"])[-1]}
        return json.loads(p.stdout.strip().splitlines()[-1])

    say("  compiled path: first use in a new process, from the cache ...")
    out = {"cached": child({})}
    if fresh:
        with tempfile.TemporaryDirectory(prefix="fir-bench-numba-") as tmp:
            say("  compiled path: first use with an empty cache (compiling) ...")
            out["fresh"] = child({"NUMBA_CACHE_DIR": tmp})
    return out


def _profile(fn, title: str, top: int) -> str:
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    buf = io.StringIO()
    st = pstats.Stats(prof, stream=buf).strip_dirs()
    buf.write(f"{title}\n\n-- by cumulative time --\n")
    st.sort_stats("cumulative").print_stats(top)
    buf.write("-- by own time --\n")
    st.sort_stats("tottime").print_stats(top)
    return buf.getvalue()


def profile_analysis(fields, plan, costs, passes: int = 20, top: int = 15) -> str:
    """cProfile of the FIR analysis on stored fields (host port): top by cumulative and own time."""
    def work():
        for _ in range(passes):
            replay_host(FirProgram(plan), fields, costs)
    return _profile(work, f"cProfile: FirProgram('gait6') via HostPort, {passes} passes over "
                          f"{len(fields)} stored fields", top)


def profile_pipeline(scene, plan, costs, n: int, passes: int = 5, top: int = 15) -> str:
    """cProfile of the whole rig (Rig.run) on the trace: top by cumulative and own time."""
    def work():
        for _ in range(passes):
            for _rec in Rig(scene, costs=costs).run(FirProgram(plan), n):
                pass
    return _profile(work, f"cProfile: Rig(TraceScene).run(FirProgram('gait6')), {passes} passes "
                          f"over {n} fields", top)


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------

def summarise(machine, pin, an, pipe, mem, scal, noise, comp, threads, contention,
              args) -> dict:
    r = an["rates"]
    fir = r["fir"]["median"]
    out = {
        "fir_fields_per_s": fir,
        "batch_fields_per_s": r["fir_batch"]["median"],
        "batch_plain_fields_per_s": r["fir_batch_plain"]["median"],
        "batch_same_as_field_by_field": an["batch_same_as_field_by_field"],
        "ratio_batch_vs_fir": an["paired"]["fir_batch"],
        "fir_arrayport_fields_per_s": r["fir_arrayport"]["median"],
        "pipeline_fields_per_s": pipe["rates"]["trace"]["median"],
        "pipeline_gait_fields_per_s": pipe["rates"]["gait"]["median"],
        "realtime_factor": pipe["rates"]["trace"]["median"] / FIELDS_PER_S,
        "realtime_factor_gait": pipe["rates"]["gait"]["median"] / FIELDS_PER_S,
    }
    paired = an["paired"]
    for key in MODERN:
        out[f"{key}_fields_per_s"] = r[key]["median"] if key in r else None
        out[f"ratio_fir_vs_{key}"] = paired[key] if key in r else None
    out["ratio_fir_vs_arrayport"] = paired["fir_arrayport"]
    rc, pc = an["rates_cpu"], an["paired_cpu"]
    out["cpu_time"] = {
        "what": "the same timings in this process's CPU time (time another process had the "
                "CPU left out)",
        "fir_fields_per_s": rc["fir"]["median"], "batch_fields_per_s": rc["fir_batch"]["median"],
        "findcontours_fields_per_s": rc["findcontours"]["median"] if "findcontours" in rc
        else None,
        "ratio_fir_vs_findcontours": pc["findcontours"] if "findcontours" in pc else None,
        "pipeline_fields_per_s": pipe["rates_cpu"]["trace"]["median"],
        "realtime_factor": pipe["rates_cpu"]["trace"]["median"] / FIELDS_PER_S}
    out["ratio_batch_vs_findcontours"] = (paired["findcontours"] / paired["fir_batch"]
                                          if "findcontours" in r else None)
    out["ratio_pipeline_vs_fir"] = out["pipeline_fields_per_s"] / fir
    if mem is not None:
        out.update({"peak_rss_mb_short": mem["short"]["peak_rss_mb"],
                    "peak_rss_mb_long": mem["long"]["peak_rss_mb"],
                    "peak_rss_source": mem["long"]["peak_rss_source"],
                    "ru_maxrss_mb_short": mem["short"]["ru_maxrss_mb"],
                    "ru_maxrss_mb_long": mem["long"]["ru_maxrss_mb"],
                    "short_fields": mem["short"]["fields"], "long_fields": mem["long"]["fields"],
                    "long_shortened": mem["shortened"], "memory_growth_mb": mem["growth_mb"],
                    "memory_flat": mem["flat"],
                    "long_run_fields_per_s": mem["long"]["fields_per_s"],
                    "long_run_log_mb": mem["long"]["log_mb"]})
    else:
        out.update({"peak_rss_mb_short": None, "peak_rss_mb_long": None})
    fc = out["findcontours_fields_per_s"]
    ratio = out["ratio_fir_vs_findcontours"]
    out["targets"] = {
        "fir_vs_findcontours": {"target": FIR_RATIO_TARGET, "measured": ratio,
                                "met": None if fc is None else ratio >= FIR_RATIO_TARGET},
        "batch_fields_per_s": {"target": BATCH_TARGET_FPS, "measured": out["batch_fields_per_s"],
                               "met": out["batch_fields_per_s"] >= BATCH_TARGET_FPS},
        "pipeline_fields_per_s": {"target": PIPELINE_TARGET_FPS,
                                  "measured": out["pipeline_fields_per_s"],
                                  "met": out["pipeline_fields_per_s"] >= PIPELINE_TARGET_FPS},
        "memory_flat": {"target": f"long peak within max({FLAT_TOLERANCE:.0%}, "
                                  f"{FLAT_TOLERANCE_MB:g} MB) of short",
                        "measured": None if mem is None else mem["growth_mb"],
                        "met": None if mem is None else mem["flat"]},
    }
    out["compile_delay"] = comp
    out["compile_s_cached"] = None if not comp else comp["cached"].get("first_use_s")
    out["compile_s_fresh"] = None if not comp or "fresh" not in comp \
        else comp["fresh"].get("first_use_s")
    out["threads"] = threads
    out["contention"] = contention
    out["contended"] = contention["contended"]
    out["noise"] = noise
    out["accuracy"] = an["accuracy"]
    out["accuracy_tolerance_field_units"] = an["tolerance"]
    out["rates"] = {"analysis": an["rates"], "pipeline": pipe["rates"]}
    out["analysis"] = {"fields": an["fields"], "probes_per_field_mean": an["probes_per_field_mean"],
                       "virtual_ms_per_field_mean": an["virtual_ms_per_field_mean"],
                       "arrayport_same_centres": an["arrayport_same_centres"],
                       "batch_fields_charged_from_counts": an["batch_fields_charged_from_counts"],
                       "replay_same_centres_as_rig": an["replay_same_as_rig"]}
    out["skipped"] = an["skipped"]
    out["memory"] = mem
    out["scaling"] = scal
    out["repeat"] = args.repeat
    out["quick"] = args.quick
    out["trace"] = str(args.trace)
    out["pinning"] = pin
    out["machine"] = machine
    return out


def _f(v, fmt="{:,.0f}") -> str:
    return "n/a" if v is None else fmt.format(v)


def print_text(s: dict, profile_text: str | None) -> None:
    w = sys.stdout.write
    m, pin = s["machine"], s["pinning"]
    w("FIR / emulated-rig speed benchmark\n")
    w(f"  machine:  {m['cpu_model']} ({m['simd']['level'] or 'SIMD level unknown'}; LLVM "
      f"target {m['llvm_cpu'] or 'n/a'}), {m['cores']} cores; Python {m['python']}, numpy "
      f"{m['numpy']}, scipy {m['scipy'] or 'absent'}, opencv {m['opencv'] or 'absent'}, numba "
      f"{m['numba'] or 'absent'} (compiled path {'on' if m['compiled_path'] else 'OFF'})\n")
    c = s["contention"]
    w(f"  load:     load average {c['load_average_start']} at the start, "
      f"{c['load_average_end']} at the end; this process had {c['cpu_share']:.0%} of its CPU "
      f"while timing" + ("  -- CONTENDED: other work shared the CPU, absolute figures are low"
                         if c["contended"] else "") + "\n")
    t = s["threads"]
    w(f"  threads:  opencv {t['opencv']}, numba {t['numba']}, "
      + ", ".join(f"{v}={t[v]}" for v in THREAD_VARS) + "\n")
    w(f"  commit:   {m['commit'] or 'unknown'}")
    if m["library_tree_clean"] is None:
        w(f" (library imported from {m['library_from']}, not this checkout)")
    elif not m["library_tree_clean"]:
        w(f" with uncommitted changes to {', '.join(m['library_modified'])}")
    w("\n")
    w("  pinned:   " + (f"to CPU {pin['cpu']}, {pin['chosen_as']} (os.sched_setaffinity; "
                        f"{pin['cpus_allowed_before']} allowed before)\n" if pin["pinned"]
                        else f"no ({pin['why']})\n"))
    w(f"  each figure: median of {s['repeat']} repetitions (after one warm-up), methods "
      f"interleaved within each repetition; in sections 1-3 a timing repeats its pass over "
      f"the fields for at least {MIN_TIMING_S:g} s" + ("; QUICK run" if s["quick"] else "")
      + "\n\n")

    a, r = s["analysis"], s["rates"]["analysis"]
    w(f"1. FIR analysis alone, {a['fields']} stored fields of {Path(s['trace']).name} "
      f"(digitised once through camera + Digimax)\n")
    w(f"   FirProgram('gait6') via HostPort (cost table + clock): {_f(s['fir_fields_per_s'])} "
      f"fields/s  [{_f(r['fir']['min'])}..{_f(r['fir']['max'])}]\n")
    w(f"   the same as one batch (vme_sim.replay, charged from counts): "
      f"{_f(s['batch_fields_per_s'])} fields/s  [{_f(r['fir_batch']['min'])}.."
      f"{_f(r['fir_batch']['max'])}]; {a['batch_fields_charged_from_counts']} of {a['fields']} "
      f"fields charged from counts; same results, times and counts as field by field: "
      f"{s['batch_same_as_field_by_field']}\n")
    w(f"   fir.run_batch on the plain fields (counts only): {_f(s['batch_plain_fields_per_s'])} "
      f"fields/s\n")
    cd = s["compile_delay"]
    if cd:
        w(f"   compiled path, first use in a new process: {_f(s['compile_s_cached'], '{:.2f}')} s "
          f"from numba's cache" + (f", {_f(s['compile_s_fresh'], '{:.1f}')} s compiling into "
                                   f"an empty cache" if "fresh" in cd else "") + "\n")
    w(f"   FirProgram('gait6') via fir.ArrayPort (reference):    "
      f"{_f(s['fir_arrayport_fields_per_s'])} fields/s  (host port / ArrayPort = "
      f"{s['ratio_fir_vs_arrayport']:.2f})\n")
    w(f"   virtual cost: {a['probes_per_field_mean']:.1f} probes, "
      f"{a['virtual_ms_per_field_mean']:.2f} ms of 68000 time a field (budget 20 ms); "
      f"ArrayPort gives the same centres: {a['arrayport_same_centres']}; "
      f"replay gives the rig's centres: {a['replay_same_centres_as_rig']}\n\n")

    pr = s["rates"]["pipeline"]
    w("2. Full pipeline: scene -> camera -> Digimax -> two memories -> FIR (Rig.run)\n")
    w(f"   TraceScene({Path(s['trace']).name}): {_f(s['pipeline_fields_per_s'])} fields/s  "
      f"[{_f(pr['trace']['min'])}..{_f(pr['trace']['max'])}] = {s['realtime_factor']:.1f} x real "
      f"time (50 fields/s); pipeline / analysis alone = {s['ratio_pipeline_vs_fir']:.2f}\n")
    w(f"   GaitScene(seed=0):      {_f(s['pipeline_gait_fields_per_s'])} fields/s = "
      f"{s['realtime_factor_gait']:.1f} x real time\n\n")

    acc = s["accuracy"]
    w(f"3. The same stored fields, the modern way (centre error in (field line, pixel) units,\n"
      f"   found blobs matched to true centres nearest first within "
      f"{s['accuracy_tolerance_field_units']:.2f} = d/2)\n")
    w(f"   {'method':<40} {'fields/s':>9} {'FIR/it':>7} {'found':>6} {'rms':>5} {'max':>5} "
      f"{'spur/f':>6}\n")
    rows = [("FIR gait6 via HostPort", "fir", s["fir_fields_per_s"], None)]
    acc = dict(acc, fir_batch=acc["fir"])
    rows += [("FIR gait6, one batch (same results)", "fir_batch", s["batch_fields_per_s"],
              None)]
    rows += [(MODERN[k][1], k, s[f"{k}_fields_per_s"], s[f"ratio_fir_vs_{k}"]) for k in MODERN]
    for label, key, fps, ratio in rows:
        if key in s["skipped"]:
            w(f"   {s['skipped'][key]}\n")
            continue
        e = acc[key]
        w(f"   {label:<40} {_f(fps):>9} {_f(ratio, '{:.2f}') if ratio else '':>7} "
          f"{_f(e['found_rate'], '{:.1%}'):>6} {_f(e['error_rms'], '{:.2f}'):>5} "
          f"{_f(e['error_max'], '{:.2f}'):>5} {e['spurious_per_field']:6.2f}\n")
    fn = acc["fir_named"]
    w(f"   FIR by name (each centre against its own marker): found {_f(fn['found_rate'], '{:.1%}')}, "
      f"rms {_f(fn['error_rms'], '{:.2f}')}, max {_f(fn['error_max'], '{:.2f}')}, "
      f"wrong marker {_f(fn['wrong_marker_rate'], '{:.1%}')}\n\n")

    mem = s["memory"]
    w("4. Peak memory of a fresh process running Rig(GaitScene).run(FirProgram('gait6')) with a "
      "log to a temporary file\n")
    if mem is None:
        w("   skipped (--no-memory)\n\n")
    else:
        w(f"   peak RSS = the child's {mem['long']['peak_rss_source']}; its getrusage ru_maxrss "
          f"({mem['short']['ru_maxrss_mb']:.1f} and {mem['long']['ru_maxrss_mb']:.1f} MB) also "
          f"counts this parent's size at the fork on Linux\n")
        w(f"   {mem['short']['fields']:>6} fields: {mem['short']['peak_rss_mb']:.1f} MB   "
          f"{mem['long']['fields']:>6} fields: {mem['long']['peak_rss_mb']:.1f} MB   "
          f"growth {mem['growth_mb']:+.1f} MB ({mem['growth_kb_per_1000_fields']:+.2f} kB per 1000 "
          f"fields); log {mem['long']['log_mb']:.0f} MB; long run {_f(mem['long']['fields_per_s'])} "
          f"fields/s\n")
        if mem["shortened"]:
            w(f"   NOTE: the long run was SHORTENED to {mem['long']['fields']} fields "
              f"(--long-fields); the target is {FULL_LONG_FIELDS}\n")
        w("\n")

    sc = s["scaling"]
    w(f"5. How the cost grows ({sc['fields']} fields a point; analysis = stored fields via HostPort,\n"
      f"   pipeline = Rig.run in mode abandon; probes, reads and 68000 ms are per field; found =\n"
      f"   matched nearest first within d/2 of the plan's own markers)\n")
    head = (f"   {'analysis/s':>10} {'contours/s':>10} {'FIR/it':>6} {'pipeline/s':>10} "
            f"{'probes':>7} {'reads':>7} {'68k ms':>7} {'>20ms':>6} {'found':>6}\n")

    def line(p, lead: str) -> str:
        return (f"   {lead}{_f(p['analysis_fields_per_s']):>10} "
                f"{_f(p['findcontours_fields_per_s']):>10} "
                f"{_f(p['ratio_fir_vs_findcontours'], '{:.2f}'):>6} "
                f"{_f(p['pipeline_fields_per_s']):>10} "
                f"{p['probes_per_field']:7.1f} {p['reads_per_field']:7.1f} "
                f"{p['virtual_ms_per_field']:7.2f} {p['fields_over_budget']:>6} "
                f"{_f(p['accuracy']['found_rate'], '{:.1%}'):>6}\n")

    frac = f"{sc['systematic_fraction']:.0%}"
    by_markers = ("   markers", lambda p: f"{p['markers']:>7} ")
    by_size = ("   d x   d/lines", lambda p: f"{p['factor']:>5g} {p['diameter_field_lines']:>7.2f} ")
    for title, rows, (label, lead) in (
            ("markers, gait6 prefixes on the stored trace (analysis in mode abandon)",
             sc["markers_gait"], by_markers),
            (f"markers, systematic scan at d/2 over {frac} of the picture (analysis in mode late)",
             sc["markers_systematic"], by_markers),
            ("marker size, GaitScene with d scaled and gait6 scaled to match (mode late)",
             sc["sizes_gait"], by_size),
            (f"marker size, systematic scan of 3 markers at d/2 over {frac} (mode late)",
             sc["sizes_systematic"], by_size)):
        w(f"   {title}:\n")
        w(label + head[2:])
        for p in rows:
            w(line(p, lead(p)))
    for f, why in sc["sizes_not_scaled"].items():
        w(f"   size x{f} not measured: {why}\n")
    w("\n")

    nz = s["noise"]
    w(f"6. Salt noise on the {nz['fields']} stored fields (a share of the pixels turned white): "
      f"fields/s, FIR's rate over each, found, spurious blobs a field\n")
    w(f"   {'salt':>6} {'FIR':>8} {'batch':>9} {'contours':>9} {'FIR/it':>6} {'opened':>8} "
      f"{'FIR/it':>6} {'FIR found':>9} {'contours found':>14} {'spur/f':>7} {'opened found':>12}"
      f" {'spur/f':>6}\n")
    for row in nz["levels"]:
        rt, rr, fd, sp = row["rates"], row["ratio_fir_vs"], row["found"], row["spurious_per_field"]
        w(f"   {row['salt']:6.1%} {_f(rt['fir']):>8} {_f(rt['fir_batch']):>9} "
          f"{_f(rt.get('findcontours')):>9} {_f(rr.get('findcontours'), '{:.2f}'):>6} "
          f"{_f(rt.get('findcontours_opened')):>8} "
          f"{_f(rr.get('findcontours_opened'), '{:.2f}'):>6} {_f(fd['fir'], '{:.1%}'):>9} "
          f"{_f(fd.get('findcontours'), '{:.1%}'):>14} "
          f"{_f(sp.get('findcontours'), '{:.1f}'):>7} "
          f"{_f(fd.get('findcontours_opened'), '{:.1%}'):>12} "
          f"{_f(sp.get('findcontours_opened'), '{:.1f}'):>6}\n")
    w("\n")

    w("Targets (one core)\n")
    t = s["targets"]
    for name, label in (("fir_vs_findcontours", f"FIR >= {FIR_RATIO_TARGET:g} x findContours+moments"),
                        ("batch_fields_per_s", f"batch >= {BATCH_TARGET_FPS:,} fields/s"),
                        ("pipeline_fields_per_s",
                         f"pipeline >= {PIPELINE_TARGET_FPS:,} fields/s "
                         f"({PIPELINE_TARGET_FPS // FIELDS_PER_S}x)"),
                        ("memory_flat", "peak memory flat in trace length")):
        v = t[name]
        met = {True: "MET", False: "NOT MET", None: "not measured"}[v["met"]]
        if name == "memory_flat":
            detail = "" if v["measured"] is None else f"growth {v['measured']:+.1f} MB"
        elif name == "fir_vs_findcontours":
            detail = (f"ratio {_f(v['measured'], '{:.2f}')} ({_f(s['fir_fields_per_s'])} vs "
                      f"{_f(s['findcontours_fields_per_s'])} fields/s; median of the "
                      f"repetitions' own ratios)")
        elif name == "batch_fields_per_s":
            detail = f"{_f(v['measured'])} fields/s"
        else:
            detail = f"{_f(v['measured'])} fields/s, {s['realtime_factor']:.1f}x real time"
        w(f"   {label:<40} {met:<12} {detail}\n")
    ct = s["cpu_time"]
    w(f"   in this process's CPU time: FIR {_f(ct['fir_fields_per_s'])} fields/s, ratio to "
      f"findContours {_f(ct['ratio_fir_vs_findcontours'], '{:.2f}')}; batch "
      f"{_f(ct['batch_fields_per_s'])} fields/s; pipeline {_f(ct['pipeline_fields_per_s'])} "
      f"fields/s = {ct['realtime_factor']:.1f}x real time\n")
    if s["contended"]:
        w("   (a CONTENDED run: see 'load' above; the CPU-time figures leave out the time "
          "other work had the CPU)\n")
    if profile_text:
        w("\n" + profile_text)


# ----------------------------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------------------------

def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return v


def _cpu_number(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    limit = os.cpu_count() or 1
    if not 0 <= v < max(limit, 1024):
        raise argparse.ArgumentTypeError(f"{text!r} must be a CPU number from 0 to {limit - 1}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="bench.py",
        description="Speed of the emulated 1991 rig and of FIR on one core: FIR analysis on "
                    "stored fields (host port and ArrayPort), the full pipeline against real "
                    "time, scipy/OpenCV blob finders on the same fields with their centre "
                    "errors, peak memory of a long against a short run, and how the cost grows "
                    "with markers and marker size.")
    p.add_argument("--quick", action="store_true",
                   help="fast smoke run: fewer fields and repetitions, short memory runs")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--repeat", type=_positive_int, default=None, metavar="N",
                   help="repetitions of every timing, the median reported (default 7; quick 3)")
    p.add_argument("--fields", type=_positive_int, default=None, metavar="N",
                   help="stored fields analysed in sections 1 and 3 (default: the whole trace; "
                        "quick 60)")
    p.add_argument("--scaling-fields", type=_positive_int, default=None, metavar="N",
                   help="fields a point in section 5 (default 100; quick 10)")
    p.add_argument("--trace", type=Path, default=DEFAULT_TRACE, metavar="FILE",
                   help="six-marker gait trace (default traces/gait_seed0.npz)")
    p.add_argument("--long-fields", type=_positive_int, default=None, metavar="N",
                   help=f"fields of the long memory run (default {FULL_LONG_FIELDS:,} = 30 min of "
                        f"video; quick 3,000); the output says when it is shortened")
    p.add_argument("--short-fields", type=_positive_int, default=None, metavar="N",
                   help="fields of the short memory run (default 1,000; quick 300)")
    p.add_argument("--no-memory", action="store_true", help="skip section 4 (the memory runs)")
    p.add_argument("--cpu", type=_cpu_number, default=None, metavar="N",
                   help="pin to CPU N (one of those this process may use; default: the idlest "
                        "of them, measured over 0.3 s)")
    p.add_argument("--profile", action="store_true",
                   help="also print a cProfile of the FIR analysis on stored fields and of "
                        "the whole rig")
    p.add_argument("--memory-child", type=_positive_int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--log", default=None, help=argparse.SUPPRESS)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.memory_child is not None:
        if not args.log:
            parser.error("--memory-child needs --log")
        memory_child(args.memory_child, args.log)
        return 0
    q = args.quick
    global MIN_TIMING_S
    if q:
        MIN_TIMING_S = QUICK_MIN_TIMING_S
    args.repeat = args.repeat or (3 if q else 7)
    long_fields = args.long_fields or (3_000 if q else FULL_LONG_FIELDS)
    short_fields = args.short_fields or (300 if q else 1_000)
    if short_fields >= long_fields:
        parser.error(f"--short-fields {short_fields} must be below --long-fields {long_fields}")
    if not args.trace.is_file():
        parser.error(f"--trace {args.trace}: no such file")

    def say(msg: str) -> None:
        sys.stderr.write(msg + "\n")
        sys.stderr.flush()

    pin = pin_one_core(args.cpu)
    if not pin["pinned"] and args.cpu is not None:
        parser.error(pin["why"])
    if available("cv2"):
        import cv2
        cv2.setNumThreads(1)           # OpenCV's own thread pool: one thread, said in the output
    threads = thread_counts()
    wall0, cpu0 = time.perf_counter(), _cpu_with_children()
    machine = machine_info()
    costs = CostTable()
    plan = load_plan("gait6")
    try:
        trace_scene = TraceScene(args.trace)
    except ValueError as exc:
        parser.error(f"--trace {args.trace}: {exc}")
    missing = [m for m in plan.markers if m not in trace_scene.marker_names]
    if missing:
        parser.error(f"--trace {args.trace}: no marker {', '.join(missing)} for gait6")
    available_fields = trace_scene.trace.n_fields
    n = min(args.fields or (60 if q else available_fields), available_fields)
    n_scaling = min(args.scaling_fields or (10 if q else 100), available_fields)

    say(f"digitising {n} fields of {args.trace.name} through camera + Digimax ...")
    fields, truths = digitise(trace_scene, n)
    say("1 + 3. analysis on stored fields: FIR and the modern methods ...")
    an = section_analysis(fields, truths, plan, args.repeat, costs)
    say("2. full pipeline ...")
    pipe = section_pipeline(trace_scene, n, 60 if q else 300, args.repeat, plan, costs)
    an["replay_same_as_rig"] = all(
        (a.get("centres") == b.get("centres"))
        for a, b in zip(an.pop("host_results"), pipe.pop("trace_results")))
    mem = None
    if not args.no_memory:
        say("4. memory ...")
        try:
            mem = section_memory(short_fields, long_fields, say)
        except RuntimeError as exc:
            sys.stderr.write(f"bench.py: error: {exc}\n")
            return 1
    say("5. scaling ...")
    scal = section_scaling(fields, truths, trace_scene, plan, n_scaling, args.repeat,
                           QUICK_SIZE_FACTORS if q else SIZE_FACTORS, costs, say)
    say("6. salt noise ...")
    noise = section_noise(fields[:min(n, 10 if q else 100)], truths, plan, args.repeat, costs,
                          NOISE_LEVELS, say)
    cpu_share = (_cpu_with_children() - cpu0) / (time.perf_counter() - wall0)
    comp = compile_delay(not q, say)
    allowed = pin.get("cpus_allowed_before") or 1
    load_end = load_average()
    contention = {"load_average_start": machine["load_average_start"],
                  "load_average_end": load_end, "cpu_share": cpu_share,
                  "cpus_allowed": allowed,
                  "rule": "contended when this process (with the memory runs' processes it "
                          "waited for) had under 90 % of its CPU while timing, "
                          "or the 1-minute load average exceeded the CPUs allowed",
                  "contended": bool(cpu_share < 0.9 or any(
                      la is not None and la[0] > allowed
                      for la in (machine["load_average_start"], load_end)))}
    profile_text = None
    if args.profile:
        profile_text = (profile_analysis(fields, plan, costs, passes=3 if q else 20) + "\n"
                        + profile_pipeline(trace_scene, plan, costs, n, passes=1 if q else 5))
    s = summarise(machine, pin, an, pipe, mem, scal, noise, comp, threads, contention, args)
    if args.json:
        if profile_text:
            s["profile"] = profile_text
        json.dump(s, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print_text(s, profile_text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
