"""An MC68000 on the rig's VME bus, cycle-counted (Musashi, through ``machine68k``).

:class:`M68000` holds the CPU core, the host's 512 KiB RAM and the boards of
:mod:`vme_sim.m68k.bus`.  A routine of a :class:`~vme_sim.m68k.programs.Program`
is *called*: its arguments are put in registers, its return address points at
an end trap, and the core runs until the routine's ``RTS`` reaches it.  The
call's time is the core's cycle count (Musashi's tables of the 68000's
instruction timings) plus the bus's wait states:

* every byte the routine reads from a Framestore-7 memory costs
  ``wait_states`` cycles more than the 68000's own four-clock bus cycle (the
  VME board's slower answer);
* host RAM answers without wait states (an assumption; instruction fetches
  are not counted separately);
* an address with no board behind it (:func:`vme_sim.m68k.bus.decode`) ends
  the call with a bus error after ``timeout_cycles`` more (the VME bus
  timer), at the faulting instruction.

A call runs in one slice of the core.  A bus error stops the slice with an
exception, which loses the slice's cycle count; the call is then run again
from the same registers one instruction at a time, exactly, to the fault
(the routines read memory and write only their own result words, so a second
run sees what the first saw).

``machine68k`` runs one Musashi core per process: making an :class:`M68000`
replaces the memory, boards and registers of every one made before it.
:attr:`M68000.current` says whether an instance is still the live one; its
users make a new one when it is not.

The core is optional: ``pip install 'fir-rig[m68k]'``.  Importing this module
without it raises ImportError with that advice.

References
----------
Motorola, *M68000 8-/16-/32-Bit Microprocessors User's Manual*, section 8
(instruction execution times).  Keemink, Hoek van Dijke and Snijders (1991),
section 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from .bus import DIGIMAX, FRAMESTORE, RAM, decode
from .programs import Program

try:
    import machine68k as _m68k
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("the 68000 core needs the optional package machine68k: "
                      "pip install 'fir-rig[m68k]'") from exc

__all__ = ["M68000", "Call", "CODE_BASE", "DATA_BASE", "STACK_TOP", "REGISTERS"]

CODE_BASE = 0x001000
"""Where a program's bytes are loaded in host RAM."""
DATA_BASE = 0x010000
"""Start of the RAM the driver uses for a routine's tables and results."""
STACK_TOP = 0x07FFF0
"""Initial supervisor stack pointer (top of the 512 KiB RAM)."""
_END = 0x000400
"""RAM address of the end trap every call returns to."""
_PAGE = 0x10000
_SP = STACK_TOP - 4
"""A call's stack pointer: the return address (the end trap) is there."""
_TRAP_CYCLES = 4
"""Cycles the core counts for the end trap (an A-line opcode), not part of the routine."""

REGISTERS: tuple[str, ...] = tuple(f"D{i}" for i in range(8)) + tuple(f"A{i}" for i in range(7))
"""Registers a call may set and returns (A7 is the stack pointer, kept by the driver)."""


class BusFault(Exception):
    """Raised inside the core by an access to an address no board answers."""

    def __init__(self, addr: int, mode: str) -> None:
        super().__init__(f"bus error: {mode} at {addr:#08x}")
        self.addr = addr
        self.mode = mode


@dataclass(frozen=True)
class Call:
    """What one call of a routine did.

    Attributes
    ----------
    cycles : int
        Clock cycles in all: the core's, the wait states, and a bus error's timeout.
    cpu_cycles : int
        The core's own cycles (Musashi's instruction timings).
    wait_cycles : int
        Wait states charged for Framestore-7 accesses.
    framestore_reads : int
        Bytes read from the Framestore-7 memories.
    instructions : int or None
        Instructions executed (counted only when the call was stepped).
    registers : dict
        D0-D7 and A0-A6 after the call (unsigned 32-bit).
    bus_error : int or None
        The address that had no board behind it, if the call ended in a bus error.
    steps : tuple of (int, int)
        With ``trace=True``: the address and cycles of every instruction executed.
    """

    cycles: int
    cpu_cycles: int
    wait_cycles: int
    framestore_reads: int
    instructions: int | None
    registers: dict
    bus_error: int | None = None
    steps: tuple = ()


