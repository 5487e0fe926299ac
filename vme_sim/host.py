"""The 68000 host: one clock, one cost table, and the port an analysis program reads through.

The analysis program never sees memory or time.  It gets a :class:`HostPort`
(the same methods as :class:`fir.port.PixelPort`: ``shape``, ``scan``,
``run``, ``read``, ``charge``) that reads one field of the Framestore-7 at the
host's virtual time and charges every operation from the cost table by
advancing the clock:

* ``scan``: ``op`` (default ``probe``) for each point read, up to and
  including the first white one; point ``i`` is read at ``now + i*cost``;
* ``run``: ``pixel`` for each pixel read, the terminating black one included;
* ``read``: ``op`` (default ``pixel``) for each point;
* ``charge(op, count)``: ``count * cost(op)``;
* ``scan_at(points, ref_row, ref_col, start)``: exactly ``scan`` of the
  points ``points.rows + ref_row``, ``points.cols + ref_col`` from index
  ``start`` on (same charges, same times);
* ``run2(row, col, horizontal, limit_neg, limit_pos)``: exactly the two
  runs to the left and right (or up and down) of (row, col), one after the
  other (same charges, same times, one event each).

The last two are the fast verbs of :mod:`fir.port`: while the memory does
not change under the reads (:meth:`Framestore.stable`), they read the
memory's bytes with no numpy call per point; otherwise they fall back on
``scan`` and ``run``, which read every point at its own virtual time.

A burst is the fastest way through, the way an emulator lets a CPU run a
time slice and settles its clock at the end:

* ``snapshot()``: the field's bytes as every read sees them now (or None);
* ``settle(ops, reads)``: charge ``ops`` (``{op: count}``), done one after
  another from now, of which ``reads`` read the snapshot -- accepted only
  when the memory holds still and, in mode ``"abandon"``, the deadline is not
  passed over the whole time they take.  Then every read would have seen the
  snapshot and no charge would have stopped, so the clock, counts and reads
  end exactly where the verbs above would leave them.  Refused, nothing
  changes and the caller does the work again with those verbs.
* ``burst(work)``: both in one call, with ``work`` run on the snapshot's
  pixels in between, for a caller that analyses field after field on one
  port (:meth:`HostPort.reset` between fields).

Field coordinates (row, col) map to memory line ``2*row + parity``.  A read
outside the memory raises :class:`vme_sim.errors.BusError` after charging
the points before it.  In overrun mode ``"abandon"`` a charge that would pass
the field's deadline stops at the deadline and raises
:class:`vme_sim.errors.FieldDeadline` (a scan reads only the points that
fit); in modes ``"late"`` and ``"skip"`` the port lets time run past it.

The race deadline.  With a host made with ``deadline="race"``, a port in mode
``"abandon"`` has no deadline in time: it stops at the first read that shows
a newer field than ``field`` (a row the next field of the memory has already
overwritten), with :class:`vme_sim.errors.RaceLost` (a FieldDeadline), after
charging the reads before it; the clock stands at that read's time.  Which
field a row shows at a time is one question, answered by
:meth:`Framestore.shown` (and :meth:`Framestore.stable` for a whole field):
the fast verbs and bursts run only on a memory that holds ``field`` or an
older one (a stable memory showing a newer field counts as not stable), so
every read that could lose the race goes through :meth:`HostPort._account`,
which decides it.  In modes ``"late"`` and ``"skip"`` the port is the
policy's: such reads count as torn.

Bus timeouts (:mod:`vme_sim.faults`).  With a host made with faults whose
``bus_timeout_rate`` is above zero, the accesses of a field that time out
are drawn for its port (:class:`vme_sim.faults.AccessTimeouts`, numbered by
``reads``).  A verb that comes to such an access charges the points before
it as usual, then ``bus_timeout`` (the bus timer's wait and the bus-error
exception; stopped at the deadline in mode ``"abandon"``) in place of it,
and raises :class:`BusError` saying "bus timeout".  The fast verbs and
:meth:`HostPort.settle` refuse work that would reach such an access, so the
plain verbs do it and every count stays exact.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2, 3.9 and 4.
"""

from __future__ import annotations

from collections import Counter
from operator import itemgetter, mul

import numpy as np

from .clock import Clock
from .costs import OPERATIONS, CostTable
from .errors import BusError, FieldDeadline, RaceLost
from .faults import Faults
from .framestore import Framestore, image_bytes
from .video import FIELD_COLS, FIELD_ROWS, MEMORY_LINES

__all__ = ["Host", "HostPort", "OVERRUN_MODES", "DEADLINE_MODES"]

OVERRUN_MODES: tuple[str, ...] = ("abandon", "late", "skip")
"""What happens when an analysis needs more than its field time; see :mod:`vme_sim.rig`."""
DEADLINE_MODES: tuple[str, ...] = ("policy", "race")
"""Where a field's analysis time ends: at the start of the next field of its memory
(``"policy"``) or at the first read of a row that field has overwritten (``"race"``);
see :mod:`vme_sim.rig`."""

_H = FIELD_ROWS
_W = FIELD_COLS

_POINTS: dict[int, tuple] = {}
"""Per point set given to :meth:`HostPort.scan_at` (by id, holding the object): its
offsets as arrays, as flat offsets in a field line of ``_W`` pixels, and its extent."""
_POINTS_MAX = 256
"""Point sets kept at most (the cache is emptied when full, bounding its memory)."""
_NO_TIMEOUT = 1 << 62
"""The number of the next access that times out when none does."""
_nonzero = itemgetter(1)
"""An ``(op, count)`` pair's count: true when not zero."""


