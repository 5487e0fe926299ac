"""fir: the FIR (fast image recognition) algorithm of Keemink et al. (1991).

Reads pixels only through a port (:mod:`fir.port`); runs on the emulated
host, which charges every operation, or on a plain numpy field.
"""

from .port import ArrayPort, OffPicture, PixelPort

__all__ = ["ArrayPort", "OffPicture", "PixelPort"]
