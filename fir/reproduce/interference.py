"""Claim 8 (Discussion): reflections smaller than a marker are rejected by a diameter check, at a
time cost; interfering light outside the matrices has no influence.

Reflections.  The gait scene gets small bright reflections on the shank and ankle, as from the
orthosis (:class:`vme_sim.scene.disturb.DisturbedScene`, 0.25 to 0.6 marker diameters).  gait6
runs on the rig without and with fir's diameter check (every matrix rejects a candidate whose
vertical chord or last horizontal chord is shorter than :data:`CHECK_FRACTION` of the marker's
diameter).  A field *reports a reflection* when one of its centres lies nearer a reflection's
true centre than any marker's; the reflections' true centres are the camera's own time averages
over the exposure (:meth:`vme_sim.camera.Camera.truth` of a view of the scene whose markers are
its extras).  The added time is the rig's ``time_used_ns`` with the check minus without, field
by field; the check itself costs ``diameter_check`` once per candidate centred, and a rejected
reflection costs its centre and the scan that goes on after it.

Interfering light.  One bright disc near the top-right corner of the picture, outside every
matrix of gait6, is added to the plain gait scene; every field's result (centres, probes,
failures) and time used must be exactly those of the run without it.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 5 (Discussion).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from vme_sim.rig import FieldRecord, Rig
from vme_sim.scene.base import Blobs
from vme_sim.scene.disturb import DisturbedScene
from vme_sim.scene.gait import GaitScene

from fir.plan import Plan, load_plan
from fir.program import FirProgram

from .blur import _save, run_records
from .claims import Claim, Rule
from .context import Context

__all__ = ["TITLE", "run", "CHECK_FRACTION", "REFLECTIONS", "with_diameter_check",
           "extras_truth", "reflection_reports", "compare_runs"]

TITLE = "reflections and interfering light: the diameter check (claim 8)"

CHECK_FRACTION = 0.7
"""Minimum chord, as a fraction of the marker diameter, for a candidate to count as a marker:
above the largest reflection the disturbed scene makes (0.6 diameters)."""

REFLECTIONS = 4
"""Reflections on the shank and ankle."""


def with_diameter_check(plan: Plan, fraction: float = CHECK_FRACTION) -> Plan:
    """``plan`` with the diameter check at ``fraction`` of the diameter in every matrix."""
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 <= fraction <= 1:
        raise ValueError(f"fraction must be a number in 0..1, got {fraction!r}")
    return replace(plan, name=f"{plan.name}+diameter{fraction:g}",
                   matrices=tuple(replace(s, diameter_check=float(fraction)) for s in plan.matrices))


class _ExtrasView:
    """A scene whose markers are another scene's extras (to ask the camera for their truth)."""

    def __init__(self, scene) -> None:
        self._scene = scene
        self.background = scene.background
        self.marker_names = tuple(getattr(scene, "extra_names", ()))

    def markers(self, t_ns) -> Blobs:
        return self._scene.extras(t_ns)

    def extras(self, t_ns) -> Blobs:
        return Blobs.empty(len(np.asarray(t_ns)))

    def params(self) -> dict[str, Any]:
        return {"scene": "extras-of", "base": self._scene.params()}


def extras_truth(rig: Rig, fields: int) -> list[list]:
    """Per field, the true centres [row, col] (field units) of the scene's extras."""
    view = _ExtrasView(rig.scene)
    if not view.marker_names:
        return [[] for _ in range(fields)]
    out = []
    for k in range(fields):
        t = rig.camera.truth(view, k)
        out.append([p for p in t.values() if p is not None])
    return out


def reflection_reports(records: Sequence[FieldRecord], decoys: Sequence[Sequence]) -> list[int]:
    """Per field, how many reported centres lie nearer a reflection than any marker's truth."""
    out = []
    for rec, dec in zip(records, decoys):
        n = 0
        marks = [t for t in rec.truth.values() if t is not None]
        for c in rec.result.get("centres", {}).values():
            if c is None or not dec:
                continue
            dm = min((math.hypot(c[0] - t[0], c[1] - t[1]) for t in marks), default=math.inf)
            dr = min(math.hypot(c[0] - t[0], c[1] - t[1]) for t in dec)
            n += dr < dm
        out.append(n)
    return out