class Counts(Counter):
    """The operations a port charged, by name: a :class:`collections.Counter`.

    Made without Counter's own ``__init__`` (written in Python), since a port is
    made for every field.
    """

    __slots__ = ()
    __init__ = dict.__init__


def _points_entry(points) -> tuple:
    """``(points, rows, cols, flat, rmin, rmax, cmin, cmax, n)`` of a point set (cached)."""
    rows = np.asarray(points.rows)
    cols = np.asarray(points.cols)
    if rows.ndim != 1 or rows.shape != cols.shape:
        raise ValueError(f"points.rows and points.cols must be 1-D of one length, got shapes "
                         f"{rows.shape} and {cols.shape}")
    rows = rows.astype(np.intp)
    cols = cols.astype(np.intp)
    n = len(rows)
    if n:
        rmin, rmax = int(rows.min()), int(rows.max())
        cmin, cmax = int(cols.min()), int(cols.max())
    else:
        rmin = rmax = cmin = cmax = 0
    entry = (points, rows, cols, (rows * _W + cols).tolist(), rmin, rmax, cmin, cmax, n)
    if not (np.asarray(points.rows).flags.writeable or np.asarray(points.cols).flags.writeable):
        if len(_POINTS) >= _POINTS_MAX:
            _POINTS.clear()
        _POINTS[id(points)] = entry
    return entry


def _ends(buf: memoryview, row: int, col: int, horizontal: bool, limit_neg: int,
          limit_pos: int, _H: int = _H, _W: int = _W) -> tuple[int, int] | None:
    """White pixels on both sides of (row, col) in a field's bytes, or None.

    None when (row, col) is outside, or when a run would leave the field
    before meeting a black pixel or its limit (:meth:`HostPort.run` then
    raises the bus error at the right pixel).
    """
    if not (0 <= row < _H and 0 <= col < _W):
        return None
    base = row * _W + col
    neg = pos = 0
    if horizontal:
        if limit_neg:
            a = limit_neg if limit_neg <= col else col
            j = buf[base - a:base].tobytes().rfind(0)
            if j >= 0:
                neg = a - 1 - j
            elif a == limit_neg:
                neg = a
            else:
                return None
        if limit_pos:
            a = limit_pos if col + limit_pos < _W else _W - 1 - col
            j = buf[base + 1:base + 1 + a].tobytes().find(0)
            if j >= 0:
                pos = j
            elif a == limit_pos:
                pos = a
            else:
                return None
        return neg, pos
    if limit_neg:
        a = limit_neg if limit_neg <= row else row
        if a:
            stop = base - _W * (a + 1)
            j = buf[base - _W:stop if stop >= 0 else None:-_W].tobytes().find(0)
        else:
            j = -1
        if j >= 0:
            neg = j
        elif a == limit_neg:
            neg = a
        else:
            return None
    if limit_pos:
        a = limit_pos if row + limit_pos < _H else _H - 1 - row
        j = buf[base + _W:base + _W * (a + 1):_W].tobytes().find(0)
        if j >= 0:
            pos = j
        elif a == limit_pos:
            pos = a
        else:
            return None
    return neg, pos


