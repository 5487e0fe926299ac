"""Pieces every ``fir-rig`` command shares: errors, the cost option, output."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Iterator

from vme_sim.costs import CostTable
from vme_sim.files import same_file

__all__ = ["UsageError", "add_cost_option", "cost_table", "print_json", "positive_float",
           "non_negative_int", "progress", "one_line", "short", "check_paths", "saving",
           "INPUT_OPTIONS", "OUTPUT_OPTIONS", "MAX_LINE", "Range", "FLAG_RANGES", "ranged",
           "range_text"]

MAX_LINE = 300
"""Longest error line printed; a longer one keeps its start and end (values echoed whole
would otherwise make a line of any length)."""


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to at most ``limit`` characters (for echoing a user's value)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 5] + "[...]"


def one_line(message: str, limit: int = MAX_LINE) -> str:
    """``message`` as one line of at most ``limit`` characters (start and end kept)."""
    text = " ".join(str(message).split())
    if len(text) <= limit:
        return text
    tail = limit // 4
    return text[:limit - tail - 7] + " [...] " + text[-tail:]


INPUT_OPTIONS: dict[str, str] = {"trace": "--trace", "plan": "--plan", "lut": "--lut",
                                 "file": "FILE", "map_file": "--map-file"}
"""Options (argparse dest -> flag) of any command that name a file the command reads."""

OUTPUT_OPTIONS: dict[str, str] = {"log": "--log", "out": "--out", "centres": "--centres",
                                  "html": "--html", "helper_trace": "--helper-trace"}
"""Options of any command that name a file or folder the command writes."""


def check_paths(args: argparse.Namespace) -> None:
    """:class:`UsageError` if an input of the command is a folder, a device or a pipe, or if
    an output is one of its inputs.

    Compares resolved paths and inodes, so another spelling of the path, a symbolic link and
    a hard link are all caught.  Called once for every command, before any work (a device
    such as /dev/zero would otherwise be read without end).
    """
    inputs = [(flag, getattr(args, dest)) for dest, flag in INPUT_OPTIONS.items()
              if isinstance(getattr(args, dest, None), str)]
    for flag, path in inputs:
        if os.path.exists(path) and not os.path.isfile(path):
            what = "a folder" if os.path.isdir(path) else "a device or a pipe"
            raise UsageError(f"{flag} {short(path)} is {what}, not a file")
    for dest, flag in OUTPUT_OPTIONS.items():
        out = getattr(args, dest, None)
        if not isinstance(out, str):
            continue
        for in_flag, path in inputs:
            if os.path.exists(path) and same_file(out, path):
                raise UsageError(f"{flag} {short(out)} is the {in_flag} file {short(path)}: "
                                 f"writing it would destroy the input; choose another name")


@contextlib.contextmanager
def saving(flag: str, path: Any) -> Iterator[None]:
    """Turn a failure while writing ``path`` (full disk, size limit, no permission) into one
    :class:`UsageError` naming the option and the file."""
    try:
        yield
    except BrokenPipeError:     # the reader of stdout went away: not a failure to write path
        raise
    except OSError as exc:
        raise UsageError(f"{flag}: cannot write {short(str(path), 120)[1:-1]} "
                         f"({exc.strerror or exc})") from None


def add_cost_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--cost name=ms,...`` (replaces entries of the host's cost table)."""
    parser.add_argument(
        "--cost", metavar="NAME=MS,...", default=None,
        help="replace cost-table entries, in ms, e.g. probe=0.05,centre=0.25 "
             "(entries: probe, centre, bounds_check, exclusion_check, diameter_check, "
             "arc_point, cog_pixel, pixel, bus_timeout)")


def cost_table(args: argparse.Namespace) -> CostTable:
    """The cost table the user asked for, or :class:`UsageError` naming the bad entry."""
    if getattr(args, "cost", None) is None:
        return CostTable()
    try:
        return CostTable.parse(args.cost)
    except ValueError as exc:
        raise UsageError(f"--cost: {exc}") from None


@dataclass(frozen=True)
class Range:
    """The sane range of a number a user gives: ``lo..hi`` in ``unit``, whole or not."""

    lo: float
    hi: float
    unit: str = ""
    whole: bool = False
    why: str = ""

    def text(self) -> str:
        """``"0.02..3600 s"``."""
        def num(v: float) -> str:
            return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else f"{v:g}"
        return f"{num(self.lo)}..{num(self.hi)}" + (f" {self.unit}" if self.unit else "")

    def contains(self, value: float) -> bool:
        """True for a number (a finite float, or an int however large) inside the range."""
        if isinstance(value, float) and not math.isfinite(value):
            return False
        return self.lo <= value <= self.hi


