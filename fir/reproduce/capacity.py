"""Claim 3 (Results): systematic scanning tracked three markers in half of the picture; FIR six
markers on the whole picture.

The arithmetic comes first, because it decides how the sentence can be read.  A systematic scan
that must find any marker of diameter d inside a region needs a lattice no coarser than d/sqrt(2)
(the paper uses d/2) over the whole region, and in the worst case reads every point of it.  With
d = H/25 on the Framestore's 256-line x 384-pixel field that is thousands of points for half of
the picture, against a budget of a couple of hundred.  The module computes, from the cost table,
how many points each reading needs, what the budget allows, and which single change of assumption
would make the paper's sentence true.

The lattice decides both sides of the comparison, so the three-against-six claim is evaluated on
three of them, each used for FIR *and* for the systematic scan: the paper's (square, d/2, section
3.2: "found to be satisfactory") and the two covering limits, square d/sqrt(2) and hexagonal
d*sqrt(3)/2 = 0.866 d (gait6's).  FIR's six-marker plan on each is ``gait6-paper`` (d/2), gait6
with its lattice replaced (d/sqrt(2): its lattice rows stay 7 lines apart, so every size keeps its
meaning) and gait6 itself.  Six markers *fit* on a lattice when the plan's worst case fits one
field and the rig tracks all six in every field of the gait run.  Where they do not fit at d/2,
the smallest single change of the cost table that makes them fit is found by bisection on the
plan's worst case and checked on the rig.

Both statuses are decided by :class:`~fir.reproduce.claims.Rule` functions over the claims' data.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

from vme_sim.video import FIELD_COLS, FIELD_NS, FIELD_ROWS, PICTURE_HEIGHT_LINES, PIXEL_ASPECT

from fir.lattice import SQUARE_LIMIT, lattice_label

from .claims import Claim, Rule
from .context import Context
from .film import Film, film_rig

TITLE = "capacity: systematic scan against FIR (markers and area)"

MARKER_FRACTION = 25
"""The paper's marker: 1/25 of the picture height (section 4)."""

PAPER_LATTICE = ("square", 0.5)
"""The paper's lattice: square, half a marker diameter between points (section 3.2)."""


@dataclass(frozen=True)
class Geometry:
    """A marker and a lattice in field units.

    Attributes
    ----------
    d_rows, d_cols : float
        Marker diameter in field lines and in pixels.
    spacing : float
        Lattice spacing as a fraction of the diameter (the paper: 1/2).
    """

    d_rows: float
    d_cols: float
    spacing: float

    @classmethod
    def paper(cls, spacing: float = 0.5, fraction: float = MARKER_FRACTION) -> "Geometry":
        d_frame = PICTURE_HEIGHT_LINES / fraction
        return cls(d_frame / 2, d_frame * PIXEL_ASPECT, spacing)

    @property
    def step_rows(self) -> float:
        return self.spacing * self.d_rows

    @property
    def step_cols(self) -> float:
        return self.spacing * self.d_cols

    def points(self, rows: float, cols: float) -> int:
        """Lattice points that cover a rows x cols rectangle (field lines x pixels)."""
        return math.ceil(rows / self.step_rows) * math.ceil(cols / self.step_cols)


def max_area_fraction(markers: int, geom: Geometry, costs) -> float:
    """Largest fraction of the picture a systematic scan can cover for ``markers`` markers."""
    budget_points = (FIELD_NS - markers * costs.centre_ns) // costs.probe_ns
    if budget_points <= 0:
        return 0.0
    cell = geom.step_rows * geom.step_cols
    return min(1.0, budget_points * cell / (FIELD_ROWS * FIELD_COLS))


def arithmetic(costs) -> dict:
    """The numbers behind the reading of the sentence, all from the cost table and the field."""
    g = Geometry.paper(0.5)
    g_max = Geometry.paper(1 / math.sqrt(2))
    half_rows, half_cols = FIELD_ROWS / 2, FIELD_COLS  # top or bottom half
    n_half = g.points(half_rows, half_cols)
    n_half_left = g.points(FIELD_ROWS, FIELD_COLS / 2)
    n_half_max = g_max.points(half_rows, half_cols)
    n_whole = g.points(FIELD_ROWS, FIELD_COLS)
    n_quarter = g.points(FIELD_ROWS / 2, FIELD_COLS / 2)  # "half" of each side
    budget_points = FIELD_NS // costs.probe_ns
    points_3 = (FIELD_NS - 3 * costs.centre_ns) // costs.probe_ns
    # (a) a cheaper point in a plain raster scan
    probe_needed_ns = (FIELD_NS - 3 * costs.centre_ns) / n_half
    # (b) a larger marker: points scale as 1/d^2 at a fixed spacing fraction
    d_factor = math.sqrt(n_half / max(points_3, 1))
    fraction_needed = MARKER_FRACTION / d_factor
    # check (b) on the lattice itself: smallest 1/fraction that fits
    frac = MARKER_FRACTION
    while frac > 1 and Geometry.paper(0.5, frac).points(half_rows, half_cols) > points_3:
        frac -= 0.1
    return {
        "d_field_lines": g.d_rows, "d_pixels": g.d_cols,
        "step_rows": g.step_rows, "step_cols": g.step_cols,
        "points_half_picture_d2": n_half, "points_left_half_d2": n_half_left,
        "points_half_picture_dsqrt2": n_half_max, "points_whole_picture_d2": n_whole,
        "points_half_of_each_side_d2": n_quarter,
        "budget_points": budget_points, "points_left_with_3_centres": points_3,
        "area_fraction_3_markers_d2": max_area_fraction(3, g, costs),
        "area_fraction_3_markers_dsqrt2": max_area_fraction(3, g_max, costs),
        "probe_ms_given": costs.probe_ns / 1e6,
        "probe_ms_needed_for_half_picture": probe_needed_ns / 1e6,
        "probe_ns_needed_for_half_picture": math.floor(probe_needed_ns),  # whole ns that fit
        "probe_speedup_needed": costs.probe_ns / probe_needed_ns,
        "marker_fraction_needed": round(frac, 1),
        "marker_fraction_needed_continuous": fraction_needed,
    }


