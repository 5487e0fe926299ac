"""A port whose every pixel read is 68000 code: the analysis timed by the instructions it runs.

:class:`CpuPort` offers the verbs of :mod:`vme_sim.host`'s port (``shape``,
``scan``, ``run``, ``charge``) to an analysis program, but does each one by
calling a routine of ``programs/fir.s`` on the emulated MC68000
(:class:`~vme_sim.m68k.cpu.M68000`) over the field held in a Framestore-7
memory of the CPU's bus:

* ``scan(rows, cols)``: the points go into host RAM as (row, col) words and
  ``probe`` scans them; its cycles and Framestore reads are the scan's;
* ``run(row, col, drow, dcol, limit)``: ``run`` along the chord;
* ``charge("centre")``: the centre routine's own instructions around its six
  runs (measured once, by running ``centre`` and taking away the cycles spent
  inside ``run``), since the runs were already done as ``run`` calls;
* ``charge("exclusion_check", n)``: ``n`` areas tested by ``exclusion`` to the
  end (measured once).

The field's time is the cycles used, with wait states, at the CPU's clock:
:attr:`cycles`; :attr:`ns` converts it.  Operations that have no routine
(bounds checks, arc points, diameter checks, centres of gravity, plain
``read``) raise ValueError: a plan needing them cannot be timed this way.

Differences from the cost-table port, all of them the hardware's:

* a column off the picture reads the neighbouring memory line (the Framestore
  is one block of bytes) instead of raising a bus error; only an address no
  board answers faults (:func:`vme_sim.m68k.bus.decode`), and then after the
  bus timer's timeout;
* the routine that passes the deadline finishes (the 68000 is not stopped
  mid-routine); :attr:`over_deadline` says so.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ..errors import BusError
from ..video import FIELD_COLS, FIELD_ROWS
from .bus import FIELD_ROW_BYTES, FRAMESTORE
from .cpu import _END, DATA_BASE, BusFault, M68000

__all__ = ["CpuPort", "FirRoutines", "routine_costs", "centre_and_area_instructions", "bus_error"]

_OUT = 0x00F000
_MAX_POINTS = (0x070000 - DATA_BASE) // 4


def _measure(cpu: M68000) -> dict:
    """Cycles and instructions of a centre's own code and of one exclusion area, measured."""
    prog = cpu.program
    run_lo, run_hi = prog.entry("run"), prog.entry("centre")
    mem = np.frombuffer(cpu.memories[0], np.uint8).reshape(-1, FIELD_COLS)
    saved = mem[200:230, 100:140].copy()
    mem[200:230, 100:140] = 255                      # a white block on both parities
    call = cpu.call("centre", {"D0": 107, "D1": 120, "A1": FRAMESTORE[0].base, "D3": 5, "D4": 5,
                               "A4": _OUT}, trace=True)
    mem[200:230, 100:140] = saved
    own = [c for off, c in call.steps if not run_lo <= off < run_hi]
    ram = cpu.ram
    ram.w16(DATA_BASE, 100)
    ram.w16(DATA_BASE + 2, 100)
    ram.w16(DATA_BASE + 4, 20)
    ram.w16(DATA_BASE + 6, 22)
    ram.w16(DATA_BASE + 8, 400)
    ram.w16(DATA_BASE + 10, 484)
    ram.w32(DATA_BASE + 12, (20 * 22) ** 2)
    ram.w_block(DATA_BASE + 16, bytes(ram.r_block(DATA_BASE, 16)))
    # the point is in both areas' boxes but outside their ellipses: each is tested to the end
    one = cpu.call("exclusion", {"D0": 118, "D1": 120, "A0": DATA_BASE, "D7": 0}, trace=True)
    two = cpu.call("exclusion", {"D0": 118, "D1": 120, "A0": DATA_BASE, "D7": 1}, trace=True)
    return {"centre": (sum(own), len(own)),
            "exclusion_check": (two.cpu_cycles - one.cpu_cycles,
                                two.instructions - one.instructions)}


def routine_costs(cpu: M68000) -> dict[str, int]:
    """Cycles of the parts a port charges as a block: a centre's own code, one exclusion area.

    Measured by running the routines on ``cpu`` (wait states do not enter: neither
    part reads the Framestore).
    """
    return {op: cyc for op, (cyc, _) in _measure(cpu).items()}


def centre_and_area_instructions(cpu: M68000) -> tuple[int, int]:
    """Instructions of a centre's own code and of one exclusion area, measured."""
    m = _measure(cpu)
    return m["centre"][1], m["exclusion_check"][1]


