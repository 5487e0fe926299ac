"""The whole rig: camera -> Digimax-7 -> Framestore-7 -> 68000 host, field after field.

Timing (paper, section 2)
-------------------------
Field ``k`` is written during its own field time, ``[field_start_ns(k),
field_start_ns(k + 1))``, into memory ``k % 2``.  Its analysis runs while
field ``k + 1`` is written into the other memory: it starts at
``field_start_ns(k + 1)`` (or later, if the previous analysis ran late) and
its deadline is ``field_start_ns(k + 2)``, when field ``k + 2`` starts to
overwrite the memory.  One field time, 20 ms, is available for each field.

Overrun modes (what happens when an analysis needs more than its 20 ms)
-------------------------------------------------------------------------
``"abandon"`` (the default)
    The port stops at the deadline: the program gets a
    :class:`vme_sim.errors.FieldDeadline` (a TimeoutError) from the port;
    if it does not catch it the rig records the error.  The next analysis
    starts on time.
``"late"``
    The analysis finishes late, reading a memory that the next field of
    its parity is overwriting (tearing); the next analysis starts late, and
    the debt accumulates.  Reads see newer fields as they really would.
``"skip"``
    The analysis finishes late, then the next field (or as many as needed
    for the following analysis to start on time) is skipped.

Deadlines (``deadline="policy"`` or ``"race"``)
-----------------------------------------------
The deadline above, the start of field ``k + 2``, is a policy: the rig's
real limit is later.  Field ``k + 2`` reaches the memory line by line: its
first stored row is written :data:`vme_sim.video.FIRST_STORED_LINE` lines of
vertical blanking after the field's start, and taken as written at the end
of its 64 us line, so row ``r`` of field ``k`` is still intact until
``field_start_ns(k + 2) + (FIRST_STORED_LINE + 1 + r) * LINE_NS``
(:func:`vme_sim.video.row_written_ns`): 1.664 ms after the start of field
``k + 2`` for row 0, 17.984 ms for row 255 (interlace does not move it: field
``k + 2`` has the parity of field ``k`` and writes the same memory lines).
With ``deadline="race"`` the analysis of field ``k`` fails at its first read
of a row that field ``k + 2`` has already overwritten, by the emulated time of
that read (:class:`vme_sim.errors.RaceLost`, a FieldDeadline, in mode
``"abandon"``); a search reading only rows low in the picture can run on.

Nothing is overwritten before ``field_start_ns(k + 2) + 1.664 ms``, so a
field whose analysis starts at the same time fails under ``"race"`` no
earlier than under ``"policy"``, and every field that ends by its policy
deadline ends the same way under both.  Over a run the two can still part:
an analysis that runs past ``field_start_ns(k + 2)`` under ``"race"`` starts
the next one late (as mode ``"late"`` does), leaving it less time.
In modes ``"late"`` and ``"skip"`` the rig does not stop the analysis, and
the deadline only says what an overrun is: under ``"race"``, a field whose
analysis read a row already overwritten (a torn read), under ``"policy"`` one
that ended after its deadline.  ``"skip"`` still skips the fields whose
analysis could not start on time.

Faults (:mod:`vme_sim.faults`)
------------------------------
A rig made with ``faults`` injects them where the hardware met them: a field
dropped on the tape or lost with the vertical sync is never written (the
memory keeps its old field; a black dropout writes a black field), flipped
bits are written into the memory with the field, and bus timeouts happen on
the host's reads.  Before each analysis the rig reads the Framestore's field
counter (:meth:`Framestore.held`) while it waits for the vertical sync that
starts the analysis, and tells the program in :attr:`FieldInfo.held_field`;
a program that compares it with ``index`` notices a field that never came.
What was injected into each field is recorded in :attr:`FieldRecord.faults`,
as the truth of the markers is, for scoring.

Memory select (the 68000 timings)
---------------------------------
With a 68000 timing (:mod:`vme_sim.m68k.timing`) the ping-pong follows the
Digimax-7's memory-select register: a field goes to the memory the 68000 last
wrote there (control bit 0) since the field before it started, else to the
other memory than the field before (the alternation above, which a program
that never selects keeps).  The field's analysis reads the memory it went
to; its deadline stays the policy's, ``field_start_ns(k + 2)``.

The LUT the digitiser uses is the register's as well: the host loads the
rig's table into it at boot, and each field is digitised with the table the
register holds when the field starts (in mode ``"late"``, at the first read
after the field's start).

A *program* is any callable ``program(port, info) -> dict``: ``port`` is a
:class:`vme_sim.host.HostPort` (a :class:`fir.port.PixelPort`), ``info`` a
:class:`FieldInfo`, and the JSON-serialisable dict it returns is kept in the
field's record.  If it raises :class:`BusError` or :class:`FieldDeadline`, the
rig records the error text and goes on.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 4.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from dataclasses import dataclass, field, fields as dc_fields
from typing import Any, Callable, Iterator

import numpy as np

from .camera import Camera
from .clock import Clock
from .coverage import prepare as prepare_coverage
from .costs import CostTable
from .digimax import Digimax
from .errors import BusError, FieldDeadline
from .faults import NO_FAULTS, Faults
from .files import check_writable
from .framestore import Framestore, field_image
from .host import DEADLINE_MODES, OVERRUN_MODES, Host
from .log import LogWriter
from .scene.base import Scene
from .video import FIELD_COLS, FIELD_NS, FIELD_ROWS, field_start_ns

__all__ = ["Rig", "FieldInfo", "FieldRecord", "RunSummary", "describe_program", "Program"]

Program = Callable[..., Any]
"""``program(port, info: FieldInfo) -> dict``."""


@dataclass(frozen=True)
class FieldInfo:
    """What a program is told about the field it analyses (times in ns).

    Attributes
    ----------
    index : int
        Field number ``k``.
    parity : int
        ``k & 1`` (field row ``r`` is frame line ``2*r + parity``).
    memory : int
        The memory holding it: ``k % 2``, or the one the 68000 selected.
    start_ns : int
        When the field started to be written.
    analysis_start_ns : int
        When its analysis starts.
    deadline_ns : int
        When the next field of its parity starts to overwrite it.
    held_field : int or None
        The Framestore's field counter when the analysis starts: the field
        its memory holds -- ``index``, or an older field (-1: none) when
        field ``index`` never arrived (a dropout or a loss of vertical sync).
        None when not known.
    """

    index: int
    parity: int
    memory: int
    start_ns: int
    analysis_start_ns: int
    deadline_ns: int
    held_field: int | None = None


@dataclass(frozen=True)
class FieldRecord:
    """What happened to one field; one line of the log.

    Attributes
    ----------
    field, parity, memory : int
        Field index, its parity and memory.
    start_ns, analysis_start_ns, analysis_end_ns, deadline_ns : int
        When it was written, analysed, finished, and due.
    time_used_ns : int
        ``analysis_end_ns - analysis_start_ns``.
    probes, reads, centres : int
        Probes charged, pixels read of every kind, centres charged.
    counts : dict
        Operations charged, by name.
    overrun : bool
        The analysis needed more than its time (stopped at the deadline in
        mode "abandon", or ended after it); under the race deadline, it lost
        the race (stopped at, or in modes "late" and "skip" made, a read of a
        row the next field had overwritten).
    skipped : bool
        Not analysed (mode "skip").
    torn_reads : int
        Pixels read that showed a newer field.
    error : str or None
        A bus error or deadline the program did not catch.
    truth : dict
        Marker name -> [row, col] in field coordinates (time-averaged over
        the exposure) or None where not visible.
    result : dict
        What the program returned.
    faults : dict
        What the injected faults did to this field (the truth, for scoring):
        ``"dropout"`` or ``"vsync"`` (1: it never arrived or arrived black;
        see the run's ``faults`` header), ``"bitflip"`` (bits flipped in its
        lines), ``"bus_timeout"`` (accesses that timed out); empty when none.
    cpu : dict
        With the 68000 timing (:class:`vme_sim.m68k.timing.CpuTiming`): the
        analysis's ``cycles`` and ``instructions``; empty otherwise.
    """

    field: int
    parity: int
    memory: int
    start_ns: int
    analysis_start_ns: int
    analysis_end_ns: int
    deadline_ns: int
    time_used_ns: int
    probes: int
    reads: int
    centres: int
    counts: dict = field(default_factory=dict)
    overrun: bool = False
    skipped: bool = False
    torn_reads: int = 0
    error: str | None = None
    truth: dict = field(default_factory=dict)
    result: dict = field(default_factory=dict)
    faults: dict = field(default_factory=dict)
    cpu: dict = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON-serialisable dict (keys in declaration order)."""
        return {f.name: getattr(self, f.name) for f in dc_fields(self)}

    @classmethod
    def from_json(cls, obj: dict[str, Any] | str) -> "FieldRecord":
        """The record from :meth:`to_json` output (a dict or a JSON string)."""
        if isinstance(obj, str):
            obj = json.loads(obj)
        if not isinstance(obj, dict):
            raise TypeError(f"a field record must be a JSON object, got {type(obj).__name__}")
        names = [f.name for f in dc_fields(cls)]
        missing = [n for n in names if n not in obj and n not in _LATER_KEYS]
        if missing:
            raise KeyError(f"missing {', '.join(missing)}")
        return cls(**{n: obj[n] for n in names if n in obj})


