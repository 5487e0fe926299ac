"""Tests of the static worst-case plan check, exact on a small hand-computable plan."""

import pytest

from fir.check import check_plan, worst_case_counts
from fir.plan import load_plan, parse_plan

SMALL = {"name": "small", "matrix": [
    {"marker": "a", "shape": "rectangle", "height": 10, "width": 10, "anchor": "fixed",
     "offset": [50, 100]},
    {"markers": ["b", "c"], "shape": "rectangle", "height": 10, "width": 20, "anchor": "a",
     "offset": [-45, 0], "bounds_check": True},
]}


def test_small_plan_exact_counts():
    """3x3 + 3x5 points at d/2: 24 probes, 3 centres, 14 exclusion and 27 bounds checks."""
    chk = check_plan(parse_plan(SMALL, "small.toml"))
    assert [m.points for m in chk.matrices] == [9, 15]
    # pixels: each centre runs six chords of at most 2d+1 = 25 (horizontal) or 22 (vertical)
    assert chk.counts == {"probe": 24, "centre": 3, "pixel": 3 * (4 * 25 + 2 * 22),
                          "exclusion_check": 14, "bounds_check": 15 + 2 * 6}
    assert chk.worst_case_probes == 24 and chk.worst_case_centres == 3
    assert chk.spacing_ok


def test_small_plan_leaves_picture_only_where_it_can():
    """The fixed matrix stays inside; the one 45 lines above its marker can leave (checked)."""
    chk = check_plan(parse_plan(SMALL, "small.toml"))
    assert chk.leaves_picture == ("b+c",) and chk.unchecked_leaves == ()
    m = chk.matrices[1]
    assert m.reference_range[0] == (-5, 15) and m.points_range[0] == (-10, 20)


def test_declared_anchor_range_is_used():
    """A declared anchor_range replaces the propagated one."""
    d = {**SMALL, "matrix": [SMALL["matrix"][0],
                             {**SMALL["matrix"][1], "anchor_range": {"rows": [50, 52],
                                                                     "cols": [100, 101]}}]}
    chk = check_plan(parse_plan(d, "small.toml"))
    assert chk.matrices[1].reference_range == ((5, 7), (100, 101)) and chk.leaves_picture == ()


def test_sparse_and_arc_counts():
    """A sparse lattice clears spacing_ok; arc points are counted as arc_point as well."""
    d = {"name": "s", "matrix": [
        {"marker": "a", "shape": "arc", "inner_radius": 20, "outer_radius": 21,
         "start_angle": 0, "end_angle": 90, "anchor": "fixed", "offset": [100, 100],
         "spacing": 0.8, "allow_sparse": True}]}
    chk = check_plan(parse_plan(d, "s.toml"))
    assert not chk.spacing_ok
    assert chk.counts["arc_point"] == chk.counts["probe"] == chk.matrices[0].points


def test_gait6_fits_the_paper_budget():
    """gait6's worst case: at most 170 probes for six centres, under 20 ms with the paper's costs."""
    costs = pytest.importorskip("vme_sim.costs")
    counts = worst_case_counts(load_plan("gait6"))
    t = costs.CostTable()
    ms = sum(n * t.ns(op) for op, n in counts.items()) / 1e6
    assert counts["centre"] == 6 and counts["probe"] <= 170 and ms <= 20.0
