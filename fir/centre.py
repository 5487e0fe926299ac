"""Finding a marker's centre from one white point (paper Fig. 3 and Discussion).

:func:`chord_centre` is the paper's method.  From the first white point P it
scans left and right along P's line to the marker's edges h1 and h2; at
their midpoint it scans up and down to the edges v1 and v2; at their
midpoint M it scans horizontally once more.  The midpoint of that last chord
is the centre.  Every pixel is read through the port (six ``port.run``
calls, or three ``port.run2`` calls that read the same pixels in the same
order on a port offering the fast verbs, see :mod:`fir.port`) and ``centre``
is charged once.

Midpoints.  The scans run along whole pixels, so the column of the vertical
scan and the line of the last horizontal scan are the *integer* midpoints
(rounded down) of the chords before them.  The returned centre is not
rounded: its row is the exact midpoint of the vertical chord v1..v2 and its
column the exact midpoint of the last horizontal chord, so it can end in .5.
On an ideal round marker drawn on pixels the error is below one pixel.

:func:`cog_centre` is the Discussion's alternative, the centre of gravity of
the white image holding P.  It starts from the box a round marker needs
whatever point of it P is (``2 * ceil(d) + 1`` lines by
``2 * ceil(d * aspect) + 1`` pixels centred on P) and grows the box one line
or column at a time on every side whose border still holds a pixel of P's
image (the white pixels 8-connected to P), so that a blurred streak several
diameters long is summed whole instead of being cut off at the box (which
pulled the centre towards P), while a neighbouring marker's image in the box
is left out.  Every pixel is read once through ``port.read`` and charged
``cog_pixel``; see :func:`cog_centre` for the exact rule and its limits.

The optional diameter check (Discussion) compares the vertical chord and the
last horizontal chord with the marker's diameter; it is charged
``diameter_check`` once per candidate.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Fig. 3 and section 5.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from .lattice import DEFAULT_DIAMETER_ROWS, FIELD_ASPECT
from .cog_fill import kernel as fill_kernel, new_state as new_fill_state
from .port import fast_verbs

__all__ = ["Chords", "chord_centre", "cog_centre", "cog_box_limits", "diameter_ok", "run_limits",
           "COG_MAX_DIAMETERS"]

log = logging.getLogger(__name__)

COG_MAX_DIAMETERS: float = 6.0
"""Largest box the centre of gravity grows to, in marker diameters per axis."""


@dataclass(frozen=True)
class Chords:
    """Result of :func:`chord_centre`.

    Attributes
    ----------
    row, col : float
        The centre in field lines and pixels.
    height : int
        Length of the vertical chord v1..v2 in field lines (pixels counted).
    width : int
        Length of the last horizontal chord in pixels.
    """

    row: float
    col: float
    height: int
    width: int


def run_limits(diameter_rows: float = DEFAULT_DIAMETER_ROWS,
               aspect: float = FIELD_ASPECT) -> tuple[int, int]:
    """Longest run (vertical, horizontal) a chord scan follows: twice the diameter."""
    return (int(math.ceil(2 * diameter_rows)), int(math.ceil(2 * diameter_rows * aspect)))


def chord_centre(port, row: int, col: int, limit_rows: int = 21, limit_cols: int = 24,
                 clip: bool = False) -> Chords:
    """Centre of the marker holding white point (row, col), by the chords of Fig. 3.

    Parameters
    ----------
    port : PixelPort
        Read through ``port.run``; ``centre`` is charged once.
    row, col : int
        The first white point P (field line, pixel).
    limit_rows, limit_cols : int
        Longest run followed up/down and left/right (a blob larger than that
        is cut off).
    clip : bool
        Stop each run at the picture's edge instead of reading past it (a
        run that would leave the picture raises IndexError otherwise).  Used
        when the plan checks bounds; charges ``bounds_check`` once per run.

    Returns
    -------
    Chords
        The centre (float row, float col) and the two diameters measured.
    """
    fv = fast_verbs(port)
    if fv is not None:
        return _chords2(fv[1], port, row, col, limit_rows, limit_cols, clip)
    run = port.run
    if clip:
        h, w = port.shape
        port.charge("bounds_check", 6)
        left = run(row, col, 0, -1, min(limit_cols, col))
        right = run(row, col, 0, 1, min(limit_cols, w - 1 - col))
        mc = col + ((right - left) >> 1)
        up = run(row, mc, -1, 0, min(limit_rows, row))
        down = run(row, mc, 1, 0, min(limit_rows, h - 1 - row))
        mr = row + ((down - up) >> 1)
        left2 = run(mr, mc, 0, -1, min(limit_cols, mc))
        right2 = run(mr, mc, 0, 1, min(limit_cols, w - 1 - mc))
    else:
        left = run(row, col, 0, -1, limit_cols)
        right = run(row, col, 0, 1, limit_cols)
        mc = col + ((right - left) >> 1)
        up = run(row, mc, -1, 0, limit_rows)
        down = run(row, mc, 1, 0, limit_rows)
        mr = row + ((down - up) >> 1)
        left2 = run(mr, mc, 0, -1, limit_cols)
        right2 = run(mr, mc, 0, 1, limit_cols)
    port.charge("centre", 1)
    return Chords(row + (down - up) / 2, mc + (right2 - left2) / 2, up + down + 1,
                  left2 + right2 + 1)


def _chords2(run2, port, row: int, col: int, limit_rows: int, limit_cols: int,
             clip: bool) -> Chords:
    """:func:`chord_centre` through the port's ``run2``: the same six runs, three calls."""
    if clip:
        h, w = port.shape
        port.charge("bounds_check", 6)
        left, right = run2(row, col, True, min(limit_cols, col), min(limit_cols, w - 1 - col))
        mc = col + ((right - left) >> 1)
        up, down = run2(row, mc, False, min(limit_rows, row), min(limit_rows, h - 1 - row))
        mr = row + ((down - up) >> 1)
        left2, right2 = run2(mr, mc, True, min(limit_cols, mc), min(limit_cols, w - 1 - mc))
    else:
        left, right = run2(row, col, True, limit_cols, limit_cols)
        mc = col + ((right - left) >> 1)
        up, down = run2(row, mc, False, limit_rows, limit_rows)
        mr = row + ((down - up) >> 1)
        left2, right2 = run2(mr, mc, True, limit_cols, limit_cols)
    port.charge("centre", 1)
    return Chords(row + (down - up) / 2, mc + (right2 - left2) / 2, up + down + 1,
                  left2 + right2 + 1)


