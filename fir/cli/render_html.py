"""``fir-rig render --html FILE``: one page a class can open, the fields and their probes in order.

The fields are made and analysed exactly as for the images of ``render``
(:func:`fir.cli.render.rendered_fields`, the real rig playing the trace),
with each recorded port a :class:`fir.page.TimedRecordingPort`, and written
by :func:`fir.page.build_page` whole or not at all.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from vme_sim.files import atomic_path, check_writable
from vme_sim.video import FIELD_NS

from ..page import MAX_PAGE_FIELDS, TimedRecordingPort, build_page, page_field
from .common import UsageError, progress, saving

__all__ = ["write_page"]


def write_page(args: argparse.Namespace, scene: Any, program: Any, costs: Any, exposure: Any,
               start: int, stop: int) -> int:
    """Check the options, run fields ``start..stop-1`` and write the page to ``args.html``."""
    if args.out is not None:
        raise UsageError("give --html or --out, not both")
    if program is None:
        raise UsageError("--html needs --plan (the page steps through a plan's probes)")
    if Path(args.html).suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"--html {args.html}: give a file ending in .html")
    n = stop - start
    if n > MAX_PAGE_FIELDS:
        raise UsageError(f"--fields: {n} fields is too many for one page (at most "
                         f"{MAX_PAGE_FIELDS}); draw fewer")
    try:
        check_writable(args.html)
    except ValueError as exc:
        raise UsageError(f"--html: {exc}") from None
    from .render import render_rig, rendered_fields, scene_name
    rig = render_rig(args, scene, costs, exposure)
    plan = program.plan
    fields = []
    for i, f in enumerate(rendered_fields(rig, program, start, stop, TimedRecordingPort),
                          start=1):
        fields.append(page_field(f.record, f.image, f.recording, plan))
        progress(i, n)
    text = build_page(fields, title=f"FIR: plan {plan.name} on {scene_name(args)}",
                      plan=plan, strategy=program.strategy, markers=plan.markers,
                      budget_ns=FIELD_NS, budget_probes=costs.budget_probes(),
                      costs_ms=costs.as_ms(), shape=rig.render(start).shape,
                      source=f"fields {start} to {stop - 1} of "
                             f"{args.trace or scene_name(args)}, strategy "
                             f"{program.strategy}, exposure {args.exposure}, seed {args.seed}")
    with saving("--html", args.html), atomic_path(args.html) as tmp:
        tmp.write_text(text, encoding="utf-8")
    sys.stdout.write(f"fir-rig render: wrote a page of {n} fields (fields {start} to "
                     f"{stop - 1}, {len(text.encode()) // 1024} KiB) to {args.html}\n")
    return 0
