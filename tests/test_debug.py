"""Tests of the monitor (fir.debug) and ``fir-rig debug``, driven through their input."""

import io
import re
import shutil
import subprocess
import sys

import pytest

from fir.accuracy import field_reason
from fir.cli.main import main
from fir.debug import Debugger, ms
from fir.events import EventProgram
from fir.program import FirProgram
from vme_sim.costs import CostTable
from vme_sim.digimax import Digimax
from vme_sim.faults import Faults
from vme_sim.rig import Rig
from vme_sim.scene.gait import GaitScene


def _rig(**kw):
    return Rig(GaitScene(), **kw)


def _debugger(fields=10, **kw):
    return Debugger(_rig(**kw), FirProgram("gait6"), fields)


def _plain(fields=10, **kw):
    got = []
    recs = list(_rig(**kw).run(EventProgram(FirProgram("gait6"), got.append), fields))
    return recs, got


def test_acceptance_break_on_overrun_shows_the_clock():
    """Piped commands stop at the first overrun, and the clock is the field's deadline."""
    recs, _ = _plain(100, costs=CostTable.parse("probe=0.2"))
    first = next(r for r in recs if r.overrun)
    out = subprocess.run(
        [sys.executable, "-m", "fir.cli.main", "debug", "--seconds", "2", "--plan", "gait6",
         "--cost", "probe=0.2"], input="break overrun\ncontinue\nshow clock\n",
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stderr == ""
    lines = out.stdout.splitlines()
    i = lines.index("break 0 (overrun)")
    assert lines[i + 1].startswith(f"field {first.field} #") and " deadline " in lines[i + 1]
    clock = lines[lines.index("(fir) show clock") + 1]
    assert clock.startswith(f"clock {ms(first.deadline_ns)} ms: field {first.field}, ")
    assert f"deadline {ms(first.deadline_ns)} ms, 0.000000 ms left" in clock


def test_the_acceptance_command_as_typed_in_bash():
    """``echo "break overrun\\ncontinue\\nshow clock" | fir-rig debug ...`` in bash, whose echo
    leaves the \\n as two characters, does what three piped lines do."""
    bash = shutil.which("bash")
    if bash is None:
        pytest.skip("no bash on this machine")
    recs, _ = _plain(100, costs=CostTable.parse("probe=0.2"))
    first = next(r for r in recs if r.overrun)
    out = subprocess.run(
        [bash, "-c", f'echo "break overrun\\ncontinue\\nshow clock" | "{sys.executable}" '
                     "-m fir.cli.main debug --seconds 2 --plan gait6 --cost probe=0.2"],
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stderr == ""
    lines = out.stdout.splitlines()
    assert "(fir) show clock" in lines and "break 0 (overrun)" in lines
    clock = lines[lines.index("(fir) show clock") + 1]
    assert f"deadline {ms(first.deadline_ns)} ms, 0.000000 ms left" in clock


def test_show_clock_under_the_race_deadline_names_the_lost_read():
    """Under --deadline race the clock is not held to field k+2's start (an analysis may run
    past it): `show clock` gives when field k+2 overwrites each row, and after the race is
    lost, the time and row of the read that lost it, as the field's record says."""
    from vme_sim.video import LINE_NS, row_written_ns
    costs = CostTable.parse("probe=0.3")
    recs, _ = _plain(10, costs=costs, deadline="race")
    first = next(r for r in recs if r.overrun)
    d = _debugger(10, costs=costs, deadline="race")
    d.run(["break overrun", "continue", "show clock"])
    clock = d.lines[-2]
    k = first.field
    assert clock.startswith(f"clock {ms(first.analysis_end_ns)} ms: field {k}, ")
    assert (f"race deadline: field {k + 2} overwrites row r at {ms(row_written_ns(k + 2, 0))} "
            f"+ r x {ms(LINE_NS)} ms; lost at {ms(first.analysis_end_ns)} ms, a read of field "
            f"row ") in clock
    assert "OVER" not in clock
    row = int(clock.rsplit(" ", 1)[1])
    assert f"field row {row}," in first.result["failed"]
    d = _debugger(3, deadline="race")
    d.run(["step field", "show clock"])
    assert d.lines[-2].endswith("no read of an overwritten row yet")


def test_step_probe_walks_the_fields_probes_in_order():
    """step probe stops at each probe of the event trace, with its time and point."""
    _, got = _plain(1)
    probes = [e for e in got[0].events if e.op == "probe"]
    d = _debugger(1)
    for e in probes[:25]:
        d.command("step probe")
        assert d.event == e
        assert d.lines[-1].startswith(f"field 0 #{e.seq} probe {e.matrix} ({e.row}, {e.col}) ")
        assert f"at {ms(e.t_ns)} ms, took {ms(e.cost_ns)} ms" in d.lines[-1]
    d.command("show counts")
    assert d.lines[-2].startswith("counts of field 0: ") and "probe 25" in d.lines[-2]


def test_step_matrix_and_field():
    """step matrix lands on the next matrix's first operation; step field on the next field."""
    recs, got = _plain(3)
    d = _debugger(3)
    d.command("step")
    names = [d.event.matrix]
    while d.event is not None:
        d.command("step matrix")
        if d.event is not None:
            names.append(d.event.matrix)
    assert names == list(dict.fromkeys(e.matrix for e in got[0].events))
    d.command("step field")
    assert d.field == 1 and d.lines[-1] == (f"field 1: analysis starts at "
                                            f"{ms(recs[1].analysis_start_ns)} ms, deadline "
                                            f"{ms(recs[1].deadline_ns)} ms")
    d.command("step field 5")
    assert d.lines[-1].startswith("end of the run; field 2: ends at "
                                  f"{ms(recs[2].analysis_end_ns)} ms")
    d.command("step")
    assert d.lines[-1] == "error: the run has ended"
    d = _debugger(3)
    d.run(["step probe", "finish"])
    assert d.event is None and d.record.to_json() == recs[0].to_json()
    assert d.lines[-1].startswith(f"field 0: ends at {ms(recs[0].analysis_end_ns)} ms")
    d.run(["finish"])
    assert d.lines[-1].startswith("error: field 0 has ended")


def test_break_field_time_and_probe_count():
    """Breakpoints on a field, a time and a field's N-th probe stop where the trace says."""
    recs, got = _plain(6)
    d = _debugger(6)
    d.run(["break field 4", "continue"])
    assert d.field == 4 and d.event is None and d.now_ns == recs[4].analysis_start_ns
    d = _debugger(6)
    t = recs[2].analysis_start_ns + 3_050_000
    d.run([f"break time {t / 1e6}", "continue"])
    want = next(e for e in got[2].events if e.end_ns >= t)
    assert d.event == want
    d = _debugger(6)
    d.run(["break probes 70", "continue"])
    k = next(i for i, fe in enumerate(got) if sum(e.op == "probe" for e in fe.events) >= 70)
    assert d.event == [e for e in got[k].events if e.op == "probe"][69]


def test_break_lost_and_wrong_agree_with_the_failed_fields():
    """lost and wrong stop at the end of the first field the accuracy fails for that reason."""
    for kw, brk, reason in ((dict(costs=CostTable.parse("probe=0.2")), "lost", "marker missed"),
                            (dict(digimax=Digimax(threshold=40)), "wrong", "marker wrong")):
        recs, _ = _plain(50, **kw)
        markers = FirProgram("gait6").plan.markers
        reasons = []
        for r in recs:
            truth = {m: r.truth.get(m) for m in markers}
            res = dict(r.result, failed=None)        # the markers alone, not the deadline
            reasons.append(field_reason(truth, res))
        first = reasons.index(reason)
        d = _debugger(50, **kw)
        d.run([f"break {brk}", "continue"])
        assert d.field == first and d.event is None and d.lines[-1].startswith(
            f"field {first}: ends at ")


def test_break_bus_stops_at_the_bus_error():
    """With bus timeouts injected, break bus stops at the first bus error event."""
    faults = Faults(bus_timeout_rate=0.01, seed=3)
    _, got = _plain(8, faults=faults)
    first = next(e for fe in got for e in fe.events if e.op == "bus_error")
    d = _debugger(8, faults=faults)
    d.run(["break bus", "continue"])
    assert d.event == first and "bus timeout" in d.lines[-1]


def test_show_window_is_the_stored_field():
    """The window's '#' and '.' are the stored field's pixels, probes marked where read."""
    rig = _rig()
    d = Debugger(rig, FirProgram("gait6"), 1)
    d.run(["step probe"] * 3 + ["show window 20 180 6"])
    image = rig.render(0)
    rows = [m.groups() for m in map(re.compile(r"^  +(\d+) ([.#o@+*]+)$").match, d.lines) if m]
    probed = {(e.row, e.col) for e in d._done()}
    assert len(rows) == 13 and all(len(text) == 25 for _, text in rows)
    for r, text in rows:
        r = int(r)
        for j, ch in enumerate(text):
            c = 168 + j
            if (r, c) in probed or (r, c) == (20, 180):
                assert ch in "o@+*"
            else:
                assert ch == ("#" if image[r, c] else ".")


def test_centres_so_far():
    """show centres gives a marker's centre once its matrix is done, the field's result."""
    recs, got = _plain(1)
    d = _debugger(1)
    d.run(["step matrix", "step matrix", "show centres"])     # to the second matrix
    first = FirProgram("gait6").plan.markers[0]
    c = recs[0].result["centres"][first]
    text = "\n".join(d.lines)
    assert f"{first:<12} ({c[0]:.2f}, {c[1]:.2f})" in text
    assert text.count("not yet") == len(FirProgram("gait6").plan.markers) - 1


@pytest.mark.parametrize("cmd, word", [
    ("frobnicate", "unknown command"), ("step banana", "step what"), ("step 0", "1..10000000"),
    ("break nothing", "break on what"), ("break field x", "whole number"),
    ("break field 10", "0..9"), ("break time -1", "0..86400000"), ("break overrun 3", "nothing"),
    ("delete 7", "no breakpoints"), ("show nothing", "show what"),
    ("show window 1", "R C [H]"), ("show window 10 10 99", "1..40"), ("continue now", "nothing"),
])
def test_bad_commands_get_one_line(cmd, word):
    """A bad command is refused in one line naming what is wrong, and the monitor goes on."""
    d = _debugger(10)
    d.run([cmd, "step probe"])
    assert d.failed == 1
    assert d.lines[0].startswith("error: ") and word in d.lines[0]
    assert d.lines[1].startswith("field 0 #0 probe")


def test_cli_batch_and_bad_input(tmp_path, capsys, monkeypatch):
    """--batch runs a script; exit 1 after a refused command; bad flags one line, exit 2."""
    script = tmp_path / "s.txt"
    script.write_text("step probe   # the first probe\nshow clock\nquit\nstep\n")
    assert main(["debug", "--seconds", "0.1", "--plan", "gait6", "--batch", str(script)]) == 0
    out = capsys.readouterr().out
    assert "(fir) step probe" in out and "field 0 #0 probe" in out and "(fir) step\n" not in out
    monkeypatch.setattr(sys, "stdin", io.StringIO("oops\n"))
    assert main(["debug", "--seconds", "0.1", "--plan", "gait6"]) == 1
    assert "error: unknown command 'oops'" in capsys.readouterr().out
    for argv, word in ((["debug", "--seconds", "0.1"], "--plan"),
                       (["debug", "--seconds", "0.1", "--plan", "gait6", "--batch",
                         str(tmp_path / "none")], "--batch")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err and "Traceback" not in err


def test_skipped_fields_say_so():
    """In mode skip a skipped field is a stop of its own that says it was not analysed."""
    recs, got = _plain(4, costs=CostTable.parse("probe=0.3"), overrun="skip")
    k = next(r.field for r in recs if r.skipped)
    assert all(fe.field != k for fe in got)          # the program never saw it
    d = _debugger(4, costs=CostTable.parse("probe=0.3"), overrun="skip")
    d.run([f"break field {k}", "continue", "show clock", "show centres"])
    assert d.field == k and d.lines[-3] == f"field {k}: skipped (the analysis before it ran late)"
    assert d.lines[-2].startswith(f"clock: field {k} was skipped, not analysed")
    assert d.lines[-1] == f"field {k} was skipped: nothing was looked for"


needs_cpu = pytest.mark.skipif(
    __import__("importlib").util.find_spec("machine68k") is None,
    reason="the optional 68000 core (machine68k) is not installed: pip install '.[m68k]'")


@needs_cpu
def test_stepi_walks_the_plan_interpreter_to_the_cycles_of_the_whole_field():
    """stepi steps the field's 68000 code from the interrupt; stepped to its RTE it has used
    exactly the cycles and instructions --timing m68k-plan records for that field."""
    from fir.cpu_plan import CpuPlanProgram, compile_plan
    from vme_sim.m68k.interp import CpuPlanTiming
    from vme_sim.m68k.stepper import FieldStepper

    recs = list(_rig(timing=CpuPlanTiming()).run(CpuPlanProgram("gait6"), 2))
    d = Debugger(_rig(), FirProgram("gait6"), 2, cpu=FieldStepper(compile_plan("gait6").table))
    d.command("stepi 2")
    assert d.lines[0] == "68000: field 0, the field interrupt at 20.000000 ms enters the " \
                         "plan interpreter"
    assert re.match(r"  00110a  movem\.l D0-D7/A0-A6, -\(A7\) +128 cycles$", d.lines[1])
    assert re.match(r"  00110e  lea \$10000\.l, A5 +12 cycles$", d.lines[2])
    assert d.lines[3] == "next 001114  move.w $300104.l, D0"
    d.command("regs")
    assert " A5 00010000 " in d.lines[5] and d.lines[6].startswith("  PC 001114  SR 2200 ")
    assert "184 cycles, 2 instructions since the interrupt" in d.lines[6]
    d.command("stepi 100000")
    assert d.lines[-1] == (f"68000: the handler has returned (RTE) after "
                           f"{recs[0].cpu['cycles']} cycles, {recs[0].cpu['instructions']} "
                           f"instructions")
    d.command("step field")
    d.command("stepi")
    assert d.lines[-3] == "68000: field 1, the field interrupt at 40.000000 ms enters the " \
                          "plan interpreter"
    d.command("stepi 100000")
    assert f"after {recs[1].cpu['cycles']} cycles" in d.lines[-1]


def test_stepi_without_the_68000_is_refused_in_one_line():
    """Without --timing m68k the monitor has no 68000 to step: one error line, and it goes on."""
    d = _debugger(1)
    d.command("stepi")
    d.command("regs")
    assert d.lines == ["error: stepi and regs need the 68000: run the monitor with "
                       "--timing m68k"] * 2 and d.failed == 2


@needs_cpu
def test_debug_cli_steps_68000_instructions_from_a_batch(tmp_path, capsys):
    """`fir-rig debug --timing m68k --batch FILE`: stepi and regs from a script; a bad count
    is one error line and exit 1."""
    batch = tmp_path / "b.txt"
    batch.write_text("stepi 4\nregs\nstepi 0\nstep probe\n")
    assert main(["debug", "--seconds", "0.1", "--plan", "gait6", "--timing", "m68k",
                 "--batch", str(batch)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert "(fir) stepi 4" in out and out[out.index("(fir) stepi 4") + 6].startswith("next ")
    assert any(x.startswith("  PC ") for x in out)
    assert "error: the instruction count must be 1..100000, got 0" in out
    assert out[-1].startswith("field 0 #0 probe trochanter (18, 196) black")
