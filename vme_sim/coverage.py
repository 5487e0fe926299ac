"""The camera's per-pixel coverage, compiled: the fast path of :func:`vme_sim.camera._render`.

:func:`vme_sim.camera._render` computes, for every object and every pixel of
its box, the part of each straight piece of the exposure during which the
pixel lies inside the moving ellipse, and sums the pieces weighted by their
length and the object's brightness.  Its reference is numpy: a few large
float32 arrays, one per step, of shape (objects, pieces, rows, pixels) padded
to the largest box.  :func:`coverage` here does the same arithmetic in one
compiled loop (numba), each object over its own box only, a row of pixels at
a time (one piece after the other along the row, so the compiler can do
several pixels in one vector instruction): every operation on every pixel is
the reference's, in the same precision and the same order (float64 for
positions and the pieces' start and direction, float32 from the pixel's
offset on; IEEE arithmetic, no ``fastmath``, so no operation is fused or
reordered, and a vector lane rounds as a scalar would).

:func:`digitise_coverage` goes one step further for the rig: it merges the
boxes that overlap as the camera merges its patches and writes the Digimax's
stored values straight into the field, the same bytes as digitising the
camera's patches, without making them.

The reference sums the pieces with ``np.matmul`` on float32 arrays, which is
BLAS's business: on this project's machines it adds the products one after
another, each rounded (``(w0*c0 + w1*c1) + w2*c2``) when there are at most
three pieces, and in some other order from four on.  So this kernel is used
for one to three pieces (the default camera has two; a strobe flash one)
and the reference for more, and for sync jitter.  Where a BLAS fuses or
reorders even three products (another machine), the two paths differ by an
ulp of float32 in a level, as numpy's own results already differ between
machines; the committed traces allow that (``traces/README.md``).  The test
``tests/test_coverage.py`` holds this kernel to the reference bit for bit
where the machine's BLAS sums in order, and within 1e-6 everywhere.

Without numba, or with ``VME_COMPILED=0`` in the environment, the camera
uses the reference alone.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74, section 5 (blur at high speeds).
"""

from __future__ import annotations

import math
import os

import numpy as np

from .framestore import field_image
from .jit import compile_cached, numba_module
from .video import FIELD_COLS, FIELD_ROWS

__all__ = ["coverage", "coverage_available", "digitise_coverage", "merge_boxes", "prepare",
           "MAX_PIECES"]

_ENABLED = os.environ.get("VME_COMPILED", "1") != "0"

MAX_PIECES: int = 3
"""Most pieces the kernel sums: the reference's BLAS adds up to three products in order."""

_EPS_D2 = 1e-18
"""Squared displacement below which a piece counts as standing still (as the reference)."""


def coverage_available() -> bool:
    """Whether the compiled coverage is in use (numba installed and ``VME_COMPILED`` not ``0``;
    the optional fast path, ``pip install 'fir-rig[fast]'``)."""
    return _ENABLED and numba_module() is not None


def _boxes(rows, cols, vis, ext_r, ext_c, parity, jmax, box):
    """Each object's box of field rows and pixels, ``box[j] = (r0, c0, r1, c1)``, clipped.

    The sampled centres (instants x objects, frame lines and pixels) where the
    object is visible, grown by its half extents; as the reference computes it.
    """
    m, n = rows.shape
    for j in range(n):
        rmin = math.inf
        rmax = -math.inf
        cmin = math.inf
        cmax = -math.inf
        for i in range(m):
            if vis[i, j]:
                r = rows[i, j]
                c = cols[i, j]
                if r < rmin:
                    rmin = r
                if r > rmax:
                    rmax = r
                if c < cmin:
                    cmin = c
                if c > cmax:
                    cmax = c
        r0 = math.ceil((rmin - ext_r[j] - parity) * 0.5)
        r1 = math.floor((rmax + ext_r[j] - parity) * 0.5) + 1
        c0 = math.ceil(cmin - ext_c[j] - jmax)
        c1 = math.floor(cmax + ext_c[j] + jmax) + 1
        box[j, 0] = r0 if r0 > 0 else 0
        box[j, 1] = c0 if c0 > 0 else 0
        box[j, 2] = r1 if r1 < FIELD_ROWS else FIELD_ROWS
        box[j, 3] = c1 if c1 < FIELD_COLS else FIELD_COLS


