"""Bursts (snapshot + settle) find, charge and fail exactly as the port's verbs would."""

import itertools
from collections import Counter
from contextlib import contextmanager
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

import fir.search
from fir.burst import compile_seconds, compiled, compiled_available
from fir.plan import parse_plan
from fir.port import ArrayPort, ForwardingPort, PlainPort, burst_verbs
from fir.program import FirProgram
from fir.render import RecordingPort
from fir.search import _assign, _ctx, run_plan
from test_fast_path import (D_R, GAIT6, MIXED, PIXEL_COSTS, SCENARIOS, SLOW_PIXELS, _program,
                            random_field)
from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.framestore import Framestore, field_image
from vme_sim.host import Host, HostPort
from vme_sim.video import FIELD_COLS, FIELD_NS, FIELD_ROWS, field_start_ns, row_written_ns

# -- plans ------------------------------------------------------------------------------------

BURST = parse_plan({
    # a plan bursts can do, placed where random_field puts the mixed plan's markers: a near
    # the top edge (its chords may run off the picture), a helper h below it, b and c side
    # by side in one matrix (expected places, a's exclusion area), e below c, and a fixed
    # matrix whose corner is the picture's last pixel (f's chords often leave the picture)
    "name": "burst", "marker_diameter": D_R,
    "defaults": {"lattice": "hexagonal", "spacing": 0.866},
    "matrix": [
        {"marker": "a", "shape": "rectangle", "height": 20, "width": 100, "anchor": "fixed",
         "offset": [7, 60]},
        {"marker": "h", "shape": "triangle", "length": 50, "angle": 50, "anchor": "a",
         "offset": [6, 0], "helper": True},
        {"markers": ["b", "c"], "shape": "rectangle", "height": 30, "width": 100,
         "anchor": "h", "offset": [34, 0], "expect": [[0, -30], [0, 30]],
         "exclude": ["a"], "exclusion_radius": 1.3},
        {"marker": "e", "shape": "rectangle", "height": 24, "width": 50, "anchor": "c",
         "offset": [40, 0]},
        {"marker": "f", "shape": "rectangle", "height": 20, "width": 60, "anchor": "fixed",
         "offset": [248, 356]},
    ]}, "burst.toml")

EDGE = parse_plan({
    # a burst-shaped plan whose second, fixed matrix runs past the right edge: the burst
    # gives up there (after doing the first matrix), the verbs meet a bus error unless a
    # white point comes first
    "name": "edge", "marker_diameter": D_R,
    "defaults": {"lattice": "hexagonal", "spacing": 0.866},
    "matrix": [
        {"marker": "t", "shape": "rectangle", "height": 14, "width": 72, "anchor": "fixed",
         "offset": [18, 196]},
        {"marker": "g", "shape": "rectangle", "height": 20, "width": 60, "anchor": "fixed",
         "offset": [128, 370]},
        {"marker": "u", "shape": "triangle", "length": 70, "angle": 44, "skip_rows": 10,
         "anchor": "t", "offset": [0, 6]},
    ]}, "edge.toml")

COSTS = st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS])


NEEDS_COMPILED = pytest.mark.skipif(
    not compiled_available(), reason="the compiled path is not in use (numba not installed, "
    "or FIR_COMPILED=0): pip install '.[fast]'")


@NEEDS_COMPILED
def test_layout_is_one_record_a_matrix():
    """compiled: the plan laid out a record a matrix, markers in plan order; None for MIXED."""
    lay = compiled(GAIT6, _ctx(GAIT6), FIELD_COLS)
    assert lay.names == GAIT6.all_markers
    assert lay.first_matrix.tolist() == [0, 1, 2, 3, 4, 4]
    assert len(lay.ints) == 15 * len(GAIT6.matrices)
    assert lay.points.shape == (3, sum(s.matrix.n_points for s in GAIT6.matrices))
    assert compiled(MIXED, _ctx(MIXED), FIELD_COLS) is None
    assert compile_seconds() is not None and compile_seconds() > 0


def test_any_marker_name_is_data():
    """Marker names with newlines, quotes and code find what the verbs find."""
    evil = 'a\nraise SystemExit("name became code")  # \'"'
    plan = parse_plan({"name": "evil", "marker_diameter": D_R, "matrix": [
        {"marker": evil, "shape": "rectangle", "height": 20, "width": 60, "anchor": "fixed",
         "offset": [60, 100]},
        {"marker": "b\n1/0", "shape": "rectangle", "height": 20, "width": 60, "anchor": evil,
         "offset": [40, 0]}]}, "evil.toml")
    img = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    img[55:66, 95:108] = 255
    img[95:106, 95:108] = 255
    burst, plain = ArrayPort(img), PlainPort(ArrayPort(img))
    got, ref = FirProgram(plan)(burst, None), FirProgram(plan)(plain, None)
    assert got == ref and got["centres"][evil] is not None and got["centres"]["b\n1/0"]
    assert burst.counts == plain.counts


