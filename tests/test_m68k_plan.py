"""The 68000 plan interpreter: a whole field as 68000 code, the field interrupt, the Digimax's
registers following the video, and its centres against the cost table's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vme_sim.m68k import available

needs_cpu = pytest.mark.skipif(not available(), reason="the optional 68000 core (machine68k) is "
                               "not installed: pip install '.[m68k]'")
TRACE = Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz"


@settings(max_examples=60, deadline=None)
@given(rr=st.floats(0.6, 40.0), rc=st.floats(0.6, 40.0), dr2=st.integers(0, 90),
       dc2=st.integers(0, 90), sr=st.booleans(), sc=st.booleans())
def test_exclusion_table_holds_exactly_the_points_fir_excludes(rr, rc, dr2, dc2, sr, sc):
    """|2 dr| <= R and |2 dc| <= W[|2 dr|] is FIR's float ellipse test, point for point."""
    from fir.cpu_plan import exclusion_widths

    w = exclusion_widths(rr, rc)
    ar, ac = 100.5, 200.0                     # a centre in whole half lines and pixels
    r = ar + (dr2 if sr else -dr2) / 2
    c = ac + (dc2 if sc else -dc2) / 2
    fir_inside = ((r - ar) / rr) ** 2 + ((c - ac) / rc) ** 2 <= 1.0
    assert fir_inside == (dr2 < len(w) and dc2 <= w[dr2])


def test_reference_codes_place_matrices_as_fir_does():
    """(2 * centre + q) >> 1 is floor(centre + offset + 0.5) for the offsets a plan gives."""
    from fir.cpu_plan import reference_code

    assert reference_code(0.0) == 1 and reference_code(-3.0) == -5
    assert reference_code(0.25) == 1            # centre 0.5 + 0.25 + 0.5 = 1.25 -> 1
    for off in (11.0, 8.0, -19.5, 0.75, 6.2):
        q = reference_code(off)
        for a in (-7, 0, 1, 231, 460, 461):
            assert (a + q) >> 1 == math.floor(a / 2 + off + 0.5)


def test_compile_refuses_what_the_interpreter_cannot_run():
    """An arc, a bounds check, or an anchor on a marker named by 'expect': ValueError naming it."""
    from dataclasses import replace

    from fir.cpu_plan import compile_plan
    from fir.plan import load_plan

    with pytest.raises(ValueError, match="arc"):
        compile_plan("gait6-arc")
    plan = load_plan("gait6")
    checked = replace(plan, matrices=(replace(plan.matrices[0], bounds_check=True),
                                      *plan.matrices[1:]))
    with pytest.raises(ValueError, match="checks bounds"):
        compile_plan(checked)
    foot = plan.matrices[4]
    after = replace(plan.matrices[1], name="after", markers=("toe",), anchor="heel")
    with pytest.raises(ValueError, match="expect"):
        compile_plan(replace(plan, matrices=(*plan.matrices, after)))
    assert foot.expect is not None


def test_video_registers_follow_the_field_timing():
    """Status bit 0 is set in each field's 25 lines of blanking, bit 1 and the counter name the
    field being written; the next event is the blanking's end or the next field."""
    from vme_sim.m68k.interp import BLANKING_NS, video_registers
    from vme_sim.video import FIELD_NS

    assert video_registers(0) == (1, 0, BLANKING_NS)
    assert video_registers(BLANKING_NS - 1) == (1, 0, 1)
    assert video_registers(BLANKING_NS) == (0, 0, FIELD_NS - BLANKING_NS)
    assert video_registers(FIELD_NS) == (3, 1, BLANKING_NS)
    assert video_registers(3 * FIELD_NS + BLANKING_NS + 5) == (2, 3, FIELD_NS - BLANKING_NS - 5)
    assert BLANKING_NS == 1_600_000


