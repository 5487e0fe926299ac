"""Claim of section 3.4: limited matrices stop the search when a marker is not visible.

"By limiting the size of the matrices a situation is achieved in which the search for a
marker stops when the marker is temporarily not visible in a field."

On the rig: the gait scene with one marker of the middle of the chain (the shank) hidden for
a stretch of fields, analysed by FIR with ``gait6``.  In every field where it is hidden the
shank's triangle is scanned to its last point, nothing white is found, and the field's search
ends there (the markers anchored below it are not looked for in that field); the field costs no
more than the plan's worst case and ends before its deadline, and the next field starts again
from the top.  The count that matters is measured, not assumed: the probes the program spent in
the hidden marker's matrix, the field's virtual time, its overrun flag, and how many fields after
the shank is visible again it is found.

For contrast the same run with the shank's triangle *not* limited: stretched (same apex and
angle) to ``long_rows`` field lines, most of the picture below the thigh.  When the shank is
hidden that matrix is not exhausted quickly: it runs into the deadline or, worse, finds another
marker below and takes it for the shank.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 3.4.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from vme_sim.scene.disturb import DisturbedScene, Hide
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_NS

from ..check import check_plan
from ..matrix import build_matrix
from ..plan import Plan, load_plan
from ..program import FirProgram
from .claims import Claim, Rule
from .context import Context
from .film import Film, film_rig
from .figsave import save_figure
from .tracking import classify_first

__all__ = ["TITLE", "with_shape", "plan_worst_ns", "hidden_run", "HIDDEN_RULE", "run"]

TITLE = "a hidden marker stops the search of a limited matrix (3.4)"

MARKER = "shank"
HIDE_S = (0.4, 0.8)
"""The shank is hidden from 0.4 s to 0.8 s (20 fields)."""


def with_shape(plan: Plan, name: str, shape, order: str | None = None) -> Plan:
    """``plan`` with the matrix of marker ``name`` given another ``shape`` and scan ``order``.

    The lattice stays; ``order`` None keeps the matrix's own.
    """
    i = next((j for j, m in enumerate(plan.matrices) if name in m.markers), None)
    if i is None:
        raise ValueError(f"name must be a marker of plan {plan.name!r}, got {name!r}")
    m = plan.matrices[i]
    order = m.order if order is None else order
    spec = replace(m, shape=shape, order=order,
                   matrix=build_matrix(shape, m.lattice, order, plan.aspect))
    return replace(plan, name=f"{plan.name}-{name}-changed",
                   matrices=plan.matrices[:i] + (spec,) + plan.matrices[i + 1:])


def plan_worst_ns(plan: Plan, costs) -> int:
    """The plan's worst case in ns: every point scanned, every centre and check charged."""
    return sum(n * costs.ns(op) for op, n in check_plan(plan).counts.items())


def hidden_run(plan: Plan, costs, fields: int, seed: int, *,
               film: Film | None = None) -> dict[str, Any]:
    """Run ``plan`` on the gait scene with the shank hidden; what the hidden fields cost.
    The rig films through ``film`` if given."""
    scene = DisturbedScene(GaitScene(seed=seed), hide=[Hide(MARKER, *HIDE_S)], seed=seed)
    recs = list(film_rig(film, scene, costs=costs, seed=seed).run(FirProgram(plan), fields))
    points = next(m.points for m in check_plan(plan).matrices if MARKER in m.markers)
    states = classify_first(recs, MARKER)
    hidden = [r for r in recs if r.truth.get(MARKER) is None]
    first_hidden = states.find(".")
    reappear = next((i for i in range(first_hidden, len(states)) if states[i] != "."), None)
    found = states.find("R", reappear) if reappear is not None else -1
    return {
        "plan": plan.name, "matrix_points": points, "fields": fields,
        "hidden_fields": len(hidden),
        "hidden_probes_in_matrix_max": max(r.result["markers"][MARKER]["probes"] for r in hidden),
        "hidden_time_ms_max": max(r.time_used_ns for r in hidden) / 1e6,
        "hidden_overruns": sum(r.overrun for r in hidden),
        "hidden_wrong": sum(1 for r in hidden if r.result["centres"].get(MARKER) is not None),
        "plan_worst_ms": plan_worst_ns(plan, costs) / 1e6,
        "budget_ms": FIELD_NS / 1e6,
        "reappear_field": reappear,
        "found_again_after": None if found < 0 else found - reappear,
        "time_ms": [r.time_used_ns / 1e6 for r in recs],
        "states": states,
    }


def _stops(d: dict) -> bool:
    return (d["hidden_fields"] > 0 and d["hidden_probes_in_matrix_max"] <= d["matrix_points"]
            and d["hidden_overruns"] == 0 and d["hidden_wrong"] == 0
            and d["found_again_after"] is not None and d["found_again_after"] <= 1)