@NEEDS_COMPILED
def test_the_plans_are_what_the_tests_need():
    """BURST and EDGE are burst-shaped, MIXED is not; BURST's corners touch the picture's edges."""
    for plan, shaped in ((GAIT6, True), (BURST, True), (EDGE, True), (MIXED, False)):
        assert (compiled(plan, _ctx(plan), FIELD_COLS) is not None) == shaped, plan.name
    a, f = BURST.matrices[0], BURST.matrices[-1]
    assert a.offset[0] + a.matrix.extent()[0] == 0                       # a's top row is row 0
    assert f.offset[0] + f.matrix.extent()[1] == FIELD_ROWS - 1          # f's last row and col
    assert f.offset[1] + f.matrix.extent()[3] == FIELD_COLS - 1          # are the picture's
    g = EDGE.matrices[1]
    assert g.offset[1] + g.matrix.extent()[3] >= FIELD_COLS              # past the right edge


# -- counting bursts ----------------------------------------------------------------------------

@contextmanager
def counting_bursts(tally: Counter):
    """Count run_plan's bursts in ``tally``: tries, bursts used, settles accepted and refused."""
    real = fir.search.run_plan_burst

    def spy(port, plan, ctx, verbs, *args):
        snapshot, settle = verbs

        def counted_settle(ops, reads):
            ok = settle(ops, reads)
            tally["settle accepted" if ok else "settle refused"] += 1
            return ok
        res = real(port, plan, ctx, (snapshot, counted_settle), *args)
        tally["tries"] += 1
        tally["used"] += res is not None
        return res

    fir.search.run_plan_burst = spy
    try:
        yield tally
    finally:
        fir.search.run_plan_burst = real


# -- 1. the host: bursts against the plain reference -----------------------------------------

def host_fields(fields, plan, strategy, wrap, costs, overrun, t0, deadline, region=None):
    """Analyse fields 0 and 1 in turn (memories 0 and 1) with one program, recording no events.

    The program is ``plan`` run by ``strategy`` (a systematic scan of ``region`` if given).

    Field 1 starts one field time after field 0 (or when field 0's analysis ends, if later);
    its deadline is one field time after field 0's.  Returns, per field, the program's result
    and the port's counts, reads, torn reads, deadline flag and the clock at the end.
    """
    fs = Framestore()
    for k, f in enumerate(fields):
        fs.write(k, f)
    clock = Clock(t0)
    host = Host(fs, clock, costs)
    program = (_program(plan, strategy) if region is None
               else FirProgram(plan, "systematic", region=region))
    out = []
    for k in (0, 1):
        clock.advance_to(t0 + k * FIELD_NS)
        port = host.port(k, k, k, deadline + k * FIELD_NS, overrun)
        res = program(wrap(port), SimpleNamespace(index=k))
        out.append((res, dict(sorted(port.counts.items())), port.reads, port.torn_reads,
                    port.deadline_hit, clock.now_ns))
    return out


def _times(scenario):
    overrun, start_ms, budget_ms = scenario
    t0 = field_start_ns(1) + round(start_ms * 1e6)
    deadline = field_start_ns(2) if budget_ms is None else t0 + round(budget_ms * 1e6)
    return overrun, t0, deadline


@NEEDS_COMPILED
def test_host_bursts_equal_the_plain_path():
    """On the host, field after field, bursts give the plain path's results, counts and clock."""
    tally = Counter()
    outcomes = Counter()

    @settings(max_examples=90, deadline=None)
    @given(seed=st.integers(0, 10_000), scenario=SCENARIOS,
           plan=st.sampled_from([GAIT6, BURST, BURST, EDGE]),
           strategy=st.sampled_from(["plan", "tracking"]), costs=COSTS)
    # cases known to use bursts (the second on torn reads), and one whose deadline refuses one
    @example(seed=1, scenario=("late", 0.0, None), plan=GAIT6, strategy="plan", costs=CostTable())
    @example(seed=4, scenario=("late", 40.0, None), plan=BURST, strategy="tracking",
             costs=PIXEL_COSTS)
    @example(seed=2, scenario=("abandon", 0.0, 3.0), plan=GAIT6, strategy="plan",
             costs=SLOW_PIXELS)
    def check(seed, scenario, plan, strategy, costs):
        fields = [random_field(seed + j) for j in range(4)]
        burst, ref = bursts_and_reference(tally, fields, plan, strategy, costs, scenario)
        assert burst == ref
        outcomes.update(str(r[0]["failed"]).split(":")[0] for r in ref)

    check()
    # the test cannot pass by always falling back on the verbs
    assert tally["used"] == tally["settle accepted"] > 0
    assert tally["settle refused"] > 0
    assert tally["used"] >= 0.15 * tally["tries"], tally
    assert outcomes["None"] > 0


def bursts_and_reference(tally, fields, plan, strategy, costs, scenario, region=None):
    """host_fields with run_plan's bursts counted in ``tally``, and again through PlainPort
    (the verbs alone, never a burst): the two lists to compare."""
    overrun, t0, deadline = _times(scenario)
    with counting_bursts(tally):
        burst = host_fields(fields, plan, strategy, lambda p: p, costs, overrun, t0, deadline,
                            region)
    return burst, host_fields(fields, plan, strategy, PlainPort, costs, overrun, t0, deadline,
                              region)