ARITHMETIC_RULE = Rule.holds(
    "reproduced when the cost table's budget, less three centres, covers at least half of the "
    "picture with the paper's lattice (square, d/2): area_fraction_3_markers_d2 >= 0.5; "
    "differs otherwise",
    lambda d: d["area_fraction_3_markers_d2"] >= 0.5)


def arithmetic_claim(ctx: Context) -> Claim:
    """capacity-arithmetic: the budget arithmetic behind 'three markers in half of the picture'."""
    a = arithmetic(ctx.costs)
    holds = a["area_fraction_3_markers_d2"] >= 0.5
    reading = (
        f"Literal reading: a marker of 1/25 of the picture height is {a['d_field_lines']:.2f} "
        f"field lines tall and {a['d_pixels']:.2f} pixels wide; a lattice at d/2 has a step of "
        f"{a['step_rows']:.2f} lines x {a['step_cols']:.2f} pixels and needs "
        f"{a['points_half_picture_d2']} points to cover half of the picture "
        f"({a['points_half_picture_dsqrt2']} at the limit d/sqrt(2)). At "
        f"{a['probe_ms_given']:g} ms a point the budget is {a['budget_points']} points, "
        f"{a['points_left_with_3_centres']} after three centres: a systematic scan covers "
        f"{100 * a['area_fraction_3_markers_d2']:.1f} % of the picture for three markers at d/2 "
        f"({100 * a['area_fraction_3_markers_dsqrt2']:.1f} % at d/sqrt(2)), "
        f"{'at least' if holds else 'less than'} the 50 % the sentence needs. ")
    if holds:
        why = (f"At these costs the sentence holds: a point costs {a['probe_ms_given']:g} ms, at "
               f"most the {a['probe_ns_needed_for_half_picture'] / 1e6:.6g} ms that half of the picture "
               f"needs with three centres.")
    else:
        why = (
            f"The sentence would hold under another assumption: (a) a point of a plain raster "
            f"scan costing {a['probe_ns_needed_for_half_picture'] / 1e6:.6g} ms, "
            f"{a['probe_speedup_needed']:.1f} times cheaper than a FIR matrix point (plausible: a "
            f"raster loop only adds a constant to an address, while a FIR point is computed from "
            f"the previous centre); or (b) a marker of 1/{a['marker_fraction_needed']:g} of the "
            f"picture height instead of 1/25. Reading 'half of the picture' as half of each side "
            f"(a quarter of the area) needs {a['points_half_of_each_side_d2']} points. The paper "
            f"states neither assumption.")
    return Claim(
        id="capacity-arithmetic",
        claim="Systematically scanning the whole picture, three markers could be tracked that may "
              "move in half of the picture (the budget arithmetic behind it).",
        section="4 Results",
        paper="3 markers in half of the picture at 0.1 ms a point, d = H/25",
        emulator=(f"half of the picture needs {a['points_half_picture_d2']} points at d/2; the budget "
                  f"allows {a['points_left_with_3_centres']} with 3 centres = "
                  f"{100 * a['area_fraction_3_markers_d2']:.1f} % of the picture"),
        rule=ARITHMETIC_RULE,
        note=reading + why,
        data=a,
    )


# ----------------------------------------------------------------------------------------------
# The capacity search on the rig
# ----------------------------------------------------------------------------------------------

class CellMarkers:
    """``n`` round markers, each wandering inside its own cell of a region (a Scene).

    The region (field lines and pixels, ends exclusive) is cut into a grid of cells, one a marker,
    filled row by row from the top; each marker moves on a Lissajous path that reaches its cell's
    borders less a quarter of a diameter, so that over a run every marker visits the corners of
    its cell, including the last points of a raster scan.  Positions are returned in frame
    coordinates, as the Scene protocol requires.
    """

    background = 0.1

    def __init__(self, n: int, region: tuple[int, int, int, int], seed: int = 0,
                 diameter_frame: float = PICTURE_HEIGHT_LINES / MARKER_FRACTION,
                 brightness: float = 3.0) -> None:
        import numpy as np

        if n < 1:
            raise ValueError(f"n must be >= 1, got {n!r}")
        self.n = n
        self.region = tuple(int(v) for v in region)
        self.seed = seed
        self.diameter = float(diameter_frame)
        self.brightness = brightness
        self.marker_names = tuple(f"m{i}" for i in range(n))
        centres, amps, self.fits = self.cells(n, self.region, self.diameter)
        rng = np.random.default_rng([seed, n, *self.region])
        self._centre = np.array(centres)
        self._amp = np.array(amps)
        self._freq = rng.uniform(0.35, 0.9, size=(n, 2))
        self._phase = rng.uniform(0, 2 * math.pi, size=(n, 2))

    @staticmethod
    def cells(n: int, region: tuple[int, int, int, int],
              diameter_frame: float = PICTURE_HEIGHT_LINES / MARKER_FRACTION
              ) -> tuple[list, list, bool]:
        """The cells' centres and the paths' amplitudes, (field line, pixel) for each marker,
        and whether the cells hold the markers apart (``fits``): geometry alone."""
        r0, r1, c0, c1 = (int(v) for v in region)
        grid_r = math.ceil(math.sqrt(n * (r1 - r0) / max(c1 - c0, 1) * 1.5))
        grid_r = max(1, min(n, grid_r))
        grid_c = math.ceil(n / grid_r)
        cell_h = (r1 - r0) / grid_r          # field lines
        cell_w = (c1 - c0) / grid_c          # pixels
        rad_r = float(diameter_frame) / 4    # marker radius in field lines
        rad_c = float(diameter_frame) * PIXEL_ASPECT / 2
        centres, amps = [], []
        for i in range(n):
            gr, gc = divmod(i, grid_c)
            centres.append((r0 + (gr + 0.5) * cell_h, c0 + (gc + 0.5) * cell_w))
            amps.append((max(0.0, cell_h / 2 - 1.5 * rad_r), max(0.0, cell_w / 2 - 1.5 * rad_c)))
        fits = all(a >= 0 and b >= 0 for a, b in amps) and cell_h >= 3 * rad_r \
            and cell_w >= 3 * rad_c
        return centres, amps, bool(fits)

    def markers(self, t_ns):
        import numpy as np

        from vme_sim.scene.base import Blobs

        t = np.asarray(t_ns, dtype=np.float64)[:, None] / 1e9
        row_f = self._centre[:, 0] + self._amp[:, 0] * np.sin(2 * math.pi * self._freq[:, 0] * t + self._phase[:, 0])
        col = self._centre[:, 1] + self._amp[:, 1] * np.sin(2 * math.pi * self._freq[:, 1] * t + self._phase[:, 1])
        shape = row_f.shape
        return Blobs(row=2 * row_f + 0.5, col=col, diameter=np.full(shape, self.diameter),
                     tilt_deg=np.zeros(shape), tilt_axis_deg=np.zeros(shape),
                     brightness=np.full(shape, self.brightness), visible=np.ones(shape, bool),
                     names=self.marker_names)

    def extras(self, t_ns):
        import numpy as np

        from vme_sim.scene.base import Blobs

        return Blobs.empty(len(np.asarray(t_ns)))

    def params(self) -> dict:
        return {"scene": "cell-markers", "n": self.n, "region": list(self.region),
                "seed": self.seed, "diameter_frame_lines": self.diameter}


