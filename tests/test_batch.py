"""The compiled kernel and the batch path against the reference verbs, on random plans and fields."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fir.batch import OPS, run_batch
from fir.burst import compiled, compiled_available
from fir.plan import parse_plan
from fir.port import ArrayPort, PlainPort
from fir.program import FirProgram
from fir.search import _ctx, run_plan
from test_fast_path import D_R, GAIT6, MIXED, PIXEL_COSTS, SLOW_PIXELS, _blob, random_field
from vme_sim.costs import CostTable
from vme_sim.replay import replay
from vme_sim.video import FIELD_COLS, FIELD_ROWS, field_start_ns

NEEDS_COMPILED = pytest.mark.skipif(
    not compiled_available(), reason="the compiled path is not in use (numba not installed, "
    "or FIR_COMPILED=0): pip install '.[fast]'")


@st.composite
def plans(draw):
    """A random plan the kernel does: a chain of 1-4 matrices, one or two markers each."""
    matrices, names = [], []
    for i in range(draw(st.integers(1, 4))):
        two = draw(st.booleans()) and draw(st.booleans())
        markers = [f"m{i}a", f"m{i}b"] if two else [f"m{i}"]
        spec = {"markers": markers} if two else {"marker": markers[0]}
        if draw(st.booleans()):
            spec.update(shape="rectangle", height=draw(st.integers(4, 60)),
                        width=draw(st.integers(4, 140)))
        else:
            spec.update(shape="triangle", length=draw(st.integers(8, 80)),
                        angle=draw(st.integers(20, 100)))
        if not names or draw(st.integers(0, 3)) == 0:
            spec.update(anchor="fixed", offset=[draw(st.integers(-10, FIELD_ROWS + 10)),
                                                draw(st.integers(-10, FIELD_COLS + 10))])
        else:
            spec.update(anchor=draw(st.sampled_from(names)),
                        offset=[draw(st.integers(-20, 60)), draw(st.integers(-60, 60))])
        if two and draw(st.booleans()):
            spec["expect"] = [[draw(st.integers(-10, 10)), draw(st.integers(-40, 0))],
                              [draw(st.integers(-10, 10)), draw(st.integers(0, 40))]]
        if names and draw(st.booleans()):
            spec["exclude"] = draw(st.lists(st.sampled_from(names), min_size=1, max_size=2,
                                            unique=True))
            spec["exclusion_radius"] = draw(st.sampled_from([1.0, 1.3, 2.0]))
        if not two and names and draw(st.integers(0, 4)) == 0:
            spec["helper"] = True
        names += markers
        matrices.append(spec)
    return parse_plan({"name": "random", "marker_diameter": draw(st.sampled_from([D_R, 6.0])),
                       "defaults": {"lattice": draw(st.sampled_from(["hexagonal", "square"])),
                                    "spacing": 0.7},
                       "matrix": matrices}, "random.toml")


def plan_field(plan, seed: int) -> np.ndarray:
    """A field with the plan's markers where its matrices look (some missing, some streaked,
    some at an edge), over a little of random_field's clutter."""
    rng = np.random.default_rng(seed)
    img = random_field(seed) if rng.random() < 0.5 else np.zeros((FIELD_ROWS, FIELD_COLS),
                                                                 np.uint8)
    if rng.random() < 0.5:
        img[rng.random(img.shape) < 0.2] = 0           # thin the clutter out
    where = {}
    for spec in plan.matrices:
        if spec.anchor == "fixed":
            ref = spec.offset
        elif spec.anchor in where:
            a = where[spec.anchor]
            ref = (a[0] + spec.offset[0], a[1] + spec.offset[1])
        else:
            continue
        m = spec.matrix
        for nm in spec.markers:
            if m.n_points == 0 or rng.random() < 0.15:
                continue                               # hidden
            i = int(rng.integers(0, m.n_points))
            r = ref[0] + m.rows[i] + rng.normal(0, 1.5)
            c = ref[1] + m.cols[i] + rng.normal(0, 2.5)
            where[nm] = (r, c)
            _blob(img, r, c, plan.marker_diameter * rng.uniform(0.5, 1.3),
                  rng.uniform(1, 3) if rng.random() < 0.3 else 1.0, rng.uniform(0, 180))
    return img


def _reference(img, plan):
    port = ArrayPort(img)
    return run_plan(PlainPort(port), plan), port


