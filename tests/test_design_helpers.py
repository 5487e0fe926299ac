"""The designer's helper markers (3.8, Fig. 7) and the optimiser's search, on small synthetic
traces drawn here: a two-link pendulum whose thigh swings up and down and whose shank swings
to and fro, so that the foot, seen from the hip, covers a square while each link covers an arc."""

import math

import numpy as np
import pytest

from fir.design import design_plan, evaluate_plan, optimise_plan
from fir.lattice import FIELD_ASPECT
from vme_sim.costs import CostTable

D = 10.24                 # marker diameter, field lines
N = 120                   # fields
COSTS = CostTable()


def _pendulum(extra: str | None):
    """(truth, names) of hip, foot and, as ``extra``, a marker at the knee ("knee", between
    the two links) or one stuck beside the hip ("patch", moving with it)."""
    k = np.arange(N)
    t1 = np.radians(90 + 30 * np.sin(2 * math.pi * k / 60))    # the thigh swings up and down
    t2 = np.radians(30 * np.sin(2 * math.pi * k / 47 + 1.0))          # the shank to and fro
    hip = np.stack([70 + 2 * np.sin(2 * math.pi * k / 60), 120 + 3 * np.cos(2 * math.pi * k / 60)],
                   1)
    knee = hip + np.stack([80 * np.cos(t1), 80 * np.sin(t1) * FIELD_ASPECT], 1)
    foot = knee + np.stack([80 * np.cos(t2), 80 * np.sin(t2) * FIELD_ASPECT], 1)
    cols = {"hip": hip, "foot": foot}
    if extra == "knee":
        cols["knee"] = knee
    elif extra == "patch":
        cols["patch"] = hip + np.array([0.0, 40.0])
    names = tuple(cols)
    return np.stack([cols[m] for m in names], 1), names


def _fields(truth):
    """Each field with a white disc (D lines x D * aspect pixels) at every true centre."""
    rr, cc = np.mgrid[0:256, 0:384]
    out = np.zeros((truth.shape[0], 256, 384), np.uint8)
    for f in range(truth.shape[0]):
        for r, c in truth[f]:
            out[f][((rr - r) / (D / 2)) ** 2 + ((cc - c) / (D * FIELD_ASPECT / 2)) ** 2 <= 1] = 1
    return out


@pytest.fixture(scope="module")
def knee_trace():
    truth, names = _pendulum("knee")
    return truth, names, _fields(truth)


def test_a_helper_between_two_far_markers_cuts_the_worst_case(knee_trace):
    """The foot's matrix on the hip is dear; a knee helper splits it, and the plan stays right."""
    truth, names, fields = knee_trace
    des = design_plan(truth, names, costs=COSTS, fields=fields, diameter=D, helpers=["knee"])
    assert des.helpers == ("knee",)
    spec = {s.markers[0]: s for s in des.plan.matrices}
    assert spec["knee"].helper and spec["foot"].anchor == "knee"
    assert des.plan.markers == ("hip", "foot")           # the helper is not reported
    assert des.evaluation.min_correct >= 0.99            # the designer's target
    # the same motion without the knee marker: the foot hangs on the hip
    t2, n2 = truth[:, [0, 1]], ("hip", "foot")
    plain = design_plan(t2, n2, costs=COSTS, fields=_fields(t2), diameter=D)
    assert plain.helpers == () and plain.evaluation.min_correct >= 0.99
    assert des.evaluation.worst_ms < plain.evaluation.worst_ms - 1.0
    assert "helper knee" in des.toml and "Helpers (3.8" in des.toml


def test_a_helper_that_does_not_help_is_left_out():
    """A marker stuck beside the hip, moving with it, cannot shorten the foot's link: not used."""
    truth, names = _pendulum("patch")
    fields = _fields(truth)
    des = design_plan(truth, names, costs=COSTS, fields=fields, diameter=D, helpers=["patch"])
    assert des.helpers == ()
    assert "patch" not in des.plan.all_markers
    assert des.evaluation.min_correct == 1.0