def _constants(rows, cols, vis, i0, i1, w, bright, l00, l11, l10, tilted, k):
    """Each piece's constants of each object, ``k`` (6, n, s): the start ``u0``, ``v0``
    (float64) and, as float32, the direction over the length ``eu``, ``ev``, the inverse
    squared length ``inv`` and the weight ``wt`` (the piece's length times the object's
    brightness, 0 where the object is hidden at either end)."""
    n = rows.shape[1]
    s = i0.shape[0]
    for j in range(n):
        p00 = l00[j]
        p11 = l11[j]
        p10 = l10[j]
        for q in range(s):
            ra = rows[i0[q], j]
            ca = cols[i0[q], j]
            dr = rows[i1[q], j] - ra
            dc = cols[i1[q], j] - ca
            du = p00 * dr
            dv = p11 * dc
            k[0, j, q] = p00 * ra
            if tilted:
                k[1, j, q] = p11 * ca + p10 * ra
                dv = dv + p10 * dr
            else:
                k[1, j, q] = p11 * ca
            dd = du * du + dv * dv
            if dd < _EPS_D2:
                du = 1e-9
                dv = 0.0
                dd = 1e-18
            inv = 1.0 / dd
            k[2, j, q] = np.float32(du * inv)
            k[3, j, q] = np.float32(dv * inv)
            k[4, j, q] = np.float32(inv)
            piece = w[q] * bright[j]
            if not (vis[i0[q], j] and vis[i1[q], j]):
                piece = piece * 0.0
            k[5, j, q] = np.float32(piece)


def _cover_row(k, j, s, p00, p11, p10, tilted, r, parity, c0, nc, bufs, acc):
    """Object ``j``'s coverage (float32) at field row ``r``, pixels ``c0 .. c0+nc-1``, into
    ``acc[:nc]``: the pieces summed in order, ``(w0*d0 + w1*d1) + w2*d2``.

    For each pixel and piece the arithmetic of the numpy reference: the pixel in the unit
    circle's units (float64), its offset from the piece's start as float32, then
    ``perp`` and ``along`` the piece, the chord ``sqrt(inv - perp^2)`` and the covered
    part of the piece, clipped, in float32.  What does not depend on the pixel is
    computed once for the row, and an upright ellipse's offsets across the row once for
    all its rows (the same operations on the same values).  ``bufs`` is
    :func:`_row_buffers`.
    """
    xs, V, key = bufs
    y = r * 2.0 + parity                       # the frame row, a whole number
    u = p00 * y
    zero = np.float32(0.0)
    one = np.float32(1.0)
    if tilted:
        p10y = p10 * y
        for q in range(s):
            v0 = k[1, j, q]
            for c in range(nc):
                V[q, c] = np.float32((p11 * xs[c0 + c] + p10y) - v0)
        key[0] = -1
    elif not (key[0] == j and key[1] == c0 and key[2] == nc):
        for q in range(s):
            v0 = k[1, j, q]
            for c in range(nc):
                V[q, c] = np.float32(p11 * xs[c0 + c] - v0)
        key[0] = j
        key[1] = c0
        key[2] = nc
    for q in range(s):
        U = np.float32(u - k[0, j, q])
        eu = np.float32(k[2, j, q])
        ev = np.float32(k[3, j, q])
        inv = np.float32(k[4, j, q])
        wt = np.float32(k[5, j, q])
        Uev = U * ev
        Ueu = U * eu
        Vq = V[q]
        for c in range(nc):
            Vc = Vq[c]
            perp = Uev - Vc * eu
            along = Ueu + Vc * ev
            h = inv - perp * perp
            h = h if h >= zero else zero
            h = np.sqrt(h)
            hi = along + h
            lo = along - h
            hi = hi if hi <= one else one
            lo = lo if lo >= zero else zero
            d = hi - lo
            d = d if d >= zero else zero
            if q == 0:
                acc[c] = wt * d
            else:
                acc[c] = acc[c] + wt * d


def _row_buffers():
    """The pixels' columns as float64 (whole numbers), the pixels' offsets from each piece's
    start with what they belong to, and a row of coverage."""
    return ((np.arange(FIELD_COLS + 1).astype(np.float64),
             np.empty((MAX_PIECES, FIELD_COLS + 1), np.float32), np.full(3, -1, np.int64)),
            np.empty(FIELD_COLS + 1, np.float32))


