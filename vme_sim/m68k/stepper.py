"""The plan interpreter one 68000 instruction at a time: for a monitor, and for the listing.

:class:`FieldStepper` runs one field as :mod:`vme_sim.m68k.interp` does -- the
field in its memory, the field interrupt, the Digimax-7's registers following
the video -- but one instruction at a time, with each instruction's address,
disassembly (Musashi's) and cycles, and the registers between them
(``fir-rig debug --timing m68k``: ``stepi``, ``regs``).
:func:`interpreter_trace` steps it over a made-up field that runs every
instruction of ``programs/plan.s``, for the listing's cycles.

References
----------
Motorola, *M68000 User's Manual*, sections 6.3.2 and 8.
"""

from __future__ import annotations

import math

import numpy as np

from ..video import FIELD_COLS, FIELD_NS, FIELD_ROWS
from .cpu import BusFault, _END
from .interp import PlanCpu, TableMatrix, build_table, video_registers
from .timing import CpuTiming

__all__ = ["FieldStepper", "interpreter_trace"]


class FieldStepper:
    """The plan interpreter on one field, one 68000 instruction at a time (for a monitor).

    Parameters
    ----------
    table : bytes
        The plan's table (:func:`build_table`).
    mhz : float
        The CPU's clock (the Digimax registers follow the video at it).
    wait_states, timeout_cycles : int
        As :class:`~vme_sim.m68k.cpu.M68000`.
    """

    REGISTER_NAMES: tuple[str, ...] = tuple(f"D{i}" for i in range(8)) + tuple(
        f"A{i}" for i in range(8))

    def __init__(self, table: bytes, *, mhz: float = 8.0, wait_states: int = 0,
                 timeout_cycles: int = 128) -> None:
        CpuTiming(mhz=mhz, wait_states=wait_states, timeout_cycles=timeout_cycles)  # checks
        self._table = table
        self._made = (wait_states, timeout_cycles)
        self._pc = PlanCpu(wait_states=wait_states, timeout_cycles=timeout_cycles)
        self._mhz = float(mhz)
        import machine68k as _m68k
        self._regs = {n: getattr(_m68k.Register, n) for n in self.REGISTER_NAMES}
        self.field: int | None = None
        """The field being stepped (None before :meth:`start`)."""
        self.start_ns = 0
        self.cycles = 0
        """Cycles since the interrupt (its 44 included), wait states and a timeout too."""
        self.instructions = 0
        self.finished = False
        """The handler has returned (RTE) to the idle loop."""
        self.fault: int | None = None
        """The address of a bus error that ended the handler."""

    def start(self, image: np.ndarray, field: int, start_ns: int) -> None:
        """Store ``image`` as field ``field`` and raise the field interrupt at ``start_ns``.

        ``image``: (256, 384) uint8, (row, col) in field lines and pixels, as the Digimax
        stored it; it goes to memory ``field % 2``, lines of parity ``field & 1``.
        """
        image = np.asarray(image)
        if image.shape != (FIELD_ROWS, FIELD_COLS):
            raise ValueError(f"image must have shape {(FIELD_ROWS, FIELD_COLS)}, "
                             f"got {image.shape}")
        if not self._pc.cpu.current:         # another 68000 took the core (a rig's): ours again
            ws, tc = self._made
            self._pc = PlanCpu(wait_states=ws, timeout_cycles=tc)
        self._pc.load(self._table)
        cpu = self._pc.cpu
        mem = np.frombuffer(cpu.memories[field % 2], np.uint8).reshape(-1, FIELD_COLS)
        mem[field & 1::2] = image
        self._pc.idle()
        cpu._reads = 0
        self.field, self.start_ns = field, int(start_ns)
        self._set_video()
        self.cycles = self._pc.interrupt()
        self.instructions = 0
        self.finished = False
        self.fault = None

    def _set_video(self) -> None:
        cpu = self._pc.cpu
        t = self.start_ns + math.floor((self.cycles + cpu._reads * cpu.wait_states) * 1000
                                       / self._mhz)
        status, counter, _ = video_registers(t)
        cpu.registers_digimax["status"], cpu.registers_digimax["field"] = status, counter

    @property
    def now_ns(self) -> int:
        """The emulated time of the next instruction."""
        cpu = self._pc.cpu
        return self.start_ns + math.floor((self.cycles + cpu._reads * cpu.wait_states) * 1000
                                          / self._mhz)

    def next_instruction(self) -> tuple[int, str]:
        """``(address, text)`` of the instruction at PC (Musashi's disassembler)."""
        pc = self._pc._core.r_pc()
        _, text = self._pc._core.disassemble(pc)
        return pc, " ".join(text.split())

    def step(self) -> tuple[int, str, int] | None:
        """Execute one instruction: ``(address, text, cycles)``; None once the handler is done."""
        if self.field is None:
            raise ValueError("start a field first")
        if self.finished or self.fault is not None:
            return None
        core = self._pc._core
        if core.r_pc() == _END:
            self.finished = True
            return None
        addr, text = self.next_instruction()
        self._set_video()
        cpu = self._pc.cpu
        before = cpu._reads
        try:
            res = core.execute(1)
        except BusFault as exc:
            self.fault = exc.addr
            self.instructions += 1
            self.cycles += cpu.timeout_cycles
            self._pc.idle()
            return addr, text, cpu.timeout_cycles
        used = res.cycles + (cpu._reads - before) * cpu.wait_states
        self.cycles += res.cycles
        self.instructions += 1
        if core.r_pc() == _END:
            self.finished = True
        return addr, text, used

    def registers(self) -> dict[str, int]:
        """D0-D7, A0-A7 (A7 the supervisor stack pointer), PC and SR, unsigned."""
        core = self._pc._core
        out = {n: core.r_reg(r) & 0xFFFFFFFF for n, r in self._regs.items()}
        out["PC"] = core.r_pc()
        out["SR"] = core.r_sr()
        return out

    @property
    def total_cycles(self) -> int:
        """Cycles so far with the wait states of the Framestore reads."""
        cpu = self._pc.cpu
        return self.cycles + cpu._reads * cpu.wait_states


