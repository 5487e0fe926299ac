"""Tests of running a plan on one field: misses, off-picture reads, helpers, exclusion, gait6."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fir.plan import load_plan, parse_plan
from fir.port import ArrayPort
from fir.program import FirProgram, find_markers
from fir.search import run_plan
from test_centre import draw_markers


def _plan(*matrices, **top):
    return parse_plan({"name": "t", **top, "matrix": list(matrices)}, "t.toml")


RECT = {"marker": "a", "shape": "rectangle", "height": 20, "width": 40, "anchor": "fixed",
        "offset": [50, 100]}


def test_finds_marker_and_reports_counts():
    """A marker inside the matrix is found; probes and reads come from the port's counters."""
    res = find_markers(draw_markers([(52.3, 104.1)]), _plan(RECT))
    assert res["failed"] is None and res["strategy"] == "plan"
    r, c = res["centres"]["a"]
    assert abs(r - 52.3) <= 1 and abs(c - 104.1) <= 1
    assert res["markers"]["a"]["probes"] >= 1 and res["markers"]["a"]["reads"] > 0


def test_missing_marker_scans_whole_matrix():
    """An invisible marker is missing; the finite matrix is scanned to its end (3.4)."""
    plan = _plan(RECT, {**RECT, "marker": "b", "anchor": "a", "offset": [30, 0]})
    port = ArrayPort(np.zeros((256, 384), np.uint8))
    res = FirProgram(plan)(port, None)
    assert res["centres"] == {"a": None, "b": None}
    assert port.counts["probe"] == plan.matrices[0].matrix.n_points
    assert res["markers"]["b"] == {"probes": 0, "reads": 0}


def test_off_picture_without_bounds_check_fails_field():
    """Without boundary checks a matrix leaving the picture fails the field, keeping earlier markers."""
    plan = _plan(RECT, {**RECT, "marker": "b", "anchor": "a", "offset": [-60, 0]})
    res = find_markers(draw_markers([(50, 100)]), plan)
    assert res["failed"].startswith("bus error: ")
    assert res["centres"]["a"] is not None and res["centres"]["b"] is None


def test_off_picture_with_bounds_check_charges_each_point():
    """With boundary checks every point is charged bounds_check and points outside are skipped."""
    plan = _plan(RECT, {**RECT, "marker": "b", "anchor": "a", "offset": [-60, 0],
                        "bounds_check": True})
    port = ArrayPort(draw_markers([(50, 100)]))
    res = FirProgram(plan)(port, None)
    n_b = plan.matrices[1].matrix.n_points
    assert res["failed"] is None and res["centres"]["b"] is None
    assert port.counts["bounds_check"] == n_b
    inside = int((plan.matrices[1].matrix.rows + 50 - 60 >= 0).sum())
    assert port.counts["probe"] - res["markers"]["a"]["probes"] == inside


class _Deadline(ArrayPort):
    def scan(self, rows, cols, op="probe"):
        if self.counts["probe"] > 0:
            raise TimeoutError("field time is up")
        return super().scan(rows, cols, op)


def test_deadline_fails_field_keeping_markers():
    """A TimeoutError from the port ends the field as 'deadline', keeping markers found."""
    plan = _plan(RECT, {**RECT, "marker": "b", "anchor": "a", "offset": [40, 0]})
    res = FirProgram(plan)(_Deadline(draw_markers([(50, 100), (90, 100)])), None)
    assert res["failed"] == "deadline" and res["centres"]["a"] is not None


def test_helper_marker_anchors_without_centre():
    """A helper's first white point anchors the next matrix; no centre, not reported."""
    helper = {**RECT, "marker": "h", "helper": True, "order": "raster"}
    nxt = {**RECT, "marker": "b", "anchor": "h", "offset": [40, 0]}
    plan = _plan(helper, nxt)
    port = ArrayPort(draw_markers([(50, 100), (95, 100)]))
    res = FirProgram(plan)(port, None)
    assert "h" not in res["centres"] and "h" in res["markers"]
    assert port.counts["centre"] == 1 and res["centres"]["b"] is not None