def _unpack(rows, cols, vis, ii, par, parity):
    """The pieces, the objects' parameters and boxes out of :func:`_coverage`'s arguments."""
    n = rows.shape[1]
    s = ii.shape[0] // 2
    i0 = ii[:s]
    i1 = ii[s:]
    box = np.empty((n, 4), np.int64)
    _boxes(rows, cols, vis, par[s + 4 * n:s + 5 * n], par[s + 5 * n:s + 6 * n], parity, 0.0,
           box)
    return n, s, i0, i1, box


def _coverage(rows, cols, vis, ii, par, tilted, parity):
    """Boxes ``(n, 4)`` and coverage ``(n, H, W)`` (``(0, 0, 0)`` when every box is empty).

    ``ii`` holds ``i0`` then ``i1``; ``par`` holds ``w`` (s), then ``bright``, ``l00``,
    ``l11``, ``l10``, ``ext_r`` and ``ext_c`` (n each): one type of each argument, so
    one compiled version serves every scene.  Object ``j``'s coverage is in
    ``cov[j, :h, :w]`` over its own box, 0 elsewhere.
    """
    n, s, i0, i1, box = _unpack(rows, cols, vis, ii, par, parity)
    H = 0
    W = 0
    for j in range(n):
        if j == 0 or box[j, 2] - box[j, 0] > H:
            H = box[j, 2] - box[j, 0]
        if j == 0 or box[j, 3] - box[j, 1] > W:
            W = box[j, 3] - box[j, 1]
    if H <= 0 or W <= 0:
        return box, np.zeros((0, 0, 0), np.float32)
    k = np.empty((6, n, s))
    _constants(rows, cols, vis, i0, i1, par[:s], par[s:s + n], par[s + n:s + 2 * n],
               par[s + 2 * n:s + 3 * n], par[s + 3 * n:s + 4 * n], tilted, k)
    bufs, acc = _row_buffers()
    out = np.zeros((n, H, W), np.float32)
    for j in range(n):
        nc = box[j, 3] - box[j, 1]
        for r in range(box[j, 2] - box[j, 0]):
            _cover_row(k, j, s, par[s + n + j], par[s + 2 * n + j], par[s + 3 * n + j], tilted,
                       box[j, 0] + r, parity, box[j, 1], nc, bufs, acc)
            for c in range(nc):
                out[j, r, c] = acc[c]
    return box, out


def _store_row(acc, nc, bg32, least, lut, out, r, c0):
    """Stored values of the levels ``acc[:nc] + bg32`` (float32) into ``out[r, c0:c0+nc]``.

    ``lut[adc(level)]`` (the ADC's arithmetic in float64, as :func:`vme_sim.digimax.adc`),
    or, for a two-level table whose least white level (float32) is ``least``, the
    comparison ``level >= least`` the Digimax makes instead (the same values).
    """
    if least == least:                         # a two-level table
        for c in range(nc):
            out[r, c0 + c] = 255 if acc[c] + bg32 >= least else 0
    else:
        for c in range(nc):
            x = np.float64(acc[c] + bg32) * 255.0 + 0.5
            x = x if x <= 255.0 else 255.0
            x = x if x >= 0.0 else 0.0
            out[r, c0 + c] = lut[int(x)]