class FirRoutines:
    """The calls of FIR's scan and chord run on ``cpu``, as both 68000 ports make them.

    Each returns ``(cycles, reads, answer, fault)``: the cycles and Framestore reads the
    routine took, its answer (the index of the first white point or -1; the white pixels
    counted) and the address of a bus error, or None.  A call that faults is run again one
    instruction at a time (:meth:`M68000.call`) so that its account is exact.
    """

    def __init__(self, cpu: M68000) -> None:
        self.cpu = cpu
        r = cpu.register
        self._probe = (cpu.address("probe"), r("D0"), r("D1"), r("D2"), r("A0"), r("A1"))
        self._run = (cpu.address("run"), r("A2"), r("D5"), r("D6"), r("D7"))

    def probe(self, rows, cols, base: int) -> tuple[int, int, int, int | None]:
        """Scan points (rows, cols) of the field at ``base`` until the first white one."""
        rows = np.asarray(rows)
        n = len(rows)
        if n == 0:
            return 0, 0, -1, None
        if n > _MAX_POINTS:
            raise ValueError(f"at most {_MAX_POINTS} points a scan, got {n}")
        table = np.empty((n, 2), ">i2")
        table[:, 0] = rows
        table[:, 1] = cols
        cpu = self.cpu
        cpu.ram.w_block(DATA_BASE, table.tobytes())
        at, d0, d1, d2, a0, a1 = self._probe
        got = cpu.quick(at, ((d0, 0), (d1, 0), (d2, n - 1), (a0, DATA_BASE), (a1, base)), d2)
        if got is None:
            call = cpu.call("probe", {"D0": 0, "D1": 0, "D2": n - 1, "A0": DATA_BASE, "A1": base},
                            out=())
            return call.cycles, call.framestore_reads, -1, call.bus_error
        cycles, reads, left = got
        left &= 0xFFFF
        return cycles, reads, (-1 if left == 0xFFFF else n - 1 - left), None

    def probe_regs(self, rows, cols, base: int) -> dict:
        """The registers of :meth:`probe` (the points put into host RAM), for :meth:`stepped`."""
        n = len(rows)
        table = np.empty((n, 2), ">i2")
        table[:, 0] = rows
        table[:, 1] = cols
        self.cpu.ram.w_block(DATA_BASE, table.tobytes())
        return {"D0": 0, "D1": 0, "D2": n - 1, "A0": DATA_BASE, "A1": base}

    @staticmethod
    def run_regs(base: int, row: int, col: int, drow: int, dcol: int, limit: int) -> dict:
        """The registers of :meth:`run`, for :meth:`stepped`."""
        return {"A2": base + int(row) * FIELD_ROW_BYTES + int(col),
                "D5": int(drow) * FIELD_ROW_BYTES + int(dcol), "D6": int(limit)}

    def stepped(self, routine: str, regs: dict,
                before) -> tuple[int, int, int, int | None, int | None]:
        """Run ``routine`` one instruction at a time, asking ``before`` before each one.

        ``before(cycles, reads)`` is called with the cycles used so far (wait
        states included) and the Framestore reads made so far, before each
        instruction: it may change the memory the next read sees, and returns
        True when that read must not happen (the race is lost).  An instruction
        that then reads the Framestore stops the routine before it counts.

        Returns ``(cycles, reads, register, fault, stopped)``: the cycles and
        reads done (to the stop, if stopped), the routine's result register
        (``D2.w`` of ``probe``, ``D7.w`` of ``run``), the address of a bus error
        or None, and when ``before`` stopped it the instructions done before
        the stop (else None).  Every routine reads at most
        one byte of the Framestore an instruction, so a read's time is the
        start of its instruction.
        """
        cpu = self.cpu
        cpu._start(cpu.address(routine), regs)
        cpu._reads = 0
        execute = cpu._machine.execute
        r_pc = cpu._cpu.r_pc
        wait = cpu.wait_states
        cycles = 0
        done = 0
        fault = None
        while r_pc() != _END:
            reads = cpu._reads
            stop = before(cycles + reads * wait, reads)
            try:
                res = execute(1)
            except BusFault as exc:
                fault = exc.addr
                break
            if stop and cpu._reads > reads:
                return cycles + reads * wait, reads, 0, None, done
            cycles += res.cycles
            done += 1
        reads = cpu._reads
        total = cycles + reads * wait + (cpu.timeout_cycles if fault is not None else 0)
        out = cpu._cpu.r_reg(cpu.register("D2" if routine == "probe" else "D7")) & 0xFFFF
        return total, reads, out, fault, None

    def run(self, base: int, row: int, col: int, drow: int, dcol: int,
            limit: int) -> tuple[int, int, int, int | None]:
        """Count white pixels from (row, col) by (drow, dcol), at most ``limit``."""
        if limit < 0:
            raise ValueError(f"limit must be >= 0, got {limit!r}")
        at, a2, d5, d6, d7 = self._run
        addr = base + int(row) * FIELD_ROW_BYTES + int(col)
        step = int(drow) * FIELD_ROW_BYTES + int(dcol)
        got = self.cpu.quick(at, ((a2, addr), (d5, step), (d6, int(limit))), d7)
        if got is None:
            call = self.cpu.call("run", {"A2": addr, "D5": step, "D6": int(limit)}, out=())
            return call.cycles, call.framestore_reads, 0, call.bus_error
        cycles, reads, count = got
        return cycles, reads, count & 0xFFFF, None