class Host:
    """The 68000 with its clock and cost table, attached to a framestore.

    Parameters
    ----------
    framestore : Framestore
        The memories the host reads.
    clock : Clock, optional
        The run's clock (a new one at 0 if omitted; never a global one).
    costs : CostTable, optional
        Cost of each operation (default: the paper's table).
    faults : Faults, optional
        Only its ``bus_timeout_rate`` and ``seed`` matter here (default: none).
    timing : optional
        Another timing source than the cost table: an object with ``bind(host)``
        returning one with ``port(host, memory, parity, field, deadline_ns,
        overrun, events)`` (:class:`vme_sim.m68k.timing.CpuTiming`: the 68000's
        cycles).  Default: every operation charged from ``costs``.
    deadline : {"policy", "race"}
        Where an analysis in overrun mode ``"abandon"`` stops: at its port's
        ``deadline_ns`` (``"policy"``, the default) or at its first read of a
        row a newer field has overwritten (``"race"``; see the module).
    """

    def __init__(self, framestore: Framestore, clock: Clock | None = None,
                 costs: CostTable | None = None, faults: Faults | None = None,
                 timing=None, deadline: str = "policy") -> None:
        if not isinstance(framestore, Framestore):
            raise TypeError(f"framestore must be a Framestore, got {framestore!r}")
        if clock is not None and not isinstance(clock, Clock):
            raise TypeError(f"clock must be a Clock, got {clock!r}")
        if costs is not None and not isinstance(costs, CostTable):
            raise TypeError(f"costs must be a CostTable, got {costs!r}")
        if faults is not None and not isinstance(faults, Faults):
            raise TypeError(f"faults must be a Faults, got {faults!r}")
        if deadline not in DEADLINE_MODES:
            raise ValueError(f"deadline must be one of {', '.join(DEADLINE_MODES)}, "
                             f"got {deadline!r}")
        self._deadline = deadline
        self._faults = faults if faults is not None and faults.bus_timeout_rate else None
        self._fs = framestore
        self._clock = clock if clock is not None else Clock()
        self._costs = costs if costs is not None else CostTable()
        self._cost_ns = {op: self._costs.ns(op) for op in OPERATIONS}
        self._timing = None if timing is None else timing.bind(self)

    @property
    def clock(self) -> Clock:
        """The host's clock."""
        return self._clock

    @property
    def costs(self) -> CostTable:
        """The host's cost table."""
        return self._costs

    @property
    def deadline(self) -> str:
        """``"policy"`` or ``"race"``: where an abandoned analysis stops."""
        return self._deadline

    @property
    def framestore(self) -> Framestore:
        """The memories the host reads."""
        return self._fs

    def budget_probes(self) -> int:
        """Probes that fit in one field time (200 with the paper's table)."""
        return self._costs.budget_probes()

    def centre_cost_probes(self) -> float:
        """Cost of a centre in probes (5 with the paper's table)."""
        return self._costs.centre_cost_probes()

    def port(self, memory: int, parity: int, field: int, deadline_ns: int,
             overrun: str = "abandon", events: list | None = None) -> "HostPort":
        """A port on field ``field`` held in ``memory`` (lines of ``parity``), due at ``deadline_ns``.

        Parameters
        ----------
        memory : int
            0 or 1.
        parity : int
            0 or 1; field row ``r`` is memory line ``2*r + parity``.
        field : int
            The field being analysed (reads showing a newer one count as torn).
        deadline_ns : int
            End of the analysis time.
        overrun : {"abandon", "late", "skip"}
            ``"abandon"``: stop at the deadline with :class:`FieldDeadline`;
            otherwise let time run on.
        events : list, optional
            If given, the port appends ``(start_ns, step_ns, count, op, field)``
            for every charge (for timelines).
        """
        if (memory.__class__ is int and parity.__class__ is int and field.__class__ is int
                and deadline_ns.__class__ is int and 0 <= memory <= 1 and 0 <= parity <= 1
                and overrun in OVERRUN_MODES):       # the usual call: plain ints, all valid
            if self._timing is not None:
                return self._timing.port(self, memory, parity, field, deadline_ns, overrun,
                                         events)
            return HostPort(self, memory, parity, field, deadline_ns, overrun, events)
        if memory not in (0, 1) or isinstance(memory, bool):
            raise ValueError(f"memory must be 0 or 1, got {memory!r}")
        if parity not in (0, 1) or isinstance(parity, bool):
            raise ValueError(f"parity must be 0 or 1, got {parity!r}")
        if overrun not in OVERRUN_MODES:
            raise ValueError(f"overrun must be one of {', '.join(OVERRUN_MODES)}, got {overrun!r}")
        if isinstance(deadline_ns, bool) or not isinstance(deadline_ns, (int, np.integer)):
            raise ValueError(f"deadline_ns must be a whole number of ns, got {deadline_ns!r}")
        if self._timing is not None:
            return self._timing.port(self, int(memory), int(parity), int(field),
                                     int(deadline_ns), overrun, events)
        return HostPort(self, int(memory), int(parity), int(field), int(deadline_ns), overrun, events)


