"""Claim 7 (Discussion): errors in the synchronisation of camera and computer cost about a pixel.

The camera's per-line jitter (:class:`vme_sim.camera.Camera` ``jitter_px``: each video line is
shifted sideways by a normal offset of that standard deviation) is swept over 0, 0.5, 1 and 2
pixels, and gait6 runs on the rig under the paper's interline camera.  The centre error of the
chord centre (Fig. 3) is reported per sweep point, with the part due to the jitter separated
from the rest (blur, pixels) in quadrature: ``added = sqrt(rms**2 - rms0**2)``.  The jitter at
which the added error reaches one pixel is interpolated linearly between sweep points.

The paper's "one pixel" is an estimate ("calculations are estimated to deviate one pixel"), not
a measurement, and the paper gives no figure for the jitter of its rig: the emulator can say
which jitter gives a one-pixel error, not whether the 1991 rig had it.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 5 (Discussion).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vme_sim.camera import Camera
from vme_sim.scene.gait import GaitScene

from fir.plan import load_plan
from fir.program import FirProgram

from .blur import FAST, _save, _strip, centre_stats, pooled, run_records
from .claims import DIFFERS, NOT_TESTABLE, REPRODUCED, Claim, Rule
from .context import Context
from .film import Film, film_rig

__all__ = ["TITLE", "run", "JITTERS_PX", "jitter_sweep", "jitter_for_error"]

TITLE = "synchronisation jitter and the centre error (claim 7)"

JITTERS_PX: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)
"""Standard deviations of the per-line offset swept (pixels)."""


def jitter_sweep(scene, fields: int, costs, jitters=JITTERS_PX, seed: int = 0,
                 plan="gait6", *, film: Film | None = None) -> dict[float, dict[str, Any]]:
    """gait6 on the rig for each jitter; centre errors per marker and pooled.  The rigs film
    through ``film`` if given.

    Returns
    -------
    dict
        ``{jitter_px: {"markers": centre_stats, "all": pooled over the plan's markers,
        "failed": fields that failed}}``.
    """
    plan = load_plan(plan)
    names = plan.markers
    out = {}
    for j in jitters:
        if isinstance(j, bool) or not isinstance(j, (int, float)) or not math.isfinite(j) or j < 0:
            raise ValueError(f"jitters must be finite numbers >= 0, got {j!r}")
        rig = film_rig(film, scene, camera=Camera(jitter_px=float(j)), costs=costs, seed=seed)
        recs = run_records(rig, FirProgram(plan), fields)
        st = centre_stats(((r.truth, r.result.get("centres", {})) for r in recs), names)
        out[float(j)] = {"markers": st, "all": pooled(st, names),
                         "failed": sum(bool(r.result.get("failed")) for r in recs)}
    return out


def jitter_for_error(jitters, added, target: float = 1.0) -> float | None:
    """Jitter at which ``added`` (increasing with jitter) first reaches ``target``, linearly
    interpolated; None if it never does within the sweep."""
    for (j0, a0), (j1, a1) in zip(zip(jitters, added), zip(jitters[1:], added[1:])):
        if a0 <= target <= a1 and a1 > a0:
            return j0 + (target - a0) * (j1 - j0) / (a1 - a0)
    return None


PAPER_ERROR_PX = 1.0
"""The paper's estimated centre error from synchronisation, in pixels."""

PAPER_JITTER_PX: float | None = None
"""The rig's line jitter the paper states: none (it calls its one pixel an estimate)."""


def _decide_sync(d) -> str:
    if d["paper_jitter_px"] is None:
        return NOT_TESTABLE
    j = d["paper_jitter_px"]
    js, added = d["jitter_px"], d["added_px"]
    if not js[0] <= j <= js[-1]:
        return NOT_TESTABLE
    at = float(np.interp(j, js, added))
    return REPRODUCED if abs(at - d["paper_error_px"]) <= 0.5 * d["paper_error_px"] else DIFFERS


SYNC_RULE = Rule(
    "not-testable while the paper gives no figure for its rig's jitter (its one pixel is an "
    "estimate) or the figure lies outside the sweep; given one, reproduced when the error the "
    "jitter adds there is within half a pixel of one pixel", _decide_sync)


