"""The race deadline: an analysis stops at its first read of a row the next field has overwritten."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fir.port import PlainPort
from fir.program import FirProgram
from test_batch import NEEDS_COMPILED, _plain, plan_field, plans
from test_fast_path import GAIT6, MIXED, PIXEL_COSTS, SLOW_PIXELS, HideFast, Points, random_field
from vme_sim import Rig
from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.errors import FieldDeadline, RaceLost
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.m68k import available
from vme_sim.replay import replay
from vme_sim.scene.builtin import MovingMarkers
from vme_sim.video import (FIELD_COLS, FIELD_ROWS, FIRST_STORED_LINE, LINE_NS, field_start_ns,
                           row_written_ns)

TRACE = Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz"
needs_cpu = pytest.mark.skipif(not available(), reason="the optional 68000 core (machine68k) is "
                               "not installed: pip install '.[m68k]'")


def test_the_first_row_is_overwritten_1664_us_after_the_field_starts():
    """25 lines of blanking and the first stored line's own 64 us: 1.664 ms; a row 64 us more."""
    assert (FIRST_STORED_LINE + 1) * LINE_NS == 1_664_000
    for k in (0, 1, 7):
        assert row_written_ns(k + 2, 0) - field_start_ns(k + 2) == 1_664_000
        assert row_written_ns(k + 2, FIELD_ROWS - 1) - field_start_ns(k + 2) == 17_984_000
        assert row_written_ns(k + 2, 10) - row_written_ns(k + 2, 9) == LINE_NS


def _two_fields(old: int = 0, new: int = 255) -> Framestore:
    """Memory 0 holding field 0 (every pixel ``old``) and field 2 (``new``) arriving over it."""
    fs = Framestore()
    fs.write(0, np.full((FIELD_ROWS, FIELD_COLS), old, np.uint8))
    fs.write(1, np.zeros((FIELD_ROWS, FIELD_COLS), np.uint8))
    fs.write(2, np.full((FIELD_ROWS, FIELD_COLS), new, np.uint8))
    return fs


def _port(fs, t0, costs=None, overrun="abandon", deadline="race"):
    host = Host(fs, Clock(t0), costs, deadline=deadline)
    return host.port(0, 0, 0, field_start_ns(2), overrun)


VERBS = {
    "scan": lambda p, r, c, n: p.scan([r] * n, [c] * n),
    "scan_at": lambda p, r, c, n: p.scan_at(Points([0] * n, [0] * n), r, c),
    "read": lambda p, r, c, n: p.read([r] * n, [c] * n, "probe"),
    "run": lambda p, r, c, n: p.run(r, c - 1, 0, 1, n),
    "run2": lambda p, r, c, n: p.run2(r, c, True, 0, n),
}


@settings(max_examples=60, deadline=None)
@given(row=st.integers(0, FIELD_ROWS - 1), col=st.integers(1, FIELD_COLS - 40),
       verb=st.sampled_from(sorted(VERBS)), before=st.integers(0, 6), n=st.integers(1, 30),
       pixel=st.booleans())
def test_every_read_path_fails_exactly_at_the_first_overwritten_read(row, col, verb, before, n,
                                                                      pixel):
    """Reads of row r at t: read j (at t0 + j*cost) fails iff t0 + j*cost >= the row's overwrite
    time, so starting ``before`` reads ahead of it, exactly ``before`` reads are done."""
    costs = CostTable.parse("pixel=0.01,probe=0.01") if pixel else CostTable.parse("probe=0.01")
    op = "pixel" if verb in ("run", "run2") else "probe"
    c = costs.ns(op)
    boundary = row_written_ns(2, row)
    fs = _two_fields(old=255, new=0) if op == "pixel" else _two_fields(old=0, new=0)
    t0 = boundary - before * c if c else boundary - (1 if before else 0)
    p = _port(fs, t0, costs)
    done = before if c else (n if before else 0)
    if done >= n:
        VERBS[verb](p, row, col, n)
        assert p.race_lost is None and p.reads == n and p.torn_reads == 0
        return
    with pytest.raises(RaceLost) as err:
        VERBS[verb](p, row, col, n)
    lost = err.value
    assert (lost.read, lost.row, lost.t_ns, lost.shown) == (done + 1, row, t0 + done * c, 2)
    assert p.reads == done and p.now_ns == t0 + done * c and p.deadline_hit
    assert str(lost).startswith("race: read")


