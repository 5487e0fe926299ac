"""Tests of the matrix shapes, their points and the scan orders (3.3, 3.7)."""

import math

import numpy as np
import pytest

from fir.lattice import Lattice
from fir.matrix import Arc, Rectangle, Triangle, build_matrix, scan_order

L5 = Lattice(5, 5)


def _set(m):
    return set(zip(m.rows.tolist(), m.cols.tolist()))


def test_rectangle_points():
    """A rectangle centred on the reference holds the lattice points within half its sizes."""
    m = build_matrix(Rectangle(10, 20), L5, "raster")
    assert _set(m) == {(r, c) for r in (-5, 0, 5) for c in (-10, -5, 0, 5, 10)}
    assert m.rows.tolist()[:5] == [-5] * 5 and not m.rows.flags.writeable


def test_triangle_points_and_skipped_rows():
    """A downward triangle holds |col|/1.125 <= row*tan(angle/2); skip_rows drops apex rows."""
    m = build_matrix(Triangle(length=15, angle_deg=90), L5, "raster")
    expect = {(r, c) for r in (0, 5, 10, 15) for c in range(-20, 21, 5) if abs(c) / 1.125 <= r}
    assert _set(m) == expect
    s = build_matrix(Triangle(length=15, angle_deg=90, skip_rows=2), L5, "raster")
    assert _set(s) == {p for p in expect if p[0] >= 10}


def test_triangle_direction():
    """A triangle pointing right (90 deg) holds points to the right of its apex."""
    m = build_matrix(Triangle(length=20, angle_deg=40, direction_deg=90), L5)
    assert (m.cols >= 0).all() and (m.cols > 0).any()
    assert (np.abs(m.rows) <= m.cols / 1.125 * math.tan(math.radians(20)) + 1e-9).all()


def test_arc_points_on_rings():
    """Arc points lie on rings around the pivot, inside the sector."""
    m = build_matrix(Arc(40, 50, -30, 30), L5)
    rad = np.hypot(m.rows, m.cols / 1.125)
    ang = np.degrees(np.arctan2(m.cols / 1.125, m.rows))
    assert m.is_arc
    assert ((np.abs(rad - 40) < 1) | (np.abs(rad - 45) < 1) | (np.abs(rad - 50) < 1)).all()
    assert (ang >= -31).all() and (ang <= 31).all()
    assert len(set(zip(m.rows.tolist(), m.cols.tolist()))) == m.n_points


def test_raster_order():
    """Raster order: by row, then column."""
    m = build_matrix(Triangle(20, 60), L5, "raster")
    keys = list(zip(m.rows.tolist(), m.cols.tolist()))
    assert keys == sorted(keys)


def test_middle_outwards_order():
    """Middle-outwards order starts at the centroid and never moves inwards."""
    m = build_matrix(Rectangle(20, 20), L5, "middle")
    assert (m.rows[0], m.cols[0]) == (0, 0)
    d = m.rows.astype(float) ** 2 + (m.cols / 1.125) ** 2
    assert (np.diff(d) >= -1e-9).all()


def test_place_adds_reference():
    """place() adds the reference point to every offset."""
    m = build_matrix(Rectangle(10, 10), L5)
    r, c = m.place(100, 200)
    assert (r - 100 == m.rows).all() and (c - 200 == m.cols).all()


def test_bad_shapes():
    """Sizes must be positive and angles within range."""
    with pytest.raises(ValueError, match="height"):
        Rectangle(0, 10)
    with pytest.raises(ValueError, match="angle_deg"):
        Triangle(10, 180)
    with pytest.raises(ValueError, match="inner_radius"):
        Arc(50, 40, 0, 10)
    with pytest.raises(ValueError, match="order"):
        scan_order(np.zeros(1), np.zeros(1), "spiral")


def test_triangle_max_distance_cuts_far_corners():
    """max_distance drops exactly the triangle's points farther than it from the apex."""
    full = build_matrix(Triangle(length=30, angle_deg=90), L5, "raster")
    cut = build_matrix(Triangle(length=30, angle_deg=90, max_distance=25), L5, "raster")
    near = {p for p in _set(full) if p[0] ** 2 + (p[1] / 1.125) ** 2 <= 25 ** 2 + 1e-9}
    assert _set(cut) == near and len(near) < full.n_points
    with pytest.raises(ValueError, match="max_distance"):
        Triangle(10, 60, max_distance=0)
