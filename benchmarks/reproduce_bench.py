#!/usr/bin/env python3
"""Wall and CPU time of ``fir-rig reproduce``, and a check that two runs wrote the same results.

Timing (the default): runs ``fir-rig reproduce`` as a fresh process, as a user runs it, ``--repeat``
times for each ``--jobs`` value given (default ``1`` and the command's own default, every usable
CPU), each into a temporary folder, one after the other.  For each run it records the wall time,
the CPU time of the command and every process it waited for (its experiment processes
included, from ``os.wait4``), and the 1-minute load average before and after; a run whose load
average exceeded the CPUs this process may use is flagged ``contended`` (others had the cores
too, so its wall time is not that of a quiet machine).  Every run's ``results.json`` and
``report.md`` are compared with the first run's (:func:`compare`): the timings say nothing
unless every run computed the same thing.

Checking (``--compare OLD NEW``): compares two output folders of ``fir-rig reproduce`` made on
this machine: ``results.json`` key by key, every number exactly (one machine, so floats must be
equal; across machines they need not be), leaving out only ``experiment_seconds``; and
``report.md`` byte for byte.  Exit status 1 and every difference listed when they differ.

``--base DIR`` times another tree instead (a copy of an older commit's ``fir/`` and
``vme_sim/``, put first on the command's ``PYTHONPATH``), for a before-and-after on one machine;
``--keep DIR`` keeps the first run's output for a later ``--compare``.

Run from the repository root with the project installed:
``python benchmarks/reproduce_bench.py [--repeat 3] [--jobs 1,default] [--quick] [--json]``
or ``python benchmarks/reproduce_bench.py --compare OLD_DIR NEW_DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fir.reproduce.runner import result_differences

def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def compare(old: Path, new: Path) -> list[str]:
    """Every difference between two reproduction folders (empty when they agree), timings aside."""
    a = json.loads((Path(old) / "results.json").read_text())
    b = json.loads((Path(new) / "results.json").read_text())
    out = result_differences(a, b)
    if (Path(old) / "report.md").read_bytes() != (Path(new) / "report.md").read_bytes():
        out.append("report.md differs")
    return out


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _proc_table() -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, CPU seconds the process itself used), from /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                text = f.read().decode(errors="replace")
        except OSError:                  # gone in the meantime
            continue
        rest = text[text.rindex(")") + 2:].split()
        out[int(name)] = (int(rest[1]), (int(rest[11]) + int(rest[12])) / tick)
    return out


def _tree(root: int, table: dict[int, tuple[int, float]]) -> set[int]:
    kids: dict[int, list[int]] = {}
    for pid, (ppid, _) in table.items():
        kids.setdefault(ppid, []).append(pid)
    todo, seen = [root], set()
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo += kids.get(p, [])
    return seen


def _run(args: list[str], out: Path, base: Path | None = None) -> dict[str, Any]:
    """One ``fir-rig reproduce`` in a fresh process: wall and CPU time of its process tree.

    The CPU time is the sum over the command and every process under it (the fork server and
    the experiment processes, which the command itself never waits for, so that its own
    resource usage leaves them out) of what each had used itself when last seen; the tree is
    read from /proc every 0.1 s, so each process's last 0.1 s at most is missed.  A command
    with no process under it is timed exactly, from its own resource usage.
    """
    cmd = [sys.executable, "-m", "fir.cli.main", "reproduce", "--out", str(out), *args]
    env = dict(os.environ)
    if base is not None:          # the other tree's packages before the installed ones
        env["PYTHONPATH"] = os.pathsep.join([str(base), *filter(None, [env.get("PYTHONPATH")])])
    before = _load()
    last: dict[int, float] = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        # started in the output's parent folder: "-m" puts the working folder first on the
        # path, which must not be a source tree other than the one timed
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=env,
                                cwd=out.parent)
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            table = _proc_table()
            for p in _tree(proc.pid, table):
                last[p] = table[p][1]
            time.sleep(0.1)
        wall = time.perf_counter() - t0
        proc.returncode = code = os.waitstatus_to_exitcode(status)
        if code != 0:
            err.seek(0)
            text = err.read().decode(errors="replace").strip()
            raise SystemExit(f"{' '.join(cmd)} exited with {code}: {text[-2000:]}")
    if len(last) <= 1:            # no process under it: its own usage, exactly
        last[proc.pid] = usage.ru_utime + usage.ru_stime
    after = _load()
    return {"wall_s": round(wall, 2), "cpu_s": round(sum(last.values()), 2),
            "processes": len(last), "load_before": before, "load_after": after,
            "contended": max(before, after) > _cpus()}


def _summary(runs: list[dict]) -> dict[str, Any]:
    def three(key):
        xs = sorted(r[key] for r in runs)
        return {"min": xs[0], "median": round(statistics.median(xs), 2), "max": xs[-1]}
    return {"wall_s": three("wall_s"), "cpu_s": three("cpu_s"), "runs": runs}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--compare", nargs=2, metavar=("OLD", "NEW"), type=Path,
                    help="compare two output folders and exit (1 if they differ)")
    ap.add_argument("--repeat", type=int, default=3, help="runs for each --jobs value (1..20)")
    ap.add_argument("--jobs", default="1,default",
                    help="comma-separated --jobs values to time; 'default' leaves the flag out")
    ap.add_argument("--quick", action="store_true", help="time 'fir-rig reproduce --quick'")
    ap.add_argument("--base", type=Path, default=None,
                    help="time the source tree in this folder (a copy of another commit, with "
                         "fir/ and vme_sim/) instead of the installed one")
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the first run's output in this folder (for a later --compare)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    if a.compare:
        diffs = compare(*a.compare)
        for d in diffs[:200]:
            print(d)
        print(f"{len(diffs)} difference(s)" if diffs else "same results and report")
        return 1 if diffs else 0
    if not 1 <= a.repeat <= 20:
        ap.error(f"--repeat must be 1..20, got {a.repeat}")
    jobs = [j.strip() for j in a.jobs.split(",") if j.strip()]
    for j in jobs:
        if j != "default" and not (j.isdigit() and 1 <= int(j) <= 64):
            ap.error(f"--jobs: {j!r} is neither a whole number 1..64 nor 'default'")
    extra = ["--quick"] if a.quick else []
    if a.base is not None and not (a.base / "fir" / "reproduce").is_dir():
        ap.error(f"--base: {a.base} holds no fir/reproduce")
    out: dict[str, Any] = {"cpus": _cpus(), "quick": a.quick, "repeat": a.repeat,
                           "base": None if a.base is None else str(a.base),
                           "python": sys.version.split()[0], "by_jobs": {}}
    with tempfile.TemporaryDirectory(prefix="reproduce-bench-") as tmp:
        first = None
        for j in jobs:
            runs = []
            for i in range(a.repeat):
                dest = Path(tmp) / f"jobs-{j}-{i}"
                args = extra + ([] if j == "default" else ["--jobs", j])
                print(f"fir-rig reproduce {' '.join(args)} (run {i + 1}/{a.repeat})",
                      file=sys.stderr)
                r = _run(args, dest, a.base)
                if first is None:
                    first = dest
                else:
                    diffs = compare(first, dest)
                    r["same_as_first"] = not diffs
                    if diffs:
                        print(f"  differs from the first run: {diffs[:3]}", file=sys.stderr)
                    shutil.rmtree(dest)
                runs.append(r)
                print(f"  {r['wall_s']} s wall, {r['cpu_s']} s CPU, load "
                      f"{r['load_before']} -> {r['load_after']}", file=sys.stderr)
            out["by_jobs"][j] = _summary(runs)
        if a.keep is not None and first is not None:
            shutil.copytree(first, a.keep, dirs_exist_ok=True)
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        for j, s in out["by_jobs"].items():
            w, c = s["wall_s"], s["cpu_s"]
            print(f"--jobs {j}: wall {w['min']} / {w['median']} / {w['max']} s, CPU "
                  f"{c['min']} / {c['median']} / {c['max']} s (min / median / max of "
                  f"{len(s['runs'])}); contended runs: {sum(r['contended'] for r in s['runs'])}")
    same = all(r.get("same_as_first", True) for s in out["by_jobs"].values() for r in s["runs"])
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
