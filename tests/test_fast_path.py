"""The fast port verbs (scan_at, run2) read, charge and find exactly what the plain verbs do."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fir.lattice import FIELD_ASPECT
from fir.plan import load_plan, parse_plan
from fir.port import ArrayPort, PlainPort, fast_verbs
from fir.program import FirProgram
from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.errors import BusError, FieldDeadline
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.rig import Rig
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_COLS, FIELD_ROWS, field_start_ns

D_R = 10.24
GAIT = GaitScene(seed=0)
PIXEL_COSTS = CostTable.parse("pixel=0.002")       # runs that take time: reads spread over time
SLOW_PIXELS = CostTable.parse("pixel=0.03")        # runs long enough to meet a deadline
MIXED = parse_plan({
    "name": "mixed", "marker_diameter": D_R,
    "matrix": [
        {"marker": "a", "shape": "rectangle", "height": 40, "width": 120, "anchor": "fixed",
         "offset": [8, 60], "bounds_check": True},
        {"marker": "h", "shape": "triangle", "length": 60, "angle": 60, "anchor": "a",
         "offset": [4, 0], "helper": True},
        {"markers": ["b", "c"], "shape": "rectangle", "height": 50, "width": 110,
         "anchor": "h", "offset": [30, 0], "expect": [[0, -30], [0, 30]],
         "exclude": ["a"], "exclusion_radius": 1.3, "diameter_check": 0.5},
        {"marker": "d", "shape": "arc", "inner_radius": 20, "outer_radius": 40,
         "start_angle": -40, "end_angle": 40, "anchor": "b", "offset": [0, 0]},
        {"marker": "e", "shape": "rectangle", "height": 30, "width": 60, "anchor": "c",
         "offset": [40, 0], "centre": "cog"},
        {"marker": "g", "shape": "rectangle", "height": 24, "width": 60, "anchor": "fixed",
         "offset": [246, 368], "bounds_check": True},
        {"marker": "f", "shape": "rectangle", "height": 24, "width": 60, "anchor": "fixed",
         "offset": [240, 360]},
    ]}, "mixed.toml")
GAIT6 = load_plan("gait6")


# -- random fields --------------------------------------------------------------------------

def _blob(img, r, c, d_r, length_d=1.0, angle_deg=0.0):
    """Draw a marker (a disc, or a streak ``length_d`` diameters long) into ``img`` (clipped)."""
    half = (length_d - 1) * d_r / 2
    reach_r = half + d_r / 2 + 1
    reach_c = (half + d_r / 2) * FIELD_ASPECT + 1
    r0, r1 = max(int(r - reach_r), 0), min(int(r + reach_r) + 1, img.shape[0])
    c0, c1 = max(int(c - reach_c), 0), min(int(c + reach_c) + 1, img.shape[1])
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.mgrid[r0:r1, c0:c1].astype(float)
    y, x = rr - r, (cc - c) / FIELD_ASPECT
    ux, uy = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    t = np.clip(x * ux + y * uy, -half, half)
    img[r0:r1, c0:c1][np.hypot(x - t * ux, y - t * uy) <= d_r / 2] = 255


def random_field(seed: int) -> np.ndarray:
    """Markers near gait6's and the mixed plan's places (discs or streaks), reflections,
    markers touching the edges, and noise."""
    rng = np.random.default_rng(seed)
    img = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    # the mixed plan's chain: a at the top edge, h below it, b and c beside each other, d on
    # b's arc, e below c, f in the bottom right corner
    a = (rng.uniform(-2, 20), rng.uniform(20, 100))
    h = (a[0] + rng.uniform(10, 50), a[1] + rng.uniform(-15, 15))
    b = (h[0] + 34 + rng.uniform(-8, 8), h[1] + rng.uniform(-45, -15))
    c = (h[0] + 34 + rng.uniform(-8, 8), h[1] + rng.uniform(15, 45))
    th = math.radians(rng.uniform(-40, 40))
    d = (b[0] + 30 * math.cos(th), b[1] + 30 * math.sin(th) * FIELD_ASPECT)
    e = (c[0] + 40 + rng.uniform(-6, 6), c[1] + rng.uniform(-20, 20))
    f = (rng.uniform(238, 258), rng.uniform(360, 387))
    for p in (a, h, b, c, d, e, f):
        if rng.random() < 0.85:
            _blob(img, p[0], p[1], D_R * rng.uniform(0.4, 1.2),
                  rng.uniform(1, 3) if rng.random() < 0.3 else 1.0, rng.uniform(0, 180))
    k = int(rng.integers(0, 2000))
    b = GAIT.markers(np.array([k * 20_000_000], dtype=np.int64))
    for r, c in zip(((b.row[0] - (k & 1)) / 2).tolist(), b.col[0].tolist()):
        if rng.random() < 0.08:
            continue                                   # a hidden marker
        d = D_R * rng.uniform(0.6, 1.3)
        streak = rng.uniform(1, 3.5) if rng.random() < 0.4 else 1.0
        _blob(img, r + rng.normal(0, 3), c + rng.normal(0, 4), d, streak, rng.uniform(0, 180))
    for _ in range(int(rng.integers(0, 6))):           # reflections, smaller than a marker
        _blob(img, rng.uniform(0, FIELD_ROWS), rng.uniform(0, FIELD_COLS), rng.uniform(1, 5))
    for _ in range(int(rng.integers(0, 3))):           # markers touching an edge
        r = float(rng.choice([rng.uniform(-3, 4), rng.uniform(FIELD_ROWS - 4, FIELD_ROWS + 3),
                              rng.uniform(0, FIELD_ROWS)]))
        c = float(rng.choice([rng.uniform(-3, 5), rng.uniform(FIELD_COLS - 5, FIELD_COLS + 3)]))
        _blob(img, r, c, D_R, rng.uniform(1, 2), rng.uniform(0, 180))
    noise = rng.random(img.shape) < rng.uniform(0, 0.004)
    img[noise] = 255
    return img


class HideFast:
    """Forwards the plain verbs only (whole calls): FIR's plain path on the same port."""

    def __init__(self, port):
        self._port = port
        self.shape = port.shape

    counts = property(lambda self: self._port.counts)
    reads = property(lambda self: self._port.reads)

    def scan(self, rows, cols, op="probe"):
        return self._port.scan(rows, cols, op)

    def run(self, row, col, drow, dcol, limit):
        return self._port.run(row, col, drow, dcol, limit)

    def read(self, rows, cols, op="pixel"):
        return self._port.read(rows, cols, op)

    def charge(self, op, count=1):
        self._port.charge(op, count)


