"""Running a search plan on one field through a port (paper section 2 and 3.4-3.9).

:func:`search_matrix` scans one matrix placed at a reference point and finds
its marker(s); :func:`run_plan` runs a plan's chain of matrices, each placed
on an earlier marker's centre, and turns a read outside the picture or a
deadline into a failed field instead of an exception.

Cost accounting.  FIR never knows times; it only tells the port what it did:
every matrix point scanned is a ``probe`` (charged by ``port.scan``); an arc
point is also charged ``arc_point``; with boundary checks each point
considered is charged ``bounds_check`` (points outside are skipped, not
read); each test of a white point against an exclusion area is one
``exclusion_check``; the centre finder charges ``centre`` (or ``cog_pixel``
per pixel) and, when asked, ``diameter_check``.

Several markers in one matrix (3.5): after a marker is found, an exclusion
area (an ellipse of ``exclusion_radius`` marker diameters per axis around
its centre) is set up; later white points are tested against every area (in
the order found, stopping at the first that holds the point) and ignored when
inside one.  With the default radius of one diameter a marker can never be
reported twice, since every pixel of a marker lies within half a diameter
(plus the centre finder's sub-pixel error) of its computed centre.  A
candidate rejected by the diameter check also gets an area (its own measured
extent plus one pixel), so the scan does not centre it again.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2, 3.4-3.9, Fig. 3.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .centre import Chords, _chords2, chord_centre, cog_centre, diameter_ok, run_limits
from .plan import MatrixSpec, Plan
from .port import burst_verbs, fast_verbs

__all__ = ["MatrixResult", "FieldResult", "search_matrix", "run_plan", "failure_reason"]


@dataclass(frozen=True)
class MatrixResult:
    """What one matrix found.

    Attributes
    ----------
    centres : dict
        ``{marker: (row, col) or None}`` for the matrix's markers; for a
        helper the white point found.
    probes : dict
        ``{marker: points scanned while looking for it}``.
    """

    centres: dict
    probes: dict


@dataclass
class FieldResult:
    """Outcome of running a plan on one field.

    Attributes
    ----------
    centres : dict
        ``{marker: (row, col) or None}`` for every marker, helpers included.
    failed : str or None
        ``"bus error: ..."``, ``"deadline"`` or ``"race: ..."`` when the field was abandoned.
    markers : dict
        ``{marker: {"probes": n, "reads": n}}`` per marker.
    """

    centres: dict = field(default_factory=dict)
    failed: str | None = None
    markers: dict = field(default_factory=dict)


def failure_reason(exc: BaseException) -> str:
    """The ``failed`` text for a port error: ``"deadline"``, ``"race: <message>"`` (a read of
    a row the next field had overwritten, which says which read, row and time) or ``"bus
    error: <message>"``."""
    if isinstance(exc, TimeoutError):
        text = str(exc)
        return text if text.startswith("race") else "deadline"
    text = str(exc)
    return text if text.lower().startswith("bus error") else f"bus error: {text}"


class _Ctx:
    """Per-plan constants the hot path needs (computed once).

    ``bursts`` holds the plan laid out for :mod:`fir.burst`, by field width.
    """

    __slots__ = ("d_r", "d_c", "lim_r", "lim_c", "aspect", "all_markers", "bursts")

    def __init__(self, plan: Plan) -> None:
        self.d_r = plan.marker_diameter
        self.d_c = plan.marker_diameter * plan.aspect
        self.aspect = plan.aspect
        self.lim_r, self.lim_c = run_limits(plan.marker_diameter, plan.aspect)
        self.all_markers = plan.all_markers
        self.bursts: dict = {}


_CTX_CACHE: dict[int, tuple[Plan, _Ctx]] = {}


def _ctx(plan: Plan) -> _Ctx:
    hit = _CTX_CACHE.get(id(plan))
    if hit is None or hit[0] is not plan:
        hit = (plan, _Ctx(plan))
        _CTX_CACHE[id(plan)] = hit
    return hit[1]