@NEEDS_COMPILED
def test_systematic_bursts_equal_the_plain_path():
    """The systematic scan of a region, run as one burst, gives the verbs' results, counts,
    reads, torn reads and clock, field after field; where the deadline or the memory refuses
    the burst, the verbs do the field from the same time."""
    tally = Counter()
    outcomes = Counter()
    corners = st.tuples(st.integers(0, FIELD_ROWS - 1), st.integers(1, 120),
                        st.integers(0, FIELD_COLS - 1), st.integers(1, 200))

    @settings(max_examples=60, deadline=None)
    @given(seed=st.integers(0, 10_000), scenario=SCENARIOS, plan=st.sampled_from([GAIT6, BURST]),
           corner=corners, costs=COSTS)
    # the whole picture (the deadline refuses it), and a region of two markers that fits
    @example(seed=3, scenario=("abandon", 0.0, 20.0), plan=GAIT6, corner=(0, 256, 0, 388),
             costs=CostTable())
    @example(seed=1, scenario=("late", 0.0, None), plan=BURST, corner=(0, 60, 0, 200),
             costs=CostTable())
    def check(seed, scenario, plan, corner, costs):
        r0, h, c0, w = corner
        region = (r0, min(r0 + h, FIELD_ROWS), c0, min(c0 + w, FIELD_COLS))
        fields = [random_field(seed + j) for j in range(4)]
        burst, ref = bursts_and_reference(tally, fields, plan, "systematic", costs, scenario,
                                          region)
        assert burst == ref
        outcomes.update(str(r[0]["failed"]).split(":")[0] for r in ref)

    check()
    # the test cannot pass by always falling back on the verbs, nor by never meeting the deadline
    assert tally["used"] == tally["settle accepted"] > 0
    assert tally["settle refused"] > 0
    assert outcomes["None"] > 0 and outcomes["deadline"] > 0, outcomes


@NEEDS_COMPILED
@pytest.mark.parametrize("plan", [GAIT6, BURST])
def test_a_black_field_is_one_burst(plan):
    """On a black field every plan call is one accepted burst, charged as the verbs charge it."""
    fields = [np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)] * 4
    tally = Counter()
    burst, ref = bursts_and_reference(tally, fields, plan, "plan", CostTable(),
                                      ("abandon", 0.0, 20.0))
    assert burst == ref
    t0 = _times(("abandon", 0.0, 20.0))[1]
    assert tally == Counter({"tries": 2, "used": 2, "settle accepted": 2})
    # only the fixed matrices can be placed: their points, 0.1 ms each
    n = sum(s.matrix.n_points for s in plan.matrices if s.anchor == "fixed")
    assert burst[0][1] == {"probe": n}
    assert burst[0][5] == t0 + n * 100_000


@NEEDS_COMPILED
@pytest.mark.parametrize("stored", ["copy", "field image"])
def test_bursts_on_read_only_and_writable_bytes(stored):
    """A field stored as an array (its snapshot a read-only copy) or as a field image (the
    writable bytes the Digimax writes): each kind of call to the kernel gives the verbs' results."""
    def as_stored(f):
        if stored == "copy":
            return f
        out = field_image()
        out[...] = f
        return out
    fields = [as_stored(random_field(60 + j)) for j in range(4)]
    tally = Counter()
    burst, ref = bursts_and_reference(tally, fields, GAIT6, "plan", CostTable(),
                                      ("late", 0.0, None))
    assert burst == ref
    assert tally["used"] == 2


@NEEDS_COMPILED
def test_a_burst_stopped_by_the_edge_charges_nothing():
    """EDGE's burst does its first matrix, then gives up at the second: the verbs do it all."""
    out = []
    for wrap in (lambda p: p, PlainPort):
        fs = Framestore()
        fs.write(0, np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8))
        clock = Clock(field_start_ns(1))
        port = Host(fs, clock, CostTable()).port(0, 0, 0, field_start_ns(2), "late")
        tally = Counter()
        with counting_bursts(tally):
            res = run_plan(wrap(port), EDGE)
        out.append((res, _state(port), tally))
    (res, state, tally), (ref, ref_state, _) = out
    assert tally == Counter({"tries": 1, "used": 0})     # no settle was even asked for
    assert res == ref and state == ref_state
    assert res.failed.startswith("bus error")
    # t's points, then g's up to its first point past the edge; the clock shows each once
    n_t = EDGE.matrices[0].matrix.n_points
    n_g = int(np.argmax(EDGE.matrices[1].matrix.cols + 370 >= FIELD_COLS))
    assert state[0] == {"probe": n_t + n_g}
    assert state[4] == field_start_ns(1) + (n_t + n_g) * 100_000


