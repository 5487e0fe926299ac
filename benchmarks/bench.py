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

ROOT = Path(__file__).resolve().parents[1]
try:
    import vme_sim  # noqa: F401
except ImportError:  # not installed: run from the source tree
    sys.path.insert(0, str(ROOT))

import numpy as np

from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.rig import FieldInfo, Rig, RunSummary
from vme_sim.scene.gait import GaitParams, GaitScene
from vme_sim.scene.trace import TraceScene
from vme_sim.video import FIELDS_PER_S, FIELD_NS, field_start_ns

from fir.plan import load_plan, parse_plan
from fir.port import ArrayPort
from fir.program import FirProgram

DEFAULT_TRACE = ROOT / "traces" / "gait_seed0.npz"
FULL_LONG_FIELDS = 90_000            # 30 minutes of video at 50 fields a second
PIPELINE_TARGET_FPS = 2_500          # 50 x real time
SIZE_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
QUICK_SIZE_FACTORS = (0.5, 1.0, 2.0)
FLAT_TOLERANCE = 0.05                # memory is "flat" if the long run peaks within 5 % ...
FLAT_TOLERANCE_MB = 5.0              # ... or 5 MB of the short one, whichever is larger
MIN_TIMING_S = 0.25                  # sections 1-3: each timing lasts at least this long
_EIGHT = np.ones((3, 3), bool)       # 8-connectivity, as OpenCV uses


# ----------------------------------------------------------------------------------------------
# machine
# ----------------------------------------------------------------------------------------------

def pin_one_core() -> dict:
    """Pin this process (and its children) to one CPU; say what was done."""
    if not hasattr(os, "sched_setaffinity"):
        return {"pinned": False, "cpu": None, "why": "os.sched_setaffinity not available"}
    allowed = sorted(os.sched_getaffinity(0))
    cpu = allowed[0]
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        return {"pinned": False, "cpu": None, "why": f"sched_setaffinity failed: {exc}"}
    return {"pinned": True, "cpu": cpu, "cpus_allowed_before": len(allowed)}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.rstrip("\n") if out.returncode == 0 else None


def machine_info() -> dict:
    """CPU, cores, Python and library versions, and the commit measured."""
    info = {"cpu_model": _cpu_model(), "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "numpy": np.__version__,
            "scipy": None, "opencv": None}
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

def interleaved(methods: dict, repeat: int, min_seconds: float = 0.0) -> tuple[dict, dict]:
    """Time each callable ``repeat`` times, in turn within each repetition, after one warm-up.

    With ``min_seconds``, a method whose warm-up call took less is called
    several times in a row within each repetition (as many as make up about
    ``min_seconds``) and the time of one call is their mean: a timing of a few
    milliseconds is at the mercy of one busy moment of the machine.

    Returns ``(seconds, outputs)``: the list of wall times (s) of one call of
    each method, one per repetition, and the output of its last call.
    """
    outputs, calls = {}, {}
    for name, fn in methods.items():                                # warm-up
        t0 = time.perf_counter_ns()
        outputs[name] = fn()
        took = (time.perf_counter_ns() - t0) / 1e9
        calls[name] = max(1, math.ceil(min_seconds / took)) if took > 0 else 1
    seconds: dict[str, list[float]] = {name: [] for name in methods}
    for _ in range(repeat):
        for name, fn in methods.items():
            gc.collect()
            t0 = time.perf_counter_ns()
            for _ in range(calls[name]):
                outputs[name] = fn()
            seconds[name].append((time.perf_counter_ns() - t0) / 1e9 / calls[name])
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


def replay_host(program, fields, costs: CostTable, overrun: str = "abandon") -> list:
    """Run ``program`` on stored fields through the emulated host's port, in video time.

    Field ``k`` is written into memory ``k % 2`` of a Framestore-7 and
    analysed from the start of field ``k + 1`` to its deadline at the start of
    field ``k + 2``, through :class:`vme_sim.host.HostPort` with the cost
    table and one clock, exactly as the rig does -- without the camera and
    the digitiser.  Returns ``(result, probes, reads, time_used_ns)`` per field.
    """
    fs = Framestore()
    clock = Clock()
    host = Host(fs, clock, costs)
    out = []
    for k, f in enumerate(fields):
        fs.write(k, f)
        clock.advance_to(field_start_ns(k + 1))
        start = clock.now_ns
        deadline = field_start_ns(k + 2)
        port = host.port(k & 1, k & 1, k, deadline, overrun)
        try:
            res = program(port, FieldInfo(k, k & 1, k & 1, field_start_ns(k), start, deadline))
        except (IndexError, TimeoutError) as exc:    # bus error / deadline not caught
            res = {"centres": {}, "failed": str(exc)}
        out.append((res, port.counts.get("probe", 0), port.reads, clock.now_ns - start))
    return out


def replay_array(program, fields) -> list:
    """Run ``program`` on stored fields through :class:`fir.ArrayPort` (nothing charged)."""
    return [program(ArrayPort(f), None) for f in fields]