def systematic_plan(n: int, lattice: tuple[str, float] = PAPER_LATTICE):
    """A plan naming ``n`` markers m0.. for the systematic scan on ``lattice`` = (kind, spacing in d)."""
    from fir.plan import parse_plan

    kind, spacing = lattice
    d = PICTURE_HEIGHT_LINES / MARKER_FRACTION / 2
    return parse_plan({
        "name": f"systematic-{n}", "marker_diameter": d,
        "defaults": {"lattice": kind, "spacing": spacing, "order": "raster"},
        "matrix": [{"markers": [f"m{i}" for i in range(n)], "shape": "rectangle",
                    "height": 20, "width": 20, "anchor": "fixed", "offset": [128, 192]}],
    }, source=f"<systematic plan for {n} markers>")


def region_for(fraction: float) -> tuple[int, int, int, int]:
    """A centred region of ``fraction`` of the field, with the picture's proportions."""
    s = math.sqrt(max(min(fraction, 1.0), 1e-6))
    h = max(1, round(FIELD_ROWS * s))
    w = max(1, round(FIELD_COLS * s))
    r0 = (FIELD_ROWS - h) // 2
    c0 = (FIELD_COLS - w) // 2
    return (r0, r0 + h, c0, c0 + w)


def tracks(records, tolerance: float | None, named: bool = True,
           names: tuple[str, ...] | None = None) -> tuple[bool, str]:
    """Whether a run tracked: every field analysed in time, every visible marker found.

    With a ``tolerance`` (field units) a marker counts as found when a reported centre lies
    within it of its true centre; with ``tolerance=None`` (named centres only) when its reported
    centre is not nearer another visible marker's true centre than its own, the measure of
    :class:`fir.accuracy.MarkerAccuracy` (a blurred streak's off-centre find is still its
    marker).  With ``named=False`` the names of the reported centres are ignored and the found
    centres are matched to the true ones nearest first (a systematic scan cannot tell its
    markers apart).  ``names`` restricts the check to those markers.  Returns ``(ok, reason)``;
    ``reason`` names the first failure.
    """
    if tolerance is None and not named:
        raise ValueError("tolerance=None needs named=True: unnamed centres need a tolerance")
    for rec in records:
        res = rec.result or {}
        if rec.overrun or rec.error or res.get("failed"):
            return False, f"field {rec.field}: {rec.error or res.get('failed') or 'over budget'}"
        centres = res.get("centres", {})
        visible = {k: v for k, v in rec.truth.items() if v is not None}
        truth = {k: v for k, v in visible.items() if names is None or k in names}
        if named:
            for name, true in truth.items():
                got = centres.get(name)
                if got is None:
                    return False, f"field {rec.field}: {name} not found"
                err = math.hypot(got[0] - true[0], got[1] - true[1])
                if tolerance is not None and err > tolerance:
                    return False, f"field {rec.field}: {name} found {err:.1f} from its place"
                if tolerance is None:
                    other = next((k for k, q in visible.items() if k != name
                                  and math.hypot(got[0] - q[0], got[1] - q[1]) < err), None)
                    if other is not None:
                        return False, f"field {rec.field}: {name} found in {other}'s place"
            continue
        found = [c for c in centres.values() if c is not None]
        for name, true in truth.items():
            if not found:
                return False, f"field {rec.field}: {name} not found"
            errs = [math.hypot(c[0] - true[0], c[1] - true[1]) for c in found]
            j = min(range(len(found)), key=errs.__getitem__)
            if errs[j] > tolerance:
                return False, f"field {rec.field}: no centre within {tolerance:.1f} of {name}"
            found.pop(j)
    return True, ""


