"""``fir-rig plan check PLAN``: a search plan's worst case against the 20 ms budget, without video."""

from __future__ import annotations

import argparse
import sys

from vme_sim.costs import CostTable
from vme_sim.video import FIELD_NS

from ..check import PlanCheck, check_plan
from ..plan import builtin_plans, load_plan
from .common import UsageError, add_cost_option, cost_table, print_json

__all__ = ["register", "report"]

_NS_PER_MS = 1_000_000


def register(subparsers) -> None:
    """Add ``plan`` (with its ``check`` subcommand) to the ``fir-rig`` parser."""
    p = subparsers.add_parser(
        "plan", help="inspect search plans (worst-case check against the field budget)",
        description="Inspect FIR search plans.")
    sub = p.add_subparsers(dest="plan_command", metavar="SUBCOMMAND",
                           parser_class=type(p))
    c = sub.add_parser(
        "check", help="worst-case probes, centres and time of one field, without video",
        description="Worst-case operation counts of one field for a search plan, converted to "
                    "time with the host's cost table and compared with the 20 ms field time; "
                    "also whether the lattice spacing can miss a marker and which matrices can "
                    "leave the picture.")
    c.add_argument("plan", metavar="PLAN",
                   help=f"a built-in plan name ({', '.join(builtin_plans())}) or a TOML file")
    c.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_cost_option(c)
    c.set_defaults(func=_run)
    p.set_defaults(func=_no_subcommand)


def _no_subcommand(args: argparse.Namespace) -> int:
    raise UsageError("say what to do with the plan: 'fir-rig plan check PLAN'")


def report(check: PlanCheck, costs: CostTable, budget_ns: int = FIELD_NS) -> dict:
    """The JSON report of ``plan check``: counts turned into ms with ``costs``."""
    def ms(counts: dict) -> float:
        return sum(n * costs.ns(op) for op, n in counts.items()) / _NS_PER_MS

    worst_ms = ms(check.counts)
    budget_ms = budget_ns / _NS_PER_MS
    per = []
    for m in check.matrices:
        d = m.to_json()
        d["worst_case_ms"] = round(ms(m.counts), 6)
        per.append(d)
    return {
        "plan": check.plan,
        "worst_case_probes": check.worst_case_probes,
        "worst_case_centres": check.worst_case_centres,
        "worst_case_counts": dict(check.counts),
        "worst_case_ms": round(worst_ms, 6),
        "budget_ms": budget_ms,
        "fits": worst_ms <= budget_ms,
        "spacing_ok": check.spacing_ok,
        "leaves_picture": list(check.leaves_picture),
        "leaves_picture_unchecked": list(check.unchecked_leaves),
        "chords_may_leave": list(check.chords_may_leave),
        "costs_ms": costs.as_ms(),
        "matrices": per,
    }


def _run(args: argparse.Namespace) -> int:
    costs = cost_table(args)
    try:
        plan = load_plan(args.plan)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    rep = report(check_plan(plan), costs)
    if args.json:
        print_json(rep)
        return 0
    out = sys.stdout
    out.write(f"plan {rep['plan']}: worst case {rep['worst_case_probes']} probes, "
              f"{rep['worst_case_centres']} centres, {rep['worst_case_ms']:.2f} ms of "
              f"{rep['budget_ms']:g} ms -> {'fits' if rep['fits'] else 'DOES NOT FIT'}\n")
    out.write(f"{'matrix':<14}{'shape':<11}{'points':>7}{'centres':>8}{'ms':>8}  "
              f"{'spacing':<8}{'leaves':<7}\n")
    for m in rep["matrices"]:
        cen = m["counts"].get("centre", 0)
        out.write(f"{m['name']:<14}{m['shape']:<11}{m['points']:>7}{cen:>8}"
                  f"{m['worst_case_ms']:>8.2f}  {'ok' if m['spacing_ok'] else 'SPARSE':<8}"
                  f"{('yes' + ('' if m['bounds_check'] else '!')) if m['leaves_picture'] else 'no':<7}\n")
    if not rep["spacing_ok"]:
        out.write("warning: a lattice spacing exceeds the covering limit; markers can be missed\n")
    if rep["leaves_picture_unchecked"]:
        out.write("warning: matrices can leave the picture without boundary checks "
                  f"(bus error possible): {', '.join(rep['leaves_picture_unchecked'])}\n")
    return 0