def compare_runs(a: Sequence[FieldRecord], b: Sequence[FieldRecord]) -> dict[str, int]:
    """Fields whose centres, whole results, time used and probes are exactly equal in ``a`` and ``b``."""
    if len(a) != len(b):
        raise ValueError(f"runs differ in length: {len(a)} and {len(b)} fields")
    return {"fields": len(a),
            "centres_equal": sum(x.result.get("centres") == y.result.get("centres")
                                 for x, y in zip(a, b)),
            "results_equal": sum(x.result == y.result for x, y in zip(a, b)),
            "time_equal": sum(x.time_used_ns == y.time_used_ns for x, y in zip(a, b)),
            "probes_equal": sum(x.probes == y.probes for x, y in zip(a, b))}


def _right_finds(records, names) -> int:
    n = 0
    for r in records:
        marks = {nm: t for nm, t in r.truth.items() if t is not None}
        for nm in names:
            c, t = r.result.get("centres", {}).get(nm), marks.get(nm)
            if c is None or t is None:
                continue
            e = math.hypot(c[0] - t[0], c[1] - t[1])
            if all(math.hypot(c[0] - o[0], c[1] - o[1]) >= e for o in marks.values()):
                n += 1
    return n


def run(ctx: Context) -> list[Claim]:
    """Reflections with and without the diameter check; the light outside the matrices."""
    fields = ctx.pick(250, 50)
    plan = load_plan("gait6")
    checked = with_diameter_check(plan)
    base = GaitScene(seed=ctx.seed)
    refl = DisturbedScene(base, reflections=REFLECTIONS, seed=ctx.seed)
    lit = DisturbedScene(base, light=True, seed=ctx.seed)
    ctx.scene["interference"] = {"reflections": refl.params(), "light": lit.params(),
                                 "fields": fields, "diameter_check_fraction": CHECK_FRACTION}
    costs = ctx.costs
    rig_r = ctx.rig(refl)
    plain = run_records(rig_r, FirProgram(plan), fields)
    check = run_records(rig_r, FirProgram(checked), fields)
    decoys = extras_truth(rig_r, fields)
    rep0 = reflection_reports(plain, decoys)
    rep1 = reflection_reports(check, decoys)
    f0 = sum(n > 0 for n in rep0)
    f1 = sum(n > 0 for n in rep1)
    added = np.asarray([b.time_used_ns - a.time_used_ns for a, b in zip(plain, check)], float) / 1e6
    n_dc = np.asarray([r.counts.get("diameter_check", 0) for r in check], float)
    dc_ms = n_dc * costs.diameter_check_ns / 1e6
    over = sum(r.overrun for r in check)
    right0, right1 = _right_finds(plain, plan.markers), _right_finds(check, plan.markers)
    # the check on the scene without reflections: exactly one diameter_check per centre?
    rig_b = ctx.rig(base)
    clean0 = run_records(rig_b, FirProgram(plan), fields)
    clean1 = run_records(rig_b, FirProgram(checked), fields)
    exact = sum(b.time_used_ns - a.time_used_ns == b.counts.get("diameter_check", 0) *
                costs.diameter_check_ns and b.counts.get("diameter_check", 0) == b.centres
                and a.result.get("centres") == b.result.get("centres")
                for a, b in zip(clean0, clean1))
    lost_clean = _right_finds(clean0, plan.markers) - _right_finds(clean1, plan.markers)
    # interfering light
    rig_l = ctx.rig(lit)
    lit_recs = run_records(rig_l, FirProgram(plan), fields)
    cmp = compare_runs(clean0, lit_recs)
    cmp["light_white_pixels_field0"] = int(np.count_nonzero(rig_l.render(0))
                                           - np.count_nonzero(rig_b.render(0)))
    fig = _figure(ctx, rig_r, plain, check, decoys, rep0)
    claims = [Claim(
        id="reflections-diameter-check",
        claim="Reflections smaller than the markers are ignored by checking their diameter, "
              "which takes extra time.",
        section="5 Discussion",
        paper="reflections were smaller than the markers, so they could be distinguished by "
              "their diameters; this takes extra time",
        emulator=(f"reflection reported as a marker in {f0} of {fields} fields without the check, "
                  f"{f1} with it; added time {added.mean():.2f} ms a field (max "
                  f"{added.max():.2f}), of which the checks {dc_ms.mean():.2f} ms"),
        rule=DIAMETER_CHECK_RULE,
        note=(f"{REFLECTIONS} reflections of 0.25-0.6 marker diameters on the shank and ankle "
              f"(seeded), {fields} fields, gait6 on the rig, check at {CHECK_FRACTION:g} of the "
              f"diameter in every matrix. Reported centres nearer a reflection than any marker: "
              f"{sum(rep0)} in {f0} fields without the check, {sum(rep1)} in {f1} fields with it. "
              f"The check costs `diameter_check` ({costs.diameter_check_ns / 1e6:g} ms) per "
              f"candidate, {n_dc.mean():.2f} candidates a field on average; with the centres and "
              f"scans spent on rejected reflections the field takes {added.mean():.2f} ms more "
              f"(max {added.max():.2f} ms, {over} fields over the deadline with the check). "
              f"Correct finds (nearest their own marker) rose from {right0} to {right1}. The "
              f"check also rejects real markers whose chords blur or pixelate below "
              f"{CHECK_FRACTION:g} d: on the gait scene without reflections it cost {lost_clean} "
              f"correct finds in {fields} fields, and in {exact} of those fields the added time was "
              f"exactly one `diameter_check` per centre (in the others a real marker was "
              f"rejected and the scan went on). The paper gives no figure for the time; it advises "
              f"adjusting the exposure to avoid the check."),
        data={"fields": fields, "reflections": REFLECTIONS, "fraction": CHECK_FRACTION,
              "fields_reporting_reflection": {"without_check": f0, "with_check": f1},
              "reflection_centres_reported": {"without_check": int(sum(rep0)),
                                              "with_check": int(sum(rep1))},
              "added_ms": {"mean": float(added.mean()), "max": float(added.max()),
                           "min": float(added.min())},
              "diameter_checks_per_field": float(n_dc.mean()),
              "diameter_check_ms_per_field": float(dc_ms.mean()),
              "overruns_with_check": int(over),
              "right_finds": {"without_check": right0, "with_check": right1},
              "clean_scene": {"fields_exact_added_time": exact, "right_finds_lost": lost_clean}},
        figures=(fig,),
    ), Claim(
        id="light-outside-matrices",
        claim="Interfering light outside the matrices has no influence on the process.",
        section="5 Discussion",
        paper="interfering images outside the matrices do not have any influence on the process",
        emulator=(f"with a bright disc near the top-right corner: centres equal in "
                  f"{cmp['centres_equal']} of {fields} fields, time used equal in "
                  f"{cmp['time_equal']}"),
        rule=LIGHT_RULE,
        note=(f"The light (twice a marker's diameter, fixed at 8 % of the picture height and 93 % "
              f"of its width) is filmed and stored like the markers ({cmp['light_white_pixels_field0']} "
              f"more white pixels in field 0), but no matrix of gait6 "
              f"reaches it. Compared field by field with the run without it: whole results equal "
              f"in {cmp['results_equal']}, probes equal in {cmp['probes_equal']}, time used equal "
              f"in {cmp['time_equal']} of {fields} fields. A light inside a matrix would be found "
              f"as a marker (or, with the diameter check, rejected at its cost)."),
        data=cmp,
    )]
    return claims