FLAG_RANGES: dict[str, Range] = {
    "--seconds": Range(0.02, 3600, "s", why="one field to one hour of video"),
    "--seed": Range(0, 2**32 - 1, whole=True, why="numpy's 32-bit seeds"),
    "--jitter": Range(0, 10, "px", why="sync jitter; the paper estimates about 1 pixel"),
    "--threshold": Range(0, 256, whole=True, why="grey levels 0..255; 256 = no pixel white"),
    "--points-per-field": Range(1, 20_000, whole=True,
                                why="the most probes of a field at the cheapest probe (1 us)"),
    "--fps": Range(0.1, 50, "frames/s", why="GIF frames a second; 50 = the rig's field rate"),
    "--scale": Range(0.25, 8, "screen px a field px", why="image size"),
    "--stride": Range(0.4, 4, "s", why="a human gait cycle"),
    "--belt-speed": Range(0.05, 10, "m/s", why="a treadmill belt"),
    "--drift": Range(0, 1, "m", why="RMS wander on the belt"),
    "--variability": Range(0, 0.2, why="relative stride-to-stride change"),
    "--marker-diameter": Range(0.002, 0.2, "m", why="a reflective marker"),
    "--picture-height": Range(0.1, 10, "m", why="the height the camera sees at the subject"),
    "--reflections": Range(0, 20, whole=True, why="small reflections of an orthosis"),
    "--noise": Range(0, 1, "video level", why="standard deviation of the camera's noise"),
    "--fine-rate": Range(50, 10_000, "Hz", whole=True, why="samples integrated over an exposure"),
    "--max-gap": Range(0, 100_000, "frames", whole=True, why="longest gap filled"),
    "shutter": Range(0.001, 40, "ms", why="--exposure shutter:MS, at most a frame"),
    "strobe": Range(1, 10_000, "Hz", why="--exposure strobe:HZ"),
    "hide": Range(0, 3600, "s", why="--hide MARKER:START-END, inside the hour a trace may last"),
    "tilt-axis": Range(-360, 360, "deg", why="--tilt MARKER:DEG:AXIS (DEG itself 0..90)"),
    "--cpu-mhz": Range(1, 50, "MHz", why="the 68000's clock; it was sold at 4 to 16.67 MHz"),
    "--wait-states": Range(0, 64, "cycles", whole=True,
                           why="extra cycles of each Framestore-7 access over the VME bus"),
    "--evaluations": Range(10, 5000, "plans", whole=True,
                           why="plans plan optimise judges on the trace's fields (a few a second)"),
    "--jobs": Range(1, 64, "processes", whole=True,
                    why="experiments of fir-rig reproduce run at once; default the usable CPUs"),
}
"""Every number a user gives on the command line, with its sane range (checked by
:func:`ranged` before any work, shown in ``--help`` and in ``docs/design.md``)."""


def ranged(flag: str):
    """argparse type for ``flag``: a number inside ``FLAG_RANGES[flag]``."""
    r = FLAG_RANGES[flag]

    def parse(text: str):
        try:
            v = int(text) if r.whole else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text[:40]!r} is not a {'whole ' if r.whole else ''}number") from None
        if not r.contains(v):
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is outside its range {r.text()}")
        return v

    parse.__name__ = flag.lstrip("-").replace("-", "_")
    parse.range = r    # read by the parser to show the range in --help
    return parse


def range_text(flag: str) -> str:
    """``FLAG_RANGES[flag]`` as text for a help string."""
    return FLAG_RANGES[flag].text()


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v > 0 and v != float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be greater than zero")
    return v


def non_negative_int(text: str) -> int:
    """argparse type: a whole number >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must not be negative")
    return v


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


def progress(done: int, total: int, what: str = "fields", *, every: int = 0) -> None:
    """A progress line on stderr (only when stderr is a terminal or every > 0)."""
    if not sys.stderr.isatty() and not every:
        return
    if every and done % every and done != total:
        return
    end = "\n" if done >= total else "\r"
    sys.stderr.write(f"  {done}/{total} {what} ({100 * done // max(total, 1)}%)" + end)
    sys.stderr.flush()