def cog_box_limits(diameter_rows: float = DEFAULT_DIAMETER_ROWS, aspect: float = FIELD_ASPECT,
                   max_diameters: float = COG_MAX_DIAMETERS) -> tuple[int, int, int, int]:
    """Sizes of the centre-of-gravity box: ``(half_rows, half_cols, max_rows, max_cols)``.

    The box starts ``P +- half_rows`` lines by ``P +- half_cols`` pixels
    (``half_rows = ceil(d)``, ``half_cols = ceil(d * aspect)``) and grows to
    at most ``max_rows`` lines by ``max_cols`` pixels
    (``ceil(max_diameters * d)`` and ``ceil(max_diameters * d * aspect)``,
    never less than the starting box).
    """
    if isinstance(diameter_rows, bool) or not isinstance(diameter_rows, (int, float)) or \
            not math.isfinite(diameter_rows) or diameter_rows <= 0:
        raise ValueError(f"diameter_rows must be a finite number > 0, got {diameter_rows!r}")
    if isinstance(aspect, bool) or not isinstance(aspect, (int, float)) or \
            not math.isfinite(aspect) or aspect <= 0:
        raise ValueError(f"aspect must be a finite number > 0, got {aspect!r}")
    if isinstance(max_diameters, bool) or not isinstance(max_diameters, (int, float)) or \
            not math.isfinite(max_diameters) or max_diameters <= 0:
        raise ValueError(f"max_diameters must be a finite number > 0, got {max_diameters!r}")
    hr = int(math.ceil(diameter_rows))
    hc = int(math.ceil(diameter_rows * aspect))
    max_r = max(2 * hr + 1, int(math.ceil(max_diameters * diameter_rows)))
    max_c = max(2 * hc + 1, int(math.ceil(max_diameters * diameter_rows * aspect)))
    return hr, hc, max_r, max_c


