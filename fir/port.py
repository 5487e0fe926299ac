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

Fast verbs.  A port may also offer two verbs that do exactly what a
combination of the plain ones does -- the same pixels read in the same order,
the same charges at the same (virtual) times, the same errors -- in one call:

``scan_at(points, ref_row, ref_col, start=0, op="probe") -> int``
    ``scan(points.rows[start:] + ref_row, points.cols[start:] + ref_col, op)``
    for a fixed point set (a :class:`fir.matrix.SearchMatrix`), returning the
    index counted from the set's first point (``>= start``) or -1.  The port
    may keep what it derives from a set whose arrays are read-only.
``run2(row, col, horizontal, limit_neg, limit_pos) -> (neg, pos)``
    ``run(row, col, 0, -1, limit_neg)`` then ``run(row, col, 0, 1, limit_pos)``
    when ``horizontal``, else the same with steps (-1, 0) and (1, 0): both ends
    of a chord through (row, col).

FIR uses them when the port's *class* defines both (:func:`fast_verbs`) and
the plain verbs otherwise, so a wrapper that records ``scan`` and ``run``
calls keeps seeing them.

Bursts.  A port may also let the algorithm read a copy of the field and
account for its work afterwards, in one call:

``snapshot() -> bytes or None``
    The field's pixels as every read would see them now, row-major
    (``row * cols + col``), a byte non-zero when white; None when the port
    cannot promise that (the algorithm then uses the verbs).
``settle(ops, reads) -> bool``
    Account for ``ops`` (``{op: count}``) done one after another since the
    snapshot, ``reads`` of them pixel reads, exactly as the verbs would have
    charged them; False (nothing charged) when the port cannot be sure of
    that -- the memory changes or the deadline falls before the work would
    end -- and the algorithm does the work again through the verbs.

The emulated host's port also offers both in one call,
``burst(work) -> bool`` (:meth:`vme_sim.host.HostPort.burst`), for a caller
that prepared the work once (:meth:`fir.program.FirProgram.burst`);
:func:`fir.search.run_plan` itself uses only ``snapshot`` and ``settle``.