HIDDEN_RULE = Rule.holds(
    "reproduced when, in every field where the marker is hidden, its matrix is scanned to its "
    "end and no further (probes at most the matrix's points), nothing else is taken for it, no "
    "such field overruns its 20 ms, and the marker is found again at most one field after it is "
    "visible again", lambda d: _stops(d["limited"]))


def _figure(ctx: Context, lim: dict, long: dict) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    k = range(len(lim["time_ms"]))
    hidden = [i for i, s in enumerate(lim["states"]) if s == "."]
    if hidden:
        ax.axvspan(hidden[0] - 0.5, hidden[-1] + 0.5, color="0.88",
                   label=f"{MARKER} hidden")
    ax.plot(k, lim["time_ms"], "-", color="tab:blue",
            label=f"gait6: {MARKER} triangle of {lim['matrix_points']} points")
    ax.plot(k, long["time_ms"], "-", color="tab:red",
            label=f"{MARKER} triangle stretched to {long['matrix_points']} points")
    ax.axhline(lim["budget_ms"], color="black", ls="--", lw=1, label="20 ms budget")
    ax.axhline(lim["plan_worst_ms"], color="tab:blue", ls=":", lw=1,
               label=f"gait6 worst case {lim['plan_worst_ms']:.1f} ms")
    ax.set_xlabel("field (20 ms each)")
    ax.set_ylabel("analysis time of the field (ms)")
    ax.set_title("Section 3.4: a hidden marker ends the search of a limited matrix")
    ax.set_ylim(0, max(lim["budget_ms"], max(long["time_ms"])) * 1.15)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3)
    return save_figure(ctx, fig, "hidden_marker.png",
                       f"Virtual analysis time of every field with the {MARKER} hidden in the "
                       f"grey stretch: with gait6's limited triangle (blue) and with the "
                       f"triangle stretched over the picture below the thigh (red).")


def run(ctx: Context) -> list[Claim]:
    """Hide the shank; measure the fields with gait6 and with an unlimited shank matrix."""
    fields = ctx.pick(100, 50)
    plan = load_plan("gait6")
    spec = next(m for m in plan.matrices if MARKER in m.markers)
    long_rows = 120
    long_plan = with_shape(plan, MARKER, replace(spec.shape, length=long_rows))
    lim = hidden_run(plan, ctx.costs, fields, ctx.seed, film=ctx.film)
    long = hidden_run(long_plan, ctx.costs, fields, ctx.seed, film=ctx.film)
    ctx.scene["hidden"] = {"marker": MARKER, "hidden_s": list(HIDE_S), "fields": fields,
                           "long_rows": long_rows, "seed": ctx.seed}
    fig = _figure(ctx, lim, long)
    again = lim["found_again_after"]
    again_text = ("never" if again is None else "in the first field it is visible again" if again == 0
                  else f"{again} fields after it is visible again")
    return [Claim(
        id="hidden-marker-stops",
        claim="Limiting the size of the matrices makes the search for a marker stop when the "
              "marker is temporarily not visible in a field.",
        section="3.4",
        paper="the search for a marker stops when it is temporarily not visible",
        emulator=(f"{lim['hidden_fields']} fields with the {MARKER} hidden: at most "
                  f"{lim['hidden_probes_in_matrix_max']} of its {lim['matrix_points']} points "
                  f"scanned, at most {lim['hidden_time_ms_max']:.1f} ms a field, "
                  f"{lim['hidden_overruns']} overruns; found again {again_text}; unlimited "
                  f"({long['matrix_points']} points): {long['hidden_overruns']} overruns, "
                  f"another marker taken in {long['hidden_wrong']} fields"),
        rule=HIDDEN_RULE,
        note=(f"{fields} fields of the gait scene (seed {ctx.seed}) with the {MARKER} hidden "
              f"from {HIDE_S[0]:g} to {HIDE_S[1]:g} s, FIR with gait6 through the rig and the "
              f"cost table. In a field where it is hidden the {MARKER}'s triangle "
              f"({lim['matrix_points']} points) is scanned to its end, nothing white is found, "
              f"and the field's search ends: the markers anchored below it are not looked for "
              f"in that field, which costs at most {lim['hidden_time_ms_max']:.1f} ms (the "
              f"plan's worst case is {lim['plan_worst_ms']:.1f} ms of 20). The next field starts "
              f"again from the fixed first matrix, so the {MARKER} is found again "
              f"{again_text}. Stretched to {long_rows} field lines ({long['matrix_points']} "
              f"points, worst case {long['plan_worst_ms']:.1f} ms), the same triangle is not "
              f"exhausted before it reaches other markers: in {long['hidden_wrong']} of the "
              f"{long['hidden_fields']} hidden fields it took another marker for the {MARKER}, "
              f"at most {long['hidden_time_ms_max']:.1f} ms a field, {long['hidden_overruns']} "
              f"overruns."),
        data={"limited": {k: v for k, v in lim.items() if k not in ("time_ms", "states")},
              "unlimited": {k: v for k, v in long.items() if k not in ("time_ms", "states")}},
        figures=(fig,))]
