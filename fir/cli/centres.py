"""``fir-rig run --centres FILE``: the tracked centres of every field, for gait tools.

The option, its early checks (the file's format, the folder, the scene's
picture in metres) and the whole-or-nothing write around
:func:`fir.export.write_centres`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from vme_sim.files import atomic_paths, check_writable, same_file
from vme_sim.video import FIELD_COLS, PICTURE_HEIGHT_LINES

from ..export import (CENTRE_FORMATS, CentresTable, Picture, centres_format, reasons_path,
                      write_centres)
from .common import UsageError, saving

__all__ = ["add_centres_argument", "check_centres", "scene_picture", "write_centres_file"]

_PX_PER_HEIGHT = FIELD_COLS * 3 / 4      # a 4:3 picture: 288 pixels a picture height


def add_centres_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--centres FILE``."""
    p.add_argument("--centres", metavar="FILE", default=None,
                   help="with --plan: write the centres found in every field, with the field's "
                        "emulated time, found or not and why, as CSV (field lines, pixels and "
                        "metres), TRC (OpenSim; the reasons in FILE.reasons.csv beside it) or "
                        "C3D, by the file's suffix "
                        f"({', '.join('.' + k for k in CENTRE_FORMATS)}); written whole or not "
                        "at all; 'fir-rig import' reads it back")


def scene_picture(scene: Any) -> Picture | None:
    """The picture in metres of a gait scene, or of a trace made from one or imported."""
    height = getattr(scene, "picture_height_m", None)
    diameter = getattr(scene, "marker_diameter_m", None)
    trace = getattr(scene, "trace", None)
    made = (getattr(trace, "header", None) or {}).get("scene")
    while height is None and isinstance(made, dict):    # a disturbed scene keeps its base's
        for part in (made.get("derived"), made.get("import")):
            if isinstance(part, dict) and part.get("picture_height_m"):
                height = part["picture_height_m"]
                diameter = part.get("marker_diameter_m")
        made = made.get("base")
    if height is None:
        return None
    h = float(height)
    return Picture(height_m=h, lines_per_m=PICTURE_HEIGHT_LINES / h, px_per_m=_PX_PER_HEIGHT / h,
                   centre_line=(PICTURE_HEIGHT_LINES - 1) / 2, centre_col=(FIELD_COLS - 1) / 2,
                   marker_diameter_m=None if diameter is None else float(diameter))


def check_centres(args: argparse.Namespace, scene: Any, program: Any, n_fields: int
                  ) -> tuple[CentresTable, Picture] | None:
    """Refuse a bad ``--centres`` before the run; the empty table and the picture, or None."""
    path = getattr(args, "centres", None)
    if path is None:
        return None
    plan = getattr(program, "plan", None)
    if plan is None:
        raise UsageError("--centres needs --plan (the built-in grid scan reports no markers)")
    try:
        kind = centres_format(path)
        for p in _files(path, kind):
            check_writable(p)
    except ValueError as exc:
        raise UsageError(f"--centres: {exc}") from None
    trace = getattr(args, "trace", None)
    for p in _files(path, kind)[1:]:
        if isinstance(trace, str) and os.path.exists(trace) and same_file(p, trace):
            raise UsageError(f"--centres: {p} (the reasons beside {Path(path).name}) is the "
                             f"--trace file: writing it would destroy the input; choose another "
                             f"name")
    if kind == "c3d":
        try:
            import c3d  # noqa: F401  # type: ignore[import-not-found]
        except ImportError:
            raise UsageError("--centres: writing .c3d needs the optional package c3d: "
                             "pip install 'fir-rig[c3d]'") from None
    if n_fields < 2:
        raise UsageError(f"--centres: a marker file needs at least 2 fields; the run has "
                         f"{n_fields} (give --seconds 0.04 or more)")
    picture = scene_picture(scene)
    if picture is None:
        raise UsageError("--centres: the scene gives no picture height in metres (use the gait "
                         "scene or a trace made by 'fir-rig gait' or 'fir-rig import')")
    return CentresTable(plan.markers), picture


def write_centres_file(args: argparse.Namespace, table: CentresTable, picture: Picture,
                       program: Any) -> None:
    """Write the table to ``--centres`` whole or not at all."""
    note = f"fir-rig run, plan {program.plan.name}, strategy {program.strategy}"
    kind = centres_format(args.centres)
    with saving("--centres", args.centres), atomic_paths(*_files(args.centres, kind)) as tmps:
        write_centres(table, tmps[0], picture, kind=kind, note=note,
                      name=Path(args.centres).name, reasons=tmps[1] if len(tmps) > 1 else None)


def _files(path: str, kind: str) -> tuple[Path, ...]:
    """The files ``--centres`` writes: the file, and for TRC its companion of reasons."""
    return (Path(path), reasons_path(path)) if kind == "trc" else (Path(path),)
