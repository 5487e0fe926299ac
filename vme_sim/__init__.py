"""vme_sim: the emulated 1991 rig — CCIR video, camera, Digimax-7, Framestore-7, 68000 host.

This package is the hardware.  It never imports :mod:`fir`; an analysis
program reaches the pictures only through the host's port.
"""

from .camera import AnalogField, Camera, FrameTransfer, Interline, Shutter, Strobe, max_strobe_hz
from .clock import Clock
from .costs import OPERATIONS, PAPER_COSTS, CostTable
from .digimax import Digimax, load_lut, threshold_lut
from .errors import BusError, FieldDeadline, RaceLost, VmeSimError
from .faults import FAULT_KINDS, FAULT_PARAMS, NO_FAULTS, Faults
from .framestore import Framestore
from .host import DEADLINE_MODES, OVERRUN_MODES, Host, HostPort
from .log import LogError, LogWriter, read_log
from .programs import GridProgram
from .replay import Replay, replay
from .rig import FieldInfo, FieldRecord, Rig, RunSummary

__all__ = ["Clock", "CostTable", "OPERATIONS", "PAPER_COSTS", "BusError", "FieldDeadline",
           "RaceLost", "VmeSimError", "DEADLINE_MODES",
           "Camera", "Interline", "FrameTransfer", "Shutter", "Strobe", "AnalogField",
           "max_strobe_hz", "Digimax", "threshold_lut", "load_lut", "Framestore", "Host",
           "HostPort", "OVERRUN_MODES", "Rig", "FieldInfo", "FieldRecord", "RunSummary",
           "GridProgram", "LogWriter", "LogError", "read_log", "Faults", "FAULT_KINDS",
           "FAULT_PARAMS", "NO_FAULTS", "Replay", "replay"]
