#!/usr/bin/env python3
"""How long ``fir-rig render`` takes to draw 100 fields into a GIF, as a teacher waits for it.

The command, exactly as a user types it::

    fir-rig render --trace traces/gait_seed0.npz --plan gait6 --out walk.gif [--chords]

runs ``--repeat`` times (after one warm-up) in a fresh Python process each, so imports, the
rig's run, the drawing and the GIF's writing are all counted.  Each run gives its wall time
and the CPU time of its process (user + system, from ``os.wait4``): on a shared machine the
wall time grows with the other work, the CPU time much less.  With ``--base DIR`` the same
command runs from another source tree (for example ``git archive <commit> | tar -x -C DIR``
of an earlier commit), one run of each tree after the other within a repetition, so a busy
moment slows both alike.  Figures are medians.

The machine is part of the result: the CPU model, the CPUs this process may use and the load
average before and after.

Run from the repository root with the project installed::

    python benchmarks/render_bench.py                       # 3 repetitions
    python benchmarks/render_bench.py --base /tmp/fir-base --repeat 5 --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import cpu_model

HERE = Path(__file__).resolve().parents[1]
TRACE = HERE / "traces" / "gait_seed0.npz"


def _once(tree: Path, out: Path, fields: int, chords: bool) -> tuple[float, float]:
    """Wall and CPU seconds of one ``fir-rig render`` in a new process from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    argv = [sys.executable, "-c", "import sys; from fir.cli.main import main; "
            "sys.exit(main(sys.argv[1:]))", "render", "--trace", str(TRACE), "--plan", "gait6",
            "--fields", f"0:{fields}", "--out", str(out)] + (["--chords"] if chords else [])
    t = time.perf_counter()
    proc = subprocess.Popen(argv, env=env, cwd=tempfile.gettempdir(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"render from {tree} failed ({proc.returncode}): {err.strip()[-300:]}")
    return wall, usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fields", type=int, default=100, help="fields drawn, 10..200 (default 100)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions, 1..20 (default 3)")
    ap.add_argument("--chords", action="store_true", help="render with --chords")
    ap.add_argument("--base", type=Path, default=None, metavar="DIR",
                    help="a source tree (with fir/ and vme_sim/) of an earlier version to "
                         "time the same command against")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = ap.parse_args(argv)
    if not 10 <= a.fields <= 200:
        ap.error(f"--fields must be 10..200, got {a.fields}")
    if not 1 <= a.repeat <= 20:
        ap.error(f"--repeat must be 1..20, got {a.repeat}")
    if a.base is not None and not (a.base / "fir" / "cli" / "main.py").is_file():
        ap.error(f"--base {a.base}: no fir/cli/main.py there")
    trees = {"this": HERE} | ({"before": a.base.resolve()} if a.base is not None else {})
    load0 = os.getloadavg()
    got: dict[str, dict[str, list[float]]] = {k: {"wall_s": [], "cpu_s": []} for k in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(a.repeat + 1):
            for name, tree in trees.items():
                wall, cpu = _once(tree, Path(tmp) / f"{name}.gif", a.fields, a.chords)
                if rep:                                   # the first round warms the caches
                    got[name]["wall_s"].append(wall)
                    got[name]["cpu_s"].append(cpu)
                print(f"  {name}: {wall:.2f} s wall, {cpu:.2f} s CPU"
                      + ("" if rep else " (warm-up)"), file=sys.stderr)
    out = {"command": f"fir-rig render --trace traces/gait_seed0.npz --plan gait6 --fields "
                      f"0:{a.fields} --out walk.gif" + (" --chords" if a.chords else ""),
           "cpu": cpu_model(), "cpus_allowed": len(os.sched_getaffinity(0))
           if hasattr(os, "sched_getaffinity") else os.cpu_count(),
           "load_before": [round(v, 2) for v in load0],
           "load_after": [round(v, 2) for v in os.getloadavg()], "repeat": a.repeat,
           "trees": {k: str(v) for k, v in trees.items()},
           "median": {k: {m: round(statistics.median(v), 2) for m, v in d.items()}
                      for k, d in got.items()}}
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    print(out["command"])
    print(f"machine: {out['cpu']}, {out['cpus_allowed']} CPUs; load {out['load_before']} "
          f"before, {out['load_after']} after")
    for k, d in out["median"].items():
        print(f"  {k:<7} {d['wall_s']:6.2f} s wall  {d['cpu_s']:6.2f} s CPU  "
              f"(median of {a.repeat}; {trees[k]})")
    if "before" in out["median"]:
        m = out["median"]
        print(f"  this / before: {m['this']['cpu_s'] / m['before']['cpu_s']:.2f} of the CPU time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