def _made(cls, values: dict):
    """A frozen dataclass ``cls`` holding ``values`` (every field by name), made without its
    ``__init__``, which sets one field at a time through ``object.__setattr__``: the same
    value, made once a field by the rig, a few microseconds less."""
    obj = object.__new__(cls)
    obj.__dict__.update(values)
    return obj


_LATER_KEYS = frozenset({"faults", "cpu"})
"""Record keys added after version 1 of the log; older logs lack them."""


class RunSummary:
    """Streaming summary of a run: ``add(record)`` for each field, then ``to_json()``.

    Nothing is stored per field: probe counts and analysis times (integer
    ns) go into histograms, so their 99th percentiles are exact.

    Parameters
    ----------
    costs : CostTable, optional
        The run's cost table (budget figures come from it).
    """

    def __init__(self, costs: CostTable | None = None) -> None:
        self._costs = costs if costs is not None else CostTable()
        self.fields = 0
        self.skipped = 0
        self.overruns = 0
        self.errors = 0
        self.torn_reads = 0
        self.torn_fields = 0
        self.reads = 0
        self.centres = 0
        self._probes = Counter()
        self._probe_sum = 0
        self._time_sum = 0
        self._time_max = 0
        self._faults = Counter()
        self._times = Counter()
        self._cpu: dict | None = None       # sums and maxima of the 68000's cycles and instructions

    def add(self, record: FieldRecord) -> None:
        """Account for one field."""
        self.fields += 1
        for kind in record.faults:
            self._faults[kind] += 1
        if record.skipped:
            self.skipped += 1
            return
        self.overruns += bool(record.overrun)
        self.errors += record.error is not None
        self.torn_reads += record.torn_reads
        self.torn_fields += record.torn_reads > 0
        self.reads += record.reads
        self.centres += record.centres
        self._probes[record.probes] += 1
        self._probe_sum += record.probes
        self._time_sum += record.time_used_ns
        self._time_max = max(self._time_max, record.time_used_ns)
        self._times[record.time_used_ns] += 1
        cpu = getattr(record, "cpu", None)
        if cpu:
            c = self._cpu
            if c is None:
                c = self._cpu = {"n": 0, "cycles_sum": 0, "cycles_max": 0,
                                 "instructions_sum": 0, "instructions_max": 0}
            c["n"] += 1
            c["cycles_sum"] += cpu["cycles"]
            c["cycles_max"] = max(c["cycles_max"], cpu["cycles"])
            c["instructions_sum"] += cpu["instructions"]
            c["instructions_max"] = max(c["instructions_max"], cpu["instructions"])

    @property
    def analysed(self) -> int:
        """Fields analysed (not skipped)."""
        return self.fields - self.skipped

    def probes_percentile(self, q: float) -> int:
        """Nearest-rank percentile ``q`` (0 < q <= 100) of probes per analysed field."""
        return _percentile(self._probes, self.analysed, q)

    def time_percentile_ns(self, q: float) -> int:
        """Nearest-rank percentile ``q`` (0 < q <= 100) of analysis time per analysed field, ns."""
        return _percentile(self._times, self.analysed, q)

    def to_json(self) -> dict[str, Any]:
        """The summary as a dict (later versions add keys, never rename them)."""
        n = self.analysed
        return {
            "fields": self.fields,
            "analysed": n,
            "skipped": self.skipped,
            "budget_ms": FIELD_NS / 1e6,
            "budget_probes": self._costs.budget_probes(),
            "centre_cost_probes": self._costs.centre_cost_probes(),
            "overruns": self.overruns,
            "errors": self.errors,
            "torn_reads": self.torn_reads,
            "torn_fields": self.torn_fields,
            "reads": self.reads,
            "centres": self.centres,
            "probes_per_field": {
                "max": max(self._probes) if n else 0,
                "mean": round(self._probe_sum / n, 6) if n else 0.0,
                "p99": self.probes_percentile(99),
            },
            "time_per_field_ms": {
                "max": self._time_max / 1e6,
                "mean": round(self._time_sum / n / 1e6, 6) if n else 0.0,
                "p99": self.time_percentile_ns(99) / 1e6,
            },
            "fault_fields": dict(sorted(self._faults.items())),
            **({} if self._cpu is None else {"cpu": self._cpu_json()}),
        }

    def _cpu_json(self) -> dict[str, Any]:
        c = self._cpu
        n = c["n"]
        return {"cycles_per_field": {"max": c["cycles_max"], "mean": round(c["cycles_sum"] / n, 3)},
                "instructions_per_field": {"max": c["instructions_max"],
                                           "mean": round(c["instructions_sum"] / n, 3)}}


