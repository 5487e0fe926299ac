"""Entry point of ``fir-rig``: parse, dispatch, and turn bad input into one line."""

from __future__ import annotations

import argparse
import importlib
import sys

from vme_sim.files import Stopped, check_stopped, stop_on_signals

from .common import UsageError, one_line, check_paths

__all__ = ["main", "build_parser"]

# (command module in fir.cli, one-line help); each module defines ``register(subparsers)``
# which adds its parser and sets ``func`` to a callable taking the parsed args and
# returning an exit code.
COMMANDS: tuple[str, ...] = (
    "reproduce",
    "run",
    "plan",
    "gait",
    "importcmd",
    "render",
    "cost",
    "sweep",
    "debug",
)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(one_line(f"{self.prog}: error: {message} (try '{self.prog} --help')")
                         + "\n")
        sys.exit(2)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fir-rig")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The full ``fir-rig`` parser with every command registered."""
    parser = _Parser(
        prog="fir-rig",
        description="Emulate the 1991 Rotterdam VME video rig and its FIR marker-tracking "
                    "algorithm (Keemink, Hoek van Dijke & Snijders, Med. & Biol. Eng. & "
                    "Comput. 29, 70-74).",
        epilog="Start with 'fir-rig reproduce' (the paper's claims, recomputed) or "
               "'fir-rig run --plan gait6 --seconds 10'. 'fir-rig COMMAND --help' for each "
               "command; docs/tutorial.md for a walk-through.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"fir.cli.{name}").register(sub)
    _show_ranges(parser)
    return parser


def _show_ranges(parser: argparse.ArgumentParser) -> None:
    """Add its range (:data:`fir.cli.common.FLAG_RANGES`) to the help of every ranged option."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in action.choices.values():
                _show_ranges(p)
            continue
        r = getattr(action.type, "range", None)
        if r is not None and action.help and r.text() not in action.help:
            action.help += f" (range {r.text()})"


def main(argv: list[str] | None = None) -> int:
    """Run ``fir-rig`` with ``argv`` (default: the process arguments)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        with stop_on_signals():
            check_paths(args)
            try:
                code = int(args.func(args) or 0)
            except Exception:
                # a signal whose exception a library turned into another (matplotlib's
                # Agg raises "Invalid bounding box" when a handler raised inside its call)
                check_stopped()
                raise
            check_stopped()      # a signal whose exception a library swallowed still stops us
            return code
    except UsageError as exc:
        sys.stderr.write(one_line(f"fir-rig {args.command}: error: {exc}") + "\n")
        return 2
    except BrokenPipeError:     # before OSError, of which it is a kind
        # the reader of our output went away (e.g. `| head`): not an error of ours
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:
        # a file that could not be read or written, not caught nearer: name it, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(one_line(f"fir-rig {args.command}: error: {where}"
                                  f"{exc.strerror or exc}") + "\n")
        return 2
    except Stopped as exc:
        sys.stderr.write(f"fir-rig: {'interrupted' if exc.signum == 2 else 'terminated'} "
                         f"({exc}); no output written\n")
        return 128 + exc.signum
    except KeyboardInterrupt:
        sys.stderr.write("fir-rig: interrupted (SIGINT); no output written\n")
        return 130
    except Exception as exc:
        from fir.sweep.engine import LostWorker   # here: importing fir.sweep costs 0.3 s
        if not isinstance(exc, LostWorker):
            raise
        # a worker process of --jobs died (killed, or out of memory): the run is incomplete
        sys.stderr.write(one_line(f"fir-rig {args.command}: error: {exc}; no output written "
                                  "(run again, or with --jobs 1)") + "\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
