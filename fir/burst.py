"""A plan's chain of matrices run as compiled code on the field's bytes, charged in one go.

The verbs of a port (:mod:`fir.port`) make a Python call for every matrix
scan and every chord; on the emulated host each call also checks the clock,
the deadline and the memory.  When a port offers bursts
(:func:`fir.port.burst_verbs`), :func:`run_plan_burst` instead reads the
field's bytes (a snapshot), does exactly what :func:`fir.search.run_plan` does
-- the same points in the same order, the same chords, the same exclusion
tests, the same assignment of names -- counting every operation, and then
asks the port to settle the counts.  The port accepts only when that is what
the verbs would have charged (the memory holds still and the deadline does
not fall before the work ends); otherwise the caller runs the plan through
the verbs, from the same clock time, and nothing was charged twice.

The burst is compiled.  A plan is laid out once per field width as a few
flat arrays (:func:`compiled`): for every matrix its points as flat offsets
into the field's bytes, its anchor, its markers, its exclusion areas and
expected places.  One kernel, :func:`_plan_kernel`, compiled by numba
(``pip install 'fir-rig[fast]'``) with its machine code cached on disk, runs
any such layout on one field; :func:`fir.batch.run_batch` runs it on every
field of a stack in one call.  The kernel is the fast path and the port's
verbs (:func:`fir.search.search_matrix`) the reference: without numba, or
with ``FIR_COMPILED=0`` in the environment, every field goes through the
verbs, with the same results and charges, only slower.

What the kernel does not do falls back on the verbs: plans with boundary
checks, arcs, centres of gravity or a diameter check, a matrix of more than
two markers with expected places, and a field where a matrix point or a
chord would be read outside the picture (a bus error, whose timing the verbs
get right).  ``tests/test_burst.py`` holds the kernel to the verbs: the same
results, counts, reads, torn reads, deadline and clock, field for field.

Arithmetic.  Every number the kernel computes is what the reference computes,
operation for operation in IEEE double precision: a centre is
``row + (down - up) / 2``; an exclusion test ``t * t + u * u <= 1.0`` with
``t = (r - ar) / er_r`` (the reference's ``t ** 2``, which CPython computes
with ``pow``, is exactly ``t * t``: both are the correctly rounded square);
a share of reads is rounded half to even, as Python's ``round``.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from .plan import Plan
from .search import FieldResult, _Ctx

__all__ = ["run_plan_burst", "compiled", "compiled_available", "compile_seconds", "Layout"]

_ENABLED = os.environ.get("FIR_COMPILED", "1") != "0"
_AVAILABLE: bool | None = None

# -- the layout of a plan ------------------------------------------------------------------------

# ints per matrix in Layout.ints
_N, _PT, _ANCHOR, _FIX_R, _FIX_C, _NMK, _MK, _HELPER, _NEX, _EX, _EXPECT, _RMIN, _RMAX, \
    _CMIN, _CMAX = range(15)
_HI = 15
# floats per matrix in Layout.floats
_OFF_R, _OFF_C, _ER_R, _ER_C, _X0, _X1, _Y0, _Y1 = range(8)
_HF = 8

OPS: tuple[str, ...] = ("probe", "pixel", "centre", "exclusion_check")
"""The operations a burst counts, in the order of its count arrays."""

# status of a field
_OK, _OFF = 0, 1


class Layout:
    """A plan laid out for the kernel, for fields ``width`` pixels wide.

    Attributes
    ----------
    names : tuple of str
        Every marker of the plan (helpers included), in ``Plan.all_markers`` order.
    first_matrix : ndarray of int64, shape (markers,)
        Index of the matrix that finds each marker.
    ints, floats, points, markers, excludes : ndarray
        The kernel's description of the plan (one record a matrix and the
        flat arrays the records point into).
    lim_r, lim_c : int
        Longest vertical and horizontal chord run.
    aspect : float
        Pixels per field line of a round object.
    """

    __slots__ = ("names", "first_matrix", "ints", "floats", "points", "markers", "excludes",
                 "lim_r", "lim_c", "aspect", "width", "matrix_markers", "_work", "_args")

    def __init__(self, plan: Plan, ctx: _Ctx, width: int) -> None:
        names = ctx.all_markers
        index = {nm: j for j, nm in enumerate(names)}
        mats = plan.matrices
        ints = np.zeros(len(mats) * _HI, np.int64)
        floats = np.zeros(len(mats) * _HF, np.float64)
        flat, prow, pcol, mk, ex = [], [], [], [], []
        first = np.zeros(len(names), np.int64)
        for idx, spec in enumerate(mats):
            m = spec.matrix
            orow, ocol = m.offsets
            rmin, rmax, cmin, cmax = m.extent()
            off_r, off_c = float(spec.offset[0]), float(spec.offset[1])
            base = idx * _HI
            ints[base + _N] = m.n_points
            ints[base + _PT] = len(flat)
            ints[base + _ANCHOR] = -1 if spec.anchor == "fixed" else index[spec.anchor]
            ints[base + _FIX_R] = math.floor(0.0 + off_r + 0.5)
            ints[base + _FIX_C] = math.floor(0.0 + off_c + 0.5)
            ints[base + _NMK] = len(spec.markers)
            ints[base + _MK] = len(mk)
            ints[base + _HELPER] = bool(spec.helper)
            ints[base + _NEX] = len(spec.exclude)
            ints[base + _EX] = len(ex)
            ints[base + _EXPECT] = spec.expect is not None
            ints[base + _RMIN:base + _CMAX + 1] = (rmin, rmax, cmin, cmax)
            fb = idx * _HF
            floats[fb + _OFF_R], floats[fb + _OFF_C] = off_r, off_c
            floats[fb + _ER_R] = spec.exclusion_radius * ctx.d_r
            floats[fb + _ER_C] = spec.exclusion_radius * ctx.d_c
            if spec.expect is not None:
                (x0, x1), (y0, y1) = spec.expect
                floats[fb + _X0:fb + _Y1 + 1] = (x0, x1, y0, y1)
            flat += [r * width + c for r, c in zip(orow, ocol)]
            prow += list(orow)
            pcol += list(ocol)
            for nm in spec.markers:
                first[index[nm]] = idx
                mk.append(index[nm])
            ex += [index[x] for x in spec.exclude]
        self.names = names
        self.first_matrix = first
        self.ints, self.floats = ints, floats
        self.points = np.array([flat, prow, pcol], np.int64).reshape(3, -1)
        self.markers = np.array(mk, np.int64)
        self.excludes = np.array(ex, np.int64)
        self.lim_r, self.lim_c = int(ctx.lim_r), int(ctx.lim_c)
        self.aspect = float(ctx.aspect)
        self.width = width
        self.matrix_markers = tuple(spec.markers for spec in mats)
        for a in (ints, floats, self.points, self.markers, self.excludes, first):
            a.setflags(write=False)
        k = len(names)
        # the same description packed for one field's call (_field_kernel): the int arrays in
        # one, after their lengths; numba unboxes each array argument of a call anew
        packed = np.concatenate(([len(ints), self.points.shape[1], len(self.markers),
                                  len(self.excludes)], ints, self.points.reshape(-1),
                                 self.markers, self.excludes)).astype(np.int64)
        packed.setflags(write=False)
        # one field's output and work space, reused field after field (a burst runs to its
        # end before the next begins: nothing else holds them), as views of one float and one
        # int array; the counts and each marker's probes and reads are read back with one
        # tolist() of ``out``
        work_f = np.zeros(2 * k + _SCRATCH)
        work_i = np.zeros(4 + 2 * k + 64, np.int64)
        out = work_i[:4 + 2 * k]
        self._work = (work_f[:2 * k].reshape(k, 2), np.zeros(k, np.int8), out[4:4 + k],
                      out[4 + k:], out[:4], work_f[2 * k:], work_i[4 + 2 * k:], out)
        # the kernel's arguments that are the same on every field: the layout, the work space
        self._args = (width, self.lim_r, self.lim_c, self.aspect, packed, floats, self._work[1],
                      work_f, work_i)

    def run(self, field: np.ndarray, h: int, start: int = 0, first_reference=None,
            known: dict | None = None) -> list | None:
        """The kernel on one field: its output as one list, or None when a read would leave
        the picture.

        ``field`` is the field's bytes, 1-D uint8 of ``h`` rows of ``width``
        (non-zero = white); ``start``, ``first_reference`` and ``known`` are
        :func:`fir.search.run_plan`'s.  The list holds the field's counts of
        :data:`OPS`, then each marker's probes, then its reads (-1: no entry);
        the markers' centres and states are left in ``_work[0]`` and
        ``_work[1]`` (see :func:`_plan_kernel`) until the next run.
        """
        cen, cstate, sp, sr, counts, scratch, seg, out = self._work
        cstate.fill(0)
        if known:
            for j, nm in enumerate(self.names):
                c = known.get(nm)
                if c is not None:
                    cen[j, 0] = c[0]
                    cen[j, 1] = c[1]
                    cstate[j] = 3
        fr = first_reference
        if fr is None:
            args = (field, h, start, False, 0.0, 0.0) + self._args
        else:
            args = (field, h, start, True, float(fr[0]), float(fr[1])) + self._args
        # every argument but the field's bytes (read-only or not) and the three whole numbers
        # has one type whatever the plan: the Layout's arrays are made alike
        entry = _ENTRIES.get((field.flags.writeable, h.__class__, start.__class__,
                              self.width.__class__))
        if entry is None:
            entry = _entry(args)
        if entry(*args):
            return None
        return out.tolist()


def _kernel_can(plan: Plan, ctx: _Ctx) -> bool:
    """Whether every matrix of ``plan`` is one the kernel does."""
    if not (ctx.lim_r > 0 and ctx.lim_c > 0) or not math.isfinite(ctx.aspect):
        return False
    names = set(ctx.all_markers)
    for spec in plan.matrices:
        if (spec.centre != "chords" or spec.bounds_check or spec.matrix.is_arc
                or spec.diameter_check or any(x not in names for x in spec.exclude)
                or (spec.anchor != "fixed" and spec.anchor not in names)
                or (spec.expect is not None and len(spec.markers) > 2)
                or len(spec.markers) + len(spec.exclude) > 64):
            return False
        if not all(math.isfinite(x) for x in (*spec.offset, spec.exclusion_radius * ctx.d_r,
                                               spec.exclusion_radius * ctx.d_c)):
            return False
    return True


# -- the kernel ----------------------------------------------------------------------------------
# Written in the subset of Python numba compiles; run as plain Python it gives the same
# results (the tests use that to check the kernel itself against the verbs without numba).

def _run(buf, b, step, lim, at, size, neg):
    """White pixels from flat index ``b`` along ``-step`` (``neg``) or ``+step``, at most ``lim``.

    ``at`` is the position of ``b`` along its line and ``size`` the line's
    length.  -1 when the run would leave the line before meeting a black
    pixel or its limit (the verbs then meet a bus error).
    """
    n = 0
    while n < lim:
        if neg:
            if at - n - 1 < 0:
                return -1
            if buf[b - step * (n + 1)] == 0:
                break
        else:
            if at + n + 1 >= size:
                return -1
            if buf[b + step * (n + 1)] == 0:
                break
        n += 1
    return n


def _used(n, lim):
    return n + 1 if n < lim else lim


def _chord(buf, b, step, lim, at, size):
    """Both runs of a chord through flat index ``b`` along ``step``: ``(neg, pos)``, or
    ``(-1, -1)`` when one would leave the picture."""
    neg = _run(buf, b, step, lim, at, size, True)
    if neg < 0:
        return -1, -1
    pos = _run(buf, b, step, lim, at, size, False)
    if pos < 0:
        return -1, -1
    return neg, pos


def _chords(buf, h, w, r, c, lim_r, lim_c, out):
    """The chords of Fig. 3 from white point (r, c), as :func:`fir.centre.chord_centre`.

    Writes ``(row, col)`` into ``out[0:2]`` and returns the pixels read, or -1
    when a run would leave the picture.
    """
    left, right = _chord(buf, r * w + c, 1, lim_c, c, w)
    if left < 0:
        return -1
    mc = c + ((right - left) >> 1)
    up, down = _chord(buf, r * w + mc, w, lim_r, r, h)
    if up < 0:
        return -1
    mr = r + ((down - up) >> 1)
    left2, right2 = _chord(buf, mr * w + mc, 1, lim_c, mc, w)
    if left2 < 0:
        return -1
    out[0] = r + (down - up) / 2
    out[1] = mc + (right2 - left2) / 2
    return (_used(left, lim_c) + _used(right, lim_c) + _used(up, lim_r) + _used(down, lim_r)
            + _used(left2, lim_c) + _used(right2, lim_c))


def _sq(x):
    return x * x


def _plan_kernel(buf, h, w, ints, floats, points, markers, excludes, lim_r, lim_c, aspect,
                 start, has_first, first_r, first_c, cen, cstate, sp, sr, counts, scratch, seg):
    """Run a laid-out plan on one field's bytes ``buf`` (1-D, ``h * w``, non-zero = white).

    On entry ``cen[j]``/``cstate[j]`` hold marker ``j``'s known centre
    (``cstate`` 3) or none (0).  On return ``cstate[j]`` is 1 (not found),
    2 (found, at ``cen[j]``) or as on entry (its matrix was not run);
    ``sp[j]``/``sr[j]`` are its probes and reads (-1: no entry, its matrix
    came before ``start``); ``counts`` holds the probes, pixels, centres and
    exclusion tests of the whole field.  ``scratch`` (float64, at least 64 * 6
    + 2) and ``seg`` (int64, 64) are work space.  Returns 0, or 1 when a read
    would leave the picture (nothing is valid then).
    """
    n_mat = ints.shape[0] // 15
    probes = 0
    pixels = 0
    n_centres = 0
    n_excl = 0
    for j in range(sp.shape[0]):
        sp[j] = -1
        sr[j] = -1
    # exclusion areas of one matrix and the centres it found, at most 64 (a matrix's markers
    # plus its excluded ones; _kernel_can leaves a plan with more to the verbs)
    areas = scratch[:256].reshape(64, 4)
    found = scratch[256:384].reshape(64, 2)
    pos = scratch[384:386]
    for idx in range(start, n_mat):
        b = idx * 15
        fb = idx * 8
        n = ints[b + 0]
        pt = ints[b + 1]
        anchor = ints[b + 2]
        nmk = ints[b + 5]
        mk = ints[b + 6]
        if idx == start and has_first:
            rr = np.int64(math.floor(first_r + 0.0 + 0.5))
            rc = np.int64(math.floor(first_c + 0.0 + 0.5))
        elif anchor < 0:
            rr = ints[b + 3]
            rc = ints[b + 4]
        elif cstate[anchor] < 2:                   # the anchor is missing: not placed
            for q in range(nmk):
                sp[markers[mk + q]] = 0
                sr[markers[mk + q]] = 0
            continue
        else:
            rr = np.int64(math.floor(cen[anchor, 0] + floats[fb + 0] + 0.5))
            rc = np.int64(math.floor(cen[anchor, 1] + floats[fb + 1] + 0.5))
        if n and (rr + ints[b + 11] < 0 or rr + ints[b + 12] >= h or rc + ints[b + 13] < 0
                  or rc + ints[b + 14] >= w):
            return 1                               # a point may be read outside: a bus error
        base = rr * w + rc
        nex = ints[b + 8]
        if nmk == 1 and nex == 0:
            j = markers[mk]
            i = 0
            while i < n and buf[base + points[0, pt + i]] == 0:
                i += 1
            if i == n:
                cstate[j] = 1
                sp[j] = n
                sr[j] = n
                probes += n
                continue
            probes += i + 1
            r = rr + points[1, pt + i]
            c = rc + points[2, pt + i]
            if ints[b + 7]:
                cen[j, 0] = r
                cen[j, 1] = c
                cstate[j] = 2
                sp[j] = i + 1
                sr[j] = i + 1
                continue
            px = _chords(buf, h, w, r, c, lim_r, lim_c, pos)
            if px < 0:
                return 1
            cen[j, 0] = pos[0]
            cen[j, 1] = pos[1]
            cstate[j] = 2
            sp[j] = i + 1
            sr[j] = i + 1 + px
            pixels += px
            n_centres += 1
            continue
        # several markers, or earlier markers to exclude (3.5)
        er_r = floats[fb + 2]
        er_c = floats[fb + 3]
        p0 = probes
        x0 = pixels
        na = 0
        ex = ints[b + 9]
        for q in range(nex):
            e = excludes[ex + q]
            if cstate[e] >= 2:
                areas[na, 0] = cen[e, 0]
                areas[na, 1] = cen[e, 1]
                areas[na, 2] = er_r
                areas[na, 3] = er_c
                na += 1
        nf = 0
        k = 0
        done = 0
        seg_start = 0
        while k < n and nf < nmk:
            while k < n and buf[base + points[0, pt + k]] == 0:
                k += 1
            if k == n:
                done = n
                break
            r = rr + points[1, pt + k]
            c = rc + points[2, pt + k]
            k += 1
            done = k
            hit = False
            for a in range(na):
                n_excl += 1
                if _sq((r - areas[a, 0]) / areas[a, 2]) + _sq((c - areas[a, 1]) / areas[a, 3]) \
                        <= 1.0:
                    hit = True
                    break
            if hit:
                continue
            if ints[b + 7]:
                found[nf, 0] = r
                found[nf, 1] = c
            else:
                px = _chords(buf, h, w, r, c, lim_r, lim_c, pos)
                if px < 0:
                    return 1
                pixels += px
                n_centres += 1
                found[nf, 0] = pos[0]
                found[nf, 1] = pos[1]
                areas[na, 0] = pos[0]
                areas[na, 1] = pos[1]
                areas[na, 2] = er_r
                areas[na, 3] = er_c
                na += 1
            seg[nf] = done - seg_start
            seg_start = done
            nf += 1
        probes += done
        reads = probes - p0 + pixels - x0
        if nmk == 1:                               # one marker with exclusion areas
            j = markers[mk]
            if nf:
                cen[j, 0] = found[0, 0]
                cen[j, 1] = found[0, 1]
                cstate[j] = 2
            else:
                cstate[j] = 1
            sp[j] = probes - p0
            sr[j] = reads
            continue
        # names: found order, or for two expected places the nearer naming (fir.search._assign)
        swap = False
        if ints[b + 10] and nf == 2:
            ex0 = rr + floats[fb + 4]
            ex1 = rc + floats[fb + 5]
            ey0 = rr + floats[fb + 6]
            ey1 = rc + floats[fb + 7]
            keep = (_sq(found[0, 0] - ex0) + _sq((found[0, 1] - ex1) / aspect)
                    + (_sq(found[1, 0] - ey0) + _sq((found[1, 1] - ey1) / aspect)))
            swapped = (_sq(found[0, 0] - ey0) + _sq((found[0, 1] - ey1) / aspect)
                       + (_sq(found[1, 0] - ex0) + _sq((found[1, 1] - ex1) / aspect)))
            swap = swapped < keep
        elif ints[b + 10] and nf == 1:
            d0 = (_sq(found[0, 0] - (rr + floats[fb + 4]))
                  + _sq((found[0, 1] - (rc + floats[fb + 5])) / aspect))
            d1 = (_sq(found[0, 0] - (rr + floats[fb + 6]))
                  + _sq((found[0, 1] - (rc + floats[fb + 7])) / aspect))
            swap = d1 < d0
        # marker q of the matrix gets found slot slot_of(q); probes per marker
        own = 0
        last = -1
        for q in range(nmk):
            j = markers[mk + q]
            f = q
            if swap:
                f = 1 - q
            if f < nf:
                cen[j, 0] = found[f, 0]
                cen[j, 1] = found[f, 1]
                cstate[j] = 2
                sp[j] = seg[f]
                if f == nf - 1:
                    last = q
            else:
                cstate[j] = 1
                sp[j] = 0
        if nf < nmk:
            for q in range(nmk):                   # the tail goes to the first not found
                j = markers[mk + q]
                if cstate[j] == 1:
                    sp[j] += done - seg_start
                    break
        elif nf:
            sp[markers[mk + last]] += done - seg_start
        for q in range(nmk):
            own += sp[markers[mk + q]]
        for q in range(nmk):
            j = markers[mk + q]
            if own:
                sr[j] = np.int64(np.rint(reads * (sp[j] / own)))
            else:
                sr[j] = np.int64(np.rint(reads * (1.0 if q == 0 else 0.0)))
    counts[0] = probes
    counts[1] = pixels
    counts[2] = n_centres
    counts[3] = n_excl
    return 0


def _batch_kernel(fields, h, w, ints, floats, points, markers, excludes, lim_r, lim_c, aspect,
                  cen, cstate, sp, sr, counts, status):
    """:func:`_plan_kernel` on every field of ``fields`` (2-D, one field's bytes a row)."""
    scratch = np.empty(_SCRATCH, np.float64)
    seg = np.empty(64, np.int64)
    for f in range(fields.shape[0]):
        for j in range(cstate.shape[1]):
            cstate[f, j] = 0
        status[f] = _plan_kernel(fields[f], h, w, ints, floats, points, markers, excludes,
                                 lim_r, lim_c, aspect, 0, False, 0.0, 0.0, cen[f], cstate[f],
                                 sp[f], sr[f], counts[f], scratch, seg)
    return 0


def _field_kernel(buf, h, start, has_first, first_r, first_c, w, lim_r, lim_c, aspect, packed,
                  floats, cstate, work_f, work_i):
    """:func:`_plan_kernel` on one field, its layout and work space given in a few arrays.

    ``packed`` holds the lengths of ``ints``, of a row of ``points``, of
    ``markers`` and ``excludes``, then those arrays one after the other (see
    :class:`Layout`); ``work_f`` holds ``cen`` (k x 2) then ``scratch``,
    ``work_i`` the counts (4), ``sp`` and ``sr`` (k each) then ``seg``.  The
    views made here are what :func:`_plan_kernel` is given from Python too,
    so the same machine code runs; only fewer arrays are unboxed a call.
    """
    n_ints = packed[0]
    n_pts = packed[1]
    n_mk = packed[2]
    n_ex = packed[3]
    a = 4
    ints = packed[a:a + n_ints]
    a += n_ints
    points = packed[a:a + 3 * n_pts].reshape(3, n_pts)
    a += 3 * n_pts
    markers = packed[a:a + n_mk]
    a += n_mk
    excludes = packed[a:a + n_ex]
    k = cstate.shape[0]
    cen = work_f[:2 * k].reshape(k, 2)
    return _plan_kernel(buf, h, w, ints, floats, points, markers, excludes, lim_r, lim_c, aspect,
                        start, has_first, first_r, first_c, cen, cstate, work_i[4:4 + k],
                        work_i[4 + k:4 + 2 * k], work_i[:4], work_f[2 * k:], work_i[4 + 2 * k:])


_SCRATCH = 64 * 6 + 2


_PLAN_KERNEL = _BATCH_KERNEL = _FIELD_KERNEL = None
_COMPILE_S: float | None = None


def _kernels():
    """The compiled kernels (compiled, or loaded from numba's cache, on first use)."""
    global _COMPILE_S
    if _FIELD_KERNEL is None:
        t0 = time.perf_counter()
        # imported here: the algorithm's modules load no emulator module until they compile
        from vme_sim.jit import compile_cached, numba_module
        g = globals()
        # each kernel sees the compiled functions it calls through the module's globals

        def warm_up():
            global _PLAN_KERNEL, _BATCH_KERNEL, _FIELD_KERNEL
            _PLAN_KERNEL, _BATCH_KERNEL, _FIELD_KERNEL = g["_plan_kernel"], g["_batch_kernel"], \
                g["_field_kernel"]
            _warm_up()

        compile_cached(numba_module(), g, ("_run", "_used", "_chord", "_chords", "_sq",
                                           "_plan_kernel", "_batch_kernel", "_field_kernel"),
                       warm_up)
        _COMPILE_S = time.perf_counter() - t0
    return _PLAN_KERNEL, _BATCH_KERNEL


def _warm_up() -> None:
    """Compile (or load) both kernels for the argument types they are always given."""
    from .plan import parse_plan
    plan = parse_plan({"name": "warm-up", "marker_diameter": 2.0, "matrix": [
        {"marker": "a", "shape": "rectangle", "height": 4, "width": 4, "anchor": "fixed",
         "offset": [4, 4]}]}, "warm-up.toml")
    from .search import _ctx
    lay = Layout(plan, _ctx(plan), 16)
    bufs = np.zeros((1, 256), np.uint8)
    run_layout_batch(lay, bufs, 16, 16)
    fixed = bufs[0].copy()
    fixed.flags.writeable = False        # a stored field's snapshot: its own compiled version
    for field in (bufs[0], fixed):
        _FIELD_KERNEL(field, 16, 0, False, 0.0, 0.0, *lay._args)


_ENTRIES: dict = {}
"""The plan kernel's compiled function for each kind of call (see :func:`_entry`)."""


def _entry(args):
    """The plan kernel's machine code for the types of ``args`` (compiled or loaded if new).

    numba's dispatcher types every argument on every call (the kernel had 22:
    2.4 µs a call against 1.5 µs without, on the machine of docs/performance.md);
    its compiled function for those types (``entry_point``) takes the same
    arguments and runs the same code without that.  It is kept in
    ``_ENTRIES`` under what varies from call to call (see :meth:`Layout.run`);
    where numba offers no such function the dispatcher itself is used.
    """
    k = _FIELD_KERNEL
    k.compile(tuple(k.typeof_pyval(a) for a in args))
    ov = k.overloads.get(tuple(k.typeof_pyval(a) for a in args))
    entry = getattr(ov, "entry_point", None) or k
    field, h, start, w = args[0], args[1], args[2], args[6]
    _ENTRIES[(field.flags.writeable, h.__class__, start.__class__, w.__class__)] = entry
    return entry


def compiled_available() -> bool:
    """Whether the compiled path is in use (numba installed and ``FIR_COMPILED`` not ``0``; the
    optional fast path, ``pip install 'fir-rig[fast]'``).  numba is imported on the first call
    (:func:`vme_sim.jit.numba_module`)."""
    global _AVAILABLE
    if _AVAILABLE is None:
        from vme_sim.jit import numba_module
        _AVAILABLE = _ENABLED and numba_module() is not None
    return _AVAILABLE


def compile_seconds() -> float | None:
    """Wall time the first use of the compiled path took (compiling or loading it), or None."""
    return _COMPILE_S


def compiled(plan: Plan, ctx: _Ctx, width: int) -> Layout | None:
    """The plan laid out for the kernel for fields ``width`` wide (made once per plan), or None.

    None when the compiled path is not in use (:func:`compiled_available`) or a
    matrix needs what the kernel does not do (boundary checks, an arc, the
    centre of gravity, a diameter check, more than two markers with expected
    places) or a chord limit is zero.  Kept in ``ctx`` (one per plan).
    """
    try:
        return ctx.bursts[width]
    except KeyError:
        pass
    lay = None
    if compiled_available() and _kernel_can(plan, ctx):
        _kernels()
        lay = Layout(plan, ctx, width)
    ctx.bursts[width] = lay
    return lay


def run_layout_batch(lay: Layout, fields: np.ndarray, h: int, w: int) -> tuple:
    """Run ``lay`` on ``fields`` (uint8, shape (n, h * w)): the kernel's raw output arrays.

    Returns ``(cen, cstate, sp, sr, counts, status)`` of shapes (n, k, 2),
    (n, k), (n, k), (n, k), (n, 4), (n,) for k markers (see
    :func:`_plan_kernel`).
    """
    n, k = fields.shape[0], len(lay.names)
    cen = np.zeros((n, k, 2))
    cstate = np.zeros((n, k), np.int8)
    sp = np.zeros((n, k), np.int64)
    sr = np.zeros((n, k), np.int64)
    counts = np.zeros((n, 4), np.int64)
    status = np.zeros(n, np.int64)
    _BATCH_KERNEL(fields, h, w, lay.ints, lay.floats, lay.points, lay.markers, lay.excludes,
                  lay.lim_r, lay.lim_c, lay.aspect, cen, cstate, sp, sr, counts, status)
    return cen, cstate, sp, sr, counts, status


def run_plan_burst(port, plan: Plan, ctx: _Ctx, verbs, first_reference=None, start: int = 0,
                   known: dict | None = None) -> FieldResult | None:
    """:func:`fir.search.run_plan` as one compiled burst, or None when the verbs must do it.

    ``verbs`` is ``(snapshot, settle)`` of the port.  None when the compiled
    path is not in use, the plan is not one the kernel does, the port gives no
    snapshot, a read would leave the picture, or the port refuses to settle;
    nothing has been charged then.
    """
    h, w = port.shape
    lay = compiled(plan, ctx, w)
    if lay is None:
        return None
    buf = verbs[0]()
    if buf is None:
        return None
    o = lay.run(np.frombuffer(buf, np.uint8), h, start, first_reference, known)
    if o is None:
        return None
    probes, pixels, n_centres, n_excl = o[:4]
    if not verbs[1]({"probe": probes, "pixel": pixels, "centre": n_centres,
                     "exclusion_check": n_excl}, probes + pixels):
        return None
    k = len(lay.names)
    cen, cstate = lay._work[:2]
    return field_result(lay.names, cen.tolist(), cstate.tolist(), o[4:4 + k], o[4 + k:], known)


def field_result(names, cen, cstate, sp, sr, known=None) -> FieldResult:
    """A :class:`FieldResult` from one field's kernel output (as Python lists)."""
    if not known:               # the usual field: a marker is found (state 2) or not
        return FieldResult({nm: (c[0], c[1]) if s == 2 else None
                            for nm, s, c in zip(names, cstate, cen)}, None,
                           {nm: {"probes": p, "reads": r}
                            for nm, p, r in zip(names, sp, sr) if p >= 0})
    centres = {}
    stats = {}
    for j, nm in enumerate(names):
        s = cstate[j]
        if s == 2:
            centres[nm] = (cen[j][0], cen[j][1])
        elif s == 1:
            centres[nm] = None
        else:
            centres[nm] = known.get(nm)
        if sp[j] >= 0:
            stats[nm] = {"probes": sp[j], "reads": sr[j]}
    for nm, c in known.items():
        centres.setdefault(nm, c)
    return FieldResult(centres, None, stats)