def _percentile(histogram: Counter, n: int, q: float) -> int:
    """Nearest-rank percentile ``q`` of the ``n`` values counted in ``histogram`` (0 if none)."""
    if n == 0:
        return 0
    rank = max(1, math.ceil(q / 100 * n))
    seen = 0
    for v in sorted(histogram):
        seen += histogram[v]
        if seen >= rank:
            return v
    return max(histogram)  # pragma: no cover


def describe_program(program: Any) -> dict[str, Any]:
    """A JSON description of a program: its ``describe()`` if it has one, else its name."""
    d = getattr(program, "describe", None)
    if callable(d):
        out = d()
        if isinstance(out, dict):
            return out
    name = getattr(program, "__qualname__", None) or type(program).__qualname__
    module = getattr(program, "__module__", None) or type(program).__module__
    return {"name": f"{module}.{name}"}


class Rig:
    """The emulated rig, ready to run an analysis program on a scene.

    Parameters
    ----------
    scene : Scene
        What the camera films.
    camera : Camera, optional
        Default ``Camera()`` (interline sensor, no jitter, no noise).
    digimax : Digimax, optional
        Default ``Digimax()`` (threshold 128).
    costs : CostTable, optional
        Default: the paper's table.
    overrun : {"abandon", "late", "skip"}
        What an analysis that needs more than 20 ms does (see the module).
    seed : int
        Seed of the camera's jitter and noise.
    faults : Faults, optional
        Faults of the tape and bus to inject (default: none; see the module).
    timing : optional
        The 68000 timing (:class:`vme_sim.m68k.timing.CpuTiming`); default
        the cost table.
    deadline : {"policy", "race"}
        Where an analysis's time ends (see the module; default ``"policy"``).

    Examples
    --------
    >>> from vme_sim.scene.builtin import MovingMarkers
    >>> from vme_sim.programs import GridProgram
    >>> rig = Rig(MovingMarkers())
    >>> recs = list(rig.run(GridProgram(), fields=2))
    >>> [r.probes <= rig.costs.budget_probes() for r in recs]
    [True, True]
    """

    def __init__(self, scene: Scene, camera: Camera | None = None, digimax: Digimax | None = None,
                 costs: CostTable | None = None, overrun: str = "abandon", seed: int = 0,
                 faults: Faults | None = None, timing=None, deadline: str = "policy") -> None:
        if not isinstance(scene, Scene):
            raise TypeError(f"scene must be a Scene (markers, extras, params, marker_names, "
                            f"background), got {scene!r}")
        if camera is not None and not isinstance(camera, Camera):
            raise TypeError(f"camera must be a Camera, got {camera!r}")
        if digimax is not None and not isinstance(digimax, Digimax):
            raise TypeError(f"digimax must be a Digimax, got {digimax!r}")
        if costs is not None and not isinstance(costs, CostTable):
            raise TypeError(f"costs must be a CostTable, got {costs!r}")
        if overrun not in OVERRUN_MODES:
            raise ValueError(f"overrun must be one of {', '.join(OVERRUN_MODES)}, got {overrun!r}")
        if deadline not in DEADLINE_MODES:
            raise ValueError(f"deadline must be one of {', '.join(DEADLINE_MODES)}, "
                             f"got {deadline!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        if faults is not None and not isinstance(faults, Faults):
            raise TypeError(f"faults must be a Faults, got {faults!r}")
        if timing is not None and not callable(getattr(timing, "bind", None)):
            raise TypeError(f"timing must be a timing source such as "
                            f"vme_sim.m68k.timing.CpuTiming, got {timing!r}")
        self.faults = faults if faults is not None else NO_FAULTS
        self.timing = timing
        self.scene = scene
        self.camera = camera if camera is not None else Camera()
        self.digimax = digimax if digimax is not None else Digimax()
        self.costs = costs if costs is not None else CostTable()
        self.overrun = overrun
        self.deadline = deadline
        self.seed = seed

    def render(self, k: int):
        """Field ``k`` as stored: uint8 array (FIELD_ROWS, FIELD_COLS)."""
        return self.digimax.capture(self.camera, self.scene, k, self.seed)[0]

    def header(self, program: Any, fields: int) -> dict[str, Any]:
        """The log header of a run of ``program`` over ``fields`` fields (no wall-clock time)."""
        return {"costs": self.costs.as_ms(), "scene": self.scene.params(),
                "camera": self.camera.params(), "digimax": self.digimax.params(),
                "seed": self.seed, "overrun": self.overrun, "deadline": self.deadline,
                "program": describe_program(program), "fields": fields,
                "faults": self.faults.params(),
                "timing": self.timing.params() if self.timing is not None else
                {"timing": "cost-table"}}

    def run(self, program: Program, fields: int, log: str | os.PathLike | None = None,
            events: list | None = None) -> Iterator[FieldRecord]:
        """Run ``program`` on ``fields`` fields; yield one :class:`FieldRecord` each, streaming.

        Parameters
        ----------
        program : callable
            ``program(port, info) -> dict``.  With a ``burst(shape)`` method (see
            :mod:`vme_sim.replay`) each field, but a stale one, is first offered to the
            port as that one burst, and ``program`` is called where the port refuses
            it (on the cost table's host, with no ``events``).
        fields : int
            Number of fields (>= 0); 50 a second.
        log : path-like, optional
            Write a log (see :mod:`vme_sim.log`); it appears only when the
            run has been consumed to the end.
        events : list, optional
            Collects ``(start_ns, step_ns, count, op, field)`` for every
            charge, for timelines (see :mod:`vme_sim.timeline`).

        Raises
        ------
        ValueError
            For a bad ``fields`` or an unwritable ``log`` path, at once.
        """
        if not callable(program):
            raise TypeError(f"program must be callable (port, info) -> dict, got {program!r}")
        if isinstance(fields, bool) or not isinstance(fields, int) or fields < 0:
            raise ValueError(f"fields must be a whole number >= 0, got {fields!r}")
        if log is not None:
            check_writable(log)
        prepare_coverage()
        return self._run(program, fields, log, events)

    def _run(self, program, fields, log, events) -> Iterator[FieldRecord]:
        if log is None:
            yield from self._fields(program, fields, events)
            return
        with LogWriter(log, self.header(program, fields)) as writer:
            for rec in self._fields(program, fields, events):
                writer.write(rec)
                yield rec

    def _fields(self, program, fields: int, events) -> Iterator[FieldRecord]:
        camera, scene, digimax, seed = self.camera, self.scene, self.digimax, self.seed
        faults = self.faults
        any_faults = faults.any              # a Faults is frozen: the same for the whole run
        truths: dict[int, dict] = {}
        flipped: dict[int, int] = {}

        luts = {bytes(digimax.lut): digimax}     # the digitiser for each table the CPU loaded

        def digitiser() -> Digimax:
            """The Digimax with the LUT its register holds now (the 68000 timings' CPU)."""
            reg = getattr(bound, "lut_register", None)
            if reg is None:
                return digimax
            key = bytes(reg)
            d = luts.get(key)
            if d is None:
                d = luts[key] = Digimax(lut=np.frombuffer(key, np.uint8))
            return d

        def source(k: int):
            arrival = faults.arrival(k) if any_faults else "ok"
            if arrival == "ok":
                data, truth = digitiser().capture(camera, scene, k, seed)
                if k < fields:
                    truths[k] = truth
            elif arrival == "black":         # the sync came, the picture did not
                data = field_image()
                data.fill(int(digitiser().convert(0.0)))
            else:                            # "hold", "vsync": nothing is written
                return None
            n = faults.flip(k, data) if faults.bitflip_rate else 0
            if n and k < fields:
                flipped[k] = n
            return data

        def injected(k: int, port=None) -> dict:
            out = {}
            arrival = faults.arrival(k)
            if arrival == "vsync":
                out["vsync"] = 1
            elif arrival != "ok":
                out["dropout"] = 1
            n = flipped.pop(k, 0)
            if n:
                out["bitflip"] = n
            if port is not None and port.bus_timeouts:
                out["bus_timeout"] = port.bus_timeouts
            return out

        last = []                            # the memory of the field written before

        def memory_of(k: int) -> int:
            """The memory-select register as the 68000 left it, else the alternation."""
            regs = getattr(getattr(bound, "cpu", None), "registers_digimax", None)
            if regs is not None and regs.pop("selected", False):
                m = regs["control"] & 1
            else:
                m = k & 1 if not last else 1 - last[0]
            last[:] = [m]
            return m

        clock = Clock()
        fs = Framestore(source, memory_of if self.timing is not None else None)
        host = Host(fs, clock, self.costs, faults, self.timing, self.deadline)
        race = self.deadline == "race"
        bound = host._timing                 # the 68000 timings: the host loads the LUT at boot
        if getattr(bound, "lut_register", None) is not None:
            bound.lut_register[:] = digimax.lut.tobytes()
        timed = self.timing is not None
        mode = self.overrun
        # the program's work on a field as one burst, where it has one (vme_sim.replay): on the
        # cost table's host with no timeline; a stale field always goes to the program
        prepare = getattr(program, "burst", None)
        work = (prepare((FIELD_ROWS, FIELD_COLS)) if callable(prepare) and not timed
                and events is None else None)
        k = 0
        while k < fields:
            start = field_start_ns(k)
            deadline = field_start_ns(k + 2)
            clock.advance_to(field_start_ns(k + 1))
            a_start = clock.now_ns
            mem = fs.memory(k)
            held = fs.held(mem, k & 1, a_start)
            info = _made(FieldInfo, {"index": k, "parity": k & 1, "memory": mem,
                                     "start_ns": start, "analysis_start_ns": a_start,
                                     "deadline_ns": deadline, "held_field": held})
            port = host.port(mem, k & 1, k, deadline, mode, events)
            error = None
            if work is not None and (held is None or held >= k) and port.burst(work):
                result = work.result()
            else:
                try:
                    result = program(port, info)
                except (BusError, FieldDeadline) as exc:
                    error = f"{type(exc).__name__}: {exc}"
                    result = {}
            if result is None:
                result = {}
            if not isinstance(result, dict):
                raise TypeError(f"program {describe_program(program)} returned "
                                f"{type(result).__name__}, not a dict")
            end = clock.now_ns
            counts = dict(port.counts)
            truth = truths.pop(k, None)
            if truth is None:
                truth = camera.truth(scene, k)
            for old in [j for j in truths if j < k]:
                del truths[old]
            yield _made(FieldRecord, {
                "field": k, "parity": k & 1, "memory": mem, "start_ns": start,
                "analysis_start_ns": a_start, "analysis_end_ns": end, "deadline_ns": deadline,
                "time_used_ns": end - a_start, "probes": counts.get("probe", 0),
                "reads": port.reads, "centres": counts.get("centre", 0), "counts": counts,
                "overrun": bool(port.deadline_hit or (port.torn_reads > 0 if race
                                                      else end > deadline)),
                "skipped": False, "torn_reads": port.torn_reads, "error": error,
                "truth": truth, "result": result,
                "faults": injected(k, port) if any_faults else {},
                "cpu": port.cpu_stats if timed else {}})
            for old in [j for j in flipped if j < k]:
                del flipped[old]
            k += 1
            if mode == "skip" and end > deadline:
                # skip every field whose analysis could not start on time
                while k < fields and field_start_ns(k + 1) < end:
                    truth = truths.pop(k, None) or camera.truth(scene, k)
                    s = field_start_ns(k)
                    yield FieldRecord(
                        field=k, parity=k & 1, memory=fs.memory(k), start_ns=s,
                        analysis_start_ns=field_start_ns(k + 1),
                        analysis_end_ns=field_start_ns(k + 1),
                        deadline_ns=field_start_ns(k + 2), time_used_ns=0, probes=0, reads=0,
                        centres=0, counts={}, overrun=False, skipped=True, torn_reads=0,
                        error=None, truth=truth, result={},
                        faults=injected(k) if any_faults else {})
                    k += 1
