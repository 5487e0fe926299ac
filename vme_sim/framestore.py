"""The Datacube Framestore-7: two independent video memories, written in video time.

Each memory holds ``MEMORY_LINES x FIELD_COLS`` (512 x 384) uint8 pixels, a
frame's worth.  Field ``k`` goes into memory ``k % 2``, into the frame lines of
its own parity (line ``2*i + p`` for field row ``i``), and it is written line
by line as the video arrives: field row ``i`` of field ``k`` is in memory from
:func:`vme_sim.video.row_written_ns` ``(k, i)`` on.  A read at virtual time
``t`` returns what the memory holds at ``t``.  Because fields of one parity
always go to the same memory, the lines of the other parity stay black.

The 20 ms race
--------------
Field ``k`` is analysed while field ``k + 1`` is written into the other
memory.  An analysis that runs past ``field_start_ns(k + 2)`` reads a memory
that field ``k + 2`` is overwriting: rows already written show the newer
field, the others still the older one (*tearing*).  Every memory keeps a few
*versions* (a field's pixels and the time its first row was written) so a
read is a comparison of times, not a copy.  Reads report how many points saw
a field newer than the one the reader expected (``torn`` reads).

Writing can be driven by a *source*: a callable ``source(k)`` that returns
field ``k``'s pixels.  Before every read the framestore then writes, in
order, every field that has started by the time of the read, so that a late
reader sees exactly what the hardware would show.  Fields whose pixels are
all overwritten before the read are not even rendered.

A source may return None for a field that never arrives (a videotape
dropout or a loss of vertical sync, :mod:`vme_sim.faults`): nothing is
written, the memory keeps the field it held, and :meth:`held` -- the
field counter a program can read -- does not advance.

Memory select.  Field ``k`` goes to memory ``k % 2`` unless the framestore is
made with ``memory_of``: a callable that names the memory of each field as it
is written, in order (the Digimax-7's memory-select register, driven by the
68000, :mod:`vme_sim.rig`).  A memory then holds fields of both parities, each
on its own lines; :meth:`memory` says where field ``k`` went.  Since a field's
memory is known only once it is written, the framestore then assumes that any
field not written yet may land in either memory, and renders every field.

Reads outside the memory raise :class:`vme_sim.errors.BusError` naming the
address.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 5.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import BusError
from .video import (FIELD_COLS, FIELD_NS, FIELD_ROWS, LINE_NS, MEMORY_LINES, field_start_ns,
                    row_written_ns)

__all__ = ["Framestore", "MEMORIES", "field_image", "image_bytes"]

MEMORIES: int = 2
"""Independent memories of the Framestore-7 used for the ping-pong."""

_HISTORY = 3
"""Versions kept per memory at least; older ones are dropped once no read can see them."""
_MAX_HISTORY = 16
"""Versions kept per memory at most while nothing has been read yet."""

_UINT8 = np.dtype(np.uint8)
_ROW0_NS = row_written_ns(0, 0)
"""When field row 0 of field 0 is in memory; of field k, k * FIELD_NS later."""
_LAST_ROW_NS = row_written_ns(0, FIELD_ROWS - 1) - _ROW0_NS
"""When the last field row is in memory, after the first."""
_SHAPE = (FIELD_ROWS, FIELD_COLS)
_NEVER = 1 << 62
"""A time after every run."""

_BLANK = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
_BLANK.setflags(write=False)


def field_image() -> np.ndarray:
    """A new field of memory: uint8 (FIELD_ROWS, FIELD_COLS), zeros, over a bytearray.

    The Digimax writes its fields into these, so that the host can read a
    field's bytes as they are (:func:`image_bytes`) instead of copying them.
    """
    return np.ndarray(_SHAPE, _UINT8, bytearray(FIELD_ROWS * FIELD_COLS))


def image_bytes(field: np.ndarray) -> bytes | bytearray | None:
    """The bytes object a field array is a whole view of, in row-major order, or None.

    Such a field was made by :func:`field_image` (or over a bytes object); for
    any other array the caller copies (``field.tobytes()``).
    """
    base = field.base
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, memoryview):        # np.frombuffer of a bytearray holds a view of it
        base = base.obj
    if (isinstance(base, (bytes, bytearray)) and len(base) == field.nbytes
            and (field.dtype is _UINT8 or field.dtype == _UINT8) and field.flags.c_contiguous):
        return base
    return None


class _Version:
    """One field's pixels in one memory."""

    __slots__ = ("field", "parity", "data", "row0_ns", "done_ns")

    def __init__(self, k: int, data: np.ndarray) -> None:
        self.field = k
        self.parity = k & 1
        self.data = data
        self.row0_ns = row0 = k * FIELD_NS + _ROW0_NS             # row_written_ns(k, 0)
        self.done_ns = row0 + _LAST_ROW_NS                        # row_written_ns(k, FIELD_ROWS - 1)


