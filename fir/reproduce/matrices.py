"""Claim 4 (3.3, 3.5, 3.7, 3.8, 3.9; Figs 6 and 7): what shapes and checks of the matrices cost.

Five sub-claims, each its own :class:`~fir.reproduce.claims.Claim`, all on the gait geometry of
the built-in plans (``gait6``, sized for :class:`vme_sim.scene.gait.GaitScene`) and on fields of a
gait scene filmed by the emulated camera and digitised by the Digimax:

(a) an arc matrix against straight-line matrices covering the same annular sector (3.3, Fig. 6);
(b) a helper marker between two far-apart markers, whose centre is not computed (3.8, Fig. 7);
(c) scanning a matrix from the middle outwards against raster order (3.7);
(d) the time boundary checks take, and what happens without them at the picture's edge (3.9);
(e) two markers in one matrix with exclusion areas against two separate matrices (3.5).

Worst-case times are the worst-case operation counts of :func:`fir.check.worst_case_counts`
priced with the run's cost table; measured times are the operations fir actually did on the
gait fields (counted by :class:`fir.port.ArrayPort`) priced with the same table.  The emulated
host (:class:`vme_sim.host.HostPort`) is used where the hardware matters: a read outside the
Framestore-7 memory is a bus error there, and its clock gives the time of a field.

Matrices that the plans do not hold (the straight shapes over a wider sector, the single big
matrix and the helper chain, the two separate foot matrices) are sized here from the gait
scene's marker excursions, with a margin of half a lattice step on each side as the built-in
plans use, and built by :func:`fir.plan.parse_plan` like any plan.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 3.3, 3.5, 3.7, 3.8, 3.9, Figs 6 and 7.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vme_sim.camera import Camera
from vme_sim.clock import Clock
from vme_sim.costs import CostTable
from vme_sim.digimax import Digimax
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_NS, FIELD_ROWS, row_written_ns

from .. import plan as _plan_mod
from ..check import worst_case_counts
from ..lattice import FIELD_ASPECT
from ..plan import Plan, load_plan, parse_plan
from ..port import ArrayPort
from ..search import run_plan
from .claims import Claim, Rule
from .context import Context
from .film import Film

__all__ = ["TITLE", "GaitFields", "gait_fields", "plan_data", "price_ns", "worst_ns",
           "excursions", "rect_entry", "run_fields", "arc_comparison", "helper_plans",
           "order_comparison", "bounds_comparison", "exclusion_comparison", "host_run", "run"]

TITLE = "shapes, orders and checks of the search matrices (3.3-3.9, Figs 6 and 7)"


# -- data -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class GaitFields:
    """Digitised fields of a gait scene and the true marker centres.

    Attributes
    ----------
    images : tuple of ndarray, shape (256, 384) uint8
    truth : tuple of dict
        ``{marker: [row, col] or None}`` per field (field coordinates, exposure average).
    fields : tuple of int
        Field indices.
    diameter_rows : float
        Marker diameter in field lines.
    """

    images: tuple
    truth: tuple
    fields: tuple
    diameter_rows: float


def gait_fields(n: int, seed: int, every: int = 5, *, film: Film | None = None) -> GaitFields:
    """Film ``n`` fields (every ``every``-th field) of ``GaitScene(seed)`` with the paper's camera
    (through ``film`` if given)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a whole number >= 1, got {n!r}")
    scene = GaitScene(seed=seed)
    cam, dm = (Camera() if film is None else film.camera()), Digimax()
    images, truth, ks = [], [], []
    for i in range(n):
        k = i * every
        a = cam.render(scene, k)
        images.append(dm.digitise(a))
        truth.append(a.truth)
        ks.append(k)
    return GaitFields(tuple(images), tuple(truth), tuple(ks), scene.diameter_lines / 2)


def plan_data(name: str) -> dict:
    """The parsed TOML document of a built-in plan (a fresh copy to modify)."""
    path = Path(_plan_mod.__file__).resolve().parent / "plans" / f"{name}.toml"
    with open(path, "rb") as f:
        return copy.deepcopy(tomllib.load(f))


def price_ns(counts, costs: CostTable) -> int:
    """Time (ns) of operation counts ``{op: n}`` under ``costs``."""
    return int(sum(int(n) * costs.ns(op) for op, n in dict(counts).items()))


def worst_ns(plan: Plan, costs: CostTable) -> int:
    """Worst-case time (ns) of one field of ``plan`` (fir.check's counts, priced)."""
    return price_ns(worst_case_counts(plan), costs)


def excursions(seed: int, seconds: float = 60.0) -> dict:
    """Marker centres of ``GaitScene(seed)`` every 20 ms, field coordinates: {name: (k, 2)}."""
    scene = GaitScene(seed=seed)
    t = np.arange(0, int(seconds * 1e9), FIELD_NS, dtype=np.int64)
    b = scene.markers(t)
    return {nm: np.stack([b.row[:, j] / 2.0, b.col[:, j]], axis=1) for j, nm in enumerate(b.names)}


def rect_entry(rel: np.ndarray, lattice, grow=(0.0, 0.0)) -> dict:
    """A rectangle [[matrix]] entry covering offsets ``rel`` (k, 2) plus ``grow`` and half a step.

    Returns the shape keys (``shape``, ``height``, ``width``, ``offset``) for a plan document.
    """
    lo = rel.min(axis=0) - np.asarray(grow)
    hi = rel.max(axis=0) + np.asarray(grow)
    return {"shape": "rectangle",
            "height": float(hi[0] - lo[0] + lattice.row_step),
            "width": float(hi[1] - lo[1] + lattice.col_step),
            "offset": [float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2)]}


