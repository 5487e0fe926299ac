"""The 68000 room: address map, machine code against its source, exact cycles, cost derive."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vme_sim.m68k import ADDRESS_MAP, DIGIMAX, FRAMESTORE, RAM, available, decode, fir_program
from vme_sim.m68k.bus import FIELD_ROW_BYTES, framestore_address
from vme_sim.m68k.programs import PROGRAMS, load_program, program_files, source_instructions

needs_cpu = pytest.mark.skipif(not available(), reason="the optional 68000 core (machine68k) is "
                               "not installed: pip install '.[m68k]'")


def test_address_map_decodes_every_board_and_nothing_else():
    """Each window answers its whole range; the gaps between them and past them do not."""
    for w in ADDRESS_MAP:
        assert decode(w.base) is w and decode(w.end - 1) is w
    assert decode(RAM.end) is None
    assert decode(FRAMESTORE[0].end) is None          # 0x230000: between the two memories
    assert decode(FRAMESTORE[1].end) is None
    assert decode(DIGIMAX.end) is None
    assert decode(0xFFFFFF) is None
    assert decode(0x1000000 + FRAMESTORE[1].base) is FRAMESTORE[1]   # 24 address lines


def test_framestore_address_is_line_major_with_interlace():
    """Field row r of parity p is memory line 2r + p, 384 bytes a line."""
    assert framestore_address(0, 0, 0, 0) == FRAMESTORE[0].base
    assert framestore_address(1, 1, 2, 5) == FRAMESTORE[1].base + 5 * 384 + 5
    assert FIELD_ROW_BYTES == 768
    assert decode(framestore_address(1, 1, 255, 383)) is FRAMESTORE[1]


def _norm_operand(op: str, labels: dict[str, int], symbols: dict[str, int] | None = None) -> str:
    op = op.replace("%", "").replace(" ", "").lower().replace("sp", "a7")
    if op in labels:
        return f"@{labels[op]:x}"
    if symbols:      # the source's .equ names, as numbers
        op = re.sub(r"[a-z_][a-z0-9_]*", lambda m: str(symbols.get(m.group(0), m.group(0))), op)
        op = re.sub(r"0x([0-9a-f]+)", lambda m: str(int(m.group(1), 16)), op)
    op = re.sub(r"#(-?)\$([0-9a-f]+)", lambda m: f"#{int(m.group(1) + m.group(2), 16)}", op)
    op = re.sub(r"#(-?\d+)", lambda m: f"#{int(m.group(1)) & 0xffffffff}", op)
    op = re.sub(r"^\((-?)\$([0-9a-f]+),(a\d)\)$",
                lambda m: f"{int(m.group(1) + m.group(2), 16)}({m.group(3)})", op)
    op = re.sub(r"^\((-?)\$([0-9a-f]+),(a\d,d\d\.[wl])\)$",
                lambda m: f"{int(m.group(1) + m.group(2), 16)}({m.group(3)})", op)
    op = re.sub(r"^0\((a\d(,d\d\.[wl])?)\)$", r"(\1)", op)
    op = re.sub(r"^\$([0-9a-f]+)\.l$", lambda m: str(int(m.group(1), 16)), op)
    op = re.sub(r"^\$([0-9a-f]+)$", lambda m: f"@{int(m.group(1), 16) - 0x1000:x}", op)
    return op


def _split(text: str) -> tuple[str, list[str]]:
    mnemonic, _, rest = text.partition(" ")
    ops = [o for o in re.split(r",(?![^(]*\))", rest) if o.strip()]
    return re.sub(r"\.[sw]$", "", mnemonic.lower()) if mnemonic.startswith(("b", "d")) else \
        mnemonic.lower(), ops


@needs_cpu
@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_machine_code_disassembles_to_the_source(name):
    """Musashi's disassembly of each program's .bin is its source instruction for instruction,
    branches included (fir.s alone; fir.s then plan.s for the plan interpreter)."""
    from vme_sim.m68k.listing import disassemble

    prog = load_program(name)
    dis = disassemble(prog)
    src = source_instructions(prog.source)
    assert len(dis) == len(src)
    # the labels' offsets, by walking the source beside the disassembly's lengths
    labels, off, k = {}, 0, 0
    for line in prog.source.splitlines():
        code = line.split("|", 1)[0].strip()
        if ":" in code:
            labels[code.split(":", 1)[0].strip().lower()] = off
            code = code.split(":", 1)[1].strip()
        if code and not code.startswith("."):
            off += len(dis[k][1])
            k += 1
    symbols = {m.group(1).lower(): int(m.group(2), 0) for m in
               re.finditer(r"^\s*\.equ\s+(\w+),\s*(\S+)", prog.source, re.M)}
    for (o, _, text), line in zip(dis, src):
        m1, ops1 = _split(text)
        m2, ops2 = _split(line)
        m2 = m2.replace("bsr.w", "bsr").replace(".s", "").replace("bra.w", "bra")
        m2 = re.sub(r"^(b[a-z]{2})\.w$", r"\1", m2)
        assert m1 == m2, (hex(o), text, line)
        assert [_norm_operand(x, {}) for x in ops1] == \
            [_norm_operand(x, labels, symbols) for x in ops2], (hex(o), text, line)
    assert prog.entries == {name: labels[name] for name in prog.entries}


@pytest.mark.skipif(shutil.which("m68k-linux-gnu-as") is None,
                    reason="the development-time assembler (Debian binutils-m68k-linux-gnu) is "
                           "not installed")
@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_committed_bytes_are_the_source_assembled(name):
    """Reassembling each program's sources gives its .bin and .sym byte for byte."""
    from pathlib import Path

    from vme_sim.m68k.programs import assemble

    srcs, binf, _ = program_files(name)
    code, entries = assemble([Path(str(s)) for s in srcs])
    assert code == Path(str(binf)).read_bytes()
    assert entries == load_program(name).entries


