"""The 68000 itself: FIR's inner loops as machine code on a cycle-counted CPU and VME bus.

:mod:`~vme_sim.m68k.bus` is the address map (no CPU needed);
:mod:`~vme_sim.m68k.programs` holds the machine code beside its source;
:mod:`~vme_sim.m68k.cpu` runs it on an emulated MC68000 (the optional
``machine68k`` package: ``pip install 'fir-rig[m68k]'``);
:mod:`~vme_sim.m68k.derive` measures each routine and derives a cost table;
:mod:`~vme_sim.m68k.timing` times a rig's analysis by the routines, one call at a
time; :mod:`~vme_sim.m68k.interp` runs a whole field by the plan interpreter,
entered by the field interrupt, with the Digimax-7's registers following the
video; :mod:`~vme_sim.m68k.stepper` steps it one instruction at a time.
"""

from .bus import ADDRESS_MAP, DIGIMAX, FRAMESTORE, RAM, Window, decode, framestore_address
from .programs import Program, fir_program

__all__ = ["ADDRESS_MAP", "DIGIMAX", "FRAMESTORE", "RAM", "Window", "decode",
           "framestore_address", "Program", "fir_program", "available"]


def available() -> bool:
    """Whether the optional 68000 core (``machine68k``) can be imported."""
    try:
        import machine68k  # noqa: F401
    except ImportError:
        return False
    return True
