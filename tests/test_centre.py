"""Tests of the Fig. 3 centre finder, the centre of gravity and the diameter check."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fir.centre import chord_centre, cog_centre, diameter_ok, run_limits
from fir.lattice import FIELD_ASPECT
from fir.port import ArrayPort

D_R = 10.24
D_C = D_R * FIELD_ASPECT


def draw_markers(centres, shape=(256, 384), d_r=D_R, aspect=FIELD_ASPECT):
    """A field with filled ellipses (d_r lines x d_r*aspect px) at (row, col) centres."""
    img = np.zeros(shape, np.uint8)
    rr, cc = np.ogrid[:shape[0], :shape[1]]
    for r, c in centres:
        img[((rr - r) / (d_r / 2)) ** 2 + ((cc - c) / (d_r * aspect / 2)) ** 2 <= 1] = 1
    return img


def test_fig3_centre_uses_six_runs_and_one_centre_charge():
    """The chord method reads only through port.run and charges 'centre' once."""
    img = draw_markers([(100.0, 200.0)])
    port = ArrayPort(img)
    calls = []
    orig = port.run
    port.run = lambda *a: calls.append(a) or orig(*a)
    ch = chord_centre(port, 97, 197)
    assert len(calls) == 6
    assert port.counts["centre"] == 1
    assert (ch.row, ch.col) == (100.0, 200.0)


def test_fig3_centre_exact_chord_midpoints():
    """The returned centre is the exact midpoint of the vertical and last chords."""
    img = np.zeros((20, 20), np.uint8)
    img[5:10, 4:12] = 1      # rows 5..9, cols 4..11: centre (7, 7.5)
    ch = chord_centre(ArrayPort(img), 5, 4)
    assert (ch.row, ch.col, ch.height, ch.width) == (7.0, 7.5, 5, 8)


@settings(max_examples=60, deadline=None)
@given(st.floats(6, 249), st.floats(7, 376), st.floats(0, 1), st.floats(0, 2 * math.pi))
def test_centre_error_within_one_pixel_anywhere(r, c, u, th):
    """On an ideal round marker the centre is within one pixel, from any first point."""
    img = draw_markers([(r, c)])
    rr, cc = np.nonzero(img)
    k = int(u * (len(rr) - 1))
    ch = chord_centre(ArrayPort(img), int(rr[k]), int(cc[k]), *run_limits())
    assert abs(ch.row - r) <= 1.0 and abs(ch.col - c) <= 1.0


def test_chord_off_picture_raises_without_clip_and_not_with_clip():
    """A marker cut by the edge makes a run leave the picture unless runs are clipped."""
    img = draw_markers([(100.0, 2.0)])
    with pytest.raises(IndexError):
        chord_centre(ArrayPort(img), 100, 0)
    port = ArrayPort(img)
    ch = chord_centre(port, 100, 0, clip=True)
    assert port.counts["bounds_check"] == 6 and 95 <= ch.row <= 105


def test_cog_reads_box_and_charges_cog_pixel():
    """The centre of gravity reads the whole box through the port, one cog_pixel each."""
    img = draw_markers([(100.3, 200.6)])
    port = ArrayPort(img)
    ch = cog_centre(port, 100, 200)
    hr, hc = math.ceil(D_R), math.ceil(D_C)
    assert port.counts["cog_pixel"] == (2 * hr + 1) * (2 * hc + 1)
    assert abs(ch.row - 100.3) < 0.3 and abs(ch.col - 200.6) < 0.3


def test_diameter_check_charged_and_rejects_small():
    """The diameter check is charged once and rejects a reflection smaller than a marker."""
    img = np.zeros((50, 50), np.uint8)
    img[20:23, 20:23] = 1
    port = ArrayPort(img)
    ch = chord_centre(port, 21, 21)
    assert not diameter_ok(port, ch, 0.7 * D_R, 0.7 * D_C)
    assert port.counts["diameter_check"] == 1
    big = chord_centre(ArrayPort(draw_markers([(25, 25)], (50, 50))), 25, 25)
    assert diameter_ok(ArrayPort(img), big, 0.7 * D_R, 0.7 * D_C)
