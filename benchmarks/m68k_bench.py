"""How fast the 68000 timings run: gait6 on the committed gait trace, 68000 code against the cost table.

Run from the repository root with the project and its m68k extra installed
(``pip install -e '.[m68k]'``)::

    python benchmarks/m68k_bench.py            # 5 repetitions of 200 fields each of three ways
    python benchmarks/m68k_bench.py --json

Two figures, each the median of the repetitions, the three ways timed one after the other within
a repetition so that a busy moment slows all:

* the whole rig (scene, camera, Digimax, Framestore, FIR) with ``Rig(timing=CpuTiming())``
  (``--timing m68k``: FIR's routines one call at a time) and with
  ``Rig(timing=CpuPlanTiming())`` running :class:`fir.cpu_plan.CpuPlanProgram`
  (``--timing m68k-plan``: the whole field by the 68000 plan interpreter), in fields a second
  and as a multiple of real time (50 fields a second), beside the same rig with the cost table;
* the 68000's own work for each: cycles and instructions per field (the same on any machine).

The machine (CPU model, cores) and the load average before and after are printed with the
figures; a load above the number of cores marks the run as contended.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from machine import cpu_model

ROOT = Path(__file__).resolve().parents[1]


def _machine() -> dict:
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5, help="repetitions (default 5)")
    p.add_argument("--fields", type=int, default=200, help="fields a repetition, at most 200")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = p.parse_args(argv)
    from fir.cli.fir_options import load_trace_scene
    from fir.program import FirProgram
    from vme_sim import Rig, RunSummary
    from vme_sim.m68k import available
    if not available():
        print("m68k_bench: the 68000 core is not installed: pip install '.[m68k]'", file=sys.stderr)
        return 2
    from fir.cpu_plan import CpuPlanProgram
    from vme_sim.m68k.interp import CpuPlanTiming
    from vme_sim.m68k.timing import CpuTiming

    scene = load_trace_scene(ROOT / "traces" / "gait_seed0.npz")
    n = min(args.fields, scene.trace.n_fields)
    load_before = os.getloadavg()
    rates = {"cost-table": [], "m68k": [], "m68k-plan": []}
    summary = {}
    ways = (("cost-table", None, FirProgram), ("m68k", CpuTiming(), FirProgram),
            ("m68k-plan", CpuPlanTiming(), CpuPlanProgram))
    for _ in range(args.repeat + 1):          # the first is a warm-up
        for name, timing, make in ways:
            prog = make("gait6")
            s = RunSummary()
            t0 = time.perf_counter()
            for rec in Rig(scene, timing=timing).run(prog, n):
                s.add(rec)
            rates[name].append(n / (time.perf_counter() - t0))
            if timing is not None:
                summary[name] = s.to_json()["cpu"]
    for v in rates.values():
        del v[0]
    load_after = os.getloadavg()
    out = {"machine": _machine(), "load_before": load_before, "load_after": load_after,
           "contended": max(load_before[0], load_after[0]) > (os.cpu_count() or 1),
           "fields": n, "repeat": args.repeat,
           "cost_table_fields_per_s": statistics.median(rates["cost-table"]),
           "m68k_fields_per_s": statistics.median(rates["m68k"]),
           "m68k_fields_per_s_min_max": [min(rates["m68k"]), max(rates["m68k"])],
           "m68k_realtime_factor": statistics.median(rates["m68k"]) / 50,
           "m68k_plan_fields_per_s": statistics.median(rates["m68k-plan"]),
           "m68k_plan_fields_per_s_min_max": [min(rates["m68k-plan"]), max(rates["m68k-plan"])],
           "m68k_plan_realtime_factor": statistics.median(rates["m68k-plan"]) / 50,
           "cpu": summary["m68k"], "cpu_plan": summary["m68k-plan"]}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    m = out["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}; load "
          f"{load_before[0]:.2f} -> {load_after[0]:.2f}" + (" (contended)" if out["contended"] else ""))
    print(f"gait6 on traces/gait_seed0.npz, {n} fields, median of {args.repeat}:")
    print(f"  cost table   {out['cost_table_fields_per_s']:8.0f} fields/s")
    print(f"  68000 code   {out['m68k_fields_per_s']:8.0f} fields/s "
          f"({out['m68k_realtime_factor']:.1f} x real time; min {min(rates['m68k']):.0f}, "
          f"max {max(rates['m68k']):.0f})")
    r = rates["m68k-plan"]
    print(f"  68000 plan   {out['m68k_plan_fields_per_s']:8.0f} fields/s "
          f"({out['m68k_plan_realtime_factor']:.1f} x real time; min {min(r):.0f}, "
          f"max {max(r):.0f})")
    for label, c in (("routines", out["cpu"]), ("plan", out["cpu_plan"])):
        print(f"  68000 work, {label:<8} {c['cycles_per_field']['mean']:.0f} cycles a field (max "
              f"{c['cycles_per_field']['max']}), {c['instructions_per_field']['mean']:.0f} "
              f"instructions")
    return 0


if __name__ == "__main__":
    sys.exit(main())
