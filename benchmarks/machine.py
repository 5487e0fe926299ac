"""What machine a benchmark ran on: shared by the scripts of this folder.

They are run as ``python benchmarks/NAME.py``, so this folder is first on ``sys.path``
and ``from machine import cpu_model`` finds this module.
"""

from __future__ import annotations

import platform
from pathlib import Path

__all__ = ["cpu_model"]


def cpu_model() -> str:
    """The CPU's model name as the kernel reports it (``/proc/cpuinfo``), else the platform's."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