def test_one_ns_either_side_of_the_overwrite():
    """A read 1 ns before row r is overwritten sees field 0; at that ns it loses the race."""
    fs = _two_fields(old=255, new=0)
    for row in (0, 1, 100, FIELD_ROWS - 1):
        t = row_written_ns(2, row)
        p = _port(fs, t - 1)
        assert p.read([row], [5]).tolist() == [True]
        p = _port(fs, t)
        with pytest.raises(RaceLost):
            p.read([row], [5])
        # a row lower in the picture is still field 0 then; under policy the same read overruns
        if row < FIELD_ROWS - 1:
            assert _port(fs, t).read([row + 1], [5]).tolist() == [True]
        p = _port(fs, t, deadline="policy")
        with pytest.raises(FieldDeadline) as err:
            p.scan([row + 1 if row < FIELD_ROWS - 1 else row], [5])
        assert not isinstance(err.value, RaceLost)


def test_late_and_skip_are_the_policy_ports():
    """In modes late and skip the race deadline does not stop a port: reads count as torn."""
    fs = _two_fields(old=255, new=0)
    t = row_written_ns(2, 50)
    for overrun in ("late", "skip"):
        a, b = _port(fs, t, overrun=overrun), _port(fs, t, overrun=overrun, deadline="policy")
        assert a.scan([50, 50, 200], [3, 4, 5]) == b.scan([50, 50, 200], [3, 4, 5]) == 2
        assert (a.reads, a.torn_reads, a.now_ns) == (b.reads, b.torn_reads, b.now_ns) == (
            3, 2, t + 3 * CostTable().ns("probe"))


def test_host_refuses_an_unknown_deadline():
    """Host, Rig and replay name the parameter and repeat the value."""
    with pytest.raises(ValueError, match="deadline must be one of policy, race, got 'soon'"):
        Host(Framestore(), deadline="soon")
    with pytest.raises(ValueError, match="deadline.*'soon'"):
        Rig(MovingMarkers(), deadline="soon")
    with pytest.raises(ValueError, match="deadline.*'soon'"):
        replay([], FirProgram("gait6"), deadline="soon")


def _race_run(fields, plan, strategy_wrap, costs, t0):
    fs = Framestore()
    for k, f in enumerate(fields):
        fs.write(k, f)
    clock = Clock(t0)
    events = []
    port = Host(fs, clock, costs, deadline="race").port(0, 0, 0, field_start_ns(2), "abandon",
                                                        events)
    res = FirProgram(plan)(strategy_wrap(port), None)
    return res, (dict(sorted(port.counts.items())), port.reads, port.torn_reads,
                 port.deadline_hit, clock.now_ns), events


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), start_ms=st.sampled_from([0.0, 19.0, 21.0, 24.0, 30.0, 45.0]),
       plan=st.sampled_from([GAIT6, MIXED]),
       costs=st.sampled_from([CostTable(), PIXEL_COSTS, SLOW_PIXELS,
                              CostTable.parse("probe=0.3")]))
def test_fast_verbs_and_bursts_lose_the_race_where_the_plain_verbs_do(seed, start_ms, plan,
                                                                      costs):
    """Under the race deadline the compiled burst, the fast verbs and one-point reads agree:
    the same result (with the failing read), counts, clock and events."""
    fields = [random_field(seed + j) for j in range(4)]
    t0 = field_start_ns(1) + round(start_ms * 1e6)
    fast = _race_run(fields, plan, lambda p: p, costs, t0)
    hidden = _race_run(fields, plan, HideFast, costs, t0)
    ref = _race_run(fields, plan, PlainPort, costs, t0)
    assert fast[0] == hidden[0] == ref[0]
    assert fast[1] == hidden[1] == ref[1]
    assert fast[2] == hidden[2]