@needs_cpu
def test_exact_cycles_of_the_inner_loops():
    """Cycle counts as the 68000's tables give them: raster 8+8+8+10, probe 104, pixel 48."""
    from vme_sim.m68k.derive import derive

    d = derive(8.0, 0)
    assert d.routine("raster_point").cycles == 34
    assert d.routine("probe_table").cycles == 36
    assert d.routine("probe").cycles == 104
    assert d.routine("pixel").cycles == 48
    assert d.routine("exclusion_box").cycles == 64
    assert d.ms("raster_point") == pytest.approx(34 / 8000)


@needs_cpu
@pytest.mark.parametrize("wait", [1, 3, 7])
def test_wait_states_add_exactly_one_charge_per_framestore_read(wait):
    """W wait states add W cycles to every Framestore-7 byte read, and nothing to RAM reads."""
    from vme_sim.m68k.derive import derive

    a, b = derive(8.0, 0), derive(8.0, wait)
    for ra, rb in zip(a.routines, b.routines):
        assert rb.cycles == pytest.approx(ra.cycles + wait * ra.framestore_reads)
    assert b.routine("exclusion_check").cycles == a.routine("exclusion_check").cycles
    assert b.ms("probe") == pytest.approx((104 + wait) / 8000)


@needs_cpu
def test_clock_rate_scales_time_not_cycles():
    """At 16 MHz every routine takes half the time of 8 MHz, in the same cycles."""
    from vme_sim.m68k.derive import derive

    a, b = derive(8.0, 0), derive(16.0, 0)
    for ra, rb in zip(a.routines, b.routines):
        assert ra.cycles == rb.cycles
        assert b.ms(ra.name) == pytest.approx(a.ms(ra.name) / 2)


def _field_with(blobs):
    img = np.zeros((256, 384), np.uint8)
    rr, cc = np.mgrid[0:256, 0:384]
    for (r0, c0, hr, hc) in blobs:
        img[((rr - r0) / hr) ** 2 + ((cc - c0) / hc) ** 2 <= 1.0] = 255
    return img


@needs_cpu
@settings(max_examples=40, deadline=None)
@given(r0=st.floats(40, 210), c0=st.floats(40, 340), hr=st.floats(2.5, 9), hc=st.floats(2.5, 10),
       pick=st.integers(0, 10_000), parity=st.integers(0, 1))