def run_fields(plan: Plan, gf: GaitFields, costs: CostTable, d_rows: float | None = None) -> dict:
    """Run ``plan`` on every field through an ArrayPort; times priced with ``costs``.

    Returns
    -------
    dict
        ``time_ns`` (list per field), ``probes`` ({marker: list}), ``correct`` ({marker:
        fraction of fields where the marker was reported within half a diameter of its true
        centre}), ``failed`` (fields that failed), ``counts`` (operations summed).
    """
    d_r = gf.diameter_rows if d_rows is None else d_rows
    d_c = d_r * FIELD_ASPECT
    times, failed = [], 0
    probes: dict = {nm: [] for nm in plan.all_markers}
    good: Counter = Counter()
    total: Counter = Counter()
    for img, tr in zip(gf.images, gf.truth):
        port = ArrayPort(img)
        res = run_plan(port, plan)
        times.append(price_ns(port.counts, costs))
        total.update(port.counts)
        failed += res.failed is not None
        for nm in plan.all_markers:
            probes[nm].append((res.markers.get(nm) or {}).get("probes") or 0)
            c, t = res.centres.get(nm), tr.get(nm)
            if c is not None and t is not None:
                if ((c[0] - t[0]) / (d_r / 2)) ** 2 + ((c[1] - t[1]) / (d_c / 2)) ** 2 <= 1:
                    good[nm] += 1
    n = len(gf.images)
    return {"time_ns": times, "probes": probes, "correct": {nm: good[nm] / n for nm in probes},
            "failed": failed, "counts": dict(total)}


def host_run(plan: Plan, image: np.ndarray, costs: CostTable, first_reference=None):
    """Run ``plan`` once on the emulated host (field 0 in memory 0) and return (result, port).

    The host's clock starts when the field is complete in memory; ``port.elapsed_ns`` is the
    analysis time charged from ``costs``.  Reads outside the memory are bus errors.
    """
    fs = Framestore()
    fs.write(0, np.ascontiguousarray(image, dtype=np.uint8))
    t0 = row_written_ns(0, FIELD_ROWS - 1)
    host = Host(fs, Clock(t0), costs)
    port = host.port(0, 0, 0, t0 + FIELD_NS, overrun="late")
    return run_plan(port, plan, first_reference=first_reference), port


# -- (a) arc against straight lines --------------------------------------------------------

def _one(shape_entry: dict, lattice_defaults: dict, marker: str = "m") -> Plan:
    return parse_plan({"name": f"one-{shape_entry['shape']}", "marker_diameter": 10.24,
                       "defaults": dict(lattice_defaults),
                       "matrix": [dict(shape_entry, marker=marker, anchor="fixed")]})


def _sector_points(inner: float, outer: float, start: float, end: float) -> np.ndarray:
    """Dense boundary of an annular sector, (row, col) offsets in field lines and pixels."""
    th = np.radians(np.linspace(start, end, 721))
    pts = []
    for r in (inner, outer):
        pts.append(np.stack([r * np.cos(th), r * np.sin(th) * FIELD_ASPECT], axis=1))
    rr = np.linspace(inner, outer, 50)
    for a in (start, end):
        t = math.radians(a)
        pts.append(np.stack([rr * math.cos(t), rr * math.sin(t) * FIELD_ASPECT], axis=1))
    return np.concatenate(pts)


def arc_comparison(costs: CostTable, width_d: float = 0.0, base: str = "gait6-arc") -> dict:
    """An arc matrix against a triangle and a rectangle covering the same annular sector.

    The sector is the malleolus arc of ``base`` around the shank marker, widened radially to
    ``width_d`` marker diameters (0: the plan's own arc).  The triangle has its apex on the
    pivot, the sector's mid direction and span, and skips the rows inside the inner radius; the
    rectangle is the sector's bounding box; both get half a lattice step of margin.

    Returns
    -------
    dict
        Points, worst-case times (ns) and the break-even ``arc_point`` cost (ns) per shape.
    """
    data = plan_data(base)
    d = float(data.get("marker_diameter", 10.24))
    arc = next(m for m in data["matrix"] if m.get("shape") == "arc")
    defaults = data.get("defaults", {})
    mid_r = (arc["inner_radius"] + arc["outer_radius"]) / 2
    inner = max(arc["inner_radius"] - width_d * d / 2, 0.0)
    outer = max(arc["outer_radius"] + width_d * d / 2, inner + 0.5)
    if width_d == 0:
        inner, outer = arc["inner_radius"], arc["outer_radius"]
    start, end = arc["start_angle"], arc["end_angle"]
    arc_plan = _one({"shape": "arc", "inner_radius": inner, "outer_radius": outer,
                     "start_angle": start, "end_angle": end, "offset": [0, 0]}, defaults)
    lat = arc_plan.matrices[0].lattice
    half_span = (end - start) / 2
    step = lat.row_step
    tri_angle = min(2 * half_span + 2 * math.degrees(math.asin(min(1.0, step / 2 / max(inner, step)))),
                    179.0)
    skip = max(0, int(math.floor((inner * math.cos(math.radians(min(half_span, 89.0))) - step / 2)
                                 / lat.row_step)))
    tri_plan = _one({"shape": "triangle", "length": outer + step / 2, "angle": tri_angle,
                     "direction": (start + end) / 2, "skip_rows": skip, "offset": [0, 0]}, defaults)
    pts = _sector_points(inner, outer, start, end)
    rect = rect_entry(pts, lat)
    rect_plan = _one(rect, defaults)
    shapes = {"arc": arc_plan, "triangle": tri_plan, "rectangle": rect_plan}
    if width_d == 0 and base == "gait6-arc":
        g6 = plan_data("gait6")
        tri = next(m for m in g6["matrix"] if m.get("marker") == "malleolus")
        entry = {k: v for k, v in tri.items() if k in ("shape", "length", "angle", "direction",
                                                        "skip_rows")}
        shapes["gait6 triangle"] = _one(dict(entry, offset=[0, 0]), g6.get("defaults", {}))
    out: dict = {"sector": {"inner": inner, "outer": outer, "start_deg": start, "end_deg": end,
                            "width_d": width_d, "radius": mid_r}}
    n_arc = arc_plan.matrices[0].matrix.n_points
    for name, p in shapes.items():
        n = p.matrices[0].matrix.n_points
        out[name] = {"points": n, "worst_ns": worst_ns(p, costs),
                     "plan": p}
        if name != "arc":
            # n_straight * probe = n_arc * (probe + arc_point): the arc_point cost that breaks even
            out[name]["break_even_arc_point_ns"] = costs.probe_ns * (n - n_arc) / n_arc
    straight = min((k for k in shapes if k != "arc"), key=lambda k: out[k]["worst_ns"])
    out["best_straight"] = straight
    out["straight_faster"] = out[straight]["worst_ns"] < out["arc"]["worst_ns"]
    return out