def test_arc_points_charged_extra():
    """Every arc point scanned is charged arc_point as well as probe."""
    arc = {"marker": "a", "shape": "arc", "inner_radius": 40, "outer_radius": 45,
           "start_angle": -30, "end_angle": 30, "anchor": "fixed", "offset": [50, 100]}
    port = ArrayPort(np.zeros((256, 384), np.uint8))
    FirProgram(_plan(arc))(port, None)
    assert port.counts["arc_point"] == port.counts["probe"] > 0


def test_two_markers_in_one_matrix_named_by_expectation():
    """Two markers in one matrix are both found, once each, and named by expected places."""
    foot = {"markers": ["heel", "toe"], "shape": "rectangle", "height": 30, "width": 100,
            "anchor": "fixed", "offset": [100, 200], "expect": [[0, -30], [0, 30]]}
    res = find_markers(draw_markers([(100, 235), (102, 168)]), _plan(foot))
    assert abs(res["centres"]["heel"][1] - 168) <= 1 and abs(res["centres"]["toe"][1] - 235) <= 1


@settings(max_examples=40, deadline=None)
@given(st.floats(80, 120), st.floats(120, 280), st.floats(-1, 1), st.floats(-1, 1))
def test_exclusion_never_reports_a_marker_twice(r, c, dr, dc):
    """With an exclusion area, one marker is never reported as two, wherever it lies."""
    foot = {"markers": ["x", "y"], "shape": "rectangle", "height": 60, "width": 200,
            "anchor": "fixed", "offset": [100, 200], "spacing": 0.3}
    port = ArrayPort(draw_markers([(r + dr, c + dc)]))
    res = FirProgram(_plan(foot))(port, None)
    found = [v for v in res["centres"].values() if v is not None]
    assert len(found) == 1 and port.counts["centre"] == 1
    assert port.counts["exclusion_check"] >= 1


def test_diameter_check_ignores_small_reflection():
    """A reflection smaller than a marker is rejected and the scan goes on to the marker."""
    img = draw_markers([(50, 120)])
    img[39:42, 84:87] = 1
    m = {**RECT, "width": 60, "order": "raster", "diameter_check": 0.7}
    port = ArrayPort(img)
    res = FirProgram(_plan(m))(port, None)
    assert abs(res["centres"]["a"][1] - 120) <= 1
    assert port.counts["centre"] == 2 and port.counts["diameter_check"] == 2


def test_run_plan_counts_match_port():
    """Per-marker probes add up to the port's probe count."""
    plan = _plan(RECT, {**RECT, "marker": "b", "anchor": "a", "offset": [40, 0]})
    port = ArrayPort(draw_markers([(50, 100), (92, 104)]))
    res = run_plan(port, plan)
    assert sum(v["probes"] for v in res.markers.values()) == port.counts["probe"]
    assert sum(v["reads"] for v in res.markers.values()) == port.reads


def _gait_fields(n=120, seed=3):
    gait = pytest.importorskip("vme_sim.scene.gait", reason="the gait scene is not there")
    scene = gait.GaitScene(seed=seed)
    k = np.arange(0, 5 * n, 5)
    b = scene.markers((k * 20_000_000).astype(np.int64))
    for j, kk in enumerate(k):
        rows = (b.row[j] - (kk & 1)) / 2
        centres = list(zip(rows.tolist(), b.col[j].tolist()))
        yield dict(zip(b.names, centres)), draw_markers(centres, d_r=float(b.diameter[j, 0]) / 2)


@pytest.mark.parametrize("plan_name,min_rate", [("gait6", 0.8), ("gait6-arc", 0.9)])
def test_gait6_finds_the_six_markers_on_gait_fields(plan_name, min_rate):
    """gait6 finds all six markers on most synthetic gait fields, within a pixel, inside budget."""
    plan = load_plan(plan_name)
    prog = FirProgram(plan)
    all_found = 0
    n = 0
    for truth, img in _gait_fields():
        port = ArrayPort(img)
        res = prog(port, None)
        n += 1
        assert port.counts["probe"] <= 150
        if plan_name == "gait6-arc":
            assert res["failed"] is None
        ok = True
        for name, (r, c) in truth.items():
            got = res["centres"][name]
            ok &= got is not None and abs(got[0] - r) <= 1.5 and abs(got[1] - c) <= 1.5
        all_found += ok
    assert all_found / n >= min_rate