def _reflections_ignored(d) -> bool:
    f = d["fields_reporting_reflection"]
    return (f["without_check"] > 0 and f["with_check"] <= 0.1 * f["without_check"]
            and d["added_ms"]["mean"] > 0)


DIAMETER_CHECK_RULE = Rule.holds(
    "reproduced when, without the diameter check, a reflection is reported as a marker in some "
    "field, with it in at most a tenth as many fields, and the check adds time on average",
    _reflections_ignored)

LIGHT_RULE = Rule.holds(
    "reproduced when the light outside the matrices leaves every field's results and time used "
    "equal to the run without it",
    lambda d: d["results_equal"] == d["fields"] and d["time_equal"] == d["fields"])


def _figure(ctx, rig, plain, check, decoys, rep0) -> str:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from fir.lattice import FIELD_ASPECT

    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from fir.render import name_points

    k = int(np.argmax(rep0)) if any(rep0) else 0
    img = rig.render(k)
    fig = Figure(figsize=(9.0, 5.0), dpi=100)
    taken = [0, 0]
    for i, (recs, title) in enumerate(((plain, "without the diameter check"),
                                       (check, "with the diameter check"))):
        ax = fig.add_subplot(1, 2, i + 1)
        rec = recs[k]
        pts = [t for t in rec.truth.values() if t is not None] + list(decoys[k])
        rows = [p[0] for p in pts]
        cols = [p[1] for p in pts]
        r0, r1 = max(int(min(rows)) - 15, 0), min(int(max(rows)) + 15, img.shape[0])
        c0, c1 = max(int(min(cols)) - 25, 0), min(int(max(cols)) + 50, img.shape[1])
        r0 = max(r0, int(rec.truth.get("shank", [r0, 0])[0]) - 15) if rec.truth.get("shank") else r0
        ax.imshow(img[r0:r1, c0:c1], cmap="gray", aspect=FIELD_ASPECT, interpolation="nearest",
                  extent=(c0 - 0.5, c1 - 0.5, r1 - 0.5, r0 - 0.5))
        for p in decoys[k]:
            ax.plot(p[1], p[0], "x", color="orange", markersize=8, markeredgewidth=2)
        where = []
        for nm, c in rec.result.get("centres", {}).items():
            if c is not None and r0 <= c[0] <= r1 and c0 <= c[1] <= c1:
                t = rec.truth.get(nm)
                own = math.hypot(c[0] - t[0], c[1] - t[1]) if t is not None else math.inf
                others = list(decoys[k]) + [o for m, o in rec.truth.items()
                                            if m != nm and o is not None]
                wrong = any(math.hypot(c[0] - p[0], c[1] - p[1]) < own for p in others)
                taken[i] += wrong
                ax.plot(c[1], c[0], "o", mfc="none", color="#ffd700" if wrong else "#ff4040",
                        markersize=10, markeredgewidth=1.8)
                where.append((nm, c[0], c[1], "#ffd700" if wrong else "white"))
        ax.set_xlim(c0 - 0.5, c1 - 0.5)
        ax.set_ylim(r1 - 0.5, r0 - 0.5)
        name_points(ax, where, 9, dx=9)
        ax.set_title(f"field {k}: {title}", fontsize=10)
        ax.set_xlabel("column (pixels)")
        ax.set_ylabel("row (field lines)")
    handles = [Patch(facecolor="white", edgecolor="black", label="white pixels (markers and "
                                                                  "reflections)"),
               Line2D([], [], marker="x", color="orange", markeredgewidth=2, linestyle="none",
                      label="reflection (its true centre)"),
               Line2D([], [], marker="o", mfc="none", color="#ff4040", markeredgewidth=1.8,
                      linestyle="none", label="centre gait6 reported, on its marker"),
               Line2D([], [], marker="o", mfc="none", color="#ffd700", markeredgewidth=1.8,
                      linestyle="none", label="centre reported on another object (a "
                                               "reflection or another marker)")]
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, -0.02))
    fig.suptitle("A reflection smaller than a marker: taken for one without the diameter check, "
                 "rejected with it", fontsize=11)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    name = "reflections.png"
    path = ctx.figure_path(name, "The lower leg in a field where gait6 took a reflection for a "
                           "marker: stored image, reflections' true centres (orange crosses) and "
                           "the centres gait6 reported with the marker's name (red circles; "
                           "yellow where the centre is nearer a reflection or another marker than "
                           f"its own marker: {taken[0]} without the check, {taken[1]} with it), "
                           "without (left) and with (right) the diameter check.")
    _save(fig, path)
    return name