def test_centre_in_machine_code_equals_the_algorithm(r0, c0, hr, hc, pick, parity):
    """The 68000 chord centre gives fir.chord_centre's centre and chords from any white P."""
    from fir.centre import chord_centre
    from fir.port import ArrayPort
    from vme_sim.m68k.cpu import M68000

    img = _field_with([(r0, c0, hr, hc)])
    white = np.argwhere(img > 0)
    if not len(white):
        return
    r, c = (int(x) for x in white[pick % len(white)])
    ref = chord_centre(ArrayPort(img), r, c, limit_rows=21, limit_cols=24)
    cpu = M68000(fir_program())
    mem = np.frombuffer(cpu.memories[1], np.uint8).reshape(-1, 384)
    mem[parity::2] = img
    out = 0xF000
    call = cpu.call("centre", {"D0": r, "D1": c, "A1": FRAMESTORE[1].base + 384 * parity,
                               "D3": 24, "D4": 21, "A4": out})
    w = [cpu.ram.r16(out + 2 * i) for i in range(8)]
    left, right, up, down, left2, right2, mc, mr = w
    assert mc == c + ((right - left) >> 1)
    assert (r + (down - up) / 2, mc + (right2 - left2) / 2) == (ref.row, ref.col)
    assert (up + down + 1, left2 + right2 + 1) == (ref.height, ref.width)
    assert call.bus_error is None and call.framestore_reads == sum(w[:6]) + 6 - \
        sum(x == lim for x, lim in zip(w[:6], (24, 24, 21, 21, 24, 24)))


@needs_cpu
def test_probe_finds_the_first_white_point_like_a_scan():
    """probe stops at the first white point of its list, as the port's scan does."""
    from vme_sim.m68k.cpu import M68000

    img = _field_with([(100, 200, 4, 5)])
    pts = [(-30, 0), (-10, 0), (0, -3), (0, 0), (2, 2)]
    cpu = M68000(fir_program())
    np.frombuffer(cpu.memories[0], np.uint8).reshape(-1, 384)[0::2] = img
    for i, (dr, dc) in enumerate(pts):
        cpu.ram.w16(0x10000 + 4 * i, dr & 0xFFFF)
        cpu.ram.w16(0x10002 + 4 * i, dc & 0xFFFF)
    call = cpu.call("probe", {"D0": 100, "D1": 200, "D2": len(pts) - 1, "A0": 0x10000,
                              "A1": FRAMESTORE[0].base})
    left = call.registers["D2"] & 0xFFFF
    assert len(pts) - 1 - left == 2          # (98, 197) is the first white one
    assert call.framestore_reads == 3


@needs_cpu
def test_an_address_with_no_board_is_a_bus_error_after_the_timeout():
    """A probe off the Framestore's window ends in BERR at the faulting read, timeout charged."""
    from vme_sim.m68k.cpu import M68000

    cpu = M68000(fir_program(), timeout_cycles=200)
    cpu.ram.w16(0x10000, 0)
    cpu.ram.w16(0x10002, 0)
    fine = cpu.call("probe", {"D0": 10, "D1": 10, "D2": 0, "A0": 0x10000,
                              "A1": FRAMESTORE[0].base})
    stepped = cpu.call("probe", {"D0": 10, "D1": 10, "D2": 0, "A0": 0x10000,
                                 "A1": FRAMESTORE[0].base}, trace=True)
    assert fine.cycles == stepped.cycles and fine.bus_error is None
    # row 200 of memory 0 seen from a base past memory 1: 0x270000 + 200 * 768 is unmapped
    bad = cpu.call("probe", {"D0": 200, "D1": 10, "D2": 0, "A0": 0x10000, "A1": 0x270000})
    assert bad.bus_error == 0x270000 + 200 * 768 + 10
    assert decode(bad.bus_error) is None
    # the instructions before the read, then the timeout
    assert bad.cycles == 8 + 4 + 46 + 8 + 4 + 4 + 6 + 200