def test_helpers_must_be_markers_of_the_trace(knee_trace):
    """A helper the trace does not carry, or named twice, is refused by name."""
    truth, names, fields = knee_trace
    with pytest.raises(ValueError, match="ankle"):
        design_plan(truth, names, costs=COSTS, fields=fields, diameter=D, helpers=["ankle"])
    with pytest.raises(ValueError, match="twice"):
        design_plan(truth, names, costs=COSTS, fields=fields, diameter=D, helpers=["knee"] * 2)


def test_optimise_searches_within_its_evaluations_and_is_deterministic(knee_trace):
    """The search judges at most --evaluations plans, never worsens the designed plan, reports
    its progress, and gives the same plan twice."""
    truth, names, fields = knee_trace
    des = design_plan(truth, names, costs=COSTS, fields=fields, diameter=D, helpers=["knee"])
    seen = []
    runs = [optimise_plan(des.plan, truth, names, fields=fields, costs=COSTS, diameter=D,
                          helpers=["knee"], evaluations=40,
                          progress=lambda done, limit, best: seen.append((done, limit)))
            for _ in range(2)]
    a, b = runs
    assert len(a.candidates) <= 40 and seen and max(d for d, _ in seen) <= 40
    assert all(limit == 40 for _, limit in seen)
    assert a.meets and a.best.evaluation.min_correct >= 0.99
    assert a.best.evaluation.worst_ms <= des.evaluation.worst_ms
    assert a.best.toml == b.best.toml and a.best.label == b.best.label
    # the written plan is what was judged
    again = evaluate_plan(a.best.plan, fields, truth, names, COSTS)
    assert again.worst_ms == a.best.evaluation.worst_ms
    assert again.min_correct == a.best.evaluation.min_correct
    fr = [c.evaluation for c in a.frontier]
    assert all(x.worst_ms <= y.worst_ms and x.min_correct < y.min_correct
               for x, y in zip(fr, fr[1:]))


@pytest.mark.parametrize("bad", [0, 9, 5001, 2.5, True])
def test_optimise_refuses_evaluations_out_of_range(knee_trace, bad):
    """evaluations outside 10..5000 (or not whole) is refused, naming it."""
    truth, names, fields = knee_trace
    des = design_plan(truth, names, costs=COSTS, diameter=D)
    with pytest.raises(ValueError, match="evaluations"):
        optimise_plan(des.plan, truth, names, fields=fields, costs=COSTS, evaluations=bad)


def test_a_proposed_helper_is_a_fixed_point_of_its_segment():
    """A helper proposed on the segment of hip and knee (one rigid link) keeps its distance to
    both over every field, and lies between the hip and the foot's average place."""
    from fir.design import place_helper, propose_helpers, rigid_partners
    truth, names = _pendulum("knee")
    assert rigid_partners(truth, names, D, FIELD_ASPECT)["hip"] == ["knee"]
    (half, three_q) = propose_helpers(truth, names, [("foot", "hip")], D, FIELD_ASPECT)
    assert (half.anchor, half.partner, half.toward) == ("hip", "knee", "foot")
    assert half.fraction == 0.5 and three_q.fraction == 0.75
    q = place_helper(truth, names, half, FIELD_ASPECT)
    for i in (0, 2):
        d = np.hypot(q[:, 0] - truth[:, i, 0], (q[:, 1] - truth[:, i, 1]) / FIELD_ASPECT)
        assert d.max() - d.min() < 1e-9
    assert math.hypot(half.along, half.across) == pytest.approx(
        0.5 * math.hypot(three_q.along, three_q.across) / 0.75)
    # a segment of one marker has no frame: nothing is proposed on it
    assert propose_helpers(truth[:, [0, 1]], ("hip", "foot"), [("foot", "hip")], D,
                           FIELD_ASPECT) == []