def _centre(port, spec: MatrixSpec, ctx: _Ctx, r: int, c: int) -> Chords:
    if spec.centre == "cog":
        return cog_centre(port, r, c, ctx.d_r, ctx.aspect, clip=spec.bounds_check)
    return chord_centre(port, r, c, ctx.lim_r, ctx.lim_c, clip=spec.bounds_check)


def _probes(port) -> int | None:
    counts = getattr(port, "counts", None)
    return None if counts is None else counts["probe"]


def search_matrix(port, spec: MatrixSpec, ref_row: int, ref_col: int, ctx: _Ctx | None = None,
                  plan: Plan | None = None, excluded: list | None = None) -> MatrixResult:
    """Scan one matrix placed at (ref_row, ref_col) and find its marker(s).

    Parameters
    ----------
    port : PixelPort
    spec : MatrixSpec
    ref_row, ref_col : int
        Reference point (field line, pixel).
    ctx, plan
        Per-plan constants; give ``plan`` (or a precomputed ``ctx``).
    excluded : list of (row, col), optional
        Centres of earlier markers whose exclusion areas apply (``exclude``).

    Returns
    -------
    MatrixResult

    Raises
    ------
    IndexError, TimeoutError
        From the port (a point outside the picture without boundary checks,
        or the field's deadline).  For a matrix of several markers the
        exception carries ``partial``, a :class:`MatrixResult` of the markers
        found before it.
    """
    if ctx is None:
        if plan is None:
            raise ValueError("search_matrix needs plan= (or ctx=)")
        ctx = _ctx(plan)
    m = spec.matrix
    markers = spec.markers
    # one marker, nothing to exclude, no checks (the common case)
    simple = (len(markers) == 1 and not spec.bounds_check and not spec.diameter_check
              and not m.is_arc and not excluded)
    fv = fast_verbs(port)
    if fv is not None and (simple or not (spec.bounds_check or m.is_arc)):
        ref_row, ref_col = int(ref_row), int(ref_col)
        if simple:
            return _search_fast(port, fv, spec, ctx, ref_row, ref_col)
        return _search_general(port, spec, ctx, ref_row, ref_col, excluded, fv)
    rows = m.rows + ref_row
    cols = m.cols + ref_col
    if simple:
        n = len(rows)
        i = port.scan(rows, cols)
        name = markers[0]
        if i < 0:
            return MatrixResult({name: None}, {name: n})
        r, c = int(rows[i]), int(cols[i])
        if spec.helper:
            return MatrixResult({name: (float(r), float(c))}, {name: i + 1})
        ch = _centre(port, spec, ctx, r, c)
        return MatrixResult({name: (ch.row, ch.col)}, {name: i + 1})
    return _search_general(port, spec, ctx, int(ref_row), int(ref_col), excluded)


def _search_fast(port, fv, spec: MatrixSpec, ctx: _Ctx, ref_row: int, ref_col: int
                 ) -> MatrixResult:
    """The common case through the port's fast verbs: one ``scan_at``, then the centre."""
    m = spec.matrix
    name = spec.markers[0]
    i = fv[0](m, ref_row, ref_col)
    if i < 0:
        return MatrixResult({name: None}, {name: m.n_points})
    orow, ocol = m.offsets
    r, c = ref_row + orow[i], ref_col + ocol[i]
    if spec.helper:
        return MatrixResult({name: (float(r), float(c))}, {name: i + 1})
    if spec.centre == "cog":
        ch = cog_centre(port, r, c, ctx.d_r, ctx.aspect, clip=spec.bounds_check)
    else:
        ch = _chords2(fv[1], port, r, c, ctx.lim_r, ctx.lim_c, spec.bounds_check)
    return MatrixResult({name: (ch.row, ch.col)}, {name: i + 1})