# -- (b) helper marker ----------------------------------------------------------------------

def helper_plans(seed: int, far: str = "malleolus", first: str = "trochanter",
                 helper: str = "shank") -> dict:
    """Three plans that find ``far`` from ``first``: one big matrix, via a helper, via a marker.

    All start with gait6's fixed matrix for ``first``.  ``big``: one rectangle over ``far``'s
    offsets from ``first``.  ``helper``: a rectangle over ``helper``'s offsets (its centre not
    computed: its first white point anchors) and a rectangle over ``far``'s offsets from
    ``helper`` grown by half a diameter per axis (the white point can be anywhere on the
    helper).  ``centred``: the same two matrices, the helper's centre computed (no growth).
    """
    ex = excursions(seed)
    g6 = plan_data("gait6")
    defaults = g6.get("defaults", {})
    d = float(g6.get("marker_diameter", 10.24))
    first_m = next(m for m in g6["matrix"] if m.get("marker") == first)
    lat = parse_plan(g6, "gait6").matrices[0].lattice
    rel_far = ex[far] - ex[first]
    rel_help = ex[helper] - ex[first]
    rel_far_help = ex[far] - ex[helper]

    def mk(name, mats):
        return parse_plan({"name": name, "marker_diameter": d, "defaults": dict(defaults),
                           "matrix": [dict(first_m)] + mats}, name)

    big = mk("big", [dict(rect_entry(rel_far, lat), marker=far, anchor=first)])
    via = mk("helper", [dict(rect_entry(rel_help, lat), marker=helper, anchor=first, helper=True),
                        dict(rect_entry(rel_far_help, lat, (d / 2, d * FIELD_ASPECT / 2)),
                             marker=far, anchor=helper)])
    cen = mk("centred", [dict(rect_entry(rel_help, lat), marker=helper, anchor=first),
                         dict(rect_entry(rel_far_help, lat, (1.0, 1.0)), marker=far,
                              anchor=helper)])
    return {"big": big, "helper": via, "centred": cen}


# -- (c) scan order ---------------------------------------------------------------------------

def _with_defaults(name: str, **changes) -> Plan:
    data = plan_data(name)
    data.setdefault("defaults", {}).update(changes)
    return parse_plan(data, f"{name}.toml ({', '.join(f'{k}={v}' for k, v in changes.items())})")


def order_comparison(gf: GaitFields, costs: CostTable, name: str = "gait6") -> dict:
    """Probes per marker and per field with the plan's matrices in middle-out and raster order."""
    out = {}
    for order in ("middle", "raster"):
        p = _with_defaults(name, order=order)
        r = run_fields(p, gf, costs)
        tot = np.sum([r["probes"][nm] for nm in p.all_markers], axis=0)
        out[order] = {
            "mean_probes": {nm: float(np.mean(v)) for nm, v in r["probes"].items()},
            "max_probes": {nm: int(np.max(v)) for nm, v in r["probes"].items()},
            "points": {s.name: s.matrix.n_points for s in p.matrices},
            "field_mean_probes": float(tot.mean()), "field_max_probes": int(tot.max()),
            "field_mean_ns": float(np.mean(r["time_ns"])), "field_max_ns": int(np.max(r["time_ns"])),
            "worst_ns": worst_ns(p, costs), "correct": r["correct"], "failed": r["failed"]}
    return out


# -- (d) bounds checks ----------------------------------------------------------------------