def cog_centre(port, row: int, col: int, diameter_rows: float = DEFAULT_DIAMETER_ROWS,
               aspect: float = FIELD_ASPECT, clip: bool = False,
               max_diameters: float = COG_MAX_DIAMETERS) -> Chords:
    """Centre of gravity of the white object holding white point (row, col), in a growing box.

    The rule, as a 1991 program would run it with the port's verbs:

    1. Read the starting box, ``row +- ceil(d)`` lines by
       ``col +- ceil(d * aspect)`` pixels (it holds a round marker whatever
       point of it P is), into the host's memory.
    2. The *object* is the set of white pixels of the box 8-connected to P
       inside the box (a seed fill from P over the pixels read).
    3. In passes over the sides in the order top, bottom, left, right, a
       side whose border line (the box's outermost line or column on that
       side) holds a pixel of the object grows by one line (column), read
       across the box's current width (height); the object is extended by
       the seed fill over the new pixels.  A side stops growing when the box
       has reached ``ceil(max_diameters * d)`` lines (top and bottom) or
       ``ceil(max_diameters * d * aspect)`` pixels (left and right), or, with
       ``clip``, the picture's edge.  The passes end when no side grew.
    4. The centre is the mean (row, col) of the object's pixels.

    When no side was stopped by the limit or the edge, no border of the final
    box holds a pixel of the object, so the object is the whole 8-connected
    white image that contains P (a connected image cannot leave a box
    without crossing its border): a blurred streak is summed whole wherever
    P lies in it, and the result does not depend on P.  An image larger than
    the limit is cut off at it (logged at DEBUG).

    Other white objects.  White pixels of the box that do not touch P's
    image (a neighbouring marker, a reflection) are read and charged but
    neither summed nor a reason to grow; an image that touches P's image
    (8-connected, e.g. two streaks run together) is summed with it.  As for
    the chord centre, the search's exclusion areas (section 3.5) decide only
    whether a centre is computed from P at all.

    Cost.  Every pixel is read exactly once, through ``port.read`` with
    ``op="cog_pixel"``, so the charge is the final box's area times
    ``cog_pixel``; the seed fill over the pixels read, like adding a pixel
    into the sums, is taken to be part of that per-pixel cost.  With
    ``clip`` one ``bounds_check`` is charged for the starting box (which is
    cut to the picture) and one for each growth step considered (the new
    line is compared with the picture's edge; a side at the edge stops
    growing).  Without ``clip`` a box reaching past the edge makes the port
    raise IndexError (the emulator's bus error).

    Two paths.  With numba (the ``fast`` extra) the object is kept by a compiled seed fill
    (:mod:`fir.cog_fill`); without it, or with ``FIR_COMPILED=0``, in Python sets (the
    reference).  Both make the same reads and charges in the same order and give the same
    result.

    Parameters
    ----------
    port : PixelPort
    row, col : int
        The first white point P (field line, pixel).
    diameter_rows : float
        Marker diameter d in field lines.
    aspect : float
        Pixels per field line of a round object (:data:`fir.lattice.FIELD_ASPECT`).
    clip : bool
        Keep the box inside the picture (charging ``bounds_check``).
    max_diameters : float
        Largest box, in diameters per axis (default 6: a streak of up to
        about five diameters of blur is summed whole).

    Returns
    -------
    Chords
        Centre of gravity (float row, float col) in field lines and pixels;
        ``height``/``width`` are the object's extent per axis.

    Raises
    ------
    ValueError
        For a diameter, aspect or limit that is not a finite number > 0.
    IndexError, TimeoutError
        From the port (a read past the edge without ``clip``; the deadline).

    References
    ----------
    Keemink, Hoek van Dijke and Snijders (1991), section 5: "calculating the
    centre of gravity would be a better alternative, but it takes too much
    time".
    """
    limits = cog_box_limits(diameter_rows, aspect, max_diameters)
    grow = fill_kernel()
    if grow is None:
        return _cog_reference(port, row, col, limits, clip)
    return _cog_compiled(port, row, col, limits, clip, grow)


def _cog_reference(port, row: int, col: int, limits: tuple, clip: bool) -> Chords:
    """:func:`cog_centre`'s rule with the white pixels and the object in Python sets (the
    reference; ``limits`` from :func:`cog_box_limits`)."""
    return _cog_grow(port, row, col, limits, clip, _SetFill())


