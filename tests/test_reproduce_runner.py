"""The whole reproduction runs, writes its files, and follows the cost table."""

import json

import pytest

from vme_sim.costs import CostTable

from fir.reproduce.claims import STATUSES
from fir.reproduce.context import Context
from fir.reproduce.runner import EXPERIMENTS, reproduce


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    return out, reproduce(out, quick=True)


def test_every_experiment_gives_claims_with_honest_statuses(quick_run):
    """Each claim has the required keys and one of the three statuses."""
    out, results = quick_run
    claims = results["claims"]
    ids = [c["id"] for c in claims]
    assert len(ids) == len(set(ids)) >= len(EXPERIMENTS)
    for c in claims:
        assert {"id", "claim", "paper", "emulator", "status", "rule", "note"} <= set(c)
        assert c["rule"].strip()
        assert c["status"] in STATUSES
        assert c["note"].strip()
    assert results["costs_ms"]["probe"] == 0.1


def test_files_written_and_figures_exist(quick_run):
    """report.md and results.json are written, and every figure named in them exists."""
    out, results = quick_run
    written = json.loads((out / "results.json").read_text())
    assert [(c["id"], c["status"], c["emulator"]) for c in written["claims"]] == \
        [(c["id"], c["status"], c["emulator"]) for c in results["claims"]]
    report = (out / "report.md").read_text()
    for name in results["figures"]:
        assert (out / name).stat().st_size > 1000, name
        assert f"]({name})" in report
    for c in results["claims"]:
        for name in c["figures"]:
            assert name in results["figures"]


def test_cost_table_moves_the_figures(tmp_path):
    """With probe = 0.05 ms the budget claim says 400 points and the capacity doubles."""
    base = reproduce(tmp_path / "a", only=("budget", "capacity"), quick=True)
    fast = reproduce(tmp_path / "b", costs=CostTable.parse("probe=0.05"), only=("budget", "capacity"),
                     quick=True)
    b0 = {c["id"]: c for c in base["claims"]}
    b1 = {c["id"]: c for c in fast["claims"]}
    assert b0["budget-points"]["data"]["measured_budget_probes"] == [200, 200]
    assert b1["budget-points"]["data"]["measured_budget_probes"] == [400, 400]
    assert b0["budget-points"]["status"] == "reproduced"
    assert b1["budget-points"]["status"] == "differs"
    a0 = b0["capacity-arithmetic"]["data"]["area_fraction_3_markers_d2"]
    a1 = b1["capacity-arithmetic"]["data"]["area_fraction_3_markers_d2"]
    assert a1 == pytest.approx(2 * a0)
    w0 = b0["capacity-search"]["data"]["systematic_worst_case"]
    w1 = b1["capacity-search"]["data"]["systematic_worst_case"]
    assert w1[3] > 1.8 * w0[3]


def test_jobs_change_nothing_but_the_timings(tmp_path):
    """Two processes write the results and report one process writes, merged in report order."""
    from fir.reproduce.runner import result_differences

    only = ("hidden", "budget", "startpoint")
    one = reproduce(tmp_path / "one", only=only, quick=True, jobs=1)
    two = reproduce(tmp_path / "two", only=only, quick=True, jobs=2)
    assert result_differences(one, two) == []
    assert [c["id"] for c in two["claims"]] == [c["id"] for c in one["claims"]]
    assert list(two["experiment_seconds"]) == list(only)
    assert (tmp_path / "one" / "report.md").read_bytes() == \
        (tmp_path / "two" / "report.md").read_bytes()
    assert sorted(p.name for p in (tmp_path / "one").iterdir()) == \
        sorted(p.name for p in (tmp_path / "two").iterdir())


def test_split_experiment_gives_the_same_files_on_any_number_of_processes(tmp_path):
    """capacity's parts spread over three processes give the results and report of one."""
    from fir.reproduce import capacity
    from fir.reproduce.runner import result_differences

    one = reproduce(tmp_path / "one", only=("capacity",), quick=True, jobs=1)
    three = reproduce(tmp_path / "three", only=("capacity",), quick=True, jobs=3)
    assert len(capacity.parts(Context(CostTable(), tmp_path, quick=True))) > 3
    assert result_differences(one, three) == []
    assert (tmp_path / "one" / "report.md").read_bytes() == \
        (tmp_path / "three" / "report.md").read_bytes()


def test_context_part_takes_a_given_part_and_computes_a_missing_one(tmp_path):
    """Context.part hands back a part computed elsewhere and computes only the others."""
    asked = []

    def compute(ctx, key):
        asked.append(key)
        return f"computed {key}"

    ctx = Context(CostTable(), tmp_path, parts={"a": "given a"})
    assert ctx.part("a", compute) == "given a"
    assert ctx.part("b", compute) == "computed b"
    assert asked == ["b"]


def test_result_differences_finds_a_changed_number():
    """The check of two runs is exact: one float changed in a claim's data is reported."""
    from fir.reproduce.runner import result_differences

    a = {"claims": [{"id": "x", "data": {"v": 0.1}}], "experiment_seconds": {"x": 1.0}}
    b = {"claims": [{"id": "x", "data": {"v": 0.1 + 1e-17 + 1e-16}}],
         "experiment_seconds": {"x": 2.0}}
    assert result_differences(a, dict(a, experiment_seconds={"x": 9.0})) == []
    assert result_differences(a, b) == ["results.claims[0].data.v: 0.1 != 0.10000000000000012"]


def test_jobs_out_of_range_is_refused():
    """jobs is a whole number from 1 to MAX_JOBS, checked before any work."""
    from fir.reproduce.runner import MAX_JOBS

    for bad in (0, MAX_JOBS + 1, 1.5, True):
        with pytest.raises(ValueError, match="jobs"):
            reproduce("/nonexistent/never-made", jobs=bad)


class _DeadPool:
    """A stand-in for the process pool whose every chunk comes back from a worker that died."""

    def __init__(self, workers, setup, payload):
        self.closed = False

    def submit(self, work, chunk):
        import concurrent.futures as cf
        from concurrent.futures.process import BrokenProcessPool
        f = cf.Future()
        f.set_exception(BrokenProcessPool("A child process terminated abruptly"))
        return f

    def close(self):
        self.closed = True


def test_a_worker_that_dies_under_jobs_is_one_line_and_no_output(tmp_path, monkeypatch, capsys):
    """A --jobs worker killed mid-run (out of memory, say) ends reproduce with exit 1, one line
    naming what happened, and no --out folder; not a BrokenProcessPool traceback."""
    import fir.sweep.engine
    from fir.cli.main import main

    monkeypatch.setattr(fir.sweep.engine, "LocalEngine", _DeadPool)
    out = tmp_path / "never"
    code = main(["reproduce", "--quick", "--only", "hidden,budget", "--jobs", "2",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and "worker process died" in err and "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