def _program(plan, strategy):
    if strategy == "tracking":
        return FirProgram(plan, "tracking", points_per_field=35)
    return FirProgram(plan, strategy)


def host_run(fields, plan, strategy, wrap, costs, overrun, t0, deadline):
    """Analyse field 0 (memory 0) from ``t0``; fields 0..3 stored, field 2 tearing it."""
    fs = Framestore()
    for k, f in enumerate(fields):
        fs.write(k, f)
    clock = Clock(t0)
    events = []
    port = Host(fs, clock, costs).port(0, 0, 0, deadline, overrun, events)
    res = _program(plan, strategy)(wrap(port), None)
    state = (dict(sorted(port.counts.items())), port.reads, port.torn_reads, port.deadline_hit,
             clock.now_ns, port.elapsed_ns)
    return res, state, events


SCENARIOS = st.sampled_from([
    # (overrun, start after field 1 starts (ms), analysis time before the deadline (ms))
    ("late", 0.0, None), ("late", 12.0, None), ("late", 19.5, None), ("late", 24.0, None),
    ("late", 40.0, None),        # field 2 is all there: every read is torn
    ("abandon", 0.0, 20.0), ("abandon", 0.0, 3.0), ("abandon", 0.0, 7.3), ("abandon", 15.0, 6.0),
])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), scenario=SCENARIOS, plan=st.sampled_from([GAIT6, MIXED]),
       strategy=st.sampled_from(["plan", "plan", "tracking"]),
       costs=st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS]))
