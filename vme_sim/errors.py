"""Domain errors of the emulated hardware.

Both derive from built-in exception types so that an analysis program can
handle them without importing this package: a bus error is an
:class:`IndexError` (an address outside the memory), a missed deadline is a
:class:`TimeoutError`.
"""

from __future__ import annotations

__all__ = ["BusError", "FieldDeadline", "RaceLost", "VmeSimError"]


class VmeSimError(Exception):
    """Base class of the emulator's own errors."""


class BusError(VmeSimError, IndexError):
    """A read of memory that does not exist (paper, section 3.9).

    On the VME bus an access to an address no board answers ends in a bus
    error.  The emulator raises this for any read outside the Framestore-7
    memory of 512 lines x 384 pixels; checking bounds first is the analysis
    program's job and costs time.
    """


class FieldDeadline(VmeSimError, TimeoutError):
    """The analysis of a field reached its deadline (overrun mode ``abandon``)."""


class RaceLost(FieldDeadline):
    """The analysis read a row the next field of its memory had already overwritten.

    The deadline ``race`` (:mod:`vme_sim.rig`): the read ``read`` (counting
    from 1 over the field's reads) of field row ``row``, pixel ``col``, at
    ``t_ns``, would have shown field ``shown`` instead of ``field``.  A
    :class:`FieldDeadline`, so a program that handles the deadline handles it;
    its text starts with ``"race"``.
    """

    def __init__(self, field: int, read: int, row: int, col: int, t_ns: int, shown: int) -> None:
        self.field, self.read, self.row, self.col, self.t_ns, self.shown = (
            field, read, row, col, t_ns, shown)
        super().__init__(f"race: read {read} of field {field}, field row {row}, pixel {col}, at "
                         f"{t_ns} ns shows field {shown}, which has overwritten that row")
