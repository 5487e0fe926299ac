"""68000 programs of the rig: machine code kept beside its source.

``programs/fir.s`` is FIR's inner loops in 68000 assembly (probe, chord
centre, exclusion test, raster scan); ``programs/fir.bin`` is its machine
code and ``programs/fir.sym`` the offsets of its routines.  ``programs/plan.s``
is the plan interpreter, which runs a whole field (:mod:`vme_sim.m68k.interp`);
it is assembled after ``fir.s`` into one program, ``plan.bin`` and ``plan.sym``,
so that it calls FIR's routines.  All are made from the sources by
``python -m vme_sim.m68k --assemble`` with GNU binutils for
the m68k (``m68k-linux-gnu-as``, a development-time tool; the bytes are
committed, so running them needs no assembler).  ``--check`` reassembles and
compares; ``--listing`` prints address, bytes, instruction and the cycles of
each instruction as executed by the emulated CPU.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

__all__ = ["Program", "PROGRAMS", "fir_program", "plan_program", "load_program",
           "source_instructions", "assemble", "program_files"]

_DIR = "programs"

PROGRAMS: dict[str, tuple[str, ...]] = {"fir": ("fir",), "plan": ("fir", "plan")}
"""Each program and the sources assembled, in order, into it."""


@dataclass(frozen=True)
class Program:
    """Machine code with its routines' entry points.

    Attributes
    ----------
    name : str
        The program's name (its source file's stem).
    code : bytes
        The machine code, position-independent (loaded at any even address).
    entries : dict
        Routine name to byte offset in ``code``.
    source : str
        The assembly source it was made from.
    """

    name: str
    code: bytes
    entries: dict = field(default_factory=dict)
    source: str = ""

    def entry(self, routine: str) -> int:
        """Byte offset of ``routine``; ValueError naming the routines if unknown."""
        try:
            return self.entries[routine]
        except KeyError:
            raise ValueError(f"{self.name} has no routine {routine!r}; it has "
                             f"{', '.join(sorted(self.entries))}") from None


def program_files(name: str):
    """``(sources, bin, sym)`` of program ``name``: its source files in order, its two outputs."""
    base = resources.files(__package__).joinpath(_DIR)
    return (tuple(base.joinpath(f"{s}.s") for s in PROGRAMS[name]), base.joinpath(f"{name}.bin"),
            base.joinpath(f"{name}.sym"))


def load_program(name: str) -> Program:
    """Program ``name`` of :data:`PROGRAMS` as committed (``programs/NAME.bin`` and ``.sym``)."""
    if name not in PROGRAMS:
        raise ValueError(f"name must be one of {', '.join(PROGRAMS)}, got {name!r}")
    srcs, binf, sym = program_files(name)
    entries = {}
    for line in sym.read_text().splitlines():
        if line.strip():
            off, routine = line.split()
            entries[routine] = int(off, 16)
    return Program(name, binf.read_bytes(), entries, "".join(s.read_text() for s in srcs))


def fir_program() -> Program:
    """FIR's routines as committed (``programs/fir.bin`` and ``fir.sym``)."""
    return load_program("fir")


def plan_program() -> Program:
    """The plan interpreter with FIR's routines (``programs/plan.bin`` and ``plan.sym``)."""
    return load_program("plan")


def source_instructions(source: str) -> list[str]:
    """The instructions of an assembly source, one mnemonic-and-operands string each.

    Comments (``|``), labels and directives are dropped and white space folded,
    so the list can be compared with a disassembly.
    """
    out = []
    for line in source.splitlines():
        code = line.split("|", 1)[0].strip()
        if not code or code.startswith("."):
            continue
        if ":" in code:
            code = code.split(":", 1)[1].strip()
            if not code:
                continue
        out.append(" ".join(code.split()))
    return out


def assemble(source, tool_prefix: str = "m68k-linux-gnu-") -> tuple[bytes, dict]:
    """Assemble ``source`` (a path, or paths assembled as one) with GNU as for the 68000.

    Returns (machine code, global entry offsets).

    Raises RuntimeError when the assembler is not installed (a development-time
    tool: Debian's ``binutils-m68k-linux-gnu``).
    """
    tools = {t: shutil.which(tool_prefix + t) for t in ("as", "objcopy", "nm")}
    missing = [tool_prefix + t for t, p in tools.items() if p is None]
    if missing:
        raise RuntimeError(f"{', '.join(missing)} not found (Debian: apt-get install "
                           f"binutils-m68k-linux-gnu)")
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / "out.o"
        binf = Path(tmp) / "out.bin"
        sources = [source] if isinstance(source, (str, Path)) else list(source)
        subprocess.run([tools["as"], "-m68000", "-o", str(obj), *map(str, sources)], check=True)
        subprocess.run([tools["objcopy"], "-O", "binary", str(obj), str(binf)], check=True)
        nm = subprocess.run([tools["nm"], str(obj)], check=True, capture_output=True,
                            text=True).stdout
        entries = {}
        for line in nm.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[1] == "T":
                entries[parts[2]] = int(parts[0], 16)
        return binf.read_bytes(), entries
