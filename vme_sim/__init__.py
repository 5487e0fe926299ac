"""vme_sim: the emulated 1991 rig — CCIR video, camera, Digimax-7, Framestore-7, 68000 host.

This package is the hardware.  It never imports :mod:`fir`; an analysis
program reaches the pictures only through the host's port.
"""

from .clock import Clock
from .costs import OPERATIONS, PAPER_COSTS, CostTable
from .errors import BusError, FieldDeadline, VmeSimError

__all__ = ["Clock", "CostTable", "OPERATIONS", "PAPER_COSTS", "BusError", "FieldDeadline",
           "VmeSimError"]
