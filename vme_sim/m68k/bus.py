"""The VME address map of the emulated rig, as the 68000 sees it.

The 68000 drives a 24-bit address bus (16 MiB).  The rig's boards answer at
fixed windows of it; every other address has no board behind it, and an
access there ends, after the bus's timeout, in a bus error (BERR).  Which board
an address reaches is decided from the address alone (:func:`decode`), never
from a picture's rows and columns.

The paper names the boards but not their addresses or bus timings; the map
below is this emulator's assumption, chosen so that each window is aligned to
64 KiB (the granularity of the CPU core's memory pages):

========================  ==========  ==========  ======================================
window                    base        size        what answers
========================  ==========  ==========  ======================================
host RAM                  0x000000    512 KiB     the memory board (vectors, code, data)
Framestore-7 memory 0     0x200000    192 KiB     512 lines x 384 bytes, line-major
Framestore-7 memory 1     0x240000    192 KiB     the same for the second memory
Digimax-7 registers       0x300000    64 KiB      LUT (256 bytes at +0x000), control
                                                  (+0x100: bit 0 memory select), status
                                                  (+0x102: bit 0 vertical sync, bit 1
                                                  the memory being written), field
                                                  counter (+0x104: the field being
                                                  written); see vme_sim.m68k.interp
========================  ==========  ==========  ======================================

A Framestore byte at memory line ``l``, pixel ``c`` is at ``base + 384 * l + c``;
field row ``r`` of a field of parity ``p`` is memory line ``2 * r + p``.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2 (the 68000, the 512 KiB
memory board, the Digimax-7 and the Framestore-7 with two memories of 512 lines
of 384 pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..video import FIELD_COLS, MEMORY_LINES

__all__ = ["Window", "ADDRESS_MAP", "RAM", "FRAMESTORE", "DIGIMAX", "decode",
           "ADDRESS_BITS", "LINE_BYTES", "FIELD_ROW_BYTES", "framestore_address"]

ADDRESS_BITS = 24
"""Width of the 68000's address bus."""
LINE_BYTES = FIELD_COLS
"""Bytes in one memory line of the Framestore-7 (384)."""
FIELD_ROW_BYTES = 2 * LINE_BYTES
"""Bytes from one field row to the next (two memory lines: 768)."""


@dataclass(frozen=True)
class Window:
    """One board's window of the address map.

    Attributes
    ----------
    name : str
        What answers there.
    base, size : int
        First address and length in bytes.
    board : str
        ``"ram"``, ``"framestore"`` or ``"digimax"``.
    index : int
        Which memory of the board (0 or 1 for the Framestore-7).
    """

    name: str
    base: int
    size: int
    board: str
    index: int = 0

    @property
    def end(self) -> int:
        """One past the last address."""
        return self.base + self.size

    def __contains__(self, addr: int) -> bool:
        return self.base <= addr < self.end


RAM = Window("host RAM", 0x000000, 512 * 1024, "ram")
FRAMESTORE = (Window("Framestore-7 memory 0", 0x200000, MEMORY_LINES * LINE_BYTES, "framestore", 0),
              Window("Framestore-7 memory 1", 0x240000, MEMORY_LINES * LINE_BYTES, "framestore", 1))
DIGIMAX = Window("Digimax-7 registers", 0x300000, 0x10000, "digimax")
ADDRESS_MAP: tuple[Window, ...] = (RAM, *FRAMESTORE, DIGIMAX)
"""Every window with a board behind it, in address order."""


def decode(addr: int) -> Window | None:
    """The window that answers ``addr`` (24 bits are decoded), or None: a bus error."""
    addr &= (1 << ADDRESS_BITS) - 1
    for w in ADDRESS_MAP:
        if addr in w:
            return w
    return None


def framestore_address(memory: int, parity: int, row: int, col: int) -> int:
    """Bus address of field pixel (row, col) of a field of ``parity`` in ``memory``."""
    return FRAMESTORE[memory].base + (2 * row + parity) * LINE_BYTES + col
