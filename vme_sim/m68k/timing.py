"""A second timing source for the host: every operation of the analysis run as 68000 code.

With the default timing the host charges each operation from the cost table.
With :class:`CpuTiming` (``fir-rig run --timing m68k``) the host's port is a
:class:`CpuHostPort`: the same clock, deadline, counts, torn reads and overrun
modes as :class:`vme_sim.host.HostPort`, but each ``scan`` is the ``probe``
routine and each chord ``run`` the ``run`` routine of ``programs/fir.s``,
executed on the emulated MC68000 over the field the Framestore-7 memory holds
at that moment, and the clock advances by the cycles they take at the CPU's
clock (wait states and bus timeouts included).  A centre's own code around its
six runs and an exclusion test are charged as the cycles their routines take,
measured once (:func:`vme_sim.m68k.port.routine_costs`).

Time stays integer: the port counts cycles, and the clock is moved to
``start + floor(cycles * 1000 / MHz)`` ns after every routine.  A routine
that ends past the deadline in mode ``"abandon"`` is cut off there (its
answer lost, the 68000 interrupted), its reads counted.

Per-cycle tearing.  Every read of a routine sees what the video has written
by the cycle of that read.  A routine is run at full speed on the field as it
stands when it starts; when the memory holds still until the routine's last
cycle (:meth:`vme_sim.host.HostPort._stable`) that is exact.  Otherwise --
the video is writing the next field of the memory while the routine runs --
the routine is run again one instruction at a time
(:meth:`vme_sim.m68k.port.FirRoutines.stepped`): before each instruction the
row its read would touch is made what :meth:`vme_sim.framestore.Framestore.shown`
says that row shows at the instruction's first cycle (wait states of the reads
before it included), so a torn read arises from cycle time.  A read's time is
the start of the instruction that makes it (each routine reads at most one
Framestore byte an instruction).  With the race deadline (``deadline="race"``,
mode ``"abandon"``) the first read of a row that shows a newer field than the
one analysed stops the routine there: its cycles up to that instruction are
charged, the clock stands at the read's time and
:class:`vme_sim.errors.RaceLost` is raised.

Operations with no routine (bounds checks, arc points, diameter checks,
centres of gravity, plain reads) raise ValueError; so does a host with bus
timeouts injected (the 68000's own bus errors are decoded from the address).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..host import HostPort
from ..video import FIELD_COLS, FIELD_ROWS, row_written_ns
from .bus import FIELD_ROW_BYTES, FRAMESTORE
from .port import bus_error

__all__ = ["CpuTiming", "CpuHostPort", "MHZ_RANGE", "WAIT_RANGE", "TIMEOUT_RANGE"]

MHZ_RANGE = (1.0, 50.0)
"""Clock rates accepted (MHz); the 68000 was sold at 4 to 16.67 MHz."""
WAIT_RANGE = (0, 64)
"""Wait states per Framestore-7 access accepted."""
TIMEOUT_RANGE = (1, 100_000)
"""Bus-timer timeouts accepted, in cycles."""


@dataclass(frozen=True)
class CpuTiming:
    """Time the analysis by 68000 code on an emulated MC68000.

    Parameters
    ----------
    mhz : float
        The CPU's clock, 1 to 50 MHz (default 8).
    wait_states : int
        Extra cycles of every Framestore-7 access, 0 to 64 (default 0).
    timeout_cycles : int
        The VME bus timer: cycles before an access no board answers ends in a
        bus error, 1 to 100000 (default 128, 16 us at 8 MHz).
    """

    mhz: float = 8.0
    wait_states: int = 0
    timeout_cycles: int = 128

    def __post_init__(self) -> None:
        m = self.mhz
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m) \
                or not MHZ_RANGE[0] <= m <= MHZ_RANGE[1]:
            raise ValueError(f"mhz must be from {MHZ_RANGE[0]:g} to {MHZ_RANGE[1]:g}, got {m!r}")
        for name, rng in (("wait_states", WAIT_RANGE), ("timeout_cycles", TIMEOUT_RANGE)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not rng[0] <= v <= rng[1]:
                raise ValueError(f"{name} must be a whole number from {rng[0]} to {rng[1]}, "
                                 f"got {v!r}")

    def params(self) -> dict:
        """For the log header and the summary."""
        return {"timing": "m68k", "cpu_mhz": self.mhz, "wait_states": self.wait_states,
                "timeout_cycles": self.timeout_cycles}

    def bind(self, host) -> "_Bound":
        """The CPU this timing drives for ``host`` (made once per run)."""
        return _Bound(self, host)


class _Bound:
    """One CPU and its measured routine costs, serving one host."""

    def __init__(self, timing: CpuTiming, host) -> None:
        from .cpu import M68000
        from .port import FirRoutines, routine_costs
        from .programs import fir_program

        if host._faults is not None:
            raise ValueError("the 68000 timing decodes bus errors from the address; injected "
                             "bus timeouts cannot be combined with it")
        self.timing = timing
        self.cpu = M68000(fir_program(), wait_states=timing.wait_states,
                          timeout_cycles=timing.timeout_cycles)
        self.costs = routine_costs(self.cpu)
        self.routines = FirRoutines(self.cpu)
        self.model = instruction_model(self.cpu)
        self.loaded = (None, None)       # (memory, field data object) in the CPU's memory

    @property
    def lut_register(self) -> bytearray:
        """The Digimax-7's LUT as the CPU's bus holds it (the rig digitises with it)."""
        return self.cpu.registers_digimax["lut"]

    def port(self, host, memory, parity, field, deadline_ns, overrun, events) -> "CpuHostPort":
        if not self.cpu.current:             # another 68000 took the core: make ours again
            lut = bytes(self.lut_register)
            type(self).__init__(self, self.timing, host)
            self.lut_register[:] = lut
        return CpuHostPort(host, memory, parity, field, deadline_ns, overrun, events, self)


def instruction_model(cpu) -> dict:
    """Instructions each routine executes, as measured by stepping it in known cases.

    ``probe``: ``a * points + b``; ``run``: ``a * white + b`` plus ``limit`` more when
    it stops at its limit rather than at a black pixel; ``centre`` and ``exclusion``:
    the instructions a centre adds around its runs, and one exclusion area's.
    """
    mem = np.frombuffer(cpu.memories[0], np.uint8).reshape(-1, FIELD_COLS)
    saved = mem[100:104, 0:20].copy()
    mem[100:104, 0:20] = 0
    mem[100, 1:3] = 255                  # two white pixels right of (line 100, pixel 0)
    base = FRAMESTORE[0].base
    ram = cpu.ram

    def steps(routine, regs):
        return cpu.call(routine, regs, trace=True).instructions

    for i in range(2):
        ram.w16(0x10000 + 4 * i, 60)
        ram.w16(0x10002 + 4 * i, 5 + i)
    p1 = steps("probe", {"D0": 0, "D1": 0, "D2": 0, "A0": 0x10000, "A1": base})
    p2 = steps("probe", {"D0": 0, "D1": 0, "D2": 1, "A0": 0x10000, "A1": base})
    start = base + 100 * 384
    r0 = steps("run", {"A2": start + 5, "D5": 1, "D6": 5})       # black at once
    r2 = steps("run", {"A2": start, "D5": 1, "D6": 5})           # two white, then black
    r2l = steps("run", {"A2": start, "D5": 1, "D6": 2})          # two white, at the limit
    mem[100:104, 0:20] = saved
    from .port import centre_and_area_instructions
    own, area = centre_and_area_instructions(cpu)
    return {"probe": (p2 - p1, p1 - (p2 - p1)), "run": ((r2 - r0) / 2, r0, r2l - r2),
            "centre": own, "exclusion": area}


class CpuHostPort(HostPort):
    """The host's port with every read done by 68000 code (see the module's docstring).

    Attributes (besides :class:`~vme_sim.host.HostPort`'s)
    -------------------------------------------------------
    cycles : int
        CPU cycles used by this field's analysis (wait states and timeouts included).
    instructions : int
        Instructions executed.
    """

    def __init__(self, host, memory, parity, field, deadline_ns, overrun, events,
                 bound: _Bound) -> None:
        super().__init__(host, memory, parity, field, deadline_ns, overrun, events)
        self._b = bound
        self._mhz = bound.timing.mhz
        self._cpu = bound.cpu
        self._fbase = FRAMESTORE[memory].base + FIELD_COLS * parity
        self.cycles = 0
        self.instructions = 0

    @property
    def cpu_stats(self) -> dict:
        """This field's cycles and instructions, for the rig's record."""
        return {"cycles": self.cycles, "instructions": self.instructions}

    # bursts and the fast verbs read the cost table's prices: never on this port
    def snapshot(self):
        return None

    def settle(self, ops, reads) -> bool:
        return False

    def _load(self) -> bool:
        """Put the field as it stands now into the CPU's memory (if it changed).

        False, loading nothing, when the memory is being written now (or, with
        the race deadline, shows a newer field): the routine is then stepped.
        """
        st = self._stable(self._clock.now_ns, self._clock.now_ns)
        if st is None:
            return False
        data, seen = st
        self._seen = seen
        if self._b.loaded != (self.memory, id(data)):
            self._b.loaded = (self.memory, id(data))
            view = np.frombuffer(self._cpu.memories[self.memory], np.uint8).reshape(-1, FIELD_COLS)
            view[self.parity::2] = data
        return True

    def _ns(self, cycles: int) -> int:
        """The clock time after ``cycles`` more cycles than the port has used."""
        return self.start_ns + math.floor((self.cycles + cycles) * 1000 / self._mhz)

    def _routine(self, routine: str, regs, fast: tuple, offset):
        """Run ``routine``: ``(cycles, reads, register, fault, torn)``, or RaceLost.

        ``fast`` is its run at full speed on the field as loaded when it started
        (None when the memory was changing then); ``offset(j)`` the byte offset
        from the field's base of read ``j``.  When the memory changes before the
        routine's last cycle, the routine is run instruction by instruction
        (see the module).
        """
        now = self._clock.now_ns
        if fast is not None and self._stable(now, self._ns(fast[0])) is not None:
            return (*fast, fast[1] if self._seen > self.field else 0)
        fs, memory, parity, field = self._fs, self.memory, self.parity, self.field
        view = np.frombuffer(self._cpu.memories[memory], np.uint8).reshape(-1, FIELD_COLS)
        self._b.loaded = (None, None)          # rows of several fields from now on
        rows_loaded: dict = {}
        asked: dict = {}
        torn: dict = {}
        last = [None]

        def before(cyc: int, j: int) -> bool:
            off = offset(j)
            row, byte = divmod(off, FIELD_ROW_BYTES)
            if not (0 <= row < FIELD_ROWS and byte < FIELD_COLS):
                torn[j] = False           # a line of the other parity, or no Framestore there
                return False
            t = self._ns(cyc)
            got = asked.get(j)
            if got is not None and got[0] == row and t < got[2]:
                shown = got[1]            # the row cannot change before got[2]
            else:
                shown = int(fs.shown(memory, parity, [row], t)[0])
                # the next field of these lines writes the row at the earliest then
                asked[j] = (row, shown, row_written_ns(shown + 2, row) if shown >= 0 else t + 1)
            if rows_loaded.get(row) != shown:
                vals, _ = fs.read_rows(memory, parity, np.full(FIELD_COLS, row),
                                       np.arange(FIELD_COLS), t)
                view[2 * row + parity] = vals
                rows_loaded[row] = shown
            torn[j] = shown > field
            last[0] = (cyc, row, byte, t, shown)
            return self._race and torn[j]

        cycles, reads, out, fault, stopped = self._b.routines.stepped(routine, regs(), before)
        if stopped is not None:
            cyc, row, byte, t, shown = last[0]
            self.cycles += cyc
            self.instructions += stopped
            self.counts["probe" if routine == "probe" else "pixel"] += reads
            self.reads += reads
            self._clock.advance_to(t)
            raise self._lost(row, byte, t, shown)
        return cycles, reads, out, fault, sum(1 for j in range(reads) if torn.get(j))

    def _spend(self, op: str, cycles: int, reads: int, instructions: int, torn: int) -> None:
        """Advance the clock to the cycles used; cut off at the deadline in mode abandon."""
        now = self._clock.now_ns
        self.cycles += cycles
        self.instructions += instructions
        end = self.start_ns + math.floor(self.cycles * 1000 / self._mhz)
        self.counts[op] += reads
        self.reads += reads
        self.torn_reads += torn
        if self._events is not None:
            self._events.append((now, end - now, 1, op, self.field))
        if self._abandon and end > self.deadline_ns:
            raise self._deadline(op, 0)
        self._clock.advance_to(end)

    def scan(self, rows, cols, op: str = "probe") -> int:
        """Index of the first white point of the list, or -1: the ``probe`` routine."""
        if op != "probe":
            raise ValueError(f"a 68000 scan does 'probe', not {op!r}")
        if len(rows) == 0:
            return -1
        routines = self._b.routines
        n = len(rows)
        fast = routines.probe(rows, cols, self._fbase) if self._load() else None
        if fast is not None:
            fast = (*fast[:2], 0xFFFF if fast[2] < 0 else n - 1 - fast[2], fast[3])
        offs = (np.asarray(rows, np.int64) * FIELD_ROW_BYTES + np.asarray(cols, np.int64)).tolist()
        cycles, reads, left, fault, torn = self._routine(
            "probe", lambda: routines.probe_regs(rows, cols, self._fbase), fast,
            lambda j: offs[j])
        found = -1 if left == 0xFFFF else n - 1 - left
        a, b = self._b.model["probe"]
        self._spend("probe", cycles, reads, a * reads + b, torn)
        if fault is not None:
            raise bus_error(fault, f" (field {self.field}, memory {self.memory})")
        return found

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        """White pixels stepping from (row, col), at most ``limit``: the ``run`` routine."""
        routines = self._b.routines
        fast = routines.run(self._fbase, row, col, drow, dcol, limit) if self._load() else None
        start = int(row) * FIELD_ROW_BYTES + int(col)
        step = int(drow) * FIELD_ROW_BYTES + int(dcol)
        cycles, reads, count, fault, torn = self._routine(
            "run", lambda: routines.run_regs(self._fbase, row, col, drow, dcol, limit), fast,
            lambda j: start + step * (j + 1))
        per, base, at_limit = self._b.model["run"]
        self._spend("pixel", cycles, reads,
                    int(base + per * count + (at_limit if count == limit else 0)), torn)
        if fault is not None:
            raise bus_error(fault, f" (field {self.field}, memory {self.memory})")
        return count

    def read(self, rows, cols, op: str = "pixel"):
        raise ValueError(f"plain reads ('{op}': centres of gravity, diameter checks) have no "
                         f"68000 routine; use the cost-table timing for them")

    def charge(self, op: str, count: int = 1) -> None:
        """``centre`` and ``exclusion_check`` as their routines' cycles."""
        costs = self._b.costs
        if op not in costs:
            raise ValueError(f"'{op}' has no 68000 routine (the 68000 timing runs scans, chord "
                             f"runs, centres and exclusion tests); use the cost-table timing")
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise ValueError(f"count must be a whole number >= 0, got {count!r}")
        if count == 0:
            return
        ins = self._b.model["centre" if op == "centre" else "exclusion"] * int(count)
        self.cycles += costs[op] * int(count)
        self.instructions += ins
        self.counts[op] += int(count)
        end = self.start_ns + math.floor(self.cycles * 1000 / self._mhz)
        if self._abandon and end > self.deadline_ns:
            raise self._deadline(op, 0)
        self._clock.advance_to(end)