class Framestore:
    """Two video memories written field by field in video time.

    Parameters
    ----------
    source : callable, optional
        ``source(k) -> ndarray (FIELD_ROWS, FIELD_COLS) uint8``: the pixels of
        field ``k``.  With a source, fields are written on demand, in order,
        up to the time of each read (see :meth:`ensure`).

    Attributes
    ----------
    torn_reads : int
        Points read, over the framestore's life, that showed a newer field
        than the reader expected.
    rendered : int
        Fields written; ``skipped_unseen`` fields were overwritten before any
        read could see them and were never asked from the source.
    missed : int
        Fields the source gave no pixels for (they never arrived).
    """

    def __init__(self, source: Callable[[int], np.ndarray] | None = None,
                 memory_of: Callable[[int], int] | None = None) -> None:
        if source is not None and not callable(source):
            raise TypeError(f"source must be callable (k -> field), got {source!r}")
        if memory_of is not None and not callable(memory_of):
            raise TypeError(f"memory_of must be callable (k -> 0 or 1), got {memory_of!r}")
        self._source = source
        self._memory_of = memory_of
        self._memories: dict[int, int] = {}      # field -> memory, with memory_of
        self._mem: list[list[_Version]] = [[] for _ in range(MEMORIES)]
        self._horizon = [0] * MEMORIES
        self._floor = 0
        self._next = 0
        self.torn_reads = 0
        self.rendered = 0
        self.skipped_unseen = 0
        self.missed = 0

    # -- writing ---------------------------------------------------------------------
    @property
    def next_field(self) -> int:
        """Index of the next field to be written."""
        return self._next

    def write(self, k: int, field: np.ndarray, memory: int | None = None) -> None:
        """Write field ``k`` into memory ``k % 2`` (or ``memory``); it appears line by line in
        video time.

        Fields must be written in increasing order.  The array is kept, not
        copied: do not change it afterwards.

        Parameters
        ----------
        k : int
            Field index, >= the next field expected.
        field : ndarray of uint8, shape (FIELD_ROWS, FIELD_COLS)
        memory : int, optional
            0 or 1 (default ``k % 2``).
        """
        if not (k.__class__ is int and k >= self._next and field.__class__ is np.ndarray
                and field.dtype is _UINT8 and field.shape == _SHAPE):   # the usual call, valid
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < self._next:
                raise ValueError(f"k must be a field index >= {self._next} (fields are written "
                                 f"in order), got {k!r}")
            if not isinstance(field, np.ndarray) or field.shape != _SHAPE \
                    or field.dtype != np.uint8:
                raise ValueError(f"field must be a uint8 array of shape {_SHAPE}, got "
                                 f"{getattr(field, 'dtype', type(field).__name__)} "
                                 f"{getattr(field, 'shape', '')}")
            k = int(k)
        if memory is None:
            m = k & 1
        elif memory in (0, 1) and not isinstance(memory, bool):
            m = int(memory)
        else:
            raise ValueError(f"memory must be 0 or 1, got {memory!r}")
        mem = self._mem[m]
        mem.append(_Version(k, field))
        # drop versions that no read from the floor on can see (a later one of the same
        # parity is complete); before the first read, keep at most _MAX_HISTORY (reads
        # that old are then refused)
        i = 0
        while len(mem) > _HISTORY and i < len(mem) - 1:
            nxt = mem[i + 1]
            later = nxt if nxt.parity == mem[i].parity else next(
                (v for v in mem[i + 2:] if v.parity == mem[i].parity), None)
            if later is not None and (later.done_ns <= self._floor
                                      or (self._floor == 0 and len(mem) > _MAX_HISTORY)):
                self._horizon[m] = max(self._horizon[m], later.done_ns)
                del mem[i]
            elif later is mem[i + 1]:
                break            # one parity: later versions are complete later still
            else:
                i += 1
        self._next = k + 1
        self.rendered += 1

    def memory(self, k: int) -> int:
        """The memory field ``k`` was written to (``k % 2`` without ``memory_of``)."""
        if self._memory_of is None:
            return int(k) & 1
        self.ensure(field_start_ns(k))
        try:
            return self._memories[int(k)]
        except KeyError:
            raise ValueError(f"field {k} has not been written (or is too old to be "
                             f"known)") from None

    def ensure(self, t_hi_ns: int, t_lo_ns: int | None = None) -> None:
        """Write, from the source, every field that has started by ``t_hi_ns``.

        Fields that field ``k + 2`` overwrites completely by ``t_lo_ns`` (the
        earliest time that will still be read) are skipped without asking the
        source.  ``t_lo_ns`` also promises that no later read is older, so
        versions nobody can see any more are dropped.  Without a source only
        that promise is recorded.
        """
        if t_lo_ns is not None and t_lo_ns > self._floor:
            self._floor = t_lo_ns
        src = self._source
        if src is None:
            return
        while field_start_ns(self._next) <= t_hi_ns:
            k = self._next
            if self._memory_of is not None:      # memories chosen as the fields come
                m = self._memory_of(k)
                if m not in (0, 1):
                    raise ValueError(f"memory_of({k}) must be 0 or 1, got {m!r}")
                self._memories[k] = m
                self._memories.pop(k - 64, None)
                data = src(k)
                if data is None:
                    self._next = k + 1
                    self.missed += 1
                else:
                    self.write(k, data, m)
                continue
            if (t_lo_ns is not None and field_start_ns(k + 2) <= t_hi_ns
                    and row_written_ns(k + 2, FIELD_ROWS - 1) <= t_lo_ns):
                m = k & 1
                self._horizon[m] = max(self._horizon[m], row_written_ns(k + 2, FIELD_ROWS - 1))
                self._next = k + 1
                self.skipped_unseen += 1
                continue
            data = src(k)
            if data is None:            # the field never arrived: the memory keeps its old one
                self._next = k + 1
                self.missed += 1
                continue
            self.write(k, data)

    def held(self, memory: int, parity: int, t_ns: int) -> int:
        """The field counter: the newest field whose lines of ``parity`` ``memory`` has
        started to hold by ``t_ns`` (-1 for a blank memory).

        Writes from the source up to ``t_ns`` first.  A field that never
        arrived does not advance it.
        """
        if memory not in (0, 1) or parity not in (0, 1):
            raise ValueError(f"memory and parity must be 0 or 1, got {memory!r}, {parity!r}")
        self.ensure(t_ns)
        for v in reversed(self._mem[memory]):
            if v.parity == parity and v.row0_ns <= t_ns:
                return v.field
        return -1

    # -- reading -----------------------------------------------------------------------
    def _check_time(self, memory: int, t_lo: int) -> None:
        if t_lo < self._horizon[memory]:
            raise ValueError(f"read of memory {memory} at t={t_lo} ns is older than the history "
                             f"kept (from {self._horizon[memory]} ns); reads must follow time")

    def stable(self, memory: int, parity: int, t_lo_ns: int, t_hi_ns: int
               ) -> tuple[np.ndarray, int, int] | None:
        """The lines of ``parity`` of ``memory`` if they do not change during [t_lo, t_hi].

        Returns ``(data, field, until_ns)``: ``data`` (FIELD_ROWS, FIELD_COLS)
        is what every read of those lines sees at any time from ``t_lo_ns``
        up to (not including) ``until_ns`` (field row ``i`` is frame line
        ``2*i + parity``), ``field`` the field it holds (-1 for a blank
        memory).  ``until_ns`` is the first time a newer field's row can
        appear there, counting fields not written yet.  Returns None when a
        field is being written during the interval (the reader must use
        :meth:`read_rows`).  This is the fast path of the host's reads; the
        arrays are read-only by convention.
        """
        if self._source is not None:
            self.ensure(t_hi_ns, t_lo_ns)
        elif t_lo_ns > self._floor:          # ensure() without a source: only the promise
            self._floor = t_lo_ns
        if t_lo_ns < self._horizon[memory]:
            self._check_time(memory, t_lo_ns)
        # the first field not written yet that would land in these lines
        j = self._next + ((parity - self._next) & 1)
        until = (j * FIELD_NS + _ROW0_NS if j % MEMORIES == memory or self._memory_of is not None
                 else _NEVER)
        for v in reversed(self._mem[memory]):
            if v.parity != parity:
                continue
            if t_lo_ns >= v.done_ns:
                if t_hi_ns < until:
                    return v.data, v.field, until
                return None
            if t_hi_ns < v.row0_ns:
                until = v.row0_ns
                continue
            return None
        if t_hi_ns < until:
            return _BLANK, -1, until
        return None

    def read_rows(self, memory: int, parity: int, rows: np.ndarray, cols: np.ndarray,
                  t0_ns: int, step_ns: int = 0) -> tuple[np.ndarray, np.ndarray | int]:
        """Read field rows of ``parity`` from ``memory``; point ``i`` at ``t0 + i*step``.

        Parameters
        ----------
        memory : int
            0 or 1.
        parity : int
            Field row ``i`` is frame line ``2*i + parity``.
        rows, cols : ndarray of int, shape (n,)
            Field rows (0..FIELD_ROWS-1) and pixels (0..FIELD_COLS-1); not
            checked here (see :meth:`read` for a checked read).
        t0_ns, step_ns : int
            Time of the first point and between points.

        Returns
        -------
        values : ndarray of uint8, shape (n,)
        seen : int or ndarray of int, shape (n,)
            The field each point showed (-1: blank memory); an int when all
            points showed the same one.
        """
        n = len(rows)
        t_hi = t0_ns + step_ns * max(n - 1, 0)
        st = self.stable(memory, parity, t0_ns, t_hi)
        if st is not None:
            return st[0][rows, cols], st[1]
        times = t0_ns + step_ns * np.arange(n, dtype=np.int64) if step_ns else t0_ns
        seen = self._shown(memory, parity, rows, times)
        vals = np.zeros(n, np.uint8)
        for v in self._mem[memory]:
            if v.parity == parity:
                m = seen == v.field
                if m.any():
                    vals[m] = v.data[rows[m], cols[m]]
        return vals, seen

    def _shown(self, memory: int, parity: int, rows, times) -> np.ndarray:
        """:meth:`shown` of fields already written (no source, no check)."""
        rows = np.asarray(rows, dtype=np.int64)
        seen = np.full(rows.shape, -1, np.int64)
        row_t = rows * LINE_NS
        for v in self._mem[memory]:          # oldest first: a newer field's rows win
            if v.parity == parity:
                seen[row_t + v.row0_ns <= times] = v.field
        return seen

    def shown(self, memory: int, parity: int, rows, times) -> np.ndarray:
        """The field each of field rows ``rows`` of ``memory`` shows at ``times`` (-1: blank).

        The one answer to "which field does this row show at time t": row ``r``
        of field ``k`` is in memory from :func:`vme_sim.video.row_written_ns`
        ``(k, r)`` on, until a newer field of the same lines writes that row.
        Every read of the host asks it (through :meth:`read_rows` and
        :meth:`stable`, which answers it for a whole field at once), and so
        do the race deadline and the 68000's per-cycle reads.

        Parameters
        ----------
        memory, parity : int
            The memory, and the parity of its lines (field row ``r`` is frame
            line ``2*r + parity``).
        rows : array_like of int, shape (n,)
            Field rows, 0..FIELD_ROWS-1.
        times : int or array_like of int, shape (n,)
            Time of each read (ns).

        Returns
        -------
        ndarray of int64, shape (n,)
        """
        if memory not in (0, 1) or parity not in (0, 1):
            raise ValueError(f"memory and parity must be 0 or 1, got {memory!r}, {parity!r}")
        t = np.asarray(times, dtype=np.int64)
        if t.size:
            self.ensure(int(t.max()), int(t.min()))
            self._check_time(memory, int(t.min()))
        return self._shown(memory, parity, rows, t)

    def read(self, memory: int, lines, cols, t_ns) -> np.ndarray:
        """Checked read of frame ``lines`` and pixels ``cols`` of ``memory`` at ``t_ns``.

        ``t_ns`` is one time or one per point.  Raises :class:`BusError`
        naming the first address outside the 512 x 384 memory.
        """
        if memory not in (0, 1):
            raise ValueError(f"memory must be 0 or 1, got {memory!r}")
        lines = np.atleast_1d(np.asarray(lines, dtype=np.int64))
        cols = np.atleast_1d(np.asarray(cols, dtype=np.int64))
        lines, cols = np.broadcast_arrays(lines, cols)
        bad = (lines < 0) | (lines >= MEMORY_LINES) | (cols < 0) | (cols >= FIELD_COLS)
        if bad.any():
            i = int(bad.argmax())
            raise BusError(f"bus error: memory {memory} has no line {int(lines[i])}, pixel "
                           f"{int(cols[i])} (it holds {MEMORY_LINES} lines x {FIELD_COLS} pixels)")
        t = np.broadcast_to(np.asarray(t_ns, dtype=np.int64), lines.shape)
        if t.size:
            self.ensure(int(t.max()), int(t.min()))
            self._check_time(memory, int(t.min()))
        out = np.zeros(lines.shape, np.uint8)
        rows = lines >> 1
        par = lines & 1
        for p in (0, 1):
            at = par == p
            seen = np.full(lines.shape, -1, np.int64)
            seen[at] = self._shown(memory, p, rows[at], t[at])
            for v in self._mem[memory]:
                m = at & (seen == v.field)
                if m.any():
                    out[m] = v.data[rows[m], cols[m]]
        return out

    def snapshot(self, memory: int, t_ns: int) -> np.ndarray:
        """The whole memory (MEMORY_LINES, FIELD_COLS) as it is at ``t_ns`` (slow)."""
        ll, cc = np.meshgrid(np.arange(MEMORY_LINES), np.arange(FIELD_COLS), indexing="ij")
        return self.read(memory, ll.ravel(), cc.ravel(), t_ns).reshape(MEMORY_LINES, FIELD_COLS)

    def fields_in(self, memory: int) -> list[int]:
        """Indices of the field versions ``memory`` still keeps, oldest first."""
        return [v.field for v in self._mem[memory]]
