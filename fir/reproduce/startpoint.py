"""Claim of section 3.6: where each matrix starts.

"In our case, the motion of one of the markers was small. This marker could be found from a
fixed starting point. The starting point for the search for the other markers was dependent on
the position of the previous marker. The starting point for the new matrix must be far enough
away from the previous marker to avoid a white pixel of that marker being found."

On the rig, with the gait scene and ``gait6``:

* **fixed start.**  The trochanter (the marker that moves little) is searched from a fixed
  rectangle in every field; how often it is found, against its excursion.
* **start far enough.**  The thigh's triangle hangs from the trochanter's centre.  Its top rows
  are skipped (``skip_rows``, the paper's "we skipped a fixed number of matrix rows"), so its
  nearest point is several diameters from the trochanter.  The sweep moves the start towards
  the trochanter, ``skip_rows`` from 0 up, with the triangle scanned in raster order (from its
  top row down, so the first point read is the one nearest the previous marker: the case the
  paper warns of), and counts the fields in which the thigh search returns the trochanter
  instead (the reported centre nearer the trochanter's true centre than the thigh's).  The
  distance of the matrix's nearest point from the trochanter's centre is given in marker
  diameters (physical units).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 3.6, Fig. 4.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from vme_sim.scene.gait import GaitScene

from ..plan import Plan, load_plan
from ..program import FirProgram
from .claims import Claim, Rule
from .context import Context
from .film import Film, film_rig
from .figsave import save_figure
from .hidden import with_shape
from .tracking import classify_first

__all__ = ["TITLE", "nearest_point_d", "start_case", "START_RULE", "run"]

TITLE = "the starting point of each matrix (3.6)"

FIRST, SECOND = "trochanter", "thigh"


def nearest_point_d(plan: Plan, name: str) -> float:
    """Distance, in marker diameters, from the anchor's centre to the nearest point of the
    matrix of marker ``name`` (rows in field lines, columns scaled by the plan's aspect)."""
    m = next(m for m in plan.matrices if name in m.markers)
    r = m.matrix.rows + m.offset[0]
    c = (m.matrix.cols + m.offset[1]) / plan.aspect
    return float(np.hypot(r, c).min() / plan.marker_diameter)


def start_case(plan: Plan, costs, fields: int, seed: int, *,
               film: Film | None = None) -> dict[str, Any]:
    """Run ``plan`` on the gait scene; how the first marker and the second are found.
    The rig films through ``film`` if given."""
    rig = film_rig(film, GaitScene(seed=seed), costs=costs, seed=seed)
    recs = list(rig.run(FirProgram(plan), fields))
    first, second = classify_first(recs, FIRST), classify_first(recs, SECOND)
    m = next(m for m in plan.matrices if SECOND in m.markers)
    return {"plan": plan.name, "skip_rows": m.shape.skip_rows, "order": m.order,
            "points": int(len(m.matrix.rows)), "nearest_point_d": nearest_point_d(plan, SECOND),
            "fields": fields,
            "first_visible": sum(s != "." for s in first), "first_right": first.count("R"),
            "second_visible": sum(s != "." for s in second),
            "second_right": second.count("R"), "second_took_first": _took(recs)}


def _took(recs) -> int:
    """Fields whose second-marker centre is nearer the first marker's truth than its own."""
    n = 0
    for r in recs:
        c, t1, t2 = r.result["centres"].get(SECOND), r.truth.get(FIRST), r.truth.get(SECOND)
        if c is not None and t1 is not None and t2 is not None:
            n += np.hypot(c[0] - t1[0], c[1] - t1[1]) < np.hypot(c[0] - t2[0], c[1] - t2[1])
    return int(n)


def _holds(d: dict) -> bool:
    p, near = d["plan"], d["sweep"][0]
    return (p["first_right"] == p["first_visible"] > 0 and p["second_took_first"] == 0
            and near["second_took_first"] > 0)


START_RULE = Rule.holds(
    "reproduced when the marker that moves little is found from its fixed start in every field, "
    "the plan's start for the next matrix never finds a white pixel of the previous marker, and "
    "a start at the previous marker (no rows skipped, scanned from the top) does in some field",
    _holds)


def _figure(ctx: Context, sweep: list[dict], plan_case: dict) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.6, 4.0))
    x = [s["nearest_point_d"] for s in sweep]
    took = [100 * s["second_took_first"] / max(s["second_visible"], 1) for s in sweep]
    right = [100 * s["second_right"] / max(s["second_visible"], 1) for s in sweep]
    ax.plot(x, took, "o-", color="tab:red", label=f"{SECOND} search returns the {FIRST}")
    ax.plot(x, right, "s--", color="tab:green", label=f"{SECOND} found right")
    at: dict[float, list[str]] = {}
    for s, xi in zip(sweep, x):
        at.setdefault(round(xi, 2), []).append(str(s["skip_rows"]))
    for xi, names in at.items():
        ax.annotate(f"skip {', '.join(names)}", (xi, 50), fontsize=7, rotation=90,
                    ha="center", va="center", color="0.4",
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})
    ax.axvline(plan_case["nearest_point_d"], color="tab:blue", ls=":",
               label=f"gait6's start (skip {plan_case['skip_rows']}, {plan_case['order']} order)")
    ax.axvline(0.5, color="0.5", ls="--", lw=0.8, label="edge of the previous marker (d/2)")
    ax.set_xlabel(f"{SECOND} matrix's nearest point from the {FIRST}'s centre "
                  f"(marker diameters)")
    ax.set_ylabel("fields (%)")
    ax.set_ylim(-5, 105)
    ax.set_title("Section 3.6: a matrix must start clear of the previous marker")
    ax.legend(fontsize=7, loc="center", bbox_to_anchor=(0.62, 0.3))
    return save_figure(ctx, fig, "start_point.png",
                       f"The {SECOND} triangle scanned from its top row, with 0, 1, 2, ... of "
                       f"its rows skipped: how often its search returns the {FIRST} (red) or "
                       f"the {SECOND} (green), against how close its first rows come to the "
                       f"{FIRST}.")