def _cog_compiled(port, row: int, col: int, limits: tuple, clip: bool, grow) -> Chords:
    """:func:`cog_centre`'s rule with the object kept by the compiled fill ``grow``
    (:mod:`fir.cog_fill`): the same reads and charges as :func:`_cog_reference`, in the same
    order, and the same result."""
    return _cog_grow(port, row, col, limits, clip, _ArrayFill(grow, row, col, limits))


def _box_points(r0: int, r1: int, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
    """Every (row, col) of the box, row by row: ``np.mgrid[r0:r1 + 1, c0:c1 + 1]`` flattened,
    built without mgrid's index machinery where the box is not empty."""
    if r1 < r0 or c1 < c0:     # a box clipped away (P off the picture): as mgrid does
        rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        return rr.ravel(), cc.ravel()
    rr = np.arange(r0, r1 + 1).repeat(c1 - c0 + 1)
    cc = np.empty((r1 - r0 + 1, c1 - c0 + 1), np.int64)
    cc[:] = np.arange(c0, c1 + 1)
    return rr, cc.ravel()


def _cog_grow(port, row: int, col: int, limits: tuple, clip: bool, obj) -> Chords:
    """The reads, charges and growth of :func:`cog_centre`, with P's image kept by ``obj``
    (a :class:`_SetFill` or an :class:`_ArrayFill`)."""
    hr, hc, max_r, max_c = limits
    r0, r1, c0, c1 = row - hr, row + hr, col - hc, col + hc
    h = w = 0
    if clip:
        h, w = port.shape
        port.charge("bounds_check", 1)
        r0, r1, c0, c1 = max(r0, 0), min(r1, h - 1), max(c0, 0), min(c1, w - 1)
    read = port.read
    rr, cc = _box_points(r0, r1, c0, c1)
    obj.start(rr, cc, read(rr, cc, op="cog_pixel"), row, col)
    # top, bottom, left, right may still grow; with no object (P not white) none does: no
    # border can hold one of its pixels, and none joins later
    open_ = [obj.n > 0] * 4
    cut = False
    while True:
        grew = False
        for side in range(4):
            if not open_[side]:
                continue
            edge = (r0, r1, c0, c1)[side]
            if not obj.on_border(side < 2, edge):
                continue
            if (r1 - r0 + 1 >= max_r) if side < 2 else (c1 - c0 + 1 >= max_c):
                open_[side] = False
                cut = True
                continue
            if clip:
                port.charge("bounds_check", 1)
                if edge == (0, h - 1, 0, w - 1)[side]:
                    open_[side] = False
                    continue
            new = edge - 1 if side in (0, 2) else edge + 1
            if side < 2:
                lc = np.arange(c0, c1 + 1)
                lr = np.full(len(lc), new)
            else:
                lr = np.arange(r0, r1 + 1)
                lc = np.full(len(lr), new)
            got = read(lr, lc, op="cog_pixel")
            if side == 0:
                r0 = new
            elif side == 1:
                r1 = new
            elif side == 2:
                c0 = new
            else:
                c1 = new
            obj.add(lr, lc, got)
            grew = True
        if not grew:
            break
    if cut:
        log.debug("centre of gravity at (%d, %d): white image cut off at the %d x %d box limit",
                  row, col, max_r, max_c)
    if not obj.n:  # cannot happen for a white P, but a port may disagree
        return Chords(float(row), float(col), 0, 0)
    return obj.centre()


class _SetFill:
    """P's image for :func:`_cog_grow` in Python sets: the white pixels read and not (yet)
    found to belong to it, and the image itself (an :class:`_Object`); the reference."""

    def __init__(self) -> None:
        self.white: set[tuple[int, int]] = set()
        self.obj = _Object()

    @property
    def n(self) -> int:
        return self.obj.n

    def start(self, rr, cc, got, row: int, col: int) -> None:
        """The starting box's answers: the image is the fill from P if P is white."""
        self.white = white = set(zip(rr[got].tolist(), cc[got].tolist()))
        if (row, col) in white:
            white.discard((row, col))
            self.obj.fill([(row, col)], white)

    def on_border(self, is_line: bool, edge: int) -> bool:
        """Whether the image has a pixel on line (``is_line``) or column ``edge``."""
        return bool((self.obj.rows if is_line else self.obj.cols).get(edge))

    def add(self, lr, lc, got) -> None:
        """A new line's answers: the image grows over the white pixels touching it."""
        line = list(zip(lr[got].tolist(), lc[got].tolist()))
        self.white.update(line)
        obj = self.obj
        obj.fill([p for p in line if obj.touches(p)], self.white)

    def centre(self) -> Chords:
        o = self.obj
        return Chords(o.sum_r / o.n, o.sum_c / o.n, max(o.rows) - min(o.rows) + 1,
                      max(o.cols) - min(o.cols) + 1)


class _ArrayFill:
    """P's image for :func:`_cog_grow` in the arrays of :mod:`fir.cog_fill`, extended by its
    compiled fill ``grow``: the same pixels as :class:`_SetFill` after every read."""

    def __init__(self, grow, row: int, col: int, limits: tuple) -> None:
        _, _, max_r, max_c = limits
        # P is at index (max_r, max_c): a box of at most max_r x max_c that holds P keeps a
        # border of unread pixels inside the state
        (self.state, self.rcnt, self.ccnt, self.acc, self.stack, self.pr,
         self.pc) = new_fill_state(max_r, max_c)
        self.orow, self.ocol = row - self.pr, col - self.pc
        self.grow = grow

    @property
    def n(self) -> int:
        return int(self.acc[2])

    def start(self, rr, cc, got, row: int, col: int) -> None:
        self.grow(self.state, self.rcnt, self.ccnt, self.acc, self.stack, rr, cc, got,
                  self.orow, self.ocol, self.pr, self.pc)

    def on_border(self, is_line: bool, edge: int) -> bool:
        return bool(self.rcnt[edge - self.orow] if is_line else self.ccnt[edge - self.ocol])

    def add(self, lr, lc, got) -> None:
        self.grow(self.state, self.rcnt, self.ccnt, self.acc, self.stack, lr, lc, got,
                  self.orow, self.ocol, -1, -1)

    def centre(self) -> Chords:
        n = int(self.acc[2])
        lines = np.flatnonzero(self.rcnt)
        columns = np.flatnonzero(self.ccnt)
        return Chords(int(self.acc[0]) / n, int(self.acc[1]) / n, int(lines[-1] - lines[0]) + 1,
                      int(columns[-1] - columns[0]) + 1)


class _Object:
    """The pixels of one 8-connected white image found so far, with its sums."""

    __slots__ = ("pixels", "rows", "cols", "sum_r", "sum_c", "n")

    def __init__(self) -> None:
        self.pixels: set[tuple[int, int]] = set()
        self.rows: dict[int, int] = {}    # pixels of the object on each line
        self.cols: dict[int, int] = {}    # and in each column
        self.sum_r = 0
        self.sum_c = 0
        self.n = 0

    def touches(self, p: tuple[int, int]) -> bool:
        r, c = p
        px = self.pixels
        return any((r + dr, c + dc) in px for dr in (-1, 0, 1) for dc in (-1, 0, 1))

    def fill(self, seeds, white: set) -> None:
        """Add ``seeds`` and the pixels of ``white`` 8-connected to them (taken out of ``white``).

        The object's pixel set, its counts a line and a column, and its sums do
        not depend on the order the pixels are taken in; once ``white`` is
        empty no neighbour can join, so the rest of the stack is only counted.
        """
        stack = list(seeds)
        discard = white.discard
        for p in stack:
            discard(p)
        px, rows, cols = self.pixels, self.rows, self.cols
        add, push, pop = px.add, stack.append, stack.pop
        rget, cget = rows.get, cols.get
        sum_r = sum_c = n = 0
        while stack:
            p = pop()
            if p in px:
                continue
            add(p)
            r, c = p
            rows[r] = rget(r, 0) + 1
            cols[c] = cget(c, 0) + 1
            sum_r += r
            sum_c += c
            n += 1
            if white:
                for q in ((r - 1, c - 1), (r - 1, c), (r - 1, c + 1), (r, c - 1), (r, c + 1),
                          (r + 1, c - 1), (r + 1, c), (r + 1, c + 1)):
                    if q in white:
                        discard(q)
                        push(q)
        self.sum_r += sum_r
        self.sum_c += sum_c
        self.n += n


def diameter_ok(port, chords: Chords, min_height: float, min_width: float) -> bool:
    """The diameter check: both chords at least as long as required; charges ``diameter_check``."""
    port.charge("diameter_check", 1)
    return chords.height >= min_height and chords.width >= min_width
