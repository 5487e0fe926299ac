"""How the algorithm reads pixels: the port protocol, and a port on a numpy field.

FIR never touches memory or time.  It asks a *port* to read points, to run
along a chord, and to account for the extra work it does (a bounds check, an
exclusion-area check, ...).  The emulated host (:mod:`vme_sim.host`) is one
port: it reads the Framestore-7 at virtual time and charges every operation
from its cost table.  :class:`ArrayPort` is another: it reads a plain numpy
image and only counts.

Coordinates are (row, col) in field lines and pixels; a pixel is white when
it is non-zero.  A read outside the field raises :class:`IndexError` (the
emulator raises its bus error, a subclass); a port may raise
:class:`TimeoutError` when a field's time is up.  Both are the port's
business; the algorithm only catches them.

Operation names a port accepts in :meth:`PixelPort.charge` and ``op=``:
``probe``, ``centre``, ``bounds_check``, ``exclusion_check``,
``diameter_check``, ``arc_point``, ``cog_pixel``, ``pixel``.
"""

from __future__ import annotations

from collections import Counter
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["PixelPort", "ArrayPort", "OffPicture"]


class OffPicture(IndexError):
    """A read outside the picture, on a port that has no bus to fault."""


@runtime_checkable
class PixelPort(Protocol):
    """What an analysis program may do with a field."""

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the field."""
        ...

    def scan(self, rows: np.ndarray, cols: np.ndarray, op: str = "probe") -> int:
        """Read points in order until the first white one.

        Parameters
        ----------
        rows, cols : ndarray of int, shape (n,)
            Points in field lines and pixels, in scan order.
        op : str
            Operation charged once for each point read, the hit included.

        Returns
        -------
        int
            Index of the first white point, or -1 if none is white (all n
            points were read and charged).

        Raises
        ------
        IndexError
            At the first point outside the field, after charging the points
            before it.
        """
        ...

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        """Count white pixels stepping from (row, col) by (drow, dcol).

        Reads (row + i*drow, col + i*dcol) for i = 1, 2, ... until a black
        pixel or until ``limit`` white ones were counted.  Each pixel read is
        counted and charged as ``pixel``.  Returns the number of white pixels
        (0..limit).  Raises :class:`IndexError` at the first read outside.
        """
        ...

    def read(self, rows: np.ndarray, cols: np.ndarray, op: str = "pixel") -> np.ndarray:
        """Read every point (bool array of shape (n,)), charging ``op`` for each."""
        ...

    def charge(self, op: str, count: int = 1) -> None:
        """Account for ``count`` operations ``op`` that read no pixel."""
        ...


class ArrayPort:
    """A port on a plain 2-D array: nothing is charged, everything is counted.

    Parameters
    ----------
    image : ndarray, shape (rows, cols)
        The field; non-zero pixels are white.

    Attributes
    ----------
    counts : collections.Counter
        Operations done, by name (``probe``, ``pixel``, ``centre``, ...).
    reads : int
        Pixels read, of every kind.
    """

    def __init__(self, image: np.ndarray) -> None:
        image = np.asarray(image)
        if image.ndim != 2:
            raise ValueError(f"image must be 2-D (rows, cols), got shape {image.shape}")
        self._white = image != 0
        self._h, self._w = self._white.shape
        self._flat = self._white.ravel()     # a view: flat index row * w + col
        self._bytes: bytes | None = None     # the same, as bytes, made on the first run
        self.counts: Counter[str] = Counter()
        self.reads = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self._white.shape  # type: ignore[return-value]

    def _first_outside(self, rows: np.ndarray, cols: np.ndarray) -> int:
        h, w = self._h, self._w
        bad = (rows < 0) | (rows >= h) | (cols < 0) | (cols >= w)
        return int(bad.argmax()) if bad.any() else -1

    def scan(self, rows, cols, op: str = "probe") -> int:
        rows = np.asarray(rows, dtype=np.intp)
        cols = np.asarray(cols, dtype=np.intp)
        n = len(rows)
        if n == 0:
            return -1
        h, w = self._h, self._w
        # one test for "all inside": a negative value or one past the edge sets the sign bit
        if (rows | cols | (h - 1 - rows) | (w - 1 - cols)).min() >= 0:
            out = -1
            hits = self._flat[rows * w + cols]
        else:
            out = self._first_outside(rows, cols)
            n = out
            hits = self._flat[rows[:n] * w + cols[:n]]
        first = int(hits.argmax()) if n else 0
        if n and hits[first]:
            used = first + 1
        else:
            first = -1
            used = n
        self.counts[op] += used
        self.reads += used
        if first < 0 and out >= 0:
            raise OffPicture(f"read at (row={rows[out]}, col={cols[out]}) outside the {self.shape} field")
        return first

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        h, w = self._h, self._w
        flat = self._bytes
        if flat is None:
            flat = self._bytes = self._flat.tobytes()
        count = 0
        reads = 0
        r, c = row, col
        try:
            while count < limit:
                r += drow
                c += dcol
                if not (0 <= r < h and 0 <= c < w):
                    raise OffPicture(f"read at (row={r}, col={c}) outside the {self.shape} field")
                reads += 1
                if not flat[r * w + c]:
                    break
                count += 1
        finally:
            self.counts["pixel"] += reads
            self.reads += reads
        return count

    def read(self, rows, cols, op: str = "pixel") -> np.ndarray:
        rows = np.asarray(rows, dtype=np.intp)
        cols = np.asarray(cols, dtype=np.intp)
        out = self._first_outside(rows, cols)
        if out >= 0:
            self.counts[op] += out
            self.reads += out
            raise OffPicture(f"read at (row={rows[out]}, col={cols[out]}) outside the {self.shape} field")
        self.counts[op] += len(rows)
        self.reads += len(rows)
        return self._white[rows, cols]

    def charge(self, op: str, count: int = 1) -> None:
        if count < 0:
            raise ValueError(f"count must be >= 0, got {count!r}")
        self.counts[op] += count
