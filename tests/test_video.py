"""CCIR timing: exact integer arithmetic of fields, lines and parity."""

from vme_sim import video
from vme_sim.video import (FIELD_NS, FRAME_NS, LINE_NS, field_parity, field_row_to_frame,
                           field_start_ns, frame_row_to_field, row_written_ns)


def test_frame_is_625_lines_of_64_us():
    """625 lines x 64 us = 40 ms a frame, exactly."""
    assert LINE_NS == 64_000
    assert video.LINES_PER_FRAME * LINE_NS == FRAME_NS == 40_000_000


def test_field_is_half_a_frame():
    """A field is 312.5 lines = 20 ms, 50 a second."""
    assert FIELD_NS == 20_000_000
    assert 2 * FIELD_NS == FRAME_NS
    assert video.FIELDS_PER_S == 50


def test_field_start_and_parity():
    """Field k starts at k x 20 ms; even fields have parity 0."""
    assert [field_start_ns(k) for k in range(4)] == [0, 20_000_000, 40_000_000, 60_000_000]
    assert [field_parity(k) for k in range(5)] == [0, 1, 0, 1, 0]
    assert field_start_ns(500) == 10_000_000_000


def test_row_write_times():
    """Row i of field k is in memory at the end of video line 25 + i of that field."""
    assert row_written_ns(0, 0) == 26 * 64_000 == 1_664_000
    assert row_written_ns(0, 255) == 281 * 64_000 == 17_984_000
    assert row_written_ns(3, 10) == 60_000_000 + 36 * 64_000
    # the whole field is stored before the next one starts
    assert row_written_ns(7, video.FIELD_ROWS - 1) < field_start_ns(8)


def test_memory_and_picture_sizes():
    """The Framestore-7 keeps 512 lines x 384 pixels: 256 lines of each field."""
    assert (video.MEMORY_LINES, video.FIELD_COLS, video.FIELD_ROWS) == (512, 384, 256)
    assert video.PICTURE_HEIGHT_LINES == 512


def test_pixel_aspect_and_marker_size():
    """4:3 picture of 384 x 512: a round marker is 0.5625 pixels wide per line of height."""
    assert video.PIXEL_ASPECT == 0.5625
    d = video.PICTURE_HEIGHT_LINES / 25
    assert d == 20.48
    assert d * video.PIXEL_ASPECT == 11.52
    assert d / 2 == 10.24


def test_field_and_frame_rows():
    """Field row i of parity p is frame row 2i + p, and back."""
    assert field_row_to_frame(0, 0) == 0
    assert field_row_to_frame(10, 1) == 21
    assert frame_row_to_field(21, 1) == 10.0
    assert frame_row_to_field(20, 0) == 10.0
    assert frame_row_to_field(21, 0) == 10.5