@NEEDS_COMPILED
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.one_of(st.just(GAIT6), plans()), seed=st.integers(0, 10_000),
       costs=st.sampled_from([CostTable(), SLOW_PIXELS, CostTable.parse("probe=0.3"),
                              CostTable.parse("probe=0.6")]),
       overrun=st.sampled_from(["abandon", "late"]))
def test_replay_batch_equals_the_verbs_under_the_race(plan, seed, costs, overrun):
    """replay(deadline="race") from the batch's counts: the verbs' results, times and counts."""
    fields = np.stack([plan_field(plan, seed + j) for j in range(6)])
    got = replay(fields, FirProgram(plan), costs, overrun, deadline="race")
    ref = replay(fields, _plain(FirProgram(plan)), costs, overrun, deadline="race")
    assert list(got.results) == list(ref.results)
    for name in ("start_ns", "elapsed_ns", "probes", "reads", "torn_reads", "deadline_hit"):
        assert getattr(got, name).tolist() == getattr(ref, name).tolist(), name


def test_replay_race_overwrites_stored_fields():
    """With the race, a replay's late analysis meets field k + 2: a slow plan loses it."""
    fields = np.stack([plan_field(GAIT6, j) for j in range(6)])
    slow = CostTable.parse("probe=0.6")
    race = replay(fields, FirProgram(GAIT6), slow, "abandon", deadline="race", batch=False)
    policy = replay(fields, FirProgram(GAIT6), slow, "abandon", batch=False)
    reasons = [str(r.get("failed") or "") for r in race.results]
    assert any(r.startswith("race") for r in reasons)
    assert all(str(r.get("failed") or "") in ("", "deadline") for r in policy.results)


def _trace_scene():
    from fir.cli.fir_options import load_trace_scene
    return load_trace_scene(TRACE)


def test_a_field_that_overruns_under_policy_finishes_under_the_race():
    """gait6 at 0.2 ms a probe: a field stopped at 20 ms under policy ends after 20 ms under the
    race, with every marker found, since its last matrices read rows low in the picture."""
    scene, costs = _trace_scene(), CostTable.parse("probe=0.2")
    policy = list(Rig(scene, costs=costs).run(FirProgram("gait6"), 12))
    race = list(Rig(scene, costs=costs, deadline="race").run(FirProgram("gait6"), 12))
    stopped = [a.field for a in policy if a.result.get("failed") == "deadline"]
    assert stopped, "the case needs a field the policy stops"
    k = stopped[0]
    b = race[k]
    assert b.result.get("failed") is None and not b.overrun and b.torn_reads == 0
    assert b.analysis_end_ns > b.deadline_ns
    assert all(v is not None for v in b.result["centres"].values())
    # until then both runs are the same, field for field
    assert [a.to_json() for a in policy[:k]] == [b.to_json() for b in race[:k]]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), probe_ms=st.sampled_from([0.1, 0.2, 0.3, 0.6, 1.0]),
       rows=st.lists(st.integers(0, FIELD_ROWS - 1), min_size=1, max_size=6))