@needs_cpu
def test_field_interrupt_is_taken_as_the_68000_takes_it():
    """The interrupt pushes PC and SR, raises the mask to level 2 and jumps through vector 26;
    it is not taken while the mask is at its level."""
    from vme_sim.m68k.cpu import _END
    from vme_sim.m68k.interp import IRQ_CYCLES, PlanCpu

    pc = PlanCpu()
    pc.idle()
    core = pc._core
    sp = core.r_sp()
    assert pc.interrupt() == IRQ_CYCLES == 44
    assert core.r_pc() == pc.cpu.address("field_irq") == pc.cpu.ram.r32(0x68)
    assert core.r_sr() == 0x2200 and core.r_sp() == sp - 6
    assert pc.cpu.ram.r16(sp - 6) == 0x2000 and pc.cpu.ram.r32(sp - 4) == _END
    assert pc.interrupt() == 0 and core.r_sp() == sp - 6      # masked at level 2


@needs_cpu
def test_a_program_polling_vertical_sync_sees_blanking_end_by_cycle_time():
    """A handler that polls the status register until vertical sync ends returns 1.6 ms (12,800
    cycles at 8 MHz) after the field starts, to within one turn of its loop."""
    from fir.cpu_plan import compile_plan
    from vme_sim.m68k.interp import IRQ_CYCLES, PlanCpu
    from vme_sim.video import FIELD_NS

    pc = PlanCpu()
    pc.load(compile_plan("gait6").table)
    # wait: move.w $300102.l,d0 / btst #0,d0 / bne.s wait / rte   (16 + 10 + 10 a turn, 20)
    pc.cpu.ram.w_block(0x2000, bytes.fromhex("303900300102" "08000000" "66f4" "4e73"))
    pc.cpu.ram.w32(0x68, 0x2000)
    run = pc.run_field(FIELD_NS, 8.0, None)
    assert run.finished and run.fault is None
    # the turns until the first at or past 12,800 cycles, one more that reads 0 (its BNE not
    # taken: 8), the RTE (20)
    last = 16 + 10 + 8 + 20
    assert 12_800 + last <= run.cycles < 12_800 + 36 + last
    assert (run.cycles - IRQ_CYCLES - last) % 36 == 0
    assert run.instructions % 3 == 1                       # whole turns, then RTE


def _logs(tmp_path, capsys, timings):
    from fir.cli.main import main

    out = {}
    for timing in timings:
        log = tmp_path / f"{timing}.log"
        assert main(["run", "--trace", str(TRACE), "--plan", "gait6", "--timing", timing,
                     "--json", "--log", str(log)]) == 0
        summary = json.loads(capsys.readouterr().out)
        out[timing] = (summary, [json.loads(x) for x in log.read_text().splitlines()[1:]])
    return out


@needs_cpu
def test_plan_interpreter_finds_the_cost_table_centres_in_every_field(tmp_path, capsys):
    """`fir-rig run --trace traces/gait_seed0.npz --plan gait6 --timing m68k-plan --json`:
    the centres of --timing cost-table and of --timing m68k in every field, the same counts
    and per-marker probes and reads as the cost table, and 'cpu' with the cycles a field."""
    runs = _logs(tmp_path, capsys, ("cost-table", "m68k", "m68k-plan"))
    summary, recs = runs["m68k-plan"]
    assert len(recs) == summary["fields"] == 200
    for a, m, b in zip(runs["cost-table"][1], runs["m68k"][1], recs):
        assert b["result"]["centres"] == a["result"]["centres"] == m["result"]["centres"]
        assert b["result"] == a["result"]
        assert b["counts"] == a["counts"] and b["reads"] == a["reads"]
        assert b["time_used_ns"] == b["cpu"]["cycles"] * 125 and b["error"] is None
    cpu = summary["cpu"]
    assert cpu["mhz"] == 8 and cpu["wait_states"] == 0
    assert cpu["cycles_per_field"]["max"] == max(r["cpu"]["cycles"] for r in recs)
    assert summary["time_per_field_ms"]["max"] == cpu["cycles_per_field"]["max"] / 8000
    # the whole field in machine code: more than the routines' own cycles, far below 20 ms
    m68k = runs["m68k"][0]["cpu"]["cycles_per_field"]["mean"]
    assert m68k < cpu["cycles_per_field"]["mean"] < 160_000


