"""The plan interpreter: a whole field analysed by 68000 code, entered by the field interrupt.

With ``--timing m68k`` the plan's structure stays in Python, which calls one 68000
routine per scan or chord.  With :class:`CpuPlanTiming` (``fir-rig run --timing
m68k-plan``) Python only loads a table and runs the CPU: the plan is compiled once
into a binary table in host RAM (:func:`build_table`; the compiler from a FIR plan
is :mod:`fir.cpu_plan`), and ``programs/plan.s`` walks it.  Each field:

1. At the start of the analysis the Digimax-7 raises the **field interrupt**, a
   68000 autovectored interrupt at level :data:`IRQ_LEVEL` (2): vector 26, at
   address 0x68.  The core (Musashi through ``machine68k``) has no interrupt line
   in its Python API, so :meth:`PlanCpu.interrupt` does what the 68000 does at an
   instruction boundary when the level is above the mask in SR: it pushes PC and
   SR on the supervisor stack, sets S and the mask to the level, fetches the
   vector, and charges the 44 cycles of the manual's interrupt acknowledge.
2. ``field_irq`` reads the Digimax's field counter and status (the memory being
   written), so it knows which memory and parity hold the field just stored; it
   walks the chain of matrices (each placed on its anchor's centre, or fixed),
   scans each with ``probe_table``, tests white points against the exclusion
   areas (3.5), computes centres with ``centre`` (Fig. 3), and writes the
   centres, each matrix's outcome and the counts into RAM; ``RTE`` returns to
   the idle loop (the emulator's end trap: the CPU waits there for the next
   interrupt, and the emulator does not run its idle cycles).
3. Python reads the results.

The Digimax-7's registers follow the emulated video as the CPU reads them: the
CPU runs in slices that end at each video event (a field's start and the end of
its vertical blanking), and between slices the status register's bit 0
(vertical sync: the 25 lines of blanking at a field's start), bit 1 (the memory
being written) and the field counter are set for the time the slice starts.  A
read sees the video as it is at that read to within one instruction (the core
stops a slice at the first instruction boundary at or after the event).

The deadline.  In overrun mode ``"abandon"`` the CPU is stopped at the field's
deadline (the policy deadline of :mod:`vme_sim.rig`): the results written so
far are read, and the CPU is put back in its idle loop (stack and SR reset), as
the rig abandons a late analysis.  In ``"late"`` and ``"skip"`` it runs to its
``RTE``.  The field is in the CPU's memory as it stands when the analysis
starts.  An access no board answers ends the field in a bus error after the
bus timer's timeout; the field is then run again one instruction at a time to
the fault, so that its cycles are exact (the interpreter writes only its
results, and starts by clearing them).

Table layout (offsets from :data:`TABLE`, big-endian words ``w`` and longs
``l``; ``programs/plan.s`` names them)::

    header   +0 w matrices, +2 w longest horizontal run (pixels), +4 w longest
             vertical run (field lines), +6 w marker slots, +8 l -> first matrix
             record, +12 l -> first matrix result
    results  +16 w field analysed, +18 w matrix being run, +20 l points read,
             +24 l chord pixels read, +28 l centres, +32 l exclusion areas tested
    slots    +384, 8 bytes a marker: found w, 2 * row w, 2 * col w, pad
    matrix record (40 bytes): anchor's slot w (-1: fixed), qr w, qc w (fixed:
             the reference point; anchored: floor(2 * offset + 1), so that the
             reference is (2 * centre + q) >> 1 = floor(centre + offset + 0.5)),
             points w, -> byte offsets l (768 * row + col, from the reference
             pixel), -> (row, col) offsets l (words), markers to find w, first
             slot w, helper w, R w, -> W l, excluded markers w, -> their slots l.
             A point at (2 * drow, 2 * dcol) half lines and half pixels from an
             area's centre is inside it when |2 drow| <= R and |2 dcol| <=
             W[|2 drow|]: the ellipse as a table of half-widths, made by the
             compiler so that it holds exactly the points FIR's test holds.
    matrix result (28 bytes): status w (0 not run, 1 run, 2 its anchor was
             not found), markers found w, points read when it ended l, chord
             pixels read when it ended l, points read when each marker was
             found w x 8.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2, 3.5, 3.6 and Fig. 3, 4.
Motorola, *M68000 User's Manual*, sections 6.3.2 (interrupts) and 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..video import FIELD_COLS, FIELD_NS, FIRST_STORED_LINE, LINE_NS, field_start_ns
from .bus import FIELD_ROW_BYTES
from .cpu import STACK_TOP, BusFault, M68000, _END, _TRAP_CYCLES
from .port import bus_error
from .programs import plan_program
from .timing import CpuHostPort, CpuTiming, _Bound

__all__ = ["TABLE", "IRQ_LEVEL", "IRQ_CYCLES", "BLANKING_NS", "MAX_MARKERS_PER_MATRIX",
           "MAX_AREAS", "TableMatrix", "build_table", "FieldRun", "PlanCpu", "CpuPlanTiming",
           "PlanHostPort", "video_registers"]

TABLE = 0x010000
"""Where the plan's table starts in host RAM."""
IRQ_LEVEL = 2
"""The field interrupt's level (autovector 24 + level = 26, at address 0x68)."""
IRQ_CYCLES = 44
"""Cycles the 68000 takes to acknowledge an autovectored interrupt and enter its handler."""
BLANKING_NS = FIRST_STORED_LINE * LINE_NS
"""Vertical blanking at the start of every field (25 lines, 1.6 ms): status bit 0 is set."""
MAX_MARKERS_PER_MATRIX = 8
"""Markers one matrix may find (the result keeps where each was found)."""
MAX_AREAS = 64
"""Exclusion areas a matrix may have in force (the interpreter's work area holds 64)."""
MAX_POINTS = 32_767
"""Points one matrix may hold (a word count)."""

