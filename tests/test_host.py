"""The 68000 host port: exact charges, reads at virtual time, deadline, bus error, tearing."""

import numpy as np
import pytest

from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.errors import BusError, FieldDeadline
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.video import FIELD_COLS, FIELD_ROWS, field_start_ns


def stripes_field(k=0):
    """Field with white columns 100..109 on rows 50..59 and a white pixel at (200, 300)."""
    f = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    f[50:60, 100:110] = 255
    f[200, 300] = 255
    return f


def make_host(costs=None, fields=None):
    fs = Framestore()
    for k, f in enumerate(fields or [stripes_field(0), np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)]):
        fs.write(k, f)
    clock = Clock(field_start_ns(1))
    return Host(fs, clock, costs)


def port(host, overrun="abandon", field=0, deadline=None):
    return host.port(field % 2, field % 2, field, field_start_ns(field + 2) if deadline is None
                     else deadline, overrun)


def test_budget_comes_from_the_table():
    """200 probes and 5 probes a centre with the paper's table; 400 and 10 with faster probes."""
    assert make_host().budget_probes() == 200
    assert make_host().centre_cost_probes() == 5.0
    h = make_host(CostTable.parse("probe=0.05"))
    assert (h.budget_probes(), h.centre_cost_probes()) == (400, 10.0)


def test_scan_charges_each_point_up_to_the_hit():
    """A scan that hits at index 3 charges 4 probes = 0.4 ms."""
    h = make_host()
    p = port(h)
    rows = np.array([0, 10, 20, 55, 56])
    cols = np.array([0, 0, 0, 105, 105])
    assert p.scan(rows, cols) == 3
    assert p.counts["probe"] == 4 and p.reads == 4
    assert p.elapsed_ns == 400_000
    assert h.clock.now_ns == field_start_ns(1) + 400_000


def test_scan_miss_charges_every_point():
    """A scan with no white point returns -1 and charges all n points."""
    h = make_host()
    p = port(h)
    assert p.scan(np.arange(10), np.zeros(10, int)) == -1
    assert p.counts["probe"] == 10 and p.elapsed_ns == 1_000_000


def test_run_counts_white_pixels_and_charges_the_black_one():
    """From (55, 100) to the right: 9 white pixels then black; 10 pixels read."""
    h = make_host(CostTable.parse("pixel=0.01"))
    p = port(h)
    assert p.run(55, 100, 0, 1, 50) == 9
    assert p.counts["pixel"] == 10 and p.elapsed_ns == 10 * 10_000
    assert p.run(55, 109, 0, -1, 50) == 9
    assert p.run(55, 105, 1, 0, 50) == 4            # rows 56..59 white, 60 black
    assert p.run(55, 105, -1, 0, 50) == 5           # rows 54..50
    assert p.run(55, 105, 0, 1, 3) == 3             # limit reached: 3 pixels read
    assert p.counts["pixel"] == 10 + 10 + 5 + 6 + 3
    assert p.run(55, 105, 1, 1, 50) == 4            # diagonal


def test_run_agrees_with_the_array_port():
    """The host's run returns the same counts as fir.port.ArrayPort on the same field."""
    from fir.port import ArrayPort
    f = stripes_field()
    ap = ArrayPort(f)
    p = port(make_host())
    for args in [(55, 100, 0, 1, 50), (55, 109, 0, -1, 50), (52, 103, 1, 0, 50),
                 (58, 101, -1, 1, 50), (0, 0, 0, 1, 5), (57, 108, 1, -1, 2)]:
        assert p.run(*args) == ap.run(*args), args
    assert p.counts["pixel"] == ap.counts["pixel"]


def test_read_returns_every_point():
    """read gives a bool per point and charges op for each."""
    p = port(make_host())
    out = p.read(np.array([55, 0, 200]), np.array([101, 0, 300]), op="cog_pixel")
    assert out.tolist() == [True, False, True]
    assert p.counts["cog_pixel"] == 3 and p.elapsed_ns == 3 * 20_000


def test_charge_adds_count_times_cost():
    """charge('centre', 2) costs 1 ms; unknown operations are refused."""
    p = port(make_host())
    p.charge("centre", 2)
    p.charge("bounds_check", 5)
    assert p.elapsed_ns == 1_000_000 + 100_000
    assert p.counts == {"centre": 2, "bounds_check": 5}
    with pytest.raises(ValueError, match="'warp'"):
        p.charge("warp")
    with pytest.raises(ValueError, match="count"):
        p.charge("probe", -1)


def test_bus_error_after_charging_the_points_before():
    """A scan reaching row 256 raises BusError naming the address, after 3 probes."""
    p = port(make_host())
    rows = np.array([0, 1, 2, 256, 3])
    with pytest.raises(BusError, match=r"field \(256, 0\) is memory 0 line 512"):
        p.scan(rows, np.zeros(5, int))
    assert p.counts["probe"] == 3 and p.elapsed_ns == 300_000
    with pytest.raises(IndexError):
        p.run(255, 5, 1, 0, 10)
    assert p.counts["pixel"] == 0
    with pytest.raises(BusError, match="pixel -1"):
        p.read(np.array([5]), np.array([-1]))


def test_a_hit_before_the_edge_is_not_a_bus_error():
    """Points after the first white one are never read, even if outside."""
    p = port(make_host())
    assert p.scan(np.array([55, 999]), np.array([105, 0])) == 0