def run(ctx: Context) -> list[Claim]:
    """Sweep the jitter and report the centre error."""
    fields = ctx.pick(200, 50)
    scene = GaitScene(seed=ctx.seed)
    ctx.scene["sync"] = {"scene": scene.params(), "fields": fields, "plan": "gait6",
                         "camera": "interline 40 ms", "jitter_px": list(JITTERS_PX)}
    sw = jitter_sweep(scene, fields, ctx.costs, seed=ctx.seed, film=ctx.film)
    js = list(sw)
    rms = [sw[j]["all"]["rms_px"] or 0.0 for j in js]
    added = [math.sqrt(max(r * r - rms[0] * rms[0], 0.0)) for r in rms]
    j1 = jitter_for_error(js, added, 1.0)
    fig = _figure(ctx, sw, js, rms, added)
    table = "; ".join(f"sigma {j:g} px: rms {r:.2f}, max {sw[j]['all']['max_px']:.2f}, added "
                      f"{a:.2f}" for j, r, a in zip(js, rms, added))
    ratio = [a / j for j, a in zip(js, added) if j > 0]
    z = zero_jitter_error(sw)
    return [Claim(
        id="sync-one-pixel",
        claim="Errors in the synchronisation of camera and computer make the centres deviate "
              "about one pixel.",
        section="5 Discussion",
        paper="calculations are estimated to deviate one pixel due to this error source "
              "(an estimate; no jitter figure given)",
        emulator=(f"added centre error = {', '.join(f'{a:.2f}' for a in added)} px for a per-line "
                  f"jitter of {', '.join(f'{j:g}' for j in js)} px; one pixel at sigma "
                  + (f"{j1:.2f} px" if j1 is not None else "beyond the sweep")),
        rule=SYNC_RULE,
        note=(f"{fields} fields of the gait scene, gait6 on the rig under the interline camera, "
              f"errors pooled over the six markers (right finds only) in field units: {table}. "
              f"Without jitter the error is blur and pixels, not synchronisation: rms "
              f"{z['upper_rms_px'] or 0:.2f} px for the slow upper markers, and the largest, "
              f"{z['max_px'] or 0:.2f} px, at the {z['max_marker']}, smeared by the interline "
              f"sensor's 40 ms exposure at mid-swing (claim 6); that is why the jitter's share is "
              f"taken in quadrature over the zero-jitter rms. "
              f"The error the jitter adds grows about linearly, "
              f"{min(ratio):.2f}-{max(ratio):.2f} times the jitter's sigma: the chord centre's "
              f"column is the midpoint of one line's chord, which the jitter shifts by that "
              f"line's offset, and the first chord (through P) places the vertical scan. A "
              f"centre error of one pixel therefore means a line jitter of about "
              + (f"{j1:.2f} px rms." if j1 is not None else "more than the sweep's largest.")
              + _paper_jitter_sentence(PAPER_JITTER_PX)),
        data={"paper_jitter_px": PAPER_JITTER_PX, "paper_error_px": PAPER_ERROR_PX,
              "jitter_px": js, "rms_px": rms, "added_px": added,
              "max_px": [sw[j]["all"]["max_px"] for j in js],
              "found_rate": [sw[j]["all"]["found_rate"] for j in js],
              "failed_fields": [sw[j]["failed"] for j in js],
              "jitter_for_one_pixel": j1,
              "per_marker": {str(j): _strip(sw[j]["markers"]) for j in js}},
        figures=(fig,),
    )]


def _paper_jitter_sentence(jitter_px: float | None) -> str:
    if jitter_px is None:
        return (" The paper gives no figure for its rig's jitter and calls its one pixel an "
                "estimate, so the emulator can show the jitter that would produce it but has "
                "no jitter of the paper's to set.")
    return f" The paper's jitter of {jitter_px:g} px is set against the sweep."


UPPER: tuple[str, ...] = ("trochanter", "thigh", "shank")
"""The slow markers: hardly blurred, so their error at zero jitter is the pixels' alone."""


def zero_jitter_error(sw: dict) -> dict[str, Any]:
    """What the error is made of without jitter: the slow markers' rms and the worst marker.

    Returns
    -------
    dict
        ``upper_rms_px`` (trochanter, thigh and shank pooled), ``max_px`` and ``max_marker``
        (the marker with the largest error), from the sweep's smallest jitter.
    """
    st = sw[min(sw)]["markers"]
    worst = max((nm for nm in st if st[nm]["max_px"] is not None),
                key=lambda nm: st[nm]["max_px"], default=None)
    upper = [nm for nm in UPPER if nm in st]
    return {"upper_rms_px": pooled(st, upper)["rms_px"] if upper else None,
            "max_px": st[worst]["max_px"] if worst else None, "max_marker": worst}


def _figure(ctx, sw, js, rms, added) -> str:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.4, 5.6), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    names = list(sw[js[0]]["markers"])
    upper = [nm for nm in UPPER if nm in names]
    foot = [nm for nm in FAST if nm in names]
    ax.plot(js, [sw[j]["all"]["max_px"] or 0 for j in js], "s--", color="tab:orange",
            label="max centre error, all markers")
    ax.plot(js, rms, "o-", color="tab:blue", label="rms centre error, all markers")
    if upper:
        ax.plot(js, [pooled(sw[j]["markers"], upper)["rms_px"] or 0 for j in js], "v:",
                color="tab:blue", label="rms, slow markers (" + ", ".join(upper) + ")")
    if foot:
        ax.plot(js, [pooled(sw[j]["markers"], foot)["rms_px"] or 0 for j in js], "D:",
                color="tab:purple", label="rms, foot markers (" + ", ".join(foot) + ")")
    ax.plot(js, added, "^-", color="tab:green", linewidth=2,
            label="added by the jitter: sqrt(rms^2 - rms at zero jitter^2)")
    ax.axhline(1.0, color="grey", linewidth=1.0, linestyle=":",
               label="the paper's estimate: one pixel")
    z = zero_jitter_error(sw)
    if z["max_px"] is not None:
        ax.annotate(f"at zero jitter: blur, not jitter\n(the {z['max_marker']} under the 40 ms "
                    f"interline exposure)", (js[0], z["max_px"]), xytext=(12, 0),
                    textcoords="offset points", fontsize=8, va="center")
    ax.set_xlabel("per-line synchronisation jitter, standard deviation (pixels)")
    ax.set_ylabel("centre error (pixels or field lines)")
    ax.set_title("Synchronisation jitter and the chord centre (gait6 on the rig)", fontsize=10)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), frameon=False, ncol=2)
    fig.tight_layout()
    name = "sync_jitter.png"
    path = ctx.figure_path(name, "Chord-centre error of gait6 on the rig against the standard "
                           "deviation of the camera's per-line synchronisation jitter; the "
                           "dotted line is the paper's estimated one pixel. Without jitter the "
                           "error is the blur's and the pixels': rms "
                           f"{z['upper_rms_px'] or 0:.2f} px for the slow upper markers, up to "
                           f"{z['max_px'] or 0:.2f} px at the {z['max_marker']}, smeared by the "
                           "paper's interline sensor (40 ms) at mid-swing (claim 6). The green "
                           "triangles are the error the jitter adds to that, in quadrature.")
    _save(fig, path)
    return name
