"""A FIR plan compiled for the 68000 plan interpreter, and the program that runs it.

:func:`compile_plan` turns a :class:`fir.plan.Plan` into the binary table of
:mod:`vme_sim.m68k.interp` (matrices, their points as byte offsets, anchors,
the exclusion areas as tables of half-widths, the chain); :class:`CpuPlanProgram`
is the per-field program for ``fir-rig run --timing m68k-plan``: it hands the
table to the port (:meth:`vme_sim.m68k.interp.PlanHostPort.run_plan`), which
runs the whole field as 68000 code, and turns what the 68000 wrote into RAM
into the result :class:`fir.program.FirProgram` returns.

Exactness.  Everything the 68000 decides is made equal to FIR's own arithmetic
when the table is made, not approximated:

* a matrix's reference point is ``floor(centre + offset + 0.5)`` (:mod:`fir.search`);
  centres are whole half lines and half pixels, so the 68000 computes
  ``(2 * centre + q) >> 1`` with ``q = floor(2 * offset + 1)``, and the compiler
  checks that this equals FIR's float arithmetic for every centre from -1024 to
  2048 (ValueError otherwise);
* an exclusion area holds a point when ``((r - ar) / rr) ** 2 + ((c - ac) / rc) ** 2
  <= 1``; for whole half-line and half-pixel distances that test is monotonic in
  each distance, so the compiler evaluates it, in the same float arithmetic, into
  the largest ``|2 dcol|`` inside for each ``|2 drow|``, and the 68000 compares
  with the table.

What it cannot run, refused with ValueError naming the matrix: arcs, bounds
checks, centres of gravity and diameter checks (as ``--timing m68k``, which has
no routine for them), and an anchor or an excluded marker from a matrix of
several markers named by ``expect`` (the 68000 names them in the order found).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2, 3.5, 3.6 and Fig. 3, 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .plan import Plan, load_plan
from .program import FirProgram
from .search import FieldResult, _ctx, _named, _ref, _split_stats, failure_reason

__all__ = ["CompiledPlan", "compile_plan", "exclusion_widths", "reference_code",
           "CpuPlanProgram"]

_ANCHOR_RANGE = range(-2048, 4097)
"""2 * centre, half lines or half pixels, over which a reference code is checked."""


@dataclass(frozen=True, eq=False)
class CompiledPlan:
    """A plan and its interpreter table.

    Attributes
    ----------
    plan : Plan
    table : bytes
        To be loaded at :data:`vme_sim.m68k.interp.TABLE`.
    slots : tuple of str
        The marker of each slot (``plan.all_markers``).
    """

    plan: Plan
    table: bytes
    slots: tuple


def reference_code(offset: float, what: str = "offset") -> int:
    """``q`` with ``(a + q) >> 1 == floor(a / 2 + offset + 0.5)`` for every ``a`` checked.

    ``a`` is twice an anchor's centre (whole half lines or half pixels), from -2048 to
    4096.  ValueError if no such whole ``q`` fits a 68000 word.
    """
    q = math.floor(2 * offset + 1)
    a = np.arange(_ANCHOR_RANGE.start, _ANCHOR_RANGE.stop)
    want = np.floor(a / 2 + offset + 0.5).astype(np.int64)
    if not -32768 <= q <= 32767 or not np.array_equal((a + q) >> 1, want):
        raise ValueError(f"{what} {offset!r} cannot be placed exactly in whole half pixels")
    return int(q)


def exclusion_widths(radius_rows: float, radius_cols: float) -> tuple[int, ...]:
    """FIR's exclusion test as a table: the largest ``|2 dc|`` inside at each ``|2 dr|``.

    ``dr``, ``dc`` are a point's distances from an area's centre (field lines, pixels;
    whole halves).  Entry ``k`` is the largest whole ``e`` with ``((k / 2) / radius_rows)
    ** 2 + ((e / 2) / radius_cols) ** 2 <= 1.0`` in float arithmetic, as
    :func:`fir.search.search_matrix` tests; the table ends at the last ``k`` with one.
    """
    if not (radius_rows > 0 and radius_cols > 0):
        raise ValueError(f"radii must be > 0, got {radius_rows!r} and {radius_cols!r}")
    out = []
    k = 0
    while True:
        t = ((k / 2) / radius_rows) ** 2
        if t + 0.0 > 1.0:
            break
        e = int(2 * radius_cols) + 2
        while e >= 0 and t + ((e / 2) / radius_cols) ** 2 > 1.0:
            e -= 1
        if e < 0:
            break
        out.append(e)
        k += 1
    return tuple(out)


def compile_plan(plan: "Plan | str") -> CompiledPlan:
    """The interpreter's table for ``plan`` (a Plan, a built-in name or a TOML file).

    Raises
    ------
    ValueError
        For a matrix the interpreter cannot run (see the module), naming it.
    """
    from vme_sim.m68k.interp import TableMatrix, build_table

    plan = load_plan(plan)
    ctx = _ctx(plan)
    slots = plan.all_markers
    index = {nm: i for i, nm in enumerate(slots)}
    named_later = set()          # markers whose names the 68000 cannot give (several, expect)
    mats = []
    for spec in plan.matrices:
        m = spec.matrix
        why = ("checks bounds" if spec.bounds_check else "is an arc" if m.is_arc
               else "uses the centre of gravity" if spec.centre != "chords"
               else "checks diameters" if spec.diameter_check else None)
        if why:
            raise ValueError(f"matrix {spec.name!r} of plan {plan.name!r} {why}, which the "
                             f"68000 plan interpreter does not do")
        for nm in ((spec.anchor,) if spec.anchor != "fixed" else ()) + tuple(spec.exclude):
            if nm in named_later:
                raise ValueError(f"matrix {spec.name!r} of plan {plan.name!r} depends on "
                                 f"{nm!r}, found in a matrix of several markers named by "
                                 f"'expect'; the 68000 plan interpreter names them in the "
                                 f"order found")
        if len(spec.markers) > 1 and spec.expect is not None:
            named_later.update(spec.markers)
        if spec.anchor == "fixed":
            anchor, (qr, qc) = -1, _ref((0.0, 0.0), spec.offset)
        else:
            anchor = index[spec.anchor]
            qr = reference_code(spec.offset[0], f"matrix {spec.name!r}: offset row")
            qc = reference_code(spec.offset[1], f"matrix {spec.name!r}: offset col")
        needs_areas = len(spec.markers) > 1 or bool(spec.exclude)
        widths = ()
        if needs_areas:
            widths = exclusion_widths(spec.exclusion_radius * ctx.d_r,
                                      spec.exclusion_radius * ctx.d_c)
        mats.append(TableMatrix(anchor, int(qr), int(qc), tuple(int(v) for v in m.rows),
                                tuple(int(v) for v in m.cols), len(spec.markers),
                                index[spec.markers[0]], bool(spec.helper), widths,
                                tuple(index[x] for x in spec.exclude)))
    try:
        table = build_table(mats, ctx.lim_r, ctx.lim_c, len(slots))
    except ValueError as exc:
        raise ValueError(f"plan {plan.name!r}: {exc}") from None
    return CompiledPlan(plan, table, slots)


class CpuPlanProgram(FirProgram):
    """FIR's plan run whole by the 68000 plan interpreter: ``program(port, info) -> dict``.

    A :class:`fir.program.FirProgram` of the ``plan`` strategy whose fields are
    analysed by 68000 code: ``port`` must be a
    :class:`vme_sim.m68k.interp.PlanHostPort` (a rig made with
    :class:`vme_sim.m68k.interp.CpuPlanTiming`).  The result is the dict the
    plan strategy returns, built from the centres, outcomes and counts the 68000
    wrote.  A stale field (``info.held_field`` older than ``info.index``) is not
    analysed, as by FirProgram.

    Parameters
    ----------
    plan : Plan, str or path

    Raises
    ------
    ValueError
        For a plan the interpreter cannot run (:func:`compile_plan`).
    """

    def __init__(self, plan: "Plan | str") -> None:
        super().__init__(plan, "plan")
        self.compiled = compile_plan(self.plan)
        self._ctx = _ctx(self.plan)

    def __repr__(self) -> str:
        return f"CpuPlanProgram(plan={self.plan.name!r})"

    def batch(self, fields):
        """None: every field is run by the 68000, never as a batch."""
        return None

    def __call__(self, port, info=None) -> dict:
        index = getattr(info, "index", 0) if info is not None else 0
        held = getattr(info, "held_field", None)
        if held is not None and held < index:
            return super().__call__(port, info)  # the stale field: nothing is read
        run_plan = getattr(port, "run_plan", None)
        if run_plan is None:
            raise TypeError(f"CpuPlanProgram runs on the 68000 plan interpreter's port "
                            f"(--timing m68k-plan), not on {type(port).__name__}")
        run = run_plan(self.compiled.table)
        failed = None
        if run.fault is not None:
            failed = failure_reason(_BusFailure(port.bus_error_text(run.fault)))
        elif not run.finished:
            failed = failure_reason(TimeoutError("deadline"))
        return self._output(self.result(run, failed))

    def result(self, run, failed: str | None) -> FieldResult:
        """The :class:`fir.search.FieldResult` of an interpreter's run (see :func:`run_plan`)."""
        plan, ctx = self.plan, self._ctx
        res = FieldResult(failed=failed)
        centres = res.centres
        stats = res.markers
        slots = run.slots
        for nm in plan.all_markers:
            centres[nm] = None
        p_prev = x_prev = 0
        first = 0
        for idx, spec in enumerate(plan.matrices):
            status, nfound, p_end, x_end, seg = run.matrices[idx]
            base = first
            first += len(spec.markers)
            if status == 2:
                for nm in spec.markers:
                    stats[nm] = {"probes": 0, "reads": 0}
                continue
            stopped = status == 0
            if stopped:
                if failed is None or idx != run.current:
                    break
                p_end, x_end = run.counts["probe"], run.counts["pixel"]
                nfound = 0
                while nfound < len(spec.markers) and slots[base + nfound][0]:
                    nfound += 1
            found = [(slots[base + j][1] / 2, slots[base + j][2] / 2) for j in range(nfound)]
            ends = list(seg[:nfound])
            if stopped and len(ends) < nfound:
                ends += [p_end - p_prev] * (nfound - len(ends))
            segs = [b - a for a, b in zip([0] + ends[:-1], ends)]
            total_p = p_end - p_prev
            total_r = total_p + (x_end - x_prev)
            if spec.anchor == "fixed":
                ref = _ref((0.0, 0.0), spec.offset)
            else:
                ref = _ref(centres[spec.anchor], spec.offset)
            named, probes = _named(spec, ctx, found, segs, total_p - (ends[-1] if ends else 0),
                                   ref[0], ref[1])
            if stopped:
                centres.update({nm: c for nm, c in named.items() if c is not None})
                stats[spec.markers[0]] = {"probes": total_p, "reads": total_r}
                for nm in spec.markers[1:]:
                    stats[nm] = {"probes": 0, "reads": 0}
                return res
            centres.update(named)
            _split_stats(stats, probes, total_p, total_r)
            p_prev, x_prev = p_end, x_end
        return res


class _BusFailure(IndexError):
    """A bus error of the 68000, for :func:`fir.search.failure_reason`."""