def test_abandon_stops_exactly_at_the_deadline():
    """A miss of 300 points: 200 fit in 20 ms, then FieldDeadline at the deadline."""
    h = make_host()
    p = port(h)
    with pytest.raises(FieldDeadline, match="deadline"):
        p.scan(np.zeros(300, int), np.zeros(300, int))
    assert p.counts["probe"] == 200
    assert h.clock.now_ns == field_start_ns(2)
    assert p.deadline_hit
    with pytest.raises(TimeoutError):
        p.charge("probe")
    assert p.counts["probe"] == 200


def test_abandon_charge_stops_partway():
    """charge('centre', 50) in a fresh field: 40 centres fit in 20 ms."""
    p = port(make_host())
    with pytest.raises(FieldDeadline):
        p.charge("centre", 50)
    assert p.counts["centre"] == 40 and p.elapsed_ns == 20_000_000


def test_late_mode_lets_time_run_on():
    """In mode 'late' a 300-point miss takes 30 ms and raises nothing."""
    h = make_host()
    p = port(h, overrun="late")
    assert p.scan(np.zeros(300, int), np.zeros(300, int)) == -1
    assert p.elapsed_ns == 30_000_000 and not p.deadline_hit


def test_late_reads_see_the_newer_field_and_count_torn_reads():
    """Reading memory 0 10 ms after field 2 began: rows 0..130 show field 2 (torn)."""
    old = np.full((FIELD_ROWS, FIELD_COLS), 255, np.uint8)
    new = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    h = make_host(fields=[old, old.copy(), new])
    p = port(h, overrun="late")
    p.charge("probe", 300)                              # 30 ms: now = field 2 start + 10 ms
    out = p.read(np.arange(FIELD_ROWS), np.full(FIELD_ROWS, 7))
    assert out[:131].tolist() == [False] * 131          # field 2: black
    assert out[131:].tolist() == [True] * 125           # still field 0: white
    assert p.torn_reads == 131


def test_scan_points_are_read_one_probe_apart():
    """A scan racing field 2's writing: point i is read at now + i x 0.1 ms."""
    old = np.full((FIELD_ROWS, FIELD_COLS), 255, np.uint8)
    new = np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8)
    h = make_host(fields=[new, new.copy(), old])
    p = port(h, overrun="late")
    p.charge("probe", 200)                              # now = field 2 start (40 ms)
    # row 3 of field 2 (white) is written at 40 ms + 29 lines = 41.856 ms: probe 19 or later
    rows = np.full(30, 3)
    assert p.scan(rows, np.zeros(30, int)) == 19
    assert p.torn_reads == 1


def test_port_protocol_matches_fir():
    """The host port satisfies fir.port.PixelPort structurally and has the field's shape."""
    from fir.port import PixelPort
    p = port(make_host())
    assert isinstance(p, PixelPort)
    assert p.shape == (256, 384)


def test_bad_port_arguments():
    """Bad memory, parity or overrun mode are refused naming the parameter."""
    h = make_host()
    with pytest.raises(ValueError, match="memory"):
        h.port(2, 0, 0, 0)
    with pytest.raises(ValueError, match="parity"):
        h.port(0, 3, 0, 0)
    with pytest.raises(ValueError, match="overrun"):
        h.port(0, 0, 0, 0, overrun="panic")
    with pytest.raises(TypeError, match="framestore"):
        Host("memory")


def _random_field(seed):
    rng = np.random.default_rng(seed)
    return np.where(rng.random((FIELD_ROWS, FIELD_COLS)) < 0.6, 255, 0).astype(np.uint8)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 3), row=st.integers(-3, 258), col=st.integers(-3, 386),
       drow=st.integers(-2, 2), dcol=st.integers(-3, 3), limit=st.integers(0, 40))
def test_run_matches_the_array_port_everywhere(seed, row, col, drow, dcol, limit):
    """On any field, from any start and step, run() counts and charges like ArrayPort."""
    from fir.port import ArrayPort
    f = _random_field(seed)
    ap = ArrayPort(f)
    p = port(make_host(fields=[f, f.copy()]), overrun="late")
    try:
        want = ap.run(row, col, drow, dcol, limit)
    except IndexError:
        want = "out"
    try:
        got = p.run(row, col, drow, dcol, limit)
    except BusError:
        got = "out"
    assert got == want
    assert p.counts["pixel"] == ap.counts["pixel"]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 3), pts=st.lists(st.tuples(st.integers(-2, 257), st.integers(-2, 385)),
                                            max_size=30))
def test_scan_matches_the_array_port_everywhere(seed, pts):
    """scan() finds the same first white point and charges the same probes as ArrayPort."""
    from fir.port import ArrayPort
    f = _random_field(seed)
    rows = np.array([r for r, _ in pts], dtype=np.intp)
    cols = np.array([c for _, c in pts], dtype=np.intp)
    ap = ArrayPort(f)
    p = port(make_host(fields=[f, f.copy()]), overrun="late")
    try:
        want = ap.scan(rows, cols)
    except IndexError:
        want = "out"
    try:
        got = p.scan(rows, cols)
    except BusError:
        got = "out"
    assert got == want
    assert p.counts["probe"] == ap.counts["probe"]
    assert p.elapsed_ns == 100_000 * ap.counts["probe"]
