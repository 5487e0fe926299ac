"""The tutorial's import step (docs/tutorial.md, section 6) on the recording shipped with it."""

from pathlib import Path

import pytest

from fir.cli.main import main
from vme_sim.scene import load_trace

DOCS = Path(__file__).resolve().parents[1] / "docs"
WALK = DOCS / "data" / "markers_walk.trc"


@pytest.mark.committed_data
def test_tutorial_import_step_on_shipped_recording(tmp_path, capsys):
    """The shipped TRC first fails naming its missing markers, then imports with the map."""
    assert WALK.is_file(), "docs/data/markers_walk.trc is shipped with the project"
    tutorial = (DOCS / "tutorial.md").read_text()
    mapping = "trochanter=R.TH1,thigh=R.Knee,shank=R.SH1"
    assert "fir-rig import docs/data/markers_walk.trc --out walk.npz" in tutorial
    assert f"--map {mapping}" in tutorial
    out = tmp_path / "walk.npz"
    assert main(["import", str(WALK), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "trochanter, thigh, shank" in err and err.count("\n") == 1 and not out.exists()
    assert main(["import", str(WALK), "--map", mapping, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "forward speed removed: +1.23" in text and "119 fields of 20 ms" in text
    tr = load_trace(out)
    assert tr.n_fields == 119 and tr.marker_names[:3] == ("trochanter", "thigh", "shank")


def test_shipped_recording_has_its_licence_beside_it():
    """The Apache-2.0 licence and OpenSim's notice travel with the recording."""
    assert "Apache License" in (WALK.parent / "LICENSE-Apache-2.0.txt").read_text()
    assert "OpenSim" in (WALK.parent / "NOTICE").read_text()
    assert "Apache" in (WALK.parent / "README.md").read_text()


@pytest.mark.committed_data
def test_tutorial_design_step_on_shipped_recording(tmp_path, capsys):
    """Step 7: the plan designed for the shipped recording fits 20 ms and the rig's own run names
    every marker right in at least 99 % of the fields (the tutorial says 100 %)."""
    tutorial = (DOCS / "tutorial.md").read_text()
    assert "fir-rig plan design --trace walk.npz --out walk-plan.toml" in tutorial
    walk, plan = tmp_path / "walk.npz", tmp_path / "walk-plan.toml"
    assert main(["import", str(WALK), "--map", "trochanter=R.TH1,thigh=R.Knee,shank=R.SH1",
                 "--out", str(walk), "--json"]) == 0
    assert main(["plan", "design", "--trace", str(walk), "--out", str(plan)]) == 0
    capsys.readouterr()
    assert main(["plan", "check", str(plan)]) == 0
    capsys.readouterr()
    assert main(["run", "--trace", str(walk), "--plan", str(plan), "--json"]) == 0
    import json
    run = json.loads(capsys.readouterr().out)
    assert run["overruns"] == 0 and len(run["markers"]) == 6
    assert all(m["correct_rate"] >= 0.99 for m in run["markers"].values())


@pytest.mark.committed_data
def test_tutorial_optimise_and_helper_commands_run_as_written(tmp_path, capsys, monkeypatch):
    """Step 7's plan optimise on the shipped recording and its helper example on the synthetic
    gait run as printed: the optimised plan meets 99 % within 20 ms no slower than the designed
    one, and the helper to stick on is proposed, written on a new trace, and named right there."""
    tutorial = (DOCS / "tutorial.md").read_text()
    cmds = ["fir-rig plan optimise walk-plan.toml --trace walk.npz --out walk-fast.toml "
            "--evaluations 100 --figure front.png",
            "fir-rig gait --seconds 4 --seed 1 --out gait4.npz",
            "fir-rig plan design --trace gait4.npz --helper-trace gait4-helper.npz "
            "--out gait4-plan.toml",
            "fir-rig run --trace gait4-helper.npz --plan gait4-plan.toml --json"]
    for c in cmds:
        assert c in " ".join(tutorial.replace("\\\n", " ").split()), c
    monkeypatch.chdir(tmp_path)
    assert main(["import", str(WALK), "--map", "trochanter=R.TH1,thigh=R.Knee,shank=R.SH1",
                 "--out", "walk.npz"]) == 0
    assert main(["plan", "design", "--trace", "walk.npz", "--out", "walk-plan.toml"]) == 0
    capsys.readouterr()
    assert main(cmds[0].split()[1:]) == 0
    out = capsys.readouterr().out
    assert "meets 99% within 20 ms" in out and (tmp_path / "front.png").is_file()
    from fir.plan import load_plan
    from fir.design import worst_case_ns
    from vme_sim.costs import CostTable
    assert worst_case_ns(load_plan("walk-fast.toml"), CostTable()) <= \
        worst_case_ns(load_plan("walk-plan.toml"), CostTable())
    assert main(cmds[1].split()[1:]) == 0
    gait = (tmp_path / "gait4.npz").read_bytes()
    assert main(["plan", "design", "--trace", "gait4.npz", "--out", "plain.toml"]) == 0
    assert main(cmds[2].split()[1:]) == 0
    out = capsys.readouterr().out
    assert "STICK A MARKER ON: shank_malleolus_50" in out and "wrote gait4-helper.npz" in out
    # a new trace with the marker added, the given one unchanged; the plan faster than without
    assert (tmp_path / "gait4.npz").read_bytes() == gait
    assert load_trace("gait4-helper.npz").marker_names == \
        (*load_trace("gait4.npz").marker_names, "shank_malleolus_50")
    assert worst_case_ns(load_plan("gait4-plan.toml"), CostTable()) < \
        worst_case_ns(load_plan("plain.toml"), CostTable())
    assert "To stick on the body" in (tmp_path / "gait4-plan.toml").read_text()
    assert main(cmds[3].split()[1:]) == 0
    import json
    run = json.loads(capsys.readouterr().out)
    assert run["overruns"] == 0 and "shank_malleolus_50" in run["markers"]
    assert all(m["correct_rate"] >= 0.99 for m in run["markers"].values())
