"""A plan's chain of matrices run on a snapshot of the field, charged in one go.

The verbs of a port (:mod:`fir.port`) make a Python call for every matrix
scan and every chord; on the emulated host each call also checks the clock,
the deadline and the memory.  When a port offers bursts
(:func:`fir.port.burst_verbs`), :func:`run_plan_burst` instead reads the
field's bytes (a snapshot), does exactly what :func:`fir.search.run_plan` does --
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

The burst of a plan is ``run_plan``'s loop unrolled for that plan: Python
source with one block a matrix and the matrix's numbers written in, compiled
once per plan and field width (:func:`compiled`; read it with
:func:`burst_source`), as :mod:`dataclasses` writes the ``__init__`` of a
class.  That saves the loop's unpacking and branching on every matrix of
every field, about a tenth of the analysis's time (docs/performance.md).

What a burst does not do falls back on the verbs: plans with boundary
checks, arcs, centres of gravity or a diameter check, and a field where a
matrix point or a chord would be read outside the picture (a bus error,
whose timing the verbs get right).  ``tests/test_burst.py`` holds the burst
to the verbs: the same results, counts, reads and clock, field for field.
"""

from __future__ import annotations

import math

from .plan import Plan
from .search import FieldResult, _assign, _Ctx

__all__ = ["run_plan_burst", "compiled", "burst_source"]


