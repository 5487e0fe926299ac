"""Tests of 'fir-rig plan check': table, JSON, cost option and one-line errors."""

import json

import pytest

from fir.cli.main import main

SMALL = '''name = "small"
[[matrix]]
marker = "a"
shape = "rectangle"
height = 10
width = 10
offset = [50, 100]
'''


def test_plan_check_json_exact(tmp_path, capsys):
    """JSON output of a small plan: 9 probes, 1 centre, 0.9 + 0.5 ms of 20 ms."""
    f = tmp_path / "small.toml"
    f.write_text(SMALL)
    assert main(["plan", "check", str(f), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["worst_case_probes"] == 9 and rep["worst_case_centres"] == 1
    assert rep["worst_case_ms"] == pytest.approx(1.4) and rep["budget_ms"] == 20.0
    assert rep["fits"] and rep["spacing_ok"] and rep["leaves_picture"] == []
    assert rep["matrices"][0]["points"] == 9


def test_plan_check_cost_option(tmp_path, capsys):
    """--cost replaces cost-table entries before the counts are turned into ms."""
    f = tmp_path / "small.toml"
    f.write_text(SMALL)
    assert main(["plan", "check", str(f), "--json", "--cost", "probe=1"]) == 0
    assert json.loads(capsys.readouterr().out)["worst_case_ms"] == pytest.approx(9.5)


def test_plan_check_gait6_table(capsys):
    """The human table of gait6 names every matrix and says it fits."""
    assert main(["plan", "check", "gait6"]) == 0
    out = capsys.readouterr().out
    assert "fits" in out and all(n in out for n in ("trochanter", "thigh", "malleolus", "foot"))


def test_plan_check_bad_plan_one_line(tmp_path, capsys):
    """A bad plan is one line 'fir-rig plan: error: <file>: <key>: <what>' and exit 2."""
    f = tmp_path / "bad.toml"
    f.write_text(SMALL.replace("height = 10", "height = -1"))
    assert main(["plan", "check", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"fir-rig plan: error: {f}: matrix[0].height: ")


def test_plan_check_unknown_plan_and_bad_cost(capsys):
    """An unknown plan name and a bad --cost are one-line errors with exit 2."""
    assert main(["plan", "check", "nosuchplan"]) == 2
    assert "nosuchplan" in capsys.readouterr().err
    assert main(["plan", "check", "gait6", "--cost", "probe=x"]) == 2
    assert capsys.readouterr().err.startswith("fir-rig plan: error: --cost")