def interpreter_trace(mhz: float = 8.0) -> dict[int, list[int]]:
    """``{offset: [cycles, ...]}`` of every instruction the plan interpreter executes on a
    made-up odd field (for the listing): a fixed matrix of two markers over two discs, so
    that the exclusion test, the centre and both ways out of a scan run; a matrix placed on
    the first that excludes both; a helper; and a matrix whose anchor was not found."""
    rr, cc = np.mgrid[0:FIELD_ROWS, 0:FIELD_COLS]
    image = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    for r0, c0 in ((60, 100), (63, 160), (200, 200)):
        image[(rr - r0) ** 2 + ((cc - c0) / 1.125) ** 2 <= 5.2 ** 2] = 255
    rows, cols = np.mgrid[-12:13:6, -60:61:6]
    order = np.argsort(np.abs(rows.ravel()) * 100 + np.abs(cols.ravel()), kind="stable")
    pr, pc = rows.ravel()[order], cols.ravel()[order]
    widths = tuple(int(math.floor(2 * 11.5 * math.sqrt(max(0.0, 1 - (k / 2 / 10.24) ** 2))))
                   for k in range(21))
    mats = [TableMatrix(-1, 60, 130, tuple(pr), tuple(pc), 2, 0, widths=widths),
            TableMatrix(0, 41, 1, tuple(pr[:5]), tuple(pc[:5]), 1, 2),
            TableMatrix(0, 1, 1, (-2, 0, 40), (-2, 0, 0), 1, 4, exclude_slots=(0, 1),
                        widths=widths),
            TableMatrix(-1, 200, 200, (0, 6), (0, 6), 1, 3, helper=True),
            TableMatrix(4, 1, 1, (0,), (0,), 1, 4)]
    step = FieldStepper(build_table(mats, 21, 24, 5), mhz=mhz)
    step.start(image, 1, 2 * FIELD_NS)              # an odd field, in memory 1
    seen: dict[int, list[int]] = {}
    code = step._pc.cpu.address("probe")
    while True:
        got = step.step()
        if got is None:
            return seen
        seen.setdefault(got[0] - code, []).append(got[2])
