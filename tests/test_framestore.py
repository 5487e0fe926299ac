"""The Framestore-7: ping-pong memories, parity lines, video-time writes, tearing, bus errors."""

import numpy as np
import pytest

from vme_sim.errors import BusError
from vme_sim.framestore import Framestore
from vme_sim.video import FIELD_COLS, FIELD_ROWS, LINE_NS, field_start_ns, row_written_ns


def test_fields_alternate_between_memories(field_of):
    """Field k goes into memory k % 2."""
    fs = Framestore()
    for k in range(5):
        fs.write(k, field_of(k))
    assert fs.fields_in(0) == [0, 2, 4]
    assert fs.fields_in(1) == [1, 3]


def test_field_fills_the_lines_of_its_parity(field_of):
    """Field 1 (odd) writes odd frame lines of memory 1; its even lines stay black."""
    fs = Framestore()
    fs.write(0, field_of(0))
    fs.write(1, field_of(1))
    t = field_start_ns(2)
    snap = fs.snapshot(1, t)
    assert (snap[1::2] == 2).all() and (snap[0::2] == 0).all()
    snap0 = fs.snapshot(0, t)
    assert (snap0[0::2] == 1).all() and (snap0[1::2] == 0).all()


def test_rows_appear_in_video_time(field_of):
    """Row i of field k is readable from row_written_ns(k, i) on, not a nanosecond before."""
    fs = Framestore()
    fs.write(0, field_of(0))
    for row in (0, 100, 255):
        t = row_written_ns(0, row)
        assert fs.read(0, [2 * row], [7], t - 1).tolist() == [0]
        assert fs.read(0, [2 * row], [7], t).tolist() == [1]