def _merge(box, gbox, gmem, gcnt):
    """Merge the non-empty boxes ``box`` (n, 4) that overlap until all are disjoint.

    Boxes ``(r0, c0, r1, c1)`` (ends exclusive) are taken in order; the first pair that
    overlaps becomes one box holding the members of both (the first's, then the
    second's), and the search starts again.  Writes the groups' boxes into ``gbox``,
    their members in order into ``gmem`` and their counts into ``gcnt``; returns the
    number of groups.  The camera's patches and the stored fields both come from it
    (compiled in the kernels, plain Python in the numpy reference).
    """
    n = box.shape[0]
    g = 0
    for j in range(n):
        if box[j, 2] > box[j, 0] and box[j, 3] > box[j, 1]:
            for e in range(4):
                gbox[g, e] = box[j, e]
            gmem[g, 0] = j
            gcnt[g] = 1
            g += 1
    i = 0
    while i < g:
        merged = False
        for j in range(i + 1, g):
            if (gbox[i, 0] < gbox[j, 2] and gbox[j, 0] < gbox[i, 2]
                    and gbox[i, 1] < gbox[j, 3] and gbox[j, 1] < gbox[i, 3]):
                gbox[i, 0] = min(gbox[i, 0], gbox[j, 0])
                gbox[i, 1] = min(gbox[i, 1], gbox[j, 1])
                gbox[i, 2] = max(gbox[i, 2], gbox[j, 2])
                gbox[i, 3] = max(gbox[i, 3], gbox[j, 3])
                for e in range(gcnt[j]):
                    gmem[i, gcnt[i] + e] = gmem[j, e]
                gcnt[i] += gcnt[j]
                for x in range(j, g - 1):          # delete group j
                    for e in range(4):
                        gbox[x, e] = gbox[x + 1, e]
                    for e in range(gcnt[x + 1]):
                        gmem[x, e] = gmem[x + 1, e]
                    gcnt[x] = gcnt[x + 1]
                g -= 1
                merged = True
                break
        if merged:
            i = 0
        else:
            i += 1
    return g


def _digitised(rows, cols, vis, ii, par, tilted, parity, bg32, least, lut, out):
    """Write the stored values of the objects' patches into the field ``out``, in place.

    The arguments up to ``parity`` are :func:`_coverage`'s.  Each object's coverage
    plus the background ``bg32`` (float32) is converted as the Digimax converts the
    camera's patches (:func:`_store_row`): objects whose boxes overlap are merged by
    :func:`_merge`, as the camera merges its patches (a pixel's level the float32 sum
    of its members' coverage in the merged order, then the background).  ``out``
    already holds the background's stored value elsewhere.  Returns the number of
    patches written.
    """
    n, s, i0, i1, box = _unpack(rows, cols, vis, ii, par, parity)
    gbox = np.empty((n, 4), np.int64)
    gmem = np.empty((n, n), np.int64)
    gcnt = np.zeros(n, np.int64)
    g = _merge(box, gbox, gmem, gcnt)
    if g == 0:
        return 0
    k = np.empty((6, n, s))
    _constants(rows, cols, vis, i0, i1, par[:s], par[s:s + n], par[s + n:s + 2 * n],
               par[s + 2 * n:s + 3 * n], par[s + 3 * n:s + 4 * n], tilted, k)
    bufs, acc = _row_buffers()
    lev = np.empty(FIELD_COLS + 1, np.float32)
    for x in range(g):
        a0 = gbox[x, 0]
        b0 = gbox[x, 1]
        nc = gbox[x, 3] - b0
        for r in range(a0, gbox[x, 2]):
            if gcnt[x] == 1:
                j = gmem[x, 0]
                _cover_row(k, j, s, par[s + n + j], par[s + 2 * n + j], par[s + 3 * n + j],
                           tilted, r, parity, b0, nc, bufs, acc)
                _store_row(acc, nc, bg32, least, lut, out, r, b0)
                continue
            for c in range(nc):
                lev[c] = np.float32(0.0)
            for e in range(gcnt[x]):
                j = gmem[x, e]
                if box[j, 0] <= r < box[j, 2]:
                    mc = box[j, 3] - box[j, 1]
                    _cover_row(k, j, s, par[s + n + j], par[s + 2 * n + j],
                               par[s + 3 * n + j], tilted, r, parity, box[j, 1], mc, bufs,
                               acc)
                    off = box[j, 1] - b0
                    for c in range(mc):
                        lev[off + c] = lev[off + c] + acc[c]
            _store_row(lev, nc, bg32, least, lut, out, r, b0)
    return g


_KERNEL = None
_DIGITISED = None


def _kernel():
    """The compiled kernel (compiled, or loaded from numba's cache, on first use)."""
    global _KERNEL
    if _KERNEL is None:
        # the kernel sees the compiled functions it calls through the module's globals
        compile_cached(numba_module(), globals(),
                       ("_boxes", "_constants", "_cover_row", "_row_buffers", "_unpack", "_coverage",
                        "_merge", "_store_row", "_digitised"), _warm_up)
        _KERNEL = globals()["_coverage"]
    return _KERNEL


