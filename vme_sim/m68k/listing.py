"""A listing of a 68000 program: address, bytes, instruction, and cycles as executed.

The instructions come from the emulated CPU's disassembler (Musashi), read from
the committed machine code; the cycles are those the emulated CPU counted for
each instruction while :func:`vme_sim.m68k.derive.derive` ran the routines,
and for the plan interpreter while it analysed a made-up field
(:func:`vme_sim.m68k.stepper.interpreter_trace`) (a range where the
instruction's time depends on its operands or on whether a branch was taken;
blank where the measurement never executed it).
"""

from __future__ import annotations

from .programs import Program

__all__ = ["disassemble", "listing"]


def disassemble(program: Program) -> list[tuple[int, bytes, str]]:
    """``(offset, bytes, text)`` of every instruction of ``program``, in order."""
    from .cpu import CODE_BASE, M68000

    cpu = M68000(program)
    out = []
    off = 0
    while off < len(program.code):
        n, text = cpu._cpu.disassemble(CODE_BASE + off)
        out.append((off, program.code[off:off + n], " ".join(text.split())))
        off += n
    return out


def listing(program: Program, mhz: float = 8.0) -> str:
    """The listing as text, one instruction a line, the routines' names as labels."""
    from .derive import derive

    seen: dict[int, list[int]] = {}
    derive(mhz, 0, program, trace=seen)
    if "field_irq" in program.entries:          # the plan interpreter: step it over a field
        from .stepper import interpreter_trace
        for off, cyc in interpreter_trace(mhz).items():
            seen.setdefault(off, []).extend(cyc)
    names = {off: name for name, off in program.entries.items()}
    lines = [f"; {program.name}: {len(program.code)} bytes; cycles as executed by the emulated "
             f"68000 (0 wait states)", ""]
    for off, code, text in disassemble(program):
        if off in names:
            lines.append(f"{names[off]}:")
        cyc = seen.get(off)
        c = "" if not cyc else (str(min(cyc)) if min(cyc) == max(cyc) else f"{min(cyc)}-{max(cyc)}")
        lines.append(f"  {off:04x}  {code.hex(' '):<21} {text:<32} {c:>7}")
    return "\n".join(lines)
