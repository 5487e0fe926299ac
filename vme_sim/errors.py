"""Domain errors of the emulated hardware.

Both derive from built-in exception types so that an analysis program can
handle them without importing this package: a bus error is an
:class:`IndexError` (an address outside the memory), a missed deadline is a
:class:`TimeoutError`.
"""

from __future__ import annotations

__all__ = ["BusError", "FieldDeadline", "VmeSimError"]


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
