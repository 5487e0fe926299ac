"""CCIR 625-line / 50 Hz video timing, in integer nanoseconds.

A frame has 625 lines of 64 us; it is sent as two interlaced fields of
312.5 lines (20 ms) each.  Field ``k`` starts at ``k * FIELD_NS``; even
fields carry the frame's even lines (parity 0), odd fields the odd lines
(parity 1).  The Framestore-7 keeps 512 active lines x 384 pixels of a frame,
that is 256 lines of each field.

Coordinates: a *frame* position is (row, col) in frame lines (0..512) and
pixels (0..384); a *field* position is (row, col) in field lines (0..256) and
pixels.  Field row ``i`` of a field of parity ``p`` is frame row ``2*i + p``.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74, section 2.
"""

from __future__ import annotations

__all__ = [
    "LINE_NS", "LINES_PER_FRAME", "FRAME_NS", "FIELD_NS", "FIELDS_PER_S",
    "FIELD_ROWS", "FIELD_COLS", "MEMORY_LINES", "FIRST_STORED_LINE",
    "PIXEL_ASPECT", "PICTURE_HEIGHT_LINES",
    "field_start_ns", "field_parity", "row_written_ns", "field_row_to_frame",
    "frame_row_to_field",
]

LINE_NS: int = 64_000
"""Duration of one video line (64 us)."""
LINES_PER_FRAME: int = 625
FRAME_NS: int = LINES_PER_FRAME * LINE_NS          # 40 ms
FIELD_NS: int = FRAME_NS // 2                       # 20 ms, exact
FIELDS_PER_S: int = 1_000_000_000 // FIELD_NS       # 50
FIELD_ROWS: int = 256
"""Lines of one field held by the Framestore-7."""
FIELD_COLS: int = 384
"""Pixels per line held by the Framestore-7."""
MEMORY_LINES: int = 2 * FIELD_ROWS                  # 512
FIRST_STORED_LINE: int = 25
"""Line of a field (counted from the field's start) whose video becomes field
row 0 in memory: the 25 lines of vertical blanking come first.  An assumption
(the paper does not say which 256 of the ~287 active lines were kept)."""
PICTURE_HEIGHT_LINES: int = MEMORY_LINES
"""Height of the stored picture in frame lines."""
PIXEL_ASPECT: float = (FIELD_COLS / (4 / 3)) / MEMORY_LINES
"""Width of a round object in pixels per frame line of its height, on a 4:3
picture of 384 pixels by 512 frame lines: 0.5625.  A marker of 1/25 of the
picture height is 20.48 frame lines (10.24 field lines) tall and 11.52 pixels
wide."""


def field_start_ns(k: int) -> int:
    """Start time of field ``k`` (ns); field 0 starts at 0."""
    return int(k) * FIELD_NS


def field_parity(k: int) -> int:
    """Parity of field ``k``: 0 for the even frame lines, 1 for the odd ones."""
    return int(k) & 1


def row_written_ns(k: int, row: int) -> int:
    """Time (ns) at which field row ``row`` of field ``k`` is in memory.

    A line is written during its 64 us line period and taken as written at the
    end of it.
    """
    return field_start_ns(k) + (FIRST_STORED_LINE + int(row) + 1) * LINE_NS


def field_row_to_frame(row, parity: int):
    """Frame row of field row ``row`` (scalar or array) of a field of ``parity``."""
    return 2 * row + parity


def frame_row_to_field(row, parity: int):
    """Field row (float) of frame row ``row`` for a field of ``parity``."""
    return (row - parity) / 2