@needs_cpu
def test_plan_interpreter_is_stopped_at_the_deadline():
    """At 1 MHz gait6 does not fit: the CPU is stopped at the field's deadline, the field fails
    with 'deadline' and keeps the centres the 68000 had written."""
    from fir.cli.fir_options import load_trace_scene
    from fir.cpu_plan import CpuPlanProgram
    from vme_sim import Rig
    from vme_sim.m68k.interp import CpuPlanTiming

    scene = load_trace_scene(TRACE)
    recs = list(Rig(scene, timing=CpuPlanTiming(mhz=1.0)).run(CpuPlanProgram("gait6"), 3))
    for r in recs:
        assert r.overrun and r.result["failed"] == "deadline" and r.error is None
        assert r.time_used_ns == 20_000_000
        assert 20_000 <= r.cpu["cycles"] < 20_000 + 200       # the last instruction ends it
        found = [c for c in r.result["centres"].values() if c is not None]
        assert 1 <= len(found) < 6 and r.counts["centre"] >= len(found)


@needs_cpu
def test_plan_interpreter_in_late_mode_reads_a_memory_being_written_as_torn():
    """At 1 MHz in mode late each analysis (about 31 ms) starts later than the one before.
    An analysis that starts once field k+2 has begun to overwrite its memory (1.664 ms after
    field k+2's start) reads the field as it stands then, and every read counts as torn; one
    that starts before has none (the interpreter reads the field as it stands at its start,
    not per cycle).  The race deadline is refused, not ignored."""
    from fir.cli.fir_options import load_trace_scene
    from fir.cpu_plan import CpuPlanProgram
    from vme_sim import Rig
    from vme_sim.m68k.interp import CpuPlanTiming

    scene = load_trace_scene(TRACE)
    recs = list(Rig(scene, timing=CpuPlanTiming(mhz=1.0), overrun="late")
                .run(CpuPlanProgram("gait6"), 6))
    written = [r.analysis_start_ns >= r.start_ns + 40_000_000 + 1_664_000 for r in recs]
    assert 0 < sum(written) < len(recs)
    for r, w in zip(recs, written):
        assert r.reads > 0 and r.torn_reads == (r.reads if w else 0)
    with pytest.raises(ValueError, match="race"):
        list(Rig(scene, timing=CpuPlanTiming(), deadline="race").run(CpuPlanProgram("gait6"), 1))


@needs_cpu
def test_plan_interpreter_reports_a_bus_error_with_its_timeout(tmp_path):
    """A matrix above the memory's first line reads where no board answers: the field fails
    with a bus error at that address, after the bus timer, as the cost table fails it."""
    from fir.cpu_plan import CpuPlanProgram
    from fir.program import FirProgram
    from vme_sim import Rig
    from vme_sim.m68k.bus import decode
    from vme_sim.m68k.interp import CpuPlanTiming
    from vme_sim.scene.gait import GaitScene

    p = tmp_path / "high.toml"
    p.write_text('name = "high"\n[[matrix]]\nmarker = "trochanter"\nshape = "rectangle"\n'
                 'height = 30\nwidth = 40\nanchor = "fixed"\noffset = [4, 100]\n')
    scene = GaitScene(seed=1)
    a = list(Rig(scene).run(FirProgram(str(p)), 2))
    b = list(Rig(scene, timing=CpuPlanTiming(timeout_cycles=500)).run(CpuPlanProgram(str(p)), 2))
    for x, y in zip(a, b):
        assert x.result["failed"].startswith("bus error")
        assert y.result["failed"].startswith("bus error at 0x")
        addr = int(y.result["failed"].split()[3], 16)
        assert decode(addr) is None
        assert y.cpu["cycles"] > 500 and y.time_used_ns == y.cpu["cycles"] * 125