def bounds_comparison(gf: GaitFields, costs: CostTable, name: str = "gait6") -> dict:
    """Worst-case and measured per-field time of a plan with and without boundary checks."""
    plain = load_plan(name)
    checked = _with_defaults(name, bounds_check=True)
    wp, wc = worst_case_counts(plain), worst_case_counts(checked)
    n_points = sum(s.matrix.n_points for s in plain.matrices)
    n_centres = int(wp.get("centre", 0))
    mp, mc = run_fields(plain, gf, costs), run_fields(checked, gf, costs)
    return {"points": n_points, "centres": n_centres,
            "worst_ns": price_ns(wp, costs), "worst_checked_ns": price_ns(wc, costs),
            "bounds_checks_worst": int(wc.get("bounds_check", 0)),
            "mean_ns": float(np.mean(mp["time_ns"])), "mean_checked_ns": float(np.mean(mc["time_ns"])),
            "max_ns": int(np.max(mp["time_ns"])), "max_checked_ns": int(np.max(mc["time_ns"])),
            "correct": mp["correct"], "correct_checked": mc["correct"],
            "plans": (plain, checked)}


def _edge_demo(gf: GaitFields, plans, costs: CostTable) -> dict:
    """Shift the lowest-foot field down until a matrix reads below the picture.

    The chain is started at the shifted trochanter (``first_reference``, as the tracking
    strategy does), so every matrix lands where it would for a subject standing lower in the
    picture.  The shift grows from the least that puts the foot matrix's last row below the
    picture until the unchecked plan ends in a bus error (at most until the malleolus itself
    would reach the edge).  Run on the emulated host without and with boundary checks.
    """
    plain, checked = plans
    j = int(np.argmax([t["malleolus"][0] if t.get("malleolus") else -1 for t in gf.truth]))
    tr = gf.truth[j]
    foot = next(s for s in plain.matrices if "heel" in s.markers)
    lowest = tr["malleolus"][0] + foot.offset[0] + foot.matrix.extent()[1]
    first = max(1, int(math.ceil(FIELD_ROWS - lowest)))
    last = max(first, int(math.floor(FIELD_ROWS - 1 - gf.diameter_rows / 2 - tr["malleolus"][0])))
    for shift in range(first, last + 1):
        img = np.zeros_like(gf.images[j])
        img[shift:] = gf.images[j][:-shift]
        ref = (tr["trochanter"][0] + shift, tr["trochanter"][1])
        r0, p0 = host_run(plain, img, costs, first_reference=ref)
        if r0.failed is not None:
            break
    r1, p1 = host_run(checked, img, costs, first_reference=ref)
    return {"field": gf.fields[j], "shift_rows": shift,
            "failed_without": r0.failed, "elapsed_without_ns": p0.elapsed_ns,
            "found_without": sorted(k for k, v in r0.centres.items() if v is not None),
            "failed_with": r1.failed, "elapsed_with_ns": p1.elapsed_ns,
            "found_with": sorted(k for k, v in r1.centres.items() if v is not None)}


# -- (e) exclusion areas ----------------------------------------------------------------------

def exclusion_comparison(gf: GaitFields, costs: CostTable, seed: int, name: str = "gait6") -> dict:
    """The plan's two-marker foot matrix (exclusion areas) against one matrix per foot marker."""
    data = plan_data(name)
    joint = parse_plan(copy.deepcopy(data), name)
    foot_i = next(i for i, m in enumerate(data["matrix"]) if "markers" in m)
    foot = data["matrix"][foot_i]
    anchor = foot["anchor"]
    ex = excursions(seed)
    lat = joint.matrices[foot_i].lattice
    split = copy.deepcopy(data)
    mats = []
    for nm in foot["markers"]:
        mats.append(dict(rect_entry(ex[nm] - ex[anchor], lat), marker=nm, anchor=anchor,
                         clear_anchor=True))
    split["matrix"] = data["matrix"][:foot_i] + mats + data["matrix"][foot_i + 1:]
    split["name"] = f"{name}-split-foot"
    sep = parse_plan(split, split["name"])
    rj, rs = run_fields(joint, gf, costs), run_fields(sep, gf, costs)
    fj = joint.matrices[foot_i]
    fs = sep.matrices[foot_i:foot_i + len(mats)]
    # the foot matrix on its own (its tests against earlier markers' areas left out: alone, the
    # plan has no earlier marker)
    alone = {k: v for k, v in foot.items() if k != "exclude"}
    wj = price_ns(worst_case_counts(parse_plan({"name": "j", "matrix": [
        dict(alone, anchor="fixed", offset=[0, 0], clear_anchor=False)],
        "defaults": data.get("defaults", {})}, "j")), costs)
    return {"joint_points": fj.matrix.n_points, "split_points": [s.matrix.n_points for s in fs],
            "joint_worst_ns": worst_ns(joint, costs), "split_worst_ns": worst_ns(sep, costs),
            "joint_matrix_worst_ns": wj,
            "joint_exclusion_checks_worst": int(worst_case_counts(joint).get("exclusion_check", 0)),
            "joint_mean_ns": float(np.mean(rj["time_ns"])), "split_mean_ns": float(np.mean(rs["time_ns"])),
            "joint_exclusion_checks_mean": rj["counts"].get("exclusion_check", 0) / len(gf.images),
            "split_exclusion_checks_mean": rs["counts"].get("exclusion_check", 0) / len(gf.images),
            "joint_correct": {k: rj["correct"][k] for k in foot["markers"]},
            "split_correct": {k: rs["correct"][k] for k in foot["markers"]},
            "plans": (joint, sep)}


# -- figures ----------------------------------------------------------------------------------