:func:`burst_verbs` finds them under the same rule as the fast verbs (a
wrapper does not get them).  :class:`PlainPort` is the reference: it hides the
fast verbs and forwards every read one point or pixel at a time.
"""

from __future__ import annotations

from collections import Counter
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["PixelPort", "ArrayPort", "OffPicture", "ForwardingPort", "PlainPort", "fast_verbs",
           "burst_verbs"]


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


_FAST_NAMES = frozenset(("scan", "run", "scan_at", "run2"))
_BURST_NAMES = _FAST_NAMES | {"snapshot", "settle"}
_VERBS: dict[tuple[type, str, str], tuple | None] = {}


def _verb_pair(port, names: frozenset, first: str, second: str) -> tuple | None:
    """Bound ``first`` and ``second`` of ``port`` if one class of it defines all ``names``.

    None when the verbs come from different classes (a subclass overriding some), when one
    is missing, or when the instance replaced one of ``names`` (checked per call; the
    class's answer is kept).
    """
    cls = port.__class__
    key = (cls, first, second)
    try:
        f = _VERBS[key]
    except KeyError:
        f = None
        owners = {next((k for k in cls.__mro__ if n in k.__dict__), None) for n in names}
        if len(owners) == 1 and None not in owners:
            f = (getattr(cls, first), getattr(cls, second), cls.__dictoffset__ != 0)
        _VERBS[key] = f
    if f is None or (f[2] and not names.isdisjoint(port.__dict__)):
        return None
    return f[0].__get__(port, cls), f[1].__get__(port, cls)


def fast_verbs(port) -> tuple | None:
    """``(scan_at, run2)`` of ``port`` (bound methods) if it offers the fast verbs, else None.

    Only verbs defined by the port's class count, and only when one class
    defines all of ``scan``, ``run``, ``scan_at`` and ``run2``: a proxy that
    forwards unknown attributes to another port (and records ``scan``/``run``),
    a subclass that overrides ``scan`` or ``run``, and a port whose ``scan`` or
    ``run`` was replaced on the instance are read with the plain verbs.
    """
    return _verb_pair(port, _FAST_NAMES, "scan_at", "run2")


def burst_verbs(port) -> tuple | None:
    """``(snapshot, settle)`` of ``port`` (bound methods) if it offers bursts, else None.

    Only when the class that defines ``scan``, ``run``, ``scan_at`` and
    ``run2`` (see :func:`fast_verbs`) also defines ``snapshot`` and
    ``settle``, and none of the six was replaced on the instance.
    """
    return _verb_pair(port, _BURST_NAMES, "snapshot", "settle")


class ForwardingPort:
    """Base of ports that wrap another port: its state is the wrapped port's.

    ``port`` is the wrapped port; ``shape``, ``counts`` and ``reads`` are the
    wrapped port's own (the same objects).  A subclass defines the verbs.
    """

    def __init__(self, port) -> None:
        self._port = port

    @property
    def port(self):
        """The wrapped port."""
        return self._port

    @property
    def shape(self) -> tuple[int, int]:
        """The wrapped port's (rows, cols)."""
        return self._port.shape

    @property
    def counts(self):
        """The wrapped port's counts (the same object)."""
        return self._port.counts

    @property
    def reads(self) -> int:
        """The wrapped port's pixel reads."""
        return self._port.reads


class PlainPort(ForwardingPort):
    """The reference path: forwards to ``port`` one point or one pixel at a time.

    Every ``scan`` is made of one-point scans and every ``run`` of one-pixel
    runs of the wrapped port, so the charges, their times and the errors are
    those of the wrapped port's plain verbs read point by point; the fast verbs
    are not offered (FIR then uses ``scan`` and ``run``).  For tests that check
    that a port's fast verbs change nothing.

    Parameters
    ----------
    port : PixelPort
        The port that reads and charges.
    """


    def scan(self, rows, cols, op: str = "probe") -> int:
        rows = np.asarray(rows, dtype=np.intp)
        cols = np.asarray(cols, dtype=np.intp)
        if rows.ndim != 1 or rows.shape != cols.shape:
            raise ValueError(f"rows and cols must be 1-D of one length, got shapes {rows.shape} "
                             f"and {cols.shape}")
        scan = self._port.scan
        for i in range(len(rows)):
            if scan(rows[i:i + 1], cols[i:i + 1], op) == 0:
                return i
        return -1

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        if limit < 0:
            raise ValueError(f"limit must be >= 0, got {limit!r}")
        run = self._port.run
        n = 0
        r, c = int(row), int(col)
        while n < limit:
            if run(r, c, drow, dcol, 1) == 0:
                break
            r += drow
            c += dcol
            n += 1
        return n

    def read(self, rows, cols, op: str = "pixel") -> np.ndarray:
        rows = np.asarray(rows, dtype=np.intp)
        cols = np.asarray(cols, dtype=np.intp)
        read = self._port.read
        out = np.zeros(len(rows), bool)
        for i in range(len(rows)):
            out[i] = read(rows[i:i + 1], cols[i:i + 1], op)[0]
        return out

    def charge(self, op: str, count: int = 1) -> None:
        self._port.charge(op, count)


_POINTS: dict[tuple[int, int], tuple] = {}
_POINTS_MAX = 256
"""Point sets kept at most (the cache is emptied when full, bounding its memory)."""


def _array_points(points, width: int) -> tuple:
    """``(points, rows, cols, flat, rmin, rmax, cmin, cmax, n)`` of a point set for a width."""
    key = (id(points), width)
    e = _POINTS.get(key)
    if e is not None and e[0] is points:
        return e
    rows = np.asarray(points.rows)
    cols = np.asarray(points.cols)
    if rows.ndim != 1 or rows.shape != cols.shape:
        raise ValueError(f"points.rows and points.cols must be 1-D of one length, got shapes "
                         f"{rows.shape} and {cols.shape}")
    writable = rows.flags.writeable or cols.flags.writeable
    rows = rows.astype(np.intp)
    cols = cols.astype(np.intp)
    n = len(rows)
    if n:
        ext = (int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max()))
    else:
        ext = (0, 0, 0, 0)
    e = (points, rows, cols, (rows * width + cols).tolist(), *ext, n)
    if not writable:
        if len(_POINTS) >= _POINTS_MAX:
            _POINTS.clear()
        _POINTS[key] = e
    return e