class HostPort:
    """A :class:`fir.port.PixelPort` on one field of the Framestore-7, charging virtual time.

    Made by :meth:`Host.port`.  Coordinates are (row, col) in field lines and
    pixels; a pixel is white when non-zero.

    Attributes
    ----------
    counts : Counts
        Operations charged, by name (a :class:`collections.Counter`).
    reads : int
        Pixels read, of every kind.
    torn_reads : int
        Pixels read that showed a newer field than ``field``.
    deadline_hit : bool
        True once a charge was stopped at the deadline (mode ``"abandon"``),
        or a read lost the race (deadline ``"race"``).
    race_lost : RaceLost or None
        The read that lost the race (deadline ``"race"``, mode ``"abandon"``).
    bus_timeouts : int
        Accesses that timed out (injected faults).
    start_ns : int
        Clock time when the port was made.
    """

    __slots__ = ("_fs", "_clock", "_cost", "_abandon", "_events", "_c_data", "_c_seen",
                 "_c_from", "_c_until", "_c_buf", "_pixel_ns", "_snap", "memory", "parity", "field",
                 "deadline_ns", "overrun", "counts", "reads", "torn_reads", "deadline_hit",
                 "start_ns", "_berr", "_berr_at", "bus_timeouts", "_race", "race_lost",
                 "_faults", "_burst_costs")

    def __init__(self, host: Host, memory: int, parity: int, field: int, deadline_ns: int,
                 overrun: str, events: list | None) -> None:
        self._fs = host._fs          # Host's own fields (one module): no property calls
        self._clock = host._clock
        self._cost = cost = host._cost_ns
        self._faults = host._faults
        race = host._deadline == "race"
        self._abandon = overrun == "abandon" and not race     # a deadline in time
        self._race = overrun == "abandon" and race            # stop at the first torn read
        self._events = events
        self.overrun = overrun
        self._pixel_ns = cost["pixel"]
        self._burst_costs: tuple = ((), ())     # (ops, their costs) of the last burst()
        self._begin(memory, parity, field, deadline_ns)

    def _begin(self, memory: int, parity: int, field: int, deadline_ns: int) -> None:
        """Everything that belongs to one field: nothing charged, nothing read yet."""
        self.race_lost: RaceLost | None = None
        self.memory = memory
        self.parity = parity
        self.field = field
        self.deadline_ns = deadline_ns
        self.counts: Counts = Counts()
        self.reads = 0
        self.torn_reads = 0
        self.deadline_hit = False
        self.start_ns = self._clock.now_ns
        # the memory as it stands over [_c_from, _c_until): the fast path of reads
        self._c_data = None
        self._c_seen = -1
        self._c_from = 0
        self._c_until = 0
        self._c_buf: memoryview | None = None    # _c_data as flat bytes (for the fast verbs)
        self._snap: tuple | None = None     # (now_ns, data, bytes) of the last snapshot()
        # the accesses that time out (faults): the number of the next one, by reads
        f = self._faults
        self._berr = None if f is None else f.timeouts(field)
        self._berr_at = _NO_TIMEOUT if self._berr is None else self._berr.next
        self.bus_timeouts = 0

    def reset(self, memory: int, parity: int, field: int, deadline_ns: int) -> None:
        """Make this port what ``host.port(memory, parity, field, deadline_ns, overrun)`` would.

        The same host, overrun mode and event list; every count, cache and
        time of the field before is dropped, and the port starts at the
        clock's time now.  Cheaper than a new port for a caller that analyses
        field after field (:func:`vme_sim.replay.replay`) and keeps no port.

        Raises
        ------
        ValueError
            For a ``memory`` or ``parity`` other than 0 or 1, or a ``deadline_ns``
            or ``field`` that is not a whole number.
        """
        if not (memory.__class__ is int and parity.__class__ is int and field.__class__ is int
                and deadline_ns.__class__ is int and 0 <= memory <= 1 and 0 <= parity <= 1):
            for name, v in (("memory", memory), ("parity", parity)):
                if v not in (0, 1) or isinstance(v, bool):
                    raise ValueError(f"{name} must be 0 or 1, got {v!r}")
            for name, v in (("field", field), ("deadline_ns", deadline_ns)):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                    raise ValueError(f"{name} must be a whole number, got {v!r}")
            memory, parity, field, deadline_ns = int(memory), int(parity), int(field), \
                int(deadline_ns)
        self._begin(memory, parity, field, deadline_ns)

    # -- protocol ------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of a field: (FIELD_ROWS, FIELD_COLS)."""
        return (_H, _W)

    @property
    def elapsed_ns(self) -> int:
        """Virtual time used since the port was made."""
        return self._clock.now_ns - self.start_ns

    @property
    def now_ns(self) -> int:
        """The host's current virtual time."""
        return self._clock.now_ns

    def _cost_of(self, op: str) -> int:
        try:
            return self._cost[op]
        except KeyError:
            raise ValueError(f"unknown operation {op!r}; known: {', '.join(OPERATIONS)}") from None

    def _fit(self, now: int, c: int) -> int | None:
        """Operations of cost ``c`` that fit before the deadline (None: unlimited)."""
        if not self._abandon or c == 0:
            return None
        room = self.deadline_ns - now
        return room // c if room > 0 else 0

    def _deadline(self, op: str, done: int) -> FieldDeadline:
        self._clock.advance_to(self.deadline_ns)
        self.deadline_hit = True
        return FieldDeadline(f"field {self.field}: deadline at {self.deadline_ns} ns reached "
                             f"after {done} '{op}' of this call")

    def _bus(self, row: int, col: int) -> BusError:
        return BusError(f"bus error: field ({row}, {col}) is memory {self.memory} line "
                        f"{2 * row + self.parity}, pixel {col}, outside the {MEMORY_LINES} x "
                        f"{FIELD_COLS} memory")

    def _timeout(self, row: int, col: int) -> BusError:
        """The access at (row, col) timed out: charge the wait, draw the next timeout."""
        self._berr.passed()
        self._berr_at = self._berr.next
        self.bus_timeouts += 1
        self.charge("bus_timeout")          # FieldDeadline if the wait passes the deadline
        return BusError(f"bus error: bus timeout reading field ({row}, {col}), memory "
                        f"{self.memory} line {2 * row + self.parity}, pixel {col}: no "
                        f"acknowledge before the bus timer ran out")

    def _lost(self, row: int, col: int, t_ns: int, shown: int) -> RaceLost:
        """The next read, of (row, col) at ``t_ns``, showed field ``shown``: the race is lost."""
        self.deadline_hit = True
        self.race_lost = RaceLost(self.field, self.reads + 1, row, col, t_ns, shown)
        return self.race_lost

    def _account(self, op: str, now: int, c: int, used: int, seen, where) -> None:
        """Charge ``used`` reads of ``op`` from ``now``, read ``c`` ns apart, which showed ``seen``.

        ``seen`` is the field every read showed (an int) or each one's (an
        array); ``where(i)`` is read ``i``'s (row, col).  With the race
        deadline the first read showing a newer field than ``field`` is not
        done: the reads before it are charged and :class:`RaceLost` raised.
        """
        field = self.field
        if self._race and used:
            if seen.__class__ is int:
                j = 0 if seen > field else -1
            else:
                torn = seen[:used] > field
                j = int(torn.argmax()) if torn.any() else -1
            if j >= 0:
                if j:
                    self._account(op, now, c, j, seen, where)
                row, col = where(j)
                raise self._lost(row, col, now + j * c,
                                 seen if seen.__class__ is int else int(seen[j]))
        if c:
            self._clock.advance(used * c)
        self.counts[op] += used
        self.reads += used
        if seen.__class__ is int:
            if seen > field:
                self.torn_reads += used
        else:
            self.torn_reads += int(np.count_nonzero(seen[:used] > field))
        if self._events is not None:
            self._events.append((now, c, used, op, field))

    def _stable(self, t_lo: int, t_hi: int):
        """(data, seen) if the field's lines do not change over [t_lo, t_hi], else None."""
        if self._c_data is not None and self._c_from <= t_lo and t_hi < self._c_until:
            return self._c_data, self._c_seen
        st = self._fs.stable(self.memory, self.parity, t_lo, t_hi)
        if st is None or (self._race and st[1] > self.field):
            return None         # being written, or (race) every read of it loses the race
        if st[0] is not self._c_data:
            self._c_buf = None
        self._c_data, self._c_seen, self._c_until = st
        self._c_from = t_lo
        return st[0], st[1]

    def _bytes(self, t_lo: int, t_hi: int) -> memoryview | None:
        """The field's lines as flat bytes (row-major) if they do not change over [t_lo, t_hi].

        A memoryview of the framestore's array, not a copy.
        """
        if self._c_data is None or not (self._c_from <= t_lo and t_hi < self._c_until):
            if self._stable(t_lo, t_hi) is None:
                return None
        b = self._c_buf
        if b is None:
            d = self._c_data
            if not d.flags.c_contiguous:
                d = np.ascontiguousarray(d)
            b = self._c_buf = memoryview(d).cast("B")
        return b

    def _get(self, rows: np.ndarray, cols: np.ndarray, now: int, c: int):
        n = len(rows)
        st = self._stable(now, now + c * (n - 1 if n else 0))
        if st is not None:
            return st[0][rows, cols], st[1]
        return self._fs.read_rows(self.memory, self.parity, rows, cols, now, c)

    def scan(self, rows, cols, op: str = "probe") -> int:
        """Read points in order until the first white one; return its index or -1.

        Charges ``op`` for each point read, the hit included; point ``i`` is
        read at ``now + i*cost(op)``.  Raises :class:`BusError` at the first
        point outside the memory (after charging the points before it) and,
        in mode ``"abandon"``, :class:`FieldDeadline` when the next point
        would pass the deadline (after reading the points that fit).
        """
        try:
            c = self._cost[op]
        except (KeyError, TypeError):
            c = self._cost_of(op)
        if rows.__class__ is not np.ndarray or rows.dtype != np.intp:
            rows = np.asarray(rows, dtype=np.intp)
        if cols.__class__ is not np.ndarray or cols.dtype != np.intp:
            cols = np.asarray(cols, dtype=np.intp)
        if rows.ndim != 1 or rows.shape != cols.shape:
            raise ValueError(f"rows and cols must be 1-D of one length, got shapes {rows.shape} "
                             f"and {cols.shape}")
        n = rows.shape[0]
        now = self._clock.now_ns
        m = n
        if self._abandon and c:
            room = self.deadline_ns - now
            fit = room // c if room > 0 else 0
            if fit < m:
                m = fit
        out = -1
        if m:
            if m < n:
                r, cc = rows[:m], cols[:m]
            else:
                r, cc = rows, cols
            if r.view(np.uintp).max() >= _H or cc.view(np.uintp).max() >= _W:
                bad = (r < 0) | (r >= _H) | (cc < 0) | (cc >= _W)
                out = int(bad.argmax())
                m = out
                r, cc = r[:m], cc[:m]
        tmo = self._berr_at - self.reads < m       # an access of these times out
        if tmo:
            m = self._berr_at - self.reads
            out = -1
            r, cc = rows[:m], cols[:m]
        if m:
            t_hi = now + c * (m - 1)
            if self._c_data is not None and self._c_from <= now and t_hi < self._c_until:
                vals = self._c_data[r, cc]
                seen = self._c_seen
            else:
                st = self._stable(now, t_hi)
                if st is not None:
                    vals = st[0][r, cc]
                    seen = st[1]
                else:
                    vals, seen = self._fs.read_rows(self.memory, self.parity, r, cc, now, c)
            b = vals.tobytes()
            i = m - len(b.lstrip(b"\x00"))              # index of the first white point
            used = m if i == m else i + 1
            self._account(op, now, c, used, seen, lambda j: (int(r[j]), int(cc[j])))
            if i < m:
                return i
        if m == n:
            return -1
        if tmo:
            raise self._timeout(int(rows[m]), int(cols[m]))
        if out >= 0:
            raise self._bus(int(rows[out]), int(cols[out]))
        raise self._deadline(op, m)

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        """Count white pixels stepping from (row, col) by (drow, dcol), at most ``limit``.

        Reads (row + i*drow, col + i*dcol) for i = 1, 2, ... until a black
        pixel or ``limit`` white ones; charges ``pixel`` for each pixel read,
        the black one included.  Raises :class:`BusError` at the first read
        outside the memory, :class:`FieldDeadline` as :meth:`scan`.
        """
        if limit < 0:
            raise ValueError(f"limit must be >= 0, got {limit!r}")
        if limit == 0:
            return 0
        row, col, drow, dcol, limit = int(row), int(col), int(drow), int(dcol), int(limit)
        c = self._cost["pixel"]
        now = self._clock.now_ns
        m = limit
        if self._abandon and c:
            room = self.deadline_ns - now
            fit = room // c if room > 0 else 0
            if fit < m:
                m = fit
        # steps that stay inside the memory
        if drow == 0:
            inside = (1 << 62) if 0 <= row < _H else 0
        elif drow > 0:
            inside = (_H - 1 - row) // drow if 0 <= row + drow < _H else 0
        else:
            inside = row // -drow if 0 <= row + drow < _H else 0
        if dcol == 0:
            ic = (1 << 62) if 0 <= col < _W else 0
        elif dcol > 0:
            ic = (_W - 1 - col) // dcol if 0 <= col + dcol < _W else 0
        else:
            ic = col // -dcol if 0 <= col + dcol < _W else 0
        if ic < inside:
            inside = ic
        bus = inside < m
        if bus:
            m = inside
        tmo = self._berr_at - self.reads < m       # an access of these times out
        if tmo:
            m = self._berr_at - self.reads
            bus = False
        if m:
            t_hi = now + c * (m - 1)
            if self._c_data is not None and self._c_from <= now and t_hi < self._c_until:
                data, seen = self._c_data, self._c_seen
                st = True
            else:
                st = self._stable(now, t_hi)
                if st is not None:
                    data, seen = st
            if st is not None:
                if drow == 0 and dcol:
                    stop = col + dcol * (m + 1)
                    vals = data[row, col + dcol:(stop if stop >= 0 else None):dcol]
                elif dcol == 0 and drow:
                    stop = row + drow * (m + 1)
                    vals = data[row + drow:(stop if stop >= 0 else None):drow, col]
                else:
                    i = np.arange(1, m + 1)
                    vals = data[row + drow * i, col + dcol * i]
            else:
                i = np.arange(1, m + 1)
                vals, seen = self._fs.read_rows(self.memory, self.parity, row + drow * i,
                                                col + dcol * i, now, c)
            j = vals.tobytes().find(b"\x00")
            used = m if j < 0 else j + 1
            self._account("pixel", now, c, used, seen,
                          lambda i: (row + drow * (i + 1), col + dcol * (i + 1)))
            if j >= 0:
                return j
        if m == limit:
            return limit
        if tmo:
            raise self._timeout(row + drow * (m + 1), col + dcol * (m + 1))
        if bus:
            raise self._bus(row + drow * (m + 1), col + dcol * (m + 1))
        raise self._deadline("pixel", m)

    def scan_at(self, points, ref_row: int, ref_col: int, start: int = 0,
                op: str = "probe") -> int:
        """``scan`` of a fixed point set placed at (ref_row, ref_col), from point ``start`` on.

        Exactly ``scan(points.rows[start:] + ref_row, points.cols[start:] + ref_col, op)``
        -- the same points read at the same virtual times, the same charges, events
        and errors -- except that the index returned counts from the first point of
        ``points``: the first white point's index (``>= start``), or -1.

        ``points`` is any object with 1-D integer arrays ``rows`` and ``cols`` (a
        :class:`fir.matrix.SearchMatrix`); when both are read-only the port keeps
        their flat offsets, so the arrays must not change afterwards.  While the
        memory is stable over the points' read times and every point lies inside,
        they are read one by one from the memory's bytes, with no numpy call.
        """
        e = _POINTS.get(id(points))
        if e is None or e[0] is not points:
            e = _points_entry(points)
        n = e[8]
        if start.__class__ is not int:
            if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or start < 0:
                raise ValueError(f"start must be a whole number >= 0, got {start!r}")
            start = int(start)
        elif start < 0:
            raise ValueError(f"start must be a whole number >= 0, got {start!r}")
        m = n - start
        if m <= 0:
            return -1
        c = self._cost.get(op) if op.__class__ is str else None
        if c is None:
            c = self._cost_of(op)
        now = self._clock.now_ns
        if (0 <= ref_row + e[4] and ref_row + e[5] < _H and 0 <= ref_col + e[6]
                and ref_col + e[7] < _W and not (self._abandon and c
                                                  and c * m > self.deadline_ns - now)
                and self.reads + m <= self._berr_at):
            t_hi = now + c * (m - 1)
            if self._c_buf is not None and self._c_from <= now and t_hi < self._c_until:
                buf = self._c_buf
            else:
                buf = self._bytes(now, t_hi)
            if buf is not None:
                base = ref_row * _W + ref_col
                flat = e[3]
                i = start
                while i < n:
                    if buf[base + flat[i]]:
                        break
                    i += 1
                used = i - start + 1 if i < n else m
                if c:
                    self._clock.advance(used * c)
                self.counts[op] += used
                self.reads += used
                if self._c_seen > self.field:
                    self.torn_reads += used
                if self._events is not None:
                    self._events.append((now, c, used, op, self.field))
                return i if i < n else -1
        j = self.scan(e[1][start:] + ref_row, e[2][start:] + ref_col, op)
        return j + start if j >= 0 else -1

    def run2(self, row: int, col: int, horizontal: bool, limit_neg: int,
             limit_pos: int) -> tuple[int, int]:
        """Both runs along a line through (row, col): ``(neg, pos)`` white pixels.

        Exactly ``run(row, col, 0, -1, limit_neg)`` then ``run(row, col, 0, 1,
        limit_pos)`` (``horizontal``), or with steps (-1, 0) and (1, 0) (vertical):
        the same pixels read at the same virtual times, the same charges, events and
        errors (the second run is not made when the first raises).  While the memory
        is stable, each run is one search of the memory's bytes; a run that would
        leave the memory, or a deadline or a change of the memory during the runs,
        is left to :meth:`run`.

        With a ``pixel`` cost above zero the framestore may be asked to write the
        next fields a little earlier than the two runs would (the span of both
        limits is checked at once); what every read sees is the same.
        """
        if limit_neg < 0 or limit_pos < 0:
            bad = limit_neg if limit_neg < 0 else limit_pos
            raise ValueError(f"limit must be >= 0, got {bad!r}")
        c = self._pixel_ns
        now = self._clock.now_ns
        if (row.__class__ is int and col.__class__ is int and limit_neg.__class__ is int
                and limit_pos.__class__ is int
                and self.reads + limit_neg + limit_pos <= self._berr_at):
            if c == 0:
                # free pixels (the default table): the runs take no time, no deadline applies
                buf = self._c_buf
                if buf is None or not self._c_from <= now < self._c_until:
                    buf = self._bytes(now, now)
                if buf is not None:
                    ends = None
                    if horizontal and 0 <= row < _H and limit_neg <= col and col + limit_pos < _W:
                        # the common cases, both runs inside the memory: _ends inlined
                        base = row * _W + col
                        neg = pos = 0
                        if limit_neg:
                            j = buf[base - limit_neg:base].tobytes().rfind(0)
                            neg = limit_neg if j < 0 else limit_neg - 1 - j
                        if limit_pos:
                            j = buf[base + 1:base + 1 + limit_pos].tobytes().find(0)
                            pos = limit_pos if j < 0 else j
                        ends = (neg, pos)
                    elif (not horizontal and 0 <= col < _W and limit_neg <= row
                          and row + limit_pos < _H):
                        base = row * _W + col
                        neg = pos = 0
                        if limit_neg:
                            stop = base - _W * (limit_neg + 1)
                            j = buf[base - _W:stop if stop >= 0 else None:-_W].tobytes().find(0)
                            neg = limit_neg if j < 0 else j
                        if limit_pos:
                            j = buf[base + _W:base + _W * (limit_pos + 1):_W].tobytes().find(0)
                            pos = limit_pos if j < 0 else j
                        ends = (neg, pos)
                    else:
                        ends = _ends(buf, row, col, horizontal, limit_neg, limit_pos)
                    if ends is not None:
                        neg, pos = ends
                        used = (neg + 1 if neg < limit_neg else limit_neg) if limit_neg else 0
                        used2 = (pos + 1 if pos < limit_pos else limit_pos) if limit_pos else 0
                        if used or used2:
                            self.counts["pixel"] += used + used2
                            self.reads += used + used2
                            if self._c_seen > self.field:
                                self.torn_reads += used + used2
                            ev = self._events
                            if ev is not None:
                                if used:
                                    ev.append((now, 0, used, "pixel", self.field))
                                if used2:
                                    ev.append((now, 0, used2, "pixel", self.field))
                        return ends
            elif not (self._abandon and c * (limit_neg + limit_pos) > self.deadline_ns - now):
                total = limit_neg + limit_pos
                t_hi = now + c * (total - 1) if total else now
                if self._c_buf is not None and self._c_from <= now and t_hi < self._c_until:
                    buf = self._c_buf
                else:
                    buf = self._bytes(now, t_hi)
                ends = None if buf is None else _ends(buf, row, col, horizontal, limit_neg,
                                                      limit_pos)
                if ends is not None:
                    neg, pos = ends
                    torn = self._c_seen > self.field
                    ev = self._events
                    for lim, got in ((limit_neg, neg), (limit_pos, pos)):
                        if lim:
                            used = got + 1 if got < lim else lim
                            self.counts["pixel"] += used
                            self.reads += used
                            if torn:
                                self.torn_reads += used
                            if ev is not None:
                                ev.append((now, c, used, "pixel", self.field))
                            now = self._clock.advance(used * c)
                    return ends
        if horizontal:
            return self.run(row, col, 0, -1, limit_neg), self.run(row, col, 0, 1, limit_pos)
        return self.run(row, col, -1, 0, limit_neg), self.run(row, col, 1, 0, limit_pos)

    def read(self, rows, cols, op: str = "pixel") -> np.ndarray:
        """Read every point (bool array of shape (n,), True = white), charging ``op`` for each.

        Raises :class:`BusError` / :class:`FieldDeadline` as :meth:`scan`.
        """
        c = self._cost_of(op)
        rows = np.asarray(rows, dtype=np.intp)
        cols = np.asarray(cols, dtype=np.intp)
        if rows.ndim != 1 or rows.shape != cols.shape:
            raise ValueError(f"rows and cols must be 1-D of one length, got shapes {rows.shape} "
                             f"and {cols.shape}")
        n = rows.shape[0]
        now = self._clock.now_ns
        m = n
        fit = self._fit(now, c)
        if fit is not None and fit < m:
            m = fit
        out = -1
        r, cc = rows[:m], cols[:m]
        if m and (r.view(np.uintp).max() >= _H or cc.view(np.uintp).max() >= _W):
            bad = (r < 0) | (r >= _H) | (cc < 0) | (cc >= _W)
            out = int(bad.argmax())
            m = out
            r, cc = r[:m], cc[:m]
        tmo = self._berr_at - self.reads < m       # an access of these times out
        if tmo:
            m = self._berr_at - self.reads
            r, cc = rows[:m], cols[:m]
        if m:
            vals, seen = self._get(r, cc, now, c)
            self._account(op, now, c, m, seen, lambda j: (int(r[j]), int(cc[j])))
        else:
            vals = np.zeros(0, np.uint8)
        if m == n:
            return vals != 0
        if tmo:
            raise self._timeout(int(rows[m]), int(cols[m]))
        if out >= 0:
            raise self._bus(int(rows[out]), int(cols[out]))
        raise self._deadline(op, m)

    def snapshot(self) -> bytes | bytearray | None:
        """The field's bytes as a read would see them now, row-major; not to be changed.

        Pixel (row, col) is byte ``row * FIELD_COLS + col``.  None when the
        memory is being written at this moment, or when the port records an
        event for every charge (a timeline needs each read's time).  The
        memory's own bytes when the field was written as a
        :func:`~vme_sim.framestore.field_image` (as the Digimax writes them),
        else a copy.  Reading them costs nothing until :meth:`settle`.
        """
        if self._events is not None:
            return None
        now = self._clock.now_ns
        if self._stable(now, now) is None:
            return None
        snap = self._snap
        data = self._c_data
        if snap is None or snap[1] is not data:
            b = image_bytes(data)
            if b is None:
                b = self._bytes(now, now).tobytes()
            snap = (now, data, b)
        elif snap[0] != now:
            snap = (now, data, snap[2])
        self._snap = snap
        return snap[2]

    def _checked(self, ops: dict, reads) -> tuple[dict, int]:
        """``ops`` and ``reads`` as Python ints, or ValueError naming what is wrong."""
        out = {}
        for op, n in ops.items():
            self._cost_of(op)
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
                raise ValueError(f"count of {op!r} must be a whole number >= 0, got {n!r}")
            out[op] = int(n)
        if isinstance(reads, bool) or not isinstance(reads, (int, np.integer)) or reads < 0:
            raise ValueError(f"reads must be a whole number >= 0, got {reads!r}")
        return out, int(reads)

    def settle(self, ops: dict, reads: int) -> bool:
        """Charge the work done on the last :meth:`snapshot`, if it is exactly what the verbs charge.

        Parameters
        ----------
        ops : dict
            ``{op: count}``: the operations done since the snapshot, one after
            another, every one at its cost in the table.
        reads : int
            How many of them read a pixel of the snapshot (``reads``, and
            ``torn_reads`` when the memory holds a newer field than ``field``).

        Returns
        -------
        bool
            True when charged: the clock has not moved since the snapshot, the
            memory does not change from now to the end of the work, no read of
            it times out (faults), and in mode ``"abandon"`` the work ends by
            the deadline.  Otherwise False and nothing is charged.
        """
        cost = self._cost
        total = 0
        try:
            for op, n in ops.items():
                if n.__class__ is not int or n < 0:
                    raise TypeError
                total += cost[op] * n
            if reads.__class__ is not int or reads < 0:
                raise TypeError
        except (TypeError, KeyError):
            ops, reads = self._checked(ops, reads)    # raises ValueError, or whole numbers
            total = sum(cost[op] * n for op, n in ops.items())
        snap = self._snap
        now = self._clock.now_ns
        if snap is None or snap[0] != now:     # no snapshot, or taken before other work
            return False
        if not self._settled(now, snap[1], total, reads):
            return False
        self._snap = (now + total, snap[1], snap[2])      # the snapshot still holds then
        counts = self.counts
        for op, n in ops.items():
            if n:
                counts[op] = counts.get(op, 0) + n
        return True

    def _settled(self, now: int, data, total: int, reads: int) -> bool:
        """Charge ``total`` ns of work from ``now`` of which ``reads`` read ``data``, if the
        verbs would charge it so (:meth:`settle`); the caller adds the counts."""
        if self.reads + reads > self._berr_at:     # one of the reads would time out
            return False
        end = now + total
        if self._abandon and end > self.deadline_ns:
            return False
        if not (self._c_from <= now and end < self._c_until and self._c_data is data):
            if self._stable(now, end) is None or self._c_data is not data:
                return False
        if total:
            self._clock.advance(total)
        self.reads += reads
        if self._c_seen > self.field:
            self.torn_reads += reads
        return True

    def burst(self, work) -> bool:
        """:meth:`snapshot`, ``work`` on the field's pixels, then :meth:`settle`, in one call.

        Parameters
        ----------
        work : callable
            ``work(pixels) -> (counts, reads)`` or None, where ``pixels`` is the
            field as a 1-D uint8 array, pixel (row, col) at ``row * FIELD_COLS +
            col`` (not to be changed); ``counts`` is a sequence whose first
            ``len(work.ops)`` items are the whole numbers >= 0 of each of
            ``work.ops`` (a tuple of operation names, the same every call), done
            one after another from now, and ``reads`` how many of them read a
            pixel.  None: nothing to charge, the caller does the work otherwise.

        Returns
        -------
        bool
            True when the work was charged, exactly as :meth:`settle` charges
            it after :meth:`snapshot`; False when the port gives no snapshot now,
            ``work`` returned None or the port would refuse to settle (then
            nothing was charged).
        """
        cls = self.__class__
        if self._events is not None or (cls is not HostPort and (
                cls.snapshot is not HostPort.snapshot or cls.settle is not HostPort.settle)):
            return False                    # a timeline, or a port that prices reads itself
        now = self._clock.now_ns
        st = self._stable(now, now)
        if st is None:
            return False
        data = st[0]
        if data.flags.c_contiguous:
            pixels = data.reshape(-1)
        else:
            pixels = np.frombuffer(self._bytes(now, now).tobytes(), np.uint8)
        got = work(pixels)
        if got is None:
            return False
        ops = work.ops
        known = self._burst_costs
        if known[0] is not ops:             # a new list of operations: checked once
            known = self._burst_costs = (ops, tuple(self._cost_of(op) for op in ops))
        counts, reads = got
        total = sum(map(mul, counts, known[1]))   # the first len(ops) counts at their costs
        if not self._settled(now, data, total, reads):
            return False
        mine = self.counts
        if mine:
            for op, n in zip(ops, counts):
                if n:
                    mine[op] = mine.get(op, 0) + n
        else:           # nothing counted yet (a port just made or reset): the burst's counts
            dict.update(mine, filter(_nonzero, zip(ops, counts)))     # the zeros left out
        return True

    def charge(self, op: str, count: int = 1) -> None:
        """Account for ``count`` operations ``op`` that read no pixel.

        In mode ``"abandon"`` the operations that fit before the deadline are
        charged and :class:`FieldDeadline` is raised for the rest.
        """
        c = self._cost.get(op) if op.__class__ is str else None
        if c is None:
            c = self._cost_of(op)
        if count.__class__ is not int:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
                raise ValueError(f"count must be a whole number >= 0, got {count!r}")
            count = int(count)
        elif count <= 0:
            if count < 0:
                raise ValueError(f"count must be a whole number >= 0, got {count!r}")
            return
        now = self._clock.now_ns
        done = count
        if self._abandon and c:
            room = self.deadline_ns - now
            fit = room // c if room > 0 else 0
            if fit < count:
                done = fit
        if done:
            self._clock.advance(done * c)
            self.counts[op] += done
            if self._events is not None:
                self._events.append((now, c, done, op, self.field))
        if done < count:
            raise self._deadline(op, done)