def systematic_tracks(n: int, fraction: float, fields: int, costs, seed: int,
                      lattice: tuple[str, float] = PAPER_LATTICE, *,
                      film: Film | None = None) -> tuple[bool, str]:
    """Run the systematic scan on ``n`` markers moving in ``fraction`` of the picture
    (filmed through ``film`` if given)."""
    from fir.program import FirProgram

    region = region_for(fraction)
    scene = CellMarkers(n, region, seed=seed)
    if not scene.fits:
        return False, "region too small to hold the markers apart"
    program = FirProgram(systematic_plan(n, lattice), strategy="systematic", region=region)
    rig = film_rig(film, scene, costs=costs, overrun="abandon", seed=seed)
    d = PICTURE_HEIGHT_LINES / MARKER_FRACTION / 2
    return tracks(rig.run(program, fields), tolerance=d / 2, named=False)


@functools.lru_cache(maxsize=None)
def smallest_fraction(n: int) -> float:
    """Smallest area fraction whose cells hold ``n`` markers apart (to 0.1 % of the picture).

    Geometry alone, asked for again and again by the bisections: kept once computed."""
    a = 0.001
    while a < 1 and not CellMarkers.cells(n, region_for(a))[2]:
        a += 0.001
    return a


def systematic_points(n: int, fraction: float, lattice: tuple[str, float] = PAPER_LATTICE) -> int:
    """Lattice points of the systematic scan over ``fraction`` of the picture (fir's own lattice)."""
    from fir.strategies import full_picture_matrix

    return len(full_picture_matrix(systematic_plan(n, lattice), region_for(fraction))[0])


def worst_case_fraction(n: int, costs, resolution: float = 0.001,
                        lattice: tuple[str, float] = PAPER_LATTICE) -> float:
    """Largest fraction whose worst case (every point read, ``n`` centres) fits one field.

    Exclusion tests are left out, which favours the systematic scan.
    """
    budget = FIELD_NS - n * costs.centre_ns
    if budget < 0:
        return 0.0
    lo, hi = 0.0, 1.0
    if systematic_points(n, 1.0, lattice) * costs.probe_ns <= budget:
        return 1.0
    while hi - lo > resolution:
        mid = (lo + hi) / 2
        if systematic_points(n, mid, lattice) * costs.probe_ns <= budget:
            lo = mid
        else:
            hi = mid
    return lo


def largest_fraction(n: int, fields: int, costs, seed: int, steps: int,
                     lattice: tuple[str, float] = PAPER_LATTICE, *,
                     film: Film | None = None) -> float:
    """Largest area fraction (by bisection on rig runs) in which the systematic scan tracks ``n``.

    Zero when even the smallest region that holds the markers apart cannot be tracked.
    """
    lo = smallest_fraction(n)
    if not systematic_tracks(n, lo, fields, costs, seed, lattice, film=film)[0]:
        return 0.0
    hi = 1.0
    if systematic_tracks(n, hi, fields, costs, seed, lattice, film=film)[0]:
        return 1.0
    for _ in range(steps):
        mid = (lo + hi) / 2
        if systematic_tracks(n, mid, fields, costs, seed, lattice, film=film)[0]:
            lo = mid
        else:
            hi = mid
    return lo


def max_systematic_markers(costs, limit: int = 40,
                           lattice: tuple[str, float] = PAPER_LATTICE) -> int:
    """Most markers the systematic scan can guarantee anywhere: their smallest region must fit."""
    best = 0
    for n in range(1, limit + 1):
        if smallest_fraction(n) <= worst_case_fraction(n, costs, lattice=lattice):
            best = n
    return best


def half_picture_markers(costs, lattice: tuple[str, float] = PAPER_LATTICE, limit: int = 6) -> int:
    """Most markers (up to ``limit``) whose systematic worst case over half of the picture fits."""
    return max((n for n in range(1, limit + 1)
                if worst_case_fraction(n, costs, lattice=lattice) >= 0.5), default=0)


# ----------------------------------------------------------------------------------------------
# FIR on the gait scene, on each lattice
# ----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LatticeCase:
    """One lattice of the three-against-six comparison and the six-marker gait plan on it.

    Attributes
    ----------
    kind : str
        ``"square"`` or ``"hexagonal"``.
    spacing : float
        Between points, in marker diameters d.
    plan : str
        The built-in gait plan used on it: as it is when its lattice is this one, otherwise with
        its lattice replaced (allowed only where each matrix's lattice rows stay as far apart,
        so that sizes counted in rows keep their meaning).
    """

    kind: str
    spacing: float
    plan: str

    @property
    def lattice(self) -> tuple[str, float]:
        return (self.kind, self.spacing)

    @property
    def label(self) -> str:
        return lattice_label(self.kind, self.spacing)

    @property
    def is_paper(self) -> bool:
        return self.lattice == PAPER_LATTICE


LATTICES = (
    LatticeCase("square", 0.5, "gait6-paper"),
    LatticeCase("square", SQUARE_LIMIT, "gait6"),
    LatticeCase("hexagonal", 0.866, "gait6"),
)
"""The paper's lattice and the two covering limits (gait6 states 0.866 for d*sqrt(3)/2)."""

FRONTIER = LATTICES[2]
"""The lattice of the markers-against-area frontier: gait6's, for its prefixes and the scan."""


def gait_plan(case: LatticeCase):
    """The six-marker gait plan on ``case``'s lattice (see :class:`LatticeCase`)."""
    from fir.plan import load_plan, parse_plan

    from .matrices import plan_data

    plan = load_plan(case.plan)
    if all((m.lattice.kind, m.spacing) == case.lattice for m in plan.matrices):
        return plan
    data = plan_data(case.plan)
    if any("lattice" in m or "spacing" in m for m in data["matrix"]):
        raise ValueError(f"plan {case.plan!r} sets a lattice per matrix; cannot replace it")
    data["name"] = f"{case.plan}@{case.kind}-{case.spacing:.4g}d"
    data["defaults"] = {**data.get("defaults", {}), "lattice": case.kind, "spacing": case.spacing}
    new = parse_plan(data, source=f"<{case.plan} on {case.label}>")
    for a, b in zip(new.matrices, plan.matrices):
        if a.lattice.row_step != b.lattice.row_step:
            raise ValueError(f"plan {case.plan!r} on {case.label}: matrix {a.name!r}'s lattice rows "
                             f"move from {b.lattice.row_step} to {a.lattice.row_step} lines, so "
                             f"its sizes in rows change meaning; write a plan for that lattice")
    return new