def _warm_up() -> None:
    """Compile (or load) the kernel for the argument types it is always given."""
    rows = np.array([[10.0], [12.0], [14.0]])
    args = (rows, rows + 5.0, np.ones((3, 1), bool), np.array([0, 1, 1, 2], np.intp),
            np.array([0.5, 0.5, 3.0, 0.1, 0.15, 0.0, 5.0, 7.0]), False, 0)
    _coverage(*args)
    lut = np.zeros(256, np.uint8)
    lut.setflags(write=False)
    for least in (np.float32(0.5), np.float32(np.nan)):
        _digitised(*args, np.float32(0.0), least, lut, field_image())
    box = np.zeros((1, 4), np.int64)
    _merge(box, box.copy(), box.copy(), np.zeros(1, np.int64))


def prepare() -> None:
    """Compile the kernel, or load it from numba's cache, now rather than at the first field.

    :meth:`vme_sim.rig.Rig.run` calls it before its first field, so that the load (a
    fraction of a second in a new process) happens before any output is opened and a
    signal cannot land inside it.
    """
    if coverage_available():
        _kernel()


def coverage(rows: np.ndarray, cols: np.ndarray, vis: np.ndarray, i0: np.ndarray,
             i1: np.ndarray, w: np.ndarray, bright: np.ndarray, l00: np.ndarray,
             l11: np.ndarray, l10: np.ndarray | None, ext_r, ext_c,
             parity: int) -> tuple[list, list, list, list, np.ndarray | None]:
    """Boxes and coverage of objects over the pieces of an exposure, as the reference's.

    Parameters
    ----------
    rows, cols : ndarray of float64, shape (m, n)
        Centres of the n objects at the m sampled instants, frame lines and pixels.
    vis : ndarray of bool, shape (m, n)
        Where each object is visible.
    i0, i1 : ndarray of intp, shape (s,)
        Piece ``q`` runs from instant ``i0[q]`` to ``i1[q]`` (1 <= s <= :data:`MAX_PIECES`).
    w : ndarray of float64, shape (s,)
        Each piece's length in units of full coverage.
    bright : ndarray of float64, shape (n,)
        Each object's brightness.
    l00, l11, l10 : ndarray of float64, shape (n,)
        The ellipses' maps to the unit circle (``l10`` None when none is tilted).
    ext_r, ext_c : sequence of float, length n
        Half extents (frame lines, pixels).
    parity : int
        The field's parity.

    Returns
    -------
    fr0, fc0, fr1, fc1 : list of int
        Each object's box (field rows and pixels, ends exclusive), clipped to the field.
    cov : ndarray of float32, shape (n, H, W), or None
        Object ``j``'s coverage over its box in ``cov[j, :fr1-fr0, :fc1-fc0]``, 0
        elsewhere; None when every box is empty.
    """
    box, cov = _kernel()(*_arguments(rows, cols, vis, i0, i1, w, bright, l00, l11, l10, ext_r,
                                     ext_c, parity))
    fr0, fc0, fr1, fc1 = box.T.tolist()
    return fr0, fc0, fr1, fc1, cov if cov.shape[0] else None


def digitise_coverage(rows: np.ndarray, cols: np.ndarray, vis: np.ndarray, i0: np.ndarray,
                      i1: np.ndarray, w: np.ndarray, bright: np.ndarray, l00: np.ndarray,
                      l11: np.ndarray, l10: np.ndarray | None, ext_r, ext_c, parity: int,
                      background: float, lut: np.ndarray, least, out: np.ndarray) -> int:
    """Write the stored values of the objects' patches into a field, straight from the coverage.

    The same bytes as the Digimax's conversion (``lut[adc(level)]``) of the patches
    that :func:`vme_sim.camera._render` makes from :func:`coverage` with the same
    arguments: each object's level its coverage plus ``background`` in float32,
    overlapping boxes merged in the same order and summed in the same order.

    Parameters
    ----------
    rows, cols, vis, i0, i1, w, bright, l00, l11, l10, ext_r, ext_c, parity
        As for :func:`coverage`.
    background : float
        The background level (added in float32, as the camera adds it to its patches).
    lut : ndarray of uint8, shape (256,), read-only
        The Digimax's table.
    least : float32 or NaN
        For a two-level table (0 below a grey level, 255 from it), the least float32
        level that reaches 255 (:func:`vme_sim.digimax.white_from`): the levels are then
        compared with it, as the Digimax does; NaN for any other table.
    out : ndarray of uint8, shape (FIELD_ROWS, FIELD_COLS), C order
        The field, holding the background's stored value outside the patches; written in place.

    Returns
    -------
    int
        Patches written (disjoint boxes after the merge).
    """
    return _digitised_kernel()(*_arguments(rows, cols, vis, i0, i1, w, bright, l00, l11, l10,
                                           ext_r, ext_c, parity),
                               np.float32(background), np.float32(least), lut, out)