def _one_matrix(offset):
    return parse_plan({"name": "one", "marker_diameter": D_R,
                       "defaults": {"lattice": "hexagonal", "spacing": 0.866},
                       "matrix": [{"marker": "m", "shape": "rectangle", "height": 20,
                                   "width": 60, "anchor": "fixed", "offset": list(offset)}]},
                      "one.toml")


@NEEDS_COMPILED
@pytest.mark.parametrize("offset,inside", [
    ((248, 356), True), ((7, 27), True),                       # touching two edges each
    ((249, 356), False), ((248, 357), False), ((6, 27), False), ((7, 26), False)])  # one past
def test_a_matrix_one_point_past_the_edge_is_left_to_the_verbs(offset, inside):
    """A matrix inside the picture is one burst; one pixel past an edge, the verbs' bus error."""
    plan = _one_matrix(offset)
    n = plan.matrices[0].matrix.n_points
    out = []
    for plain in (False, True):
        fs = Framestore()
        fs.write(0, np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8))
        port = Host(fs, Clock(field_start_ns(1)), CostTable()).port(0, 0, 0, field_start_ns(2),
                                                                     "late")
        tally = Counter()
        with counting_bursts(tally):
            res = run_plan(PlainPort(port) if plain else port, plan)
        out.append((res, _state(port), tally))
    (res, state, tally), (ref, ref_state, _) = out
    assert res == ref and state == ref_state
    if inside:
        assert tally == Counter({"tries": 1, "used": 1, "settle accepted": 1})
        assert res.failed is None and state[0] == {"probe": n}
    else:
        assert tally == Counter({"tries": 1, "used": 0})
        assert res.failed.startswith("bus error") and state[0]["probe"] < n


POINT = parse_plan({"name": "point", "marker_diameter": D_R,
                    "matrix": [{"marker": "m", "shape": "rectangle", "height": 1, "width": 1,
                                "anchor": "fixed", "offset": [0, 0]}]}, "point.toml")
"""One matrix point, placed with ``first_reference``: the chords start exactly there."""

NEAR_ROWS = st.one_of(st.integers(0, 24), st.integers(FIELD_ROWS - 25, FIELD_ROWS - 1),
                      st.integers(0, FIELD_ROWS - 1))
NEAR_COLS = st.one_of(st.integers(0, 27), st.integers(FIELD_COLS - 28, FIELD_COLS - 1),
                      st.integers(0, FIELD_COLS - 1))


@NEEDS_COMPILED
def test_chords_at_the_picture_edges():
    """Chords from a white point near the edges, blocks of every reach: bursts equal the verbs."""
    tally = Counter()
    lim_r, lim_c = _ctx(POINT).lim_r, _ctx(POINT).lim_c
    assert POINT.matrices[0].matrix.n_points == 1 and (lim_r, lim_c) == (21, 24)
    black = dict(density=0.0, seed=0, costs=CostTable())

    @settings(max_examples=150, deadline=None)
    @given(point=st.tuples(NEAR_ROWS, NEAR_COLS),
           reach=st.tuples(*[st.integers(0, 30)] * 4),
           more=st.lists(st.tuples(st.integers(-30, 30), st.integers(-30, 30),
                                   st.integers(1, 30), st.integers(1, 50)), max_size=3),
           density=st.sampled_from([0.0, 0.5, 1.0]), seed=st.integers(0, 100), costs=COSTS)
    # white to an edge from a run's limit away, or one less: the run leaves the picture where
    # a search of the bytes would wrap round to the next or the previous line
    @example(point=(100, FIELD_COLS - lim_c), reach=(3, 3, 30, 30), more=[], **black)
    @example(point=(100, lim_c - 1), reach=(3, 3, 30, 30), more=[], **black)
    @example(point=(lim_r - 1, 200), reach=(30, 30, 3, 3), more=[], **black)
    # the same at the first chord only (the third is inside), and at the third only
    @example(point=(100, lim_c - 1), reach=(0, 0, 30, 24), more=[(0, -3, 11, 28)], **black)
    @example(point=(100, 350), reach=(0, 0, 3, 23), more=[(1, 5, 10, 11), (5, -14, 1, 48)],
             **black)
    @example(point=(100, 200), reach=(3, 3, 3, 3), more=[], **black)     # a small marker
    def check(point, reach, more, density, seed, costs):
        r, c = point
        up, down, left, right = reach
        img = np.where(np.random.default_rng(seed).random((FIELD_ROWS, FIELD_COLS)) < density,
                       255, 0).astype(np.uint8)
        img[max(r - up, 0):r + down + 1, max(c - left, 0):c + right + 1] = 255
        for dr, dc, height, width in more:                 # blocks beside the first
            img[max(r + dr, 0):max(r + dr + height, 0), max(c + dc, 0):max(c + dc + width, 0)] = 255
        out = []
        for plain in (False, True):
            fs = Framestore()
            fs.write(0, img)
            port = Host(fs, Clock(field_start_ns(1)), costs).port(0, 0, 0, field_start_ns(2),
                                                                   "abandon")
            if plain:
                res = run_plan(PlainPort(port), POINT, first_reference=point)
            else:
                with counting_bursts(tally):
                    res = run_plan(port, POINT, first_reference=point)
            out.append((res, _state(port)))
        assert out[0] == out[1]
        a, b = ArrayPort(img), PlainPort(ArrayPort(img))
        assert run_plan(a, POINT, first_reference=point) == run_plan(b, POINT,
                                                                     first_reference=point)
        assert a.counts == b.counts and a.reads == b.reads

    check()
    assert 0 < tally["used"] == tally["settle accepted"] < tally["tries"]


