"""``python -m vme_sim.m68k``: assemble, check or list the rig's 68000 programs (development tool)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .programs import PROGRAMS, assemble, load_program, program_files


def _main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m vme_sim.m68k",
                                description="Assemble, check or list the rig's 68000 programs.")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--assemble", action="store_true",
                   help="rewrite every program's .bin and .sym from its sources")
    g.add_argument("--check", action="store_true",
                   help="reassemble every program and compare with its .bin and .sym")
    g.add_argument("--listing", action="store_true", help="print a program's listing with cycles")
    p.add_argument("--program", choices=tuple(PROGRAMS), default="fir",
                   help="the program --listing prints (default fir)")
    args = p.parse_args(argv)
    if args.listing:
        from .listing import listing
        print(listing(load_program(args.program)))
        return 0
    status = 0
    for name in PROGRAMS:
        srcs, binf, sym = program_files(name)
        srcs = [Path(str(s)) for s in srcs]
        binf, sym = Path(str(binf)), Path(str(sym))
        try:
            code, entries = assemble(srcs)
        except RuntimeError as exc:
            print(f"programs: {exc}", file=sys.stderr)
            return 2
        text = "".join(f"{off:04x} {routine}\n"
                       for routine, off in sorted(entries.items(), key=lambda kv: kv[1]))
        made = " + ".join(s.name for s in srcs)
        if args.check:
            same = binf.exists() and code == binf.read_bytes() and text == sym.read_text()
            print(f"{binf.name} and {sym.name} match {made}" if same else
                  f"{binf.name} or {sym.name} differ from {made}")
            status |= 0 if same else 1
            continue
        binf.write_bytes(code)
        sym.write_text(text)
        print(f"wrote {binf.name} ({len(code)} bytes) and {sym.name} ({len(entries)} routines)")
    return status


if __name__ == "__main__":
    sys.exit(_main())