def fir_run(plan, costs, fields: int, seed: int, scene, *, film: Film | None = None) -> dict:
    """``plan`` on ``scene`` through the rig for ``fields`` fields: tracked? worst case? area?

    Tracked means every field analysed within 20 ms and every visible marker of the plan found,
    none in another marker's place (:func:`tracks` with ``tolerance=None``).  The rig films
    through ``film`` if given.
    """
    from fir.accuracy import MarkerAccuracy
    from fir.program import FirProgram

    from .matrices import worst_ns

    rig = film_rig(film, scene, costs=costs, overrun="abandon", seed=seed)
    records = list(rig.run(FirProgram(plan), fields))
    acc = MarkerAccuracy()
    for rec in records:
        acc.add({k: rec.truth.get(k) for k in plan.markers}, rec.result or {"centres": {}},
                rec.field)
    stats = acc.to_json()["markers"]
    visible = sum(stats[nm]["visible"] for nm in plan.markers)
    correct = sum(stats[nm]["found"] - stats[nm]["wrong"] for nm in plan.markers)
    ok, why = tracks(records, tolerance=None, names=plan.markers)
    worst = worst_ns(plan, costs)
    area, box = swept_fraction(records, plan.markers, plan.marker_diameter, plan.diameter_px)
    return {"markers": len(plan.markers), "plan": plan.name, "tracked": ok, "why": why,
            "found_rate": correct / max(visible, 1), "worst_case_ms": worst / 1e6,
            "fits": worst <= FIELD_NS, "swept_fraction": area, "box_fraction": box,
            "over_budget_fields": sum(r.overrun for r in records), "fields": len(records)}


def gait_prefixes(plan):
    """The plan cut after each matrix: (markers, plan) for 1, 2, ... matrices."""
    out = []
    for m in range(1, len(plan.matrices) + 1):
        sub = replace(plan, name=f"{plan.name}[:{m}]", matrices=plan.matrices[:m])
        out.append((len(sub.markers), sub))
    return out


def swept_fraction(records, names, diameter_rows: float, diameter_cols: float) -> tuple[float, float]:
    """Fraction of the field covered at some time by a marker, and of the markers' bounding box.

    ``records`` give the true centres (field coordinates); each is drawn as an ellipse of the
    marker's size on a boolean field, and the union counted.
    """
    import numpy as np

    cover = np.zeros((FIELD_ROWS, FIELD_COLS), bool)
    rr, cc = diameter_rows / 2, diameter_cols / 2
    dy = np.arange(-math.ceil(rr), math.ceil(rr) + 1)[None, :, None]
    dx = np.arange(-math.ceil(cc), math.ceil(cc) + 1)[None, None, :]
    # every visible true centre of the run, as (n, 1, 1) arrays: all ellipses drawn at once
    t = np.array([rec.truth[nm] for rec in records for nm in names
                  if rec.truth.get(nm) is not None], dtype=float).reshape(-1, 2)
    if not len(t):
        return 0.0, 0.0
    t_r, t_c = t[:, 0, None, None], t[:, 1, None, None]
    ys, xs = np.rint(t_r).astype(np.int64) + dy, np.rint(t_c).astype(np.int64) + dx
    inside = ((ys - t_r) / rr) ** 2 + ((xs - t_c) / cc) ** 2 <= 1
    ys, xs = np.broadcast_arrays(ys, xs)
    ok = inside & (ys >= 0) & (ys < FIELD_ROWS) & (xs >= 0) & (xs < FIELD_COLS)
    cover[ys[ok], xs[ok]] = True
    lo_r, hi_r = min(FIELD_ROWS, float((t[:, 0] - rr).min())), max(-1, float((t[:, 0] + rr).max()))
    lo_c, hi_c = min(FIELD_COLS, float((t[:, 1] - cc).min())), max(-1, float((t[:, 1] + cc).max()))
    box = max(0.0, min(hi_r, FIELD_ROWS) - max(lo_r, 0)) * max(0.0, min(hi_c, FIELD_COLS) - max(lo_c, 0))
    return float(cover.mean()), box / (FIELD_ROWS * FIELD_COLS)


def largest_cost_that_fits(plan, costs, op: str) -> int | None:
    """Largest cost of ``op`` (whole ns, the rest of ``costs`` unchanged) at which the plan fits.

    Found by bisection on the plan's worst case (:func:`fir.check.worst_case_counts`, priced).
    None when no cost of ``op`` makes it fit (the plan does not use ``op``, or the rest of its
    worst case alone is over the field).
    """
    from .matrices import worst_ns

    attr = f"{op}_ns"
    if not hasattr(costs, attr):
        raise ValueError(f"op must be an entry of the cost table, got {op!r}")

    def fits(ns: int) -> bool:
        return worst_ns(plan, replace(costs, **{attr: ns})) <= FIELD_NS

    lo = 1 if op == "probe" else 0
    hi = FIELD_NS + 1
    if not fits(lo) or fits(hi):  # over the field whatever op costs, or op not used
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return lo