# -- 2. HostPort.settle with exact numbers -------------------------------------------------------

EXACT = CostTable(probe_ns=123, centre_ns=4567, pixel_ns=11, exclusion_check_ns=29)
"""A table whose sums show every term."""


def _host_port(t_ns, overrun="late", deadline_ns=None, costs=CostTable(), events=None,
               field=0, n_fields=3):
    """A port on ``field`` at ``t_ns``; fields 0..n_fields-1 written (random_field(40 + k))."""
    images = [random_field(40 + k) for k in range(n_fields)]
    fs = Framestore()
    for k, img in enumerate(images):
        fs.write(k, img)
    if deadline_ns is None:
        deadline_ns = field_start_ns(field + 2)
    clock = Clock(t_ns)
    port = Host(fs, clock, costs).port(field & 1, field & 1, field, deadline_ns, overrun, events)
    return port, clock, images


def _state(port):
    return dict(port.counts), port.reads, port.torn_reads, port.deadline_hit, port.now_ns


def test_snapshot_is_the_fields_bytes():
    """snapshot() is the field's bytes as stored, or the newer field's when it has replaced it."""
    port, _, images = _host_port(field_start_ns(1))
    assert port.snapshot() == images[0].tobytes()
    port, _, images = _host_port(field_start_ns(2), field=1)
    assert port.snapshot() == images[1].tobytes()
    port, _, images = _host_port(row_written_ns(2, FIELD_ROWS - 1))   # field 2 all written
    assert port.snapshot() == images[2].tobytes()
    assert _state(port)[:4] == ({}, 0, 0, False)                      # a snapshot is free


def test_no_snapshot_while_written_or_recorded():
    """No snapshot while the field's lines are being written, nor when the port records events."""
    port, _, _ = _host_port(row_written_ns(2, 100))
    assert port.snapshot() is None
    assert port.settle({"probe": 1}, 1) is False
    events = []
    port, clock, _ = _host_port(field_start_ns(1), events=events)
    assert burst_verbs(port) is not None and port.snapshot() is None
    assert port.settle({"probe": 1}, 1) is False
    assert _state(port) == ({}, 0, 0, False, field_start_ns(1)) and events == []


def test_settle_charges_exactly_the_sum():
    """An accepted settle advances the clock by sum(cost * count) and adds counts and reads."""
    t0 = field_start_ns(1) + 1_000
    port, clock, _ = _host_port(t0, costs=EXACT)
    port.snapshot()
    ops = {"probe": 7, "centre": 2, "pixel": 30, "exclusion_check": 3}
    assert port.settle(ops, 37) is True
    # 7 * 123 + 2 * 4567 + 30 * 11 + 3 * 29 = 861 + 9134 + 330 + 87
    assert clock.now_ns == t0 + 10_412
    assert _state(port) == (ops, 37, 0, False, t0 + 10_412)
    assert port.elapsed_ns == 10_412


def test_settle_counts_torn_reads_of_a_newer_field():
    """Reads settled on a memory that holds a newer field than the port's are torn reads."""
    t0 = row_written_ns(2, FIELD_ROWS - 1)
    port, clock, _ = _host_port(t0)
    port.snapshot()
    assert port.settle({"probe": 4, "pixel": 9}, 13) is True
    assert _state(port) == ({"probe": 4, "pixel": 9}, 13, 13, False, t0 + 400_000)


@pytest.mark.parametrize("late_ns,accepted", [(0, True), (1, False)])
def test_settle_abandon_boundary(late_ns, accepted):
    """In "abandon" work ending exactly at the deadline is settled; 1 ns after it, refused."""
    t0 = field_start_ns(1) + 2_000
    work_ns = 10 * 123 + 3 * 4567
    port, clock, _ = _host_port(t0, "abandon", t0 + work_ns - late_ns, EXACT)
    port.snapshot()
    ops = {"probe": 10, "centre": 3}
    assert port.settle(ops, 10) is accepted
    if accepted:
        assert _state(port) == (ops, 10, 0, False, port.deadline_ns)
        return
    assert _state(port) == ({}, 0, 0, False, t0)
    # nothing was charged, and the verbs doing the same work meet the deadline at the last centre
    port.charge("probe", 10)
    port.charge("centre", 2)
    with pytest.raises(TimeoutError):
        port.charge("centre", 1)
    assert _state(port) == ({"probe": 10, "centre": 2}, 0, 0, True, port.deadline_ns)


