"""The per-field program the rig calls, and a plain-numpy entry point.

:class:`FirProgram` is what the emulated host runs once per field: it takes
the port of the field just stored and an ``info`` object (only
``info.index``, the field number, is used) and returns a JSON-able dict::

    {"strategy": "plan",
     "centres": {"trochanter": [row, col] or None, ...},   # helpers left out
     "failed": None or "bus error: ..." or "deadline" or "stale field: ...",
     "missing": ["heel", ...],                              # markers not found
     "markers": {"trochanter": {"probes": n, "reads": n}, ...}}

Centres are (row, col) floats in field lines and pixels.  ``probes`` and
``reads`` come from the port's ``counts["probe"]`` and ``reads`` when it has
them (both :class:`fir.port.ArrayPort` and the emulator's port do), measured
around each matrix; in a matrix of several markers the matrix's probes are
split at the points where each marker was found and its reads in proportion.
Helper markers appear in ``markers`` (they cost probes) but not in
``centres``.  The tracking strategy adds a ``"tracking"`` entry with its state.

A field that never arrived.  When ``info.held_field`` (the Framestore's
field counter, read by the rig at vertical sync) is older than
``info.index``, the memory still holds an old field: the program reads
nothing, reports every marker missing with ``failed = "stale field: ..."``,
and the strategy's state (the tracking position) is left as it was.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2-5.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .plan import Plan, load_plan
from .batch import BatchResult, run_batch
from .burst import OPS, Layout, compiled, compiled_available
from .port import ArrayPort
from .search import _ctx
from .strategies import PlanStrategy, SystematicStrategy, TrackingStrategy

__all__ = ["FirProgram", "ProgramBatch", "FieldBurst", "find_markers", "STRATEGIES"]

STRATEGIES: tuple[str, ...] = ("plan", "systematic", "tracking")


class FirProgram:
    """FIR as a per-field program: ``program(port, info) -> dict``.

    Parameters
    ----------
    plan : Plan, str or path
        A plan, a built-in plan name (``"gait6"``) or a TOML file.
    strategy : {"plan", "systematic", "tracking"}
    points_per_field : int, optional
        Tracking only: probes per field for the recovery search; ``None`` =
        no recovery (the program gets stuck when the first marker is lost).
    region : (row0, row1, col0, col1), optional
        Systematic only: the region scanned; default the whole picture.

    Raises
    ------
    ValueError
        For an unknown strategy, a bad plan, or an option that does not fit
        the strategy.
    """

    def __init__(self, plan: "Plan | str", strategy: str = "plan",
                 points_per_field: int | None = None, region=None) -> None:
        if strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
        if points_per_field is not None and strategy != "tracking":
            raise ValueError(f"points_per_field={points_per_field!r} applies to the tracking "
                             f"strategy only, not {strategy!r}")
        if region is not None and strategy != "systematic":
            raise ValueError(f"region={region!r} applies to the systematic strategy only, "
                             f"not {strategy!r}")
        self.plan = load_plan(plan)
        self.strategy = strategy
        if strategy == "plan":
            self._impl = PlanStrategy(self.plan)
        elif strategy == "systematic":
            self._impl = SystematicStrategy(self.plan, region)
        else:
            self._impl = TrackingStrategy(self.plan, points_per_field)
        self._reported = self.plan.markers

    def __repr__(self) -> str:
        extra = "" if self.strategy != "tracking" else f", points_per_field={self._impl.points_per_field!r}"
        return f"FirProgram(plan={self.plan.name!r}, strategy={self.strategy!r}{extra})"

    @property
    def state(self):
        """The strategy object, which holds any state kept from field to field."""
        return self._impl

    def __call__(self, port, info: Any = None) -> dict:
        index = getattr(info, "index", 0) if info is not None else 0
        held = getattr(info, "held_field", None)
        if held is not None and held < index:
            return {"strategy": self.strategy, "centres": dict.fromkeys(self._reported),
                    "failed": f"stale field: the memory holds field {held}, not {index}",
                    "missing": list(self._reported), "markers": {}}
        res, extra = self._impl(port, index)
        return self._output(res, extra)

    def _output(self, res, extra=None) -> dict:
        get = res.centres.get
        centres = {nm: None if (c := get(nm)) is None else [float(c[0]), float(c[1])]
                   for nm in self._reported}
        out = {"strategy": self.strategy, "centres": centres, "failed": res.failed,
               "missing": [nm for nm, c in centres.items() if c is None],
               "markers": res.markers}
        if extra:
            out.update(extra)
        return out

    def burst(self, shape: tuple[int, int]) -> "FieldBurst | None":
        """The program's work on one field as a burst, prepared once for fields of ``shape``.

        For a caller that runs the program on field after field through ports
        that offer ``burst`` (:meth:`vme_sim.host.HostPort.burst`): where the
        port accepts, ``FieldBurst.result()`` is what ``program(port, info)``
        returns on that port, with the same charges; where it refuses, the
        caller calls the program.  Only the ``plan`` strategy of this class has
        one (a subclass that calls the plan otherwise has none), and only while
        the compiled path is in use for the plan (:func:`fir.burst.compiled`).

        Parameters
        ----------
        shape : (int, int)
            (rows, cols) of the fields, in field lines and pixels.

        Returns
        -------
        FieldBurst or None
        """
        cls = self.__class__
        if (self.strategy != "plan" or self._impl.__class__ is not PlanStrategy
                or (cls is not FirProgram and (cls.__call__ is not FirProgram.__call__
                                               or cls._output is not FirProgram._output))):
            return None
        rows, cols = shape
        lay = compiled(self.plan, _ctx(self.plan), cols)
        return None if lay is None else FieldBurst(self, lay, rows)

    def batch(self, fields) -> "ProgramBatch | None":
        """The plan's work on every field of ``fields``, counted, in one call; or None.

        For :func:`vme_sim.replay.replay`: only the ``plan`` strategy keeps no
        state from field to field, so only it has a batch, and only while the
        compiled path is in use (:func:`fir.burst.compiled_available`) for a
        plan it does.  Field ``i`` of the batch, where ``compiled[i]``, is what
        ``program(port, info)`` returns on a port that settles the counts.

        Parameters
        ----------
        fields : array_like, shape (n, rows, cols)
            Stored fields, (row, col) in field lines and pixels; non-zero is white.

        Returns
        -------
        ProgramBatch or None
        """
        if self.strategy != "plan" or not compiled_available() \
                or compiled(self.plan, _ctx(self.plan), np.shape(fields[0])[-1]) is None:
            return None
        return ProgramBatch(self, run_batch(fields, self.plan, fallback=False))


class ProgramBatch:
    """A :class:`FirProgram`'s counted work on a stack of fields (:meth:`FirProgram.batch`).

    Attributes
    ----------
    ops : dict of str to ndarray of int64, shape (n,)
        Operations done on each field.
    pixel_reads : ndarray of int64, shape (n,)
        Pixel reads on each field.
    compiled : ndarray of bool, shape (n,)
        Where the batch did the field (elsewhere the port's verbs must).
    batch : fir.batch.BatchResult
        Everything the plan found, in arrays.
    """

    def __init__(self, program: FirProgram, batch: BatchResult) -> None:
        self._program = program
        self.batch = batch
        self.ops = batch.ops
        self.pixel_reads = batch.pixel_reads
        self.compiled = batch.compiled

    def result(self, i: int) -> dict:
        """Field ``i``'s output, as the program returns it for that field."""
        return self._program._output(self.batch.field(i))


class FieldBurst:
    """A :class:`FirProgram`'s plan on one field as one compiled burst (:meth:`FirProgram.burst`).

    ``burst(pixels)`` runs the plan's kernel on a field's bytes (1-D uint8,
    row-major, non-zero = white) and returns ``(counts, reads)``: the counts of
    :attr:`ops` (then more items, to be ignored) and the pixel reads among
    them; None when a read would leave the picture (the port's verbs then
    meet the bus error).  :meth:`result` is the program's output for the last
    field run, the dict ``program(port, info)`` returns, built straight from
    the kernel's output.
    """

    __slots__ = ("_lay", "_rows", "_names", "_k", "_reported", "_strategy", "_o")

    ops: tuple[str, ...] = OPS
    """The operations counted, in the order of the counts."""

    def __init__(self, program: FirProgram, lay: Layout, rows: int) -> None:
        self._lay = lay
        self._rows = rows
        self._names = lay.names
        self._k = len(lay.names)
        index = {nm: j for j, nm in enumerate(lay.names)}
        self._reported = tuple((nm, index[nm]) for nm in program._reported)
        self._strategy = program.strategy
        self._o: list | None = None

    def __call__(self, pixels: np.ndarray) -> tuple | None:
        o = self._o = self._lay.run(pixels, self._rows)
        return None if o is None else (o, o[0] + o[1])

    def result(self) -> dict:
        """The program's output for the field last run (as :meth:`FirProgram._output` makes it)."""
        # plain loops, not comprehensions: on Python 3.11 each comprehension is a call of its own
        o, k = self._o, self._k
        cen, cstate = self._lay._work[:2]
        cs = cstate.tolist()
        cn = cen.tolist()
        centres = {}
        missing = []
        for nm, j in self._reported:
            if cs[j] == 2:
                centres[nm] = cn[j]
            else:
                centres[nm] = None
                missing.append(nm)
        markers = {}
        for nm, p, r in zip(self._names, o[4:4 + k], o[4 + k:]):
            if p >= 0:
                markers[nm] = {"probes": p, "reads": r}
        return {"strategy": self._strategy, "centres": centres, "failed": None,
                "missing": missing, "markers": markers}


def find_markers(image: np.ndarray, plan: "Plan | str" = "gait6") -> dict:
    """Run a plan once on a plain numpy field (non-zero = white) and return the result dict.

    Parameters
    ----------
    image : ndarray, shape (rows, cols)
        One field, (row, col) in field lines and pixels.
    plan : Plan, str or path

    Returns
    -------
    dict
        As :class:`FirProgram` returns, with ``strategy = "plan"``.
    """
    return FirProgram(plan)(ArrayPort(image), None)
