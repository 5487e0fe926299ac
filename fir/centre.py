"""Finding a marker's centre from one white point (paper Fig. 3 and Discussion).

:func:`chord_centre` is the paper's method.  From the first white point P it
scans left and right along P's line to the marker's edges h1 and h2; at
their midpoint it scans up and down to the edges v1 and v2; at their
midpoint M it scans horizontally once more.  The midpoint of that last chord
is the centre.  Every pixel is read through the port (six ``port.run``
calls) and ``centre`` is charged once.

Midpoints.  The scans run along whole pixels, so the column of the vertical
scan and the line of the last horizontal scan are the *integer* midpoints
(rounded down) of the chords before them.  The returned centre is not
rounded: its row is the exact midpoint of the vertical chord v1..v2 and its
column the exact midpoint of the last horizontal chord, so it can end in .5.
On an ideal round marker drawn on pixels the error is below one pixel.

:func:`cog_centre` is the Discussion's alternative, the centre of gravity of
the marker's pixels: it reads a box of ``2 * ceil(d) + 1`` lines by
``2 * ceil(d * aspect) + 1`` pixels around P (enough to hold the whole marker
whatever point of it P is) and charges ``cog_pixel`` for each pixel read.
Any other white object inside that box biases it.

The optional diameter check (Discussion) compares the vertical chord and the
last horizontal chord with the marker's diameter; it is charged
``diameter_check`` once per candidate.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Fig. 3 and section 5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .lattice import DEFAULT_DIAMETER_ROWS, FIELD_ASPECT

__all__ = ["Chords", "chord_centre", "cog_centre", "diameter_ok", "run_limits"]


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


def cog_centre(port, row: int, col: int, diameter_rows: float = DEFAULT_DIAMETER_ROWS,
               aspect: float = FIELD_ASPECT, clip: bool = False) -> Chords:
    """Centre of gravity of the white pixels in a box around white point (row, col).

    The box is ``row +- ceil(d)`` lines by ``col +- ceil(d * aspect)`` pixels;
    every pixel in it is read through ``port.read`` with ``op="cog_pixel"``.
    With ``clip`` the box is cut to the picture (charging one
    ``bounds_check``); otherwise a box past the edge raises IndexError.

    Returns
    -------
    Chords
        Centre of gravity; ``height``/``width`` are the white extent per axis.
    """
    hr = int(math.ceil(diameter_rows))
    hc = int(math.ceil(diameter_rows * aspect))
    r0, r1, c0, c1 = row - hr, row + hr, col - hc, col + hc
    if clip:
        h, w = port.shape
        port.charge("bounds_check", 1)
        r0, r1, c0, c1 = max(r0, 0), min(r1, h - 1), max(c0, 0), min(c1, w - 1)
    rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
    rr = rr.ravel()
    cc = cc.ravel()
    white = port.read(rr, cc, op="cog_pixel")
    if not white.any():  # cannot happen for a white P, but a port may disagree
        return Chords(float(row), float(col), 0, 0)
    wr, wc = rr[white], cc[white]
    return Chords(float(wr.mean()), float(wc.mean()), int(wr.max() - wr.min() + 1),
                  int(wc.max() - wc.min() + 1))


def diameter_ok(port, chords: Chords, min_height: float, min_width: float) -> bool:
    """The diameter check: both chords at least as long as required; charges ``diameter_check``."""
    port.charge("diameter_check", 1)
    return chords.height >= min_height and chords.width >= min_width
