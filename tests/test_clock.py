"""The host clock: integer nanoseconds that only move forward."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vme_sim.clock import Clock


def test_starts_and_advances():
    """A clock starts at its start time and adds whole ns."""
    c = Clock()
    assert c.now_ns == 0
    assert c.advance(100_000) == 100_000
    assert c.advance(0) == 100_000
    assert Clock(5).now_ns == 5


def test_never_goes_back():
    """advance refuses a negative step; advance_to ignores a time in the past."""
    c = Clock(1000)
    with pytest.raises(ValueError, match="forward"):
        c.advance(-1)
    assert c.advance_to(10) == 1000
    assert c.advance_to(20_000_000) == 20_000_000


@pytest.mark.parametrize("bad", [-1, 1.5, True, "0"])
def test_bad_start(bad):
    """The start time must be a non-negative integer."""
    with pytest.raises(ValueError, match="start_ns"):
        Clock(bad)


def test_now_is_read_only():
    """now_ns cannot be set."""
    with pytest.raises(AttributeError):
        Clock().now_ns = 5  # type: ignore[misc]


@settings(max_examples=50)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 10**9)), max_size=30))
def test_time_only_moves_forward(steps):
    """Whatever mix of advance and advance_to, time never decreases."""
    c = Clock()
    last = 0
    for absolute, v in steps:
        now = c.advance_to(v) if absolute else c.advance(v)
        assert now >= last
        last = now