def _source(plan: Plan, ctx: _Ctx, width: int, entry: bool) -> tuple[str, dict] | None:
    """Python source of the plan's burst for fields ``width`` wide, and the names it uses.

    One block a matrix, in plan order, with the matrix's numbers written in: it
    is :func:`fir.search.run_plan`'s loop unrolled for this plan (the same
    placement, points, chords, exclusion tests and names; ``tests/test_burst.py``
    holds the two to each other).  Every marker's centre is a local variable
    ``m<j>``.  With ``entry``, the function also takes run_plan's ``start``,
    ``first_reference`` and ``known``; without, it runs the whole plan from its
    anchors.  None when the plan needs what bursts do not do.
    """
    if not (ctx.lim_r > 0 and ctx.lim_c > 0):
        return None
    names = ctx.all_markers
    var = {nm: f"m{j}" for j, nm in enumerate(names)}
    for spec in plan.matrices:
        if (spec.centre != "chords" or spec.bounds_check or spec.matrix.is_arc
                or spec.diameter_check or any(x not in var for x in spec.exclude)
                or (spec.anchor != "fixed" and spec.anchor not in var)):
            return None
    # everything from the plan enters the source as a literal: names by repr() (a name may
    # hold any character), numbers as Python ints or finite floats
    if not all(math.isfinite(x) for spec in plan.matrices
               for x in (*spec.offset, spec.exclusion_radius * ctx.d_r,
                         spec.exclusion_radius * ctx.d_c)) or not math.isfinite(ctx.aspect):
        return None
    lim = f"{int(ctx.lim_r)}, {int(ctx.lim_c)}"
    consts: dict = {}
    out = [f"def burst(buf, h, w, settle{', start, first_reference, known' if entry else ''}):",
           "    probes = pixels = n_centres = n_excl = 0",
           "    stats = {}"]
    if entry:
        out += ["    if known:"]
        out += [f"        {var[nm]} = known.get({nm!r})" for nm in names]
        out += ["    else:", "        " + " = ".join(var[nm] for nm in names) + " = None"]
    else:
        out += ["    " + " = ".join(var[nm] for nm in names) + " = None"]
    out += ["    try:"]
    for idx, spec in enumerate(plan.matrices):
        m = spec.matrix
        orow, ocol = m.offsets
        n = m.n_points
        rmin, rmax, cmin, cmax = m.extent()
        consts[f"F{idx}"] = tuple(r * width + c for r, c in zip(orow, ocol))
        consts[f"R{idx}"], consts[f"C{idx}"] = orow, ocol
        off_r, off_c = float(spec.offset[0]), float(spec.offset[1])
        zero = "; ".join(f"stats[{nm!r}] = {{'probes': 0, 'reads': 0}}" for nm in spec.markers)
        b = [f"        # matrix {idx}: {', '.join(map(repr, spec.markers))}",
             f"        if {f'start <= {idx}' if entry else 'True'}:"]
        if entry:
            b += [f"            if start == {idx} and first_reference is not None:",
                  "                rr = floor(first_reference[0] + 0.0 + 0.5)",
                  "                rc = floor(first_reference[1] + 0.0 + 0.5)"]
        if spec.anchor == "fixed":
            b += ["            else:" if entry else "            if True:",
                  f"                rr, rc = {math.floor(0.0 + off_r + 0.5)}, "
                  f"{math.floor(0.0 + off_c + 0.5)}"]
        else:
            a = var[spec.anchor]
            b += [f"            {'elif' if entry else 'if'} {a} is None:    # the anchor is missing",
                  f"                rr = None; {zero}",
                  "            else:",
                  f"                rr = floor({a}[0] + {off_r!r} + 0.5)",
                  f"                rc = floor({a}[1] + {off_c!r} + 0.5)"]
        b += ["            if True:" if spec.anchor == "fixed" else "            if rr is not None:"]
        body = []
        if n:
            body += [f"if rr + {rmin} < 0 or rr + {rmax} >= h or rc + {cmin} < 0 "
                     f"or rc + {cmax} >= w:",
                     "    return None    # a point may be read outside: a bus error"]
        body += ["base = rr * w + rc"]
        if len(spec.markers) == 1 and not spec.exclude:
            nm = spec.markers[0]
            v = var[nm]
            body += ["i = 0",
                     f"for o in F{idx}:",
                     "    if buf[base + o]:",
                     "        break",
                     "    i += 1",
                     f"if i == {n}:",
                     f"    {v} = None",
                     f"    stats[{nm!r}] = {{'probes': {n}, 'reads': {n}}}",
                     f"    probes += {n}",
                     "else:",
                     "    probes += i + 1"]
            if spec.helper:
                body += [f"    {v} = (float(rr + R{idx}[i]), float(rc + C{idx}[i]))",
                         f"    stats[{nm!r}] = {{'probes': i + 1, 'reads': i + 1}}"]
            else:
                body += [f"    y, x, px = _chords(buf, h, w, rr + R{idx}[i], rc + C{idx}[i], "
                         f"{lim})",
                         f"    {v} = (y, x)",
                         f"    stats[{nm!r}] = {{'probes': i + 1, 'reads': i + 1 + px}}",
                         "    pixels += px",
                         "    n_centres += 1"]
        else:
            # several markers, or earlier markers to exclude (3.5): as _search_general_fast
            er = f"{spec.exclusion_radius * ctx.d_r!r}, {spec.exclusion_radius * ctx.d_c!r}"
            consts[f"SPEC{idx}"] = spec
            body += ["p0, x0 = probes, pixels", "areas = []"]
            for x in spec.exclude:
                body += [f"if {var[x]} is not None:",
                         f"    areas.append((float({var[x]}[0]), float({var[x]}[1]), {er}))"]
            body += ["found = []",
                     "seg_probes = []",
                     "k = done = seg_start = 0",
                     f"while k < {n} and len(found) < {len(spec.markers)}:",
                     f"    while k < {n} and not buf[base + F{idx}[k]]:",
                     "        k += 1",
                     f"    if k == {n}:",
                     f"        done = {n}",
                     "        break",
                     f"    r, c = rr + R{idx}[k], rc + C{idx}[k]",
                     "    k += 1",
                     "    done = k",
                     "    hit = False",
                     "    for (ar, ac, er_r, er_c) in areas:",
                     "        n_excl += 1",
                     "        if ((r - ar) / er_r) ** 2 + ((c - ac) / er_c) ** 2 <= 1.0:",
                     "            hit = True",
                     "            break",
                     "    if hit:",
                     "        continue"]
            if spec.helper:
                body += ["    found.append((float(r), float(c)))"]
            else:
                body += [f"    y, x, px = _chords(buf, h, w, r, c, {lim})",
                         "    pixels += px",
                         "    n_centres += 1",
                         "    found.append((y, x))",
                         f"    areas.append((y, x, {er}))"]
            body += ["    seg_probes.append(done - seg_start)",
                     "    seg_start = done",
                     "probes += done"]
            body += _naming(spec, var, idx, ctx.aspect)
        out += b + ["                " + line for line in body]
    out += ["    except _OffPicture:",
            "        return None",
            "    if not settle({'probe': probes, 'pixel': pixels, 'centre': n_centres, "
            "'exclusion_check': n_excl}, probes + pixels):",
            "        return None",
            "    centres = {" + ", ".join(f"{nm!r}: {var[nm]}" for nm in names) + "}"]
    if entry:
        out += ["    if known:",
                "        for nm, c in known.items():",
                "            centres.setdefault(nm, c)"]
    out += ["    return FieldResult(centres, None, stats)"]
    consts.update(floor=math.floor, _chords=_chords, _assign=_assign,
                  _OffPicture=_OffPicture, FieldResult=FieldResult)
    return "\n".join(out) + "\n", consts