class M68000:
    """A 68000 with the host's RAM and the rig's boards on its bus.

    Parameters
    ----------
    program : Program
        The machine code, loaded at :data:`CODE_BASE`.
    wait_states : int
        Extra cycles for every Framestore-7 access (0..64).
    timeout_cycles : int
        Cycles the VME bus timer lets pass before a bus error (1..100000).
    """

    _made = 0
    """Instances made so far in this process (the last one is the live core)."""

    def __init__(self, program: Program, *, wait_states: int = 0,
                 timeout_cycles: int = 128) -> None:
        if not isinstance(wait_states, int) or isinstance(wait_states, bool) or not 0 <= wait_states <= 64:
            raise ValueError(f"wait_states must be a whole number from 0 to 64, got {wait_states!r}")
        if (not isinstance(timeout_cycles, int) or isinstance(timeout_cycles, bool)
                or not 1 <= timeout_cycles <= 100_000):
            raise ValueError(f"timeout_cycles must be a whole number from 1 to 100000, "
                             f"got {timeout_cycles!r}")
        self.program = program
        self.wait_states = wait_states
        self.timeout_cycles = timeout_cycles
        self.memories = tuple(bytearray(w.size) for w in FRAMESTORE)
        """The two Framestore-7 memories (512 lines x 384 bytes each), writable by the host."""
        self.registers_digimax = {"lut": bytearray(range(256)), "control": 0, "status": 0,
                                  "field": 0}
        self._reads = 0
        M68000._made += 1
        self._serial = M68000._made
        self._machine = _m68k.Machine(_m68k.CPUType.M68000, RAM.size // 1024)
        self._cpu = self._machine.cpu
        self._mem = self._machine.mem
        self._regs = {name: int(getattr(_m68k.Register, name)) for name in REGISTERS}
        self._map_boards()
        self._end = self._machine.create_execute_end("rts")
        trap = self._machine.traps.alloc(lambda opcode, pc: self._end)
        self._mem.w16(_END, 0xA000 | trap)
        self._mem.w_block(CODE_BASE, program.code)
        self._mem.w32(_SP, _END)          # every call returns to the end trap
        self._mem.w32(0, STACK_TOP)
        self._mem.w32(4, CODE_BASE)
        self._cpu.pulse_reset()
        self._machine.execute(1)        # the reset exception itself

    # -- the bus ------------------------------------------------------------
    def _map_boards(self) -> None:
        mem = self._mem
        for w in FRAMESTORE:
            data = self.memories[w.index]
            base = w.base

            def read8(addr, data=data, base=base):
                self._reads += 1
                return data[addr - base]

            def read16(addr, data=data, base=base):
                self._reads += 2
                i = addr - base
                return (data[i] << 8) | data[i + 1]

            def read32(addr, data=data, base=base):
                self._reads += 4
                i = addr - base
                return int.from_bytes(data[i:i + 4], "big")

            for page in range(w.base, w.end, _PAGE):
                mem.set_special_range_read_func(page, 0, read8)
                mem.set_special_range_read_func(page, 1, read16)
                mem.set_special_range_read_func(page, 2, read32)
        d = self.registers_digimax

        def dm_read(addr):
            off = addr - DIGIMAX.base
            if off < 0x100:
                return d["lut"][off]
            return {0x100: d["control"], 0x102: d["status"], 0x104: d["field"]}.get(off & ~1, 0)

        def dm_write(addr, value):
            off = addr - DIGIMAX.base
            if off < 0x100:
                d["lut"][off] = value & 0xFF
            elif off & ~1 == 0x100:
                d["control"] = value & 1
                d["selected"] = True           # memory select: the rig takes it at a field

        for width in (0, 1, 2):
            mem.set_special_range_read_func(DIGIMAX.base, width, dm_read)
            mem.set_special_range_write_func(DIGIMAX.base, width, dm_write)

        def invalid(mode, width, addr):
            raise BusFault(addr, mode)

        mem.set_invalid_func(invalid)

    @property
    def current(self) -> bool:
        """Whether this is still the process's live core (no M68000 was made after it)."""
        return self._serial == M68000._made

    @property
    def ram(self):
        """The core's RAM (``machine68k`` memory: ``w16``, ``w32``, ``w_block``, ``r16`` ...)."""
        return self._mem

    # -- calls --------------------------------------------------------------
    def call(self, routine: str, regs: Mapping[str, int], *, trace: bool = False,
             max_cycles: int = 10_000_000, out: tuple[str, ...] = REGISTERS) -> Call:
        """Call ``routine`` with ``regs`` set; return its cycles and registers.

        Parameters
        ----------
        routine : str
            A routine of the program (:attr:`Program.entries`).
        regs : mapping
            Register name (``"D0"`` .. ``"A6"``) to value (taken modulo 2**32).
        trace : bool
            Step one instruction at a time, recording each one's address and cycles.
        max_cycles : int
            Longest the call may run before it is stopped as a runaway (ValueError).
        out : tuple of str
            The registers to return in :attr:`Call.registers` (reading all of them
            costs more than a short routine).
        """
        entry = CODE_BASE + self.program.entry(routine)
        self._start(entry, regs)
        self._reads = 0
        if not trace:
            try:
                res = self._cpu.execute(max_cycles)
            except BusFault:
                self._start(entry, regs)      # the same call again, one instruction at a time
                self._reads = 0
                return self._stepped(max_cycles, False, out)
            if not res.was_trap:
                raise ValueError(f"{routine} did not return within {max_cycles} cycles")
            return self._result(res.cycles - _TRAP_CYCLES, None, None, (), out)
        return self._stepped(max_cycles, True, out)

    def address(self, routine: str) -> int:
        """Bus address of ``routine``'s entry (for :meth:`quick`)."""
        return CODE_BASE + self.program.entry(routine)

    def register(self, name: str) -> int:
        """The core's number of register ``name`` (for :meth:`quick`)."""
        try:
            return self._regs[name]
        except KeyError:
            raise ValueError(f"unknown register {name!r}; use one of {', '.join(REGISTERS)}") \
                from None

    def quick(self, address: int, values: tuple, out: int) -> tuple[int, int, int] | None:
        """A lean :meth:`call`: ``(cycles, framestore_reads, register out)``, or None.

        ``address`` is the routine's (:meth:`address`), ``values`` the registers to set as
        ``((number, value), ...)`` and ``out`` the number of the register to return
        (:meth:`register`).  None when the call ended in a bus error: then :meth:`call`
        gives the whole account.
        """
        cpu = self._cpu
        w_reg = cpu.w_reg
        for reg, value in values:
            w_reg(reg, value & 0xFFFFFFFF)
        cpu.w_sp(_SP)
        cpu.w_pc(address)
        self._reads = 0
        try:
            res = cpu.execute(10_000_000)
        except BusFault:
            return None
        if not res.was_trap:
            raise ValueError(f"the routine at {address:#x} did not return within 10000000 cycles")
        reads = self._reads
        return (res.cycles - _TRAP_CYCLES + reads * self.wait_states, reads, cpu.r_reg(out))

    def _start(self, entry: int, regs: Mapping[str, int]) -> None:
        known = self._regs
        w_reg = self._cpu.w_reg
        for name, value in regs.items():
            reg = known.get(name)
            if reg is None:
                raise ValueError(f"unknown register {name!r}; use one of {', '.join(REGISTERS)}")
            w_reg(reg, int(value) & 0xFFFFFFFF)
        self._cpu.w_sp(_SP)
        self._cpu.w_pc(entry)

    def _stepped(self, max_cycles: int, trace: bool, out: tuple[str, ...]) -> Call:
        steps = []
        cycles = 0
        n = 0
        fault = None
        execute = self._machine.execute
        r_pc = self._cpu.r_pc
        while cycles <= max_cycles:
            pc = r_pc()
            if pc == _END:
                break
            try:
                res = execute(1)
            except BusFault as exc:
                fault = exc.addr
                n += 1
                break
            cycles += res.cycles
            n += 1
            if trace:
                steps.append((pc - CODE_BASE, res.cycles))
        else:
            raise ValueError(f"the routine did not return within {max_cycles} cycles")
        return self._result(cycles, n, fault, tuple(steps), out)

    def _result(self, cpu_cycles: int, instructions, fault, steps, out) -> Call:
        wait = self._reads * self.wait_states
        total = cpu_cycles + wait + (self.timeout_cycles if fault is not None else 0)
        r_reg = self._cpu.r_reg
        regs = {name: r_reg(self._regs[name]) for name in out}
        return Call(total, cpu_cycles, wait, self._reads, instructions, regs, fault, steps)

    def decode(self, addr: int):
        """The window answering ``addr``, or None (see :func:`vme_sim.m68k.bus.decode`)."""
        return decode(addr)
