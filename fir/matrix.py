"""Search-matrix shapes and scan orders (paper 3.3, 3.4, 3.7; Figs 4 and 6).

A search matrix is the set of lattice points (:mod:`fir.lattice`) inside a
shape, placed relative to a *reference point*: the centre of a rectangle, the
apex of a triangle, the pivot of an arc.  Its points are generated once, as
integer offsets in scan order; each field only adds the reference point (one
numpy addition per axis).  A matrix is finite: when all its points have been
scanned without a hit the marker is missing for that field (3.4).

Sizes are in field units.  A rectangle's height is in field lines and its
width in pixels.  Triangles and arcs are round-world shapes, so their
lengths and radii are in field lines of *physical* size: a column offset of
``c`` pixels counts as ``c / aspect`` field lines (``aspect`` = 1.125, see
:data:`fir.lattice.FIELD_ASPECT`), which keeps a 30-degree triangle a
30-degree triangle on the picture.  Angles are in degrees, 0 pointing down
the picture (+row), 90 to the right (+col).

Scan orders: ``"raster"`` (by row, then column) and ``"middle"`` (middle
outwards: by distance, in physical units, from the centroid of the matrix's
points; ties in raster order).  Scanning from the middle outwards lowers the
mean number of points before a hit (3.7); it does not change the worst case.

Arc points are computed on rings around the pivot (Fig. 6a).  Computing a
point on an arc costs extra time on the 68000 (3.3); a search charges
``arc_point`` for each arc point it scans, on top of ``probe``.  Rings are
``row_step`` field lines apart and points on a ring ``col_step / aspect``
field lines apart along the ring; rounding to whole pixels makes the arc's
no-marker-escapes guarantee approximate (to about half a pixel).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 3.3, 3.4, 3.6, 3.7 and
Figs 4 and 6.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from .lattice import FIELD_ASPECT, Lattice

__all__ = ["Rectangle", "Triangle", "Arc", "Shape", "SearchMatrix", "build_matrix",
           "SCAN_ORDERS", "scan_order"]

SCAN_ORDERS: tuple[str, ...] = ("raster", "middle")


def _positive(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return float(v)


def _finite(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Rectangle:
    """A rectangle centred on the reference point.

    Parameters
    ----------
    height : float
        Field lines (> 0); points with ``|row| <= height / 2``.
    width : float
        Pixels (> 0); points with ``|col| <= width / 2``.
    """

    height: float
    width: float

    def __post_init__(self) -> None:
        _positive("height", self.height)
        _positive("width", self.width)

    def offsets(self, lattice: Lattice, aspect: float = FIELD_ASPECT):
        """Lattice points inside, raster order (rows, cols int64 arrays)."""
        return lattice.points(-self.height / 2, self.height / 2, -self.width / 2, self.width / 2)


@dataclass(frozen=True)
class Triangle:
    """A triangle (a sector) with its apex on the reference point.

    Parameters
    ----------
    length : float
        Distance from the apex to the base along the axis, field lines (> 0).
    angle_deg : float
        Apical angle, 0 < angle < 180 degrees.
    direction_deg : float
        Direction of the axis from the apex; 0 = down (+row), 90 = right.
    skip_rows : int
        Matrix rows skipped at the apex: points closer to the apex (along the
        axis) than ``skip_rows * row_step`` field lines are left out, because
        the next marker is known to be at least that far away (Fig. 4).
    max_distance : float or None
        Points farther than this from the apex (straight-line distance, field
        lines of physical size) are left out: the triangle stops before the
        next marker along a chain when that marker is known to be farther from
        the apex than the one searched for (its far corners are cut off; the
        shape stays convex, a run of lattice points per row).  ``None``
        (default): no limit.
    """

    length: float
    angle_deg: float
    direction_deg: float = 0.0
    skip_rows: int = 0
    max_distance: float | None = None

    def __post_init__(self) -> None:
        _positive("length", self.length)
        a = _finite("angle_deg", self.angle_deg)
        if not 0 < a < 180:
            raise ValueError(f"angle_deg must lie between 0 and 180 degrees, got {a!r}")
        _finite("direction_deg", self.direction_deg)
        if isinstance(self.skip_rows, bool) or not isinstance(self.skip_rows, int) \
                or self.skip_rows < 0:
            raise ValueError(f"skip_rows must be a whole number >= 0, got {self.skip_rows!r}")
        if self.max_distance is not None:
            _positive("max_distance", self.max_distance)

    def offsets(self, lattice: Lattice, aspect: float = FIELD_ASPECT):
        """Lattice points inside, raster order (rows, cols int64 arrays)."""
        reach = self.length / math.cos(math.radians(min(self.angle_deg, 179.0)) / 2)
        if self.max_distance is not None:
            reach = min(reach, self.max_distance)
        rows, cols = lattice.points(-reach, reach, -reach * aspect, reach * aspect)
        th = math.radians(self.direction_deg)
        x = cols / aspect
        axial = rows * math.cos(th) + x * math.sin(th)
        lateral = -rows * math.sin(th) + x * math.cos(th)
        tan = math.tan(math.radians(self.angle_deg) / 2)
        eps = 1e-9
        keep = ((axial >= self.skip_rows * lattice.row_step - eps) & (axial <= self.length + eps)
                & (np.abs(lateral) <= axial * tan + eps))
        if self.max_distance is not None:
            keep &= rows ** 2 + x ** 2 <= self.max_distance ** 2 + eps
        return rows[keep], cols[keep]


@dataclass(frozen=True)
class Arc:
    """A sector of an annulus around the reference point (the pivot), Fig. 6a.

    Parameters
    ----------
    inner_radius, outer_radius : float
        Field lines, ``0 <= inner < outer``.
    start_deg, end_deg : float
        Angles of the sector's sides, ``start < end``, within 360 degrees;
        0 = down (+row), 90 = right (+col).
    """

    inner_radius: float
    outer_radius: float
    start_deg: float
    end_deg: float

    def __post_init__(self) -> None:
        inner = _finite("inner_radius", self.inner_radius)
        outer = _positive("outer_radius", self.outer_radius)
        if inner < 0 or inner >= outer:
            raise ValueError(f"inner_radius must satisfy 0 <= inner_radius < outer_radius "
                             f"({outer!r}), got {inner!r}")
        s, e = _finite("start_deg", self.start_deg), _finite("end_deg", self.end_deg)
        if not s < e <= s + 360:
            raise ValueError(f"end_deg must lie in (start_deg, start_deg + 360], got "
                             f"start_deg={s!r}, end_deg={e!r}")

    def offsets(self, lattice: Lattice, aspect: float = FIELD_ASPECT):
        """Points on rings around the pivot, ring by ring (rows, cols int64 arrays)."""
        dr = lattice.row_step
        ds = lattice.col_step / aspect
        out_r, out_c = [], []
        n_rings = int(math.floor((self.outer_radius - self.inner_radius) / dr + 1e-9)) + 1
        s, e = math.radians(self.start_deg), math.radians(self.end_deg)
        for k in range(n_rings):
            r = self.inner_radius + k * dr
            if r <= 0:
                out_r.append(np.zeros(1))
                out_c.append(np.zeros(1))
                continue
            n = max(1, int(math.ceil((e - s) * r / ds - 1e-9)))
            th = np.linspace(s, e, n + 1)
            out_r.append(r * np.cos(th))
            out_c.append(r * np.sin(th) * aspect)
        rows = np.rint(np.concatenate(out_r)).astype(np.int64)
        cols = np.rint(np.concatenate(out_c)).astype(np.int64)
        # drop repeated pixels, keeping the first
        key = rows * 1_000_003 + cols
        _, first = np.unique(key, return_index=True)
        first.sort()
        return rows[first], cols[first]


Shape = Union[Rectangle, Triangle, Arc]


def scan_order(rows: np.ndarray, cols: np.ndarray, order: str,
               aspect: float = FIELD_ASPECT) -> np.ndarray:
    """Permutation putting points (rows, cols) in scan order ``"raster"`` or ``"middle"``."""
    if order not in SCAN_ORDERS:
        raise ValueError(f"order must be one of {SCAN_ORDERS}, got {order!r}")
    rows = np.asarray(rows)
    cols = np.asarray(cols)
    if order == "raster" or len(rows) == 0:
        return np.lexsort((cols, rows))
    mr, mc = rows.mean(), cols.mean()
    dist = (rows - mr) ** 2 + ((cols - mc) / aspect) ** 2
    dist = np.round(dist, 9)
    return np.lexsort((cols, rows, dist))


@dataclass(frozen=True, eq=False)
class SearchMatrix:
    """A shape's lattice points as integer offsets from its reference point, in scan order.

    Attributes
    ----------
    shape : Rectangle, Triangle or Arc
    lattice : Lattice
    order : str
        ``"raster"`` or ``"middle"``.
    rows, cols : ndarray of int64, shape (n,)
        Offsets in field lines and pixels, read-only, in scan order.
    """

    shape: Shape
    lattice: Lattice
    order: str
    rows: np.ndarray = field(repr=False)
    cols: np.ndarray = field(repr=False)

    @property
    def n_points(self) -> int:
        """Number of matrix points."""
        return len(self.rows)

    @property
    def is_arc(self) -> bool:
        """True for arc matrices, whose points are charged ``arc_point`` as well."""
        return isinstance(self.shape, Arc)

    def extent(self) -> tuple[int, int, int, int]:
        """(row_min, row_max, col_min, col_max) of the offsets; zeros when empty."""
        if not len(self.rows):
            return (0, 0, 0, 0)
        return (int(self.rows.min()), int(self.rows.max()), int(self.cols.min()),
                int(self.cols.max()))

    def place(self, ref_row: int, ref_col: int) -> tuple[np.ndarray, np.ndarray]:
        """Absolute points (rows, cols) for a reference point, in scan order."""
        return self.rows + ref_row, self.cols + ref_col

    @functools.cached_property
    def offsets(self) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """The offsets (rows, cols) as tuples of Python ints, for a fast lookup of one point."""
        return tuple(self.rows.tolist()), tuple(self.cols.tolist())


def build_matrix(shape: Shape, lattice: Lattice, order: str = "raster",
                 aspect: float = FIELD_ASPECT) -> SearchMatrix:
    """Generate a shape's matrix points once, as offsets in scan order.

    Parameters
    ----------
    shape : Rectangle, Triangle or Arc
    lattice : Lattice
        Rectangles and triangles take its points; arcs take its steps.
    order : {"raster", "middle"}
    aspect : float
        Pixels per field line of a round object.

    Examples
    --------
    >>> from fir.lattice import Lattice
    >>> m = build_matrix(Rectangle(10, 10), Lattice(5, 5))
    >>> m.n_points, m.rows[:3].tolist(), m.cols[:3].tolist()
    (9, [-5, -5, -5], [-5, 0, 5])
    """
    if not isinstance(shape, (Rectangle, Triangle, Arc)):
        raise TypeError(f"shape must be a Rectangle, Triangle or Arc, got {shape!r}")
    if not isinstance(lattice, Lattice):
        raise TypeError(f"lattice must be a Lattice, got {lattice!r}")
    if order not in SCAN_ORDERS:
        raise ValueError(f"order must be one of {SCAN_ORDERS}, got {order!r}")
    rows, cols = shape.offsets(lattice, aspect)
    perm = scan_order(rows, cols, order, aspect)
    rows = np.ascontiguousarray(rows[perm], dtype=np.int64)
    cols = np.ascontiguousarray(cols[perm], dtype=np.int64)
    rows.setflags(write=False)
    cols.setflags(write=False)
    return SearchMatrix(shape, lattice, order, rows, cols)