def smallest_change(plan, costs) -> dict | None:
    """The single cost-table entry whose smallest relative cut makes ``plan`` fit one field.

    Returns None when the plan already fits; otherwise ``{"op", "from_ms", "to_ms", "cut",
    "alternatives"}`` with ``cut`` the fraction by which that entry must fall and
    ``alternatives`` every entry that could do it alone, ``{op: to_ms}``.
    """
    from fir.check import worst_case_counts

    from .matrices import worst_ns

    if worst_ns(plan, costs) <= FIELD_NS:
        return None
    options = {}
    for op in sorted(worst_case_counts(plan)):
        now = costs.ns(op)
        best = largest_cost_that_fits(plan, costs, op)
        if now and best is not None:
            options[op] = (best, 1 - best / now)
    if not options:
        return {"op": None, "from_ms": None, "to_ms": None, "cut": None, "alternatives": {}}
    op = min(options, key=lambda k: options[k][1])
    return {"op": op, "from_ms": costs.ns(op) / 1e6, "to_ms": options[op][0] / 1e6,
            "cut": options[op][1], "alternatives": {k: v[0] / 1e6 for k, v in options.items()}}


def lattice_comparison(costs, fields: int, seed: int, scene, *,
                       film: Film | None = None) -> list[dict]:
    """The three-against-six claim on each of :data:`LATTICES`, same lattice for both strategies.

    For each: FIR's six-marker plan on the gait scene (:func:`fir_run`); the systematic scan's
    worst-case area for three markers, the most markers its worst case holds in half of the
    picture, and a rig run of three markers in half of the picture.  ``three_in_half``: the
    worst case fits and the rig tracks them; ``six_fit``: FIR's worst case fits and the rig
    tracks all six.  On the paper's lattice, where six do not fit, ``smallest_change`` says
    what would make them fit (:func:`smallest_change`) and ``smallest_change_on_rig`` how the
    plan runs at that cost.  Every rig films through ``film`` if given.
    """
    return [lattice_case(case, costs, fields, seed, scene, film=film) for case in LATTICES]


def lattice_case(case: "LatticeCase", costs, fields: int, seed: int, scene, *,
                 film: Film | None = None) -> dict:
    """One row of :func:`lattice_comparison`: the three-against-six claim on ``case``."""
    plan = gait_plan(case)
    fir = fir_run(plan, costs, fields, seed, scene, film=film)
    worst3 = worst_case_fraction(3, costs, lattice=case.lattice)
    rig3 = systematic_tracks(3, 0.5, fields, costs, seed, case.lattice, film=film)
    row = {"lattice": case.label, "kind": case.kind, "spacing_d": case.spacing,
           "paper": case.is_paper, "plan": plan.name, "fir": fir,
           "six_fit": fir["markers"] == 6 and fir["fits"] and fir["tracked"],
           "systematic_worst_case_fraction_3": worst3,
           "systematic_half_picture_markers": half_picture_markers(costs, case.lattice),
           "systematic_half_picture_3_on_rig": list(rig3),
           "three_in_half": worst3 >= 0.5 and rig3[0],
           "area_ratio": fir["box_fraction"] / worst3 if worst3 else None}
    if case.is_paper:
        change = smallest_change(plan, costs)
        row["smallest_change"] = change
        if change and change["op"]:
            cheaper = replace(costs, **{f"{change['op']}_ns": round(change["to_ms"] * 1e6)})
            row["smallest_change_on_rig"] = fir_run(plan, cheaper, fields, seed, scene,
                                                    film=film)
    return row


def fir_capacity(ctx: Context, fields: int) -> list[dict]:
    """Each prefix of the frontier's gait plan on the gait scene through the rig (:func:`fir_run`)."""
    from vme_sim.scene.gait import GaitScene

    scene = GaitScene(seed=ctx.seed)
    return [fir_run(plan, ctx.costs, fields, ctx.seed, scene, film=ctx.film)
            for _, plan in gait_prefixes(gait_plan(FRONTIER))]


def _sizes(ctx: Context) -> tuple[int, int]:
    """Fields of every rig run and bisection steps of the systematic scan's frontier."""
    return ctx.pick(250, 60), ctx.pick(7, 4)


MARKER_COUNTS = tuple(range(1, 7))
"""Marker counts of the systematic scan's frontier."""


def parts(ctx: Context) -> tuple[str, ...]:
    """The search claim's independent parts (see :func:`part`): the frontier's bisection for
    each marker count, FIR's prefixes, and each lattice of :data:`LATTICES`."""
    return (tuple(f"bisection-{n}" for n in MARKER_COUNTS) + ("fir",)
            + tuple(f"lattice-{i}" for i in range(len(LATTICES))))


def part(ctx: Context, key: str) -> Any:
    """Part ``key`` of :func:`parts`: :func:`largest_fraction` for ``bisection-N``,
    :func:`fir_capacity` for ``fir``, :func:`lattice_case` for ``lattice-I``."""
    from vme_sim.scene.gait import GaitScene

    fields, steps = _sizes(ctx)
    kind, _, index = key.rpartition("-")
    if key == "fir":
        return fir_capacity(ctx, fields)
    if kind == "bisection":
        return largest_fraction(int(index), fields, ctx.costs, ctx.seed, steps,
                                FRONTIER.lattice, film=ctx.film)
    if kind == "lattice":
        return lattice_case(LATTICES[int(index)], ctx.costs, fields, ctx.seed,
                            GaitScene(seed=ctx.seed), film=ctx.film)
    raise ValueError(f"key must be one of {', '.join(parts(ctx))}, got {key!r}")


def run(ctx: Context) -> list[Claim]:
    """The arithmetic of the capacity claim, and the capacity of both strategies on the rig."""
    ctx.scene.setdefault("capacity", {"marker_diameter": "picture height / 25",
                                      "field": [FIELD_ROWS, FIELD_COLS]})
    return [arithmetic_claim(ctx), search(ctx)]


def _paper_case(data) -> dict:
    return next(c for c in data["lattices"] if c["paper"])