_SLOTS = 384
_MREC = 40
_MRES = 28
_SR_IDLE = 0x2000          # supervisor, interrupts enabled: the idle loop
_RUNAWAY_FIELDS = 50       # late and skip modes: a field's analysis longer than this is a runaway


@dataclass(frozen=True)
class TableMatrix:
    """One matrix as the interpreter's table holds it (see the module's layout).

    Attributes
    ----------
    anchor_slot : int
        Slot of the marker it is placed on, or -1: fixed.
    qr, qc : int
        Fixed: the reference point (row, col).  Anchored: ``floor(2 * offset + 1)``
        per axis (field lines, pixels).
    rows, cols : tuple of int
        The points' offsets from the reference point, in scan order.
    want : int
        Markers it finds (1..8).
    first_slot : int
        Slot of its first marker; the i-th marker found goes to ``first_slot + i``.
    helper : bool
        Its first white point is the marker (no centre, no area).
    widths : tuple of int
        The exclusion ellipse: ``widths[k]`` is the largest ``|2 dcol|`` inside it at
        ``|2 drow| = k`` (half pixels, half lines); empty when it needs none.
    exclude_slots : tuple of int
        Slots of earlier markers whose areas apply.
    """

    anchor_slot: int
    qr: int
    qc: int
    rows: tuple
    cols: tuple
    want: int
    first_slot: int
    helper: bool = False
    widths: tuple = ()
    exclude_slots: tuple = ()


def _word(v: int, what: str) -> int:
    if not -32768 <= v <= 32767:
        raise ValueError(f"{what} must fit a 68000 word (-32768..32767), got {v!r}")
    return v