def test_settle_late_mode_ignores_the_deadline():
    """In mode "late" a settle past the deadline is accepted (time runs on)."""
    t0 = field_start_ns(1) + 2_000
    port, clock, _ = _host_port(t0, "late", t0 + 5, EXACT)
    port.snapshot()
    assert port.settle({"probe": 2}, 2) is True
    assert _state(port) == ({"probe": 2}, 2, 0, False, t0 + 246)


@pytest.mark.parametrize("end_before_ns,accepted", [(1, True), (0, False), (-1, False)])
def test_settle_refused_when_the_memory_changes(end_before_ns, accepted):
    """Mode "late": work must end before field 2's first row lands in the memory."""
    lands = row_written_ns(2, 0)                        # memory 0 starts showing field 2
    t0 = lands - end_before_ns - 50 * 123
    port, clock, _ = _host_port(t0, costs=EXACT)
    assert port.snapshot() is not None
    assert port.settle({"probe": 50}, 50) is accepted
    if accepted:
        assert _state(port) == ({"probe": 50}, 50, 0, False, lands - 1)
    else:
        assert _state(port) == ({}, 0, 0, False, t0)


def test_settle_refused_without_a_snapshot_or_after_other_work():
    """No snapshot, or the clock moved since it: refused, nothing charged."""
    t0 = field_start_ns(1)
    port, clock, _ = _host_port(t0)
    assert port.settle({"probe": 3}, 3) is False
    assert _state(port) == ({}, 0, 0, False, t0)
    port.snapshot()
    port.charge("probe")
    assert port.settle({"probe": 3}, 3) is False
    assert _state(port) == ({"probe": 1}, 0, 0, False, t0 + 100_000)
    port.snapshot()                                     # a new snapshot: settled from now
    assert port.settle({"probe": 3}, 3) is True
    assert _state(port) == ({"probe": 4}, 3, 0, False, t0 + 400_000)


def test_settle_of_free_work():
    """Free operations (pixels by default), or none, settle without moving the clock."""
    t0 = field_start_ns(1)
    port, clock, _ = _host_port(t0, "abandon", t0)      # even with no time left
    port.snapshot()
    assert port.settle({}, 0) is True
    assert port.settle({"pixel": 12, "probe": 0}, 12) is True
    assert _state(port) == ({"pixel": 12}, 12, 0, False, t0)
    assert port.settle({"probe": 1}, 1) is False          # but not a probe past the deadline


@pytest.mark.parametrize("ops,match", [
    ({"probe": -1}, "-1"), ({"probe": 2.0}, "2.0"), ({"probe": True}, "True"),
    ({"probe": 3, "centre": -2}, "centre"), ({"probe": "3"}, "'3'"),
    ({"blink": 1}, "blink"), ({"blink": 0}, "blink")])
def test_settle_refuses_bad_counts(ops, match):
    """Negative, float, bool or text counts and unknown operations: ValueError, nothing charged."""
    t0 = field_start_ns(1)
    port, clock, _ = _host_port(t0)
    port.snapshot()
    with pytest.raises(ValueError, match=match):
        port.settle(ops, 1)
    assert _state(port) == ({}, 0, 0, False, t0)
    assert port.settle({"probe": np.int64(2)}, 2) is True   # numpy whole numbers are counts
    assert port.counts["probe"] == 2 and type(port.counts["probe"]) is int


@pytest.mark.parametrize("ops,reads,match", [
    ({"probe": -1}, 0, "-1"), ({"blink": 1}, 0, "blink"), ({"probe": 1}, -7, "reads"),
    ({"probe": 1}, 1.0, "reads"), ({"probe": 1}, True, "reads")])
def test_settle_checks_its_arguments_before_anything_else(ops, reads, match):
    """Bad counts or reads raise even when there is no snapshot to settle (nothing charged)."""
    t0 = field_start_ns(1)
    port, clock, _ = _host_port(t0)
    with pytest.raises(ValueError, match=match):
        port.settle(ops, reads)                 # no snapshot taken
    port.snapshot()
    with pytest.raises(ValueError, match=match):
        port.settle(ops, reads)
    assert _state(port) == ({}, 0, 0, False, t0)


# -- 3. ArrayPort bursts ------------------------------------------------------------------------

def _read_only(a):
    a = np.array(a)
    a.setflags(write=False)
    return a


def _images():
    rng = np.random.default_rng(7)
    levels = (rng.integers(0, 4, (23, 31)) * rng.integers(0, 2, (23, 31))).astype(np.uint8)
    floats = rng.random((23, 31)) * (rng.random((23, 31)) < 0.4)
    floats[0, :3] = (-0.0, 0.5, -2.0)
    return {
        "uint8": levels,
        "bool": levels.astype(bool),
        "int8": levels.astype(np.int8) * -1,
        "float": floats,
        "read-only uint8": _read_only(levels * 85),
        "read-only bool": _read_only(levels > 1),
        "read-only int8": _read_only(levels.astype(np.int8) - 2),
        "read-only strided": _read_only(np.repeat(levels, 2, axis=1))[:, ::2],
        "read-only float": _read_only(floats),
    }