def test_the_race_never_ends_a_field_before_the_policy_does(seed, probe_ms, rows):
    """From the same start, a read before field k+2 starts + 1.664 ms never loses the race: a
    field the policy lets finish ends the same under the race; a lost race is later than that."""
    fields = [random_field(seed + j) for j in range(3)]
    costs = CostTable.parse(f"probe={probe_ms}")
    rng = np.random.default_rng(seed)
    pts = [(np.repeat(rows, 40), rng.integers(0, FIELD_COLS, 40 * len(rows)))]
    out = {}
    for deadline in ("policy", "race"):
        fs = Framestore()
        for k, f in enumerate(fields):
            fs.write(k, f)
        port = Host(fs, Clock(field_start_ns(1)), costs, deadline=deadline).port(
            0, 0, 0, field_start_ns(2), "abandon")
        try:
            got = [port.scan(*p) for p in pts * 20]
        except FieldDeadline as exc:
            got = exc
        out[deadline] = (got, port.reads, port.now_ns, port.counts.get("probe", 0))
    (pol, pol_reads, _, _), (race, race_reads, _, _) = out["policy"], out["race"]
    if not isinstance(pol, Exception):
        assert out["policy"] == out["race"]
    else:
        assert race_reads >= pol_reads
        if isinstance(race, RaceLost):
            assert race.t_ns >= field_start_ns(2) + 1_664_000
            assert race.t_ns >= row_written_ns(2, race.row)


@needs_cpu
def test_a_68000_routine_sees_the_row_change_at_the_cycle_of_its_read():
    """A chord run started just before its row is overwritten reads field 0's white pixels
    before the boundary and field 2's black one after it; the count moves with the start."""
    from vme_sim.m68k.timing import CpuTiming

    row = 120
    boundary = row_written_ns(2, row)
    counts = []
    for lead_ns in range(0, 60_000, 2_500):
        fs = _two_fields(old=255, new=0)
        host = Host(fs, Clock(boundary - lead_ns), timing=CpuTiming(mhz=8.0))
        port = host.port(0, 0, 0, field_start_ns(2), "late")
        got = port.run(row, 10, 0, 1, 300)
        counts.append(got)
        if got < 300:          # it stopped at field 2's black pixel, the one torn read
            assert port.torn_reads == 1 and port.reads == got + 1
        else:
            assert port.torn_reads == 0
    assert counts[0] == 0 and counts == sorted(counts) and 0 < counts[5] < 300
    # the 68000's 48 cycles a pixel (6 us at 8 MHz): 2.5 us more lead, at most one more read
    assert all(0 <= b - a <= 1 for a, b in zip(counts, counts[1:]))


@needs_cpu
def test_a_68000_routine_loses_the_race_at_the_exact_read():
    """With the race deadline the 68000 stops at the read of the overwritten row: the reads
    before it are those the late port counted white, and the clock is at the boundary or just
    after (within one pixel's 48 cycles)."""
    from vme_sim.m68k.timing import CpuTiming

    row = 200
    boundary = row_written_ns(2, row)
    for lead_ns in (0, 7_000, 30_000, 100_000):
        fs = _two_fields(old=255, new=0)
        late = Host(fs, Clock(boundary - lead_ns), timing=CpuTiming()).port(
            0, 0, 0, field_start_ns(2), "late")
        white = late.run(row, 10, 0, 1, 300)
        fs = _two_fields(old=255, new=0)
        port = Host(fs, Clock(boundary - lead_ns), timing=CpuTiming(),
                    deadline="race").port(0, 0, 0, field_start_ns(2), "abandon")
        with pytest.raises(RaceLost) as err:
            port.run(row, 10, 0, 1, 300)
        lost = err.value
        assert lost.read == white + 1 and port.reads == white
        assert lost.row == row and lost.col == 11 + white
        assert boundary <= lost.t_ns < boundary + 48 * 125 + 1 and port.now_ns == lost.t_ns
        # the cycles and instructions charged are those up to the reading instruction
        assert lost.t_ns == port.start_ns + port.cycles * 125 and port.instructions > 0


@needs_cpu
def test_68000_timing_under_the_race_finds_the_policy_centres_where_both_finish():
    """On the committed trace at 8 MHz nothing is late: both deadlines give the same records."""
    from vme_sim.m68k.timing import CpuTiming

    scene = _trace_scene()
    a = [r.to_json() for r in Rig(scene, timing=CpuTiming()).run(FirProgram("gait6"), 10)]
    b = [r.to_json() for r in Rig(scene, timing=CpuTiming(), deadline="race")
         .run(FirProgram("gait6"), 10)]
    assert a == b


