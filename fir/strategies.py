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
  the first acquisition scans the whole picture from the top in each field
  (on the rig the deadline cuts it, so only a first marker in the top rows
  can be acquired) and a lost marker is searched at its stale place for
  ever: the program gets stuck.  With recovery, the whole picture is scanned
  ``points_per_field`` probes per field, resuming where the previous field
  stopped and restarting from the top when a pass ends; a white point found
  is accepted as the first marker only if the next matrices of the chain,
  run from it, find their markers, so a lower marker is rejected and the
  scan goes on.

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
from . import search as _search
from .port import burst_verbs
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

    Notes
    -----
    On a port that offers bursts (the emulated host) the scan is first run as one compiled
    burst of its one matrix (:func:`fir.burst.run_plan_burst`); where the port refuses it
    (the deadline falls inside the scan, the memory is being written) or the plan is one the
    kernel does not do, the verbs scan, with the same results and charges
    (``tests/test_burst.py``).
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
                             bounds_check=False, exclude=())
        # the scan as a plan of its one matrix, for a port that offers bursts
        self._scan = replace(plan, name=f"{plan.name}-systematic", matrices=(self._spec,))

    def __call__(self, port, index: int) -> tuple[FieldResult, dict]:
        plan = self.plan
        res = FieldResult()
        counts = getattr(port, "counts", None)
        p0 = counts["probe"] if counts is not None else 0
        r0 = getattr(port, "reads", 0)
        got = self._burst(port)
        if got is not None:
            centres, probes = got
        else:
            try:
                mr = search_matrix(port, self._spec, 0, 0, _ctx(plan))
            except (IndexError, TimeoutError) as exc:
                # the deadline (or a bus error) stopped the scan: keep what it had found
                res.failed = failure_reason(exc)
                mr = getattr(exc, "partial", None)
                if mr is None:
                    res.centres = {nm: None for nm in plan.markers}
                    res.markers = {nm: {"probes": 0, "reads": 0} for nm in plan.markers}
                    return res, {}
            centres, probes = mr.centres, mr.probes
        found = sorted(((c, probes[nm]) for nm, c in centres.items() if c is not None),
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

    def _burst(self, port) -> tuple[dict, dict] | None:
        """The scan as one compiled burst (:func:`fir.burst.run_plan_burst`): its centres and
        probes per marker, in the order :func:`fir.search.search_matrix` gives them; or None
        (nothing charged) where the port, the plan or the field leaves it to the verbs.

        The scan is one matrix of every marker with no exclusion areas from outside it, so
        the burst's markers are named in the order they were found, and a marker's probes
        are its share of the matrix's, as the verbs count them."""
        bv = burst_verbs(port)
        if bv is None:
            return None
        # through the search module, where run_plan finds it too (and a test can watch both)
        res = _search.run_plan_burst(port, self._scan, _ctx(self._scan), bv)
        if res is None:
            return None
        return res.centres, {nm: st["probes"] for nm, st in res.markers.items()}


class TrackingStrategy:
    """Track the first marker from its position in the previous field (Discussion).

    While tracking, the plan's first matrix is placed with its reference
    point on the first marker's centre in the previous field and the rest of
    the chain follows (:func:`fir.search.run_plan`).  When the first matrix
    finds nothing, the first marker is *lost*.

    Without recovery (``points_per_field=None``), the paper's scheme as it
    stands.  *Acquisition*: while the first marker has never been found, each
    field scans the plan's first lattice over the whole picture
    (:func:`full_picture_matrix`, raster order, top line first) from its
    first point and takes the first white point's object for the first
    marker, unchecked.  On a port without a deadline
    (:class:`fir.port.ArrayPort`) the scan covers the whole picture in one
    field.  On the emulated rig the field's deadline cuts it (the field
    fails with ``"deadline"``) and the next field starts again from the top,
    so the scan never gets further down than one field's time allows: a
    first white point at index ``k`` is acquired only if ``k + 1`` probes and
    its centre fit in the field - with the paper's table ``k <= 194``, which
    for gait6's lattice (1579 points, 42-43 a lattice row) is field lines
    3-31 of 256.  That is the paper's "one field can be used to find the
    first marker", and it works only when the first marker is the top marker
    and lies in those rows (gait6's trochanter moves in rows 15-23); a first
    marker lower down is never acquired, and if it is hidden in field 0 the
    program takes whatever white object of those rows it meets first.  The
    field that acquires it usually runs out of time in the rest of the
    chain; tracking starts in the next field.  *Lost*: once found, a lost
    first marker is looked for at its last place for ever - the program is
    stuck until the marker re-enters the first matrix placed on that stale
    place (the paper: "the program can get stuck when the first marker is
    temporarily not visible"), and the rest of the chain, anchored on it,
    is not placed meanwhile.

    With recovery (``points_per_field=n``), acquisition and recovery both
    scan the whole picture's lattice at most ``n`` probes a field, resuming
    where the previous field stopped; a pass that reaches the last point
    restarts from the top of the picture (in the same field, with the probes
    left).  A white point found is centred and *verified* before it is
    accepted: the next ``verify`` matrices of the chain are run from it (the
    same matrices, placed by the same offsets, charged through the port as
    always), and the candidate is accepted only if each of them finds all of
    its markers.  A lower marker, below which the chain does not continue, is
    so rejected, and the field ends there (its time went on the check); an
    exclusion area (the plan's ``exclusion_radius``) is set up around the
    rejected centre, so later white points of the same image in this pass
    are skipped (one ``exclusion_check`` per area tested, as in 3.5), and the
    scan resumes after the rejected point in the next field.  The areas are
    dropped when a pass ends.  An accepted candidate is the first marker: the
    rest of the chain runs from the matrices already run, and tracking
    resumes.  A bus error while verifying (a matrix placed off the picture,
    which is what a lower marker's chain usually does) rejects the candidate
    and fails the field; a deadline while centring or verifying leaves the
    candidate to be tried again from the same point in the next field.
    ``verify=0`` accepts the first white object unchecked (the scheme
    before verification, which latches on to a lower marker for good when
    the first marker is hidden as its rows are scanned).

    The caller chooses ``points_per_field`` so that the scan, one centre and
    the rest of the chain fit in a field
    (:func:`fir.reproduce.tracking.recovery_points`); then a verified
    acquisition never overruns.  A pass of the whole picture takes about
    ``n_points / points_per_field`` fields, plus one for each rejected
    candidate, so a first marker that reappears after the scan has passed
    its rows is found again only on the next pass.

    Measured on the reproduction's scenario (``fir-rig reproduce --only
    tracking``, seed 1: gait6 on the gait scene, the trochanter hidden in
    fields 38-51 and visible again from field 53; 1579 points at 35 a field,
    the paper's cost table; the same with gait6's own first rectangle and
    with the tracking window): recovery took 53 fields from the first field
    the trochanter was missed (field 38) to the field it was found again
    (field 90, 38 fields after it reappeared), with 5 lower markers rejected
    on the way (thigh, shank, malleolus and the two foot markers, one field
    each; the last three by a bus error, their chains running off the bottom
    of the picture); the trochanter was then right in every field (109 of
    the 147 fields after it reappeared in the 200-field run, all the rest
    before recovery; none wrong).  With ``verify=0`` the scan took the thigh
    for the trochanter 16 fields after it was first missed, and the
    trochanter was wrong in 46 of the 47 fields after it reappeared
    (100-field run).
    ``verify=1`` gave the same as 2 here.  These numbers move with the
    plan's worst case (which sets ``points_per_field``) and the scene.

    Parameters
    ----------
    plan : Plan
    points_per_field : int or None
        Probes per field given to the full-picture search while the first
        marker is unknown; ``None`` = no recovery.
    verify : int
        With recovery: matrices after the first that must find their markers
        from a candidate before it is accepted (capped at the number of
        matrices after the first; 0 = no check).  Default 2.

    Attributes
    ----------
    state : str
        ``"searching"`` (first marker unknown) or ``"tracking"``.
    last : (float, float) or None
        The first marker's last known centre.
    recoveries : list of int
        For each recovery: fields from the first field the marker was
        missing up to and including the field it was found again.
    rejected : int
        Candidates rejected by the verification so far.

    References
    ----------
    Keemink, Hoek van Dijke and Snijders (1991), section 5 (last paragraph).
    """

    name = "tracking"

    def __init__(self, plan: Plan, points_per_field: int | None = None, verify: int = 2) -> None:
        if points_per_field is not None and (isinstance(points_per_field, bool) or
                                             not isinstance(points_per_field, int) or
                                             points_per_field < 1):
            raise ValueError(f"points_per_field must be a whole number >= 1 or None, "
                             f"got {points_per_field!r}")
        if isinstance(verify, bool) or not isinstance(verify, int) or verify < 0:
            raise ValueError(f"verify must be a whole number >= 0, got {verify!r}")
        self.plan = plan
        self.points_per_field = points_per_field
        self.verify = min(verify, len(plan.matrices) - 1)
        self._head = replace(plan, matrices=plan.matrices[:1 + self.verify])
        self._rows, self._cols = full_picture_matrix(plan)
        self._cursor = 0
        self._areas: list[tuple[float, float]] = []   # rejected candidates of this pass
        self.state = "searching"
        self.last: tuple[float, float] | None = None
        self.recoveries: list[int] = []
        self.rejected = 0
        self._lost_fields = 0
        self._ever_found = False

    # -- the full-picture search ------------------------------------------------------------
    def _scan_once(self, port) -> tuple[float, float] | None:
        """Without recovery: the whole picture from its first point; the first white object."""
        i = port.scan(self._rows, self._cols)
        if i < 0:
            return None
        return self._centre_at(port, int(self._rows[i]), int(self._cols[i]))

    def _centre_at(self, port, r: int, c: int) -> tuple[float, float]:
        spec = self.plan.matrices[0]
        if spec.helper:
            return (float(r), float(c))
        ch = _centre(port, spec, _ctx(self.plan), r, c)
        return (ch.row, ch.col)

    def _in_area(self, port, r: int, c: int) -> bool:
        spec = self.plan.matrices[0]
        ctx = _ctx(self.plan)
        rr = spec.exclusion_radius * ctx.d_r
        rc = spec.exclusion_radius * ctx.d_c
        for ar, ac in self._areas:
            port.charge("exclusion_check", 1)
            if ((r - ar) / rr) ** 2 + ((c - ac) / rc) ** 2 <= 1.0:
                return True
        return False

    def _recover(self, port, res: FieldResult) -> FieldResult | None:
        """One field's share of the recovery scan; the verified chain's result, or None."""
        n = len(self._rows)
        left = self.points_per_field
        while left > 0:
            cur = self._cursor
            end = min(n, cur + left)
            i = port.scan(self._rows[cur:end], self._cols[cur:end])
            if i < 0:
                left -= end - cur
                self._advance(end)
                continue
            k = cur + i
            left -= i + 1
            self._advance(k + 1)
            r, c = int(self._rows[k]), int(self._cols[k])
            if self._areas and self._in_area(port, r, c):
                continue
            try:
                pos = self._centre_at(port, r, c)
            except TimeoutError:
                self._cursor = k
                raise
            if not self.verify:
                return self._chain(port, pos, None)
            first = self.plan.matrices[0].markers[0]
            head = run_plan(port, self._head, start=1, known={first: pos})
            if head.failed == "deadline":
                self._cursor = k
                res.failed = head.failed
                return None
            ok = head.failed is None and all(head.centres.get(nm) is not None
                                             for s in self._head.matrices[1:] for nm in s.markers)
            if ok:
                return self._chain(port, pos, head)
            self.rejected += 1
            self._areas.append(pos)
            res.failed = head.failed
            return None
        return None

    def _advance(self, k: int) -> None:
        """Move the cursor to point ``k``; a pass that ends restarts from the top."""
        if k >= len(self._rows):
            k = 0
            self._areas.clear()
        self._cursor = k

    def _chain(self, port, pos, head: FieldResult | None) -> FieldResult:
        """The rest of the chain from an accepted first marker (after the verified matrices)."""
        first = self.plan.matrices[0].markers[0]
        if head is None:
            return run_plan(port, self.plan, start=1, known={first: pos})
        known = {nm: c for nm, c in head.centres.items() if c is not None}
        rest = run_plan(port, self.plan, start=1 + self.verify, known=known)
        for nm, c in head.centres.items():
            if c is not None:
                rest.centres[nm] = c
        rest.markers.update(head.markers)
        return rest

    # -- one field ---------------------------------------------------------------------------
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
                self._areas.clear()
                self._lost_fields = 1
            return res, self._info(stale=pos is None)
        # searching
        res = FieldResult(centres={nm: None for nm in plan.all_markers})
        counts = getattr(port, "counts", None)
        p0 = counts["probe"] if counts is not None else 0
        r0 = getattr(port, "reads", 0)
        chain = None
        pos = None
        try:
            if self.points_per_field is None:
                pos = self._scan_once(port)
            else:
                chain = self._recover(port, res)
                if chain is not None:
                    pos = chain.centres[first]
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
        if chain is None:
            chain = run_plan(port, plan, start=1, known={first: pos})
        chain.centres[first] = pos
        if counts is not None:
            spent = sum(st.get("probes") or 0 for nm, st in chain.markers.items() if nm != first)
            own = {"probes": counts["probe"] - p0 - spent,
                   "reads": (port.reads - r0 - sum(st.get("reads") or 0 for nm, st in
                                                   chain.markers.items() if nm != first))
                   if hasattr(port, "reads") else None}
        chain.markers[first] = own
        return chain, self._info(stale=False)

    def _info(self, stale: bool) -> dict:
        return {"tracking": {"state": self.state, "stale": stale,
                             "last": None if self.last is None else list(self.last),
                             "recoveries": list(self.recoveries), "rejected": self.rejected}}