def bus_error(addr: int, where: str = "") -> BusError:
    """The error a 68000 port raises for an address no board answers."""
    return BusError(f"bus error at {addr:#08x}{where}: no board answers there")


class CpuPort:
    """The port of one field, its reads done by 68000 code on ``cpu``.

    Parameters
    ----------
    cpu : M68000
        The CPU (its Framestore memory ``memory`` receives the field).
    field : ndarray, shape (256, 384), uint8
        The field as the Digimax wrote it (non-zero = white), (row, col) in field
        lines and pixels.
    memory, parity : int
        Which Framestore-7 memory holds it, and the field's parity (its lines are
        memory lines ``2 * row + parity``).
    costs : dict, optional
        :func:`routine_costs` of ``cpu`` (measured here if not given).
    deadline_cycles : int, optional
        Cycles after which :attr:`over_deadline` is set.
    """

    def __init__(self, cpu: M68000, field: np.ndarray, memory: int = 0, parity: int = 0,
                 costs: dict | None = None, deadline_cycles: int | None = None) -> None:
        field = np.asarray(field)
        if field.shape != (FIELD_ROWS, FIELD_COLS):
            raise ValueError(f"field must have shape {(FIELD_ROWS, FIELD_COLS)}, got {field.shape}")
        if memory not in (0, 1) or parity not in (0, 1):
            raise ValueError(f"memory and parity must be 0 or 1, got {memory!r} and {parity!r}")
        self._cpu = cpu
        np.frombuffer(cpu.memories[memory], np.uint8).reshape(-1, FIELD_COLS)[parity::2] = field
        self._base = FRAMESTORE[memory].base + FIELD_COLS * parity
        self._costs = costs if costs is not None else routine_costs(cpu)
        self._deadline = deadline_cycles
        self._routines = FirRoutines(cpu)
        self.cycles = 0
        """Cycles used so far, wait states and bus-error timeouts included."""
        self.counts: Counter = Counter()
        """Operations done, by name, as the cost-table port counts them."""
        self.reads = 0
        """Framestore-7 bytes read."""
        self.calls = 0
        """Routines called on the CPU."""

    @property
    def shape(self) -> tuple[int, int]:
        return (FIELD_ROWS, FIELD_COLS)

    @property
    def over_deadline(self) -> bool:
        """Whether the cycles used have passed ``deadline_cycles``."""
        return self._deadline is not None and self.cycles > self._deadline

    def ns(self, mhz: float) -> int:
        """The cycles used as whole nanoseconds at ``mhz``."""
        return math.floor(self.cycles * 1000 / mhz)

    def _spend(self, op: str, cycles: int, reads: int, fault) -> None:
        self.counts[op] += reads
        self.cycles += cycles
        self.reads += reads
        self.calls += 1
        if fault is not None:
            raise bus_error(fault)

    def scan(self, rows, cols, op: str = "probe") -> int:
        """Index of the first white point, or -1; each point read is a ``probe``."""
        if op != "probe":
            raise ValueError(f"a 68000 scan does '{op}' with no routine for it")
        cycles, reads, found, fault = self._routines.probe(rows, cols, self._base)
        if cycles:
            self._spend("probe", cycles, reads, fault)
        return found

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        """White pixels stepping from (row, col) by (drow, dcol), at most ``limit``."""
        cycles, reads, count, fault = self._routines.run(self._base, row, col, drow, dcol, limit)
        self._spend("pixel", cycles, reads, fault)
        return count

    def read(self, rows, cols, op: str = "pixel"):
        raise ValueError(f"plain reads ('{op}': centres of gravity, diameter checks) have no "
                         f"68000 routine here")

    def charge(self, op: str, count: int = 1) -> None:
        """``centre`` and ``exclusion_check`` as their routines' measured cycles."""
        if op not in self._costs:
            raise ValueError(f"'{op}' has no 68000 routine here (only scans, chord runs, centres "
                             f"and exclusion tests are timed as 68000 code)")
        self.counts[op] += count
        self.cycles += count * self._costs[op]
