"""A plan's chain of matrices run on a snapshot of the field, charged in one go.

The verbs of a port (:mod:`fir.port`) make a Python call for every matrix
scan and every chord; on the emulated host each call also checks the clock,
the deadline and the memory.  When a port offers bursts
(:func:`fir.port.burst_verbs`), :func:`run_plan_burst` instead reads a copy
of the field's bytes, does exactly what :func:`fir.search.run_plan` does --
the same points in the same order, the same chords, the same exclusion
tests, the same assignment of names -- counting every operation, and then
asks the port to settle the counts.  The port accepts only when that is
what the verbs would have charged (the memory holds still and the deadline
does not fall before the work ends); otherwise the caller runs the plan
through the verbs, from the same clock time, and nothing was charged twice.

Here a matrix point is one index into the bytes and a chord's run one
``find`` in them (a vertical chord one strided slice); the work charged is
what the verbs would charge: the points up to each white point found, the
pixels each run reads, black end included, a centre and every exclusion test.

What a burst does not do falls back on the verbs: plans with boundary
checks, arcs, centres of gravity or a diameter check, and a field where a
matrix point or a chord would be read outside the picture (a bus error,
whose timing the verbs get right).  ``tests/test_burst.py`` holds the burst
to the verbs: the same results, counts, reads and clock, field for field.
"""

from __future__ import annotations

import math

from .plan import Plan
from .search import FieldResult, _Ctx, _named, _split_stats

__all__ = ["run_plan_burst", "compiled"]


def _layout(spec, ctx: _Ctx, width: int) -> tuple:
    """One matrix laid out for a field ``width`` pixels wide, as the tuple the kernel unpacks.

    ``(simple, fixed_ref, anchor, off_r, off_c, rmin, rmax, cmin, cmax, flat, orow, ocol,
    helper, markers, exclude, er_r, er_c, spec)``: ``fixed_ref`` the reference point of a
    fixed matrix (else None), ``flat`` the points' offsets ``row * width + col`` from the
    reference point, in scan order.
    """
    m = spec.matrix
    orow, ocol = m.offsets
    rmin, rmax, cmin, cmax = m.extent()
    fixed = None
    if spec.anchor == "fixed":    # as run_plan places it
        fixed = (math.floor(0.0 + spec.offset[0] + 0.5), math.floor(0.0 + spec.offset[1] + 0.5))
    return (len(spec.markers) == 1 and not spec.exclude, fixed, spec.anchor,
            float(spec.offset[0]), float(spec.offset[1]), rmin, rmax, cmin, cmax,
            tuple(r * width + c for r, c in zip(orow, ocol)), orow, ocol, spec.helper,
            spec.markers, spec.exclude, spec.exclusion_radius * ctx.d_r,
            spec.exclusion_radius * ctx.d_c, spec)


def compiled(plan: Plan, ctx: _Ctx, width: int) -> tuple | None:
    """The plan's matrices laid out for bursts on fields ``width`` wide, or None.

    None when a matrix needs what bursts do not do (boundary checks, an arc,
    the centre of gravity, a diameter check) or a chord limit is zero.  Kept
    in ``ctx`` (one per plan).
    """
    try:
        return ctx.bursts[width]
    except KeyError:
        pass
    ok = ctx.lim_r > 0 and ctx.lim_c > 0 and all(
        s.centre == "chords" and not s.bounds_check and not s.matrix.is_arc
        and not s.diameter_check for s in plan.matrices)
    out = tuple(_layout(s, ctx, width) for s in plan.matrices) if ok else None
    ctx.bursts[width] = out
    return out


class _OffPicture(Exception):
    """A chord would read outside the picture: leave the field to the verbs."""


def _chords(buf: bytes, h: int, w: int, r: int, c: int, lim_r: int, lim_c: int
            ) -> tuple[float, float, int]:
    """The chords of Fig. 3 from white point (r, c): ``(row, col, pixels read)``.

    As :func:`fir.centre.chord_centre` through ``run2``: a horizontal chord
    through P, a vertical one through its midpoint, a horizontal one through
    that chord's midpoint; each run stops at a black pixel (read) or after
    its limit of white ones.  Raises :class:`_OffPicture` when a run would
    leave the picture first.

    Away from the edges a horizontal run is one search of the bytes and a
    vertical chord one strided slice, first of only the nearer half of its
    limit each way (most markers end well within it).
    """
    left, right = _across(buf, r * w + c, c, lim_c, w)
    mc = c + ((right - left) >> 1)
    b = r * w + mc
    half = (lim_r + 1) >> 1
    if half <= r < h - half:
        s = buf[b - w * half:b + w * half + 1:w]
        j = s.rfind(0, 0, half)
        k = s.find(0, half + 1)
        if j >= 0 and k >= 0:
            up, down = half - 1 - j, k - half - 1
        else:
            up, down = _runs(buf, b, w, lim_r, r, h)
    else:
        up, down = _runs(buf, b, w, lim_r, r, h)
    mr = r + ((down - up) >> 1)
    left2, right2 = _across(buf, mr * w + mc, mc, lim_c, w)
    px = ((left + 1 if left < lim_c else lim_c) + (right + 1 if right < lim_c else lim_c)
          + (up + 1 if up < lim_r else lim_r) + (down + 1 if down < lim_r else lim_r)
          + (left2 + 1 if left2 < lim_c else lim_c) + (right2 + 1 if right2 < lim_c else lim_c))
    return r + (down - up) / 2, mc + (right2 - left2) / 2, px


def _across(buf: bytes, b: int, c: int, lim: int, w: int) -> tuple[int, int]:
    """White pixels left and right of flat index ``b`` (column ``c``), each at most ``lim``."""
    if lim <= c < w - lim:
        j = buf.rfind(0, b - lim, b)
        k = buf.find(0, b + 1, b + 1 + lim)
        return lim if j < 0 else b - 1 - j, lim if k < 0 else k - b - 1
    return _runs(buf, b, 1, lim, c, w)


