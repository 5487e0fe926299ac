"""Tests of ``fir-rig plan design`` and ``fir-rig plan optimise``."""

import json
from pathlib import Path

import pytest

from fir.cli.design import stored_fields
from fir.cli.main import main
from fir.design import evaluate_plan
from fir.plan import load_plan
from vme_sim.costs import CostTable
from vme_sim.scene.trace import TraceScene

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "opensim"


def _run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def gait_trace(tmp_path_factory):
    """Two seconds of the synthetic gait (100 fields)."""
    p = tmp_path_factory.mktemp("gait") / "g.npz"
    assert main(["gait", "--seconds", "2", "--seed", "3", "--out", str(p), "--json"]) == 0
    return p


def test_design_on_gait_beats_gait6(gait_trace, tmp_path, capsys):
    """On the synthetic gait a designed plan is at least as fast in worst case as gait6 and names
    every marker right at least as often; the rig's own run agrees with the design's judgement."""
    out = tmp_path / "d.toml"
    rc, text, _ = _run(["plan", "design", "--trace", str(gait_trace), "--out", str(out),
                        "--json"], capsys)
    assert rc == 0 and out.is_file()
    rep = json.loads(text)
    scene = TraceScene(str(gait_trace))
    fields, truth = stored_fields(scene)
    g6 = evaluate_plan(load_plan("gait6"), fields, truth, scene.marker_names, CostTable())
    ev = rep["evaluation"]
    assert ev["worst_case_ms"] <= g6.worst_ms and rep["fits"]
    for m, st in g6.markers.items():
        assert ev["markers"][m]["correct_rate"] >= st["correct_rate"]
    rc, text, _ = _run(["run", "--trace", str(gait_trace), "--plan", str(out), "--json"], capsys)
    run = json.loads(text)
    assert {m: v["correct_rate"] for m, v in run["markers"].items()} == \
        {m: v["correct_rate"] for m, v in ev["markers"].items()}


@pytest.mark.parametrize("argv,word", [
    (["--margin", "3"], "--margin"), (["--spacing", "0.8", "--lattice", "square"], "--spacing"),
    (["--lattice", "round"], "--lattice"), (["--budget-ms", "0"], "--budget-ms")])
def test_design_bad_input(gait_trace, tmp_path, capsys, argv, word):
    """A number out of its range: one line naming the flag, exit 2, no file."""
    out = tmp_path / "d.toml"
    rc, _, err = _run(["plan", "design", "--trace", str(gait_trace), "--out", str(out), *argv],
                      capsys)
    assert rc == 2 and word in err and err.count("\n") == 1 and not out.exists()


def test_design_over_budget_exit_1(gait_trace, tmp_path, capsys):
    """With a 5 ms budget the plan is written all the same, the dearest matrices named, exit 1."""
    out = tmp_path / "d.toml"
    rc, text, _ = _run(["plan", "design", "--trace", str(gait_trace), "--out", str(out),
                        "--budget-ms", "5"], capsys)
    assert rc == 1 and out.is_file() and "cut the dearest matrices" in text
    assert load_plan(str(out)).markers


def test_optimise_bad_input(gait_trace, tmp_path, capsys):
    """--min-correct outside 0..1 and a plan whose markers the trace lacks: exit 2, no file."""
    out = tmp_path / "o.toml"
    rc, _, err = _run(["plan", "optimise", "gait6", "--trace", str(gait_trace), "--out", str(out),
                       "--min-correct", "1.5"], capsys)
    assert rc == 2 and "--min-correct" in err and not out.exists()
    p = tmp_path / "x.toml"
    p.write_text('name = "x"\n[[matrix]]\nmarker = "elbow"\nshape = "rectangle"\nheight = 10\n'
                 'width = 10\noffset = [50, 50]\n')
    rc, _, err = _run(["plan", "optimise", str(p), "--trace", str(gait_trace), "--out", str(out)],
                      capsys)
    assert rc == 2 and "elbow" in err and not out.exists()


def test_design_markers_walk(tmp_path, capsys):
    """The shared markers_walk.trc, mapped as the docs say: the designed plan fits 20 ms and
    names every marker right in at least 99 % of the fields where it is visible."""
    src = SHARED / "markers_walk.trc"
    if not src.is_file():
        pytest.skip(f"{src} not present (shared data)")
    trace = tmp_path / "w.npz"
    assert main(["import", str(src), "--map", "trochanter=R.TH1,thigh=R.Knee,shank=R.SH1",
                 "--out", str(trace), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "d.toml"
    rc, text, _ = _run(["plan", "design", "--trace", str(trace), "--out", str(out), "--json"],
                       capsys)
    rep = json.loads(text)
    assert rep["chain"][0] == "trochanter" and len(rep["chain"]) == 6
    assert rc == 0 and rep["fits"], rep
    assert all(st["correct_rate"] >= 0.99 for st in rep["evaluation"]["markers"].values()), rep


def test_subject01_fits_with_a_helper_to_stick_on(tmp_path, capsys):
    """The shared subject01_walk1.trc, mapped as the docs say: no plan of its five markers fits
    20 ms, but one with a marker stuck on the shank's segment does, and names every marker
    right in at least 99 % of its visible fields on the rig."""
    src = SHARED / "subject01_walk1.trc"
    if not src.is_file():
        pytest.skip(f"{src} not present (shared data)")
    trace, out, new = tmp_path / "s.npz", tmp_path / "d.toml", tmp_path / "h.npz"
    assert main(["import", str(src), "--map",
                 "trochanter=R.Thigh.Upper,thigh=R.Thigh.Front,shank=R.Shank.Upper,"
                 "metatarsal=R.Toe.Lat,shank_rear=R.Shank.Rear", "--allow-missing",
                 "--out", str(trace), "--json"]) == 0
    capsys.readouterr()
    rc, text, _ = _run(["plan", "design", "--trace", str(trace), "--helpers", "shank_rear",
                        "--helper-trace", str(new), "--out", str(out), "--json"], capsys)
    rep = json.loads(text)
    assert rc == 0 and rep["fits"] and rep["helpers_to_stick_on"], rep
    rc, text, _ = _run(["run", "--trace", str(new), "--plan", str(out), "--json"], capsys)
    run = json.loads(text)
    assert run["overruns"] == 0 and "heel" in run["markers"]
    assert all(v["correct_rate"] >= 0.99 for v in run["markers"].values()), run["markers"]