def merge_boxes(fr0: list, fc0: list, fr1: list, fc1: list) -> list:
    """The objects' boxes merged until disjoint, as the kernels merge them (:func:`_merge`).

    Parameters
    ----------
    fr0, fc0, fr1, fc1 : list of int
        Each object's box (field rows and pixels, ends exclusive); empty ones are left out.

    Returns
    -------
    list of (r0, c0, r1, c1, members)
        The disjoint boxes in the kernels' order, ``members`` the objects' indices in
        the order their coverage is summed.
    """
    n = len(fr0)
    box = np.array([fr0, fc0, fr1, fc1], np.int64).T.copy()
    gbox = np.empty((n, 4), np.int64)
    gmem = np.empty((n, n), np.int64)
    gcnt = np.zeros(n, np.int64)
    g = _merge(box, gbox, gmem, gcnt)        # compiled once the kernels are, else plain
    counts = gcnt[:g].tolist()
    return [(r0, c0, r1, c1, gmem[x, :counts[x]].tolist())
            for x, (r0, c0, r1, c1) in enumerate(gbox[:g].tolist())]


def _digitised_kernel():
    """The compiled :func:`_digitised` (compiled with the coverage kernel)."""
    global _DIGITISED
    if _DIGITISED is None:
        _kernel()
        _DIGITISED = globals()["_digitised"]
    return _DIGITISED


_LAST_SHAPES: tuple = (None,) * 6
"""The last ``(l00, l10, ext_r, ext_c, packed, l11)`` of read-only shapes: the camera passes the
same (cached, read-only) ones field after field while the objects' shapes do not change."""
_LAST_PIECES: tuple = (None, None, None)
"""The last ``(i0, i1, ii)`` of read-only pieces (a continuous exposure's are cached)."""


def _arguments(rows, cols, vis, i0, i1, w, bright, l00, l11, l10, ext_r, ext_c, parity) -> tuple:
    """The kernels' arguments, one type each (see :func:`_coverage`)."""
    global _LAST_SHAPES, _LAST_PIECES
    last = _LAST_SHAPES
    if (l00 is last[0] and l10 is last[1] and ext_r is last[2] and ext_c is last[3]
            and l11 is last[5]):
        packed = last[4]
    else:
        packed = np.concatenate((l00, l11, l00 if l10 is None else l10, ext_r, ext_c))
        if not (l00.flags.writeable or l11.flags.writeable
                or (l10 is not None and l10.flags.writeable)) and ext_r.__class__ is tuple \
                and ext_c.__class__ is tuple:
            _LAST_SHAPES = (l00, l10, ext_r, ext_c, packed, l11)
    lp = _LAST_PIECES
    if i0 is lp[0] and i1 is lp[1]:
        ii = lp[2]
    else:
        ii = np.concatenate((i0, i1)).astype(np.intp, copy=False)
        if not (i0.flags.writeable or i1.flags.writeable):
            _LAST_PIECES = (i0, i1, ii)
    return (_fresh(rows, _F8), _fresh(cols, _F8), _fresh(vis, _BOOL), ii,
            np.concatenate((w, bright, packed)), l10 is not None, parity)


_F8 = np.dtype(np.float64)
_BOOL = np.dtype(bool)


def _fresh(a, dtype) -> np.ndarray:
    """A fresh, writable C-ordered copy of ``a`` in ``dtype`` (a read-only or strided array
    would be another type for the kernels to compile)."""
    if a.__class__ is np.ndarray and a.dtype == dtype:
        return a.copy()
    return np.array(a, dtype, order="C")