def test_run_deadline_race_on_the_command_line(capsys):
    """fir-rig run --deadline race: the summary names the deadline and counts race failures."""
    from fir.cli.main import main

    argv = ["run", "--trace", str(TRACE), "--plan", "gait6", "--seconds", "0.4", "--cost",
            "probe=0.3", "--json"]
    assert main(argv) == 0
    policy = json.loads(capsys.readouterr().out)
    assert main(argv + ["--deadline", "race"]) == 0
    race = json.loads(capsys.readouterr().out)
    assert (policy["deadline"], race["deadline"]) == ("policy", "race")
    assert policy["failed_fields_by_reason"].get("deadline", 0) > 0
    assert race["failed_fields_by_reason"].get("deadline", 0) == 0
    assert set(race["failed_fields_by_reason"]) <= {"race", "marker missed", "marker wrong",
                                                    "marker hidden"}
    assert race["failed_fields_count"] < policy["failed_fields_count"]
    for f in race["failed_fields"]:
        if f["reason"] == "race":
            assert f["detail"].startswith("race: read")


@needs_cpu
def test_a_68000_read_one_ns_before_its_row_is_overwritten_wins_the_race():
    """The run routine's first read is made when its ``tst.b`` starts (the cycles before it, from
    a stepped trace, at 125 ns a cycle): 1 ns before the row's overwrite it reads field 0, at the
    overwrite it loses the race at read 1."""
    from vme_sim.m68k.bus import FRAMESTORE
    from vme_sim.m68k.cpu import M68000
    from vme_sim.m68k.listing import disassemble
    from vme_sim.m68k.programs import fir_program
    from vme_sim.m68k.timing import CpuTiming

    prog = fir_program()
    tst = [off for off, _, text in disassemble(prog) if off >= prog.entry("run")
           and text.startswith("tst.b")][0]
    steps = M68000(prog).call("run", {"A2": FRAMESTORE[0].base, "D5": 1, "D6": 1},
                              trace=True).steps
    before = 0
    for off, cyc in steps:
        if off == tst:
            break
        before += cyc
    row = 77
    boundary = row_written_ns(2, row)
    for first_read, lost_at in ((boundary - 1, 2), (boundary, 1)):
        t0 = first_read - before * 125
        port = Host(_two_fields(old=255, new=0), Clock(t0), timing=CpuTiming(),
                    deadline="race").port(0, 0, 0, field_start_ns(2), "abandon")
        with pytest.raises(RaceLost) as err:
            port.run(row, 10, 0, 1, 300)
        assert err.value.read == lost_at and port.reads == lost_at - 1
        if lost_at == 1:
            assert err.value.t_ns == boundary and port.now_ns == boundary


@pytest.mark.parametrize("overrun,probe_ms", [("abandon", 0.3), ("abandon", 0.6), ("late", 0.3)])
def test_rig_records_under_the_race_are_those_of_the_plain_verbs(overrun, probe_ms):
    """Whole rig runs under the race: the compiled path's records (times, counts, torn reads,
    results and the failing reads) equal those of one-point reads."""
    from vme_sim.scene.gait import GaitScene

    costs = CostTable.parse(f"probe={probe_ms}")
    ref_prog = FirProgram("gait6")
    fast = [r.to_json() for r in Rig(GaitScene(seed=2), costs=costs, overrun=overrun,
                                     deadline="race").run(FirProgram("gait6"), 14)]
    ref = [r.to_json() for r in Rig(GaitScene(seed=2), costs=costs, overrun=overrun,
                                    deadline="race")
           .run(lambda port, info: ref_prog(PlainPort(port), info), 14)]
    assert fast == ref
    if overrun == "abandon":
        assert any(str(r["result"].get("failed", "")).startswith("race") for r in fast)
    else:
        assert sum(r["torn_reads"] for r in fast) > 0 and all(r["overrun"] == (r["torn_reads"] > 0)
                                                             for r in fast)