@needs_cpu
def test_the_interpreters_listing_has_cycles_for_every_instruction():
    """The made-up field of the listing runs every instruction of plan.s at least once."""
    from vme_sim.m68k.stepper import interpreter_trace
    from vme_sim.m68k.listing import disassemble
    from vme_sim.m68k.programs import plan_program

    prog = plan_program()
    start = prog.entry("field_irq")
    offsets = [off for off, _, _ in disassemble(prog) if off >= start]
    seen = interpreter_trace()
    assert [off for off in offsets if off not in seen] == []
    assert seen[start] == [128]                       # MOVEM.L of 15 registers: 8 + 8 * 15


@needs_cpu
def test_a_lut_the_68000_loads_is_the_one_the_digitiser_then_uses():
    """The host loads the rig's LUT into the Digimax at boot; a LUT the 68000 writes through
    the register during field 0's analysis makes fields 2 on (written after it) all black."""
    from fir.program import FirProgram
    from vme_sim import Rig
    from vme_sim.digimax import Digimax
    from vme_sim.m68k.timing import CpuTiming
    from vme_sim.scene.gait import GaitScene

    # lea $300000.l,a0 / move.w #255,d0 / loop: clr.b (a0)+ / dbra d0,loop / rts
    black = bytes.fromhex("41f900300000" "303c00ff" "4218" "51c8fffc" "4e75")
    fir = FirProgram("gait6")
    seen = {}

    def program(port, info):
        cpu = port._cpu
        seen[info.index] = bytes(cpu.registers_digimax["lut"])
        if info.index == 0:
            cpu.ram.w_block(0x3000, black)
            assert cpu.quick(0x3000, (), cpu.register("D0")) is not None
        return fir(port, info)

    digimax = Digimax(threshold=100)
    recs = list(Rig(GaitScene(), digimax=digimax, timing=CpuTiming()).run(program, 4))
    assert seen[0] == digimax.lut.tobytes() and seen[1] == bytes(256)
    found = [sum(c is not None for c in r.result["centres"].values()) for r in recs]
    assert found[0] == found[1] == 6 and found[2] == found[3] == 0
    assert [r.result["failed"] for r in recs] == [None] * 4


@needs_cpu
def test_the_ping_pong_follows_the_memory_the_68000_selects():
    """A program that writes memory select = 1 in every field's analysis gets fields 2 on in
    memory 1 (field 1 was already being written), analysed there with the cost table's
    centres; one that never selects keeps the alternation."""
    from fir.program import FirProgram
    from vme_sim import Rig
    from vme_sim.m68k.timing import CpuTiming
    from vme_sim.scene.gait import GaitScene

    select1 = bytes.fromhex("33fc00010030" "0100" "4e75")    # move.w #1,$300100.l / rts
    fir = FirProgram("gait6")

    def program(port, info):
        cpu = port._cpu
        cpu.ram.w_block(0x3000, select1)
        assert cpu.quick(0x3000, (), cpu.register("D0")) is not None
        return fir(port, info)

    scene = GaitScene()
    ref = list(Rig(scene).run(FirProgram("gait6"), 6))
    sel = list(Rig(scene, timing=CpuTiming()).run(program, 6))
    alt = list(Rig(scene, timing=CpuTiming()).run(FirProgram("gait6"), 6))
    assert [r.memory for r in sel] == [0, 1, 1, 1, 1, 1]
    assert [r.memory for r in alt] == [0, 1, 0, 1, 0, 1] == [r.memory for r in ref]
    for a, b, c in zip(ref, sel, alt):
        assert a.result["centres"] == b.result["centres"] == c.result["centres"]
        assert b.torn_reads == 0 and b.result["failed"] is None
