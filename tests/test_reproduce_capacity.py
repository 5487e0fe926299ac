"""The capacity experiment: the budget arithmetic and the systematic scan on the rig."""

import math

import pytest

from vme_sim.costs import CostTable
from vme_sim.video import FIELD_NS

from fir.reproduce import capacity


def test_half_picture_needs_far_more_points_than_the_budget():
    """At d = H/25 and spacing d/2, half of the picture needs 25 x 67 lattice points."""
    a = capacity.arithmetic(CostTable())
    assert a["step_rows"] == pytest.approx(5.12)
    assert a["step_cols"] == pytest.approx(5.76)
    assert a["points_half_picture_d2"] == math.ceil(128 / 5.12) * math.ceil(384 / 5.76) == 1675
    assert a["budget_points"] == 200
    assert a["points_left_with_3_centres"] == 185


def test_arithmetic_follows_the_cost_table():
    """Halving the probe cost doubles the points left and the area covered."""
    a1 = capacity.arithmetic(CostTable())
    a2 = capacity.arithmetic(CostTable.parse("probe=0.05"))
    assert a2["points_left_with_3_centres"] == 370
    assert a2["area_fraction_3_markers_d2"] == pytest.approx(2 * a1["area_fraction_3_markers_d2"])
    # the probe cost that would make the sentence true
    assert a1["probe_ms_needed_for_half_picture"] == pytest.approx((20 - 1.5) / 1675)


def test_worst_case_fraction_fits_the_budget_exactly():
    """The largest worst-case region's points fit the budget; a slightly larger one does not."""
    costs = CostTable()
    f = capacity.worst_case_fraction(3, costs)
    budget = FIELD_NS - 3 * costs.centre_ns
    assert capacity.systematic_points(3, f) * costs.probe_ns <= budget
    assert capacity.systematic_points(3, f + 0.002) * costs.probe_ns > budget


def test_systematic_scan_on_the_rig_small_region_tracks_half_picture_does_not():
    """Three markers are tracked in 2 % of the picture and lost in half of it."""
    costs = CostTable()
    ok_small, why_small = capacity.systematic_tracks(3, 0.02, 40, costs, seed=3)
    ok_half, why_half = capacity.systematic_tracks(3, 0.5, 40, costs, seed=3)
    assert ok_small, why_small
    assert not ok_half
    assert "deadline" in why_half


def test_tracks_matches_unnamed_centres():
    """Without names, found centres are matched to the nearest true ones."""
    class Rec:
        field = 0
        overrun = False
        error = None

        def __init__(self, truth, centres):
            self.truth = truth
            self.result = {"centres": centres, "failed": None}

    rec = Rec({"a": [10, 10], "b": [50, 50]}, {"a": [50.5, 50], "b": [10, 10.5]})
    assert capacity.tracks([rec], 2.0, named=False) == (True, "")
    assert not capacity.tracks([rec], 2.0, named=True)[0]