def _search_general(port, spec: MatrixSpec, ctx: _Ctx, ref_row: int, ref_col: int, excluded,
                    fv=None) -> MatrixResult:
    """A matrix of several markers, with exclusion areas, checks or an arc: the reference loop.

    Scans up to each white point, tests it against the exclusion areas, finds
    its centre and sets up its own area, until every marker is found or the
    points run out.  With the port's fast verbs ``fv`` (no boundary checks, no
    arc) the points are scanned in place with ``scan_at``; otherwise through
    ``scan`` on the placed points, charging ``bounds_check`` and ``arc_point``.
    """
    m = spec.matrix
    markers = spec.markers
    want = len(markers)
    n = m.n_points
    arc = m.is_arc
    full = None
    if fv is None:
        rows = m.rows + ref_row
        cols = m.cols + ref_col
        if spec.bounds_check:
            h, w = port.shape
            full = np.flatnonzero((rows >= 0) & (rows < h) & (cols >= 0) & (cols < w))
            srows, scols = rows[full], cols[full]
        else:
            srows, scols = rows, cols
        ns = len(srows)
    else:
        scan_at = fv[0]
        orow, ocol = m.offsets
        ns = n
    found: list[tuple[float, float]] = []
    seg_probes: list[int] = []
    areas: list[tuple[float, float, float, float]] = []   # (row, col, radius_rows, radius_cols)
    er_r = spec.exclusion_radius * ctx.d_r
    er_c = spec.exclusion_radius * ctx.d_c
    if excluded:
        areas.extend((float(a[0]), float(a[1]), er_r, er_c) for a in excluded)
    min_h = spec.diameter_check * ctx.d_r
    min_w = spec.diameter_check * ctx.d_c
    start = 0            # next index into the points scanned
    done_full = 0        # points of the full matrix considered so far
    seg_start = 0
    try:
        while start < ns and len(found) < want:
            if fv is not None:
                k = scan_at(m, ref_row, ref_col, start)
                i = -1 if k < 0 else k - start
            else:
                try:
                    i = port.scan(srows[start:], scols[start:])
                except IndexError:
                    if arc:  # points read before the fault were computed on the arc
                        h, w = port.shape
                        r_, c_ = srows[start:], scols[start:]
                        bad = (r_ < 0) | (r_ >= h) | (c_ < 0) | (c_ >= w)
                        port.charge("arc_point", int(bad.argmax()) + 1)
                    raise
            if i < 0:
                used = ns - start
                end_full = n
            else:
                used = i + 1
                end_full = (int(full[start + i]) + 1) if full is not None else start + i + 1
            if arc:
                port.charge("arc_point", used)
            if full is not None:
                port.charge("bounds_check", end_full - done_full)
            done_full = end_full
            if i < 0:
                start = ns
                break
            k = start + i
            start = k + 1
            if fv is not None:
                r, c = ref_row + orow[k], ref_col + ocol[k]
            else:
                r, c = int(srows[k]), int(scols[k])
            hit = False
            for (ar, ac, rr, rc) in areas:
                port.charge("exclusion_check", 1)
                if ((r - ar) / rr) ** 2 + ((c - ac) / rc) ** 2 <= 1.0:
                    hit = True
                    break
            if hit:
                continue
            if spec.helper:
                found.append((float(r), float(c)))
            else:
                ch = _centre(port, spec, ctx, r, c)
                if spec.diameter_check and not diameter_ok(port, ch, min_h, min_w):
                    areas.append((ch.row, ch.col, ch.height / 2 + 1, ch.width / 2 + 1))
                    continue
                found.append((ch.row, ch.col))
                areas.append((ch.row, ch.col, er_r, er_c))
            seg_probes.append(done_full - seg_start)
            seg_start = done_full
    except (IndexError, TimeoutError) as exc:
        # a bus error or the deadline: say what had been found, for the caller to keep
        exc.partial = _name_found(spec, ctx, found, seg_probes, done_full - seg_start,
                                  ref_row, ref_col)
        raise
    finally:
        if full is not None and start >= ns and done_full < n:
            # trailing points outside the picture are still checked (and skipped)
            port.charge("bounds_check", n - done_full)
            done_full = n
    return _name_found(spec, ctx, found, seg_probes, done_full - seg_start, ref_row, ref_col)


