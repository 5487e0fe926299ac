"""``fir-rig run``: run the emulated rig on a scene with an analysis program.

Without options it films the built-in scene of six moving markers and runs
the built-in systematic grid scan.  ``--plan`` runs FIR with a search plan
(on the synthetic gait scene, or on ``--trace``), and the summary gains the
accuracy of every marker against the scene's true centres.

The command is built from small pieces so that later options (a plan, a
trace, a strategy) can replace the scene or the program without touching
the rest: :func:`add_run_arguments` adds the shared options,
:func:`build_scene` and :func:`build_program` make what is filmed and what
analyses it, :func:`build_camera` and :func:`build_digimax` the hardware,
:func:`summarise` runs it and returns the summary as a dict, and :func:`execute`
prints it.  :func:`add_arguments` adds every option of the command; ``fir-rig
sweep`` builds its points from a parser made by it.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from vme_sim.camera import Camera, FrameTransfer, Interline, Shutter, Strobe
from vme_sim.digimax import Digimax, load_lut
from vme_sim.faults import FAULT_KINDS
from vme_sim.files import check_writable
from vme_sim.host import DEADLINE_MODES, OVERRUN_MODES
from vme_sim.programs import GridProgram
from vme_sim.rig import Rig, RunSummary
from vme_sim.scene.builtin import MovingMarkers
from vme_sim.scene.gait import GaitParams, GaitScene
from vme_sim.video import FIELDS_PER_S

from ..accuracy import MarkerAccuracy
from ..events import EventProgram
from ..program import FirProgram
from ..recovery import RecoveryMeter, summarise_recovery
from ..reproduce.faults import in_step
from .centres import add_centres_argument, check_centres, write_centres_file
from .fault_options import add_fault_arguments, build_faults
from .cost import add_cpu_arguments
from .eventfile import EventWriter
from .fir_options import add_plan_arguments, build_fir_program, load_trace_scene
from .common import (FLAG_RANGES, UsageError, add_cost_option, cost_table, print_json, progress,
                     range_text, ranged, saving, short)

__all__ = ["register", "add_arguments", "add_run_arguments", "add_rig_arguments",
           "add_scene_arguments", "build_rig", "fields_to_run", "build_scene", "build_program",
           "build_camera", "build_digimax", "parse_exposure", "marker_diameter", "MarkerDiameter",
           "fields_for", "summarise", "execute", "command"]


def register(subparsers: Any) -> None:
    """Add the ``run`` command."""
    p = subparsers.add_parser(
        "run", help="run the emulated rig on a scene and print what it cost and found",
        description="Run the emulated 1991 rig (camera, Digimax-7, Framestore-7, 68000) field "
                    "by field and print what the analysis cost. Without --plan: the built-in "
                    "scene of six moving markers and the built-in systematic grid scan. With "
                    "--plan: FIR with that search plan, on --trace or on the synthetic gait "
                    "scene, and the accuracy of every marker against the true centres.")
    add_arguments(p)
    p.set_defaults(func=command)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Every option of ``run``: the shared ones, the scene's, and the plan's.

    ``fir-rig sweep`` builds each point from a parser made by this function, so an
    option added here can be swept without changing the sweep.
    """
    add_run_arguments(p)
    add_scene_arguments(p)


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    """What is filmed and what analyses it: ``--trace``, the marker size and the plan's options."""
    p.add_argument("--trace", default=None, metavar="FILE",
                   help="film a trace (.npz from 'fir-rig gait' or 'fir-rig import'); "
                        "--seconds defaults to its length")
    p.add_argument("--marker-diameter", type=marker_diameter, default=None, metavar="D",
                   help="marker diameter on the synthetic gait scene (needs --plan, not "
                        "--trace): H/N, a fraction of the picture height with 5 <= N <= 100, "
                        f"or metres {_DIAMETER_M[0]:g}..{_DIAMETER_M[1]:g} "
                        "(default H/25, the paper's)")
    add_plan_arguments(p)


_DIAMETER_M = (0.005, 0.25)
_DIAMETER_PER_HEIGHT = (5, 100)