def build_table(matrices, limit_rows: int, limit_cols: int, n_slots: int) -> bytes:
    """The interpreter's table (to be loaded at :data:`TABLE`) for ``matrices``.

    Parameters
    ----------
    matrices : sequence of TableMatrix
        The chain, in order.
    limit_rows, limit_cols : int
        Longest chord run up/down (field lines) and left/right (pixels).
    n_slots : int
        Marker slots (every marker of the plan, helpers included).

    Raises
    ------
    ValueError
        Naming what does not fit the layout (too many points, markers or areas).
    """
    nm = len(matrices)
    if not 1 <= nm <= 64:
        raise ValueError(f"matrices must hold 1 to 64 matrices, got {nm}")
    if not 1 <= n_slots <= 512:
        raise ValueError(f"n_slots must be 1..512, got {n_slots!r}")
    mats = _SLOTS + 8 * n_slots
    mres = mats + _MREC * nm
    data = mres + _MRES * nm
    head = bytearray(data)
    blobs = bytearray()

    def put(b: bytes) -> int:
        nonlocal blobs
        at = TABLE + data + len(blobs)
        blobs += b
        if len(blobs) % 2:
            blobs += b"\0"
        return at

    _word(limit_cols, "limit_cols")
    _word(limit_rows, "limit_rows")
    head[0:8] = np.array([nm, limit_cols, limit_rows, n_slots], ">i2").tobytes()
    head[8:16] = np.array([TABLE + mats, TABLE + mres], ">u4").tobytes()
    areas = 0
    for i, m in enumerate(matrices):
        n = len(m.rows)
        if not 1 <= n <= MAX_POINTS or len(m.cols) != n:
            raise ValueError(f"matrix {i}: its points must be 1..{MAX_POINTS} (row, col) pairs, "
                             f"got {n} rows and {len(m.cols)} cols")
        if not 1 <= m.want <= MAX_MARKERS_PER_MATRIX:
            raise ValueError(f"matrix {i}: want must be 1..{MAX_MARKERS_PER_MATRIX}, "
                             f"got {m.want!r}")
        if not (-1 <= m.anchor_slot < n_slots and 0 <= m.first_slot
                and m.first_slot + m.want <= n_slots):
            raise ValueError(f"matrix {i}: its slots must lie in 0..{n_slots - 1}")
        areas = len(m.exclude_slots) + m.want
        if areas > MAX_AREAS:
            raise ValueError(f"matrix {i}: at most {MAX_AREAS} exclusion areas, got {areas}")
        if (m.exclude_slots or m.want > 1) and not m.widths:
            raise ValueError(f"matrix {i}: a matrix with exclusion areas needs their widths")
        rows = np.asarray(m.rows, np.int64)
        cols = np.asarray(m.cols, np.int64)
        for what, arr in (("row offsets", rows), ("col offsets", cols)):
            if len(arr) and (arr.min() < -1024 or arr.max() > 1024):
                raise ValueError(f"matrix {i}: its {what} must lie in -1024..1024")
        offs = put((rows * FIELD_ROW_BYTES + cols).astype(">i4").tobytes())
        rc = put(np.stack([rows, cols], 1).astype(">i2").tobytes())
        widths = put(np.asarray(m.widths or (0,), ">i2").tobytes())
        excl = put(np.asarray(m.exclude_slots or (0,), ">i2").tobytes())
        rec = bytearray(_MREC)
        rec[0:8] = np.array([m.anchor_slot, _word(m.qr, "qr"), _word(m.qc, "qc"), n],
                            ">i2").tobytes()
        rec[8:16] = np.array([offs, rc], ">u4").tobytes()
        rec[16:24] = np.array([m.want, m.first_slot, int(m.helper),
                               max(len(m.widths) - 1, -1)], ">i2").tobytes()
        rec[24:28] = np.array([widths], ">u4").tobytes()
        rec[28:30] = np.array([len(m.exclude_slots)], ">i2").tobytes()
        rec[30:34] = np.array([excl], ">u4").tobytes()
        head[mats + _MREC * i: mats + _MREC * (i + 1)] = rec
    out = bytes(head + blobs)
    if TABLE + len(out) > STACK_TOP - 0x1000:
        raise ValueError(f"the plan's table ({len(out)} bytes) does not fit in host RAM")
    return out