def _name_found(spec: MatrixSpec, ctx: _Ctx, found, seg_probes, tail: int, ref_row, ref_col
                ) -> MatrixResult:
    return MatrixResult(*_named(spec, ctx, found, seg_probes, tail, ref_row, ref_col))


def _named(spec: MatrixSpec, ctx: _Ctx, found, seg_probes, tail: int, ref_row, ref_col
           ) -> tuple[dict, dict]:
    """``(centres, probes)`` of a matrix's markers from the centres found in scan order.

    ``seg_probes[i]`` points were scanned for found centre ``i``; the ``tail``
    scanned after the last one go to the first marker not found (else the last
    named).
    """
    markers = spec.markers
    centres = dict.fromkeys(markers)
    probes = dict.fromkeys(markers, 0)
    for pos, name, p in zip(found, _assign(spec, found, ref_row, ref_col, ctx.aspect),
                            seg_probes):
        centres[name] = pos
        probes[name] = p
    if len(found) < len(markers):
        for nm in markers:
            if centres[nm] is None:         # the first marker not found
                probes[nm] += tail
                break
    elif found:
        probes[name] += tail
    return centres, probes


def _assign(spec: MatrixSpec, found, ref_row, ref_col, aspect: float) -> list[str]:
    """Names for the found centres: nearest expected positions, else the order found.

    Distances are taken on the picture: columns are divided by ``aspect`` (pixels per field
    line of a round object) so that a pixel and a field line weigh what they measure.  Of
    the ways to name them, the one of least summed squared distance wins (the first in
    :func:`itertools.permutations` order on a tie).
    """
    markers = spec.markers
    expect = spec.expect
    nf = len(found)
    if expect is None or nf == 0:
        return list(markers[:nf])
    if nf == 2 and len(markers) == 2:
        # the usual case, its two ways written out (the same sums as the loop below)
        (f0, f1), (g0, g1) = found
        (x0, x1), (y0, y1) = expect
        x0, x1, y0, y1 = ref_row + x0, ref_col + x1, ref_row + y0, ref_col + y1
        keep = ((f0 - x0) ** 2 + ((f1 - x1) / aspect) ** 2
                + ((g0 - y0) ** 2 + ((g1 - y1) / aspect) ** 2))
        swap = ((f0 - y0) ** 2 + ((f1 - y1) / aspect) ** 2
                + ((g0 - x0) ** 2 + ((g1 - x1) / aspect) ** 2))
        return [markers[1], markers[0]] if swap < keep else [markers[0], markers[1]]
    # the squared distance of every found centre to every expected place, once
    dist = [[(f0 - (ref_row + e0)) ** 2 + ((f1 - (ref_col + e1)) / aspect) ** 2
             for e0, e1 in expect] for f0, f1 in found]
    best, best_cost = None, math.inf
    for perm in itertools.permutations(range(len(markers)), nf):
        cost = 0.0
        for row, j in zip(dist, perm):
            cost += row[j]
        if cost < best_cost:
            best, best_cost = perm, cost
    return [markers[j] for j in best]


def _ref(anchor_pos, offset) -> tuple[int, int]:
    return (int(math.floor(anchor_pos[0] + offset[0] + 0.5)),
            int(math.floor(anchor_pos[1] + offset[1] + 0.5)))


