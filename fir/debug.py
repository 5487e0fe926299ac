"""A monitor for the emulated rig: step FIR probe by probe, break, and look at the clock.

In the manner of a CPU emulator's monitor (py65's, MAME's debugger), a
:class:`Debugger` takes one command a line and answers in text, so that a
person, a test or a lesson can drive it alike::

    break overrun          stop where a field's analysis passes its deadline (with the
                           race deadline: its first read of an overwritten row)
    continue               run to the next breakpoint
    show clock             the emulated time against the field's deadline

How it runs.  The rig (a :class:`vme_sim.rig.Rig`, given: this module does
not import the emulator) runs one field at a time
through an :class:`fir.events.EventProgram`, so that every operation of the
field is an :class:`fir.events.Event` with its emulated time, and the monitor
walks those events: the emulator is deterministic and a field's events are
exactly what the field did, so stopping "after probe 17" shows what the
clock, the counts and the centres were then.  Only the field under the
cursor is held.  The stops, in order, are: the start of each field (before
its first operation), each of its operations, and its end (when its record
-- markers found, overrun, torn reads -- is known).

Commands (a word may be shortened to its first letter where shown)::

    step [N]               (s) the next N stops, any operation (N 1..10000000)
    step probe [N]         the N-th next probe
    step matrix            the first operation of the next matrix (or the field's end)
    step field [N]         the start of the N-th next field
    finish                 (f) to the end of this field, where its record is known
    continue               (c) run until a breakpoint, or to the end of the run
    break                  (b) list the breakpoints
    break field N          at the start of field N (0 .. fields - 1)
    break time MS          at the first stop at or after MS ms (0..86400000)
    break overrun          where a field's analysis passes its deadline
    break bus              at a bus error
    break lost             at the end of a field in which a visible marker was not found
    break wrong            at the end of a field in which a marker was found in another's place
    break probes N         at a field's N-th probe (1..1000000)
    delete [N]             (d) delete breakpoint N, or all
    show                   the stop: what was just done, and the clock
    show clock|counts|centres|field|event
    show window [R C [H]]  the field around (R, C) (field line, pixel; default the point
                           just read) as text, H lines each side (1..40, default 5)
                           and 2H pixels
    stepi [N]              (si) with --timing m68k: the next N 68000 instructions (1..100000)
                           of this field as the plan interpreter runs it, each with its
                           address and cycles, then the next instruction
    regs                   with --timing m68k: D0-D7, A0-A7, PC, SR, cycles and instructions
                           so far, and the next instruction
    help                   (h, ?) this list
    quit                   (q)

Times are emulated times in ms from the start of the run, printed to the
ns; points are (row, col) in field lines and pixels.

The 68000.  Given a ``cpu`` (the command line gives one with ``--timing m68k``:
a :class:`vme_sim.m68k.stepper.FieldStepper` of the plan compiled by
:func:`fir.cpu_plan.compile_plan`), ``stepi`` runs the field under the cursor
as the 68000 plan interpreter runs it -- the field as the Digimax stored it in
its memory, the field interrupt raised when its analysis starts -- one
instruction at a time, beside the operations the other commands step (the
interpreter finds the same centres with the same counts).  A new field starts
a new 68000 run.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2-4.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from .accuracy import is_wrong
from .events import ERROR_OPS, EventProgram, FieldEvents

__all__ = ["Debugger", "Breakpoint", "BREAK_KINDS", "DebugError", "ms"]

BREAK_KINDS: tuple[str, ...] = ("field", "time", "overrun", "bus", "lost", "wrong", "probes")
"""What a breakpoint can stop on (see the module)."""

_TIME_MAX_MS = 86_400_000
"""Latest time a breakpoint may name: a day of video, in ms (later than any run's end)."""
_WINDOW_MAX = 40
"""Largest half-height of ``show window``, in field lines (the field has 256)."""


class DebugError(ValueError):
    """A command the monitor cannot do; its message is the one line shown."""


def ms(ns: int) -> str:
    """An emulated time in ns as ms to the ns, exactly: ``20000000`` -> ``"20.000000"``."""
    sign = "-" if ns < 0 else ""
    ns = abs(int(ns))
    return f"{sign}{ns // 1_000_000}.{ns % 1_000_000:06d}"


@dataclass(frozen=True)
class Breakpoint:
    """A breakpoint: ``kind`` (one of :data:`BREAK_KINDS`) and its number, if it takes one.

    ``value`` is the field (``field``), the time in ns (``time``) or the probe
    count (``probes``); None for the others.
    """

    kind: str
    value: int | None = None

    def __str__(self) -> str:
        if self.kind == "time":
            return f"time {ms(self.value)} ms"
        return self.kind if self.value is None else f"{self.kind} {self.value}"


def _whole(word: str, what: str, low: int = 0, high: int | None = None) -> int:
    try:
        v = int(word)
    except ValueError:
        raise DebugError(f"{what} must be a whole number, got {word!r}") from None
    if v < low or (high is not None and v > high):
        rng = f">= {low}" if high is None else f"{low}..{high}"
        raise DebugError(f"{what} must be {rng}, got {v}")
    return v


class Debugger:
    """The monitor over a run of ``program`` on ``rig`` for ``fields`` fields.

    Parameters
    ----------
    rig : vme_sim.rig.Rig
        The rig (scene, camera, digitiser, cost table, overrun mode, faults).
    program : fir.program.FirProgram
        The analysis, with its plan.
    fields : int
        Fields to run (>= 1).
    write : callable, optional
        Where output lines go (default: collected in :attr:`lines`).
    cpu : optional
        A 68000 stepper for ``stepi`` and ``regs`` (see the module): ``start(image,
        field, start_ns)``, ``step()``, ``registers()``, ``next_instruction()``,
        ``cycles``, ``instructions``, ``finished``, ``fault``, ``field``.

    Examples
    --------
    >>> from vme_sim.rig import Rig
    >>> from vme_sim.scene.gait import GaitScene
    >>> from fir.program import FirProgram
    >>> d = Debugger(Rig(GaitScene()), FirProgram("gait6"), 2)
    >>> d.command("step probe")
    True
    >>> d.lines[-1]
    'field 0 #0 probe trochanter (18, 196) black  at 20.000000 ms, took 0.100000 ms'
    """

    def __init__(self, rig: Any, program: Any, fields: int,
                 write: Callable[[str], Any] | None = None, cpu: Any = None) -> None:
        if isinstance(fields, bool) or not isinstance(fields, int) or fields < 1:
            raise ValueError(f"fields must be a whole number >= 1, got {fields!r}")
        plan = getattr(program, "plan", None)
        if plan is None:
            raise TypeError(f"program must be a FIR program with a plan, got {program!r}")
        self.lines: list[str] = []
        self._write = write if write is not None else self.lines.append
        self._rig = rig
        self._plan = plan
        self._fields = fields
        self._got: list[FieldEvents] = []
        self._run = iter(rig.run(EventProgram(program, self._got.append), fields))
        self._breaks: dict[int, Breakpoint] = {}     # by number, numbers never reused
        self._next_break = 0
        self._rec = None
        self._fe: FieldEvents | None = None
        self._pos: int | str = "start"      # "start", an event index, or "end"
        self._ended = False
        self._fired: set = set()             # (breakpoint, field) of one-shot stops done
        self.failed = 0                      # commands refused
        self._cpu = cpu
        self._next_field()

    # -- walking the stops -----------------------------------------------------------
    def _next_field(self) -> bool:
        rec = next(self._run, None)
        if rec is None:
            self._ended = True
            self._pos = "end"
            return False
        fe = self._got.pop() if self._got else None
        self._got.clear()
        if fe is not None and fe.field != rec.field:   # pragma: no cover - the rig's order
            raise RuntimeError(f"events of field {fe.field} with the record of {rec.field}")
        self._rec, self._fe, self._pos = rec, fe, "start"
        return True

    @property
    def _events(self) -> tuple:
        return self._fe.events if self._fe is not None else ()

    def _advance(self) -> bool:
        """Move to the next stop; False at the end of the run."""
        if self._ended:
            return False
        pos = self._pos
        if pos == "start":
            self._pos = 0 if self._events else "end"
        elif pos == "end":
            return self._next_field()
        else:
            self._pos = pos + 1 if pos + 1 < len(self._events) else "end"
        return True

    @property
    def field(self) -> int:
        """The field under the cursor."""
        return self._rec.field

    @property
    def record(self):
        """The field's :class:`vme_sim.rig.FieldRecord` (the rig ran the field whole)."""
        return self._rec

    @property
    def event(self):
        """The operation just done (an :class:`fir.events.Event`), or None at a field's start or end."""
        return self._events[self._pos] if isinstance(self._pos, int) else None

    @property
    def now_ns(self) -> int:
        """The emulated time at the cursor."""
        rec = self._rec
        if self._pos == "start":
            return rec.analysis_start_ns
        if self._pos == "end":
            return rec.analysis_end_ns
        return self.event.end_ns

    def _done(self) -> tuple:
        """The field's operations done so far."""
        if self._pos == "start":
            return ()
        if self._pos == "end":
            return self._events
        return self._events[:self._pos + 1]

    # -- breakpoints -------------------------------------------------------------------
    def _hit(self) -> Breakpoint | None:
        rec, e, k = self._rec, self.event, self._rec.field
        for b in self._breaks.values():
            kind = b.kind
            if kind == "field":
                hit = self._pos == "start" and k == b.value
            elif kind == "time":
                hit = self.now_ns >= b.value and (b, 0) not in self._fired
                if hit:
                    self._fired.add((b, 0))
            elif kind == "overrun":
                if getattr(self._rig, "deadline", "policy") == "race":
                    # the race's limit is the first read of an overwritten row, not a time
                    over = e is not None and (e.op == "deadline" or e.torn)
                else:
                    over = self.now_ns > rec.deadline_ns or (e is not None and e.op == "deadline")
                hit = over and not rec.skipped and (b, k) not in self._fired
                if hit:
                    self._fired.add((b, k))
            elif kind == "bus":
                hit = e is not None and e.op == "bus_error"
            elif kind == "probes":
                hit = (e is not None and e.op == "probe"
                       and sum(x.op == "probe" for x in self._done()) == b.value)
            elif kind == "lost":
                hit = self._pos == "end" and bool(self._lost())
            else:   # wrong
                hit = self._pos == "end" and bool(self._wrong())
            if hit:
                return b
        return None

    def _lost(self) -> list[str]:
        res = self._rec.result or {}
        centres = res.get("centres") or {}
        return [m for m in self._plan.markers
                if self._rec.truth.get(m) is not None and centres.get(m) is None
                and not self._rec.skipped]

    def _wrong(self) -> list[str]:
        centres = (self._rec.result or {}).get("centres") or {}
        truth = {m: self._rec.truth.get(m) for m in self._plan.markers}
        return [m for m in self._plan.markers
                if centres.get(m) is not None and is_wrong(centres[m], m, truth)]

    # -- commands ------------------------------------------------------------------------
    def command(self, line: str) -> bool:
        """Do one command line; False after ``quit``.  A refused command writes one line."""
        words = line.split("#", 1)[0].split()
        if not words:
            return True
        verb, args = words[0].lower(), [w.lower() for w in words[1:]]
        try:
            if verb in ("q", "quit", "exit"):
                return False
            handler = self._VERBS.get(verb)
            if handler is None:
                raise DebugError(f"unknown command {words[0]!r} (try 'help')")
            handler(self, args)
        except DebugError as exc:
            self.failed += 1
            self._write(f"error: {exc}")
        return True

    def run(self, lines: Iterable[str], echo: bool = False) -> int:
        """Do every command of ``lines`` until ``quit``; the number refused.

        With ``echo`` each command is written first, after ``(fir) ``.
        """
        for line in lines:
            if echo:
                self._write(f"(fir) {line.rstrip()}")
            if not self.command(line):
                break
        return self.failed

    def _step(self, args: list[str]) -> None:
        what = args[0] if args and not args[0].isdigit() else None
        rest = args[1:] if what is not None else args
        if what is not None and what not in ("probe", "matrix", "field", "op"):
            raise DebugError(f"step what? probe, matrix or field (or a count), got {args[0]!r}")
        if len(rest) > 1:
            raise DebugError(f"step takes at most a count, got {' '.join(args)!r}")
        n = _whole(rest[0], "the step count", 1, 10**7) if rest else 1
        if self._ended:
            raise DebugError("the run has ended")
        if what == "matrix":
            if n != 1:
                raise DebugError("step matrix takes no count")
            e = self.event
            here = e.matrix if e is not None else None
            k = self.field
            while self._advance():
                e = self.event
                if self.field != k or self._pos == "end" or (e is not None and e.matrix != here):
                    break
        else:
            for _ in range(n):
                while self._advance():
                    if what in (None, "op"):
                        break
                    if what == "probe" and self.event is not None and self.event.op == "probe":
                        break
                    if what == "field" and self._pos == "start":
                        break
        self._show_stop()

    def _finish(self, args: list[str]) -> None:
        if args:
            raise DebugError("finish takes nothing")
        if self._ended:
            raise DebugError("the run has ended")
        if self._pos == "end":
            raise DebugError(f"field {self.field} has ended; 'step' to the next")
        while self._pos != "end":
            self._advance()
        self._show_stop()

    def _continue(self, args: list[str]) -> None:
        if args:
            raise DebugError("continue takes nothing")
        if self._ended:
            raise DebugError("the run has ended")
        while self._advance():
            b = self._hit()
            if b is not None:
                self._write(f"break {self._number(b)} ({b})")
                self._show_stop()
                return
        self._show_stop()

    def _break(self, args: list[str]) -> None:
        if not args:
            if not self._breaks:
                self._write("no breakpoints")
            for i, b in self._breaks.items():
                self._write(f"{i}: {b}")
            return
        kind = args[0]
        if kind not in BREAK_KINDS:
            raise DebugError(f"break on what? {', '.join(BREAK_KINDS)}; got {kind!r}")
        takes = kind in ("field", "time", "probes")
        if len(args) != (2 if takes else 1):
            raise DebugError(f"break {kind} takes " + ({"field": "a field number",
                                                        "time": "a time in ms",
                                                        "probes": "a probe count"}[kind]
                                                       if takes else "nothing"))
        value = None
        if kind == "field":
            value = _whole(args[1], "the field", 0, self._fields - 1)
        elif kind == "probes":
            value = _whole(args[1], "the probe count", 1, 10**6)
        elif kind == "time":
            try:
                t = float(args[1])
            except ValueError:
                raise DebugError(f"the time must be a number of ms, got {args[1]!r}") from None
            if not 0 <= t <= _TIME_MAX_MS:
                raise DebugError(f"the time must be 0..{_TIME_MAX_MS} ms, got {args[1]}")
            value = round(t * 1e6)
        b = Breakpoint(kind, value)
        if self._number(b) is None:
            self._breaks[self._next_break] = b
            self._next_break += 1
        self._write(f"breakpoint {self._number(b)}: {b}")

    def _number(self, b: Breakpoint) -> int | None:
        return next((i for i, x in self._breaks.items() if x == b), None)

    def _delete(self, args: list[str]) -> None:
        if not args:
            self._breaks.clear()
            self._write("no breakpoints")
            return
        if len(args) > 1:
            raise DebugError("delete takes one breakpoint number, or none for all")
        if not self._breaks:
            raise DebugError("there are no breakpoints")
        i = _whole(args[0], "the breakpoint number", 0)
        if i not in self._breaks:
            raise DebugError(f"no breakpoint {i} (they are {', '.join(map(str, self._breaks))})")
        b = self._breaks.pop(i)
        self._write(f"deleted {i}: {b}")

    def _help(self, args: list[str]) -> None:
        doc = __doc__.split("Commands (", 1)[1].split("::", 1)[1].split("\n\n")[1]
        for line in doc.splitlines():
            self._write(line[4:])

    def _show(self, args: list[str]) -> None:
        what = args[0] if args else None
        if what is None:
            self._show_stop()
            self._show_clock()
        elif what == "clock":
            self._show_clock()
        elif what == "counts":
            self._show_counts()
        elif what == "centres" or what == "centers":
            self._show_centres()
        elif what == "field":
            self._show_field()
        elif what == "event":
            self._show_stop()
        elif what == "window":
            self._show_window(args[1:])
        else:
            raise DebugError(f"show what? clock, counts, centres, field, event or window; "
                             f"got {what!r}")
        if what not in (None, "window") and len(args) > 1:
            raise DebugError(f"show {what} takes nothing more")

    # -- what is shown ---------------------------------------------------------------------
    def _show_stop(self) -> None:
        rec = self._rec
        k = rec.field
        if self._pos == "start":
            if rec.skipped:
                self._write(f"field {k}: skipped (the analysis before it ran late)")
                return
            self._write(f"field {k}: analysis starts at {ms(rec.analysis_start_ns)} ms, "
                        f"deadline {ms(rec.deadline_ns)} ms")
            return
        if self._pos == "end":
            end = "end of the run; " if self._ended else ""
            if rec.skipped:
                self._write(f"{end}field {k}: skipped")
                return
            res = rec.result or {}
            centres = res.get("centres") or {}
            found = sum(c is not None for c in centres.values())
            notes = []
            if rec.overrun:
                notes.append("overrun")
            if rec.torn_reads:
                notes.append(f"{rec.torn_reads} torn reads")
            if rec.error or res.get("failed"):
                notes.append(f"failed: {res.get('failed') or rec.error}")
            self._write(f"{end}field {k}: ends at {ms(rec.analysis_end_ns)} ms "
                        f"({ms(rec.time_used_ns)} ms used), {found} of {len(centres)} markers "
                        f"found" + (f"; {'; '.join(notes)}" if notes else ""))
            return
        e = self.event
        where = f" ({e.row}, {e.col})" if e.row is not None else ""
        seen = "" if e.value is None else (" white" if e.value else " black")
        torn = " torn" if e.torn else ""
        err = f": {e.error}" if e.op in ERROR_OPS and e.error else ""
        self._write(f"field {k} #{e.seq} {e.op} {e.matrix or '-'}{where}{seen}{torn}  "
                    f"at {ms(e.t_ns)} ms, took {ms(e.cost_ns)} ms{err}")

    def _show_clock(self) -> None:
        rec = self._rec
        if rec.skipped:
            self._write(f"clock: field {rec.field} was skipped, not analysed (mode skip: the "
                        f"analysis before it ran past {ms(rec.analysis_start_ns)} ms)")
            return
        now = self.now_ns
        used = now - rec.analysis_start_ns
        left = rec.deadline_ns - now
        budget = rec.deadline_ns - rec.analysis_start_ns
        field_ns = (rec.deadline_ns - rec.start_ns) // 2     # a field is written, then analysed
        width = 40
        filled = min(width, max(0, used * width // field_ns))
        if getattr(self._rig, "deadline", "policy") == "race":
            # the race's limit is the first read of an overwritten row, not a time
            lost = [e for e in self._done() if e.op == "deadline" or e.torn]
            state = (f"lost at {ms(lost[0].t_ns)} ms, a read of field row {lost[0].row}"
                     if lost else "no read of an overwritten row yet")
            from vme_sim.video import LINE_NS, row_written_ns
            row0 = row_written_ns(rec.field + 2, 0)
            self._write(f"clock {ms(now)} ms: field {rec.field}, {ms(used)} ms used since "
                        f"{ms(rec.analysis_start_ns)} ms; race deadline: field {rec.field + 2} "
                        f"overwrites row r at {ms(row0)} + r x {ms(LINE_NS)} ms; {state}")
        else:
            over = "" if left >= 0 else f"  OVER by {ms(-left)} ms"
            self._write(f"clock {ms(now)} ms: field {rec.field}, {ms(used)} ms used since "
                        f"{ms(rec.analysis_start_ns)} ms; deadline {ms(rec.deadline_ns)} ms, "
                        f"{ms(left)} ms left of {ms(budget)}{over}")
        self._write("  [" + "#" * filled + "." * (width - filled) + "] "
                    f"{100 * used // field_ns}% of the {ms(field_ns)} ms field time")

    def _show_counts(self) -> None:
        done = self._done()
        counts = Counter(e.op for e in done)
        reads = sum(e.row is not None and e.op not in ERROR_OPS for e in done)
        torn = sum(e.torn for e in done)
        probes = counts.get("probe", 0)
        budget = self._rig.costs.budget_probes()
        items = ", ".join(f"{op} {n}" for op, n in sorted(counts.items())) or "nothing yet"
        self._write(f"counts of field {self.field}: {items}")
        self._write(f"  pixels read {reads}, torn {torn}; probes {probes} of a budget of "
                    f"{budget} a field")

    def _finished_markers(self) -> set:
        """Markers whose matrix is done at the cursor (its last operation is behind it)."""
        if self._pos == "end":
            return set(self._plan.all_markers)
        if self._pos == "start":
            return set()
        last = {}
        for i, e in enumerate(self._events):
            last[e.matrix] = i
        out = set()
        done_to = -1
        for spec in self._plan.matrices:
            # a matrix is done after its last operation (its centre); one that did nothing
            # (its anchor was not found) is done when the matrix before it is
            done_to = last.get(spec.name, done_to)
            if self._pos >= done_to:
                out.update(spec.markers)
        return out

    def _show_centres(self) -> None:
        rec = self._rec
        if rec.skipped:
            self._write(f"field {rec.field} was skipped: nothing was looked for")
            return
        centres = (rec.result or {}).get("centres") or {}
        done = self._finished_markers()
        self._write(f"centres of field {rec.field} (field line, pixel), found / true:")
        for m in self._plan.markers:
            t = rec.truth.get(m)
            true = "hidden" if t is None else f"({t[0]:.2f}, {t[1]:.2f})"
            if m not in done:
                got = "not yet"
            elif centres.get(m) is None:
                got = "not found"
            else:
                c = centres[m]
                got = f"({c[0]:.2f}, {c[1]:.2f})"
            self._write(f"  {m:<12} {got:<20} {true}")

    def _show_field(self) -> None:
        rec = self._rec
        self._write(f"field {rec.field} of {self._fields}: parity {rec.parity}, memory "
                    f"{rec.memory}, written from {ms(rec.start_ns)} ms; "
                    f"{len(self._events)} operations"
                    + (f", at {self._pos}" if isinstance(self._pos, int) else
                       f", at its {self._pos}"))

    def _show_window(self, args: list[str]) -> None:
        if len(args) not in (0, 2, 3):
            raise DebugError("show window takes R C [H]: a field line, a pixel, and the lines "
                             "each side")
        rows, cols = self._rig.render(self.field).shape
        e = self.event
        if args:
            r = _whole(args[0], "the row", 0, rows - 1)
            c = _whole(args[1], "the column", 0, cols - 1)
        elif e is not None and e.row is not None:
            r, c = e.row, e.col
        else:
            raise DebugError("show window needs R C here (no point was just read)")
        h = _whole(args[2], "the half-height", 1, _WINDOW_MAX) if len(args) == 3 else 5
        w = 2 * h
        image = self._rig.render(self.field)
        probed = {}
        for x in self._done():
            if x.row is not None and x.op not in ERROR_OPS:
                probed[(x.row, x.col)] = "probe" if x.op == "probe" else "pixel"
        r0, r1 = max(0, r - h), min(rows - 1, r + h)
        c0, c1 = max(0, c - w), min(cols - 1, c + w)
        self._write(f"field {self.field}, lines {r0}..{r1}, pixels {c0}..{c1} "
                    f"('#' white, '.' black, 'o'/'@' a probe read black/white, "
                    f"'+' a chord's pixel read, '*' ({r}, {c})):")
        for rr in range(r0, r1 + 1):
            chars = []
            for cc in range(c0, c1 + 1):
                white = bool(image[rr, cc])
                kind = probed.get((rr, cc))
                if (rr, cc) == (r, c):
                    ch = "*"
                elif kind == "probe":
                    ch = "@" if white else "o"
                elif kind == "pixel":
                    ch = "+"
                else:
                    ch = "#" if white else "."
                chars.append(ch)
            self._write(f"  {rr:4d} " + "".join(chars))
        self._write("  (the field as the Digimax stored it; a read in mode late may have seen "
                    "the next)" if self._rig.overrun == "late" else
                    "  (the field as the Digimax stored it)")

    # -- the 68000 ---------------------------------------------------------------------
    def _cpu_here(self):
        cpu = self._cpu
        if cpu is None:
            raise DebugError("stepi and regs need the 68000: run the monitor with --timing m68k")
        if self._ended:
            raise DebugError("the run has ended")
        rec = self._rec
        if rec.skipped:
            raise DebugError(f"field {rec.field} was skipped: the 68000 did not analyse it")
        if cpu.field != rec.field:
            cpu.start(self._rig.render(rec.field), rec.field, rec.analysis_start_ns)
            self._write(f"68000: field {rec.field}, the field interrupt at "
                        f"{ms(rec.analysis_start_ns)} ms enters the plan interpreter")
        return cpu

    def _next_line(self, cpu) -> str:
        if cpu.fault is not None:
            return f"68000: ended by a bus error at {cpu.fault:#08x}"
        if cpu.finished:
            return (f"68000: the handler has returned (RTE) after {cpu.total_cycles} cycles, "
                    f"{cpu.instructions} instructions")
        addr, text = cpu.next_instruction()
        return f"next {addr:06x}  {text}"

    def _stepi(self, args: list[str]) -> None:
        if len(args) > 1:
            raise DebugError(f"stepi takes at most a count, got {' '.join(args)!r}")
        n = _whole(args[0], "the instruction count", 1, 100_000) if args else 1
        cpu = self._cpu_here()
        shown = 0
        for _ in range(n):
            got = cpu.step()
            if got is None:
                break
            shown += 1
            if n <= 20:
                addr, text, cyc = got
                self._write(f"  {addr:06x}  {text:<36} {cyc:>4} cycles")
        if n > 20:
            self._write(f"  {shown} instructions")
        self._write(self._next_line(cpu))

    def _regs(self, args: list[str]) -> None:
        if args:
            raise DebugError("regs takes nothing")
        cpu = self._cpu_here()
        r = cpu.registers()
        self._write("  " + " ".join(f"D{i} {r[f'D{i}']:08x}" for i in range(8)))
        self._write("  " + " ".join(f"A{i} {r[f'A{i}']:08x}" for i in range(8)))
        sr = r["SR"]
        flags = "".join(ch if sr & bit else "-" for ch, bit in
                        (("X", 16), ("N", 8), ("Z", 4), ("V", 2), ("C", 1)))
        self._write(f"  PC {r['PC']:06x}  SR {sr:04x} (S{(sr >> 13) & 1} I{(sr >> 8) & 7} "
                    f"{flags})  {cpu.total_cycles} cycles, {cpu.instructions} instructions "
                    f"since the interrupt")
        self._write(self._next_line(cpu))

    _VERBS = {"si": _stepi, "stepi": _stepi, "regs": _regs, "s": _step, "step": _step, "n": _step, "next": _step, "f": _finish, "finish": _finish, "c": _continue,
              "continue": _continue, "cont": _continue, "b": _break, "break": _break,
              "d": _delete, "delete": _delete, "show": _show, "h": _help, "help": _help,
              "?": _help}