@dataclass(frozen=True)
class FieldRun:
    """What the interpreter did with one field.

    Attributes
    ----------
    cycles : int
        Clock cycles from the interrupt to the ``RTE`` (or to where it was stopped),
        wait states and a bus error's timeout included.
    instructions : int
        Instructions executed.
    reads : int
        Framestore-7 bytes read.
    finished : bool
        The handler reached its ``RTE``.
    fault : int or None
        The address of a bus error that ended it.
    field : int
        The field the handler analysed (from the Digimax's field counter).
    counts : dict
        ``probe``, ``pixel``, ``centre``, ``exclusion_check``: as the program counted them.
    slots : tuple of (bool, int, int)
        Per marker slot: found, 2 * row, 2 * col.
    matrices : tuple of (int, int, int, int, tuple)
        Per matrix: status (0 not run, 1 run, 2 not placed), markers found, points and
        chord pixels read when it ended, points read when each marker was found.
    current : int
        The matrix being run when the handler ended or was stopped.
    """

    cycles: int
    instructions: int
    reads: int
    finished: bool
    fault: int | None
    field: int
    counts: dict
    slots: tuple
    matrices: tuple
    current: int


def video_registers(t_ns: int, memory_of=None) -> tuple[int, int, int]:
    """``(status, field counter, ns to the next video event)`` of the Digimax-7 at ``t_ns``.

    Status bit 0: vertical sync (the field's first :data:`BLANKING_NS`); bit 1: the
    memory being written (``memory_of(field)``; default ``field & 1``, the alternation).
    The field counter is the field being written, modulo 2**16.
    """
    k = t_ns // FIELD_NS
    into = t_ns - field_start_ns(k)
    vsync = into < BLANKING_NS
    status = (1 if vsync else 0) | ((k & 1 if memory_of is None else memory_of(k)) << 1)
    nxt = (BLANKING_NS if vsync else FIELD_NS) - into
    return status, k & 0xFFFF, nxt


