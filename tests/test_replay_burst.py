"""The replay's short chain (a port reset per field, one burst call) against the reference chain."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fir.port import PlainPort
from fir.program import FieldBurst, FirProgram
from test_batch import NEEDS_COMPILED, plan_field, plans
from test_burst import BURST
from test_fast_path import GAIT6, MIXED, PIXEL_COSTS, SLOW_PIXELS, _fresh_port, _port_state, \
    random_field
from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.framestore import Framestore
from vme_sim.host import Host, HostPort
from vme_sim.replay import replay
from vme_sim.video import FIELD_COLS, FIELD_ROWS, field_start_ns

SHAPE = (FIELD_ROWS, FIELD_COLS)
REPLAYED = ("start_ns", "elapsed_ns", "probes", "reads", "torn_reads", "deadline_hit")


def _new_port_a_field(program):
    """The program as the replay called it before: a new port a field, no burst of its own."""
    return lambda port, info: program(port, info)


def _same_replays(got, ref):
    assert list(got.results) == list(ref.results)
    for name in REPLAYED:
        assert getattr(got, name).tolist() == getattr(ref, name).tolist(), name


@NEEDS_COMPILED
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.one_of(st.just(GAIT6), plans()), seed=st.integers(0, 10_000),
       costs=st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS,
                              CostTable.parse("probe=0.4")]),
       overrun=st.sampled_from(["abandon", "late"]),
       deadline=st.sampled_from(["policy", "race"]))
def test_short_chain_equals_a_new_port_a_field_and_the_verbs(plan, seed, costs, overrun,
                                                             deadline):
    """replay(batch=False) with the burst: the results, times and counts of a new port a field
    (snapshot and settle) and of the plain verbs, field by field."""
    fields = [plan_field(plan, seed + j) for j in range(5)]
    got = replay(fields, FirProgram(plan), costs, overrun, batch=False, deadline=deadline)
    ref = replay(fields, _new_port_a_field(FirProgram(plan)), costs, overrun, batch=False,
                 deadline=deadline)
    _same_replays(got, ref)
    plain = replay(fields, lambda port, info: FirProgram(plan)(PlainPort(port), info), costs,
                   overrun, batch=False, deadline=deadline)
    _same_replays(got, plain)


@NEEDS_COMPILED
@pytest.mark.parametrize("probe_ms", [0.1, 0.4])
def test_the_burst_is_taken_where_the_port_settles_and_refused_where_not(monkeypatch, probe_ms):
    """The burst is refused exactly on the fields the reference fails (a bus error, or with
    slow probes the deadline), which the verbs then do; it is taken on every other field."""
    calls = []
    real = HostPort.burst

    def spy(port, work):
        calls.append(real(port, work))
        return calls[-1]

    fields = [random_field(s) for s in range(8)]
    costs = CostTable.parse(f"probe={probe_ms}")
    ref = replay(fields, _new_port_a_field(FirProgram(GAIT6)), costs, batch=False)
    monkeypatch.setattr(HostPort, "burst", spy)
    got = replay(fields, FirProgram(GAIT6), costs, batch=False)
    _same_replays(got, ref)
    assert [not c for c in calls] == [r["failed"] is not None for r in ref.results]
    assert any(calls)
    if probe_ms > 0.1:
        assert ref.deadline_hit.any()


@NEEDS_COMPILED
def test_only_the_plan_strategy_of_firprogram_itself_has_a_burst():
    """Tracking and systematic keep state or scan otherwise; a subclass that runs the plan its
    own way (the 68000 interpreter's) is called, never burst."""
    assert isinstance(FirProgram(GAIT6).burst(SHAPE), FieldBurst)
    assert FirProgram(GAIT6, "tracking", points_per_field=35).burst(SHAPE) is None
    assert FirProgram(GAIT6, "systematic").burst(SHAPE) is None
    assert FirProgram(MIXED).burst(SHAPE) is None      # boundary checks, an arc, ...: the verbs

    class Own(FirProgram):
        def __call__(self, port, info=None):
            return {"centres": {}}

    assert Own(GAIT6).burst(SHAPE) is None


def _count_work(ops, counts, reads, seen):
    """A burst's work that records the pixels it was given and returns fixed counts."""
    def work(pixels):
        seen.append(pixels)
        return counts, reads
    work.ops = ops
    return work


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 50),
       times=st.sampled_from([(0.0, 20.0), (19.0, 25.0), (20.9, None), (40.0, None),
                              (0.0, 0.35), (0.0, 0.0), (16.0, 4.0)]),
       costs=st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS]),
       probes=st.integers(0, 300), pixels=st.integers(0, 400), centres=st.integers(0, 6),
       overrun=st.sampled_from(["abandon", "late"]), events=st.booleans())
def test_port_burst_is_snapshot_then_settle(seed, times, costs, probes, pixels, centres,
                                            overrun, events):
    """HostPort.burst accepts where snapshot() and settle() do, charging the same, and hands
    the work the snapshot's pixels; refused, nothing changes."""
    t0 = field_start_ns(1) + int(times[0] * 1e6)
    deadline = field_start_ns(2) if times[1] is None else t0 + int(times[1] * 1e6)
    ops = ("probe", "pixel", "centre")
    counts = [probes, pixels, centres, 99]          # items past the ops are not counts
    a = _fresh_port(seed, costs, overrun, t0, deadline, [] if events else None)
    b = _fresh_port(seed, costs, overrun, t0, deadline, [] if events else None)
    seen = []
    took = a.burst(_count_work(ops, counts, probes + pixels, seen))
    snap = b.snapshot()
    settled = snap is not None and b.settle(dict(zip(ops, counts)), probes + pixels)
    assert took == settled
    assert _port_state(a) == _port_state(b)
    if snap is not None:
        assert seen and seen[0].tobytes() == bytes(snap)
    else:
        assert not seen


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 50), before=st.integers(1, 4), probes=st.integers(0, 60),
       pixels=st.integers(0, 80), centres=st.integers(0, 3))
