"""Tests of the lattices of matrix points and their no-marker-escapes guarantee (3.2)."""

import logging
import math

import pytest
from hypothesis import given, settings, strategies as st

from fir.lattice import (FIELD_ASPECT, HEX_LIMIT, SQUARE_LIMIT, Lattice, hex_lattice, hex_saving,
                         sparsest_lattice, square_lattice)

D_R = 10.24
D_C = D_R * FIELD_ASPECT


def _hits(lat, r, c, d_r=D_R, d_c=D_C):
    rows, cols = lat.points(r - d_r, r + d_r, c - d_c, c + d_c)
    return bool((((rows - r) / (d_r / 2)) ** 2 + ((cols - c) / (d_c / 2)) ** 2 <= 1).any())


def test_field_aspect_matches_video():
    """FIELD_ASPECT is twice the video's pixel aspect (a field line is two frame lines)."""
    from vme_sim.video import PIXEL_ASPECT
    assert FIELD_ASPECT == 2 * PIXEL_ASPECT


def test_default_is_half_diameter():
    """The default spacing d/2 gives 5 lines x 5 px for the 10.24-line marker."""
    assert square_lattice() == Lattice(5, 5, 0)


def test_sparse_refused_then_allowed_with_warning(caplog):
    """A spacing above d/sqrt(2) is refused unless allow_sparse, then a warning is logged."""
    with pytest.raises(ValueError, match="sqrt"):
        square_lattice(spacing=0.75)
    with caplog.at_level(logging.WARNING, logger="fir.lattice"):
        lat = square_lattice(spacing=0.8, allow_sparse=True)
    assert not lat.guarantees() and "can be missed" in caplog.text
    with pytest.raises(ValueError, match="spacing"):
        square_lattice(spacing=-1)


def test_square_covering_radius_rule():
    """A square lattice keeps the guarantee exactly when a**2 + b**2 <= 1 (in diameters)."""
    assert math.isclose(Lattice(7, 8).covering_radius(),
                        math.hypot(7 / D_R, 8 / D_C) / 2)
    assert Lattice(7, 8).guarantees() and not Lattice(8, 8).guarantees()


@settings(max_examples=80, deadline=None)
@given(st.floats(0.2, SQUARE_LIMIT), st.floats(-50, 50), st.floats(-50, 50))
def test_square_lattice_hits_every_disc_continuous(s, r, c):
    """With spacing <= d/sqrt(2) every disc contains a lattice point (continuous geometry)."""
    a = s  # spacing in diameters; unit-diameter disc centred at (r, c)
    i, j = math.floor(r / a), math.floor(c / a)
    corners = [(i * a, j * a), ((i + 1) * a, j * a), (i * a, (j + 1) * a), ((i + 1) * a, (j + 1) * a)]
    assert min(math.hypot(r - y, c - x) for y, x in corners) <= 0.5 + 1e-12


@settings(max_examples=40, deadline=None)
@given(st.floats(SQUARE_LIMIT * 1.0001, SQUARE_LIMIT * 1.05))
def test_square_lattice_slightly_sparse_lets_a_disc_escape(s):
    """Just above d/sqrt(2), the disc at a cell's centre contains no lattice point."""
    r = c = s / 2
    corners = [(0, 0), (s, 0), (0, s), (s, s)]
    assert min(math.hypot(r - y, c - x) for y, x in corners) > 0.5


@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, 0.7071), st.floats(0, 40), st.floats(0, 40))
def test_square_lattice_hits_every_marker_on_pixels(s, r, c):
    """On pixels, a marker drawn as an ellipse always holds a point of the integer lattice."""
    lat = square_lattice(D_R, s)
    assert _hits(lat, r, c)


def test_pixel_lattice_above_limit_misses_a_marker():
    """An 8 x 8 lattice (above d/sqrt(2)) lets a marker at a cell centre escape."""
    assert not _hits(Lattice(8, 8), 4.0, 4.0)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, HEX_LIMIT), st.floats(0, 40), st.floats(0, 40))
def test_hex_lattice_hits_every_marker_on_pixels(s, r, c):
    """The hexagonal lattice up to d*sqrt(3)/2 keeps the guarantee on pixels."""
    lat = hex_lattice(D_R, s)
    assert lat.guarantees() and _hits(lat, r, c)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.2, HEX_LIMIT), st.floats(-1, 1), st.floats(-1, 1))
def test_hex_lattice_continuous_covering(s, r, c):
    """A continuous hexagonal lattice of spacing a has covering radius a/sqrt(3)."""
    pts = [(i * s * math.sqrt(3) / 2, j * s + (i % 2) * s / 2)
           for i in range(-20, 21) for j in range(-20, 21)]
    d = min(math.hypot(r - y, c - x) for y, x in pts)
    assert d <= s / math.sqrt(3) + 1e-9 <= 0.5 + 1e-9


def test_hex_above_limit_refused():
    """A hexagonal spacing above d*sqrt(3)/2 is refused."""
    with pytest.raises(ValueError):
        hex_lattice(spacing=0.9)


def test_hex_saving():
    """The hexagonal lattice saves 1 - 4/(3 sqrt 3) = 23 % of the points; 22 % on whole pixels."""
    assert math.isclose(hex_saving(), 0.2302, abs_tol=1e-4)
    assert sparsest_lattice("square") == Lattice(7, 8, 0)
    assert sparsest_lattice("hexagonal").cell_area == 72
    assert math.isclose(hex_saving(D_R), 1 - 56 / 72)


def test_points_raster_order_and_box():
    """points() returns the lattice points of a box, by row then column."""
    rows, cols = Lattice(5, 5, 2).points(0, 10, 0, 9)
    assert list(zip(rows.tolist(), cols.tolist())) == [
        (0, 0), (0, 5), (5, 2), (5, 7), (10, 4), (10, 9)]


def test_bad_lattice_arguments():
    """Steps must be whole numbers >= 1."""
    with pytest.raises(ValueError, match="row_step"):
        Lattice(0, 5)
    with pytest.raises(ValueError, match="diameter_rows"):
        square_lattice(-1.0)


def test_lattice_label_names_the_paper_spacing_and_the_covering_limits():
    """d/2 and both covering limits are named; other spacings are given in d; bad input refused."""
    from fir.lattice import HEX_LIMIT, SQUARE_LIMIT, lattice_label

    assert lattice_label("square", 0.5) == "square 0.5 d (d/2, the paper's)"
    assert lattice_label("square", SQUARE_LIMIT) == "square 0.7071 d (d/sqrt(2), its covering limit)"
    assert lattice_label("hexagonal", HEX_LIMIT) == \
        "hexagonal 0.866 d (d*sqrt(3)/2, its covering limit)"
    assert lattice_label("hexagonal", 0.5) == "hexagonal 0.5 d"
    with pytest.raises(ValueError, match="kind"):
        lattice_label("round", 0.5)
    with pytest.raises(ValueError, match="spacing"):
        lattice_label("square", 0)