def test_host_fast_path_equals_plain_path(seed, scenario, plan, strategy, costs):
    """On the host, in tearing and deadline situations, fast and plain paths agree exactly."""
    overrun, start_ms, budget_ms = scenario
    fields = [random_field(seed + j) for j in range(4)]
    t0 = field_start_ns(1) + round(start_ms * 1e6)
    deadline = field_start_ns(2) if budget_ms is None else t0 + round(budget_ms * 1e6)
    fast, fast_state, fast_events = host_run(fields, plan, strategy, lambda p: p, costs, overrun,
                                             t0, deadline)
    plain, plain_state, plain_events = host_run(fields, plan, strategy, HideFast, costs, overrun,
                                                t0, deadline)
    ref, ref_state, _ = host_run(fields, plan, strategy, PlainPort, costs, overrun, t0, deadline)
    assert fast == plain == ref
    assert fast_state == plain_state == ref_state
    assert fast_events == plain_events


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), plan=st.sampled_from([GAIT6, MIXED]),
       strategy=st.sampled_from(["plan", "systematic", "tracking"]))
def test_array_port_fast_path_equals_plain_path(seed, plan, strategy):
    """On a plain field, ArrayPort's fast verbs give the results and counts of one-pixel reads."""
    img = random_field(seed)
    for image in (img, img.astype(bool), _read_only(img), _read_only(img)[::-1][::-1]):
        fast_port, ref_port = ArrayPort(image), PlainPort(ArrayPort(image))
        fast = _program(plan, strategy)(fast_port, None)
        ref = _program(plan, strategy)(ref_port, None)
        assert fast == ref
        assert fast_port.counts == ref_port.counts and fast_port.reads == ref_port.reads


def _read_only(a):
    a = a.copy()
    a.setflags(write=False)
    return a


@pytest.mark.parametrize("overrun,probe_ms", [("late", 0.3), ("abandon", 0.3), ("skip", 0.3),
                                              ("abandon", 0.1)])
def test_rig_records_fast_equal_plain(overrun, probe_ms):
    """Whole rig runs give the same field records (times, counts, torn reads, results)."""
    costs = CostTable.parse(f"probe={probe_ms}")
    prog_fast, prog_ref = FirProgram("gait6"), FirProgram("gait6")
    fast = [r.to_json() for r in Rig(GaitScene(seed=2), costs=costs, overrun=overrun)
            .run(prog_fast, 14)]
    ref = [r.to_json() for r in Rig(GaitScene(seed=2), costs=costs, overrun=overrun)
           .run(lambda port, info: prog_ref(PlainPort(port), info), 14)]
    assert fast == ref
    if overrun == "late":
        assert sum(r["torn_reads"] for r in fast) > 0      # the case is a tearing one


# -- the verbs one by one ---------------------------------------------------------------------

class Points:
    """A fixed point set with read-only offsets, as a SearchMatrix has."""

    def __init__(self, rows, cols):
        self.rows = np.asarray(rows, dtype=np.int64)
        self.cols = np.asarray(cols, dtype=np.int64)
        self.rows.setflags(write=False)
        self.cols.setflags(write=False)


def _outcome(fn):
    try:
        return fn()
    except (BusError, FieldDeadline) as exc:
        return (type(exc).__name__, str(exc))


DENSITIES = (0.03, 0.3, 0.7, 0.97)
"""White fractions of the random fields of the verb tests (by seed)."""


def _fresh_port(seed, costs, overrun, t0, deadline, events):
    white = DENSITIES[seed % len(DENSITIES)]
    fields = [np.where(np.random.default_rng(seed + j).random((FIELD_ROWS, FIELD_COLS)) < white,
                       255, 0).astype(np.uint8) for j in range(3)]
    fs = Framestore()
    for k, f in enumerate(fields):
        fs.write(k, f)
    return Host(fs, Clock(t0), costs).port(0, 0, 0, deadline, overrun, events)


def _port_state(p):
    return dict(p.counts), p.reads, p.torn_reads, p.deadline_hit, p.now_ns


TIMES = st.sampled_from([(0.0, 20.0), (19.0, 25.0), (20.9, None), (40.0, None), (0.0, 0.35),
                         (0.0, 0.0)])
VERB_COSTS = st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS])
EDGE_ROW = st.one_of(st.integers(-3, 8), st.integers(FIELD_ROWS - 9, FIELD_ROWS + 2),
                     st.integers(0, FIELD_ROWS - 1))