def _fig6(ctx: Context, a: dict) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = "matrices_fig6.png"
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.6), sharex=True, sharey=True)
    sec = a["sector"]
    bound = _sector_points(sec["inner"], sec["outer"], sec["start_deg"], sec["end_deg"])
    straight = a["best_straight"]
    for ax, key, title in ((axes[0], "arc", "(a) arc"), (axes[1], straight, f"(b) {straight}")):
        m = a[key]["plan"].matrices[0].matrix
        ax.plot(bound[:, 1], bound[:, 0], ",", color="tab:orange")
        ax.plot(m.cols, m.rows, "o", ms=3, color="tab:blue")
        ax.plot([0], [0], "k+", ms=10)
        ax.set_title(f"{title}: {m.n_points} points, worst "
                     f"{a[key]['worst_ns'] / 1e6:.2f} ms", fontsize=9)
        ax.set_xlabel("column from the pivot (pixels)")
        ax.set_aspect(FIELD_ASPECT)
    axes[0].set_ylabel("row from the pivot (field lines)")
    axes[0].invert_yaxis()
    axes[0].plot([], [], "o", ms=3, color="tab:blue", label="matrix point")
    axes[0].plot([], [], "-", lw=3, color="tab:orange",
                 label="sector the malleolus can lie in")
    axes[0].plot([], [], "k+", ms=10, linestyle="none", label="pivot: the shank marker")
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle("Fig. 6 redrawn: searching the malleolus on an arc or in straight lines",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(ctx.figure_path(name, "Fig. 6 redrawn on the gait plans' geometry: matrix points "
                                      "(blue) searching the malleolus on its arc (orange: the "
                                      "sector it can lie in) around the shank marker (+); (a) "
                                      "on the arc, (b) in straight lines. Titles give points "
                                      "and worst-case time under the run's cost table."), dpi=110)
    plt.close(fig)
    return name


def _fig7(ctx: Context, hp: dict, gf: GaitFields, costs: CostTable) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.patches import Rectangle

    name = "matrices_fig7.png"
    j = 0
    img = gf.images[j]
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 5.0), sharex=True, sharey=True)
    for ax, key, title in ((axes[0], "big", "(a) one big matrix"),
                           (axes[1], "helper", "(b) via a helper marker")):
        p = hp[key]
        ax.imshow(img > 0, cmap="gray", vmin=0, vmax=1.6, aspect=FIELD_ASPECT)
        known = {}
        res = run_plan(ArrayPort(img), p)
        for s in p.matrices:
            if s.anchor == "fixed":
                ref = (s.offset[0], s.offset[1])
            else:
                a = res.centres.get(s.anchor)
                if a is None:
                    continue
                ref = (a[0] + s.offset[0], a[1] + s.offset[1])
            rows, cols = s.matrix.place(int(math.floor(ref[0] + 0.5)), int(math.floor(ref[1] + 0.5)))
            ax.plot(cols, rows, "o", ms=2.5, label=f"{s.name}: {s.matrix.n_points} points"
                                                   + (" (helper)" if s.helper else ""))
            known[s.name] = ref
        n = sum(s.matrix.n_points for s in p.matrices[1:])
        ax.set_title(f"{title}: {n} points after the first marker,\nworst "
                     f"{worst_ns(p, costs) / 1e6:.1f} ms per field", fontsize=9)
        ax.add_patch(Rectangle((0, 0), 0, 0, facecolor=(0.62, 0.62, 0.62),
                               label="markers (white pixels of the field)"))
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.11), frameon=False)
        ax.set_xlim(40, 344)
        ax.set_ylim(FIELD_ROWS - 0.5, -0.5)
        ax.set_xlabel("column (pixels)")
    axes[0].set_ylabel("row (field lines)")
    fig.suptitle("Fig. 7 redrawn: a helper marker splits one big matrix into two small ones",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(ctx.figure_path(name, "Fig. 7 redrawn on a digitised gait field: the malleolus "
                                      "found from the trochanter (a) with one matrix covering "
                                      "all its places, (b) via the shank marker as a helper whose "
                                      "first white point, not its centre, anchors a smaller "
                                      "matrix."), dpi=110)
    plt.close(fig)
    return name


# -- the experiment -------------------------------------------------------------------------------

def _ms(ns: float) -> str:
    return f"{ns / 1e6:.2f} ms"


def arc_rule(arc_point_ms: float) -> Rule:
    """Fig. 6's rule at the cost table's ``arc_point`` (ms): straight lines faster in the worst
    case and on the mean of the gait fields."""
    return Rule.holds(
        f"reproduced when, at the assumed arc_point = {arc_point_ms:g} ms, straight lines are "
        f"faster than the arc both in the worst case (best straight matrix against the arc) "
        f"and in the mean time a gait field takes (gait6 against gait6-arc)",
        lambda d: d["plan_geometry"]["straight_faster"]
        and d["gait6_mean_ns"] < d["gait6_arc_mean_ns"])

HELPER_RULE = Rule.holds(
    "reproduced when the matrices via the helper marker hold fewer points and a shorter worst "
    "case than the one matrix from the trochanter",
    lambda d: (d["points"]["helper"] < d["points"]["big"]
               and d["worst_ns"]["helper"] < d["worst_ns"]["big"]))

MIDDLE_OUT_RULE = Rule.holds(
    "reproduced when the mean probes a field in middle-out order are fewer than in raster order",
    lambda d: d["middle"]["field_mean_probes"] < d["raster"]["field_mean_probes"])


def _bounds_shown(d) -> bool:
    demo = d["edge_demo"]
    return ((demo["failed_without"] or "").startswith("bus error")
            and demo["failed_with"] is None and d["added_worst_ns"] > 0)


BOUNDS_RULE = Rule.holds(
    "reproduced when the checks lengthen gait6's worst case and the field shifted off the "
    "picture ends in a bus error without them and completes with them", _bounds_shown)

EXCLUSION_RULE = Rule.holds(
    "reproduced when one matrix per foot marker has a shorter worst case than one matrix with "
    "exclusion checks", lambda d: d["split_worst_ns"] < d["joint_worst_ns"])


def run(ctx: Context) -> list[Claim]:
    """The five matrix sub-claims on the gait plans and digitised gait fields."""
    costs = ctx.costs
    n_fields = ctx.pick(150, 30)
    gf = gait_fields(n_fields, ctx.seed, film=ctx.film)
    ctx.scene["matrices"] = {"scene": "gait", "seed": ctx.seed, "fields": n_fields,
                             "every_nth_field": 5, "camera": "interline (paper's), no noise",
                             "plans": ["gait6", "gait6-arc"]}
    claims = []

    # (a) arc against straight lines
    a0 = arc_comparison(costs, 0.0)
    a1 = arc_comparison(costs, 1.0)
    fig6 = _fig6(ctx, a0)
    g6 = run_fields(load_plan("gait6"), gf, costs)
    g6a = run_fields(load_plan("gait6-arc"), gf, costs)
    s0 = a0["best_straight"]
    be = a0[s0]["break_even_arc_point_ns"]
    m6, m6a = float(np.mean(g6["time_ns"])), float(np.mean(g6a["time_ns"]))
    arc_pts = g6a["counts"].get("arc_point", 0) / n_fields
    # mean time of gait6-arc = (its time without arc points) + arc_pts * arc_point
    be_mean = ((m6 - (m6a - arc_pts * costs.arc_point_ns)) / arc_pts) if arc_pts else None
    worst_faster = a0["straight_faster"]

    def line(a, k):
        return (f"{k} {a[k]['points']} points, worst {_ms(a[k]['worst_ns'])}")

    note = (
        f"The malleolus moves on a circle of {a0['sector']['radius']:.1f} field lines around the "
        f"shank marker (same rigid link), between {a0['sector']['start_deg']:g} and "
        f"{a0['sector']['end_deg']:g} deg. Plan geometry (gait6-arc's arc): "
        + "; ".join(line(a0, k) for k in a0 if isinstance(a0[k], dict) and "points" in a0[k])
        + f" (one matrix, worst case = all points + one centre, arc points also charged "
        f"arc_point = {costs.arc_point_ns / 1e6:g} ms). The straight matrices are faster only "
        f"when an arc point costs more than {be / 1e6:.3f} ms extra "
        f"({be / costs.probe_ns:.2f} probes; break-even n_straight * probe = n_arc * (probe + "
        f"arc_point)). For a sector one marker diameter wide (Fig. 6's annulus): "
        + "; ".join(line(a1, k) for k in a1 if isinstance(a1[k], dict) and "points" in a1[k])
        + f", break-even {a1[a1['best_straight']]['break_even_arc_point_ns'] / 1e6:.3f} ms. On "
        f"{n_fields} gait fields the whole gait6 plan took {_ms(m6)} a field on average and "
        f"gait6-arc {_ms(m6a)}, of which {arc_pts:.1f} arc points a field at "
        f"{costs.arc_point_ns / 1e6:g} ms: on the mean the triangle is the faster when an arc "
        f"point costs more than "
        + (f"{be_mean / 1e6:.3f} ms" if be_mean is not None else "any amount")
        + f", in the worst case when it costs more than {be / 1e6:.3f} ms; this run assumes "
        f"{costs.arc_point_ns / 1e6:g} ms. The "
        f"two break-evens part because middle-out order finds the "
        f"malleolus after a part of either matrix only. The malleolus was reported "
        f"within half a diameter of its true centre in {100 * g6['correct']['malleolus']:.0f} % "
        f"of the fields with the triangle and {100 * g6a['correct']['malleolus']:.0f} % with the "
        f"arc (the wide triangle can find the heel first). The paper gives no time for an arc "
        f"point; the verdict turns on the cost table's arc_point entry, an assumption "
        f"({costs.arc_point_ns / 1e6:g} ms here).")
    claims.append(Claim(
        id="matrices-arc",
        claim="Computing points on an arc takes so long that scanning a few more points in "
              "straight lines is faster.",
        section="3.3, Fig. 6",
        paper="straight lines (more points) faster than an arc",
        emulator=(f"at arc_point = {costs.arc_point_ns / 1e6:g} ms (assumed): worst case arc "
                  f"{a0['arc']['points']} points {_ms(a0['arc']['worst_ns'])}, {s0} "
                  f"{a0[s0]['points']} points {_ms(a0[s0]['worst_ns'])} (break-even "
                  f"{be / 1e6:.3f} ms); mean a gait field gait6-arc {_ms(m6a)}, gait6 "
                  f"{_ms(m6)} (break-even "
                  + (f"{be_mean / 1e6:.3f} ms)" if be_mean is not None else "none: no arc point read)")),
        rule=arc_rule(costs.arc_point_ns / 1e6),
        note=note if worst_faster else note + (
            f" With this cost table the arc's worst case is shorter by "
            f"{_ms(a0[s0]['worst_ns'] - a0['arc']['worst_ns'])}: an arc point costs "
            f"{costs.arc_point_ns / 1e6:g} ms extra, below the break-even {be / 1e6:.3f} ms."),
        data={"plan_geometry": _strip(a0), "wide_sector": _strip(a1),
              "arc_point_ms": costs.arc_point_ns / 1e6,
              "gait6_mean_ns": m6, "gait6_arc_mean_ns": m6a,
              "gait6_arc_mean_arc_points": arc_pts,
              "break_even_arc_point_ns": {"worst_case": be, "mean": be_mean},
              "malleolus_correct": {"gait6": g6["correct"]["malleolus"],
                                    "gait6-arc": g6a["correct"]["malleolus"]}},
        figures=(fig6,)))

    # (b) helper marker
    hp = helper_plans(ctx.seed)
    fig7 = _fig7(ctx, hp, gf, costs)
    hres = {k: run_fields(p, gf, costs) for k, p in hp.items()}
    pts = {k: sum(s.matrix.n_points for s in p.matrices[1:]) for k, p in hp.items()}
    wst = {k: worst_ns(p, costs) for k, p in hp.items()}
    claims.append(Claim(
        id="matrices-helper",
        claim="An extra marker between two far-apart markers divides one large matrix into two "
              "smaller ones; its centre need not be computed.",
        section="3.8, Fig. 7",
        paper="fewer matrix points with a helper marker",
        emulator=(f"malleolus from trochanter: {pts['big']} points ({_ms(wst['big'])} worst per "
                  f"field) in one matrix, {pts['helper']} ({_ms(wst['helper'])}) via the shank "
                  f"marker as helper"),
        rule=HELPER_RULE,
        note=(f"The trochanter (hip) and the malleolus (ankle) are far apart and the knee moves "
              f"the malleolus over a wide area. Matrices sized from 60 s of the gait scene's "
              f"excursions (rectangles, the plans' hexagonal lattice, half a step of margin), after "
              f"gait6's fixed trochanter matrix. One matrix over every place of the malleolus "
              f"relative to the trochanter needs {pts['big']} points; via the shank marker as a "
              f"helper (its first white point anchors, so the second matrix is grown by half a "
              f"diameter each way) {pts['helper']} points "
              f"({' + '.join(str(s.matrix.n_points) for s in hp['helper'].matrices[1:])}); with the "
              f"shank's centre computed {pts['centred']} points plus one more centre. Worst case per "
              f"field including the trochanter matrix: {_ms(wst['big'])}, {_ms(wst['helper'])} "
              f"and {_ms(wst['centred'])}. Omitting the helper's centre saves its "
              f"{_ms(costs.centre_ns)} but the second matrix must then allow for wherever the "
              f"white point lies on the helper ({pts['helper'] - pts['centred']:+d} points), a net "
              f"{_ms(wst['centred'] - wst['helper'])} saved (negative: lost) against computing it. "
              f"On {n_fields} gait fields the malleolus was reported within half a diameter in "
              f"{100 * hres['big']['correct']['malleolus']:.0f} %, "
              f"{100 * hres['helper']['correct']['malleolus']:.0f} % and "
              f"{100 * hres['centred']['correct']['malleolus']:.0f} % of the fields (a rectangle "
              f"this size also holds the heel in some phases); mean time per field "
              f"{_ms(np.mean(hres['big']['time_ns']))}, "
              f"{_ms(np.mean(hres['helper']['time_ns']))} and "
              f"{_ms(np.mean(hres['centred']['time_ns']))}."),
        data={"points": pts, "worst_ns": wst,
              "matrix_points": {k: [s.matrix.n_points for s in p.matrices] for k, p in hp.items()},
              "correct_malleolus": {k: r["correct"]["malleolus"] for k, r in hres.items()},
              "mean_ns": {k: float(np.mean(r["time_ns"])) for k, r in hres.items()}},
        figures=(fig7,)))

    # (c) middle outwards against raster
    oc = order_comparison(gf, costs)
    mid, ras = oc["middle"], oc["raster"]
    per = "; ".join(f"{nm} {mid['mean_probes'][nm]:.1f} vs {ras['mean_probes'][nm]:.1f}"
                    for nm in mid["mean_probes"])
    claims.append(Claim(
        id="matrices-middle-out",
        claim="Scanning a matrix from the middle outwards lowers the mean time to find the marker.",
        section="3.7",
        paper="middle-out mean < raster mean",
        emulator=(f"gait6 on {n_fields} fields: {mid['field_mean_probes']:.1f} probes a field "
                  f"middle-out vs {ras['field_mean_probes']:.1f} raster (worst seen "
                  f"{mid['field_max_probes']} vs {ras['field_max_probes']})"),
        rule=MIDDLE_OUT_RULE,
        note=(f"The gait6 plan run on {n_fields} digitised gait fields (every 5th field, "
              f"{n_fields * 5 * FIELD_NS / 1e9:g} s of walking) with every matrix in middle-out order "
              f"and again in raster order. Mean probes per marker, middle-out vs raster: {per}. "
              f"Per field: mean {mid['field_mean_probes']:.1f} vs {ras['field_mean_probes']:.1f} "
              f"probes ({_ms(mid['field_mean_ns'])} vs {_ms(ras['field_mean_ns'])}), largest seen "
              f"{mid['field_max_probes']} vs {ras['field_max_probes']}; the static worst case is "
              f"the same, {_ms(mid['worst_ns'])}, since every point may have to be scanned in "
              f"either order. Markers reported within half a diameter: "
              + ", ".join(f"{nm} {100 * mid['correct'][nm]:.0f}/{100 * ras['correct'][nm]:.0f} %"
                          for nm in mid["correct"]) + " (middle/raster)."),
        data={k: {kk: vv for kk, vv in v.items()} for k, v in oc.items()}))

    # (d) bounds checks
    bc = bounds_comparison(gf, costs)
    demo = _edge_demo(gf, bc["plans"], costs)
    added = bc["worst_checked_ns"] - bc["worst_ns"]
    expect_added = (bc["points"] + 6 * bc["centres"]) * costs.bounds_check_ns
    shown = (demo["failed_without"] or "").startswith("bus error") and demo["failed_with"] is None
    claims.append(Claim(
        id="matrices-bounds",
        claim="Checking that matrix points lie inside the picture takes extra time; without the "
              "check a matrix off the picture reads memory that does not exist.",
        section="3.9",
        paper="bounds checks cost extra time; unchecked points off the picture read non-existent "
              "memory",
        emulator=(f"gait6 worst case {_ms(bc['worst_ns'])} without, {_ms(bc['worst_checked_ns'])} "
                  f"with checks (+{_ms(added)}); off the picture: "
                  f"{'bus error, field failed' if shown else 'no bus error'}"),
        rule=BOUNDS_RULE,
        note=(f"Boundary checks cost bounds_check = {costs.bounds_check_ns / 1e6:g} ms for each of "
              f"the plan's {bc['points']} matrix points and for each of the six chord runs of each "
              f"of its {bc['centres']} centres (clipped at the edge): "
              f"({bc['points']} + 6 x {bc['centres']}) x {costs.bounds_check_ns / 1e6:g} ms = "
              f"{_ms(expect_added)} added to the worst case ({_ms(bc['worst_ns'])} -> "
              f"{_ms(bc['worst_checked_ns'])} against the 20 ms field). On {n_fields} gait fields "
              f"the mean per-field time goes from {_ms(bc['mean_ns'])} to "
              f"{_ms(bc['mean_checked_ns'])} (largest {_ms(bc['max_ns'])} -> "
              f"{_ms(bc['max_checked_ns'])}). Off the picture: field {demo['field']} shifted "
              f"{demo['shift_rows']} field lines down (the subject lower in the picture) and run on "
              f"the emulated host from the shifted trochanter: without checks a matrix "
              f"reads below the memory -> {demo['failed_without'] or 'no failure'!s} after "
              f"{_ms(demo['elapsed_without_ns'])}, markers kept "
              f"{', '.join(demo['found_without']) or 'none'}; with checks the field completes "
              f"({_ms(demo['elapsed_with_ns'])}, found {', '.join(demo['found_with'])})."
              + ("" if added > 0 else " With this cost table a boundary check costs no time, so "
                 "the checks add nothing and the paper's 'extra time' does not appear.")
              + ("" if shown else " The shifted field did not end in a bus error without the "
                 "checks, or failed with them; see data.")),
        data={k: v for k, v in bc.items() if k != "plans"} | {"added_worst_ns": added,
                                                               "edge_demo": demo}))

    # (e) exclusion areas
    xc = exclusion_comparison(gf, costs, ctx.seed)
    cheaper = xc["split_worst_ns"] < xc["joint_worst_ns"]
    claims.append(Claim(
        id="matrices-exclusion",
        claim="Finding two markers in one matrix needs exclusion areas, which take extra time; "
              "matrices in which only one marker can be found are better where possible.",
        section="3.5",
        paper="exclusion checks take extra time; prefer one marker per matrix",
        emulator=(f"foot markers: one matrix {xc['joint_points']} points + exclusion checks, worst "
                  f"{_ms(xc['joint_worst_ns'])} per field; two matrices "
                  f"{'+'.join(map(str, xc['split_points']))} points, worst "
                  f"{_ms(xc['split_worst_ns'])}"),
        rule=EXCLUSION_RULE,
        note=(f"gait6's foot matrix finds heel and metatarsal in one rectangle of "
              f"{xc['joint_points']} points: after the first marker each later white point is "
              f"tested against its exclusion area (exclusion_check = "
              f"{costs.exclusion_check_ns / 1e6:g} ms), worst case "
              f"{xc['joint_exclusion_checks_worst']} checks. Replacing it with one rectangle per "
              f"marker sized from the scene's excursions relative to the malleolus "
              f"({' and '.join(map(str, xc['split_points']))} points): worst case per field "
              f"{_ms(xc['joint_worst_ns'])} -> {_ms(xc['split_worst_ns'])}; on {n_fields} gait "
              f"fields mean {_ms(xc['joint_mean_ns'])} -> {_ms(xc['split_mean_ns'])} "
              f"({xc['joint_exclusion_checks_mean']:.1f} -> "
              f"{xc['split_exclusion_checks_mean']:.1f} exclusion checks a field). Reported within "
              f"half a diameter: "
              + ", ".join(f"{k} {100 * xc['joint_correct'][k]:.0f} -> "
                          f"{100 * xc['split_correct'][k]:.0f} %" for k in xc["joint_correct"])
              + ". The separate matrices' ranges overlap where the foot is flat, so a matrix "
                "can still meet the other marker; the comparison is of time, not of which is "
                "more robust."
              + ("" if cheaper else " Here the two separate matrices hold more points than the "
                 "exclusion checks they save.")),
        data={k: v for k, v in xc.items() if k != "plans"}))
    return claims


def _strip(a: dict) -> dict:
    """``arc_comparison`` output without the Plan objects (for results.json)."""
    return {k: ({kk: vv for kk, vv in v.items() if kk != "plan"} if isinstance(v, dict) else v)
            for k, v in a.items()}
