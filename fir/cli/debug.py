"""``fir-rig debug``: a monitor that steps FIR probe by probe on the emulated rig.

The rig and the plan are given as to ``fir-rig run`` (``--trace`` or
``--seconds`` on the synthetic gait scene, ``--plan``, ``--cost``,
``--overrun``, the video chain and the faults); the commands (``step``,
``continue``, ``break``, ``show``; ``help`` lists them, :mod:`fir.debug`
explains them) come one a line from stdin, or from ``--batch FILE``.  A
command the monitor cannot do gets one line ``error: ...`` and the monitor
goes on; when the commands came from a file or a pipe, the exit code is 1 if
any was refused, else 0.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2-4.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Iterable, Iterator

from ..debug import Debugger
from .common import UsageError
from .run import (add_rig_arguments, add_scene_arguments, build_program, build_rig, build_scene,
                  fields_to_run)

__all__ = ["register", "command"]


def register(subparsers: Any) -> None:
    """Add the ``debug`` command."""
    p = subparsers.add_parser(
        "debug", help="step FIR probe by probe, break on an overrun, show the clock",
        description="A monitor in the manner of a CPU emulator's: run FIR with --plan on the "
                    "emulated rig (on --trace, or --seconds of the synthetic gait scene) and "
                    "step it probe by probe, matrix by matrix or field by field; break on a "
                    "field, a time, an overrun, a bus error, a lost or wrong marker or a probe "
                    "count; show the clock against the deadline, the counts, the centres and "
                    "the Framestore around a point. Commands come one a line from stdin "
                    "(or --batch FILE); 'help' lists them.",
        epilog="Example: printf 'break overrun\\ncontinue\\nshow clock\\n' | fir-rig debug "
               "--seconds 2 --plan gait6 --cost probe=0.2")
    add_rig_arguments(p)
    add_scene_arguments(p)
    p.add_argument("--batch", default=None, metavar="FILE",
                   help="read the commands from FILE instead of stdin")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """``fir-rig debug``."""
    if args.plan is None:
        raise UsageError("--plan is required (the monitor steps a FIR plan)")
    lines = None
    if args.batch is not None:
        try:
            with open(args.batch, encoding="utf-8") as fh:
                lines = fh.read().splitlines()
        except FileNotFoundError:
            raise UsageError(f"--batch: {args.batch}: no such file") from None
        except IsADirectoryError:
            raise UsageError(f"--batch: {args.batch}: is a folder, not a file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise UsageError(f"--batch: {args.batch}: cannot read ({exc})") from None
    scene = build_scene(args)
    program = build_program(args, scene)
    rig = build_rig(args, scene)
    n = fields_to_run(args, scene)
    out = sys.stdout

    def write(line: str) -> None:
        out.write(line + "\n")

    d = Debugger(rig, program, n, write, cpu=_stepper(args, program))
    interactive = lines is None and sys.stdin.isatty()
    write(f"fir-rig debug: {program.plan.name} ({program.strategy}) on {n} fields, overrun "
          f"mode {rig.overrun}, deadline {rig.deadline}; at the start of field 0" + (" ('help' lists the commands)"
                                                            if interactive else ""))
    if interactive:
        return _interactive(d)
    failed = d.run(_commands(lines if lines is not None else sys.stdin), echo=True)
    return 1 if failed else 0


def _commands(lines: Iterable[str]) -> Iterator[str]:
    """The commands of ``lines``: one a line, and a line holding the two characters ``\\n``
    is several (bash's ``echo "break overrun\\ncontinue"`` passes them on unexpanded, where
    sh's echo would have made two lines; no command has a backslash in it)."""
    for line in lines:
        yield from line.rstrip("\n").split("\\n")


def _stepper(args: argparse.Namespace, program: Any):
    """The 68000 for ``stepi`` and ``regs``: with ``--timing m68k``, the plan interpreter."""
    if args.timing == "m68k-plan":
        raise UsageError("--timing m68k-plan runs a field in one go; the monitor steps "
                         "operations: use --timing m68k (stepi then steps the plan "
                         "interpreter's instructions)")
    if args.timing != "m68k":
        return None
    from vme_sim.m68k.stepper import FieldStepper

    from ..cpu_plan import compile_plan
    try:
        table = compile_plan(program.plan).table
    except ValueError as exc:
        raise UsageError(f"--timing m68k: {exc}") from None
    return FieldStepper(table, mhz=float(args.cpu_mhz), wait_states=int(args.wait_states))


def _interactive(d: Debugger) -> int:
    while True:
        try:
            line = input("(fir) ")
        except EOFError:
            sys.stdout.write("\n")
            return 0
        if not d.command(line):
            return 0