EDGE_COL = st.one_of(st.integers(-3, 9), st.integers(FIELD_COLS - 10, FIELD_COLS + 2),
                     st.integers(0, FIELD_COLS - 1))


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 50), times=TIMES, costs=VERB_COSTS,
       pts=st.lists(st.tuples(st.integers(-6, 6), st.integers(-8, 8)), max_size=25),
       ref=st.tuples(EDGE_ROW, EDGE_COL), start=st.integers(0, 30))
def test_host_scan_at_is_scan_of_the_placed_points(seed, times, costs, pts, ref, start):
    """scan_at is scan of the placed points from ``start`` on, charge for charge."""
    t0 = field_start_ns(1) + round(times[0] * 1e6)
    deadline = field_start_ns(2) if times[1] is None else field_start_ns(1) + round(times[1] * 1e6)
    overrun = "late" if times[1] is None else "abandon"
    points = Points([r for r, _ in pts], [c for _, c in pts])
    ev_a, ev_b = [], []
    a = _fresh_port(seed, costs, overrun, t0, deadline, ev_a)
    b = _fresh_port(seed, costs, overrun, t0, deadline, ev_b)
    got = _outcome(lambda: a.scan_at(points, ref[0], ref[1], start))

    def plain():
        i = b.scan(points.rows[start:] + ref[0], points.cols[start:] + ref[1])
        return i + start if i >= 0 else -1
    assert got == _outcome(plain)
    assert _port_state(a) == _port_state(b) and ev_a == ev_b


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 50), times=TIMES, costs=VERB_COSTS, row=EDGE_ROW, col=EDGE_COL,
       horizontal=st.booleans(), lim=st.tuples(st.integers(0, 30), st.integers(0, 30)))
def test_host_run2_is_two_runs(seed, times, costs, row, col, horizontal, lim):
    """run2 is the run to the negative side then the run to the positive side, charge for charge."""
    t0 = field_start_ns(1) + round(times[0] * 1e6)
    deadline = field_start_ns(2) if times[1] is None else field_start_ns(1) + round(times[1] * 1e6)
    overrun = "late" if times[1] is None else "abandon"
    ev_a, ev_b = [], []
    a = _fresh_port(seed, costs, overrun, t0, deadline, ev_a)
    b = _fresh_port(seed, costs, overrun, t0, deadline, ev_b)
    step = (0, 1) if horizontal else (1, 0)
    got = _outcome(lambda: a.run2(row, col, horizontal, *lim))
    want = _outcome(lambda: (b.run(row, col, -step[0], -step[1], lim[0]),
                             b.run(row, col, step[0], step[1], lim[1])))
    assert got == want
    assert _port_state(a) == _port_state(b) and ev_a == ev_b


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 50), shape=st.tuples(st.integers(1, 40), st.integers(1, 40)),
       row=st.integers(-2, 42), col=st.integers(-2, 42), horizontal=st.booleans(),
       lim=st.tuples(st.integers(0, 30), st.integers(0, 30)),
       pts=st.lists(st.tuples(st.integers(-6, 6), st.integers(-8, 8)), max_size=25),
       start=st.integers(0, 30), read_only=st.booleans())
def test_array_port_verbs_are_the_plain_ones(seed, shape, row, col, horizontal, lim, pts, start,
                                             read_only):
    """ArrayPort's scan_at and run2 equal scan and two runs, also off the picture."""
    img = (np.random.default_rng(seed).random(shape) < DENSITIES[seed % 4]).astype(np.uint8)
    if read_only:
        img.setflags(write=False)
    a, b = ArrayPort(img), ArrayPort(img)
    step = (0, 1) if horizontal else (1, 0)

    def outcome(fn):
        try:
            return fn()
        except IndexError as exc:
            return str(exc)
    got = outcome(lambda: a.run2(row, col, horizontal, *lim))
    want = outcome(lambda: (b.run(row, col, -step[0], -step[1], lim[0]),
                            b.run(row, col, step[0], step[1], lim[1])))
    assert got == want and a.counts == b.counts and a.reads == b.reads
    points = Points([r for r, _ in pts], [c for _, c in pts])

    def plain():
        i = b.scan(points.rows[start:] + row, points.cols[start:] + col)
        return i + start if i >= 0 else -1
    assert outcome(lambda: a.scan_at(points, row, col, start)) == outcome(plain)
    assert a.counts == b.counts and a.reads == b.reads


