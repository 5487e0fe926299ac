"""Stored fields analysed in video time: field by field, or a whole trace in one call.

:func:`replay` runs an analysis program on fields that were digitised
before (the arrays :meth:`vme_sim.rig.Rig.render` gives) as the rig runs it
on live video, without the camera and the digitiser: field ``k`` is written
into memory ``k % 2`` of a Framestore-7 and analysed through a
:class:`vme_sim.host.HostPort` from the start of field ``k + 1`` (or when the
previous analysis ended, if later) to its deadline at the start of field
``k + 2``, every operation charged from the cost table on one clock.  Only
the fields given are ever written, so a late analysis reads no newer field.

Batches.  A program may offer ``batch(fields)``: its work on every field,
counted, done on the fields' bytes in one call (for FIR,
:meth:`fir.program.FirProgram.batch`).  The object it returns has

``ops``
    ``{op: int array (n,)}``, the operations done on each field, one after
    another;
``pixel_reads``
    int array (n,), how many of them read a pixel;
``compiled``
    bool array (n,), False for a field it did not do;
``result(i)``
    field ``i``'s output, as ``program(port, info)`` returns it.

:func:`replay` with ``batch=True`` then charges each field from its counts,
as :meth:`vme_sim.host.HostPort.settle` would, all at once: the field's
analysis takes the sum of its operations' costs from its start, and it is
accepted when in mode ``"abandon"`` that sum ends by the deadline (in the
other modes it always is: nothing overwrites a stored field).  Every other
field -- one the batch did not do, or one that would meet the deadline -- is
run field by field through the port's verbs, from the same clock time, as
without a batch.  The times, counts and results are then those of the field
by field run, exactly (``tests/test_batch.py``).

Bursts.  A program may also offer ``burst(shape)``: its work on one field
prepared once for the run (for FIR, :meth:`fir.program.FirProgram.burst`), or
None.  Field by field, the replay then offers each field to one port, made
once and :meth:`~vme_sim.host.HostPort.reset` for every field, as one
:meth:`~vme_sim.host.HostPort.burst` (snapshot, the work, settle); where the
port accepts, the field's result is ``work.result()``, charged exactly as the
port's verbs would; where it refuses (a read outside the picture, the
deadline, a memory being written), the program is called on that port as on
a new one.  The times, counts and results are the same either way
(``tests/test_replay_burst.py``).

The race deadline (``deadline="race"``, :mod:`vme_sim.rig`).  Then a stored
field does get overwritten: before field ``k`` is analysed, field ``k + 2``
(when given) is written too, so that it reaches memory ``k % 2`` line by line
from the start of field ``k + 2`` on, as on the rig, and an analysis in mode
``"abandon"`` stops at its first read of a row already overwritten.  A field
is charged from its batch counts only when its work ends before the first
row of field ``k + 2`` is written (before then no read can show a newer
field, so the counts are exactly what the verbs charge); every other field
goes through the verbs.  Analyses start when the one before ends, if later.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .clock import Clock
from .costs import OPERATIONS, CostTable
from .framestore import Framestore
from .host import DEADLINE_MODES, OVERRUN_MODES, Host
from .rig import FieldInfo, _made
from .video import FIELD_COLS, FIELD_NS, FIELD_ROWS, field_start_ns, row_written_ns

__all__ = ["Replay", "replay"]

_SHAPE = (FIELD_ROWS, FIELD_COLS)
_UINT8 = np.dtype(np.uint8)


@dataclass(frozen=True, eq=False)
class Replay:
    """The outcome of :func:`replay`, field by field.

    Attributes
    ----------
    results : sequence
        The program's output for each field (a ``{"centres": {}, "failed": text}``
        dict where a bus error or the deadline escaped the program).
    start_ns, elapsed_ns : ndarray of int64, shape (n,)
        When each analysis started, and the virtual time it used.
    probes, reads, torn_reads : ndarray of int64, shape (n,)
        Probes charged, pixels read, and pixels read that showed a newer field.
    deadline_hit : ndarray of bool, shape (n,)
        Where a charge was stopped at the deadline (mode ``"abandon"``).
    batched : ndarray of bool, shape (n,)
        Where the field was charged from the program's batch counts.
    """

    results: Sequence
    start_ns: np.ndarray
    elapsed_ns: np.ndarray
    probes: np.ndarray
    reads: np.ndarray
    torn_reads: np.ndarray
    deadline_hit: np.ndarray
    batched: np.ndarray


class _Results(Sequence):
    """The results of a batched replay, made from the batch only when asked for."""

    def __init__(self, work, fallback: dict, n: int) -> None:
        self._work, self._fallback, self._n = work, fallback, n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"field {i} of {self._n}")
        hit = self._fallback.get(i)
        return hit if hit is not None else self._work.result(i)


def _check(fields, costs, overrun, deadline="policy") -> tuple[list, CostTable]:
    if deadline not in DEADLINE_MODES:
        raise ValueError(f"deadline must be one of {', '.join(DEADLINE_MODES)}, got {deadline!r}")
    if costs is None:
        costs = CostTable()
    elif not isinstance(costs, CostTable):
        raise TypeError(f"costs must be a CostTable, got {costs!r}")
    if overrun not in OVERRUN_MODES:
        raise ValueError(f"overrun must be one of {', '.join(OVERRUN_MODES)}, got {overrun!r}")
    if isinstance(fields, np.ndarray) and fields.ndim == 3:
        if fields.shape[1:] != (FIELD_ROWS, FIELD_COLS) or fields.dtype != np.uint8:
            raise ValueError(f"fields must be uint8 fields of shape {(FIELD_ROWS, FIELD_COLS)}, "
                             f"got {fields.dtype} {fields.shape}")
        return fields, costs
    out = list(fields)
    for k, f in enumerate(out):
        if f.__class__ is np.ndarray and f.dtype is _UINT8 and f.shape == _SHAPE:
            continue                                  # the usual field, checked at once
        if not isinstance(f, np.ndarray) or f.shape != (FIELD_ROWS, FIELD_COLS) \
                or f.dtype != np.uint8:
            raise ValueError(f"fields[{k}] must be a uint8 array of shape "
                             f"{(FIELD_ROWS, FIELD_COLS)}, got "
                             f"{getattr(f, 'dtype', type(f).__name__)} {getattr(f, 'shape', '')}")
    return out, costs


class _FieldByField:
    """The reference: one Framestore-7, one clock, a port a field.

    A program with a ``burst(shape)`` (see :func:`replay`) is first offered each
    field as one burst on a port made once and reset field after field; where
    the port refuses it the program is called on that port, as on a new one.
    """

    def __init__(self, program, costs: CostTable, overrun: str, fields,
                 deadline: str = "policy") -> None:
        self.fs = Framestore()
        self.clock = Clock()
        self.host = Host(self.fs, self.clock, costs, deadline=deadline)
        self.program = program
        self.overrun = overrun
        self.fields = fields
        self.n = len(fields)
        self.ahead = 2 if deadline == "race" else 0     # fields written before an analysis
        prepare = getattr(program, "burst", None)
        self.work = prepare((FIELD_ROWS, FIELD_COLS)) if callable(prepare) else None
        self.port = None if self.work is None else self.host.port(0, 0, -1, 0, overrun)

    def write_to(self, k: int) -> None:
        """Write every stored field up to ``k`` not written yet."""
        fs = self.fs
        for j in range(fs.next_field, min(k, len(self.fields) - 1) + 1):
            fs.write(j, self.fields[j])

    def run(self, k: int, not_before_ns: int = 0) -> tuple:
        """Field ``k``: ``(result, start, elapsed, probes, reads, torn, deadline_hit)``."""
        fs = self.fs
        due = k + self.ahead
        nxt = fs.next_field
        if nxt <= due:
            if nxt == due and due < self.n:     # the usual case: one field due
                fs.write(due, self.fields[due])
            else:
                self.write_to(due)
        clock = self.clock
        t0 = k * FIELD_NS                                  # field_start_ns(k)
        deadline = t0 + 2 * FIELD_NS
        start = t0 + FIELD_NS
        start = clock.advance_to(start if start >= not_before_ns else not_before_ns)
        port = self.port
        if port is None:
            port = self.host.port(k & 1, k & 1, k, deadline, self.overrun)
        else:
            port.reset(k & 1, k & 1, k, deadline)
            if port.burst(self.work):
                return (self.work.result(), start, clock.now_ns - start,
                        port.counts.get("probe", 0), port.reads, port.torn_reads,
                        port.deadline_hit)
        try:
            res = self.program(port, _made(FieldInfo, {
                "index": k, "parity": k & 1, "memory": k & 1, "start_ns": t0,
                "analysis_start_ns": start, "deadline_ns": deadline, "held_field": None}))
        except (IndexError, TimeoutError) as exc:    # bus error / deadline not caught
            res = {"centres": {}, "failed": str(exc)}
        return (res, start, clock.now_ns - start, port.counts.get("probe", 0), port.reads,
                port.torn_reads, port.deadline_hit)


def replay(fields, program, costs: CostTable | None = None, overrun: str = "abandon", *,
           batch: bool = True, deadline: str = "policy") -> Replay:
    """Analyse stored fields 0..n-1 with ``program`` in video time, as the rig does.

    Parameters
    ----------
    fields : sequence of ndarray of uint8, shape (FIELD_ROWS, FIELD_COLS), or one array (n, ...)
        The stored fields, (row, col) in field lines and pixels; kept, not copied.
    program : callable
        ``program(port, info) -> result``, as for :meth:`vme_sim.rig.Rig.run`;
        with a ``batch`` method it may be charged from counts (module docstring).
    costs : CostTable, optional
        The cost table (default: the paper's).
    overrun : {"abandon", "late", "skip"}
        The ports' overrun mode (``"skip"`` charges as ``"late"``: fields are
        not skipped here).
    batch : bool
        Use the program's ``batch`` where it has one (default).  False runs
        every field through the port's verbs: the reference.
    deadline : {"policy", "race"}
        Where an analysis's time ends (module docstring; default ``"policy"``).

    Returns
    -------
    Replay

    Raises
    ------
    ValueError, TypeError
        For a field of the wrong shape or type, a bad ``costs``, ``overrun`` or ``deadline``.
    """
    fields, costs = _check(fields, costs, overrun, deadline)
    n = len(fields)
    start = np.zeros(n, np.int64)
    elapsed = np.zeros(n, np.int64)
    probes = np.zeros(n, np.int64)
    reads = np.zeros(n, np.int64)
    torn = np.zeros(n, np.int64)
    hit = np.zeros(n, bool)
    batched = np.zeros(n, bool)
    work = None
    if batch and n and callable(getattr(program, "batch", None)):
        work = program.batch(fields)
    if work is None:
        run = _FieldByField(program, costs, overrun, fields, deadline).run
        outs = [run(k) for k in range(n)]
        if not n:
            return Replay([], start, elapsed, probes, reads, torn, hit, batched)
        cols = tuple(zip(*outs))                      # each item of the fields' tuples
        start, elapsed, probes, reads, torn = np.array(cols[1:6], np.int64)
        return Replay(list(cols[0]), start, elapsed, probes, reads, torn,
                      np.array(cols[6], bool), batched)
    # each field's analysis time from its counts, in integer ns
    cost = np.zeros(n, np.int64)
    for op, counts in work.ops.items():
        if op not in OPERATIONS:
            raise ValueError(f"program.batch counted an unknown operation {op!r}")
        cost += np.asarray(counts, np.int64) * costs.ns(op)
    ks = np.arange(n, dtype=np.int64)
    earliest = field_start_ns(1) + ks * (field_start_ns(1) - field_start_ns(0))
    due = earliest + (field_start_ns(1) - field_start_ns(0))
    ok = np.asarray(work.compiled, bool).copy()
    if deadline == "race":
        return _race(fields, program, costs, overrun, work, cost, earliest, ok,
                     (start, elapsed, probes, reads, torn, hit, batched))
    if overrun == "abandon":
        # every analysis ends by its deadline, the start of the next field's analysis
        ok &= earliest + cost <= due
        start[:] = earliest
    fallback: dict = {}
    ref = None                   # the field-by-field reference, made if a field needs it
    prev_end = 0                 # end of the analysis before the stretch being charged
    k0 = 0
    for k in [*np.flatnonzero(~ok).tolist(), n]:
        if k > k0:               # fields k0..k-1 charged from their counts
            seg = slice(k0, k)
            if overrun != "abandon":
                # start_j = max(earliest_j, end_{j-1}): a running maximum over prefix sums
                before = np.concatenate(([0], np.cumsum(cost[seg])[:-1]))
                lead = np.maximum.accumulate(np.maximum(earliest[seg],
                                                        np.where(ks[seg] == k0, prev_end, 0))
                                             - before)
                start[seg] = lead + before
            prev_end = int(start[k - 1] + cost[k - 1])
        if k == n:
            break
        if ref is None:
            ref = _FieldByField(program, costs, overrun, fields)
        out = ref.run(k, prev_end)   # the reference's memory holds every field before k
        fallback[k] = out[0]
        start[k], elapsed[k], probes[k], reads[k], torn[k], hit[k] = out[1:]
        prev_end = int(start[k] + elapsed[k])
        k0 = k + 1
    batched[:] = ok
    elapsed[ok] = cost[ok]
    probes[ok] = np.asarray(work.ops.get("probe", np.zeros(n, np.int64)))[ok]
    reads[ok] = np.asarray(work.pixel_reads)[ok]
    return Replay(_Results(work, fallback, n), start, elapsed, probes, reads, torn, hit, batched)


def _race(fields, program, costs, overrun, work, cost, earliest, ok, arrays) -> Replay:
    """:func:`replay` of a batch with the race deadline: field after field (see the module).

    A field the batch did is charged from its counts when its work, from when
    it starts, ends before field ``k + 2`` writes its first row (or no field
    ``k + 2`` is given); the others go through the reference.
    """
    start, elapsed, probes, reads, torn, hit, batched = arrays
    n = len(fields)
    ref = _FieldByField(program, costs, overrun, fields, "race")
    fallback: dict = {}
    prev_end = 0
    first_row = row_written_ns(2, 0) - field_start_ns(0)     # field k + 2's row 0, from field k
    pixel_reads = np.asarray(work.pixel_reads)
    probe_ops = np.asarray(work.ops.get("probe", np.zeros(n, np.int64)))
    for k in range(n):
        s = max(int(earliest[k]), prev_end)
        c = int(cost[k])
        if ok[k] and (k + 2 >= n or s + c < field_start_ns(k) + first_row):
            start[k], elapsed[k], probes[k], reads[k] = s, c, probe_ops[k], pixel_reads[k]
            batched[k] = True
        else:
            out = ref.run(k, prev_end)
            fallback[k] = out[0]
            start[k], elapsed[k], probes[k], reads[k], torn[k], hit[k] = out[1:]
        prev_end = int(start[k] + elapsed[k])
    return Replay(_Results(work, fallback, n), start, elapsed, probes, reads, torn, hit, batched)
