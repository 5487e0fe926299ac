"""Search strategies: the search plan, the systematic scan, and tracking (sections 2, 4, 5).

* :class:`PlanStrategy` -- the FIR search plan: a chain of matrices, each
  anchored on an earlier marker's centre (section 2, Fig. 4).  Stateless.
* :class:`SystematicStrategy` -- the paper's baseline (section 4): a lattice
  over the whole field (or a region), scanned in raster order; every white
  point outside the exclusion areas of the markers already found is centred,
  until as many markers as the plan names are found.  The centres found are
  named in plan order from the top of the picture down (by row), which suits
  the gait plan, whose markers are listed top to bottom.
* :class:`TrackingStrategy` -- the Discussion's last paragraph: the first
  marker is searched with the plan's first matrix centred on its position in
  the previous field, and the rest of the chain follows from it.  Until the
  first marker has been seen once, and whenever it is lost, the first
  marker's position is unknown.  Without recovery (``points_per_field=None``)
  the first acquisition scans the whole picture in one field and a lost
  marker is searched at its stale place for ever: the program gets stuck.
  With recovery, the whole picture is scanned ``points_per_field`` probes per
  field, resuming where the previous field stopped, until a white point is
  found; that point's marker becomes the first marker.  The caller chooses
  ``points_per_field`` from its cost table so that recovery plus the rest of
  the chain fit in a field.  The recovery scan takes the first white object
  in raster order; if the first marker is still hidden it may latch on to
  another marker (a limitation of the scheme, not fixed here).

All state lives in the strategy object, field to field.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2, 3.5, 4 and 5.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .matrix import Rectangle, SearchMatrix
from .plan import Plan
from .search import FieldResult, _centre, _ctx, failure_reason, run_plan, search_matrix

__all__ = ["PlanStrategy", "SystematicStrategy", "TrackingStrategy", "full_picture_matrix"]


def full_picture_matrix(plan: Plan, region: tuple[int, int, int, int] | None = None):
    """Points of the plan's first lattice over ``region`` = (row0, row1, col0, col1), raster order.

    ``row1``/``col1`` are exclusive; the default region is the whole picture.
    Returns ``(rows, cols)`` absolute int64 arrays.
    """
    rows_n, cols_n = plan.picture
    if region is None:
        region = (0, rows_n, 0, cols_n)
    if len(region) != 4:
        raise ValueError(f"region must be (row0, row1, col0, col1), got {region!r}")
    r0, r1, c0, c1 = (int(v) for v in region)
    if not (0 <= r0 < r1 <= rows_n and 0 <= c0 < c1 <= cols_n):
        raise ValueError(f"region must lie inside the {plan.picture} picture with row0 < row1 "
                         f"and col0 < col1, got {region!r}")
    lat = plan.matrices[0].lattice
    # anchor the lattice half a step in from the region's corner
    off_r = r0 + lat.row_step // 2
    off_c = c0 + lat.col_step // 2
    rows, cols = lat.points(r0 - off_r, r1 - 1 - off_r, c0 - off_c, c1 - 1 - off_c)
    rows = rows + off_r
    cols = cols + off_c
    order = np.lexsort((cols, rows))
    return rows[order], cols[order]


class PlanStrategy:
    """The search plan, field by field (stateless)."""

    name = "plan"

    def __init__(self, plan: Plan) -> None:
        self.plan = plan

    def __call__(self, port, index: int) -> tuple[FieldResult, dict]:
        return run_plan(port, self.plan), {}


class SystematicStrategy:
    """Systematic scan of the whole field or of a region (the paper's baseline).

    Parameters
    ----------
    plan : Plan
        Gives the marker names, the diameter, the lattice (of its first
        matrix), the exclusion radius and the centre method.
    region : (row0, row1, col0, col1), optional
        Field lines and pixels, ends exclusive; default the whole picture.
    """

    name = "systematic"

    def __init__(self, plan: Plan, region=None) -> None:
        self.plan = plan
        rows, cols = full_picture_matrix(plan, region)
        base = plan.matrices[0]
        rows.setflags(write=False)
        cols.setflags(write=False)
        sm = SearchMatrix(Rectangle(1, 1), base.lattice, "raster", rows, cols)
        markers = plan.markers
        self._spec = replace(base, name="systematic", markers=markers, helper=False,
                             anchor="fixed", offset=(0.0, 0.0), expect=None, matrix=sm,
                             bounds_check=False)

    def __call__(self, port, index: int) -> tuple[FieldResult, dict]:
        plan = self.plan
        res = FieldResult()
        counts = getattr(port, "counts", None)
        p0 = counts["probe"] if counts is not None else 0
        r0 = getattr(port, "reads", 0)
        try:
            mr = search_matrix(port, self._spec, 0, 0, _ctx(plan))
        except (IndexError, TimeoutError) as exc:
            res.failed = failure_reason(exc)
            res.centres = {nm: None for nm in plan.markers}
            res.markers = {nm: {"probes": 0, "reads": 0} for nm in plan.markers}
            return res, {}
        found = sorted(((c, mr.probes[nm]) for nm, c in mr.centres.items() if c is not None),
                       key=lambda cp: cp[0][0])
        names = plan.markers
        res.centres = {nm: None for nm in names}
        res.markers = {nm: {"probes": 0, "reads": None} for nm in names}
        for nm, (c, p) in zip(names, found):
            res.centres[nm] = c
            res.markers[nm]["probes"] = p
        if counts is not None:
            res.markers[names[0]]["total_probes"] = counts["probe"] - p0
        if hasattr(port, "reads"):
            res.markers[names[0]]["total_reads"] = port.reads - r0
        return res, {}


class TrackingStrategy:
    """Track the first marker from its position in the previous field (Discussion).

    Parameters
    ----------
    plan : Plan
    points_per_field : int or None
        Probes per field given to the full-picture search while the first
        marker is lost; ``None`` = no recovery (the first acquisition scans
        the whole picture at once, and a lost marker is looked for at its
        stale place for ever).

    Attributes
    ----------
    state : str
        ``"searching"`` (first marker unknown) or ``"tracking"``.
    last : (float, float) or None
        The first marker's last known centre.
    recoveries : list of int
        For each recovery: fields from the first field the marker was
        missing up to and including the field it was found again.
    """

    name = "tracking"

    def __init__(self, plan: Plan, points_per_field: int | None = None) -> None:
        if points_per_field is not None and (isinstance(points_per_field, bool) or
                                             not isinstance(points_per_field, int) or
                                             points_per_field < 1):
            raise ValueError(f"points_per_field must be a whole number >= 1 or None, "
                             f"got {points_per_field!r}")
        self.plan = plan
        self.points_per_field = points_per_field
        self._rows, self._cols = full_picture_matrix(plan)
        self._cursor = 0
        self.state = "searching"
        self.last: tuple[float, float] | None = None
        self.recoveries: list[int] = []
        self._lost_fields = 0
        self._ever_found = False

    def _acquire(self, port):
        """One field's share of the full-picture search; returns the first marker's centre."""
        n = len(self._rows)
        budget = n if self.points_per_field is None else self.points_per_field
        ctx = _ctx(self.plan)
        spec = self.plan.matrices[0]
        left = budget
        while left > 0:
            end = min(n, self._cursor + left)
            i = port.scan(self._rows[self._cursor:end], self._cols[self._cursor:end])
            if i >= 0:
                k = self._cursor + i
                self._cursor = (k + 1) % n
                r, c = int(self._rows[k]), int(self._cols[k])
                if spec.helper:
                    return (float(r), float(c))
                ch = _centre(port, spec, ctx, r, c)
                return (ch.row, ch.col)
            left -= end - self._cursor
            self._cursor = end % n
            if self.points_per_field is None and self._cursor == 0:
                break
        return None

    def __call__(self, port, index: int) -> tuple[FieldResult, dict]:
        plan = self.plan
        first = plan.matrices[0].markers[0]
        if self.state == "tracking":
            res = run_plan(port, plan, first_reference=self.last)
            pos = res.centres.get(first)
            if pos is not None:
                self.last = pos
            elif res.failed is None and self.points_per_field is not None:
                self.state = "searching"
                self._cursor = 0
                self._lost_fields = 1
            return res, self._info(stale=pos is None)
        # searching
        res = FieldResult(centres={nm: None for nm in plan.all_markers})
        counts = getattr(port, "counts", None)
        p0 = counts["probe"] if counts is not None else 0
        r0 = getattr(port, "reads", 0)
        try:
            pos = self._acquire(port)
        except (IndexError, TimeoutError) as exc:
            res.failed = failure_reason(exc)
            pos = None
        own = {"probes": counts["probe"] - p0 if counts is not None else None,
               "reads": port.reads - r0 if hasattr(port, "reads") else None}
        if pos is None:
            if self._ever_found:
                self._lost_fields += 1
            res.markers = {nm: {"probes": 0, "reads": 0} for nm in plan.all_markers}
            res.markers[first] = own
            return res, self._info(stale=False)
        if self._ever_found:
            self.recoveries.append(self._lost_fields + 1)
        self._ever_found = True
        self.state = "tracking"
        self.last = pos
        rest = run_plan(port, plan, start=1, known={first: pos})
        rest.centres[first] = pos
        rest.markers[first] = own
        return rest, self._info(stale=False)

    def _info(self, stale: bool) -> dict:
        return {"tracking": {"state": self.state, "stale": stale,
                             "last": None if self.last is None else list(self.last),
                             "recoveries": list(self.recoveries)}}