def run_plan(port, plan: Plan, *, first_reference: tuple[float, float] | None = None,
             start: int = 0, known: dict | None = None) -> FieldResult:
    """Run a plan's chain of matrices on one field.

    Parameters
    ----------
    port : PixelPort
    plan : Plan
    first_reference : (float, float), optional
        Place matrix ``start`` with its reference point here instead of by its
        anchor (the tracking strategy).
    start : int
        Index of the first matrix to run; earlier markers come from ``known``.
    known : dict, optional
        ``{marker: (row, col)}`` found before (anchors for later matrices).

    Returns
    -------
    FieldResult
        Every marker of the plan (helpers included) in ``centres``.  A read
        outside the picture or the port's deadline ends the field with
        ``failed`` set; markers found before are kept.

    Notes
    -----
    On a port that offers bursts (:func:`fir.port.burst_verbs`) the plan is
    first run as one (:func:`fir.burst.run_plan_burst`); when the port
    refuses to settle it, or the plan or field is one bursts leave alone, it
    runs through the port's verbs, with the same result and charges.
    """
    ctx = _ctx(plan)
    bv = burst_verbs(port)
    if bv is not None:
        res = run_plan_burst(port, plan, ctx, bv, first_reference, start, known)
        if res is not None:
            return res
    res = FieldResult()
    centres = res.centres
    for nm in plan.all_markers:
        centres[nm] = None
    if known:
        centres.update(known)
    counts = getattr(port, "counts", None)
    has_reads = hasattr(port, "reads")
    stats = res.markers
    for idx in range(start, len(plan.matrices)):
        spec = plan.matrices[idx]
        if idx == start and first_reference is not None:
            ref = _ref(first_reference, (0.0, 0.0))
        elif spec.anchor == "fixed":
            ref = _ref((0.0, 0.0), spec.offset)
        else:
            a = centres.get(spec.anchor)
            if a is None:  # the anchor is missing: this matrix cannot be placed
                for nm in spec.markers:
                    stats[nm] = {"probes": 0, "reads": 0}
                continue
            ref = _ref(a, spec.offset)
        p0 = counts["probe"] if counts is not None else 0
        r0 = port.reads if has_reads else 0
        excl = None
        if spec.exclude:
            excl = [centres[x] for x in spec.exclude if centres.get(x) is not None]
        try:
            mr = search_matrix(port, spec, ref[0], ref[1], ctx, excluded=excl)
        except (IndexError, TimeoutError) as exc:
            res.failed = failure_reason(exc)
            _keep_partial(centres, exc)
            used = (counts["probe"] - p0) if counts is not None else None
            stats[spec.markers[0]] = {"probes": used,
                                      "reads": (port.reads - r0) if has_reads else None}
            for nm in spec.markers[1:]:
                stats[nm] = {"probes": 0, "reads": 0}
            return res
        centres.update(mr.centres)
        if counts is not None:
            total_p = counts["probe"] - p0
            total_r = port.reads - r0 if has_reads else None
            _split_stats(stats, mr.probes, total_p, total_r)
        else:
            for nm, p in mr.probes.items():
                stats[nm] = {"probes": p, "reads": None}
    return res


def _keep_partial(centres: dict, exc: BaseException) -> None:
    """Keep the markers a matrix had found before a bus error or the deadline stopped it."""
    partial = getattr(exc, "partial", None)
    if partial is not None:
        centres.update({nm: c for nm, c in partial.centres.items() if c is not None})


def _split_stats(stats: dict, probes: dict, total_p: int, total_r: int | None) -> None:
    """Attribute a matrix's port counts to its markers, in proportion to their probes."""
    if len(probes) == 1:
        (nm,) = probes
        stats[nm] = {"probes": total_p, "reads": total_r}
        return
    own = sum(probes.values())
    first = True
    for nm, p in probes.items():
        share = p / own if own else (1.0 if first else 0.0)
        first = False
        stats[nm] = {"probes": p, "reads": None if total_r is None else round(total_r * share)}


from .burst import run_plan_burst  # noqa: E402  (burst builds on this module's pieces)
