"""Claim 9 (Discussion): searching all markers from the first marker's position in the previous
field gets stuck when that marker is temporarily invisible.

The gait scene's first marker (the trochanter) is hidden for a quarter of a stride, starting
where it is furthest forward in the picture, so that it reappears about as far back as its sway
takes it.  fir's tracking strategy places the plan's first matrix on the trochanter's centre in
the previous field and runs the rest of gait6's chain from there.  Two first matrices are tried:

* gait6's own rectangle (14 lines x 64 pixels), which covers the trochanter's whole excursion
  over the gait cycle;
* a *tracking window* sized to the trochanter's largest motion from one field to the next plus
  half a marker diameter each way, which is what tracking from the previous position needs.

Without recovery the program searches the stale place until the trochanter comes back into it.
With recovery (``points_per_field``) the whole picture is scanned in raster order,
``points_per_field`` probes a field, resuming where it stopped, until a white point is found;
``points_per_field`` is what the budget leaves after the worst case of the rest of the chain and
the first centre (:func:`recovery_points`).

A field's trochanter is *right* when the reported centre is nearest its own truth, *wrong* when
it is nearer another marker's (the program has latched on to another marker), *lost* when none
is reported though it is visible.

Two claims come out of it.  ``tracking-stuck`` is the paper's "stuck": with the first marker
hidden, every later matrix has nowhere to start, so no marker at all is found in any field
the first is hidden (tracking without recovery, counted on the rig).  ``tracking-recovery``
holds the recovery search to the paper's "one field can be used to find the first marker":
how many fields after the first marker shows again the search takes to find it.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 3.4 and 5 (Discussion).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from vme_sim.rig import FieldRecord
from vme_sim.scene.disturb import DisturbedScene, Hide
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_NS

from fir.check import check_plan
from fir.matrix import Rectangle, build_matrix
from fir.plan import Plan, load_plan
from fir.program import FirProgram
from fir.strategies import full_picture_matrix

from .blur import _save, run_records
from .claims import DIFFERS, NOT_TESTABLE, REPRODUCED, Claim, Rule
from .context import Context
from .film import Film, film_rig

__all__ = ["TITLE", "run", "recovery_points", "tracking_window_plan", "classify_first",
           "fields_lost_after", "track_cases", "stuck_data", "STUCK_RULE", "RECOVERY_RULE"]

TITLE = "tracking from the previous field: stuck when the first marker is hidden (claim 9)"


def recovery_points(plan: Plan, costs) -> int:
    """Probes a field the recovery search may use: the budget after the rest of the chain.

    ``(field time - worst case of matrices 1.. - one centre) // probe``, from
    :func:`fir.check.check_plan` and the cost table; at least 1.
    """
    pc = check_plan(plan)
    rest = sum(n * costs.ns(op) for m in pc.matrices[1:] for op, n in m.counts.items())
    return max(1, (FIELD_NS - rest - costs.centre_ns) // costs.probe_ns)


def tracking_window_plan(plan: Plan, half_rows: float, half_cols: float) -> Plan:
    """``plan`` whose first matrix is a rectangle of ``2 * half_rows`` x ``2 * half_cols``."""
    if not (half_rows > 0 and half_cols > 0):
        raise ValueError(f"half_rows and half_cols must be > 0, got {half_rows!r}, {half_cols!r}")
    first = plan.matrices[0]
    shape = Rectangle(2 * half_rows, 2 * half_cols)
    m = build_matrix(shape, first.lattice, first.order, plan.aspect)
    spec = replace(first, shape=shape, matrix=m)
    return replace(plan, name=f"{plan.name}-window", matrices=(spec,) + plan.matrices[1:])


def classify_first(records: Sequence[FieldRecord], name: str) -> str:
    """One letter per field for marker ``name``: ``.`` hidden, ``R`` right, ``W`` wrong, ``-`` lost."""
    out = []
    for r in records:
        t = r.truth.get(name)
        c = r.result.get("centres", {}).get(name)
        if t is None:
            out.append(".")
            continue
        if c is None:
            out.append("-")
            continue
        e = math.hypot(c[0] - t[0], c[1] - t[1])
        others = [p for nm, p in r.truth.items() if nm != name and p is not None]
        right = all(math.hypot(c[0] - p[0], c[1] - p[1]) >= e for p in others)
        out.append("R" if right else "W")
    return "".join(out)


def fields_lost_after(states: str, reappear: int) -> int | None:
    """Fields from ``reappear`` until the first ``R`` after it; None if it never comes."""
    j = states.find("R", reappear)
    return None if j < 0 else j - reappear


def _hide_interval(scene: GaitScene, fields: int, name: str) -> tuple[int, int]:
    """Fields [start, end) of the hide: from the forward-most place between 0.3 and 0.8 of
    the first stride, for a quarter of a stride."""
    k = np.arange(fields)
    col = scene.markers(k.astype(np.int64) * FIELD_NS).col[:, scene.marker_names.index(name)]
    stride_fields = scene.gait_params.stride_s * 1e9 / FIELD_NS
    lo, hi = int(0.3 * stride_fields), int(0.8 * stride_fields)
    start = lo + int(np.argmax(col[lo:hi]))
    return start, start + max(1, int(round(stride_fields / 4)))


def _window(scene, fields: int, name: str, plan: Plan) -> tuple[float, float, float, float]:
    k = np.arange(fields + 1, dtype=np.int64) * FIELD_NS
    b = scene.markers(k)
    j = scene.marker_names.index(name)
    drow = float(np.abs(np.diff(b.row[:, j])).max()) / 2
    dcol = float(np.abs(np.diff(b.col[:, j])).max())
    return drow, dcol, drow + plan.marker_diameter / 2, dcol + plan.diameter_px / 2


def _case(scene, plan, fields, costs, seed, ppf, first, film) -> dict[str, Any]:
    prog = FirProgram(plan, strategy="tracking", points_per_field=ppf)
    recs = run_records(film_rig(film, scene, costs=costs, seed=seed), prog, fields)
    every = {nm: classify_first(recs, nm) for nm in plan.markers}
    return {"states": every[first], "states_by_marker": every,
            "recoveries": list(prog.state.recoveries), "rejected": prog.state.rejected,
            "overruns": sum(r.overrun for r in recs)}


def _after(c: dict, reappear: int) -> None:
    c["lost_after"] = fields_lost_after(c["states"], reappear)
    after = c["states"][reappear:]
    c.update(wrong_after=after.count("W"), right_after=after.count("R"),
             missing_after=after.count("-"), fields_after=len(after))


def track_cases(scene, base_plan: Plan, win_plan: Plan, fields: int, costs, seed: int,
                ppf: int, ppf_own: int, *,
                film: Film | None = None) -> tuple[dict[str, dict], int | None]:
    """The four ways of tracking ``scene`` and the field where the first marker shows again.

    Returns the cases (gait6's own first rectangle or the tracking window, without or with
    recovery), each with one letter a field for every marker (:func:`classify_first`), and
    the first field after a hide of the plan's first marker where the camera shows it again
    (None if it is never hidden).
    """
    first = base_plan.matrices[0].markers[0]
    cases = {key: _case(scene, plan, fields, costs, seed, p, first, film)
             for key, plan, p in (("own-none", base_plan, None), ("own-recovery", base_plan, ppf_own),
                                  ("window-none", win_plan, None), ("window-recovery", win_plan, ppf))}
    st0 = cases["window-none"]["states"]
    gone = st0.find(".")
    reappear = None if gone < 0 else next((i for i in range(gone, len(st0)) if st0[i] != "."),
                                          len(st0))
    for c in cases.values():
        _after(c, len(st0) if reappear is None else reappear)
    return cases, reappear


def stuck_data(case: dict) -> dict[str, Any]:
    """Fields of ``case`` where its first marker is hidden, and those where nothing is found."""
    st = case["states"]
    hidden = [k for k, s in enumerate(st) if s == "."]
    nothing = [k for k in hidden if all(v[k] != "R" for v in case["states_by_marker"].values())]
    return {"hidden_fields": len(hidden), "fields_nothing_found_while_hidden": len(nothing),
            "fields_lost_after_reappearing": case["lost_after"]}


def _decide_stuck(d) -> str:
    if d["hidden_fields"] == 0:
        return NOT_TESTABLE
    return REPRODUCED if d["fields_nothing_found_while_hidden"] == d["hidden_fields"] else DIFFERS


STUCK_RULE = Rule(
    "not-testable when the first marker is never hidden in the trace; otherwise reproduced when, "
    "tracking from the previous field with the tracking window and no recovery, not one marker "
    "is found in any field in which the first marker is hidden", _decide_stuck)

RECOVERY_RULE = Rule.holds(
    "reproduced when the recovery search finds the first marker again at most one field after "
    "it is visible again (the paper: one field can be used to find the first marker)",
    lambda d: d["recovery_fields_after_reappearing"] is not None
    and d["recovery_fields_after_reappearing"] <= 1)


def run(ctx: Context) -> list[Claim]:
    """Hide the first marker; track without and with recovery."""
    fields = ctx.pick(200, 100)
    base_plan = load_plan("gait6")
    first = base_plan.matrices[0].markers[0]
    base = GaitScene(seed=ctx.seed)
    h0, h1 = _hide_interval(base, fields, first)
    hide = Hide(first, h0 * FIELD_NS / 1e9, h1 * FIELD_NS / 1e9)
    scene = DisturbedScene(base, hide=[hide], seed=ctx.seed)
    drow, dcol, half_r, half_c = _window(base, fields, first, base_plan)
    win_plan = tracking_window_plan(base_plan, half_r, half_c)
    ppf = recovery_points(win_plan, ctx.costs)
    ppf_own = recovery_points(base_plan, ctx.costs)
    ctx.scene["tracking"] = {"scene": scene.params(), "fields": fields, "plan": base_plan.name,
                             "hidden_fields": [h0, h1],
                             "window": {"half_rows": half_r, "half_cols": half_c}}
    cases, reappear = track_cases(scene, base_plan, win_plan, fields, ctx.costs, ctx.seed, ppf,
                                  ppf_own, film=ctx.film)
    reappear = h1 if reappear is None else reappear
    fig = _figure(ctx, cases, h0, reappear, ppf)
    wn, wr = cases["window-none"], cases["window-recovery"]
    on, orc = cases["own-none"], cases["own-recovery"]
    stuck = stuck_data(wn)
    own_stuck = stuck_data(on)
    rows, _cols = full_picture_matrix(base_plan)
    n_full = len(rows)
    pass_fields = math.ceil(n_full / ppf)
    # raster order, top line first: the points down to the trochanter's lowest edge
    top = int(np.count_nonzero(rows <= _max_row(base, fields, first) + base_plan.marker_diameter / 2))
    top_fields = math.ceil(top / ppf)

    def lost(c):
        if c["lost_after"] is None:
            return f"not found again in the {c['fields_after']} fields to the end of the trace"
        return f"{c['lost_after']} fields lost"

    own = base_plan.matrices[0].shape
    own_size = f"{own.height:g} x {own.width:g}" if hasattr(own, "width") else repr(own)
    own_half = f"+-{own.width / 2:g} pixels" if hasattr(own, "width") else repr(own)
    hidden_text = (f"the trochanter is hidden in fields {h0}-{h1 - 1} (a quarter of a stride "
                   f"from its forward-most place; the camera's truth shows it again from field "
                   f"{reappear})")
    stuck_claim = Claim(
        id="tracking-stuck",
        claim="Searching every marker from the first marker's position in the previous field "
              "gets stuck when the first marker is temporarily not visible.",
        section="5 Discussion",
        paper="the program can get stuck when the first marker is temporarily not visible",
        emulator=(f"tracking window {2 * half_r:.0f} x {2 * half_c:.0f}, no recovery: no marker "
                  f"found in {stuck['fields_nothing_found_while_hidden']} of the "
                  f"{stuck['hidden_fields']} fields the trochanter is hidden, then {lost(wn)} "
                  f"after it reappears; gait6's own {own_size} rectangle: "
                  f"{own_stuck['fields_nothing_found_while_hidden']} of "
                  f"{own_stuck['hidden_fields']}, then {lost(on)}"),
        rule=STUCK_RULE,
        note=(f"{fields} fields of the gait scene; {hidden_text}. Every later matrix of gait6 "
              f"is placed from the marker before it, so with the first marker gone the whole "
              f"chain has nowhere to start: in the fields the trochanter was hidden, the tracking "
              f"window found {stuck['fields_nothing_found_while_hidden']} fields with no marker "
              f"at all (of {stuck['hidden_fields']}), gait6's own first rectangle "
              f"{own_stuck['fields_nothing_found_while_hidden']} (of "
              f"{own_stuck['hidden_fields']}). The trochanter's largest motion from one field to "
              f"the next is {drow:.1f} field lines and {dcol:.1f} pixels, so the tracking window "
              f"is +-{half_r:.1f} lines x +-{half_c:.1f} pixels. Without recovery the window "
              f"stays at the trochanter's last place: {lost(wn)} after it reappeared (it is "
              f"found again only when its sway brings it back into the stale window). gait6's "
              f"own first rectangle ({own_half}) covers most of the trochanter's excursion: "
              f"{lost(on)} - the situation of the paper, whose first marker 'made only small "
              f"movements' and was found from a fixed place. Without recovery the first "
              f"acquisition is a scan of the whole picture ({n_full} points of the first "
              f"matrix's lattice) that the deadline stops after one field's budget and that "
              f"starts again from the top in the next field, so it finds only a first marker in "
              f"the top rows of the picture: here the trochanter, found in field "
              f"{wn['states'].find('R')}."),
        data={"hidden_fields": stuck["hidden_fields"],
              "fields_nothing_found_while_hidden": stuck["fields_nothing_found_while_hidden"],
              "fields_lost_after_reappearing": stuck["fields_lost_after_reappearing"],
              "own_rectangle": own_stuck, "hidden_interval": [h0, h1],
              "reappear_field": reappear,
              "window": {"half_rows": half_r, "half_cols": half_c,
                         "max_step_rows": drow, "max_step_cols": dcol},
              "cases": cases},
        figures=(fig,),
    )
    rec = wr["recoveries"][0] if wr["recoveries"] else None
    rec_data = {"recovery_fields_after_reappearing": wr["lost_after"],
                "recovery_fields_after_loss": rec, "points_per_field": ppf,
                "points_per_field_own_rectangle": ppf_own,
                "own_rectangle_fields_after_reappearing": orc["lost_after"],
                "full_picture_points": n_full, "fields_per_pass": pass_fields,
                "points_to_pass_the_first_marker": top, "fields_to_pass_the_first_marker": top_fields,
                "rejected_candidates": wr["rejected"], "hidden_fields": h1 - h0,
                "without_recovery_fields_after_reappearing": wn["lost_after"],
                "wrong_after": wr["wrong_after"], "fields_after": wr["fields_after"]}
    slower = (wr["lost_after"] is None or
              (wn["lost_after"] is not None and wr["lost_after"] > wn["lost_after"]))
    why = ""
    if slower:
        why = (f" Recovery loses the trochanter for more fields than no recovery does: the "
               f"search restarts at the top of the picture in the field the marker is lost, "
               f"passes the trochanter's rows (the first {top} of its {n_full} points, "
               f"{top_fields} field(s)) while the marker is still hidden for {h1 - h0} fields, "
               f"and must then scan the rest of the picture at {ppf} points a field - "
               f"{pass_fields} fields a pass, longer still for each of the {wr['rejected']} "
               f"candidates lower down that it centres, verifies and rejects, since a rejected "
               f"candidate ends that field's search - before it looks at the top again. Without recovery the window simply waits at the stale "
               f"place, which the trochanter's sway soon brings it back into.")
    recovery_claim = Claim(
        id="tracking-recovery",
        claim="Where every marker may move over a large area, one field can be used to find "
              "the first marker, and the following fields search all markers from it.",
        section="5 Discussion",
        paper="one field can be used to find the first marker",
        emulator=(f"recovery at {ppf} points a field: trochanter found again "
                  + (f"{wr['lost_after']} fields after it is visible again"
                     if wr["lost_after"] is not None else "not at all")
                  + f" ({lost(wn)} without recovery); a pass over the picture takes "
                    f"{pass_fields} fields"),
        rule=RECOVERY_RULE,
        note=(f"Same trace: {hidden_text}. With recovery, {ppf} probes a field = (budget - worst "
              f"case of the rest of the chain - one centre) / probe; the raster search over the "
              f"picture's {n_full} points resumes where it stopped and accepts a candidate only "
              f"if the next two matrices of the chain find their markers from it, so a marker "
              f"lower down, whose chain does not continue, is rejected and the search goes on (a "
              f"finished pass starts again from the top): recoveries after {wr['recoveries']} "
              f"fields lost, then trochanter right in {wr['right_after']}, wrong in "
              f"{wr['wrong_after']}, missing in {wr['missing_after']} of the "
              f"{wr['fields_after']} fields after it reappeared (with gait6's own rectangle and "
              f"{ppf_own} points: recoveries {orc['recoveries']}, wrong in "
              f"{orc['wrong_after']})." + why
              + " The paper's one field holds when the whole picture's lattice fits in one "
                "field's budget, as on a port without a deadline."),
        data=rec_data,
        figures=(fig,),
    )
    return [stuck_claim, recovery_claim]


def _max_row(scene, fields: int, name: str) -> float:
    """The largest field row of marker ``name`` over ``fields`` fields of ``scene``."""
    k = np.arange(fields, dtype=np.int64) * FIELD_NS
    return float(scene.markers(k).row[:, scene.marker_names.index(name)].max())


_LABELS = {"own-none": "gait6 first rectangle,\nno recovery",
           "own-recovery": "gait6 first rectangle,\nrecovery",
           "window-none": "tracking window,\nno recovery",
           "window-recovery": "tracking window,\nrecovery"}
_COLOURS = {"R": ("#2ca02c", "trochanter found"),
            "W": ("#d62728", "another marker taken for it"),
            "-": ("#7f7f7f", "lost while visible"),
            ".": ("#dddddd", "hidden from the camera")}


def _figure(ctx, cases, h0, reappear, ppf: int) -> str:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(10, 3.8), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    ms = FIELD_NS / 1e6
    for i, key in enumerate(_LABELS):
        st = cases[key]["states"]
        k = 0
        while k < len(st):  # one bar per run of equal states
            j = k
            while j < len(st) and st[j] == st[k]:
                j += 1
            ax.barh(i, (j - k) * ms, left=k * ms, color=_COLOURS[st[k]][0], height=0.7,
                    linewidth=0)
            k = j
    ax.set_yticks(range(len(_LABELS)))
    ax.set_yticklabels(list(_LABELS.values()), fontsize=9)
    ax.axvline(h0 * ms, color="black", linewidth=1.0, linestyle="--")
    ax.axvline(reappear * ms, color="black", linewidth=1.0, linestyle=":")
    ax.set_xlabel("time (ms; one field = 20 ms)", fontsize=9)
    ax.set_xlim(0, len(cases["window-none"]["states"]) * ms)
    ax.invert_yaxis()
    ax.set_title("Tracking the first marker (trochanter) from the previous field while it is "
                 "hidden", fontsize=10)
    handles = [Patch(color=c, label=lab) for c, lab in _COLOURS.values()]
    handles += [ax.plot([], [], "k--", linewidth=1.0, label="hidden from")[0],
                ax.plot([], [], "k:", linewidth=1.0, label="visible again")[0]]
    ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22),
              ncol=6, frameon=False)
    fig.tight_layout()
    name = "tracking_stuck.png"
    wr, wn = cases["window-recovery"], cases["window-none"]
    longer = (wr["lost_after"] is None
              or (wn["lost_after"] is not None and wr["lost_after"] > wn["lost_after"]))
    path = ctx.figure_path(name, (
        "The trochanter (gait6's first marker) field by field under the tracking strategy, for "
        "gait6's own first rectangle and for a tracking window, each without and with the "
        "recovery search: green found, red another marker taken for it, dark grey lost while "
        "visible, light grey hidden; dashed line: hidden from, dotted: visible again.")
        + (f" With recovery the marker stays lost longer: the search restarts at the top of the "
           "picture when the marker is lost, passes its rows while it is still hidden, and "
           f"must scan the whole picture at {ppf} points a field before it comes back "
           "there (see tracking-recovery)." if longer else ""))
    _save(fig, path)
    return name