class PlanCpu:
    """A 68000 running the plan interpreter over the rig's Framestore-7.

    Parameters
    ----------
    wait_states, timeout_cycles : int
        As :class:`~vme_sim.m68k.cpu.M68000`.
    """

    def __init__(self, *, wait_states: int = 0, timeout_cycles: int = 128) -> None:
        self.cpu = M68000(plan_program(), wait_states=wait_states, timeout_cycles=timeout_cycles)
        ram = self.cpu.ram
        ram.w32(4 * (24 + IRQ_LEVEL), self.cpu.address("field_irq"))
        self.table: bytes | None = None
        self._core = self.cpu._cpu
        self._seen: list[int] = []

    def load(self, table: bytes) -> None:
        """Put a plan's table (:func:`build_table`) into host RAM at :data:`TABLE`."""
        self.cpu.ram.w_block(TABLE, table)
        self.table = table

    def idle(self) -> None:
        """The CPU waiting in its idle loop: stack empty, interrupts enabled, PC at the end trap."""
        core = self._core
        core.w_sp(STACK_TOP)
        core.w_sr(_SR_IDLE)
        core.w_pc(_END)

    def interrupt(self, level: int = IRQ_LEVEL) -> int:
        """Take an autovectored interrupt at ``level`` as the 68000 does; its cycles (or 0).

        Nothing happens (0) when the level is not above the mask in SR (level 7 is
        never masked).
        """
        core = self._core
        sr = core.r_sr()
        if level <= (sr >> 8) & 7 and level != 7:
            return 0
        ram = self.cpu.ram
        sp = (core.r_sp() - 6) & 0xFFFFFFFF
        ram.w16(sp, sr)
        ram.w32(sp + 2, core.r_pc())
        core.w_sp(sp)
        core.w_sr((sr & 0x00FF & ~0x8000) | 0x2000 | (level << 8))
        core.w_pc(ram.r32(4 * (24 + level)))
        return IRQ_CYCLES

    def run_field(self, start_ns: int, mhz: float, stop_cycles: int | None,
                  memory_of=None) -> FieldRun:
        """Raise the field interrupt at ``start_ns`` and run the handler to its ``RTE``.

        ``stop_cycles``: stop it there (the deadline), or None to let it run (at most
        :data:`_RUNAWAY_FIELDS` field times, then ValueError).  The Digimax registers
        follow the video from ``start_ns`` on, at ``mhz``; ``memory_of(k)`` is the
        memory field ``k`` is written to (default ``k & 1``).
        """
        self.idle()
        run = self._run(start_ns, mhz, stop_cycles, False, memory_of)
        if run[3] is not None:
            self.idle()
            run = self._run(start_ns, mhz, stop_cycles, True, memory_of)
        self.idle()
        return self._result(*run)

    def _run(self, start_ns, mhz, stop_cycles, stepped, memory_of):
        cpu = self.cpu
        core = self._core
        regs = cpu.registers_digimax
        cpu._reads = 0
        seen = self._seen
        seen.clear()
        hook = seen.append          # one C call an instruction: its address noted, then counted

        limit = stop_cycles
        if limit is None:
            limit = math.ceil(_RUNAWAY_FIELDS * FIELD_NS * mhz / 1000)
        cycles = self.interrupt()
        fault = None
        finished = False
        wait = cpu.wait_states
        core.set_instr_hook_callback(hook)
        try:
            while cycles + cpu._reads * wait < limit:
                total = cycles + cpu._reads * wait
                t = start_ns + math.floor(total * 1000 / mhz)
                status, counter, to_next = video_registers(t, memory_of)
                regs["status"], regs["field"] = status, counter
                slice_ = 1 if stepped else min(limit, math.ceil(
                    (t + to_next - start_ns) * mhz / 1000)) - total
                try:
                    res = core.execute(max(1, slice_))
                except BusFault as exc:
                    fault = exc.addr
                    if stepped:
                        cycles += cpu.timeout_cycles
                    break
                if res.was_trap:
                    cycles += res.cycles - _TRAP_CYCLES
                    seen.pop()                      # the end trap is not the handler's
                    finished = True
                    break
                cycles += res.cycles
        finally:
            core.set_instr_hook_callback(None)
        if not finished and fault is None and stop_cycles is None:
            raise ValueError(f"the plan interpreter did not return within {_RUNAWAY_FIELDS} "
                             f"field times")
        return cycles + cpu._reads * cpu.wait_states, len(seen), cpu._reads, fault, finished

    def _result(self, cycles, instructions, reads, fault, finished) -> FieldRun:
        ram = self.cpu.ram
        table = self.table
        head = np.frombuffer(table[:16], ">i2")
        nm, nslot = int(head[0]), int(head[3])
        g = np.frombuffer(bytes(ram.r_block(TABLE + 16, 20)), ">i2")
        gl = np.frombuffer(bytes(ram.r_block(TABLE + 20, 16)), ">u4")
        counts = {"probe": int(gl[0]), "pixel": int(gl[1]), "centre": int(gl[2]),
                  "exclusion_check": int(gl[3])}
        s = np.frombuffer(bytes(ram.r_block(TABLE + _SLOTS, 8 * nslot)), ">i2").reshape(-1, 4)
        slots = tuple((bool(f), int(r), int(c)) for f, r, c, _ in s)
        mres = int(np.frombuffer(table[12:16], ">u4")[0])
        raw = bytes(ram.r_block(mres, _MRES * nm))
        mats = []
        for i in range(nm):
            rec = raw[_MRES * i:_MRES * (i + 1)]
            st, found = np.frombuffer(rec[:4], ">i2")
            p, x = np.frombuffer(rec[4:12], ">u4")
            seg = np.frombuffer(rec[12:28], ">i2")
            mats.append((int(st), int(found), int(p), int(x), tuple(int(v) for v in seg[:found])))
        return FieldRun(cycles, instructions, reads, finished, fault, int(g[0]), counts, slots,
                        tuple(mats), int(g[1]))


