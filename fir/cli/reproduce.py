"""``fir-rig reproduce``: recompute the paper's claims and figures on the emulated rig."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vme_sim.files import atomic_dir

from .common import UsageError, add_cost_option, cost_table, range_text, ranged, saving

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce", help="recompute the paper's claims and figures; write a report",
        description="Run every experiment of the reproduction on the emulated rig and write "
                    "DIR/report.md, DIR/results.json and the figures (PNG). Prints the claims "
                    "table: the paper's figure, the emulator's, and whether they agree. "
                    "The experiments run on --jobs processes at once; the files are the same "
                    "whatever --jobs is. Measured on an otherwise idle 2-core AMD EPYC (AVX2): "
                    "9.2-13.8 s of wall time on two processes (17-25 s of CPU), over an hour in "
                    "which the machine's speed moved by half; --quick 6.2-8.9 s.")
    p.add_argument("--out", metavar="DIR", default="reproduction",
                   help="output folder (default: ./reproduction)")
    p.add_argument("--quick", action="store_true",
                   help="smaller samples and shorter traces (6.2-8.9 s of wall time on two processes)")
    p.add_argument("--seed", type=ranged("--seed"), default=1, help="seed of every random draw (default 1)")
    p.add_argument("--jobs", type=ranged("--jobs"), default=None, metavar="N",
                   help=f"experiments run at once, each in its own process "
                        f"({range_text('--jobs')}; default: the CPUs this process may use; "
                        f"1 runs them all in this process)")
    from fir.reproduce.runner import EXPERIMENTS

    p.add_argument("--only", metavar="NAME,...", default=None,
                   help=f"run only these experiments, comma-separated, from: "
                        f"{', '.join(EXPERIMENTS)} (--list says what each does)")
    p.add_argument("--list", action="store_true", help="list the experiments and exit")
    p.add_argument("--json", action="store_true", help="print results.json instead of the table")
    add_cost_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from fir.reproduce.report import claims_table
    from fir.reproduce.runner import EXPERIMENTS, default_jobs, reproduce
    import importlib

    if args.list:
        for name in EXPERIMENTS:
            print(f"{name:14s} {importlib.import_module(f'fir.reproduce.{name}').TITLE}")
        return 0
    costs = cost_table(args)
    only = None
    if args.only:
        only = tuple(s.strip() for s in args.only.split(",") if s.strip())
        unknown = [s for s in only if s not in EXPERIMENTS]
        if unknown or not only:
            raise UsageError(f"--only: unknown experiment {', '.join(unknown) or repr(args.only)}; "
                             f"known: {', '.join(EXPERIMENTS)}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {out.parent}: {exc.strerror}") from None

    def say(text: str) -> None:   # progress for a person watching; stderr stays for errors
        if sys.stderr.isatty():
            sys.stderr.write(text + "\n")
            sys.stderr.flush()

    # the report and figures are made in a hidden folder beside --out and moved into it only
    # when every experiment has finished: a failure leaves --out as it was
    with saving("--out", out), atomic_dir(out, replace=False) as staging:
        results = reproduce(staging, costs=costs, quick=args.quick, seed=args.seed, say=say,
                            only=only, jobs=args.jobs or default_jobs())
    if args.json:
        import json
        print(json.dumps(results, indent=2))
    else:
        print(claims_table(results["claims"]))
        print(f"\nreport: {out / 'report.md'}   results: {out / 'results.json'}")
    return 0