@pytest.mark.parametrize("kind", list(_images()))
def test_array_port_snapshot_is_white_where_non_zero(kind):
    """ArrayPort's snapshot: one byte a pixel, row-major, non-zero exactly where the image is."""
    image = _images()[kind]
    port = ArrayPort(image)
    snap = port.snapshot()
    assert isinstance(snap, bytes) and len(snap) == image.size
    np.testing.assert_array_equal(np.frombuffer(snap, np.uint8).reshape(image.shape) != 0,
                                  image != 0)
    assert port.counts == Counter() and port.reads == 0


def test_array_port_snapshot_is_the_port_s_own_copy():
    """A writable image changed after the port was made does not change its snapshot."""
    image = _images()["uint8"]
    white = image != 0
    port = ArrayPort(image)
    image[:] = 255 - image
    assert (np.frombuffer(port.snapshot(), np.uint8).reshape(image.shape) != 0).tolist() \
        == white.tolist()


def test_array_port_settle_counts():
    """ArrayPort.settle adds the counts and reads and returns True; a negative count is refused."""
    port = ArrayPort(np.zeros((4, 4), np.uint8))
    port.charge("centre", 1)
    assert port.settle({"probe": 5, "pixel": 7, "exclusion_check": 0}, 12) is True
    assert port.settle({"probe": 1}, 1) is True
    assert port.counts == Counter({"probe": 6, "pixel": 7, "centre": 1})
    assert port.reads == 13
    with pytest.raises(ValueError, match="-3"):
        port.settle({"probe": 2, "pixel": -3}, 0)
    for ops, reads in (({"probe": 1.5}, 1), ({"probe": True}, 1), ({"probe": 1}, -1),
                       ({"probe": 1}, 2.0)):
        with pytest.raises(ValueError, match="whole number"):
            port.settle(ops, reads)
    assert port.counts == Counter({"probe": 6, "pixel": 7, "centre": 1}) and port.reads == 13


# -- 4. who gets bursts ---------------------------------------------------------------------------

def test_burst_verbs_only_for_a_port_class_that_defines_them_all():
    """Wrappers, subclasses overriding a verb and patched instances get no bursts."""
    img = np.zeros((20, 20), np.uint8)
    host, _, _ = _host_port(field_start_ns(1))
    for port, cls in ((ArrayPort(img), ArrayPort), (host, HostPort)):
        bv = burst_verbs(port)
        assert bv is not None
        assert bv[0].__self__ is port and bv[0].__func__ is cls.snapshot
        assert bv[1].__self__ is port and bv[1].__func__ is cls.settle
        for wrapper in (PlainPort, RecordingPort):
            assert burst_verbs(wrapper(port)) is None

    class Forwarding(ForwardingPort):
        def scan(self, rows, cols, op="probe"):
            return self.port.scan(rows, cols, op)

        def run(self, row, col, drow, dcol, limit):
            return self.port.run(row, col, drow, dcol, limit)

        def __getattr__(self, name):
            return getattr(self._port, name)
    assert burst_verbs(Forwarding(ArrayPort(img))) is None

    class Same(ArrayPort):
        pass
    assert burst_verbs(Same(img)) is not None
    for name in ("scan", "run", "scan_at", "run2", "snapshot", "settle"):
        Sub = type(f"Own{name}", (ArrayPort,), {name: getattr(ArrayPort, name)})
        assert burst_verbs(Sub(img)) is None, name
        p = ArrayPort(img)
        setattr(p, name, getattr(p, name))              # the same verb, but the instance's
        assert burst_verbs(p) is None, name
    p = ArrayPort(img)
    p.note = "anything else"
    assert burst_verbs(p) is not None


def test_run_plan_takes_no_burst_from_a_patched_port():
    """A port whose snapshot was replaced is read through its verbs (the patch is never called)."""
    img = random_field(11)

    def boom():
        raise AssertionError("snapshot called")
    p = ArrayPort(img)
    p.snapshot = boom
    q = ArrayPort(img)
    assert run_plan(p, GAIT6) == run_plan(q, GAIT6)
    assert p.counts == q.counts and p.reads == q.reads


# -- 5. run_plan's entry points through the burst ------------------------------------------------