def _runs(buf: bytes, b: int, step: int, lim: int, at: int, size: int) -> tuple[int, int]:
    """White pixels before and after flat index ``b`` along ``step``, each at most ``lim``.

    ``at`` is the position of ``b`` along its line (column or row) and ``size``
    the line's length.  Each run is read up to its limit or the edge;
    :class:`_OffPicture` when it would go on past the edge.
    """
    if lim <= at:
        j = buf[b - step:b - step * (lim + 1) if b >= step * (lim + 1) else None:-step].find(0)
        neg = lim if j < 0 else j
    else:
        j = buf[b - step:b - step * (at + 1) if b >= step * (at + 1) else None:-step].find(0) \
            if at else -1
        if j < 0:
            raise _OffPicture
        neg = j
    if at + lim < size:
        j = buf[b + step:b + step * (lim + 1):step].find(0)
        pos = lim if j < 0 else j
    else:
        j = buf[b + step:b + step * (size - at):step].find(0)
        if j < 0:
            raise _OffPicture
        pos = j
    return neg, pos


def run_plan_burst(port, plan: Plan, ctx: _Ctx, verbs, first_reference=None, start: int = 0,
                   known: dict | None = None) -> FieldResult | None:
    """:func:`fir.search.run_plan` as one burst, or None when the verbs must do it.

    ``verbs`` is ``(snapshot, settle)`` of the port.  None when the plan is
    not one bursts do, the port gives no snapshot, a read would leave the
    picture, or the port refuses to settle; nothing has been charged then.
    """
    h, w = port.shape
    layout = compiled(plan, ctx, w)
    if layout is None:
        return None
    snapshot, settle = verbs
    buf = snapshot()
    if buf is None:
        return None
    res = FieldResult()
    centres = res.centres = dict.fromkeys(ctx.all_markers)
    if known:
        centres.update(known)
    stats = res.markers
    lim_r, lim_c = ctx.lim_r, ctx.lim_c
    floor = math.floor
    probes = pixels = n_centres = n_excl = 0
    try:
        for idx in range(start, len(layout)):
            (simple, fixed, anchor, off_r, off_c, rmin, rmax, cmin, cmax, flat, orow, ocol,
             helper, markers, exclude, er_r, er_c, spec) = layout[idx]
            if idx == start and first_reference is not None:
                ref_r = floor(first_reference[0] + 0.0 + 0.5)
                ref_c = floor(first_reference[1] + 0.0 + 0.5)
            elif fixed is not None:
                ref_r, ref_c = fixed
            else:
                a = centres.get(anchor)
                if a is None:  # the anchor is missing: this matrix cannot be placed
                    for nm in markers:
                        stats[nm] = {"probes": 0, "reads": 0}
                    continue
                ref_r = floor(a[0] + off_r + 0.5)
                ref_c = floor(a[1] + off_c + 0.5)
            n = len(flat)
            if n and (ref_r + rmin < 0 or ref_r + rmax >= h or ref_c + cmin < 0
                      or ref_c + cmax >= w):
                return None                  # a point may be read outside: a bus error
            base = ref_r * w + ref_c
            if simple:
                # one marker: the points up to the first white one
                name = markers[0]
                i = 0
                for o in flat:
                    if buf[base + o]:
                        break
                    i += 1
                if i == n:
                    centres[name] = None
                    stats[name] = {"probes": n, "reads": n}
                    probes += n
                    continue
                probes += i + 1
                if helper:
                    centres[name] = (float(ref_r + orow[i]), float(ref_c + ocol[i]))
                    stats[name] = {"probes": i + 1, "reads": i + 1}
                    continue
                y, x, px = _chords(buf, h, w, ref_r + orow[i], ref_c + ocol[i], lim_r, lim_c)
                centres[name] = (y, x)
                stats[name] = {"probes": i + 1, "reads": i + 1 + px}
                pixels += px
                n_centres += 1
                continue
            # several markers, or earlier markers to exclude (3.5): as _search_general_fast
            p0, x0 = probes, pixels
            areas = [(float(a[0]), float(a[1]), er_r, er_c)
                     for a in (centres[x] for x in exclude if centres.get(x) is not None)]
            want = len(markers)
            found: list[tuple[float, float]] = []
            seg_probes: list[int] = []
            k = done = seg_start = 0
            while k < n and len(found) < want:
                while k < n and not buf[base + flat[k]]:
                    k += 1
                if k == n:
                    done = n
                    break
                r, c = ref_r + orow[k], ref_c + ocol[k]
                k += 1
                done = k
                hit = False
                for (ar, ac, rr, rc) in areas:
                    n_excl += 1
                    if ((r - ar) / rr) ** 2 + ((c - ac) / rc) ** 2 <= 1.0:
                        hit = True
                        break
                if hit:
                    continue
                if helper:
                    found.append((float(r), float(c)))
                else:
                    y, x, px = _chords(buf, h, w, r, c, lim_r, lim_c)
                    pixels += px
                    n_centres += 1
                    found.append((y, x))
                    areas.append((y, x, er_r, er_c))
                seg_probes.append(done - seg_start)
                seg_start = done
            probes += done
            named, own = _named(spec, ctx, found, seg_probes, done - seg_start, ref_r, ref_c)
            centres.update(named)
            _split_stats(stats, own, probes - p0, probes - p0 + pixels - x0)
    except _OffPicture:
        return None
    ops = {"probe": probes, "pixel": pixels, "centre": n_centres, "exclusion_check": n_excl}
    if not settle(ops, probes + pixels):
        return None
    return res