@needs_cpu
def test_cost_derive_cli_prints_cycles_and_a_cost_table(capsys):
    """`fir-rig cost derive --json` reports each routine's cycles and ms; the table parses."""
    from fir.cli.main import main
    from vme_sim.costs import CostTable

    assert main(["cost", "derive", "--json", "--cpu-mhz", "10", "--wait-states", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mhz"] == 10 and out["wait_states"] == 2
    assert out["routines"]["probe"]["cycles"] == 106
    assert out["routines"]["probe"]["ms"] == pytest.approx(106 / 10_000)
    table = CostTable.parse(out["cost"])
    assert table.probe_ns == 10_600
    assert table.centre_ns == round(out["routines"]["centre"]["cycles"] * 100)


@pytest.mark.parametrize("argv,what", [
    (["--cpu-mhz", "0"], "--cpu-mhz"), (["--cpu-mhz", "nan"], "--cpu-mhz"),
    (["--cpu-mhz", "1e300"], "--cpu-mhz"), (["--wait-states", "-1"], "--wait-states"),
    (["--wait-states", "65"], "--wait-states"), (["--wait-states", "1.5"], "--wait-states")])
def test_cost_derive_refuses_numbers_out_of_range(argv, what, capsys):
    """A clock or wait-state count out of range: one line naming it, exit 2."""
    from fir.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["cost", "derive", *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0]


def _gait_fields(n):
    """The first ``n`` fields of the committed gait trace as the Digimax wrote them."""
    from fir.cli.fir_options import load_trace_scene
    from pathlib import Path
    from vme_sim import Rig

    scene = load_trace_scene(Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz")
    fields = []

    def grab(port, info):
        fields.append((np.array(port.snapshot(), copy=True).reshape(256, 384), info.memory,
                       info.parity))
        return {}

    for _ in Rig(scene).run(grab, n):
        pass
    return fields


@needs_cpu
def test_gait6_on_the_68000_finds_what_the_algorithm_finds():
    """FIR's gait6 with every read as 68000 code: same centres, probes and reads, field by field."""
    from fir.port import ArrayPort
    from fir.program import FirProgram
    from vme_sim.m68k.cpu import M68000
    from vme_sim.m68k.port import CpuPort, routine_costs

    prog = FirProgram("gait6")
    cpu = M68000(fir_program())
    costs = routine_costs(cpu)
    for img, mem, par in _gait_fields(40):
        port = CpuPort(cpu, img, mem, par, costs)
        assert prog(port, None) == prog(ArrayPort(img), None)
        # time: probes at 104 cycles each, pixels at 48, centres' own code, calls' overhead
        assert port.cycles > 104 * port.counts["probe"] + 48 * port.counts["pixel"]
        assert port.counts["centre"] == 6


@needs_cpu
def test_a_cpu_port_charges_what_its_routines_take():
    """A scan's cycles are the probe routine's; a centre adds its own measured code once."""
    from vme_sim.m68k.cpu import M68000
    from vme_sim.m68k.port import CpuPort, routine_costs

    cpu = M68000(fir_program(), wait_states=2)
    img = _field_with([(100, 200, 4, 5)])
    port = CpuPort(cpu, img, 1, 0)
    assert port.scan(np.full(10, 30), np.arange(10)) == -1
    # ten black points: 9 loops of 104, the last exits the DBNE with 4 more, RTS, wait states
    assert port.cycles == 10 * 104 + 4 + 16 + 10 * 2
    assert port.counts["probe"] == 10 and port.reads == 10
    before = port.cycles
    port.charge("centre")
    assert port.cycles - before == routine_costs(cpu)["centre"] > 0
    with pytest.raises(ValueError, match="bounds_check"):
        port.charge("bounds_check")


@needs_cpu
def test_a_cpu_port_faults_only_where_no_board_answers():
    """A row off the memory is a bus error after the timeout; a column off the picture is not."""
    from vme_sim.errors import BusError
    from vme_sim.m68k.cpu import M68000
    from vme_sim.m68k.port import CpuPort

    cpu = M68000(fir_program(), timeout_cycles=300)
    port = CpuPort(cpu, np.zeros((256, 384), np.uint8), 0, 0)
    assert port.scan(np.array([5]), np.array([-1])) == -1    # the line before's last pixel
    c0 = port.cycles
    with pytest.raises(BusError):
        port.scan(np.array([0, -1]), np.array([0, 0]))       # field row -1: below memory 0
    assert port.cycles - c0 > 300 and port.counts["probe"] == 2


def test_cpu_costs_rule_on_data_either_side():
    """The 68000 claim's status follows fitting_wait_states (no --cost moves it: the cycles
    come from the code), and it is not-testable without the core."""
    from fir.reproduce.cpu_costs import CPU_RULE

    assert CPU_RULE({"cpu_available": True, "fitting_wait_states": []}) == "differs"
    assert CPU_RULE({"cpu_available": True, "fitting_wait_states": [40, 41]}) == "reproduced"
    assert CPU_RULE({"cpu_available": False}) == "not-testable"


def test_cpu_costs_claim_without_the_core_is_not_testable(monkeypatch, tmp_path):
    """Without machine68k the claim is still made, not-testable, saying what to install."""
    import fir.reproduce.cpu_costs as cc
    from fir.reproduce.context import Context
    from vme_sim.costs import CostTable

    monkeypatch.setattr(cc, "available", lambda: False)
    (claim,) = cc.run(Context(costs=CostTable(), out_dir=tmp_path, quick=True))
    assert claim.status == "not-testable" and "m68k" in claim.emulator


@needs_cpu
def test_cpu_costs_fit_moves_with_the_clock():
    """At the clock where the probe takes 0.1 ms the fit finds the probe, but never the centre
    with it; the capacity arithmetic follows the machine code's raster point."""
    from fir.reproduce.cpu_costs import cpu_data
    from vme_sim.costs import CostTable

    d8 = cpu_data(8.0, CostTable())
    assert d8["fitting_wait_states"] == []
    assert d8["routines"]["probe"]["cycles"] == 104
    cap = d8["capacity_with_machine_code"]
    assert cap["raster_point_ms"] == pytest.approx(34 / 8000, abs=1e-6)
    assert cap["raster_point_ms"] < cap["probe_ms_needed_for_half_picture"]
    d1 = cpu_data(1.04)
    assert d1["by_wait_states"][0]["probe_ms"] == pytest.approx(0.1)
    assert d1["fitting_wait_states"] == []       # the centre is then 2.1 ms


@needs_cpu
def test_rig_with_68000_timing_finds_the_cost_table_centres():
    """Rig(timing=CpuTiming()): the same centres and counts as the cost table, field by field;
    its time per field is the cycles at the clock, and the summary reports them."""
    from fir.cli.fir_options import load_trace_scene
    from fir.program import FirProgram
    from pathlib import Path
    from vme_sim import Rig, RunSummary
    from vme_sim.m68k.timing import CpuTiming

    scene = load_trace_scene(Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz")
    prog = FirProgram("gait6")
    a = list(Rig(scene).run(prog, 30))
    b = list(Rig(scene, timing=CpuTiming(mhz=10.0)).run(prog, 30))
    for x, y in zip(a, b):
        assert x.result["centres"] == y.result["centres"]
        assert x.counts == y.counts and x.reads == y.reads
        assert y.time_used_ns == y.cpu["cycles"] * 100      # 100 ns a cycle at 10 MHz, floored
        assert y.cpu["instructions"] > 0
    s = RunSummary()
    for r in b:
        s.add(r)
    cpu = s.to_json()["cpu"]
    assert cpu["cycles_per_field"]["max"] == max(r.cpu["cycles"] for r in b)


@needs_cpu
def test_instruction_counts_of_the_timed_port_are_exact():
    """The instructions a CpuHostPort reports equal a stepped count of the same routines."""
    from vme_sim.m68k.cpu import M68000
    from vme_sim.m68k.timing import instruction_model

    cpu = M68000(fir_program())
    model = instruction_model(cpu)
    a, b = model["probe"]
    mem = np.frombuffer(cpu.memories[0], np.uint8).reshape(-1, 384)
    mem[0::2] = _field_with([(100, 200, 4, 5)])
    for k, (dr, dc) in enumerate([(-30, 0), (-10, 0), (0, -3), (0, 0), (2, 2)]):
        cpu.ram.w16(0x10000 + 4 * k, (100 + dr) & 0xFFFF)
        cpu.ram.w16(0x10002 + 4 * k, (200 + dc) & 0xFFFF)
    for n in (1, 3, 5):
        c = cpu.call("probe", {"D0": 0, "D1": 0, "D2": n - 1, "A0": 0x10000,
                               "A1": FRAMESTORE[0].base}, trace=True)
        assert c.instructions == a * c.framestore_reads + b
    per, base, at_limit = model["run"]
    start = FRAMESTORE[0].base + 2 * 100 * 384 + 200
    for limit in (0, 2, 4, 30):
        c = cpu.call("run", {"A2": start, "D5": 1, "D6": limit}, trace=True)
        w = c.registers["D7"] & 0xFFFF
        assert c.instructions == base + per * w + (at_limit if w == limit else 0)


@needs_cpu
def test_68000_timing_refuses_what_it_cannot_time():
    """Bounds checks have no routine; injected bus timeouts clash with decoded bus errors;
    a clock out of range is refused naming it."""
    from vme_sim import Framestore, Host
    from vme_sim.faults import Faults
    from vme_sim.m68k.timing import CpuTiming

    host = Host(Framestore(), timing=CpuTiming())
    port = host.port(0, 0, 0, 40_000_000)
    with pytest.raises(ValueError, match="bounds_check"):
        port.charge("bounds_check")
    with pytest.raises(ValueError, match="bus timeouts"):
        Host(Framestore(), faults=Faults(bus_timeout_rate=1e-3), timing=CpuTiming())
    with pytest.raises(ValueError, match="mhz"):
        CpuTiming(mhz=0.5)
    with pytest.raises(ValueError, match="wait_states"):
        CpuTiming(wait_states=65)


@needs_cpu
def test_run_timing_m68k_on_the_committed_trace(capsys, tmp_path):
    """`fir-rig run --trace traces/gait_seed0.npz --plan gait6 --timing m68k --json`: the same
    centres as the cost table in every field, and 'cpu' with cycles, instructions, clock."""
    from pathlib import Path

    from fir.cli.main import main

    trace = str(Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz")
    logs = {}
    for timing in ("cost-table", "m68k"):
        logs[timing] = tmp_path / f"{timing}.log"
        assert main(["run", "--trace", trace, "--plan", "gait6", "--timing", timing, "--json",
                     "--log", str(logs[timing])]) == 0
        out = json.loads(capsys.readouterr().out)
    lines = {t: [json.loads(x) for x in p.read_text().splitlines()[1:]] for t, p in logs.items()}
    assert len(lines["m68k"]) == out["fields"] == 200
    for a, b in zip(lines["cost-table"], lines["m68k"]):
        assert a["result"]["centres"] == b["result"]["centres"]
        assert b["time_used_ns"] == b["cpu"]["cycles"] * 125
    cpu = out["cpu"]
    assert cpu["mhz"] == 8 and cpu["wait_states"] == 0
    assert cpu["cycles_per_field"]["max"] == max(r["cpu"]["cycles"] for r in lines["m68k"])
    assert cpu["instructions_per_field"]["mean"] > 0
    assert out["time_per_field_ms"]["max"] == cpu["cycles_per_field"]["max"] / 8000


@needs_cpu
@pytest.mark.parametrize("argv,what", [
    (["--plan", "gait6-arc"], "arc"),
    (["--plan", "gait6", "--bus-timeout", "1e-4"], "--bus-timeout"),
    (["--plan", "gait6", "--recovery", "--dropout", "0.1"], "--recovery")])
def test_run_timing_m68k_refuses_what_it_cannot_time(argv, what, capsys):
    """A plan or fault with no 68000 routine: one line naming it, exit 2, before any work."""
    from fir.cli.main import main

    assert main(["run", "--seconds", "0.1", "--timing", "m68k", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0]