@NEEDS_COMPILED
def test_run_plan_entry_points_through_bursts():
    """run_plan with ``start``, ``known`` and ``first_reference``: bursts equal the plain path."""
    tally = Counter()

    @settings(max_examples=80, deadline=None)
    @given(seed=st.integers(0, 10_000), scenario=SCENARIOS, plan=st.sampled_from([GAIT6, BURST]),
           costs=COSTS, start=st.integers(0, 4), jitter=st.tuples(st.floats(-4, 4),
                                                                   st.floats(-6, 6)),
           use_reference=st.booleans(), drop=st.booleans())
    @example(seed=5, scenario=("late", 0.0, None), plan=GAIT6, costs=CostTable(), start=1,
             jitter=(0.0, 0.0), use_reference=True, drop=False)
    @example(seed=1, scenario=("late", 40.0, None), plan=BURST, costs=CostTable(), start=2,
             jitter=(1.5, -2.0), use_reference=False, drop=False)
    def check(seed, scenario, plan, costs, start, jitter, use_reference, drop):
        overrun, t0, deadline = _times(scenario)
        fields = [random_field(seed + j) for j in range(4)]
        truth = run_plan(ArrayPort(fields[0]), plan).centres
        known = {nm: (c[0] + jitter[0], c[1] + jitter[1]) for s in plan.matrices[:start]
                 for nm in s.markers if (c := truth[nm]) is not None}
        if drop and known:
            known.pop(next(iter(known)))
        first_reference = None
        if use_reference:
            spec = plan.matrices[start]
            anchor = (0.0, 0.0) if spec.anchor == "fixed" else known.get(spec.anchor,
                                                                         (100.0, 150.0))
            first_reference = (anchor[0] + spec.offset[0] + jitter[1],
                               anchor[1] + spec.offset[1] - jitter[0])
        kw = dict(first_reference=first_reference, start=start, known=known)
        out = []
        for plain in (False, True):
            fs = Framestore()
            for k, f in enumerate(fields):
                fs.write(k, f)
            port = Host(fs, Clock(t0), costs).port(0, 0, 0, deadline, overrun)
            if plain:
                res = run_plan(PlainPort(port), plan, **kw)
            else:
                with counting_bursts(tally):
                    res = run_plan(port, plan, **kw)
            out.append((res, _state(port)))
        assert out[0] == out[1]
        a, b = ArrayPort(fields[0]), PlainPort(ArrayPort(fields[0]))
        assert run_plan(a, plan, **kw) == run_plan(b, plan, **kw)
        assert a.counts == b.counts and a.reads == b.reads

    check()
    assert tally["used"] == tally["settle accepted"] > 0
    assert tally["used"] >= 0.15 * tally["tries"], tally


# -- 6. naming two markers ---------------------------------------------------------------------

def _brute_force(markers, expect, found, ref_row, ref_col, aspect):
    """The names of least summed squared distance, the first in permutation order on a tie."""
    def cost(perm):
        return sum((f0 - (ref_row + expect[j][0])) ** 2 + ((f1 - (ref_col + expect[j][1]))
                                                           / aspect) ** 2
                   for (f0, f1), j in zip(found, perm))
    best = min(itertools.permutations(range(len(markers)), len(found)), key=cost)
    return [markers[j] for j in best]


COORD = st.one_of(st.integers(-30, 300).map(float),
                  st.floats(-30, 300, allow_nan=False, allow_infinity=False))
OFFSET = st.one_of(st.integers(-40, 40).map(float),
                   st.floats(-40, 40, allow_nan=False, allow_infinity=False))


@settings(max_examples=300, deadline=None)
@given(found=st.lists(st.tuples(COORD, COORD), min_size=0, max_size=2),
       expect=st.tuples(st.tuples(OFFSET, OFFSET), st.tuples(OFFSET, OFFSET)),
       ref=st.tuples(st.integers(-10, 260), st.integers(-10, 390)),
       aspect=st.one_of(st.just(1.0), st.floats(0.25, 3.0)), same=st.booleans())
@example(found=[(10.0, 10.0), (10.0, 10.0)], expect=((0.0, 0.0), (0.0, 0.0)), ref=(0, 0),
         aspect=1.0, same=False)
@example(found=[(0.0, 2.0), (0.0, -2.0)], expect=((0.0, -2.0), (0.0, 2.0)), ref=(0, 0),
         aspect=0.5, same=False)
def test_assign_two_markers_is_the_best_permutation(found, expect, ref, aspect, same):
    """_assign's written-out two-marker case names as a search over all permutations does."""
    if same and len(found) == 2:
        found = [found[0], found[0]]                    # a tie: the order found is kept
    spec = SimpleNamespace(markers=("heel", "metatarsal"), expect=expect)
    got = _assign(spec, found, ref[0], ref[1], aspect)
    assert got == _brute_force(spec.markers, expect, found, ref[0], ref[1], aspect)


def test_assign_two_markers_examples():
    """Found in the wrong order they are swapped; a tie keeps the order found; no expect: order."""
    spec = SimpleNamespace(markers=("heel", "metatarsal"), expect=((0.0, -27.0), (14.0, 7.0)))
    assert _assign(spec, [(114.0, 107.0), (100.0, 73.0)], 100, 100, 0.5625) \
        == ["metatarsal", "heel"]
    assert _assign(spec, [(100.0, 73.0), (114.0, 107.0)], 100, 100, 0.5625) \
        == ["heel", "metatarsal"]
    assert _assign(spec, [(107.0, 90.0), (107.0, 90.0)], 100, 100, 1.0) == ["heel", "metatarsal"]
    assert _assign(SimpleNamespace(markers=("x", "y"), expect=None), [(5.0, 5.0), (1.0, 1.0)],
                   0, 0, 1.0) == ["x", "y"]