SEARCH_RULE = Rule.holds(
    "reproduced when, on the paper's lattice (square, d/2) for both strategies and at the cost "
    "table's costs, the systematic scan holds three markers in half of the picture (its worst "
    "case fits 20 ms and the rig tracks them) and FIR's six-marker gait plan fits (its worst "
    "case fits 20 ms and the rig tracks all six in every field of the gait run); differs "
    "otherwise",
    lambda d: _paper_case(d)["three_in_half"] and _paper_case(d)["six_fit"])


def _fir_line(r: dict) -> str:
    state = ("all found in every field" if r["tracked"] else f"not in every field ({r['why']})")
    return (f"{r['plan']}: worst case {r['worst_case_ms']:.2f} ms, "
            f"{r['over_budget_fields']} of {r['fields']} fields over 20 ms, {state}, "
            f"{100 * r['found_rate']:.1f} % of marker-fields found")


def _lattice_line(c: dict) -> str:
    ok, why = c["systematic_half_picture_3_on_rig"]
    return (f"{c['lattice']}: six {'fit' if c['six_fit'] else 'do not fit'} (FIR "
            f"{_fir_line(c['fir'])}); three {'fit' if c['three_in_half'] else 'do not fit'} in "
            f"half of the picture (systematic worst case: three markers in at most "
            f"{100 * c['systematic_worst_case_fraction_3']:.1f} % of it, "
            f"{c['systematic_half_picture_markers']} markers in half of it; on the rig, three in "
            f"half: {why or 'tracked in every field'})")


def _change_text(paper: dict) -> str:
    ch = paper.get("smallest_change")
    fir = paper["fir"]
    if paper["six_fit"]:
        return (f"On the paper's lattice six fit at these costs ({paper['plan']}: "
                f"{fir['worst_case_ms']:.2f} ms worst case).")
    if ch is None:
        return (f"On the paper's lattice {paper['plan']}'s worst case fits "
                f"({fir['worst_case_ms']:.2f} ms) but the rig run does not track: {fir['why']}.")
    head = (f"On the paper's lattice six do not fit: {paper['plan']}'s worst case is "
            f"{fir['worst_case_ms']:.2f} ms. ")
    if ch["op"] is None:
        return head + "No single entry of the cost table, changed alone, makes it fit."
    rig = paper["smallest_change_on_rig"]
    others = [f"{op} {ms:.6g} ms" for op, ms in ch["alternatives"].items() if op != ch["op"]]
    factor = (f", {ch['from_ms'] / ch['to_ms']:.2f} times cheaper" if ch["to_ms"] else "")
    return (head + f"The smallest single change of the cost table that makes it fit, by "
            f"bisection on the worst case: {ch['op']} at most {ch['to_ms']:.6g} ms instead of "
            f"{ch['from_ms']:g} ms ({100 * ch['cut']:.0f} % less{factor})"
            + (f"; other entries that could do it alone: {', '.join(others)}" if others else
               "; changed alone, no other entry can")
            + f". Checked on the rig at that cost: {_fir_line(rig)}.")


