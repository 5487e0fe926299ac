"""Designing a search plan from a recorded trace, and judging plans on its fields (section 2, 3).

The paper says a suitable number of skipped matrix rows "was determined for each trial", and
that the algorithm rests on prior knowledge of the motion.  :func:`design_plan` turns that
knowledge, measured on a trace, into a plan; :func:`evaluate_plan` judges any plan by running it
on the trace's stored fields.

What the designer does, in order:

1. **Measure** every marker's excursion over the fields where it is visible: its own range of
   centres (for a matrix at a fixed place) and its range relative to every other marker
   (for a matrix anchored on that marker), in field lines and pixels.
2. **Chain**: the first matrix is a rectangle at a fixed place for the marker that moves least
   (3.6).  Then, like Prim's spanning tree, the cheapest link is added again and again: a
   marker not yet in the chain, anchored on one already in it (or fixed), whichever needs the
   fewest lattice points to cover the measured excursion plus the margin.  A link whose anchor
   is hidden while the marker is visible costs the fields it would lose.
3. **Shape**: of a rectangle (centred on the middle of the excursion) and a triangle (apex on
   the anchor, its axis through the middle of the excursion's directions, rows skipped up to the
   smallest distance measured, its far corners cut at the largest, 3.3), the one with the
   smaller worst case.  Scanning is middle out (3.7).
4. **Neighbours**: the designer places every matrix on the trace's true centres, field by field,
   and looks which other markers its points can touch.  An earlier marker is excluded (3.5,
   3.6: its exclusion area ignores its white points; the anchor's round core is cleared once,
   for free).  A later one is moved before it in the chain when that is possible; when each of
   two markers can be touched by the other's matrix (a close pair, where geometry alone cannot
   tell them apart), the order along the chain decides: the first is found where it is
   expected, middle out, and the second excludes it.
5. **Judge and repair**: the plan is run on every stored field (:func:`evaluate_plan`).  A
   marker that is missed while its anchor was found gets a wider margin; one that is found in
   another marker's place gets that marker excluded (or a wider exclusion area).  This repeats
   until nothing improves.

Everything is in field lines (rows) and pixels (cols); an excursion in pixels is divided by the
aspect (1.125 pixels per field line of a round object) where physical distances are needed.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 3.2-3.9.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from .accuracy import MarkerAccuracy, is_wrong
from .check import check_plan
from .lattice import FIELD_ASPECT, HEX_LIMIT, SQUARE_LIMIT
from .plan import PICTURE_SHAPE, Plan, parse_plan
from .port import ArrayPort, ForwardingPort, PlainPort
from .batch import run_batch
from .search import run_plan

__all__ = ["Evaluation", "Design", "Candidate", "Optimised", "evaluate_plan", "design_plan",
           "optimise_plan", "worst_case_ns", "plan_toml", "LATTICE_LIMITS", "MARGIN_RANGE",
           "SPACING_MIN", "EVALUATIONS_RANGE", "Proposal", "rigid_partners", "propose_helpers",
           "place_helper", "RIGID_TOLERANCE"]

LATTICE_LIMITS: dict[str, float] = {"square": math.floor(SQUARE_LIMIT * 1000) / 1000,
                                     "hexagonal": math.floor(HEX_LIMIT * 1000) / 1000}
"""Largest spacing (marker diameters, to 3 decimals) at which no marker escapes, per lattice."""
MARGIN_RANGE: tuple[float, float] = (0.0, 2.0)
"""Sane range of the margin round a measured excursion, in marker diameters."""
SPACING_MIN: float = 0.2
"""Smallest lattice spacing the designer accepts, in marker diameters."""

_LOSS = 0.005         # share of a marker's fields a link may lose to its hidden anchor
_TARGET = 0.99        # correct rate a designed plan aims at for every marker
_REPAIRS = 12          # rounds of judge-and-repair at most
_MARGIN_STEP = 0.25    # marker diameters added to a matrix whose marker was missed
_EXCL_MAX = 1.6        # largest exclusion radius tried, marker diameters
_EXCL_MIN = 0.6        # smallest (0.5 is the marker's own radius)


# -- costs -------------------------------------------------------------------------------

def _cost(costs) -> Callable[[str], int]:
    if callable(getattr(costs, "ns", None)):
        return costs.ns
    if isinstance(costs, Mapping):
        return lambda op: int(costs.get(op, 0))
    raise TypeError(f"costs must be a cost table with ns(op) or a mapping op -> ns, got {costs!r}")


def worst_case_ns(plan: Plan, costs) -> int:
    """The plan's static worst case (:func:`fir.check.check_plan`) in ns with ``costs``."""
    ns = _cost(costs)
    return int(sum(n * ns(op) for op, n in check_plan(plan).counts.items()))