def run(ctx: Context) -> list[Claim]:
    """The fixed start of the first marker; the second matrix's start swept towards it."""
    fields = ctx.pick(150, 50)
    plan = load_plan("gait6")
    spec = next(m for m in plan.matrices if SECOND in m.markers)
    skips = sorted({0, 1, 2, 4, 6, spec.shape.skip_rows})
    sweep = [start_case(with_shape(plan, SECOND, replace(spec.shape, skip_rows=s), "raster"),
                        ctx.costs, fields, ctx.seed, film=ctx.film) for s in skips]
    own = start_case(plan, ctx.costs, fields, ctx.seed, film=ctx.film)
    ctx.scene["startpoint"] = {"plan": plan.name, "fields": fields, "skips": skips,
                               "seed": ctx.seed}
    fig = _figure(ctx, sweep, own)
    near = sweep[0]
    safe = next((s for s in sweep if s["second_took_first"] == 0), None)
    safe_text = ("no start in the sweep avoids it" if safe is None else
                 f"from skip {safe['skip_rows']} on ({safe['nearest_point_d']:.2f} d) never")
    return [Claim(
        id="start-point",
        claim="The marker that moves little is found from a fixed starting point; each other "
              "matrix starts from the previous marker's position, far enough from it that no "
              "white pixel of that marker is found.",
        section="3.6",
        paper="a fixed start for the small-motion marker; the next start far enough from the "
              "previous marker",
        emulator=(f"{FIRST} from its fixed rectangle: right in {own['first_right']} of "
                  f"{own['first_visible']} fields; gait6's {SECOND} start "
                  f"({own['nearest_point_d']:.1f} d away): the {FIRST} taken in "
                  f"{own['second_took_first']} fields; a start {near['nearest_point_d']:.2f} d "
                  f"from it: taken in {near['second_took_first']} of {near['second_visible']}; "
                  f"{safe_text}"),
        rule=START_RULE,
        note=(f"{fields} fields of the gait scene (seed {ctx.seed}) through the rig with "
              f"{plan.name}. The {FIRST}, whose motion is small, is searched in every field from "
              f"the same rectangle and found right in {own['first_right']} of the "
              f"{own['first_visible']} fields it is visible. The {SECOND}'s triangle starts from "
              f"the {FIRST}'s centre with {own['skip_rows']} of its rows skipped, so its nearest "
              f"point is {own['nearest_point_d']:.1f} marker diameters from it: the {FIRST} was "
              f"never found instead ({own['second_took_first']} fields). Scanned from its top "
              f"row with no rows skipped, the triangle's first point is only "
              f"{near['nearest_point_d']:.2f} d from the {FIRST}'s centre, at the edge of its "
              f"image (an exposure-blurred disc of radius 0.5 d): the search returned the "
              f"{FIRST} in {near['second_took_first']} of {near['second_visible']} fields and "
              f"the {SECOND} in {near['second_right']}. Skipping rows moves the start away: "
              + "; ".join(f"skip {s['skip_rows']} ({s['nearest_point_d']:.2f} d): "
                          f"{s['second_took_first']}" for s in sweep)
              + ". The paper chose the number of rows to skip for each trial; gait6's "
                f"{own['skip_rows']} rows are more than the start needs, because they also "
                f"drop points where the {SECOND} never is (its distance from the {FIRST} is "
                f"fixed)."),
        data={"plan": own, "sweep": sweep, "skips": skips},
        figures=(fig,))]