def search(ctx: Context) -> Claim:
    """The capacity of both strategies, on the rig and on three lattices, and the frontier figure."""
    from vme_sim.scene.gait import GaitScene

    fields, steps = _sizes(ctx)
    ns = MARKER_COUNTS
    lat = FRONTIER.lattice
    ctx.say(f"  systematic scan on {FRONTIER.label}: largest area for 1..6 markers (bisection on "
            f"rig runs)")
    sim = {n: ctx.part(f"bisection-{n}", part) for n in ns}
    worst = {n: worst_case_fraction(n, ctx.costs, lattice=lat) for n in ns}
    smallest = {n: smallest_fraction(n) for n in ns}
    n_sys = max_systematic_markers(ctx.costs, lattice=lat)
    ctx.say(f"  FIR: {FRONTIER.plan} and its prefixes on the gait scene")
    ctx.scene.setdefault("capacity_gait", GaitScene(seed=ctx.seed).params())
    fir = ctx.part("fir", part)
    full = fir[-1]
    ctx.say("  three against six on the paper's lattice and both covering limits")
    lattices = [ctx.part(f"lattice-{i}", part) for i in range(len(LATTICES))]
    paper = next(c for c in lattices if c["paper"])
    six_at = [c["lattice"] for c in lattices if c["six_fit"]]
    three_at = [c["lattice"] for c in lattices if c["three_in_half"]]
    figure = _frontier_figure(ctx, ns, sim, worst, smallest, fir)
    costs_text = (f"probe {ctx.costs.probe_ns / 1e6:g} ms, centre {ctx.costs.centre_ns / 1e6:g} "
                  f"ms")

    def which(labels):
        return f"{len(labels)} of {len(lattices)} lattices" + (f" ({'; '.join(labels)})"
                                                              if labels else "")

    short = [n for n in ns if sim[n] < worst[n] - 0.01]
    short_why = {n: systematic_tracks(n, worst[n], fields, ctx.costs, ctx.seed, lat,
                                      film=ctx.film)[1]
                 for n in short}
    emu = (f"at {costs_text}: six markers fit 20 ms on the gait run on {which(six_at)}; three "
           f"fit in half of the picture on {which(three_at)}. On the paper's "
           f"lattice: {paper['plan']} {paper['fir']['worst_case_ms']:.2f} ms worst case, "
           f"{paper['fir']['over_budget_fields']} of {paper['fir']['fields']} fields over 20 ms; "
           f"systematic at most {paper['systematic_half_picture_markers']} markers in half of "
           f"the picture, three in at most {100 * paper['systematic_worst_case_fraction_3']:.1f} "
           f"% of it")
    fir_text = "; ".join(f"{r['markers']} marker(s), bounding box {100 * r['box_fraction']:.0f} %: "
                         f"{_fir_line(r)}" for r in fir)
    area_ratio = full["box_fraction"] / worst[3] if worst[3] else float("inf")
    note = (
        f"'Can track' is measured: over {fields} fields on the rig (paper's camera, overrun mode "
        f"abandon), every field analysed within its 20 ms and every visible marker found — for "
        f"the systematic scan within half a diameter of its true centre, for FIR not in another "
        f"marker's place (a blurred foot marker's centre can be off by more than half a "
        f"diameter and still be that marker). 'Fits' adds the static worst case: every point "
        f"read and every centre computed within 20 ms. The same lattice serves both strategies "
        f"on each line. "
        + " ".join(f"{_lattice_line(c)}." for c in lattices) + " "
        + _change_text(paper)
        + f" Frontier on {FRONTIER.label} (figure; the systematic scan on the same lattice): "
        f"n markers wander, each in its own cell of a centred region with the picture's "
        f"proportions; the largest region is found by bisection on rig runs and checked against "
        f"the worst case (exclusion tests left out, which favours the scan). Largest "
        f"area, worst case, for n = 1..6: {', '.join(f'{100 * worst[n]:.1f} %' for n in ns)}; "
        f"found on the rig: {', '.join(f'{100 * sim[n]:.1f} %' for n in ns)}. "
        + ("Where a rig run tracks a larger area than the worst case allows, its markers "
           "happened not to reach the last raster points during the run: only the worst case "
           "is a guarantee. " if any(sim[n] > worst[n] for n in ns) else "")
        + ("Where it tracks less, the run at the worst-case area failed, not always on "
           "time (a marker crossing a large region moves fast and blurs): " + "; ".join(f"{n} marker(s): {short_why[n] or 'tracked'}"
                                     for n in short) + ". " if short else "")
        + f"A centre costs {ctx.costs.centre_cost_probes():g} points of the "
        f"{ctx.costs.budget_probes()} a field allows, so the worst-case area for six markers is "
        f"{100 * worst[6] / worst[1] if worst[1] else 0:.0f} % of that for one; crowded into "
        f"the smallest regions that hold them apart, the scan can hold up to {n_sys} markers. "
        f"FIR, {FRONTIER.plan} and its prefixes on the gait scene: {fir_text}. The markers' ratio FIR/systematic at the paper's 'three' is "
        f"{full['markers']}/3 = {full['markers'] / 3:.1f}; the area ratio (FIR bounding box "
        f"over the systematic worst-case area for three markers, both on {FRONTIER.label}) is "
        f"{area_ratio:.1f}, against the paper's 2 (see capacity-arithmetic for the scan's side).")
    return Claim(
        id="capacity-search",
        claim="Systematic scanning tracked three markers moving in half of the picture; FIR tracks "
              "six markers moving on the whole picture: twice the markers and twice the area.",
        section="4 Results",
        paper="systematic: 3 markers, 1/2 picture; FIR: 6 markers, whole picture; factor 2 in "
              "both; lattice d/2 (3.2)",
        emulator=emu,
        rule=SEARCH_RULE,
        note=note,
        data={"fields": fields, "lattices": lattices, "six_fit_at": six_at,
              "three_in_half_at": three_at, "frontier_lattice": FRONTIER.label,
              "systematic_simulated": sim, "systematic_worst_case": worst,
              "systematic_smallest_region": smallest, "systematic_max_markers": n_sys,
              "systematic_short_of_worst_case": short_why, "fir": fir, "area_ratio": area_ratio},
        figures=(figure,),
    )


def _frontier_figure(ctx: Context, ns, sim, worst, smallest, fir) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = "capacity_frontier.png"
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ys = list(ns)
    ax.fill_betweenx(ys, [smallest[n] * 100 for n in ns], [worst[n] * 100 for n in ns],
                     color="tab:blue", alpha=0.15, label="systematic: guaranteed (worst case fits)")
    ax.plot([worst[n] * 100 for n in ns], ys, "-", color="tab:blue")
    ax.plot([sim[n] * 100 for n in ns], ys, "o", color="tab:blue",
            label="systematic: largest area tracked on the rig")
    for r in fir:
        ax.plot(r["box_fraction"] * 100, r["markers"], "s" if r["tracked"] else "x",
                color="tab:red", ms=8, mfc="tab:red" if r["tracked"] else "none")
    ax.plot([], [], "s", color="tab:red", label=f"FIR ({FRONTIER.plan} prefix): tracked")
    ax.plot([], [], "x", color="tab:red", label=f"FIR ({FRONTIER.plan} prefix): not in every field")
    ax.plot([50], [3], "o", mfc="none", mec="k", ms=10, label="paper: systematic, 3 in 1/2")
    ax.plot([100], [6], "D", mfc="none", mec="k", ms=10, label="paper: FIR, 6 on the whole")
    ax.set_xscale("log")
    ax.set_xlim(0.3, 130)
    ax.set_ylim(0, 7)
    ax.set_xlabel("area the markers may move in (% of the picture, log scale)")
    ax.set_ylabel("markers")
    ax.set_title(f"Capacity at probe = {ctx.costs.probe_ns / 1e6:g} ms, centre = "
                 f"{ctx.costs.centre_ns / 1e6:g} ms\nboth on the {FRONTIER.label} lattice",
                 fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(ctx.figure_path(name, (
        f"Markers against the area they may move in, both strategies on the {FRONTIER.label} "
        f"lattice. Blue: the systematic scan (band: from the smallest region that holds the "
        f"markers apart to the largest whose worst case fits 20 ms; dots: largest area tracked "
        f"in rig runs). Red: {FRONTIER.plan} and its prefixes on the gait scene, at the area of "
        f"the markers' bounding box (filled: every field tracked). Open black: the paper's two "
        f"claims.")), dpi=120)
    plt.close(fig)
    return name