def test_port_burst_after_other_charges_adds_to_the_counts(seed, before, probes, pixels,
                                                           centres):
    """A burst on a port that has counted operations already adds its counts to them, as
    snapshot() and settle() do."""
    t0 = field_start_ns(1)
    ops = ("probe", "pixel", "centre")
    counts = [probes, pixels, centres]
    a = _fresh_port(seed, CostTable(), "late", t0, field_start_ns(2), None)
    b = _fresh_port(seed, CostTable(), "late", t0, field_start_ns(2), None)
    for p in (a, b):
        p.charge("probe", before)
        p.charge("centre")
    took = a.burst(_count_work(ops, counts, probes + pixels, []))
    snap = b.snapshot()
    assert took == (snap is not None and b.settle(dict(zip(ops, counts)), probes + pixels))
    assert _port_state(a) == _port_state(b)
    assert a.counts["probe"] == before + (probes if took else 0)


def test_a_reset_port_is_a_new_port():
    """After any work, reset gives the state a new port of the same host would have."""
    a = _fresh_port(3, PIXEL_COSTS, "abandon", field_start_ns(1), field_start_ns(2), None)
    host_clock = a._clock
    a.scan(np.arange(20), np.arange(20))
    a.run(5, 5, 0, 1, 30)
    a.reset(1, 1, 1, field_start_ns(3))
    assert (a.memory, a.parity, a.field, a.deadline_ns) == (1, 1, 1, field_start_ns(3))
    assert _port_state(a) == ({}, 0, 0, False, host_clock.now_ns)
    assert a.start_ns == host_clock.now_ns and a.elapsed_ns == 0 and a.race_lost is None


@pytest.mark.parametrize("args,name", [((2, 0, 0, 0), "memory"), ((0, True, 0, 0), "parity"),
                                       ((0, 0, 1.5, 0), "field"),
                                       ((0, 0, 0, "soon"), "deadline_ns")])
def test_reset_refuses_bad_arguments(args, name):
    """reset names the bad argument and repeats its value."""
    p = _fresh_port(0, CostTable(), "abandon", field_start_ns(1), field_start_ns(2), None)
    bad = args[("memory", "parity", "field", "deadline_ns").index(name)]
    with pytest.raises(ValueError, match=f"{name} must be .*{bad!r}"):
        p.reset(*args)


def _port_on(field, costs=CostTable()):
    """A port on ``field`` (stored as field 0) from the start of field 1, in mode "late"."""
    fs = Framestore()
    fs.write(0, field)
    return Host(fs, Clock(field_start_ns(1)), costs).port(0, 0, 0, field_start_ns(2), "late")


@NEEDS_COMPILED
@pytest.mark.parametrize("plan", [GAIT6, BURST])
def test_field_burst_result_is_the_program_output(plan):
    """FieldBurst.result after an accepted burst: the dict program(port, info) returns, with
    the same charges."""
    prog = FirProgram(plan)
    work = prog.burst(SHAPE)
    taken = 0
    for seed in range(12):
        f = random_field(seed)
        a, b = _port_on(f), _port_on(f)
        if a.burst(work):
            taken += 1
            assert work.result() == prog(b, None)
            assert _port_state(a) == _port_state(b)
    assert taken >= 5


@NEEDS_COMPILED
def test_the_rig_offers_each_field_as_one_burst_with_the_verbs_results():
    """Rig.run with the program's burst gives the records of the program called on every
    field (and of the plain verbs): times, counts, torn reads, errors and results, with
    dropped, held and bit-flipped fields, bus timeouts, every overrun mode and both
    deadlines; the burst is taken on some fields and refused on others."""
    from vme_sim.faults import Faults
    from vme_sim.rig import Rig
    from vme_sim.scene.gait import GaitScene

    calls = []
    real = HostPort.burst

    def spy(port, work):
        calls.append(real(port, work))
        return calls[-1]

    @settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(seed=st.integers(0, 10_000),
           costs=st.sampled_from([CostTable(), SLOW_PIXELS, CostTable.parse("probe=0.3")]),
           overrun=st.sampled_from(["abandon", "late", "skip"]),
           deadline=st.sampled_from(["policy", "race"]),
           faults=st.sampled_from([Faults(), Faults(dropout_rate=0.2, seed=3),
                                   Faults(dropout_rate=0.2, dropout_kind="black", seed=4),
                                   Faults(bitflip_rate=1e-3, bus_timeout_rate=2e-3, seed=5)]))
    def check(seed, costs, overrun, deadline, faults):
        def records(program):
            rig = Rig(GaitScene(seed=seed), costs=costs, overrun=overrun, deadline=deadline,
                      faults=faults)
            return [r.to_json() for r in rig.run(program, 12)]
        HostPort.burst = spy
        try:
            got = records(FirProgram(GAIT6))
        finally:
            HostPort.burst = real
        assert got == records(_new_port_a_field(FirProgram(GAIT6)))
        assert got == records(lambda port, info: FirProgram(GAIT6)(PlainPort(port), info))

    check()
    assert any(calls) and not all(calls), calls.count(True)