_IN_PLACE = (np.dtype(np.uint8), np.dtype(np.int8), np.dtype(np.bool_))
"""Image types whose bytes are non-zero exactly where a pixel is white."""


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

    Notes
    -----
    The port keeps its own copy of which pixels are white, except for a
    read-only, C-contiguous image of bytes (uint8, int8 or bool, as the
    emulator stores them), which cannot change and is read in place.
    """

    def __init__(self, image: np.ndarray) -> None:
        image = np.asarray(image)
        if image.ndim != 2:
            raise ValueError(f"image must be 2-D (rows, cols), got shape {image.shape}")
        self._h, self._w = image.shape
        if (image.dtype in _IN_PLACE and image.flags.c_contiguous and not image.flags.writeable
                and image.size):
            # a read-only byte image cannot change: read it in place (a byte is white when
            # non-zero) and make the boolean copy only if a plain verb needs it
            self._src = image
            self._white_: np.ndarray | None = None
            self._flat_: np.ndarray | None = None
            self._bytes = memoryview(image).cast("B")
        else:
            self._src = None
            self._white_ = image != 0
            self._flat_ = self._white_.ravel()     # a view: flat index row * w + col
            self._bytes = memoryview(self._flat_.view(np.uint8))
        self.counts: Counter[str] = Counter()
        self.reads = 0
        self._snap: bytes | None = None

    @property
    def _white(self) -> np.ndarray:
        if self._white_ is None:
            self._white_ = self._src != 0
        return self._white_

    @property
    def _flat(self) -> np.ndarray:
        if self._flat_ is None:
            self._flat_ = self._white.ravel()
        return self._flat_

    @property
    def shape(self) -> tuple[int, int]:
        return (self._h, self._w)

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

    def scan_at(self, points, ref_row: int, ref_col: int, start: int = 0,
                op: str = "probe") -> int:
        """``scan`` of ``points`` placed at (ref_row, ref_col) from point ``start`` on.

        Exactly ``scan(points.rows[start:] + ref_row, points.cols[start:] + ref_col, op)``
        except that the index returned counts from the set's first point (see the
        module's fast verbs).  Inside the field the points are read one by one from
        the field's bytes.
        """
        e = _array_points(points, self._w)
        n = e[8]
        if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or start < 0:
            raise ValueError(f"start must be a whole number >= 0, got {start!r}")
        m = n - start
        if m <= 0:
            return -1
        if (0 <= ref_row + e[4] and ref_row + e[5] < self._h and 0 <= ref_col + e[6]
                and ref_col + e[7] < self._w):
            buf = self._bytes
            base = ref_row * self._w + ref_col
            flat = e[3]
            i = start
            while i < n:
                if buf[base + flat[i]]:
                    break
                i += 1
            used = i - start + 1 if i < n else m
            self.counts[op] += used
            self.reads += used
            return i if i < n else -1
        j = self.scan(e[1][start:] + ref_row, e[2][start:] + ref_col, op)
        return j + start if j >= 0 else -1

    def run2(self, row: int, col: int, horizontal: bool, limit_neg: int,
             limit_pos: int) -> tuple[int, int]:
        """Both runs of a chord through (row, col), ``(neg, pos)``: exactly two ``run`` calls."""
        if limit_neg < 0 or limit_pos < 0:
            bad = limit_neg if limit_neg < 0 else limit_pos
            raise ValueError(f"limit must be >= 0, got {bad!r}")
        h, w = self._h, self._w
        if 0 <= row < h and 0 <= col < w:
            buf = self._bytes
            row, col = int(row), int(col)
            base = row * w + col
            neg = pos = 0
            ok = True
            # each run is searched as far as the field goes; one that would run off it
            # without meeting a black pixel is left to run() and its OffPicture
            if horizontal:
                if limit_neg:
                    a = limit_neg if limit_neg <= col else col
                    j = buf[base - a:base].tobytes().rfind(0)
                    if j >= 0:
                        neg = a - 1 - j
                    elif a == limit_neg:
                        neg = a
                    else:
                        ok = False
                if limit_pos and ok:
                    a = limit_pos if col + limit_pos < w else w - 1 - col
                    j = buf[base + 1:base + 1 + a].tobytes().find(0)
                    if j >= 0:
                        pos = j
                    elif a == limit_pos:
                        pos = a
                    else:
                        ok = False
            else:
                if limit_neg:
                    a = limit_neg if limit_neg <= row else row
                    if a:
                        stop = base - w * (a + 1)
                        j = buf[base - w:stop if stop >= 0 else None:-w].tobytes().find(0)
                    else:
                        j = -1
                    if j >= 0:
                        neg = j
                    elif a == limit_neg:
                        neg = a
                    else:
                        ok = False
                if limit_pos and ok:
                    a = limit_pos if row + limit_pos < h else h - 1 - row
                    j = buf[base + w:base + w * (a + 1):w].tobytes().find(0)
                    if j >= 0:
                        pos = j
                    elif a == limit_pos:
                        pos = a
                    else:
                        ok = False
            if ok:
                used = 0
                if limit_neg:
                    used += neg + 1 if neg < limit_neg else limit_neg
                if limit_pos:
                    used += pos + 1 if pos < limit_pos else limit_pos
                self.counts["pixel"] += used
                self.reads += used
                return int(neg), int(pos)
        if horizontal:
            return self.run(row, col, 0, -1, limit_neg), self.run(row, col, 0, 1, limit_pos)
        return self.run(row, col, -1, 0, limit_neg), self.run(row, col, 1, 0, limit_pos)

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

    def snapshot(self) -> bytes:
        """The field as bytes, row-major, non-zero when white (a plain array never changes)."""
        b = self._snap
        if b is None:
            b = self._snap = self._bytes.tobytes()
        return b

    def settle(self, ops: dict, reads: int) -> bool:
        """Count ``ops`` and ``reads`` (nothing to charge: always True)."""
        for op, n in list(ops.items()) + [("reads", reads)]:
            if n.__class__ is not int and (isinstance(n, bool) or not isinstance(n, np.integer)) \
                    or n < 0:
                what = "reads" if op == "reads" else f"count of {op!r}"
                raise ValueError(f"{what} must be a whole number >= 0, got {n!r}")
        counts = self.counts
        for op, n in ops.items():
            if n:
                counts[op] = counts.get(op, 0) + n
        self.reads += reads
        return True