# -- judging -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """A plan run on every stored field of a trace.

    Attributes
    ----------
    plan : str
    fields : int
    markers : dict
        ``{marker: {visible, found, wrong, correct_rate, found_rate}}`` as
        :class:`fir.accuracy.MarkerAccuracy` counts them.
    confused : dict
        ``{marker: {other: fields}}``: fields where the find lay nearer ``other``'s true centre.
    anchor_lost : dict
        ``{marker: fields}`` visible but its matrix could not be placed (anchor not found).
    probes_mean, probes_max : float, int
        Matrix points scanned a field.
    mean_ms, max_ms : float
        Time a field from the operations done, with the cost table.
    worst_ms : float
        The plan's static worst case.
    failed : int
        Fields that ended with a read outside the picture.
    deadline : int
        Fields ended at the budget.
    """

    plan: str
    fields: int
    markers: dict
    confused: dict
    anchor_lost: dict
    probes_mean: float
    probes_max: int
    mean_ms: float
    max_ms: float
    worst_ms: float
    failed: int
    deadline: int = 0

    @property
    def min_correct(self) -> float:
        """The lowest correct rate of any marker visible in some field (1.0 if none is)."""
        rates = [m["correct_rate"] for m in self.markers.values() if m["correct_rate"] is not None]
        return min(rates) if rates else 1.0

    def to_json(self) -> dict:
        """JSON form."""
        return {"plan": self.plan, "fields": self.fields, "markers": self.markers,
                "confused": self.confused, "anchor_lost": self.anchor_lost,
                "probes_mean": round(self.probes_mean, 3), "probes_max": self.probes_max,
                "mean_ms": round(self.mean_ms, 6), "max_ms": round(self.max_ms, 6),
                "worst_case_ms": round(self.worst_ms, 6), "min_correct": self.min_correct,
                "failed_fields": self.failed, "deadline_fields": self.deadline}


def _check_fields(fields, truth, names) -> tuple[np.ndarray, tuple[str, ...]]:
    names = tuple(names)
    truth = np.asarray(truth, dtype=float)
    if truth.ndim != 3 or truth.shape[2] != 2 or truth.shape[1] != len(names):
        raise ValueError(f"truth must have shape (fields, {len(names)}, 2) for names {names}, "
                         f"got {truth.shape}")
    if fields is not None and len(fields) != truth.shape[0]:
        raise ValueError(f"fields holds {len(fields)} fields, truth {truth.shape[0]}")
    return truth, names


def evaluate_plan(plan: Plan, fields, truth, names, costs,
                  budget_ns: int | None = 20_000_000) -> Evaluation:
    """Run ``plan`` on every stored field and count how often each marker is named right.

    Parameters
    ----------
    plan : Plan
    fields : sequence of ndarray, each (rows, cols)
        The fields as stored (non-zero = white), (row, col) in field lines and pixels.
    truth : ndarray, shape (fields, markers, 2)
        True centres (row, col) in field coordinates, NaN where not visible.
    names : sequence of str
        The markers of ``truth``; the plan's markers must be among them.
    costs : CostTable or mapping op -> ns
    budget_ns : int or None
        The field's time: a field whose work would pass it is ended there, as the rig's
        ``abandon`` mode does (what was found before is kept); None runs every field to its end.

    Returns
    -------
    Evaluation
    """
    truth, names = _check_fields(fields, truth, names)
    ns = _cost(costs)
    missing = [m for m in plan.markers if m not in names]
    if missing:
        raise ValueError(f"plan {plan.name!r} has markers {', '.join(missing)} that the trace "
                         f"lacks (it has {', '.join(names)})")
    col = {m: names.index(m) for m in plan.markers}
    acc = MarkerAccuracy()
    confused: dict[str, Counter] = {m: Counter() for m in plan.markers}
    lost: Counter = Counter()
    anchor_of = {m: s.anchor for s in plan.matrices for m in s.markers}
    probes, times = [], []
    failed = deadline = 0
    # every field in one call of the batch path; its counts give each field's time, and a
    # field whose work would pass the budget is run again, ended at the deadline
    batch = run_batch(fields, plan) if truth.shape[0] else None
    spent_all = (sum(np.asarray(batch.ops[op], dtype=np.int64) * ns(op) for op in batch.ops)
                 if batch is not None else np.zeros(0, np.int64))
    for f in range(truth.shape[0]):
        spent = int(spent_all[f])
        if budget_ns is not None and spent > budget_ns:
            port = ArrayPort(fields[f])
            res = run_plan(PlainPort(_Deadline(port, ns, budget_ns)), plan)
            spent = sum(n * ns(op) for op, n in port.counts.items())
            n_probe = port.counts["probe"]
            deadline += 1
        else:
            res = batch.field(f)
            n_probe = int(batch.ops["probe"][f])
        probes.append(n_probe)
        times.append(spent)
        if res.failed and res.failed != "deadline":
            failed += 1
        t = {m: (None if np.isnan(truth[f, i, 0]) else (float(truth[f, i, 0]),
                                                          float(truth[f, i, 1])))
             for m, i in col.items()}
        every = {m: (None if np.isnan(truth[f, i, 0]) else tuple(truth[f, i]))
                 for i, m in enumerate(names)}
        centres = {m: res.centres.get(m) for m in plan.markers}
        # judged against every marker of the trace, not only the plan's: a find in the place
        # of a marker the plan leaves out is wrong too (fir-rig run judges the plan's alone)
        acc.add(every, {"centres": centres, "failed": res.failed}, f)
        for m in plan.markers:
            got = centres[m]
            if t[m] is None:
                continue
            if got is None:
                a = anchor_of[m]
                if a != "fixed" and res.centres.get(a) is None:
                    lost[m] += 1
                continue
            if is_wrong(got, m, every):
                near = min((q for q in names if every[q] is not None),
                           key=lambda q: math.hypot(got[0] - every[q][0], got[1] - every[q][1]))
                confused[m][near] += 1
    js = acc.to_json()["markers"]
    markers = {m: {k: js[m][k] for k in ("visible", "found", "wrong", "correct_rate",
                                          "found_rate")} for m in plan.markers}
    n = max(len(probes), 1)
    return Evaluation(plan.name, truth.shape[0], markers,
                      {m: dict(c) for m, c in confused.items() if c}, dict(lost),
                      sum(probes) / n, max(probes, default=0), sum(times) / n / 1e6,
                      max(times, default=0) / 1e6, worst_case_ns(plan, costs) / 1e6, failed,
                      deadline)


class _Deadline(ForwardingPort):
    """Forwards to a port and raises :class:`TimeoutError` once its work passes ``budget_ns``.

    Wrapped in :class:`fir.port.PlainPort` (one point, one pixel a call), it ends a field at the
    first operation that takes it past the budget, as the rig abandons a field at its deadline.
    """

    def __init__(self, port, ns, budget_ns: int) -> None:
        super().__init__(port)
        self._ns, self._budget = ns, budget_ns
        self.spent = 0

    def _spend(self, op: str, n: int) -> None:
        self.spent += n * self._ns(op)
        if self.spent > self._budget:
            raise TimeoutError("deadline")

    def scan(self, rows, cols, op: str = "probe") -> int:
        i = self._port.scan(rows, cols, op)
        self._spend(op, len(rows) if i < 0 else i + 1)
        return i

    def run(self, row, col, drow, dcol, limit) -> int:
        before = self._port.counts["pixel"]
        n = self._port.run(row, col, drow, dcol, limit)
        self._spend("pixel", self._port.counts["pixel"] - before)
        return n

    def read(self, rows, cols, op: str = "pixel"):
        out = self._port.read(rows, cols, op)
        self._spend(op, len(rows))
        return out

    def charge(self, op: str, count: int = 1) -> None:
        self._port.charge(op, count)
        self._spend(op, count)


# -- measuring ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _Range:
    """Measured range of an offset (rows, cols) over ``n`` fields, and its distances."""

    rows: tuple[float, float]
    cols: tuple[float, float]
    n: int
    dist: tuple[float, float]      # physical distance from the anchor, field lines
    angles: tuple[float, float]    # direction from the anchor, deg (0 = down, 90 = right)


def _range(d: np.ndarray, aspect: float) -> _Range | None:
    ok = np.isfinite(d[:, 0])
    if not ok.any():
        return None
    d = d[ok]
    dist = np.hypot(d[:, 0], d[:, 1] / aspect)
    ang = np.degrees(np.arctan2(d[:, 1] / aspect, d[:, 0]))
    mid = math.degrees(math.atan2(float(np.mean(np.sin(np.radians(ang)))),
                                  float(np.mean(np.cos(np.radians(ang))))))
    rel = (ang - mid + 180.0) % 360.0 - 180.0
    return _Range((float(d[:, 0].min()), float(d[:, 0].max())),
                  (float(d[:, 1].min()), float(d[:, 1].max())), int(ok.sum()),
                  (float(dist.min()), float(dist.max())),
                  (mid + float(rel.min()), mid + float(rel.max())))


# -- plan documents ------------------------------------------------------------------------

def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        return repr(round(v, 3))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)  # pragma: no cover


def plan_toml(doc: dict, header: list[str] = (), notes: Mapping[int, list[str]] | None = None) -> str:
    """A plan document (as :func:`fir.plan.parse_plan` takes it) written as TOML with comments.

    ``header`` lines open the file; ``notes[i]`` lines precede matrix ``i``.
    """
    out = [f"# {h}".rstrip() for h in header]
    for k in ("name", "description", "marker_diameter", "picture"):
        if k in doc:
            out.append(f"{k} = {_fmt(doc[k])}")
    if doc.get("defaults"):
        out += ["", "[defaults]"] + [f"{k} = {_fmt(v)}" for k, v in doc["defaults"].items()]
    for i, m in enumerate(doc["matrix"]):
        out.append("")
        out += [f"# {n}".rstrip() for n in (notes or {}).get(i, [])]
        out.append("[[matrix]]")
        out += [f"{k} = {_fmt(v)}" for k, v in m.items()]
    return "\n".join(out) + "\n"


# -- designing -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Design:
    """A designed plan, its TOML (with the designer's comments) and its judgement.

    Attributes
    ----------
    plan : Plan
    toml : str
    evaluation : Evaluation or None
        On the trace's stored fields (None when none were given).
    order : tuple of str
        The chain, first matrix first.
    close_pairs : tuple of (str, str, float)
        Neighbours: pairs whose matrices can each touch the other's marker, with their closest
        measured distance in marker diameters.
    cut : tuple of (str, float)
        When the plan does not fit the budget: its matrices by worst-case ms, dearest first.
    fits : bool
    helpers : tuple of str
        The helper markers the plan uses (found, not reported; 3.8).
    """

    plan: Plan
    toml: str
    evaluation: Evaluation | None
    order: tuple[str, ...]
    close_pairs: tuple[tuple[str, str, float], ...]
    cut: tuple[tuple[str, float], ...]
    fits: bool
    helpers: tuple[str, ...] = ()


@dataclass
class _Matrix:
    markers: list
    anchor: str
    margin: float
    exclude: list = field(default_factory=list)
    exclusion_radius: float = 1.0
    entry: dict = field(default_factory=dict)
    note: list = field(default_factory=list)


class _Designer:
    def __init__(self, truth, names, diameter, picture, aspect, lattice, spacing, margin, costs,
                 fields, name, helpers=()):
        self.truth, self.names = truth, names
        self.d, self.picture, self.aspect = diameter, picture, aspect
        self.lattice, self.spacing, self.margin = lattice, spacing, margin
        self.costs, self.fields, self.name = costs, fields, name
        self.vis = np.isfinite(truth[..., 0])
        self.idx = {m: i for i, m in enumerate(names)}
        self.markers = [m for m in names if self.vis[:, self.idx[m]].any() and m not in helpers]
        # markers of the trace the plan may use as helpers (3.8): found, never reported
        self.helpers = [m for m in names if self.vis[:, self.idx[m]].any() and m in helpers]
        probe = parse_plan({"name": "probe", "marker_diameter": diameter,
                            "defaults": {"lattice": lattice, "spacing": spacing},
                            "matrix": [{"marker": "x", "shape": "rectangle", "height": 1,
                                        "width": 1, "offset": [0, 0]}]})
        lat = probe.matrices[0].lattice
        self.step = (lat.row_step, lat.col_step)
        # per-field motion (field lines, pixels a field) widens a marker's disc: the camera
        # integrates over two fields, so a streak reaches one field's travel either side
        v = np.abs(np.diff(truth, axis=0))
        v = np.nan_to_num(np.concatenate([v[:1], v], axis=0) if len(v) else np.zeros_like(truth))
        self._cost_cache: dict = {}
        self.reach = np.stack([diameter / 2 + 1 + v[..., 0],
                               diameter * aspect / 2 + 1 + v[..., 1]], axis=-1)
        # a helper anchors on its first white point, anywhere on its streak: the matrices
        # anchored on it are widened by that reach (marker diameters, the larger axis)
        self._slack = {h: float(np.nanmax(np.maximum(self.reach[:, self.idx[h], 0] / diameter,
                                                     self.reach[:, self.idx[h], 1] /
                                                     (diameter * aspect))))
                       for h in self.helpers}

    def slack(self, anchor: str) -> float:
        """Margin added round a matrix anchored on ``anchor`` (marker diameters)."""
        return self._slack.get(anchor, 0.0)

    # offsets ----------------------------------------------------------------------------
    def rel(self, m: str, a: str) -> np.ndarray:
        p = self.truth[:, self.idx[m]]
        if a == "fixed":
            return p.copy()
        return p - self.truth[:, self.idx[a]]

    def covis(self, m: str, a: str) -> float:
        vm = self.vis[:, self.idx[m]]
        if a == "fixed":
            return 1.0
        return float((vm & self.vis[:, self.idx[a]]).sum() / max(vm.sum(), 1))

    def est_points(self, m, a, margin) -> float:
        """Lattice points of the cheapest shape for marker ``m`` anchored on ``a``."""
        key = (m, a, margin)
        if key not in self._cost_cache:
            best = math.inf
            for shape, _ in self.shape_entries(_Matrix([m], a, margin)):
                e = self.entry(_Matrix([m], "fixed", margin), shape)
                try:
                    p = parse_plan(self.doc([], [e]))
                except ValueError:
                    continue
                best = min(best, p.matrices[0].matrix.n_points)
            self._cost_cache[key] = best
        return self._cost_cache[key]

    # chain --------------------------------------------------------------------------------
    def chain(self, before, helpers=frozenset(), anchors=None) -> list[tuple[str, str]]:
        """(marker, anchor) in chain order, respecting ``before`` = {(first, later)}.

        ``helpers`` (of :attr:`helpers`) join the chain as markers any later link may anchor
        on; a helper no link anchors on is left out.  ``anchors`` = {marker: anchor} forces
        a link (taken once its anchor is in the chain).
        """
        anchors = anchors or {}
        nodes = self.markers + [h for h in self.helpers if h in helpers]
        absolute = {m: self.est_points(m, "fixed", self.margin) for m in self.markers}
        seen = [m for m in self.markers if not any((q, m) in before for q in nodes)
                and anchors.get(m, "fixed") == "fixed"]
        root = min(seen or self.markers, key=lambda m: (absolute[m], self.markers.index(m)))
        out = [(root, "fixed")]
        done = {root}
        while len(done) < len(nodes):
            best = None
            for m in nodes:
                if m in done or any((q, m) in before and q not in done for q in nodes):
                    continue
                for a in ["fixed"] + [x for x, _ in out]:
                    if m in anchors and a != anchors[m]:
                        continue
                    # a link that loses more than 0.5 % of the marker's fields (its anchor
                    # hidden) is taken only when no other is left
                    cost = (1 - self.covis(m, a) > _LOSS, self.est_points(m, a, self.margin))
                    if best is None or cost < best[0]:
                        best = (cost, m, a)
            if best is None:     # the constraints leave nothing: take the rest as measured
                rest = [m for m in nodes if m not in done]
                best = ((True, 0), rest[0], out[-1][0])
            out.append((best[1], best[2]))
            done.add(best[1])
        while True:              # helpers nothing anchors on are left out
            used = {a for _, a in out}
            idle = [m for m, _ in out if m in self.helpers and m not in used]
            if not idle:
                return out
            out = [(m, a) for m, a in out if m not in idle]

    # shapes -------------------------------------------------------------------------------
    def shape_entries(self, mx: _Matrix) -> list[tuple[dict, list]]:
        d, asp = self.d, self.aspect
        rr = [_range(self.rel(m, mx.anchor), asp) for m in mx.markers]
        rr = [r for r in rr if r is not None]
        rows = (min(r.rows[0] for r in rr), max(r.rows[1] for r in rr))
        cols = (min(r.cols[0] for r in rr), max(r.cols[1] for r in rr))
        mg = mx.margin + self.slack(mx.anchor)
        mr, mc = mg * d, mg * d * asp
        who = mx.markers[0] if mx.anchor == "fixed" else f"{mx.markers[0]} - {mx.anchor}"
        n = sum(r.n for r in rr)
        meas = (f"{who}: rows {rows[0]:.1f}..{rows[1]:.1f}, cols {cols[0]:.1f}..{cols[1]:.1f} "
                f"over {n} fields; margin {mx.margin:g} d")
        if self.slack(mx.anchor):
            meas += (f" + {self.slack(mx.anchor):.2f} d, since helper {mx.anchor} anchors on "
                     f"its first white point, anywhere on its streak")
        rect = {"shape": "rectangle",
                "height": round(rows[1] - rows[0] + 2 * mr, 1),
                "width": round(cols[1] - cols[0] + 2 * mc, 1),
                "offset": [round((rows[0] + rows[1]) / 2, 1), round((cols[0] + cols[1]) / 2, 1)]}
        out = [(rect, [meas])]
        if mx.anchor != "fixed" and len(rr) == 1:
            r = rr[0]
            spread = r.angles[1] - r.angles[0]
            rmin = r.dist[0]
            if rmin > mg * d + d:
                dang = math.degrees(math.asin(min(1.0, mg * d / rmin)))
                angle = spread + 2 * dang
                if angle < 170:
                    axis = (r.angles[0] + r.angles[1]) / 2
                    dd = np.hypot(*(self.rel(mx.markers[0], mx.anchor)[:, :] /
                                    np.array([1.0, asp])).T)
                    ang = np.degrees(np.arctan2(self.rel(mx.markers[0], mx.anchor)[:, 1] / asp,
                                                self.rel(mx.markers[0], mx.anchor)[:, 0]))
                    ok = np.isfinite(dd)
                    along = dd[ok] * np.cos(np.radians(ang[ok] - axis))
                    length = float(along.max()) + mg * d
                    near = float(along.min()) - mg * d
                    skip = max(0, int(near // self.step[0]))
                    tri = {"shape": "triangle", "length": round(length, 1),
                           "angle": round(angle, 1), "direction": round(axis, 1),
                           "skip_rows": skip,
                           "max_distance": round(r.dist[1] + mg * d, 1),
                           "offset": [0, 0]}
                    out.append((tri, [meas + f"; distance {r.dist[0]:.1f}..{r.dist[1]:.1f} "
                                       f"lines, direction {r.angles[0]:.0f}..{r.angles[1]:.0f} "
                                       f"deg (0 = down)"]))
        return out

    def entry(self, mx: _Matrix, shape: dict) -> dict:
        e = {}
        if len(mx.markers) == 1:
            e["marker"] = mx.markers[0]
        else:
            e["markers"] = list(mx.markers)
        e.update({k: v for k, v in shape.items() if k != "offset"})
        if mx.markers[0] in self.helpers:
            e["helper"] = True
        e["anchor"] = mx.anchor
        e["offset"] = shape["offset"]
        if mx.anchor != "fixed":
            a = self.truth[:, self.idx[mx.anchor]]
            ok = np.isfinite(a[:, 0])
            e["anchor_range"] = {"rows": [math.floor(a[ok, 0].min()) - 2,
                                          math.ceil(a[ok, 0].max()) + 2],
                                 "cols": [math.floor(a[ok, 1].min()) - 2,
                                          math.ceil(a[ok, 1].max()) + 2]}
        return e

    def doc(self, mats: list[_Matrix], entries: list[dict]) -> dict:
        used = [m for x in mats for m in x.markers if m in self.helpers]
        return {"name": self.name, "description": f"designed for {', '.join(self.markers)}"
                + (f" (helpers {', '.join(used)})" if used else ""),
                "marker_diameter": round(self.d, 3),
                "picture": {"rows": self.picture[0], "cols": self.picture[1]},
                "defaults": {"lattice": self.lattice, "spacing": self.spacing,
                             "order": "middle"},
                "matrix": entries}

    def build(self, mats: list[_Matrix]) -> tuple[dict, Plan]:
        """Each matrix's cheapest shape (by worst case), then the plan's edges made safe."""
        entries = []
        for mx in mats:
            best = None
            for shape, note in self.shape_entries(mx):
                e = self.entry(mx, shape)
                self.finish(mx, e)
                try:
                    p = parse_plan(self.doc(mats, entries + [e]))
                except ValueError:
                    continue
                ms = worst_case_ns(p, self.costs)
                if best is None or ms < best[0]:
                    best = (ms, e, note)
            if best is None:
                raise ValueError(f"no matrix holds a lattice point for {mx.markers}")
            mx.entry, mx.note = best[1], best[2]
            entries.append(best[1])
        doc = self.doc(mats, entries)
        plan = parse_plan(doc)
        chk = check_plan(plan)
        for i, mc in enumerate(chk.matrices):
            if mc.leaves_picture and not entries[i].get("bounds_check"):
                entries[i]["bounds_check"] = True
        return doc, parse_plan(doc)

    def finish(self, mx: _Matrix, e: dict) -> None:
        if mx.anchor in self.helpers:
            # the reference is the helper's first white point, not its centre: its whole
            # streak is left out by its exclusion area instead (3.5)
            if mx.anchor not in mx.exclude:
                mx.exclude.insert(0, mx.anchor)
        elif mx.anchor != "fixed":
            e["clear_anchor"] = True
        if mx.exclude:
            e["exclude"] = list(mx.exclude)
        if mx.exclusion_radius != 1.0 or mx.exclude or len(mx.markers) > 1:
            e["exclusion_radius"] = round(mx.exclusion_radius, 2)
        if len(mx.markers) > 1:
            ex = []
            for m in mx.markers:
                r = self.rel(m, mx.anchor)
                ok = np.isfinite(r[:, 0])
                ex.append([round(float(np.median(r[ok, 0])) - e["offset"][0], 1),
                           round(float(np.median(r[ok, 1])) - e["offset"][1], 1)])
            e["expect"] = ex

    # neighbours ---------------------------------------------------------------------------
    def touches(self, plan: Plan, i: int, q: str) -> int:
        """Fields where matrix ``i``'s points, placed on the true anchor, touch ``q``'s streak."""
        spec = plan.matrices[i]
        iq = self.idx[q]
        if spec.anchor == "fixed":
            ref = np.tile(np.floor(np.array(spec.offset) + 0.5), (self.truth.shape[0], 1))
        else:
            ref = np.floor(self.truth[:, self.idx[spec.anchor]] + np.array(spec.offset) + 0.5)
        pr = ref[:, :1] + spec.matrix.rows[None, :]
        pc = ref[:, 1:] + spec.matrix.cols[None, :]
        qr, qc = self.truth[:, iq, :1], self.truth[:, iq, 1:]
        rr, rc = self.reach[:, iq, :1], self.reach[:, iq, 1:]
        hit = ((pr - qr) / rr) ** 2 + ((pc - qc) / rc) ** 2 <= 1.0
        return int(np.nansum(hit.any(axis=1) & np.isfinite(qr[:, 0])))

    def closest(self, a: str, b: str) -> float:
        d = self.truth[:, self.idx[a]] - self.truth[:, self.idx[b]]
        dist = np.hypot(d[:, 0], d[:, 1] / self.aspect)
        return float(np.nanmin(dist)) / self.d if np.isfinite(dist).any() else math.inf


def _check_helpers(helpers, names) -> tuple[str, ...]:
    if isinstance(helpers, str):
        raise TypeError(f"helpers must be a sequence of marker names, got the string {helpers!r}")
    helpers = tuple(helpers)
    bad = [h for h in helpers if h not in names]
    if bad:
        raise ValueError(f"helpers {', '.join(map(repr, bad))} are not markers of the trace "
                         f"(it has {', '.join(names)})")
    if len(set(helpers)) != len(helpers):
        raise ValueError(f"helpers names a marker twice: {helpers!r}")
    return helpers


def design_plan(truth, names, *, costs, fields=None, diameter: float = 10.24,
                picture: tuple[int, int] = PICTURE_SHAPE, aspect: float = FIELD_ASPECT,
                lattice: str = "hexagonal", spacing: float | None = None, margin: float = 0.25,
                budget_ns: int = 20_000_000, name: str = "designed",
                helpers: Sequence[str] = ()) -> Design:
    """Design a search plan for the markers of a trace.

    Parameters
    ----------
    truth : ndarray, shape (fields, markers, 2)
        True centres (row, col) in field lines and pixels, NaN where not visible.
    names : sequence of str
        The markers of ``truth``; those never visible are left out of the plan.
    costs : CostTable or mapping op -> ns
    fields : sequence of ndarray (rows, cols), optional
        The stored fields; with them the plan is judged and repaired on the trace.
    diameter : float
        Marker diameter, field lines (> 0).
    picture : (int, int)
    aspect : float
    lattice : {"hexagonal", "square"}
    spacing : float, optional
        Marker diameters, SPACING_MIN .. the lattice's covering limit (default the limit).
    margin : float
        Round each measured excursion, marker diameters, in :data:`MARGIN_RANGE`.
    budget_ns : int
        The field's time (> 0).
    name : str
    helpers : sequence of str
        Markers of ``names`` the plan may use as helpers (3.8, Fig. 7): found by their first
        white point, never reported, never required.  Each is tried where it would split a
        long link, and kept only when the plan's worst case falls while every other marker is
        named right as often (up to 99 %).

    Returns
    -------
    Design

    Raises
    ------
    ValueError
        For a parameter out of its range (named, with its value).
    """
    if lattice not in LATTICE_LIMITS:
        raise ValueError(f"lattice must be one of {', '.join(LATTICE_LIMITS)}, got {lattice!r}")
    limit = LATTICE_LIMITS[lattice]
    if spacing is None:
        spacing = limit
    if not (isinstance(spacing, (int, float)) and SPACING_MIN <= spacing <= limit + 1e-9):
        raise ValueError(f"spacing must lie in {SPACING_MIN}..{limit:.3f} marker diameters for "
                         f"the {lattice} lattice, got {spacing!r}")
    if not (isinstance(margin, (int, float)) and MARGIN_RANGE[0] <= margin <= MARGIN_RANGE[1]):
        raise ValueError(f"margin must lie in {MARGIN_RANGE[0]:g}..{MARGIN_RANGE[1]:g} marker "
                         f"diameters, got {margin!r}")
    if not (isinstance(diameter, (int, float)) and diameter > 0 and math.isfinite(diameter)):
        raise ValueError(f"diameter must be a number > 0 (field lines), got {diameter!r}")
    if isinstance(budget_ns, bool) or not isinstance(budget_ns, int) or budget_ns <= 0:
        raise ValueError(f"budget_ns must be a whole number > 0, got {budget_ns!r}")
    truth, names = _check_fields(fields, truth, names)
    helpers = _check_helpers(helpers, names)
    des = _Designer(truth, names, float(diameter), tuple(picture), aspect, lattice,
                    float(spacing), float(margin), costs, fields, name, helpers)
    if not des.markers:
        raise ValueError("truth: no marker is visible in any field; nothing to design for")

    judge = _Judge(fields, truth, names, costs, budget_ns)
    return _finish(des, _design(des, _State(), judge, budget_ns), budget_ns)


@dataclass(frozen=True)
class _State:
    """What the designer chose beyond the measured motion: one point of the search.

    ``before`` = {(first, later)} orders the chain; ``margins`` and ``exclusion`` are
    per-marker margins and exclusion radii (marker diameters); ``extra_exclude`` adds
    excluded markers; ``groups`` finds a later marker in an earlier one's matrix;
    ``helpers`` are the helper markers in use; ``anchors`` forces links.  Every field is a
    sorted tuple, so two equal states are equal values.
    """

    before: frozenset = frozenset()
    margins: tuple = ()
    exclusion: tuple = ()
    extra_exclude: tuple = ()
    groups: tuple = ()
    helpers: frozenset = frozenset()
    anchors: tuple = ()

    def get(self, what: str) -> dict:
        return dict(getattr(self, what))

    def put(self, what: str, key, value) -> "_State":
        d = self.get(what)
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value
        return replace(self, **{what: tuple(sorted(d.items()))})


class _Judge:
    """Runs plans on the trace's fields (:func:`evaluate_plan`), counting the runs."""

    def __init__(self, fields, truth, names, costs, budget_ns, limit: int | None = None) -> None:
        self.fields, self.truth, self.names = fields, truth, names
        self.costs, self.budget_ns = costs, budget_ns
        self.limit = limit
        self.runs = 0
        self._seen: dict[str, Evaluation] = {}

    @property
    def left(self) -> bool:
        return self.fields is not None and (self.limit is None or self.runs < self.limit)

    def __call__(self, plan: Plan, doc: dict | None = None) -> Evaluation:
        key = repr(doc) if doc is not None else None
        if key is not None and key in self._seen:
            return self._seen[key]
        ev = evaluate_plan(plan, self.fields, self.truth, self.names, self.costs, self.budget_ns)
        self.runs += 1
        if key is not None:
            self._seen[key] = ev
        return ev


@dataclass
class _Built:
    state: _State
    pairs: dict
    mats: list
    doc: dict
    plan: Plan
    ev: Evaluation | None


def _layout(des: _Designer, st: _State) -> _Built:
    """The chain for ``st``, with the later markers a matrix can touch moved before it."""
    before = set(st.before)
    pairs: dict[tuple[str, str], float] = {}
    for _ in range(len(des.markers + des.helpers) ** 2 + 1):
        mats, doc, plan = _assemble(des, replace(st, before=frozenset(before)))
        # later markers a matrix can touch go first, unless that makes a cycle
        changed = False
        order = [m for s in plan.matrices for m in s.markers]
        for i, spec in enumerate(plan.matrices):
            m = spec.markers[0]
            if m in des.helpers:
                continue       # it must come before what it anchors: judged, not reordered
            for q in order[order.index(m) + 1:]:
                if (q, m) in before or des.touches(plan, i, q) == 0:
                    continue
                if _reaches(before | {(q, m)}, m, q):
                    pairs.setdefault(tuple(sorted((m, q))), des.closest(m, q))
                    continue
                before.add((q, m))
                changed = True
        if not changed:
            break
    return _Built(replace(st, before=frozenset(before)), pairs, mats, doc, plan, None)


def _build(des: _Designer, st: _State, pairs: dict, judge: "_Judge") -> _Built:
    mats, doc, plan = _assemble(des, st)
    return _Built(st, pairs, mats, doc, plan, judge(plan, doc))


def _flip(built: _Built, a: str, b: str) -> _State:
    order = [m for s in built.plan.matrices for m in s.markers]
    first, second = (a, b) if order.index(a) < order.index(b) else (b, a)
    return replace(built.state, before=(built.state.before - {(first, second)})
                   | {(second, first)})


def _design(des: _Designer, st: _State, judge: "_Judge", budget_ns: int) -> _Built:
    """Lay out, judge and repair from ``st``; then helpers; then fit the budget."""
    cur = _layout(des, st)
    if not judge.left:
        cur.ev = judge(cur.plan, cur.doc) if judge.fields is not None else None
        return cur
    cur = _settle(des, cur, judge)
    cur = _try_helpers(des, cur, judge)
    return _narrow(des, cur, judge, budget_ns)


def _settle(des: _Designer, cur: _Built, judge: "_Judge") -> _Built:
    """Judge ``cur``, both orders of each close pair, then repair one change at a time."""
    cur.ev = judge(cur.plan, cur.doc)
    # a close pair: which goes first along the chain is decided by judging both orders
    for a, b in sorted(cur.pairs):
        if not judge.left:
            break
        nxt = _build(des, _flip(cur, a, b), cur.pairs, judge)
        if _better(nxt.ev, cur.ev):
            cur = nxt
    for _ in range(_REPAIRS):
        improved = False
        for st in _tweaks(des, cur.plan, cur.ev, cur.state):
            if not judge.left:
                return cur
            nxt = _build(des, st, cur.pairs, judge)
            if _better(nxt.ev, cur.ev):
                cur, improved = nxt, True
                break
        if not improved:
            break
    return cur


def _keeps(new: Evaluation, old: Evaluation) -> bool:
    """Whether ``new`` names every marker at least as well as ``old`` (or the target)."""
    return all((new.markers[m]["correct_rate"] or 0) >= min(_TARGET, st["correct_rate"])
               for m, st in old.markers.items() if st["correct_rate"] is not None)


def _try_helpers(des: _Designer, cur: _Built, judge: "_Judge") -> _Built:
    """Each helper of the trace in turn (3.8): kept when it lowers the worst case and every
    marker stays named as well."""
    for h in des.helpers:
        if h in cur.state.helpers or not judge.left:
            continue
        trial = _layout(des, replace(cur.state, helpers=cur.state.helpers | {h}))
        if h not in trial.plan.all_markers:
            continue           # nothing would anchor on it
        trial = _settle(des, trial, judge)
        if trial.ev.worst_ms < cur.ev.worst_ms and _keeps(trial.ev, cur.ev) and \
                trial.ev.min_correct >= min(_TARGET, cur.ev.min_correct):
            cur = trial
    return cur


def _narrow(des: _Designer, cur: _Built, judge: "_Judge", budget_ns: int) -> _Built:
    """Over the budget: narrow the margins of the dearest matrices while every marker is
    still named as well as the target (or as before, when that was below it)."""
    ns = _cost(des.costs)
    while cur.ev.worst_ms * 1e6 > budget_ns and judge.left:
        chk = check_plan(cur.plan)
        dear = sorted(chk.matrices, key=lambda mc: -sum(n * ns(op) for op, n in mc.counts.items()))
        done = False
        for mc in dear:
            m = mc.markers[0]
            mg = cur.state.get("margins").get(m, des.margin)
            if mg <= 0 or not judge.left:
                continue
            nxt = _build(des, cur.state.put("margins", m, max(0.0, mg - _MARGIN_STEP / 2)),
                         cur.pairs, judge)
            if nxt.ev.worst_ms < cur.ev.worst_ms and _keeps(nxt.ev, cur.ev):
                cur, done = nxt, True
                break
        if not done:
            break
    return cur


def _tweaks(des: _Designer, plan: Plan, ev: Evaluation, st: _State):
    """Changes worth judging for the markers not always named right, one at a time.

    Missed while its anchor was found: a wider margin, or (when it excludes a neighbour, whose
    area may swallow it) a smaller exclusion area.  Missed because its anchor, a helper, was
    not found: a wider margin for the helper.  Found in an earlier marker's place: that
    marker excluded, or a larger exclusion area.  Found in a later marker's place: a narrower
    margin, or both found in one matrix and named by their expected places (3.5).
    """
    order = [m for s in plan.matrices for m in s.markers]
    spec = {m: s for s in plan.matrices for m in s.markers}
    margins, exclusion = st.get("margins"), st.get("exclusion")
    extra = {m: set(q) for m, q in st.extra_exclude}
    for m, stm in ev.markers.items():
        if stm["correct_rate"] is None or stm["correct_rate"] >= 1.0:
            continue
        missed = stm["visible"] - stm["found"] - ev.anchor_lost.get(m, 0)
        mg, ex = margins.get(m, des.margin), exclusion.get(m, 1.0)
        a = spec[m].anchor
        if ev.anchor_lost.get(m, 0) and a in des.helpers:
            ag = margins.get(a, des.margin)
            if ag + _MARGIN_STEP <= MARGIN_RANGE[1]:
                yield st.put("margins", a, ag + _MARGIN_STEP)
        if missed > 0 and mg + _MARGIN_STEP <= MARGIN_RANGE[1]:
            yield st.put("margins", m, mg + _MARGIN_STEP)
        if missed > 0 and spec[m].exclude and ex - 0.2 >= _EXCL_MIN:
            yield st.put("exclusion", m, round(ex - 0.2, 2))
        for q in ev.confused.get(m, {}):
            if q not in order:
                continue
            if order.index(q) > order.index(m):
                if mg > 0:
                    yield st.put("margins", m, max(0.0, mg - _MARGIN_STEP))
                if len(spec[m].markers) == 1 and len(spec[q].markers) == 1 and \
                        q not in des.helpers:
                    yield replace(st, groups=(*st.groups, (m, q)))
                continue
            if q not in extra.get(m, set()):
                yield st.put("extra_exclude", m, tuple(sorted(extra.get(m, set()) | {q})))
            elif ex + 0.1 <= _EXCL_MAX:
                yield st.put("exclusion", m, round(ex + 0.1, 2))


def _better(a: Evaluation, b: Evaluation) -> bool:
    """Whether ``a`` names the markers better than ``b`` (then by worst case)."""
    ka = (round(a.min_correct, 6), sum(m["correct_rate"] or 0 for m in a.markers.values()))
    kb = (round(b.min_correct, 6), sum(m["correct_rate"] or 0 for m in b.markers.values()))
    if ka != kb:
        return ka > kb
    return a.worst_ms < b.worst_ms


def _reaches(before: set, a: str, b: str) -> bool:
    """Whether ``before`` orders ``a`` before ``b``, directly or through others."""
    todo, seen = [a], {a}
    while todo:
        x = todo.pop()
        for (p, q) in before:
            if p == x and q not in seen:
                if q == b:
                    return True
                seen.add(q)
                todo.append(q)
    return False


def _assemble(des: _Designer, st: _State):
    links = des.chain(st.before, st.helpers, dict(st.anchors))
    margins, exclusion = st.get("margins"), st.get("exclusion")
    extra_exclude = {m: set(q) for m, q in st.extra_exclude}
    mats = [_Matrix([m], a, margins.get(m, des.margin),
                     exclusion_radius=exclusion.get(m, 1.0)) for m, a in links]
    for first, second in st.groups:        # found together, at the place of the first
        at = {mx.markers[0]: mx for mx in mats if len(mx.markers) == 1}
        if first in at and second in at:
            at[first].markers.append(second)
            mats.remove(at[second])
    doc, plan = des.build(mats)
    # earlier markers (but the anchor, whose core is cleared) that a matrix can touch: excluded
    for i, mx in enumerate(mats):
        m = mx.markers[0]
        for q in [x for earlier in mats[:i] for x in earlier.markers]:
            if q == mx.anchor and q not in extra_exclude.get(m, set()):
                continue
            if q in extra_exclude.get(m, set()) or des.touches(plan, i, q):
                if q not in mx.exclude:
                    mx.exclude.append(q)
    if any(mx.exclude for mx in mats):
        doc, plan = des.build(mats)
    return mats, doc, plan


def _finish(des: _Designer, built: _Built, budget_ns) -> Design:
    mats, doc, plan, ev, pairs = built.mats, built.doc, built.plan, built.ev, built.pairs
    chk = check_plan(plan)
    ns = _cost(des.costs)
    per = [(mc.name, sum(n * ns(op) for op, n in mc.counts.items()) / 1e6) for mc in chk.matrices]
    worst = worst_case_ns(plan, des.costs)
    fits = worst <= budget_ns
    header = [f"{plan.name}: designed by fir-rig plan design from the measured motion of "
              f"{len(des.markers)} markers over {des.truth.shape[0]} fields.",
              f"Lattice {des.lattice} at {des.spacing:g} d ({des.step[0]} lines x {des.step[1]} "
              f"px); each matrix covers its marker's measured excursion relative to its anchor "
              f"plus a margin.",
              f"Chain: {' -> '.join(m for mx in mats for m in mx.markers)} (the first moves "
              f"least; each next link is the cheapest in lattice points).",
              f"Static worst case {worst / 1e6:.2f} ms of {budget_ns / 1e6:g} ms: "
              f"{'fits' if fits else 'DOES NOT FIT'}."]
    used = [m for mx in mats for m in mx.markers if m in des.helpers]
    if used:
        header.append(f"Helpers (3.8, Fig. 7): {', '.join(used)}, markers the trace carries "
                      f"that no plan marker needs; each is found by its first white point (no "
                      f"centre computed, not reported) and anchors the next link, which splits "
                      f"a long link's large matrix into two smaller ones. Kept because the "
                      f"worst case fell with every marker named as well.")
    if ev is not None:
        header.append("Judged on the trace's fields: " + ", ".join(
            f"{m} {100 * st['correct_rate']:.1f} %" for m, st in ev.markers.items()
            if st["correct_rate"] is not None) + f" named right; {ev.probes_mean:.1f} probes a "
            f"field on average.")
    for (a, b), dist in sorted(pairs.items()):
        header.append(f"Neighbours {a} / {b}: as near as {dist:.2f} d; each one's matrix can "
                      f"touch the other, so the chain's order decides: the second's matrix "
                      f"leaves the first out (its round core cleared, or its exclusion area).")
    notes = {}
    for i, mx in enumerate(mats):
        lines = list(mx.note)
        if mx.markers[0] in des.helpers:
            lines.append(f"helper {mx.markers[0]}: its first white point anchors "
                         + ", ".join(x.markers[0] for x in mats if x.anchor == mx.markers[0]))
        for q in mx.exclude:
            lines.append(f"exclude {q}: its streak can lie on this matrix's points (measured on "
                         f"the true centres, or a find in its place when judged)")
        if mx.entry.get("bounds_check"):
            lines.append("bounds_check: placed on the anchor's measured range, a point can fall "
                         "off the picture (3.9)")
        notes[i] = lines
    text = plan_toml(doc, header, notes)
    cut = tuple(sorted(per, key=lambda x: -x[1])) if not fits else ()
    return Design(plan, text, ev, tuple(m for mx in mats for m in mx.markers),
                  tuple((a, b, d) for (a, b), d in sorted(pairs.items())), cut, fits,
                  tuple(used))


# -- helpers to stick on the body ------------------------------------------------------------

RIGID_TOLERANCE = 0.25
"""Largest change of distance (marker diameters) over a trace for two markers to count as one
rigid segment seen from the side."""
_HELPER_AT = (0.5, 0.75)   # how far towards the far marker a proposed helper sits


@dataclass(frozen=True)
class Proposal:
    """A helper marker the lab could stick on the body: a fixed point of a rigid segment.

    The segment is seen through two of its markers, ``anchor`` (the origin) and ``partner``
    (the direction); the point sits at ``along`` (towards ``partner``) and ``across`` (to
    its right, seen with the segment pointing down) in field lines, in the segment's own
    frame, so it moves with the segment.  It is ``fraction`` of the way from ``anchor`` to
    where ``toward`` (the marker of the dear link) lies in that frame, on average.
    """

    name: str
    anchor: str
    partner: str
    toward: str
    fraction: float
    along: float
    across: float

    def describe(self) -> str:
        """One sentence a lab can act on."""
        return (f"{self.name}: a marker on the segment of {self.anchor} and {self.partner}, "
                f"{self.along:.1f} field lines along {self.anchor} -> {self.partner} and "
                f"{self.across:.1f} across (in the segment's own frame), "
                f"{self.fraction:g} of the way from {self.anchor} towards where {self.toward} "
                f"lies on average")


def _frame(pos: np.ndarray, ia: int, ip: int, aspect: float):
    """Origin (K, 2) and unit axes u, v (K, 2) of the segment of markers ``ia``, ``ip`` in
    round units (rows, cols / aspect)."""
    o = pos[:, ia] * np.array([1.0, 1.0 / aspect])
    d = pos[:, ip] * np.array([1.0, 1.0 / aspect]) - o
    u = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    return o, u, v


def rigid_partners(pos: np.ndarray, names, diameter: float, aspect: float) -> dict:
    """{marker: [markers at a distance that varies by at most RIGID_TOLERANCE d]}.

    ``pos`` (K, markers, 2) holds (row, col) in lines and pixels of ``aspect`` pixels a line
    (NaN where hidden); pairs seen together in fewer than half the fields are left out.
    """
    out = {m: [] for m in names}
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i == j:
                continue
            d = pos[:, i] - pos[:, j]
            dist = np.hypot(d[:, 0], d[:, 1] / aspect)
            ok = np.isfinite(dist)
            if ok.sum() >= max(2, pos.shape[0] // 2) and \
                    float(dist[ok].max() - dist[ok].min()) <= RIGID_TOLERANCE * diameter:
                out[a].append(b)
    return out


def propose_helpers(pos: np.ndarray, names, links, diameter: float, aspect: float,
                    taken=()) -> list[Proposal]:
    """Helpers to stick on the body for the dear ``links`` (marker, anchor), dearest first.

    For each link whose anchor has a rigid partner (:func:`rigid_partners`), a point of the
    anchor's segment at :data:`_HELPER_AT` of the way towards where the marker lies on
    average in that segment's frame (3.8, Fig. 7: an extra marker between two far-apart
    markers).  ``pos`` as :func:`rigid_partners`; ``taken`` names already in use.
    """
    partners = rigid_partners(pos, names, diameter, aspect)
    idx = {m: i for i, m in enumerate(names)}
    out, used = [], set(names) | set(taken)
    for m, a in links:
        if a == "fixed" or not partners.get(a):
            continue
        p = partners[a][0]
        o, u, v = _frame(pos, idx[a], idx[p], aspect)
        rel = pos[:, idx[m]] * np.array([1.0, 1.0 / aspect]) - o
        along, across = np.sum(rel * u, axis=1), np.sum(rel * v, axis=1)
        ok = np.isfinite(along) & np.isfinite(across)
        if not ok.any():
            continue
        la, lc = float(np.median(along[ok])), float(np.median(across[ok]))
        for t in _HELPER_AT:
            name = f"{a}_{m}_{round(100 * t)}"
            if name in used:
                continue
            used.add(name)
            out.append(Proposal(name, a, p, m, t, t * la, t * lc))
    return out


def place_helper(pos: np.ndarray, names, prop: Proposal, aspect: float,
                 scale: float = 1.0) -> np.ndarray:
    """(K, 2) positions (row, col) of ``prop`` in ``pos``'s coordinates, NaN where its
    segment is hidden; ``scale`` converts the proposal's field lines into ``pos``'s lines."""
    o, u, v = _frame(pos, list(names).index(prop.anchor), list(names).index(prop.partner),
                     aspect)
    q = o + scale * (prop.along * u + prop.across * v)
    return q * np.array([1.0, aspect])


# -- optimising ----------------------------------------------------------------------------

_SIZE_KEYS = ("height", "width", "length", "max_distance", "inner_radius", "outer_radius",
              "angle")
_SCALES = (0.8, 0.9, 1.1, 1.25)


@dataclass(frozen=True)
class Candidate:
    """A plan judged on the trace: ``label`` says how it was made."""

    label: str
    plan: Plan
    toml: str
    evaluation: Evaluation

    def to_json(self) -> dict:
        """JSON form."""
        return {"label": self.label, **self.evaluation.to_json()}


@dataclass(frozen=True)
class Optimised:
    """What :func:`optimise_plan` found.

    Attributes
    ----------
    candidates : tuple of Candidate
    frontier : tuple of Candidate
        Fastest first; each names its worst marker better than every faster one.
    best : Candidate
        The fastest that meets ``min_correct`` within the budget; else the fastest that meets
        it over the budget (its dearest matrices are the ones to cut); else the one whose worst
        marker is named right most often.
    meets : bool
    """

    candidates: tuple[Candidate, ...]
    frontier: tuple[Candidate, ...]
    best: Candidate
    meets: bool


def _scaled(doc: dict, s: float, name: str) -> dict:
    out = {k: v for k, v in doc.items() if k != "matrix"}
    out["name"] = name
    mats = []
    for m in doc["matrix"]:
        m = dict(m)
        for k in _SIZE_KEYS:
            if k in m:
                m[k] = round(min(m[k] * s, 179.0) if k == "angle" else m[k] * s, 2)
        mats.append(m)
    out["matrix"] = mats
    return out


def _relattice(doc: dict, kind: str, spacing: float) -> dict:
    out = dict(doc)
    out["defaults"] = dict(doc.get("defaults", {}), lattice=kind, spacing=spacing)
    out["matrix"] = [{k: v for k, v in m.items() if k not in ("lattice", "spacing")}
                     for m in doc["matrix"]]
    return out


EVALUATIONS_RANGE = (10, 5000)
"""Sane range of the number of plans :func:`optimise_plan` may judge on the trace."""


def optimise_plan(plan: Plan, truth, names, *, fields, costs, doc: dict | None = None,
                  diameter: float = 10.24, objective: str = "worst-ms", min_correct: float = 0.99,
                  budget_ns: int = 20_000_000, name: str = "optimised", helpers: Sequence[str] = (),
                  evaluations: int = 300, progress: Callable | None = None) -> Optimised:
    """Search a plan's parameters, judging every candidate on the trace's fields.

    First the plan as given and its sizes scaled by 0.8, 0.9, 1.1 and 1.25 (on its own
    lattice and on the other at its covering limit, when its TOML ``doc`` is given).  Then a
    local search (coordinate descent, first improvement) from the plan :func:`design_plan`
    makes on each lattice at its covering limit: one change at a time -- one matrix's margin
    up or down by 1/8 d, the margin of every matrix, the spacing x0.9 or back, the other
    lattice, the order of a close pair, another anchor for a marker, a helper taken or
    dropped, an exclusion radius +-0.1 d -- each judged on every field
    (:func:`evaluate_plan`), kept when it ranks better, until no change does or
    ``evaluations`` plans have been judged.  A plan ranks better when it meets
    ``min_correct`` within the budget and is faster (by ``objective``); short of that, when it
    meets ``min_correct`` and its worst case is lower; short of that, when its worst marker is
    named right more often.  The search is deterministic: the changes are tried in a fixed
    order.

    Parameters
    ----------
    plan : Plan
    truth, names, fields, costs, diameter, helpers
        As :func:`design_plan`.
    doc : dict, optional
        The plan's TOML document (for scaled variants).
    objective : {"worst-ms", "mean-ms"}
    min_correct : float
        0..1: every marker's correct rate must reach it.
    budget_ns : int
    name : str
    evaluations : int
        Most plans judged on the trace, in :data:`EVALUATIONS_RANGE` (10..5000); a plan judged
        once is not judged again.
    progress : callable, optional
        Called as ``progress(judged, evaluations, best)`` after each judgement (``best`` the
        best :class:`Candidate` so far), for a front end to report a long run.

    Returns
    -------
    Optimised
    """
    if objective not in ("worst-ms", "mean-ms"):
        raise ValueError(f"objective must be 'worst-ms' or 'mean-ms', got {objective!r}")
    if not (isinstance(min_correct, (int, float)) and 0 <= min_correct <= 1):
        raise ValueError(f"min_correct must lie in 0..1, got {min_correct!r}")
    if isinstance(budget_ns, bool) or not isinstance(budget_ns, int) or budget_ns <= 0:
        raise ValueError(f"budget_ns must be a whole number > 0, got {budget_ns!r}")
    if isinstance(evaluations, bool) or not isinstance(evaluations, int) or \
            not EVALUATIONS_RANGE[0] <= evaluations <= EVALUATIONS_RANGE[1]:
        raise ValueError(f"evaluations must be a whole number in {EVALUATIONS_RANGE[0]}.."
                         f"{EVALUATIONS_RANGE[1]}, got {evaluations!r}")
    truth, names = _check_fields(fields, truth, names)
    helpers = _check_helpers(helpers, names)
    budget_ms = budget_ns / 1e6
    obj = (lambda e: e.worst_ms) if objective == "worst-ms" else (lambda e: e.mean_ms)

    def rank(e: Evaluation) -> tuple:
        if e.min_correct >= min_correct and e.worst_ms <= budget_ms:
            return (0, obj(e), e.worst_ms)
        if e.min_correct >= min_correct:
            return (1, e.worst_ms, obj(e))
        return (2, -round(e.min_correct, 6), e.worst_ms)

    cands: list[Candidate] = []
    best: list = [None]

    def note(c: Candidate) -> None:
        cands.append(c)
        if best[0] is None or rank(c.evaluation) < rank(best[0].evaluation):
            best[0] = c
        if progress is not None:
            progress(judge.runs, evaluations, best[0])

    judge = _Judge(fields, truth, names, costs, budget_ns, limit=evaluations)

    def given(label: str, p: Plan, text: str, d: dict | None) -> None:
        if judge.left:
            note(Candidate(label, p, text, judge(p, d)))

    given(f"{plan.name} as given", plan, plan_toml(doc) if doc else "", doc)
    if doc is not None:
        kinds = {s.lattice.kind for s in plan.matrices}
        for kind, limit in LATTICE_LIMITS.items():
            base = doc if kind in kinds else _relattice(doc, kind, round(limit, 3))
            for s in _SCALES + ((1.0,) if kind not in kinds else ()):
                d = _scaled(base, s, name)
                try:
                    p = parse_plan(d)
                except ValueError:
                    continue
                given(f"{plan.name} x{s:g} {kind}", p,
                      plan_toml(d, [f"{name}: {plan.name}'s sizes x {s:g} on the {kind} "
                                    f"lattice, chosen by fir-rig plan optimise"]), d)

    def designer(kind: str, spacing: float, margin: float) -> _Designer:
        return _Designer(truth, names, float(diameter), tuple(plan.picture), plan.aspect, kind,
                         float(spacing), float(margin), costs, fields, name, helpers)

    made: dict[int, tuple] = {}      # id(candidate) -> (designer, built), to write it

    def judged(label: str, des: _Designer, b: _Built) -> Candidate:
        c = Candidate(label, b.plan, plan_toml(b.doc), b.ev)
        made[id(c)] = (des, b)
        note(c)
        return c

    def label_of(des: _Designer, what: str) -> str:
        return f"{des.lattice} {des.spacing:g} d margin {des.margin:g}: {what}"

    for kind, limit in LATTICE_LIMITS.items():
        if not judge.left:
            break
        des = designer(kind, limit, 0.25)
        before = judge.runs
        cur = _design(des, _State(), judge, budget_ns)
        if cur.ev is None or judge.runs == before:
            continue
        c = judged(label_of(des, "designed"), des, cur)
        improved = True
        while improved and judge.left:
            improved = False
            for what, des2, trial in _moves(des, cur):
                if not judge.left:
                    break
                try:
                    b = trial()
                except ValueError:
                    continue       # a change that leaves a matrix without a point
                b.ev = judge(b.plan, b.doc)
                c2 = judged(label_of(des2, what), des2, b)
                if rank(c2.evaluation) < rank(c.evaluation):
                    des, cur, c, improved = des2, b, c2, True
                    break
    ranked = sorted(cands, key=lambda c: (obj(c.evaluation), -c.evaluation.min_correct))
    frontier, top = [], -1.0
    for c in ranked:
        if c.evaluation.min_correct > top:
            frontier.append(c)
            top = c.evaluation.min_correct
    win = best[0]
    if id(win) in made:            # written with the designer's comments
        des, b = made[id(win)]
        win = Candidate(win.label, win.plan, _finish(des, b, budget_ns).toml, win.evaluation)
    if not any(c.plan is win.plan for c in frontier):
        frontier.append(win)
        frontier.sort(key=lambda c: obj(c.evaluation))
    frontier = [win if c.plan is win.plan else c for c in frontier]
    meets = win.evaluation.min_correct >= min_correct and win.evaluation.worst_ms <= budget_ms
    return Optimised(tuple(cands), tuple(frontier), win, bool(meets))


def _moves(des: _Designer, cur: _Built):
    """The changes the optimiser tries from ``cur``, in a fixed order: (label, designer,
    a function that builds the changed plan)."""
    st = cur.state
    margins = st.get("margins")
    chain = [(s.markers[0], s.anchor) for s in cur.plan.matrices]
    step = _MARGIN_STEP / 2

    def same(s2: _State):
        return lambda: _Built(s2, cur.pairs, *_assemble(des, s2), None)

    def fresh(d2: _Designer, s2: _State):
        return lambda: _layout(d2, s2)

    for m, _ in chain:
        mg = margins.get(m, des.margin)
        for v in (mg - step, mg + step):
            if MARGIN_RANGE[0] <= v <= MARGIN_RANGE[1]:
                yield f"{m} margin {v:g} d", des, same(st.put("margins", m, v))
    def redesign(lattice=des.lattice, spacing=des.spacing, margin=des.margin) -> _Designer:
        return _Designer(des.truth, des.names, des.d, des.picture, des.aspect, lattice,
                         spacing, margin, des.costs, des.fields, des.name, tuple(des.helpers))

    for v in (des.margin - step, des.margin + step):
        if MARGIN_RANGE[0] <= v <= MARGIN_RANGE[1]:
            d2 = redesign(margin=v)
            yield f"every margin {v:g} d", d2, fresh(d2, st)
    limit = LATTICE_LIMITS[des.lattice]
    for sp in (round(des.spacing * 0.9, 3), min(limit, round(des.spacing / 0.9, 3))):
        if SPACING_MIN <= sp <= limit + 1e-9 and sp != des.spacing:
            d2 = redesign(spacing=sp)
            yield f"spacing {sp:g} d", d2, fresh(d2, st)
    other = next(k for k in LATTICE_LIMITS if k != des.lattice)
    d2 = redesign(lattice=other, spacing=min(des.spacing, LATTICE_LIMITS[other]))
    yield f"{other} lattice", d2, fresh(d2, st)
    for a, b in sorted(cur.pairs):
        yield f"{a} / {b} order flipped", des, same(_flip(cur, a, b))
    done = []
    for m, a in chain:
        if done and m in des.markers:
            alts = sorted((x for x in ["fixed"] + done if x != a),
                          key=lambda x: (des.est_points(m, x, des.margin), x))[:2]
            for x in alts:
                yield f"{m} anchored on {x}", des, fresh(des, st.put("anchors", m, x))
        done.append(m)
    for h in des.helpers:
        s2 = replace(st, helpers=st.helpers ^ {h})
        yield f"helper {h} {'dropped' if h in st.helpers else 'taken'}", des, fresh(des, s2)
    exclusion = st.get("exclusion")
    for spec in cur.plan.matrices:
        if spec.exclude:
            m = spec.markers[0]
            ex = exclusion.get(m, 1.0)
            for v in (round(ex - 0.1, 2), round(ex + 0.1, 2)):
                if _EXCL_MIN <= v <= _EXCL_MAX:
                    yield f"{m} exclusion {v:g} d", des, same(st.put("exclusion", m, v))