@NEEDS_COMPILED
def test_batch_equals_the_verbs_on_random_plans():
    """run_batch, field by field: the plain verbs' results, counts and reads."""
    seen = {"found": 0, "two found": 0, "excluded": 0, "fallback": 0, "compiled": 0}

    # derandomised: the same 120 examples every run, so the check below that they reach every
    # branch cannot fail by chance (a random draw once had no matrix with both its markers found)
    @settings(max_examples=120, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(plan=plans(), seeds=st.lists(st.integers(0, 10_000), min_size=1, max_size=4))
    def check(plan, seeds):
        fields = np.stack([plan_field(plan, s) for s in seeds])
        assert compiled(plan, _ctx(plan), FIELD_COLS) is not None
        got = run_batch(fields, plan)
        for i, img in enumerate(fields):
            ref, port = _reference(img, plan)
            assert got.field(i) == ref
            for op in set(got.ops) | set(port.counts):
                assert int(got.ops[op][i]) == port.counts.get(op, 0), op
            assert got.pixel_reads[i] == port.reads
            assert got.compiled[i] == (i not in got.fallback)
            seen["compiled" if got.compiled[i] else "fallback"] += 1
            seen["found"] += sum(c is not None for c in ref.centres.values())
            seen["two found"] += any(
                len(s.markers) == 2 and all(ref.centres[m] for m in s.markers)
                for s in plan.matrices)
            seen["excluded"] += port.counts.get("exclusion_check", 0) > 0

    check()
    assert all(seen.values()), seen       # the examples reach every branch compared


def test_batch_on_a_plan_the_kernel_leaves_alone():
    """MIXED (bounds checks, arcs, cog): every field through the verbs, still exact."""
    fields = np.stack([random_field(s) for s in (3, 4)])
    got = run_batch(fields, MIXED)
    assert not got.compiled.any() and sorted(got.fallback) == [0, 1]
    for i, img in enumerate(fields):
        ref, port = _reference(img, MIXED)
        assert got.field(i) == ref and got.pixel_reads[i] == port.reads
        assert all(int(got.ops[op][i]) == n for op, n in port.counts.items())


def test_batch_checks_its_arguments():
    """Not a stack of fields, or an index outside it: ValueError naming it."""
    with pytest.raises(ValueError, match="fields"):
        run_batch(np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8), GAIT6)
    with pytest.raises(ValueError, match="fields"):
        run_batch(np.zeros((1, 4, 4), object), GAIT6)
    got = run_batch(np.zeros((2, FIELD_ROWS, FIELD_COLS), np.uint8), GAIT6)
    with pytest.raises(ValueError, match="i must be"):
        got.field(2)
    assert list(OPS) == ["probe", "pixel", "centre", "exclusion_check"]


def _plain(program):
    """The program on the port's plain verbs, one point or pixel at a time (no batch)."""
    return lambda port, info: program(PlainPort(port), info)


@NEEDS_COMPILED
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.one_of(st.just(GAIT6), plans()), seed=st.integers(0, 10_000),
       costs=st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS,
                              CostTable.parse("probe=0.4")]),
       overrun=st.sampled_from(["abandon", "late", "skip"]))
def test_replay_batch_equals_the_field_by_field_verbs(plan, seed, costs, overrun):
    """replay with the batch: the verbs' results, start times, time used, counts, field by field."""
    fields = np.stack([plan_field(plan, seed + j) for j in range(5)])
    got = replay(fields, FirProgram(plan), costs, overrun)
    ref = replay(fields, _plain(FirProgram(plan)), costs, overrun)
    assert list(got.results) == list(ref.results)
    for name in ("start_ns", "elapsed_ns", "probes", "reads", "torn_reads", "deadline_hit"):
        assert getattr(got, name).tolist() == getattr(ref, name).tolist(), name
    assert not ref.batched.any()


@NEEDS_COMPILED
def test_replay_batch_is_used_and_refused_where_it_must_be():
    """Slow probes: fields that would pass the deadline go to the verbs, the others are batched."""
    fields = np.stack([random_field(s) for s in range(12)])
    costs = CostTable.parse("probe=0.3")
    got = replay(fields, FirProgram(GAIT6), costs, "abandon")
    ref = replay(fields, _plain(FirProgram(GAIT6)), costs, "abandon")
    assert got.batched.any() and not got.batched.all()
    assert (got.deadline_hit == ref.deadline_hit).all() and ref.deadline_hit.any()
    assert not (got.batched & got.deadline_hit).any()
    assert (got.elapsed_ns <= 20_000_000).all()
    assert got.start_ns.tolist() == [field_start_ns(k + 1) for k in range(12)]
    assert list(got.results) == list(ref.results)


def test_replay_checks_its_arguments():
    """A field of the wrong shape, a bad overrun or cost table: refused before any work."""
    prog = FirProgram(GAIT6)
    with pytest.raises(ValueError, match="fields"):
        replay([np.zeros((4, 4), np.uint8)], prog)
    with pytest.raises(ValueError, match="overrun"):
        replay([], prog, overrun="never")
    with pytest.raises(TypeError, match="costs"):
        replay([], prog, costs="fast")
