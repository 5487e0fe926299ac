"""Tests of the strategies: systematic scan, and tracking getting stuck and recovering."""

from types import SimpleNamespace

import numpy as np
import pytest

from fir.plan import parse_plan
from fir.port import ArrayPort
from fir.program import FirProgram
from fir.strategies import full_picture_matrix
from test_centre import draw_markers

PLAN = parse_plan({"name": "t", "matrix": [
    {"marker": "a", "shape": "rectangle", "height": 20, "width": 40, "anchor": "fixed",
     "offset": [50, 100]},
    {"marker": "b", "shape": "rectangle", "height": 20, "width": 40, "anchor": "a",
     "offset": [40, 0]},
]}, "t.toml")


def _field(k):
    """Marker a at (50, 100) in fields 0-4, hidden in 5-9, at (150, 300) from field 10; b below it."""
    if k < 5:
        return draw_markers([(50.0, 100.0), (90.0, 100.0)])
    if k < 10:
        return draw_markers([(90.0, 100.0)])
    return draw_markers([(150.0, 300.0), (190.0, 300.0)])


def _run(prog, fields):
    return [prog(ArrayPort(_field(k)), SimpleNamespace(index=k)) for k in fields]


def test_systematic_finds_markers_top_down():
    """The systematic scan centres every marker in the region and names them top to bottom."""
    img = draw_markers([(150.0, 300.0), (40.0, 60.0)])
    port = ArrayPort(img)
    res = FirProgram(PLAN, "systematic")(port, None)
    assert res["strategy"] == "systematic"
    assert np.allclose(res["centres"]["a"], [40, 60], atol=1) and \
        np.allclose(res["centres"]["b"], [150, 300], atol=1)
    assert port.counts["centre"] == 2


def test_systematic_region_limits_scan():
    """A region restricts the systematic scan to its lattice points."""
    rows, cols = full_picture_matrix(PLAN, (0, 100, 0, 100))
    assert rows.max() < 100 and cols.max() < 100
    port = ArrayPort(np.zeros((256, 384), np.uint8))
    FirProgram(PLAN, "systematic", region=(0, 100, 0, 100))(port, None)
    assert port.counts["probe"] == len(rows)


def test_tracking_follows_then_gets_stuck_without_recovery():
    """Without recovery, tracking keeps searching the stale place once the first marker is lost."""
    prog = FirProgram(PLAN, "tracking")
    out = _run(prog, range(20))
    assert all(r["centres"]["a"] is not None for r in out[:5])
    assert all(r["centres"]["a"] is None for r in out[5:])
    assert out[-1]["tracking"]["stale"] and out[-1]["tracking"]["last"] == out[4]["centres"]["a"]


def test_tracking_recovers_in_measured_number_of_fields():
    """With recovery the full search, 200 probes a field, finds the marker again; count the fields."""
    per = 200
    prog = FirProgram(PLAN, "tracking", points_per_field=per)
    out = _run(prog, range(40))
    found_again = next(k for k in range(10, 40) if out[k]["centres"]["a"] is not None)
    # expected: the search starts in field 6 at point 0 and scans `per` points a field
    rows, cols = full_picture_matrix(PLAN)
    white = _field(10)[rows, cols] != 0
    first_white = int(np.argmax(white))
    n = len(rows)
    start_10 = (4 * per) % n
    expect = 10 + (first_white - start_10) // per
    assert found_again == expect
    assert prog.state.recoveries == [found_again - 5 + 1]
    assert out[found_again]["centres"]["b"] is not None
    assert np.allclose(out[found_again + 1]["centres"]["a"], [150, 300], atol=1)


def test_tracking_rejects_bad_points_per_field():
    """points_per_field must be a whole number >= 1, and only for tracking."""
    with pytest.raises(ValueError, match="points_per_field"):
        FirProgram(PLAN, "tracking", points_per_field=0)
    with pytest.raises(ValueError, match="tracking"):
        FirProgram(PLAN, "plan", points_per_field=10)
    with pytest.raises(ValueError, match="strategy"):
        FirProgram(PLAN, "random")