def _naming(spec, var: dict, idx: int, aspect: float) -> list[str]:
    """Lines naming a matrix's found centres and splitting its counts among its markers.

    As :func:`fir.search._named` (nearest expected places, ``_assign``; the
    points after the last centre go to the first marker not found, else to the
    last named) and :func:`fir.search._split_stats` (reads in proportion to each
    marker's points), written out for the matrix's markers.
    """
    markers = spec.markers
    v = [var[nm] for nm in markers]
    p = [f"p{idx}_{j}" for j in range(len(markers))]
    if len(markers) == 1:                # one marker with exclusion areas: all is its own
        return [f"{v[0]} = found[0] if found else None",
                f"stats[{markers[0]!r}] = {{'probes': probes - p0, "
                f"'reads': probes - p0 + pixels - x0}}"]
    lines = [" = ".join(v) + " = None", " = ".join(p) + " = 0",
             f"names = _assign(SPEC{idx}, found, rr, rc, {aspect!r})",
             "for pos, nm, p in zip(found, names, seg_probes):"]
    for j, nm in enumerate(markers):
        lines += [f"    {'if' if j == 0 else 'elif'} nm == {nm!r}:",
                  f"        {v[j]} = pos",
                  f"        {p[j]} = p"]
    lines += [f"if len(found) < {len(markers)}:"]
    for j in range(len(markers)):
        lines += [f"    {'if' if j == 0 else 'elif'} {v[j]} is None:",
                  f"        {p[j]} += done - seg_start"]
    lines += ["elif found:", "    last = names[-1]"]
    for j, nm in enumerate(markers):
        lines += [f"    {'if' if j == 0 else 'elif'} last == {nm!r}:",
                  f"        {p[j]} += done - seg_start"]
    lines += [f"own = {' + '.join(p)}", "reads = probes - p0 + pixels - x0", "if own:"]
    lines += [f"    stats[{nm!r}] = {{'probes': {p[j]}, 'reads': round(reads * ({p[j]} / own))}}"
              for j, nm in enumerate(markers)]
    lines += ["else:"]
    lines += [f"    stats[{nm!r}] = {{'probes': {p[j]}, "
              f"'reads': round(reads * {1.0 if j == 0 else 0.0!r})}}"
              for j, nm in enumerate(markers)]
    return lines


def compiled(plan: Plan, ctx: _Ctx, width: int) -> tuple | None:
    """The plan's bursts for fields ``width`` wide, made once per plan, or None.

    ``(whole, entry)``: ``whole(buf, h, w, settle)`` runs the plan from its
    anchors, ``entry(buf, h, w, settle, start, first_reference, known)`` takes
    :func:`fir.search.run_plan`'s other arguments too.  None when a matrix needs
    what bursts do not do (boundary checks, an arc, the centre of gravity, a
    diameter check) or a chord limit is zero.  Kept in ``ctx`` (one per plan).
    Their source: :func:`burst_source`.
    """
    try:
        return ctx.bursts[width]
    except KeyError:
        pass
    fns = []
    for entry in (False, True):
        made = _source(plan, ctx, width, entry)
        if made is None:
            break
        src, consts = made
        code = compile(src, f"<burst of plan {plan.name!r}, {width} pixels wide>", "exec")
        exec(code, consts)
        fns.append(consts["burst"])
    out = tuple(fns) if fns else None
    ctx.bursts[width] = out
    return out


def burst_source(plan: Plan, width: int, entry: bool = False) -> str | None:
    """The Python source :func:`compiled` makes for ``plan`` (to read or debug), or None."""
    from .search import _ctx
    made = _source(plan, _ctx(plan), width, entry)
    return None if made is None else made[0]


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
    # a horizontal chord's two runs are written out here and again for the third chord
    # (a call to a helper for each costs 1 % of the whole analysis, measured)
    b = r * w + c
    if lim_c <= c < w - lim_c:
        j = buf.rfind(0, b - lim_c, b)
        k = buf.find(0, b + 1, b + 1 + lim_c)
        left = lim_c if j < 0 else b - 1 - j
        right = lim_c if k < 0 else k - b - 1
    else:
        left, right = _runs(buf, b, 1, lim_c, c, w)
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
    b = mr * w + mc
    if lim_c <= mc < w - lim_c:
        j = buf.rfind(0, b - lim_c, b)
        k = buf.find(0, b + 1, b + 1 + lim_c)
        left2 = lim_c if j < 0 else b - 1 - j
        right2 = lim_c if k < 0 else k - b - 1
    else:
        left2, right2 = _runs(buf, b, 1, lim_c, mc, w)
    px = ((left + 1 if left < lim_c else lim_c) + (right + 1 if right < lim_c else lim_c)
          + (up + 1 if up < lim_r else lim_r) + (down + 1 if down < lim_r else lim_r)
          + (left2 + 1 if left2 < lim_c else lim_c) + (right2 + 1 if right2 < lim_c else lim_c))
    return r + (down - up) / 2, mc + (right2 - left2) / 2, px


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
    bursts = compiled(plan, ctx, w)
    if bursts is None:
        return None
    buf = verbs[0]()
    if buf is None:
        return None
    if start == 0 and first_reference is None and not known:
        return bursts[0](buf, h, w, verbs[1])
    return bursts[1](buf, h, w, verbs[1], start, first_reference, known)
