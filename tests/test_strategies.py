"""Tests of the strategies: systematic scan, and tracking getting stuck and recovering."""

from types import SimpleNamespace

import numpy as np
import pytest

from fir.plan import parse_plan
from fir.port import ArrayPort
from fir.program import FirProgram
from fir.strategies import TrackingStrategy, full_picture_matrix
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


REAPPEAR = 13
"""Field from which marker a is visible again in :func:`_field_lower` (set by the test below)."""


def _field_lower(k):
    """a at (50, 100) with b below it, except in fields 5..REAPPEAR-1, when only b is visible."""
    if 5 <= k < REAPPEAR:
        return draw_markers([(90.0, 100.0)])
    return draw_markers([(50.0, 100.0), (90.0, 100.0)])


def _first_white(img):
    """Index of the first white point of the full-picture lattice, in raster order."""
    rows, cols = full_picture_matrix(PLAN)
    return int(np.flatnonzero(img[rows, cols])[0])


def test_recovery_rejects_a_lower_marker_and_finds_the_first_when_it_reappears():
    """The scan passes hidden a, rejects b (its chain has nothing below), then finds a on the next pass."""
    per = 200
    n = len(full_picture_matrix(PLAN)[0])
    i_b = _first_white(_field_lower(5))          # b's first lattice point while a is hidden
    i_a = _first_white(_field_lower(0))          # a's, when it is visible
    assert i_a < i_b
    # lost in field 5; the search starts in field 6 at point 0 and scans `per` points a field
    reject = 6 + i_b // per
    assert REAPPEAR == reject + 1                # a is back once the first pass has passed its rows
    # after the rejection the scan resumes at i_b + 1; the pass ends at n and restarts at 0
    found = reject + 1 + (n + i_a - (i_b + 1)) // per
    prog = FirProgram(PLAN, "tracking", points_per_field=per)
    ports = [ArrayPort(_field_lower(k)) for k in range(found + 3)]
    out = [prog(port, SimpleNamespace(index=k)) for k, port in enumerate(ports)]
    assert all(r["centres"]["a"] is None for r in out[5:found])
    assert np.allclose(out[found]["centres"]["a"], [50, 100], atol=1)
    assert np.allclose(out[found]["centres"]["b"], [90, 100], atol=1)
    assert all(np.allclose(r["centres"]["a"], [50, 100], atol=1) for r in out[found:])
    assert prog.state.rejected == 1 and out[reject]["tracking"]["rejected"] == 1
    assert prog.state.recoveries == [found - 5 + 1]
    # a field of pure scanning costs exactly its share; the rejection field ends at the check
    assert ports[reject - 1].counts["probe"] == per and ports[reject - 1].counts["centre"] == 0
    rest = ports[reject]
    assert rest.counts["centre"] == 1 and rest.counts["probe"] == i_b % per + 1 + len(
        PLAN.matrices[1].matrix.rows)
    # b's other lattice points in this pass fall in its exclusion area and are skipped, not centred
    assert sum(p.counts["exclusion_check"] for p in ports[reject + 1:found]) >= 1
    assert sum(p.counts["centre"] for p in ports[reject + 1:found]) == 0


def test_recovery_without_verification_latches_on_to_the_lower_marker():
    """With verify=0 the first white object is taken: b becomes 'a' for good."""
    strat = TrackingStrategy(PLAN, points_per_field=200, verify=0)
    res = [strat(ArrayPort(_field_lower(k)), k)[0] for k in range(40)]
    i_b = _first_white(_field_lower(5))
    latch = 6 + i_b // 200
    assert all(r.centres["a"] is None for r in res[5:latch])
    assert all(np.allclose(r.centres["a"], [90, 100], atol=1) for r in res[latch:])
    assert strat.rejected == 0


def test_recovery_rejects_a_candidate_whose_chain_leaves_the_picture():
    """A candidate whose next matrix would be read off the picture is rejected by the bus error."""
    strat = TrackingStrategy(PLAN, points_per_field=4000)
    img = draw_markers([(50.0, 100.0), (90.0, 100.0)])
    strat(ArrayPort(img), 0)
    assert strat.state == "tracking"
    low = draw_markers([(235.0, 100.0)])          # b's matrix, 30..50 lines below, leaves the picture
    strat(ArrayPort(low), 1)                       # lost
    res, info = strat(ArrayPort(low), 2)
    assert res.failed.startswith("bus error") and strat.rejected == 1
    assert res.centres["a"] is None and info["tracking"]["state"] == "searching"


def test_tracking_rejects_bad_points_per_field():
    """points_per_field must be a whole number >= 1, and only for tracking."""
    with pytest.raises(ValueError, match="points_per_field"):
        FirProgram(PLAN, "tracking", points_per_field=0)
    with pytest.raises(ValueError, match="tracking"):
        FirProgram(PLAN, "plan", points_per_field=10)
    with pytest.raises(ValueError, match="strategy"):
        FirProgram(PLAN, "random")
    with pytest.raises(ValueError, match="verify"):
        TrackingStrategy(PLAN, 10, verify=-1)
