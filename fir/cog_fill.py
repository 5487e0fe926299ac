"""The centre of gravity's seed fill as compiled code: the fast path of :func:`fir.centre.cog_centre`.

:func:`fir.centre.cog_centre` reads a growing box around the first white point P through the
port and keeps, after every read, the object: the white pixels read so far that are
8-connected to P.  The reference keeps the white pixels and the object as Python sets of
(row, col) pairs and fills pixel by pixel in the interpreter, a few hundred microseconds a
centre.  Here the same object is kept in a small array of pixel states around P (unread or
black, white, the object's) with its count of pixels on every line and in every column and its
sums of rows and columns, and :func:`_grow` -- compiled by numba (``pip install
'fir-rig[fast]'``), its machine code cached on disk -- marks one read's white pixels and extends
the object over them.

Only the fill is compiled: every read and every charge is still made by
:func:`fir.centre.cog_centre` itself, through the port, with the same arrays in the same order,
so the charges, the deadline, a bus error and its partial charge are those of the reference.
What the fill computes does not depend on the order its pixels are taken in: after each read
the object is P's 8-connected component of the white pixels read so far (a new pixel joins
only through one that touches the object), which is what both paths keep.  The sums are whole
numbers in both, so the centre (their quotient) is the same float.  ``tests/test_centre.py``
holds the two paths equal with hypothesis: the same centre and extent, the same reads in the
same order, the same charges, the same IndexError.

Without numba, or with ``FIR_COMPILED=0`` in the environment (the switch of FIR's compiled
search, :mod:`fir.burst`), :func:`kernel` gives None and the reference runs.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["kernel", "new_state"]

_ENABLED = os.environ.get("FIR_COMPILED", "1") != "0"
_KERNEL = None
_TRIED = False


def _grow(state, rcnt, ccnt, acc, stack, rows, cols, got, orow, ocol, seed_r, seed_c):
    """Mark the white pixels of one read in ``state`` and extend the object over them.

    ``state[r - orow, c - ocol]`` of pixel (r, c) is 0 (not read, or black), 1 (white, not
    in the object) or 2 (the object's); ``rows``, ``cols`` and ``got`` are the read and its
    answers.  With ``seed_r >= 0`` (the first read) the object starts from the pixel at
    index (seed_r, seed_c) if it is white; otherwise from the read's white pixels that
    touch the object.  Each pixel that joins adds one to ``rcnt`` of its line and ``ccnt``
    of its column, its row and column to ``acc[0]`` and ``acc[1]`` and one to ``acc[2]``.
    The state has a border of pixels never read around every box the rule can reach, so a
    neighbour is always inside it.
    """
    n = rows.shape[0]
    for i in range(n):
        if got[i]:
            state[rows[i] - orow, cols[i] - ocol] = 1
    top = 0
    if seed_r >= 0:
        if state[seed_r, seed_c] == 1:
            state[seed_r, seed_c] = 2
            stack[0] = seed_r
            stack[1] = seed_c
            top = 2
    else:
        for i in range(n):
            if not got[i]:
                continue
            a = rows[i] - orow
            b = cols[i] - ocol
            if state[a, b] != 1:
                continue
            touches = False
            for da in range(-1, 2):
                for db in range(-1, 2):
                    if state[a + da, b + db] == 2:
                        touches = True
            if touches:
                state[a, b] = 2
                stack[top] = a
                stack[top + 1] = b
                top += 2
    # every pixel on the stack is the object's; count it once, when it is taken off
    while top > 0:
        top -= 2
        a = stack[top]
        b = stack[top + 1]
        rcnt[a] += 1
        ccnt[b] += 1
        acc[0] += a + orow
        acc[1] += b + ocol
        acc[2] += 1
        for da in range(-1, 2):
            for db in range(-1, 2):
                if state[a + da, b + db] == 1:
                    state[a + da, b + db] = 2
                    stack[top] = a + da
                    stack[top + 1] = b + db
                    top += 2


def new_state(max_r: int, max_c: int) -> tuple:
    """Empty fill state for a box of at most ``max_r`` lines by ``max_c`` pixels around P.

    Returns ``(state, rcnt, ccnt, acc, stack, orow_off, ocol_off)``: the state covers
    ``P +- max_r`` lines and ``P +- max_c`` pixels, so a box that holds P and is at most
    that large has unread pixels all round it; ``orow_off``/``ocol_off`` are P's index in it.
    """
    h, w = 2 * max_r + 1, 2 * max_c + 1
    return (np.zeros((h, w), np.int8), np.zeros(h, np.int64), np.zeros(w, np.int64),
            np.zeros(3, np.int64), np.empty(2 * h * w, np.int64), max_r, max_c)


def _warm_up() -> None:
    """Compile (or load) :func:`_grow` for the argument types it is always given."""
    state, rcnt, ccnt, acc, stack, orow, ocol = new_state(3, 3)
    rr, cc = np.mgrid[2:5, 2:5]
    rows, cols = rr.ravel(), cc.ravel()
    got = np.ones(rows.shape, bool)
    _KERNEL(state, rcnt, ccnt, acc, stack, rows, cols, got, 0, 0, 3, 3)
    line = np.arange(2, 5)
    _KERNEL(state, rcnt, ccnt, acc, stack, line, np.full(3, 5), got[:3], 0, 0, -1, -1)


def kernel():
    """The compiled fill (compiled, or loaded from numba's cache, on first use), or None.

    None without numba or with ``FIR_COMPILED=0``: :func:`fir.centre.cog_centre` then runs
    its reference.
    """
    global _TRIED
    if not _TRIED:
        _TRIED = True
        if not _ENABLED:
            return None
        # imported here: the algorithm's modules load no emulator module until they compile
        from vme_sim.jit import compile_cached, numba_module
        numba = numba_module()
        if numba is None:                # pragma: no cover - depends on the installation
            return None
        g = globals()

        def warm_up():
            global _KERNEL
            _KERNEL = g["_grow"]
            _warm_up()

        compile_cached(numba, g, ("_grow",), warm_up)
    return _KERNEL
