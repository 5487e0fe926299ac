"""Claim 3 (Results): systematic scanning tracked three markers in half of the picture; FIR six
markers on the whole picture.

The arithmetic comes first, because it decides how the sentence can be read.  A systematic scan
that must find any marker of diameter d inside a region needs a lattice no coarser than d/sqrt(2)
(the paper uses d/2) over the whole region, and in the worst case reads every point of it.  With
d = H/25 on the Framestore's 256-line x 384-pixel field that is thousands of points for half of
the picture, against a budget of a couple of hundred.  The module computes, from the cost table,
how many points each reading needs, what the budget allows, and which single change of assumption
would make the paper's sentence true.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vme_sim.video import FIELD_COLS, FIELD_NS, FIELD_ROWS, PICTURE_HEIGHT_LINES, PIXEL_ASPECT

from .claims import Claim
from .context import Context

TITLE = "capacity: systematic scan against FIR (markers and area)"

MARKER_FRACTION = 25
"""The paper's marker: 1/25 of the picture height (section 4)."""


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
        "probe_ms_needed_for_half_picture": probe_needed_ns / 1e6,
        "probe_speedup_needed": costs.probe_ns / probe_needed_ns,
        "marker_fraction_needed": round(frac, 1),
        "marker_fraction_needed_continuous": fraction_needed,
    }


def run(ctx: Context) -> list[Claim]:
    """The arithmetic of the capacity claim, from the cost table."""
    a = arithmetic(ctx.costs)
    ctx.scene.setdefault("capacity", {"marker_diameter": "picture height / 25",
                                      "field": [FIELD_ROWS, FIELD_COLS]})
    note = (
        f"Literal reading: a marker of 1/25 of the picture height is {a['d_field_lines']:.2f} "
        f"field lines tall and {a['d_pixels']:.2f} pixels wide; a lattice at d/2 has a step of "
        f"{a['step_rows']:.2f} lines x {a['step_cols']:.2f} pixels and needs "
        f"{a['points_half_picture_d2']} points to cover half of the picture "
        f"({a['points_half_picture_dsqrt2']} even at the limit d/sqrt(2)). The budget is "
        f"{a['budget_points']} points, {a['points_left_with_3_centres']} after three centres: a "
        f"systematic scan at the paper's costs covers {100 * a['area_fraction_3_markers_d2']:.1f} % of "
        f"the picture for three markers at d/2 ({100 * a['area_fraction_3_markers_dsqrt2']:.1f} % at "
        f"d/sqrt(2)), not 50 %. The sentence holds only under another assumption: (a) a point of a "
        f"plain raster scan costing {a['probe_ms_needed_for_half_picture']:.4f} ms, "
        f"{a['probe_speedup_needed']:.1f} times cheaper than a FIR matrix point (plausible: a raster "
        f"loop only adds a constant to an address, while a FIR point is computed from the previous "
        f"centre); or (b) a marker of 1/{a['marker_fraction_needed']:g} of the picture height instead "
        f"of 1/25. Reading 'half of the picture' as half of each side (a quarter of the area) still needs "
        f"{a['points_half_of_each_side_d2']} points. None of these is stated in the paper.")
    return [Claim(
        id="capacity-arithmetic",
        claim="Systematically scanning the whole picture, three markers could be tracked that may "
              "move in half of the picture (the budget arithmetic behind it).",
        section="4 Results",
        paper="3 markers in half of the picture at 0.1 ms a point, d = H/25",
        emulator=(f"half of the picture needs {a['points_half_picture_d2']} points at d/2; the budget "
                  f"allows {a['points_left_with_3_centres']} with 3 centres = "
                  f"{100 * a['area_fraction_3_markers_d2']:.1f} % of the picture"),
        status="differs",
        note=note,
        data=a,
    )]