def test_a_late_read_sees_the_newer_field_where_written(field_of):
    """At 10 ms into field 2, rows 0..130 of memory 0 show field 2, the rest still field 0."""
    fs = Framestore()
    for k in range(3):
        fs.write(k, field_of(k))
    t = field_start_ns(2) + 10_000_000
    rows = np.arange(FIELD_ROWS)
    vals, seen = fs.read_rows(0, 0, rows, np.zeros(FIELD_ROWS, np.intp), t)
    last_new = (10_000_000 // LINE_NS) - 26                    # = 130
    assert last_new == 130
    assert vals[:131].tolist() == [3] * 131 and vals[131:].tolist() == [1] * 125
    assert seen[:131].tolist() == [2] * 131 and seen[131:].tolist() == [0] * 125


def test_per_point_times_follow_the_writing_beam(field_of):
    """Points read one line-time apart race the beam: a probe step of 64 us keeps pace."""
    fs = Framestore()
    for k in range(3):
        fs.write(k, field_of(k))
    t0 = row_written_ns(2, 50)                       # row 50 just written
    rows = np.array([49, 50, 51, 52, 60])
    vals, seen = fs.read_rows(0, 0, rows, np.zeros(5, np.intp), t0, step_ns=LINE_NS)
    # point i is read at t0 + i*64us: rows 51, 52 are written just in time, row 60 not yet
    assert vals.tolist() == [3, 3, 3, 3, 1]


def test_stable_fast_path_matches_the_general_read(field_of):
    """When no field is being written, stable() gives the memory and the field it holds."""
    fs = Framestore()
    for k in range(3):
        fs.write(k, field_of(k))
    data, k, until = fs.stable(1, 1, field_start_ns(2), field_start_ns(3) - 1)
    assert k == 1 and data[0, 0] == 2
    assert until == row_written_ns(3, 0)                       # field 3 not written yet
    assert fs.stable(0, 0, field_start_ns(2), field_start_ns(2) + 5_000_000) is None
    data, k, until = fs.stable(0, 0, field_start_ns(2) - 1, field_start_ns(2) + LINE_NS)
    assert k == 0 and data[5, 5] == 1 and until == row_written_ns(2, 0)
    assert fs.stable(1, 1, 0, 10)[1] == -1                     # blank before field 1
    assert fs.stable(1, 0, 0, 10**12)[2] > 10**12              # no field writes those lines


def test_reads_outside_the_memory_are_bus_errors(field_of):
    """Line 512 or pixel 384 does not exist: a BusError (an IndexError) naming the address."""
    fs = Framestore()
    fs.write(0, field_of(0))
    with pytest.raises(BusError, match="line 512, pixel 0"):
        fs.read(0, [0, 512], [0, 0], 0)
    with pytest.raises(IndexError, match="pixel 384"):
        fs.read(0, [3], [384], 0)
    with pytest.raises(BusError, match="line -1"):
        fs.read(0, [-1], [0], 0)


def test_source_writes_fields_on_demand(field_of):
    """With a source, a read at time t first writes every field started by t, in order."""
    asked = []

    def source(k):
        asked.append(k)
        return field_of(k)

    fs = Framestore(source)
    assert fs.read(1, [1], [0], field_start_ns(2)).tolist() == [2]
    assert asked == [0, 1, 2]
    # a jump far ahead skips fields nobody can see any more
    fs.read(0, [0], [0], field_start_ns(20) + 19_000_000)
    assert asked[-2:] == [19, 20] and 10 not in asked
    assert fs.skipped_unseen > 0


def test_writes_must_be_in_order_and_well_formed(field_of):
    """Fields are written in increasing order, as uint8 arrays of one field."""
    fs = Framestore()
    fs.write(3, field_of(3))
    with pytest.raises(ValueError, match="k must be"):
        fs.write(2, field_of(2))
    with pytest.raises(ValueError, match="uint8 array"):
        fs.write(4, np.zeros((FIELD_ROWS, FIELD_COLS)))
    with pytest.raises(ValueError, match="uint8 array"):
        fs.write(4, np.zeros((10, 10), np.uint8))


def test_old_history_is_refused(field_of):
    """A read older than the versions kept is refused rather than answered wrongly."""
    fs = Framestore()
    for k in range(12):
        fs.write(k, field_of(k))
        fs.ensure(field_start_ns(k + 1), field_start_ns(k + 1))
    with pytest.raises(ValueError, match="older than the history"):
        fs.read(0, [0], [0], 0)


def test_history_is_bounded_without_reads(field_of):
    """Writing many fields without reading keeps a bounded history and refuses old reads."""
    fs = Framestore()
    for k in range(100):
        fs.write(k, field_of(k))
    assert len(fs.fields_in(0)) <= 16 and fs.fields_in(0)[-1] == 98
    assert fs.read(0, [0], [0], field_start_ns(100)).tolist() == [99]
    with pytest.raises(ValueError, match="history"):
        fs.read(0, [0], [0], field_start_ns(3))


def test_a_chosen_memory_holds_both_parities_each_on_its_lines(field_of):
    """With memory_of every field goes where it names; a memory holding both parities shows
    each field on its own lines, keeps each parity's history apart, and says where field k
    went."""
    fs = Framestore(field_of, memory_of=lambda k: 0 if k < 20 else 1)
    t = field_start_ns(21) + 1
    assert fs.memory(19) == 0 and fs.memory(20) == 1
    snap = fs.snapshot(0, t)
    assert (snap[0::2] == 19).all() and (snap[1::2] == 20).all()      # fields 18 and 19
    assert fs.held(0, 0, t) == 18 and fs.held(0, 1, t) == 19 and fs.held(1, 0, t) == 20
    assert len(fs.fields_in(0)) <= 16 and {f & 1 for f in fs.fields_in(0)} == {0, 1}
    data, field, until = fs.stable(0, 1, t, t)
    # field 23, the next odd one not written, could land here: its memory is not known yet
    assert field == 19 and (data == 20).all() and until == row_written_ns(23, 0)
    with pytest.raises(TypeError, match="memory_of"):
        Framestore(memory_of=3)
    with pytest.raises(ValueError, match="memory"):
        Framestore().write(0, field_of(0), memory=2)