def ndimage_centres(field: np.ndarray) -> list:
    """Centres of gravity of the 8-connected white blobs: scipy.ndimage label + center_of_mass."""
    from scipy import ndimage
    labels, n = ndimage.label(field, _EIGHT)
    if n == 0:
        return []
    return ndimage.center_of_mass(field, labels, np.arange(1, n + 1))


def ccstats_centres(field: np.ndarray) -> list:
    """Centroids of the 8-connected white blobs: cv2.connectedComponentsWithStats."""
    import cv2
    _, _, _, centroids = cv2.connectedComponentsWithStats(field, connectivity=8)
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


MODERN = {
    "ndimage": ("scipy", "scipy.ndimage.label + center_of_mass", ndimage_centres),
    "ccstats": ("cv2", "cv2.connectedComponentsWithStats", ccstats_centres),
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
    """Sections 1 and 3: FIR on the host port and on ArrayPort, and the modern methods."""
    n = len(fields)
    methods = {
        "fir": lambda: replay_host(FirProgram(plan), fields, costs),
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
    tol = plan.marker_diameter / 2
    host = outputs["fir"]
    results = [r[0] for r in host]
    acc = {"fir": score([fir_found(r) for r in results], truths, tol),
           "fir_named": fir_named(results, truths, tol),
           "fir_arrayport": score([fir_found(r) for r in outputs["fir_arrayport"]], truths, tol)}
    for key in MODERN:
        if key in outputs:
            acc[key] = score(outputs[key], truths, tol)
    same = all(a.get("centres") == b.get("centres") for a, b in zip(results, outputs["fir_arrayport"]))
    probes = [r[1] for r in host]
    used = [r[3] for r in host]
    return {"fields": n, "rates": {k: rate(v, n) for k, v in seconds.items()},
            "paired": {k: paired_ratio(seconds[k], seconds["fir"]) for k in seconds},
            "accuracy": acc, "tolerance": tol, "skipped": skipped,
            "arrayport_same_centres": same,
            "probes_per_field_mean": float(np.mean(probes)),
            "virtual_ms_per_field_mean": float(np.mean(used)) / 1e6,
            "host_results": results}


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
    return {"fields_trace": n_trace, "fields_gait": n_gait,
            "rates": {"trace": rate(seconds["trace"], n_trace),
                      "gait": rate(seconds["gait"], n_gait)},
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
    """Analysis (stored fields, host port) and pipeline (the rig) fields a second of each point.

    The analysis runs in each point's overrun mode; the pipeline in the rig's
    default, ``"abandon"``.
    """
    methods = {}
    for i, pt in enumerate(points):
        n = len(pt.fields)
        methods[f"a{i}"] = (lambda pt=pt: replay_host(pt.make_program(), pt.fields, costs,
                                                      pt.overrun))
        methods[f"p{i}"] = (lambda pt=pt, n=n: sum(1 for _ in Rig(pt.scene, costs=costs)
                                                   .run(pt.make_program(), n)))
    seconds, outputs = interleaved(methods, repeat)
    out = []
    for i, pt in enumerate(points):
        n = len(pt.fields)
        res = outputs[f"a{i}"]
        used = np.array([r[3] for r in res])
        row = dict(pt.key)
        row.update({
            "analysis_fields_per_s": rate(seconds[f"a{i}"], n)["median"],
            "pipeline_fields_per_s": rate(seconds[f"p{i}"], n)["median"],
            "analysis_overrun_mode": pt.overrun,
            "probes_per_field": float(np.mean([r[1] for r in res])),
            "reads_per_field": float(np.mean([r[2] for r in res])),
            "virtual_ms_per_field": float(used.mean()) / 1e6,
            "fields_over_budget": int((used > FIELD_NS).sum()),
            "accuracy": score([fir_found(r[0]) for r in res], pt.truths, pt.tolerance)})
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

def summarise(machine, pin, an, pipe, mem, scal, args) -> dict:
    r = an["rates"]
    fir = r["fir"]["median"]
    out = {
        "fir_fields_per_s": fir,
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
    out["targets"] = {
        "fir_at_least_findcontours": {"target": fc, "measured": fir,
                                      "met": None if fc is None
                                      else out["ratio_fir_vs_findcontours"] >= 1.0},
        "pipeline_at_least_2500_fields_per_s": {"target": PIPELINE_TARGET_FPS,
                                                "measured": out["pipeline_fields_per_s"],
                                                "met": out["pipeline_fields_per_s"] >= PIPELINE_TARGET_FPS},
        "memory_flat": {"target": f"long peak within max({FLAT_TOLERANCE:.0%}, "
                                  f"{FLAT_TOLERANCE_MB:g} MB) of short",
                        "measured": None if mem is None else mem["growth_mb"],
                        "met": None if mem is None else mem["flat"]},
    }
    out["accuracy"] = an["accuracy"]
    out["accuracy_tolerance_field_units"] = an["tolerance"]
    out["rates"] = {"analysis": an["rates"], "pipeline": pipe["rates"]}
    out["analysis"] = {"fields": an["fields"], "probes_per_field_mean": an["probes_per_field_mean"],
                       "virtual_ms_per_field_mean": an["virtual_ms_per_field_mean"],
                       "arrayport_same_centres": an["arrayport_same_centres"],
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
    w(f"  machine:  {m['cpu_model']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
      f"scipy {m['scipy'] or 'absent'}, opencv {m['opencv'] or 'absent'}\n")
    w(f"  commit:   {m['commit'] or 'unknown'}")
    if m["library_tree_clean"] is None:
        w(f" (library imported from {m['library_from']}, not this checkout)")
    elif not m["library_tree_clean"]:
        w(f" with uncommitted changes to {', '.join(m['library_modified'])}")
    w("\n")
    w("  pinned:   " + (f"to CPU {pin['cpu']} (os.sched_setaffinity; {pin['cpus_allowed_before']} "
                        f"allowed before)\n" if pin["pinned"] else f"no ({pin['why']})\n"))
    w(f"  each figure: median of {s['repeat']} repetitions (after one warm-up), methods "
      f"interleaved within each repetition; in sections 1-3 a timing repeats its pass over "
      f"the fields for at least {MIN_TIMING_S:g} s" + ("; QUICK run" if s["quick"] else "")
      + "\n\n")

    a, r = s["analysis"], s["rates"]["analysis"]
    w(f"1. FIR analysis alone, {a['fields']} stored fields of {Path(s['trace']).name} "
      f"(digitised once through camera + Digimax)\n")
    w(f"   FirProgram('gait6') via HostPort (cost table + clock): {_f(s['fir_fields_per_s'])} "
      f"fields/s  [{_f(r['fir']['min'])}..{_f(r['fir']['max'])}]\n")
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
    head = (f"   {'analysis/s':>10} {'pipeline/s':>10} {'probes':>7} {'reads':>7} {'68k ms':>7} "
            f"{'>20ms':>6} {'found':>6}\n")

    def line(p, lead: str) -> str:
        return (f"   {lead}{_f(p['analysis_fields_per_s']):>10} {_f(p['pipeline_fields_per_s']):>10} "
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

    w("Targets (single core)\n")
    t = s["targets"]
    for name, label in (("fir_at_least_findcontours", "FIR analysis >= findContours+moments"),
                        ("pipeline_at_least_2500_fields_per_s", "pipeline >= 2,500 fields/s (50x)"),
                        ("memory_flat", "peak memory flat in trace length")):
        v = t[name]
        met = {True: "MET", False: "NOT MET", None: "not measured"}[v["met"]]
        if name == "memory_flat":
            detail = "" if v["measured"] is None else f"growth {v['measured']:+.1f} MB"
        elif name == "fir_at_least_findcontours":
            detail = (f"{_f(v['measured'])} vs {_f(v['target'])} fields/s, ratio "
                      f"{_f(s['ratio_fir_vs_findcontours'], '{:.2f}')} (median of the "
                      f"repetitions' own ratios)")
        else:
            detail = f"{_f(v['measured'])} fields/s, {s['realtime_factor']:.1f}x real time"
        w(f"   {label:<40} {met:<12} {detail}\n")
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
                   help="fields a point in section 5 (default 200; quick 40)")
    p.add_argument("--trace", type=Path, default=DEFAULT_TRACE, metavar="FILE",
                   help="six-marker gait trace (default traces/gait_seed0.npz)")
    p.add_argument("--long-fields", type=_positive_int, default=None, metavar="N",
                   help=f"fields of the long memory run (default {FULL_LONG_FIELDS:,} = 30 min of "
                        f"video; quick 3,000); the output says when it is shortened")
    p.add_argument("--short-fields", type=_positive_int, default=None, metavar="N",
                   help="fields of the short memory run (default 1,000; quick 300)")
    p.add_argument("--no-memory", action="store_true", help="skip section 4 (the memory runs)")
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

    pin = pin_one_core()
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
    n_scaling = min(args.scaling_fields or (40 if q else 200), available_fields)

    say(f"digitising {n} fields of {args.trace.name} through camera + Digimax ...")
    fields, truths = digitise(trace_scene, n)
    say("1 + 3. analysis on stored fields: FIR and the modern methods ...")
    an = section_analysis(fields, truths, plan, args.repeat, costs)
    say("2. full pipeline ...")
    pipe = section_pipeline(trace_scene, n, 60 if q else 500, args.repeat, plan, costs)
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
    profile_text = None
    if args.profile:
        profile_text = (profile_analysis(fields, plan, costs, passes=3 if q else 20) + "\n"
                        + profile_pipeline(trace_scene, plan, costs, n, passes=1 if q else 5))
    s = summarise(machine, pin, an, pipe, mem, scal, args)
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