@dataclass(frozen=True)
class CpuPlanTiming(CpuTiming):
    """Time the analysis by the plan interpreter: the whole field as 68000 code.

    The same parameters as :class:`~vme_sim.m68k.timing.CpuTiming`; the program run
    on the rig must call :meth:`PlanHostPort.run_plan` (:class:`fir.cpu_plan.CpuPlanProgram`).
    """

    def params(self) -> dict:
        """For the log header and the summary."""
        return {**super().params(), "timing": "m68k-plan"}

    def bind(self, host) -> "_PlanBound":
        """The CPU this timing drives for ``host`` (made once per run)."""
        return _PlanBound(self, host)


class _PlanBound(_Bound):
    """One plan-interpreting CPU serving one host."""

    def __init__(self, timing: CpuPlanTiming, host) -> None:
        if host._faults is not None:
            raise ValueError("the 68000 timing decodes bus errors from the address; injected "
                             "bus timeouts cannot be combined with it")
        self.timing = timing
        self.plan_cpu = PlanCpu(wait_states=timing.wait_states,
                                timeout_cycles=timing.timeout_cycles)
        self.cpu = self.plan_cpu.cpu
        self.loaded = (None, None)

    def port(self, host, memory, parity, field, deadline_ns, overrun, events) -> "PlanHostPort":
        if not self.cpu.current:             # another 68000 took the core: make ours again
            lut = bytes(self.lut_register)
            type(self).__init__(self, self.timing, host)
            self.lut_register[:] = lut
        return PlanHostPort(host, memory, parity, field, deadline_ns, overrun, events, self)


class PlanHostPort(CpuHostPort):
    """The host's port of one field, analysed by the plan interpreter (:meth:`run_plan`).

    The verbs of :class:`~vme_sim.m68k.timing.CpuHostPort` stay (a program may still
    call routines one at a time), but a plan program calls :meth:`run_plan` once.
    """

    def run_plan(self, table: bytes) -> FieldRun:
        """Load ``table``, raise the field interrupt, run the CPU for the field; its results.

        The clock advances to the cycles used at the CPU's clock; in mode ``"abandon"``
        the CPU is stopped at the deadline (:attr:`deadline_hit` is then set).  The
        counts, reads and torn reads of the port are the interpreter's.  A bus error
        is in :attr:`FieldRun.fault` (the caller reports it).
        """
        pc = self._b.plan_cpu
        if self._race:
            raise ValueError("the plan interpreter reads the field as it stands when its "
                             "analysis starts: it has no race deadline (use CpuTiming)")
        pc.load(table)
        if not self._load():                 # the video is writing this memory now (late
            now = self._clock.now_ns         # mode): the field as it stands, every read torn
            view = np.frombuffer(self._cpu.memories[self.memory], np.uint8)
            view.reshape(-1, FIELD_COLS)[self.parity::2] = \
                self._fs.snapshot(self.memory, now)[self.parity::2]
            self._b.loaded = (None, None)
            self._seen = self.field + 2
        mhz = self._mhz
        start = self.start_ns
        stop = None
        if self._abandon:
            stop = max(0, math.floor((self.deadline_ns - start) * mhz / 1000))
        run = pc.run_field(start, mhz, stop, self._fs.memory)
        self.cycles += run.cycles
        self.instructions += run.instructions
        for op, n in run.counts.items():
            if n:
                self.counts[op] += n
        self.reads += run.reads
        if self._seen > self.field:
            self.torn_reads += run.reads
        end = start + math.floor(self.cycles * 1000 / mhz)
        if self._abandon and not run.finished and run.fault is None:
            self.deadline_hit = True
            end = self.deadline_ns
        self._clock.advance_to(max(end, self._clock.now_ns))
        return run

    def bus_error_text(self, addr: int) -> str:
        """The message of a bus error at ``addr`` in this field."""
        return str(bus_error(addr, f" (field {self.field}, memory {self.memory})"))