@dataclass(frozen=True)
class MarkerDiameter:
    """A marker diameter as given: metres, or ``H/per_height`` of the picture height."""

    metres: float | None = None
    per_height: float | None = None

    def resolve_m(self, picture_height_m: float) -> float:
        """The diameter in metres on a picture ``picture_height_m`` tall."""
        return self.metres if self.metres is not None else picture_height_m / self.per_height

    def __str__(self) -> str:
        return f"H/{self.per_height:g}" if self.metres is None else f"{self.metres:g}"


def marker_diameter(text: str) -> MarkerDiameter:
    """argparse type of ``--marker-diameter``: ``H/N`` (5 <= N <= 100) or metres."""
    t = text.strip()
    lo, hi = _DIAMETER_PER_HEIGHT if t[:2].upper() == "H/" else _DIAMETER_M
    try:
        v = float(t[2:] if t[:2].upper() == "H/" else t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not H/N or a number of metres") from None
    if not lo <= v <= hi:
        what = "N of H/N" if t[:2].upper() == "H/" else "metres"
        raise argparse.ArgumentTypeError(f"{text!r}: {what} must be in {lo:g}..{hi:g}")
    return MarkerDiameter(per_height=v) if t[:2].upper() == "H/" else MarkerDiameter(metres=v)


@lru_cache(maxsize=1)
def _gait_picture_height_m() -> float:
    """The synthetic gait scene's picture height (its framing does not depend on the seed)."""
    return GaitScene(seed=0).picture_height_m


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The options every run shares: the rig's, then the log, events, JSON and recovery."""
    add_rig_arguments(p)
    p.add_argument("--log", metavar="FILE", default=None,
                   help="write a JSON-lines log of every field (written whole or not at all)")
    add_centres_argument(p)
    p.add_argument("--events", metavar="FILE", default=None,
                   help="write a JSON-lines trace of every charged operation: field, emulated "
                        "time, operation, matrix, point, value, cost, torn (docs/events.md; "
                        "written whole or not at all; slower: every point is read on its own)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--recovery", action="store_true",
                   help="with faults and --plan: run the same rig without the faults in step "
                        "and report, for each fault, the fields the strategy took to be right "
                        "again (twice the run time)")


TIMINGS: tuple[str, ...] = ("cost-table", "m68k", "m68k-plan")
"""What ``--timing`` may name."""


def add_rig_arguments(p: argparse.ArgumentParser) -> None:
    """The rig's options (duration, seed, costs, overrun, deadline, video chain, faults, timing)."""
    p.add_argument("--seconds", type=ranged("--seconds"), default=None, metavar="S",
                   help=f"video time to run, {range_text('--seconds')} (50 fields a second); "
                        f"required without --trace")
    p.add_argument("--seed", type=ranged("--seed"), default=0, metavar="N",
                   help=f"seed of the scene and of the camera's jitter and noise, "
                        f"{range_text('--seed')} (default 0)")
    add_cost_option(p)
    p.add_argument("--overrun", choices=OVERRUN_MODES, default="abandon",
                   help="when an analysis needs more than 20 ms: abandon it at the deadline "
                        "(default), finish late reading torn memory, or finish late and skip "
                        "the next field")
    p.add_argument("--deadline", choices=DEADLINE_MODES, default="policy",
                   help="where a field's analysis time ends: at the start of the next field of "
                        "its memory (policy, default), or at the first read of a row that field "
                        "has already overwritten (race: 1.664 ms later for the picture's first "
                        "row, later for rows below it)")
    p.add_argument("--lut", metavar="FILE", default=None,
                   help="load the Digimax lookup table: 256 whole numbers 0..255 (or a .npy)")
    p.add_argument("--threshold", type=ranged("--threshold"), default=None, metavar="N",
                   help=f"grey level {range_text('--threshold')} at and above which a pixel is "
                        f"white (default 128)")
    p.add_argument("--exposure", default="interline", metavar="KIND",
                   help=EXPOSURE_HELP)
    p.add_argument("--jitter", type=ranged("--jitter"), default=0.0, metavar="PX",
                   help=f"sync jitter: standard deviation of a per-line offset, "
                        f"{range_text('--jitter')} (default 0; the paper estimates about 1)")
    add_fault_arguments(p)
    p.add_argument("--timing", choices=TIMINGS, default="cost-table",
                   help="what an operation of the analysis costs: the cost table (default), "
                        "the cycles of FIR's routines run as 68000 code on an emulated MC68000 "
                        "(m68k), or the whole field run by the 68000 plan interpreter, entered "
                        "by the field interrupt (m68k-plan; needs --plan) (both need pip "
                        "install 'fir-rig[m68k]'; scans, chord runs, centres and exclusion "
                        "tests only)")
    add_cpu_arguments(p)


EXPOSURE_HELP = (f"interline (40 ms, the paper's camera), frame-transfer (20 ms), shutter:MS "
                 f"({range_text('shutter')}), or strobe:HZ[:frame-transfer] "
                 f"({range_text('strobe')}) (default interline)")


def fields_for(seconds: float) -> int:
    """Fields in ``seconds`` of video: ``round(seconds * 50)``, at least 1."""
    return max(1, round(seconds * FIELDS_PER_S))


def parse_exposure(text: str):
    """The exposure model named by ``--exposure``; ValueError with a clear message if bad."""
    t = text.strip().lower()
    if t == "interline":
        return Interline()
    if t in ("frame-transfer", "frametransfer", "ft"):
        return FrameTransfer()
    kind, _, rest = t.partition(":")
    if kind == "shutter":
        try:
            ms = float(rest)
        except ValueError:
            raise ValueError(f"--exposure {short(text)}: shutter needs a time in ms, e.g. shutter:2") from None
        if not FLAG_RANGES["shutter"].contains(ms):
            raise ValueError(f"--exposure {short(text)}: shutter time outside its range "
                             f"{range_text('shutter')}")
        return Shutter(round(ms * 1e6))
    if kind == "strobe":
        hz_text, _, sensor_text = rest.partition(":")
        try:
            hz = float(hz_text)
        except ValueError:
            raise ValueError(f"--exposure {short(text)}: strobe needs a rate in Hz, e.g. strobe:25") from None
        if not FLAG_RANGES["strobe"].contains(hz):
            raise ValueError(f"--exposure {short(text)}: strobe rate outside its range "
                             f"{range_text('strobe')}")
        if sensor_text in ("", "interline"):
            sensor = Interline()
        elif sensor_text in ("frame-transfer", "ft"):
            sensor = FrameTransfer()
        else:
            raise ValueError(f"--exposure {text!r}: unknown sensor {sensor_text!r} "
                             f"(interline or frame-transfer)")
        try:
            return Strobe(hz, sensor=sensor)
        except ValueError as exc:
            raise ValueError(f"--exposure {text!r}: {exc}") from None
    raise ValueError(f"--exposure {text!r}: expected interline, frame-transfer, shutter:MS or "
                     f"strobe:HZ[:frame-transfer]")


def build_scene(args: argparse.Namespace):
    """What the camera films: ``--trace``, else the gait scene for a plan, else six markers."""
    diameter = getattr(args, "marker_diameter", None)
    if getattr(args, "trace", None) is not None:
        if diameter is not None:
            raise UsageError("--marker-diameter applies to the synthetic gait scene, not to "
                             "--trace (the trace holds its markers' sizes)")
        return load_trace_scene(args.trace)
    if getattr(args, "plan", None) is not None:
        if diameter is None:
            return GaitScene(seed=args.seed)
        params = GaitParams(marker_diameter_m=diameter.resolve_m(_gait_picture_height_m()))
        return GaitScene(params, seed=args.seed)
    if diameter is not None:
        raise UsageError("--marker-diameter needs --plan (it sizes the gait scene's markers)")
    return MovingMarkers(seed=args.seed)


def build_program(args: argparse.Namespace, scene: Any):
    """What analyses each field: FIR with ``--plan``, else the built-in systematic grid scan.

    With ``--timing m68k-plan``, FIR's plan compiled for the 68000 plan interpreter
    (:class:`fir.cpu_plan.CpuPlanProgram`).
    """
    program = build_fir_program(args) if hasattr(args, "plan") else None
    plan_timing = getattr(args, "timing", "cost-table") == "m68k-plan"
    if program is not None:
        missing = [m for m in program.plan.markers if m not in scene.marker_names]
        if missing:
            raise UsageError(f"--plan {args.plan}: the scene has no marker {', '.join(missing)} "
                             f"(it has {', '.join(scene.marker_names)})")
        if plan_timing:
            if program.strategy != "plan":
                raise UsageError(f"--timing m68k-plan runs the plan strategy, not --strategy "
                                 f"{program.strategy}")
            from ..cpu_plan import CpuPlanProgram
            try:
                return CpuPlanProgram(program.plan)
            except ValueError as exc:
                raise UsageError(f"--timing m68k-plan: {exc}; use --timing m68k or "
                                 f"cost-table") from None
        return program
    if plan_timing:
        raise UsageError("--timing m68k-plan needs --plan (the 68000 runs a FIR plan)")
    diameter = getattr(scene, "diameter", None)
    return GridProgram() if diameter is None else GridProgram(diameter=diameter)


def build_camera(args: argparse.Namespace, scene: Any = None) -> Camera:
    """The camera from ``--exposure`` and ``--jitter``, with the noise a trace recorded."""
    try:
        exposure = parse_exposure(args.exposure)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    noise = float(getattr(scene, "noise_sigma", 0.0) or 0.0)
    return Camera(exposure=exposure, jitter_px=args.jitter, noise=noise)


def build_digimax(args: argparse.Namespace) -> Digimax:
    """The digitiser from ``--lut`` or ``--threshold``."""
    if args.lut is not None and args.threshold is not None:
        raise UsageError("give either --lut or --threshold, not both")
    if args.lut is not None:
        try:
            return Digimax(lut=load_lut(args.lut))
        except ValueError as exc:
            raise UsageError(f"--lut: {exc}") from None
    try:
        return Digimax() if args.threshold is None else Digimax(threshold=args.threshold)
    except ValueError as exc:
        raise UsageError(f"--threshold: {exc}") from None


def summarise(args: argparse.Namespace, scene: Any, program: Any, *,
              show_progress: bool = False) -> dict[str, Any]:
    """Run ``program`` on ``scene`` with the rig the options describe; the summary as a dict.

    The dict is what ``run --json`` prints: the rig's :class:`RunSummary` keys, the run's
    seconds and overrun mode, and for FIR the plan, strategy, every marker's accuracy and
    the failed fields.  Bad options raise :class:`UsageError`.
    """
    rig = build_rig(args, scene, program)
    for flag in ("--log", "--events"):
        path = getattr(args, flag[2:], None)
        if path is not None:
            try:
                check_writable(path)
            except ValueError as exc:
                raise UsageError(f"{flag}: {exc}") from None
    n = fields_to_run(args, scene)
    centres = check_centres(args, scene, program, n)
    with ExitStack() as stack:
        recorded = program
        if getattr(args, "events", None) is not None:
            if getattr(args, "recovery", False):
                raise UsageError("--events records one run; --recovery runs two")
            writer = stack.enter_context(EventWriter(args.events, rig.header(program, n)))
            recorded = EventProgram(program, writer)
        return _summarise_run(args, scene, program, recorded, rig, n, show_progress, centres)


def build_rig(args: argparse.Namespace, scene: Any, program: Any = None) -> Rig:
    """The rig the options describe (costs, camera, digitiser, overrun, seed, faults, timing)."""
    costs = cost_table(args)
    camera = build_camera(args, scene)
    digimax = build_digimax(args)
    faults = build_faults(args, getattr(scene, "faults", None))
    timing = build_timing(args, program, faults)
    return Rig(scene, camera=camera, digimax=digimax, costs=costs, overrun=args.overrun,
               seed=args.seed, faults=faults, timing=timing,
               deadline=getattr(args, "deadline", "policy"))


def _summarise_run(args, scene, program, recorded, rig, n, show_progress,
                   centres) -> dict[str, Any]:
    """Run ``recorded`` (``program``, or it wrapped to record events) and summarise the run."""
    costs, camera, digimax, faults, timing = (rig.costs, rig.camera, rig.digimax, rig.faults,
                                              rig.timing)
    summary = RunSummary(costs)
    accuracy = MarkerAccuracy() if isinstance(program, FirProgram) else None
    meter = None
    if getattr(args, "recovery", False):
        if timing is not None:
            raise UsageError("--recovery runs with the cost-table timing only")
        if rig.deadline != "policy":
            raise UsageError("--recovery runs with --deadline policy only")
        if accuracy is None:
            raise UsageError("--recovery needs --plan")
        if not faults.any:
            raise UsageError("--recovery needs a fault (--dropout, --vsync-loss, --bit-flips, "
                             "--bus-timeout, or a trace that records one)")
        meter = RecoveryMeter(program.plan.markers)
        programs = iter((program, build_program(args, scene)))
        pairs = in_step(scene, lambda: next(programs), faults, n, costs=costs, seed=args.seed,
                        log=args.log, camera=camera, digimax=digimax, overrun=args.overrun)
    else:
        pairs = ((rec, None) for rec in rig.run(recorded, n, log=args.log))
    with saving("--log", args.log):
        for i, (rec, clean) in enumerate(pairs, start=1):
            summary.add(rec)
            if accuracy is not None and not rec.skipped:
                truth = {m: rec.truth.get(m) for m in program.plan.markers}
                accuracy.add(truth, _with_error(rec), rec.field)
            if meter is not None:
                meter.add(rec, clean)
            if centres is not None:
                centres[0].add(rec)
            if show_progress:
                progress(i, n, every=0)
    if centres is not None:
        write_centres_file(args, *centres, program)
    out = summary.to_json()
    out["seconds"] = n / FIELDS_PER_S
    out["overrun_mode"] = args.overrun
    out["deadline"] = rig.deadline
    if accuracy is not None:
        out["plan"] = program.plan.name
        out["strategy"] = program.strategy
        acc = accuracy.to_json()
        out["markers"] = acc["markers"]
        out["failed_fields"] = acc["failed_fields"]
        out["failed_fields_count"] = acc["failed_count"]
        out["failed_fields_by_reason"] = acc["failed_by_reason"]
    if faults.any:
        out["faults"] = faults.params()
    if timing is not None and "cpu" in out:
        out["cpu"].update(mhz=timing.mhz, wait_states=timing.wait_states,
                          timeout_cycles=timing.timeout_cycles)
    if meter is not None:
        out["recovery"] = {kind: summarise_recovery(meter.events(kind)) for kind in FAULT_KINDS
                           if kind in out["fault_fields"]}
    return out


def execute(args: argparse.Namespace, scene: Any, program: Any) -> int:
    """Run ``program`` on ``scene`` with the rig the options describe; print the summary."""
    out = summarise(args, scene, program, show_progress=True)
    if args.json:
        print_json(out)
    else:
        _print_text(out, scene, args.seed, program)
    return 0


def build_timing(args: argparse.Namespace, program: Any, faults):
    """The 68000 timing ``--timing m68k`` or ``m68k-plan`` asks for (None: the cost table),
    checked first."""
    name = getattr(args, "timing", "cost-table")
    if name not in ("m68k", "m68k-plan"):
        return None
    from vme_sim.m68k import available
    if not available():
        raise UsageError(f"--timing {name}: the 68000 core is not installed: "
                         f"pip install 'fir-rig[m68k]'")
    if name == "m68k-plan":
        if faults.bus_timeout_rate:
            raise UsageError("--timing m68k-plan decodes bus errors from the address; drop "
                             "--bus-timeout (or use --timing cost-table)")
        if getattr(args, "events", None) is not None:
            raise UsageError("--events records the port's operations one by one; the 68000 "
                             "plan interpreter runs a field in one go (use --timing m68k)")
        if getattr(args, "deadline", "policy") == "race":
            raise UsageError("--deadline race stops at one read; the 68000 plan interpreter "
                             "reads the field as it stands when its analysis starts (use "
                             "--timing m68k or cost-table)")
        from vme_sim.m68k.interp import CpuPlanTiming
        return CpuPlanTiming(mhz=float(args.cpu_mhz), wait_states=int(args.wait_states))
    plan = getattr(program, "plan", None)
    if plan is not None:
        for m in plan.matrices:
            why = ("checks bounds" if m.bounds_check else "is an arc" if m.matrix.is_arc
                   else "uses the centre of gravity" if m.centre != "chords"
                   else "checks diameters" if m.diameter_check else None)
            if why:
                raise UsageError(f"--timing m68k: matrix {m.name!r} of plan {plan.name!r} "
                                 f"{why}, which has no 68000 routine; use --timing cost-table")
    if faults.bus_timeout_rate:
        raise UsageError("--timing m68k decodes bus errors from the address; drop "
                         "--bus-timeout (or use --timing cost-table)")
    from vme_sim.m68k.timing import CpuTiming
    return CpuTiming(mhz=float(args.cpu_mhz), wait_states=int(args.wait_states))


def fields_to_run(args: argparse.Namespace, scene: Any) -> int:
    """Fields to run: ``--seconds`` (at most the trace's length), else the whole trace."""
    trace = getattr(scene, "trace", None)
    available = trace.n_fields if trace is not None and hasattr(trace, "n_fields") else None
    if args.seconds is None:
        if available is None:
            raise UsageError("--seconds is required without --trace")
        return available
    n = fields_for(args.seconds)
    if available is not None and n > available:
        raise UsageError(f"--seconds {args.seconds:g}: the trace holds only {available} fields "
                         f"({available / FIELDS_PER_S:g} s)")
    return n


def _with_error(rec) -> dict:
    """The program's result, with an error the rig caught recorded as the field's failure."""
    res = rec.result or {}
    if rec.error and not res.get("failed"):
        res = dict(res, failed=rec.error)
    return res


def command(args: argparse.Namespace) -> int:
    """``fir-rig run``."""
    scene = build_scene(args)
    program = build_program(args, scene)
    return execute(args, scene, program)


def _print_text(s: dict, scene: Any, seed: int, program: Any) -> None:
    w = sys.stdout.write
    p = s["probes_per_field"]
    t = s["time_per_field_ms"]
    w(f"fir-rig run: {s['fields']} fields ({s['seconds']:g} s of video), "
      f"{len(scene.marker_names)} markers, overrun mode {s['overrun_mode']}, "
      f"deadline {s['deadline']}, "
      f"seed {seed}\n")
    w(f"  program:        {program!r}\n")
    w(f"  budget:         {s['budget_ms']:g} ms a field = {s['budget_probes']} probes; "
      f"a centre costs {s['centre_cost_probes']:g} probes\n")
    w(f"  probes/field:   mean {p['mean']:.1f}, p99 {p['p99']}, max {p['max']}\n")
    w(f"  time/field:     mean {t['mean']:.2f} ms, p99 {t['p99']:.2f} ms, max {t['max']:.2f} ms\n")
    w(f"  centres:        {s['centres']} ({s['centres'] / max(s['analysed'], 1):.2f} a field)\n")
    w(f"  overruns:       {s['overruns']} of {s['analysed']} analysed fields"
      + (f", {s['skipped']} skipped" if s["skipped"] else "") + "\n")
    if s["torn_reads"]:
        w(f"  torn reads:     {s['torn_reads']} pixels in {s['torn_fields']} fields showed a "
          f"newer field\n")
    if s["errors"]:
        w(f"  errors:         {s['errors']} fields ended with a bus error or deadline\n")
    if s.get("fault_fields"):
        w("  faults:         " + ", ".join(f"{kind} in {n} fields"
                                          for kind, n in s["fault_fields"].items()) + "\n")
    for kind, r in s.get("recovery", {}).items():
        mx = r["fields_to_recover_max"]
        w(f"  recovery:       {kind}: {r['events']} events, {r['recovered']} recovered"
          + (f", fields to recover max {mx}, mean {r['fields_to_recover_mean']:g}"
             if mx is not None else "") + f", {r['fields_lost']} fields lost\n")
    if "markers" in s:
        w(f"  markers ({s['plan']}, strategy {s['strategy']}), errors in (field line, pixel) units;\n"
          f"  'right' = found and nearer its own true centre than any other marker's:\n")
        w(f"    {'marker':<12} {'found':>7} {'right':>7} {'rms':>6} {'max':>6}\n")
        for name, m in s["markers"].items():
            if m["found_rate"] is None:
                w(f"    {name:<12} never visible\n")
            elif m["error_px_rms"] is None:
                w(f"    {name:<12} {100 * m['found_rate']:6.1f}%\n")
            else:
                w(f"    {name:<12} {100 * m['found_rate']:6.1f}% {100 * m['correct_rate']:6.1f}% "
                  f"{m['error_px_rms']:6.2f} {m['error_px_max']:6.2f}\n")
        failed = s.get("failed_fields", [])
        if failed:
            n_failed = s.get("failed_fields_count", len(failed))
            first = failed[0]
            detail = f" ({first['detail']})" if first.get("detail") else ""
            w(f"  failed fields:  {n_failed}; first: field {first['field']}: "
              f"{first['reason']}{detail}\n")
            w("  by reason:      " + ", ".join(f"{r} {n}" for r, n in
                                              s["failed_fields_by_reason"].items()) + "\n")
