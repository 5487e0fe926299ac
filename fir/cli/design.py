"""``fir-rig plan design`` and ``fir-rig plan optimise``: plans made for a trace, judged on it.

Both film the trace once, as the rig does (the camera with the trace's noise, the Digimax
threshold), keep every stored field and its true centres, and then run each candidate plan
on those fields through :class:`fir.port.ArrayPort` (:func:`fir.design.evaluate_plan`), with
the plan's static worst case for its time.
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

from vme_sim.camera import Camera
from vme_sim.digimax import Digimax
from vme_sim.files import atomic_path, check_writable
from vme_sim.video import FIELD_NS

from vme_sim.scene.base import Blobs
from vme_sim.scene.trace import TraceScene, make_trace, save_trace

from ..check import check_plan
from ..design import (LATTICE_LIMITS, MARGIN_RANGE, SPACING_MIN, design_plan, optimise_plan,
                      place_helper, propose_helpers)
from ..lattice import FIELD_ASPECT
from ..plan import builtin_plan_path, builtin_plans, load_plan
from .common import UsageError, add_cost_option, cost_table, print_json, range_text, ranged
from .fir_options import load_trace_scene

__all__ = ["add_design_commands", "stored_fields"]

_NS_PER_MS = 1_000_000
_BUDGET_MS = (1.0, 200.0)
_LATTICES = {"square": "square", "hex": "hexagonal", "hexagonal": "hexagonal"}
OBJECTIVES = ("worst-ms", "mean-ms")


def add_design_commands(sub) -> None:
    """Add ``design`` and ``optimise`` to the ``plan`` subcommands."""
    d = sub.add_parser(
        "design", help="write a plan for the markers of a trace, sized from their motion",
        description="Design a search plan for the markers of a trace: the chain starts at the "
                    "marker that moves least, each matrix covers its marker's measured "
                    "excursion relative to its anchor plus a margin, neighbours that can lie on "
                    "a matrix's points are ordered and excluded, and the plan is run on every "
                    "field of the trace and repaired until it names the markers right.",
        epilog="exit status: 0 when the plan's worst case fits the budget, 1 when it does not "
               "(the plan is still written, and the dearest matrices are named), 2 on bad input.")
    d.add_argument("--trace", required=True, metavar="T.npz", help="the trace (fir-rig gait or import)")
    _add_budget(d)
    d.add_argument("--margin", type=float, default=0.25, metavar="M",
                   help=f"round each measured excursion, in marker diameters "
                        f"{MARGIN_RANGE[0]:g}..{MARGIN_RANGE[1]:g} (default 0.25)")
    d.add_argument("--lattice", default="hex", metavar="KIND",
                   help="square or hex (default hex)")
    d.add_argument("--spacing", type=float, default=None, metavar="S",
                   help=f"lattice spacing in marker diameters, {SPACING_MIN:g} up to the covering "
                        f"limit (square {LATTICE_LIMITS['square']:.3f}, hex "
                        f"{LATTICE_LIMITS['hexagonal']:.3f}; default the limit)")
    _add_helpers(d)
    d.add_argument("--out", default="designed.toml", metavar="P.toml",
                   help="plan file to write (default designed.toml)")
    d.add_argument("--helper-trace", default=None, metavar="OUT.npz",
                   help="also propose helper markers to stick on the body (a fixed point of a "
                        "rigid segment, between its marker and a far one, 3.8); one that lowers "
                        "the worst case is kept, and the trace with it added is written here "
                        "(a new file: the trace given is never changed)")
    d.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_cost_option(d)
    d.set_defaults(func=_design)

    o = sub.add_parser(
        "optimise", help="search a plan's sizes, spacing, lattice and order against a trace",
        description="Search a plan's parameters (sizes, spacing, lattice, chain order and "
                    "anchors, by designing candidates for the trace and scaling the given "
                    "plan's sizes), judge every candidate on the trace's fields, print the "
                    "frontier of time against the lowest correct rate of any marker, and write "
                    "the fastest candidate that names every marker right in at least "
                    "--min-correct of the fields where it is visible.",
        epilog="exit status: 0 when a candidate meets --min-correct and fits the budget, 1 "
               "when none does (the best is still written), 2 on bad input.")
    o.add_argument("plan", metavar="PLAN", help="a built-in plan name or a TOML file")
    o.add_argument("--trace", required=True, metavar="T.npz")
    o.add_argument("--objective", choices=OBJECTIVES, default="worst-ms",
                   help="minimise the static worst case (default) or the mean time a field")
    o.add_argument("--min-correct", type=float, default=0.99, metavar="R",
                   help="lowest correct rate accepted for every marker, 0..1 (default 0.99)")
    _add_budget(o)
    _add_helpers(o)
    o.add_argument("--evaluations", type=ranged("--evaluations"), default=300, metavar="N",
                   help=f"most plans judged on the trace, {range_text('--evaluations')} "
                        f"(default 300); progress goes to stderr")
    o.add_argument("--out", required=True, metavar="P2.toml", help="plan file to write")
    o.add_argument("--figure", default=None, metavar="F.png",
                   help="also draw the frontier (time against lowest correct rate)")
    o.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_cost_option(o)
    o.set_defaults(func=_optimise)


def _add_helpers(p) -> None:
    p.add_argument("--helpers", default="", metavar="M1,M2",
                   help="markers of the trace the plan may use as helpers (3.8): found by "
                        "their first white point, never reported; each is kept only where it "
                        "lowers the worst case with every other marker named as well")


def _helpers(args, scene) -> tuple[str, ...]:
    names = tuple(h for h in (x.strip() for x in args.helpers.split(",")) if h)
    bad = [h for h in names if h not in scene.marker_names]
    if bad:
        raise UsageError(f"--helpers: {', '.join(bad)} not among the trace's markers "
                         f"({', '.join(scene.marker_names)})")
    if len(set(names)) != len(names):
        raise UsageError(f"--helpers: names a marker twice: {args.helpers}")
    if len(names) >= len(scene.marker_names):
        raise UsageError("--helpers: leaves no marker to track")
    return names


def _add_budget(p) -> None:
    p.add_argument("--budget-ms", type=float, default=FIELD_NS / _NS_PER_MS, metavar="MS",
                   help=f"time a field may take, {_BUDGET_MS[0]:g}..{_BUDGET_MS[1]:g} ms "
                        f"(default {FIELD_NS / _NS_PER_MS:g}, one field)")


def _budget_ns(args) -> int:
    ms = args.budget_ms
    if not (math.isfinite(ms) and _BUDGET_MS[0] <= ms <= _BUDGET_MS[1]):
        raise UsageError(f"--budget-ms: must lie in {_BUDGET_MS[0]:g}..{_BUDGET_MS[1]:g} ms, "
                         f"got {ms:g}")
    return round(ms * _NS_PER_MS)


def stored_fields(scene, seed: int = 0):
    """Every field of a trace scene as the rig stores it, and its true centres.

    Returns
    -------
    fields : list of ndarray (256, 384) uint8, read-only
    truth : ndarray, shape (fields, markers, 2)
        The camera's exposure-averaged centres (row, col) in field coordinates, NaN = hidden.
    """
    camera = Camera(noise=float(getattr(scene, "noise_sigma", 0.0) or 0.0))
    digimax = Digimax()
    names = scene.marker_names
    n = scene.trace.n_fields
    fields, truth = [], np.full((n, len(names), 2), np.nan)
    for k in range(n):
        a = camera.render(scene, k, seed)
        img = np.ascontiguousarray(digimax.digitise(a))
        img.setflags(write=False)
        fields.append(img)
        for j, m in enumerate(names):
            t = a.truth.get(m)
            if t is not None:
                truth[k, j] = t
    return fields, truth


def _diameter(scene) -> float:
    d = np.asarray(scene.trace.markers.diameter, dtype=float)
    d = d[np.isfinite(d) & (d > 0)]
    if not d.size:
        raise UsageError("--trace: the trace has no marker diameter")
    return float(np.median(d)) / 2.0       # frame lines -> field lines


def _write(path: str, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _check_out(flag: str, path: str) -> None:
    try:
        check_writable(path)
    except ValueError as exc:
        raise UsageError(f"{flag}: {exc}") from None


def _lattice(args) -> str:
    kind = _LATTICES.get(str(args.lattice).lower())
    if kind is None:
        raise UsageError(f"--lattice: must be square or hex, got {args.lattice!r}")
    return kind


def _table_rows(ev) -> list[str]:
    out = [f"    {'marker':<12} {'visible':>7} {'right':>7} {'wrong':>6}"]
    for m, st in ev.markers.items():
        rate = "-" if st["correct_rate"] is None else f"{100 * st['correct_rate']:.1f}%"
        out.append(f"    {m:<12} {st['visible']:>7} {rate:>7} {st['wrong']:>6}")
    return out


def _design(args: argparse.Namespace) -> int:
    costs = cost_table(args)
    budget = _budget_ns(args)
    kind = _lattice(args)
    limit = LATTICE_LIMITS[kind]
    if not (math.isfinite(args.margin) and MARGIN_RANGE[0] <= args.margin <= MARGIN_RANGE[1]):
        raise UsageError(f"--margin: must lie in {MARGIN_RANGE[0]:g}..{MARGIN_RANGE[1]:g} marker "
                         f"diameters, got {args.margin:g}")
    if args.spacing is not None and not (SPACING_MIN <= args.spacing <= limit + 1e-9):
        raise UsageError(f"--spacing: must lie in {SPACING_MIN:g}..{limit:.3f} marker diameters "
                         f"for the {kind} lattice, got {args.spacing:g}")
    _check_out("--out", args.out)
    if args.helper_trace is not None:
        _check_out("--helper-trace", args.helper_trace)
    scene = load_trace_scene(args.trace)
    helpers = _helpers(args, scene)
    name = Path(args.out).stem or "designed"

    def design(sc, extra=(), filmed=None):
        fields, truth = filmed or stored_fields(sc)
        try:
            return design_plan(truth, sc.marker_names, costs=costs, fields=fields,
                               diameter=_diameter(sc), lattice=kind, spacing=args.spacing,
                               margin=args.margin, budget_ns=budget, name=name,
                               helpers=helpers + tuple(extra))
        except ValueError as exc:
            raise UsageError(f"--trace: {exc}") from None

    des = design(scene)
    stuck, trace_out = (), None
    if args.helper_trace is not None:
        des, stuck, trace_out = _stick_helpers(scene, des, design, costs)
        if trace_out is not None:
            save_trace(trace_out, args.helper_trace)
    text = des.toml
    if trace_out is not None:
        text = "".join(f"# To stick on the body: {p.describe()}. The trace with it added: "
                       f"{Path(args.helper_trace).name}; judge and run the plan on that trace.\n"
                       for p in stuck) + text
    _write(args.out, text)
    ev = des.evaluation
    code = 0 if des.fits else 1
    if args.json:
        print_json({"out": str(args.out), "plan": des.plan.name, "chain": list(des.order),
                    "helpers": list(des.helpers),
                    "helpers_to_stick_on": [{"name": p.name, "where": p.describe()}
                                            for p in stuck],
                    "helper_trace": (str(args.helper_trace) if trace_out is not None
                                     else None),
                    "fits": des.fits, "budget_ms": budget / _NS_PER_MS,
                    "close_pairs": [{"markers": [a, b], "closest_d": round(d, 3)}
                                    for a, b, d in des.close_pairs],
                    "cut": [{"matrix": n, "worst_case_ms": round(ms, 6)} for n, ms in des.cut],
                    "evaluation": ev.to_json()})
        return code
    w = sys.stdout.write
    w(f"wrote {args.out}: chain {' -> '.join(des.order)}\n")
    for h in des.helpers:
        w(f"  helper {h}: found by its first white point, not reported (3.8)\n")
    for p in stuck:
        w(f"  STICK A MARKER ON: {p.describe()}\n")
    if trace_out is not None:
        w(f"  wrote {args.helper_trace}: {args.trace} with that marker added ({args.trace} is "
          f"unchanged); the plan is judged on it, so run it there\n")
    elif args.helper_trace is not None:
        w(f"  no helper to stick on lowered the worst case; {args.helper_trace} not written\n")
    w(f"  worst case {ev.worst_ms:.2f} ms of {budget / _NS_PER_MS:g} ms -> "
      f"{'fits' if des.fits else 'DOES NOT FIT'}; on the trace's {ev.fields} fields "
      f"{ev.probes_mean:.1f} probes a field (max {ev.probes_max}), mean {ev.mean_ms:.2f} ms\n")
    w("\n".join(_table_rows(ev)) + "\n")
    for a, b, d in des.close_pairs:
        w(f"  neighbours: {a} and {b} can each lie on the other's matrix (as near as {d:.2f} "
          f"marker diameters); their order along the chain names them\n")
    if des.cut:
        w("  to fit, cut the dearest matrices: " + ", ".join(f"{n} {ms:.2f} ms"
                                                           for n, ms in des.cut[:3]) + "\n")
    return code


def _stick_helpers(scene, des, design, costs):
    """Helpers proposed for the two dearest links, each judged on the trace with it added.

    Returns (design, proposals kept, trace with them) -- the design given, (), None when no
    proposal lowers the worst case with every marker named as well (up to 99 %).
    """
    tr = scene.trace
    ns = costs.ns
    chk = check_plan(des.plan)
    dear = sorted(zip(des.plan.matrices, chk.matrices),
                  key=lambda sm: -sum(n * ns(op) for op, n in sm[1].counts.items()))
    links = [(s.markers[0], s.anchor) for s, _ in dear[:2]]
    props = propose_helpers(tr.field_centres, tr.marker_names, links, _diameter(scene),
                            FIELD_ASPECT)
    best = (des, (), None)
    old = des.evaluation
    for prop in props:
        t2 = _with_helpers(tr, [prop])
        fields, truth = stored_fields(TraceScene(t2))
        # as a helper (no centre: its first white point anchors the next link) and as a
        # marker whose centre is found and reported (the paper's "can be omitted": may)
        for d2 in (design(TraceScene(t2), [prop.name], (fields, truth)),
                   design(TraceScene(t2), [], (fields, truth))):
            e = d2.evaluation
            if prop.name in d2.order and e.worst_ms < best[0].evaluation.worst_ms and \
                    e.min_correct >= min(0.99, old.min_correct):
                best = (d2, (prop,), t2)
    return best


def _with_helpers(tr, props):
    """``tr`` with each proposal added as a marker (frame coordinates, the anchor's size and
    brightness, visible where its segment's two markers are)."""
    mk = tr.markers
    names = tr.marker_names
    fine = np.where(mk.visible[..., None], np.stack([mk.row, mk.col], -1), np.nan)
    vis_f = tr.field_visible()
    field = np.where(vis_f[..., None], np.stack([tr.field_row, tr.field_col], -1), np.nan)
    cols = {k: [getattr(mk, k)] for k in ("row", "col", "diameter", "tilt_deg", "tilt_axis_deg",
                                          "brightness", "visible")}
    frow, fcol, fvis = [tr.field_row], [tr.field_col], [vis_f]
    for p in props:
        ia, ip = names.index(p.anchor), names.index(p.partner)
        q = place_helper(fine, names, p, FIELD_ASPECT / 2, 2.0)      # frame lines: 2 a field line
        seen = mk.visible[:, ia] & mk.visible[:, ip] & np.isfinite(q[:, 0])
        cols["row"].append(np.where(seen, q[:, 0], np.nan)[:, None])
        cols["col"].append(np.where(seen, q[:, 1], np.nan)[:, None])
        cols["diameter"].append(mk.diameter[:, ia:ia + 1])
        cols["tilt_deg"].append(np.zeros((len(seen), 1)))
        cols["tilt_axis_deg"].append(np.zeros((len(seen), 1)))
        cols["brightness"].append(mk.brightness[:, ia:ia + 1])
        cols["visible"].append(seen[:, None])
        qf = place_helper(field, names, p, FIELD_ASPECT / 2, 2.0)
        ok = np.isfinite(qf[:, 0])
        frow.append(np.where(ok, qf[:, 0], np.nan)[:, None])
        fcol.append(np.where(ok, qf[:, 1], np.nan)[:, None])
        fvis.append(ok[:, None])
    new = tuple(names) + tuple(p.name for p in props)
    markers = Blobs(**{k: np.concatenate(v, axis=1) for k, v in cols.items()}, names=new)
    header = dict(tr.header, marker_names=list(new),
                  helpers_added=[p.describe() for p in props])
    return make_trace(header, tr.t_ns, markers, tr.extras, tr.field_t_ns,
                      np.concatenate(frow, axis=1), np.concatenate(fcol, axis=1),
                      np.concatenate(fvis, axis=1))


def _optimise(args: argparse.Namespace) -> int:
    costs = cost_table(args)
    budget = _budget_ns(args)
    if not (math.isfinite(args.min_correct) and 0 <= args.min_correct <= 1):
        raise UsageError(f"--min-correct: must lie in 0..1, got {args.min_correct:g}")
    _check_out("--out", args.out)
    if args.figure is not None:
        _check_out("--figure", args.figure)
    try:
        plan = load_plan(args.plan)
        doc = _plan_doc(args.plan)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    scene = load_trace_scene(args.trace)
    helpers = _helpers(args, scene)
    missing = [m for m in plan.all_markers if m not in scene.marker_names]
    if missing:
        raise UsageError(f"PLAN: {plan.name} has markers {', '.join(missing)} that the trace "
                         f"lacks (it has {', '.join(scene.marker_names)})")
    fields, truth = stored_fields(scene)
    try:
        res = optimise_plan(plan, truth, scene.marker_names, fields=fields, costs=costs, doc=doc,
                            diameter=_diameter(scene), objective=args.objective,
                            min_correct=args.min_correct, budget_ns=budget,
                            name=Path(args.out).stem or "optimised", helpers=helpers,
                            evaluations=args.evaluations, progress=_progress())
    except ValueError as exc:
        raise UsageError(f"--trace: {exc}") from None
    _write(args.out, res.best.toml)
    if args.figure is not None:
        _figure(res, args.figure, args.min_correct, budget / _NS_PER_MS, args.objective)
    code = 0 if res.meets else 1
    if args.json:
        print_json({"out": str(args.out), "objective": args.objective,
                    "min_correct": args.min_correct, "meets": res.meets,
                    "best": res.best.to_json(),
                    "frontier": [c.to_json() for c in res.frontier],
                    "candidates": len(res.candidates)})
        return code
    w = sys.stdout.write
    w(f"{len(res.candidates)} candidates judged on {res.best.evaluation.fields} fields; frontier "
      f"(lowest correct rate of any marker against {args.objective}):\n")
    w(f"  {'candidate':<52} {'worst ms':>9} {'mean ms':>8} {'probes':>7} {'lowest right':>13}\n")
    for c in res.frontier:
        e = c.evaluation
        mark = " <- written" if c is res.best else ""
        w(f"  {c.label:<52} {e.worst_ms:>9.2f} {e.mean_ms:>8.2f} {e.probes_mean:>7.1f} "
          f"{100 * e.min_correct:>12.1f}%{mark}\n")
    e = res.best.evaluation
    w(f"wrote {args.out}: {res.best.label}, worst case {e.worst_ms:.2f} ms, lowest correct "
      f"rate {100 * e.min_correct:.1f}% -> "
      f"{'meets' if res.meets else 'DOES NOT MEET'} {100 * args.min_correct:g}% within "
      f"{budget / _NS_PER_MS:g} ms\n")
    w("\n".join(_table_rows(e)) + "\n")
    return code


def _progress():
    """A callback that reports the search on stderr every 25 plans judged."""
    last = [0]

    def report(done: int, limit: int, best) -> None:
        if done >= last[0] + 25 or done == limit:
            last[0] = done
            e = best.evaluation
            sys.stderr.write(f"plan optimise: {done}/{limit} plans judged; best so far "
                             f"{e.worst_ms:.2f} ms worst case, lowest correct rate "
                             f"{100 * e.min_correct:.1f}%\n")
            sys.stderr.flush()
    return report


def _plan_doc(text: str) -> dict:
    """The TOML document of a plan given by built-in name or path (already loaded once)."""
    path = Path(text)
    if not path.exists() and text in builtin_plans():
        path = builtin_plan_path(text)
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def _figure(res, path: str, min_correct: float, budget_ms: float, objective: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    key = (lambda e: e.worst_ms) if objective == "worst-ms" else (lambda e: e.mean_ms)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
    xs = [key(c.evaluation) for c in res.candidates]
    ys = [100 * c.evaluation.min_correct for c in res.candidates]
    ax.scatter(xs, ys, s=12, color="0.6", label="candidates")
    fx = [key(c.evaluation) for c in res.frontier]
    fy = [100 * c.evaluation.min_correct for c in res.frontier]
    ax.step(fx, fy, where="post", color="tab:blue", label="frontier")
    ax.scatter([key(res.best.evaluation)], [100 * res.best.evaluation.min_correct], s=50,
               color="tab:red", zorder=3, label="written")
    ax.axhline(100 * min_correct, color="tab:green", ls="--", lw=0.8, label="--min-correct")
    if objective == "worst-ms":
        ax.axvline(budget_ms, color="tab:orange", ls=":", lw=0.8, label="budget")
    ax.set_xlabel("worst case ms a field" if objective == "worst-ms" else "mean ms a field")
    ax.set_ylabel("lowest correct rate of any marker (%)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