def test_fast_verbs_only_from_a_port_class_that_defines_all_verbs():
    """Proxies, subclasses overriding scan/run and patched instances are read with plain verbs."""
    from fir.render import RecordingPort

    img = np.zeros((20, 20), np.uint8)
    assert fast_verbs(ArrayPort(img)) is not None
    assert fast_verbs(_fresh_port(0, CostTable(), "late", field_start_ns(1),
                                  field_start_ns(2), None)) is not None
    assert fast_verbs(RecordingPort(ArrayPort(img))) is None
    assert fast_verbs(PlainPort(ArrayPort(img))) is None

    class Slow(ArrayPort):
        def scan(self, rows, cols, op="probe"):
            return super().scan(rows, cols, op)
    assert fast_verbs(Slow(img)) is None
    p = ArrayPort(img)
    p.run = lambda *a: 0
    assert fast_verbs(p) is None


def test_recorded_runs_are_the_same_on_a_recording_proxy():
    """A proxy that records runs sees all six runs of every centre (the plain verbs)."""
    from fir.render import RecordingPort

    img = random_field(5)
    rec = RecordingPort(ArrayPort(img))
    res = FirProgram(GAIT6)(rec, None)
    assert len(rec.runs) == 6 * rec.counts["centre"]
    assert res == FirProgram(GAIT6)(ArrayPort(img), None)


def test_bad_fast_verb_arguments():
    """Negative limits or start are refused naming the value."""
    p = _fresh_port(0, CostTable(), "late", field_start_ns(1), field_start_ns(2), None)
    a = ArrayPort(np.zeros((5, 5), np.uint8))
    pts = Points([0], [0])
    for port in (p, a):
        with pytest.raises(ValueError, match="limit"):
            port.run2(2, 2, True, -1, 3)
        with pytest.raises(ValueError, match="start"):
            port.scan_at(pts, 2, 2, -1)


def _flat_host(value, costs=CostTable()):
    f = np.full((FIELD_ROWS, FIELD_COLS), value, np.uint8)
    fs = Framestore()
    fs.write(0, f)
    return Host(fs, Clock(field_start_ns(1)), costs).port(0, 0, 0, field_start_ns(2), "late")


@pytest.mark.parametrize("make", ["host", "array"])
def test_verbs_at_the_edges_exactly(make):
    """Runs and scans that end on the last pixel or one past it: run2 and scan_at agree."""
    def new(value):
        if make == "host":
            return _flat_host(value)
        return ArrayPort(np.full((FIELD_ROWS, FIELD_COLS), value, np.uint8))

    def outcome(fn):
        try:
            return fn()
        except IndexError as exc:
            return type(exc).__name__, str(exc)
    mid_r, mid_c = FIELD_ROWS // 2, FIELD_COLS // 2
    for horizontal, size in ((True, FIELD_COLS), (False, FIELD_ROWS)):
        for x in (0, 1, 2, size - 3, size - 2, size - 1):
            row, col = (mid_r, x) if horizontal else (x, mid_c)
            for d_neg in (-1, 0, 1):
                for d_pos in (-1, 0, 1):
                    lim = (max(x + d_neg, 0), max(size - 1 - x + d_pos, 0))
                    a, b = new(255), new(255)
                    step = (0, 1) if horizontal else (1, 0)
                    got = outcome(lambda: a.run2(row, col, horizontal, *lim))
                    want = outcome(lambda: (b.run(row, col, -step[0], -step[1], lim[0]),
                                            b.run(row, col, step[0], step[1], lim[1])))
                    assert got == want and a.counts == b.counts, (row, col, horizontal, lim)
    block = Points([0, 0, 0, 1, 1, 1, 2, 2, 2], [0, 1, 2, 0, 1, 2, 0, 1, 2])
    for ref_row in (-1, 0, 1, FIELD_ROWS - 4, FIELD_ROWS - 3, FIELD_ROWS - 2):
        for ref_col in (-1, 0, 1, FIELD_COLS - 4, FIELD_COLS - 3, FIELD_COLS - 2):
            a, b = new(0), new(0)
            got = outcome(lambda: a.scan_at(block, ref_row, ref_col))
            want = outcome(lambda: b.scan(block.rows + ref_row, block.cols + ref_col))
            assert got == want and a.counts == b.counts, (ref_row, ref_col)
