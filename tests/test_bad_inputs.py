"""A corpus of bad inputs to ``fir-rig``: each gets one clear line and exit 2, and loses nothing.

Every case is made here, at test time, in a fresh folder that also holds a good trace
(``t.npz``), a good recording (``w.csv``), a good plan (``p.toml``), a LUT (``lut.txt``) and an
earlier run log (``old.log``).  Each case asserts: exit code 2, exactly one line on stderr
that names the file or the parameter at fault, no traceback, and every file in the folder
byte-identical afterwards (nothing overwritten, half-written or left behind).  Most cases run
in-process through :func:`fir.cli.main.main`; write limits and signals need a subprocess.

Classes (``CLASS`` of each case): ``overwrite`` (an output that is an input), ``log`` (the
whole-or-nothing log), ``range`` (numbers beyond their sane range), ``bomb`` (trace members
larger than the header allows), ``header`` (trace header and array values), ``write`` (failures
while saving), ``degenerate`` (data that cannot make a usable trace or run), ``message``
(messages that name the file and stay short), ``lut`` (lookup tables), ``signal``.
"""

from __future__ import annotations

import functools
import io
import json
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from fir.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
MAX_LINE = 400
"""Longest acceptable error line (a value echoed in a message is cut short)."""


# -- the folder every case starts from -------------------------------------------------------

@pytest.fixture(scope="module")
def base_files(tmp_path_factory) -> dict[str, bytes]:
    """Name -> bytes of the good files every case's folder starts with."""
    from vme_sim.scene.gait import GaitScene
    from vme_sim.scene.trace import record_trace, save_trace
    d = tmp_path_factory.mktemp("base")
    save_trace(record_trace(GaitScene(seed=0), 10), d / "t.npz")
    files = {"t.npz": (d / "t.npz").read_bytes(),
             "w.csv": _csv_walk().encode(),
             "p.toml": (ROOT / "fir" / "plans" / "gait6.toml").read_bytes(),
             "lut.txt": ("\n".join(["0"] * 128 + ["255"] * 128) + "\n").encode(),
             "old.log": b'{"format":"fir-rig-log","version":1}\n'}
    return files


MARKERS = ("trochanter", "thigh", "shank", "malleolus", "heel", "metatarsal")


def _csv_walk(n: int = 100, rate: float = 100.0, fn=None, units: str = "mm") -> str:
    """A small overground walk of the six markers as CSV; ``fn(k, i, xyz)`` may change values."""
    lines = [f"# units: {units}", ",".join(["time"] + [f"{m}_{a}" for m in MARKERS for a in "xyz"])]
    heights = [900, 600, 400, 80, 50, 20]
    for k in range(n):
        t = k / rate
        vals = [f"{t:.6f}"]
        for i, h in enumerate(heights):
            xyz = [1200 * t + 30 * np.sin(2 * np.pi * t + i) + (40 if i == 5 else 0),
                   h + 5 * np.cos(4 * np.pi * t), 100.0]
            if fn is not None:
                xyz = fn(k, i, xyz)
            vals += [repr(float(v)) if not isinstance(v, str) else v for v in xyz]
        lines.append(",".join(vals))
    return "\n".join(lines) + "\n"


def _c3d(fn=None, rate: float = 100.0, n: int = 50, labels=("RGT", "RTHI", "RTIB", "RLMAL", "RHEE",
                                                              "RMT5")):
    """A small C3D walk written with the ``c3d`` package (mm, Z up); ``fn(k, i, xyz)`` may
    change values.  A function of the base files, so that it runs only when a case needs it."""
    def make(files):
        import warnings
        c3d = pytest.importorskip("c3d", reason="the optional package c3d is not installed")
        w = c3d.Writer(point_rate=rate)
        frames = []
        for k in range(n):
            pts = np.zeros((len(labels), 5), np.float32)
            for i, h in enumerate([900, 600, 400, 80, 50, 20][:len(labels)]):
                xyz = [1200 * k / 100 + 30 * np.sin(k / 10 + i) + (40 if i == 5 else 0), 100, h]
                pts[i, :3] = fn(k, i, xyz) if fn is not None else xyz
            frames.append((pts, np.zeros((0, 0), np.float32)))
        w.add_frames(frames)
        w.set_point_labels(list(labels))
        buf = io.BytesIO()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w.write(buf)
        return buf.getvalue()
    return make


def _trc(n: int = 50, rate: str = "100", frames: str | None = None, units: str = "mm") -> str:
    head = ["PathFileType\t4\t(X/Y/Z)\tw.trc",
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
            "\tOrigNumFrames",
            f"{rate}\t{rate}\t{frames or n}\t6\t{units}\t{rate}\t1\t{frames or n}",
            "Frame#\tTime\t" + "\t\t\t".join(MARKERS) + "\t\t\t",
            "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, 7))]
    heights = [900, 600, 400, 80, 50, 20]
    for k in range(n):
        t = k / 100.0
        row = [str(k + 1), f"{t:.4f}"]
        for i, h in enumerate(heights):
            row += [f"{1200 * t + 30 * np.sin(t + i) + (40 if i == 5 else 0):.3f}",
                    f"{h + 5 * np.cos(t):.3f}", "100"]
        lines_row = "\t".join(row)
        head.append(lines_row)
    return "\n".join(head) + "\n"


# -- traces with something wrong ---------------------------------------------------------------

def _members(data: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def bad_trace(header=None, **arrays):
    """A trace made from the good one: ``header(h)`` edits the header dict; arrays replace keys.

    An array given as a function gets the old array and returns the new one; None drops the key.
    """
    def make(files):
        z = _members(files["t.npz"])
        if header is not None:
            h = json.loads(z["header"].tobytes().decode())
            h = header(h) or h
            raw = h if isinstance(h, bytes) else json.dumps(h).encode()
            z["header"] = np.frombuffer(raw, np.uint8)
        for k, v in arrays.items():
            if v is None:
                z.pop(k, None)
            else:
                z[k] = v(z[k]) if callable(v) else v
        return _npz(z)
    return make


def _set(path: str, value):
    """A header editor setting ``a.b.c`` to ``value``."""
    def edit(h):
        keys = path.split(".")
        d = h
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
        return h
    return edit


def _put(key, index, value):
    """An array editor: a copy with ``a[index] = value``."""
    def edit(a):
        a = np.array(a)
        a[index] = value
        return a
    return edit


# -- zip members whose declared size is a bomb -------------------------------------------------

@functools.lru_cache(maxsize=None)
def _deflate_zeros(prefix: bytes, total: int, chunk: int = 16_000_000) -> bytes:
    """Raw deflate of ``prefix`` followed by zeros, ``total`` bytes in all, made quickly.

    Each chunk is flushed with Z_FULL_FLUSH (which resets the dictionary), so every chunk of
    zeros compresses to the same bytes and is compressed only once.
    """
    assert total % chunk == 0 and len(prefix) < chunk
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = co.compress(prefix + bytes(chunk - len(prefix))) + co.flush(zlib.Z_FULL_FLUSH)
    co2 = zlib.compressobj(9, zlib.DEFLATED, -15)
    zeros = co2.compress(bytes(chunk)) + co2.flush(zlib.Z_FULL_FLUSH)
    return first + zeros * (total // chunk - 1) + co2.flush()


def _zip(members: list[tuple[str, bytes, int, int]]) -> bytes:
    """A zip archive of deflated members ``(name, raw deflate, crc, uncompressed size)``."""
    out = io.BytesIO()
    central = []
    for name, data, crc, size in members:
        off = out.tell()
        nb = name.encode()
        out.write(struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0, crc, len(data), size,
                              len(nb), 0) + nb)
        out.write(data)
        central.append(struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0, crc,
                                   len(data), size, len(nb), 0, 0, 0, 0, 0, off) + nb)
    cd = out.tell()
    for c in central:
        out.write(c)
    out.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(central), len(central),
                          out.tell() - cd, cd, 0))
    return out.getvalue()


def _npy_header(dtype: str, shape: tuple) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


BOMB = 4_000_000_000


def bomb_trace(key: str, dtype: str = "|u1"):
    """The good trace plus (or with) member ``key`` holding 4e9 bytes that deflate to ~4 MB.

    The bomb's CRC is not that of its bytes: a reader would only notice after decompressing
    all of them, which is the harm itself.
    """
    def make(files):
        z = _members(files["t.npz"])
        z.pop(key, None)
        members = []
        for k, a in z.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(a), allow_pickle=False)
            raw = buf.getvalue()
            co = zlib.compressobj(6, zlib.DEFLATED, -15)
            members.append((k + ".npy", co.compress(raw) + co.flush(), zlib.crc32(raw), len(raw)))
        itemsize = np.dtype(dtype).itemsize
        hdr = _npy_header(dtype, ((BOMB - 128) // itemsize,))
        assert len(hdr) == 128
        members.append((key + ".npy", _deflate_zeros(hdr, BOMB), 0, BOMB))
        return _zip(members)
    return make


def small_lie(key: str, shape: tuple, dtype: str = "<f8"):
    """Member ``key`` whose npy header claims ``shape`` but which holds only a few bytes."""
    def make(files):
        z = _members(files["t.npz"])
        z.pop(key)
        buf = io.BytesIO()
        np.savez_compressed(buf, **z)
        import zipfile
        with zipfile.ZipFile(buf, "a", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(key + ".npy", _npy_header(dtype, shape) + bytes(64))
        return buf.getvalue()
    return make


# -- plans ---------------------------------------------------------------------------------------

def plan_text(matrix: str = "", top: str = "", defaults: str = "") -> str:
    m = matrix or 'shape = "rectangle"\nheight = 20\nwidth = 40'
    return (f'name = "bad"\n{top}\n[defaults]\n{defaults}\n[[matrix]]\nmarker = "trochanter"\n'
            f'anchor = "fixed"\noffset = [40, 150]\n{m}\n')


def rect(**kw) -> str:
    d = {"height": 20, "width": 40}
    d.update(kw)
    return 'shape = "rectangle"\n' + "\n".join(f"{k} = {v}" for k, v in d.items())


def tri(**kw) -> str:
    d = {"length": 60, "angle": 30}
    d.update(kw)
    return 'shape = "triangle"\n' + "\n".join(f"{k} = {v}" for k, v in d.items())


def arc(**kw) -> str:
    d = {"inner_radius": 0, "outer_radius": 30, "start_angle": -30, "end_angle": 30}
    d.update(kw)
    return 'shape = "arc"\n' + "\n".join(f"{k} = {v}" for k, v in d.items())


def many_matrices(n: int) -> str:
    out = ['name = "many"']
    for i in range(n):
        out.append(f'[[matrix]]\nmarker = "m{i}"\nanchor = "fixed"\noffset = [40, 150]\n'
                   f'shape = "rectangle"\nheight = 20\nwidth = 40')
    out.append('[[matrix]]\nmarker = "last"\nanchor = "nobody"\noffset = [0, 0]\n'
               'shape = "rectangle"\nheight = 20\nwidth = 40')
    return "\n".join(out) + "\n"


# -- the cases -----------------------------------------------------------------------------------

class Case:
    """One bad input: the class, the command line, extra files, what stderr must name."""

    def __init__(self, cls: str, argv: str | list[str], names: str, files=None, *,
                 setup=None, ident: str | None = None):
        self.cls = cls
        self.argv = argv.split() if isinstance(argv, str) else list(argv)
        self.names = names
        self.files = files or {}
        self.setup = setup
        self.ident = ident or " ".join(self.argv)[:80]


RUN = "run --trace t.npz --plan gait6"
C = Case
CASES: list[Case] = [
    # 1. an output that is an input
    C("overwrite", "run --trace t.npz --plan gait6 --log t.npz", "--log"),
    C("overwrite", "run --trace ./t.npz --plan gait6 --log t.npz", "--log"),
    C("overwrite", "run --trace t.npz --plan p.toml --log p.toml", "--log"),
    C("overwrite", "run --plan gait6 --seconds 0.1 --lut lut.txt --log lut.txt", "--log"),
    C("overwrite", "import w.csv --out w.csv", "--out"),
    C("overwrite", "import ./w.csv --out sub/../w.csv", "--out", {"sub/.keep": b""}),
    C("overwrite", "import w.csv --map-file m.toml --out m.toml", "--out",
      {"m.toml": b'[map]\ntrochanter = "trochanter"\n'}),
    C("overwrite", "import w.csv --out link.npz", "--out", setup=lambda d: os.symlink("w.csv", d / "link.npz"),
      ident="import w.csv --out symlink-to-w.csv"),
    C("overwrite", "import w.csv --out hard.npz", "--out", setup=lambda d: os.link(d / "w.csv", d / "hard.npz"),
      ident="import w.csv --out hardlink-to-w.csv"),
    C("overwrite", "run --trace t.npz --plan gait6 --log hard.log", "--log",
      setup=lambda d: os.link(d / "t.npz", d / "hard.log"), ident="run --log hardlink-to-trace"),
    C("overwrite", "run --trace t.npz --plan gait6 --centres c.trc", "--centres",
      setup=lambda d: os.symlink("t.npz", d / "c.trc"), ident="run --centres symlink-to-trace"),
    C("overwrite", "render --trace t.npz --plan gait6 --fields 0:2 --html r.html", "--html",
      setup=lambda d: os.symlink("t.npz", d / "r.html"), ident="render --html symlink-to-trace"),
    C("overwrite", "run --trace t.npz --plan gait6 --centres c.trc", "--centres",
      setup=lambda d: os.symlink("t.npz", d / "c.trc.reasons.csv"),
      ident="run --centres c.trc whose reasons file is a symlink-to-trace"),
    C("degenerate", f"{RUN} --centres c.bvh", "--centres"),
    C("degenerate", "render --fields 5: --out r.gif", "--fields",
      ident="render --fields A: of the synthetic scene, which has no end"),
    C("range", "render --fields 0:1000000000 --out r", "--fields",
      ident="render --fields of the synthetic scene beyond an hour"),
    C("degenerate", "render --trace t.npz --fields 0:2 --html r.html", "--html"),
    C("degenerate", "run --seconds 0.1 --timing m68k-plan", "--timing"),
    C("degenerate", "run --seconds 0.1 --plan gait6-arc --timing m68k-plan", "--timing"),
    C("overwrite", "render --trace t.npz --plan gait6 --fields 0:2 --out t.gif", "--out",
      setup=lambda d: os.symlink("t.npz", d / "t.gif"), ident="render --out symlink-to-trace.gif"),
    C("overwrite", "render --trace t.npz --plan p.gif --fields 0:2 --out p.gif", "--out",
      setup=lambda d: (d / "p.gif").write_bytes((d / "p.toml").read_bytes()),
      ident="render --plan p.gif --out p.gif"),
    C("overwrite", "run --seconds 0.1 --log fifo", "--log", setup=lambda d: os.mkfifo(d / "fifo"),
      ident="run --log a named pipe"),
    C("overwrite", "gait --seconds 0.1 --out fifo", "--out", setup=lambda d: os.mkfifo(d / "fifo"),
      ident="gait --out a named pipe"),
    C("overwrite", "run --seconds 0.1 --lut /dev/zero", "--lut", ident="run --lut /dev/zero"),
    C("overwrite", "run --trace /dev/zero --plan gait6", "--trace", ident="run --trace /dev/zero"),
    C("overwrite", "import fifo.csv --out o.npz", "FILE", setup=lambda d: os.mkfifo(d / "fifo.csv"),
      ident="import a named pipe"),
    C("overwrite", "run --trace . --plan gait6", "--trace", ident="run --trace a folder"),
    C("overwrite", "run --plan p.toml --seconds 0.1 --log sub/../p.toml", "--log",
      {"sub/.keep": b""}),
    # 2. the whole-or-nothing log
    C("log", f"{RUN} --log old.log", "t.npz",
      {"t.npz": bad_trace(_set("scene.extra", float("nan")))}, ident="log: NaN scene parameter"),
    C("log", f"{RUN} --log old.log", "t.npz",
      {"t.npz": bad_trace(_set("scene.extra", float("inf")))}, ident="log: inf scene parameter"),
    C("log", f"{RUN} --log old.log", "t.npz",
      {"t.npz": bad_trace(_set("seed", float("-inf")))}, ident="log: -inf seed"),
    C("log", f"{RUN} --log old.log", "t.npz",
      {"t.npz": bad_trace(_set("source", {"kind": float("nan")}))}, ident="log: NaN in source"),
    C("log", f"{RUN} --log new.log", "t.npz",
      {"t.npz": bad_trace(_set("scene.extra", float("nan")))}, ident="log: NaN, no old log"),
    # 3. numbers beyond their sane range: flags
    C("range", "run --seconds 1e300", "--seconds"),
    C("range", "plan optimise gait6 --trace t.npz --out o.toml --evaluations 9", "--evaluations"),
    C("range", "plan optimise gait6 --trace t.npz --out o.toml --evaluations 1e9",
      "--evaluations"),
    C("range", "plan optimise gait6 --trace t.npz --out o.toml --evaluations 10.5",
      "--evaluations"),
    C("message", "plan design --trace t.npz --out o.toml --helpers nobody", "--helpers"),
    C("message", "plan design --trace t.npz --out o.toml --helpers heel,heel", "--helpers"),
    C("message", "plan optimise gait6 --trace t.npz --out o.toml --helpers toe", "--helpers"),
    C("range", "run --seconds 1e9", "--seconds"),
    C("range", "run --plan gait6 --seconds 1e7", "--seconds"),
    C("range", "run --seconds 1 --seed 99999999999999999999999", "--seed"),
    C("range", "run --seconds 1 --jitter 1e300", "--jitter"),
    C("range", "run --seconds 1 --jitter nan", "--jitter"),
    C("range", "run --seconds 1 --jitter -1", "--jitter"),
    C("range", "run --seconds 1 --threshold 300", "--threshold"),
    C("range", "run --seconds 1 --threshold 99999999999999999999", "--threshold"),
    C("range", "run --seconds 1 --exposure strobe:1e-300", "--exposure"),
    C("range", "run --seconds 1 --exposure strobe:1e300", "--exposure"),
    C("range", "run --seconds 1 --exposure strobe:nan", "--exposure"),
    C("range", "run --seconds 1 --exposure strobe:-5", "--exposure"),
    C("range", "run --seconds 1 --exposure shutter:nan", "--exposure"),
    C("range", "run --seconds 1 --exposure shutter:1e-300", "--exposure"),
    C("range", "run --seconds 1 --exposure shutter:1e300", "--exposure"),
    C("range", "run --plan gait6 --seconds 1 --strategy tracking --points-per-field 1000000000000",
      "--points-per-field"),
    C("range", "run --plan gait6 --seconds 1 --strategy systematic --region 0:1000000000:0:10",
      "--region"),
    C("range", "run --plan gait6 --seconds 1 --strategy systematic --region 10:5:0:10", "--region"),
    C("range", "run --plan gait6 --seconds 1 --strategy systematic --region -5:10:0:10",
      "--region"),
    C("range", "render --trace t.npz --scale 1e-6 --out r", "--scale"),
    C("range", "render --trace t.npz --scale 1e300 --out r", "--scale"),
    C("range", "render --trace t.npz --fps 1e-9 --out r.gif", "--fps"),
    C("range", "render --trace t.npz --fps 1e300 --out r.gif", "--fps"),
    C("range", "render --trace t.npz --fields 0:1000000000000 --out r", "--fields"),
    C("range", "render --trace t.npz --seed 99999999999999999999999 --out r", "--seed"),
    C("range", "render --trace t.npz --exposure strobe:1e-300 --out r", "--exposure"),
    C("range", "gait --seconds 1e300 --out g.npz", "--seconds"),
    C("range", "gait --seconds 1 --stride 1e-9 --out g.npz", "--stride"),
    C("range", "gait --seconds 1 --stride 1e9 --out g.npz", "--stride"),
    C("range", "gait --seconds 1 --marker-diameter 50 --out g.npz", "--marker-diameter"),
    C("range", "gait --seconds 1 --marker-diameter 1e-9 --out g.npz", "--marker-diameter"),
    C("range", "gait --seconds 1 --belt-speed 1e300 --out g.npz", "--belt-speed"),
    C("range", "gait --seconds 1 --drift 1e300 --out g.npz", "--drift"),
    C("range", "gait --seconds 1 --variability 1e300 --out g.npz", "--variability"),
    C("range", "gait --seconds 1 --picture-height 1e300 --out g.npz", "--picture-height"),
    C("range", "gait --seconds 1 --picture-height 1e-9 --out g.npz", "--picture-height"),
    C("range", "gait --seconds 1 --reflections 1000000000 --out g.npz", "--reflections"),
    C("range", "gait --seconds 1 --noise 1e300 --out g.npz", "--noise"),
    C("range", "gait --seconds 1 --fine-rate 1000000000 --out g.npz", "--fine-rate"),
    C("range", "gait --seconds 1 --fine-rate 0 --out g.npz", "--fine-rate"),
    C("range", "gait --seconds 1 --seed 99999999999999999999999 --out g.npz", "--seed"),
    C("range", "gait --seconds 1 --hide thigh:0-1e300 --out g.npz", "--hide"),
    C("range", "gait --seconds 1 --tilt thigh:1e300 --out g.npz", "--tilt"),
    C("range", "gait --seconds 1 --tilt thigh:45:1e300 --out g.npz", "--tilt"),
    C("range", "gait --seconds 1 --marker-diameter 0.2 --picture-height 0.15 --out g.npz",
      "--marker-diameter"),
    C("range", "gait --seconds 1 --marker-diameter 0.002 --picture-height 10 --out g.npz",
      "--marker-diameter"),
    C("range", "gait --seconds 1 --hide thigh:-5-1 --out g.npz", "--hide"),
    C("range", "import w.csv --out o.npz --marker-diameter 0.19 --picture-height 0.2",
      "--marker-diameter"),
    C("range", "import w.csv --out o.npz --picture-height 0.1", "--picture-height"),
    C("range", "import w.csv --out o.npz --max-gap 1000000000000", "--max-gap"),
    C("range", "import w.csv --out o.npz --marker-diameter 1e300", "--marker-diameter"),
    C("range", "import w.csv --out o.npz --picture-height 1e-300", "--picture-height"),
    C("range", "import w.csv --out o.npz --picture-height 1e300", "--picture-height"),
    C("range", "reproduce --quick --seed -1 --only budget --out rep", "--seed"),
    C("range", "reproduce --quick --seed 99999999999999999999999 --only budget --out rep",
      "--seed"),
    # 3. cost strings
    C("range", "plan check gait6 --cost probe=1e300", "probe"),
    C("range", "plan check gait6 --cost probe=1e-300", "probe"),
    C("range", "plan check gait6 --cost probe=-1", "probe"),
    C("range", "plan check gait6 --cost probe=nan", "probe"),
    C("range", "plan check gait6 --cost centre=inf", "centre"),
    C("range", "plan check gait6 --cost centre=1e9", "centre"),
    C("range", "run --seconds 1 --cost pixel=1e300", "pixel"),
    C("range", "render --trace t.npz --out r --cost arc_point=1e300", "arc_point"),
    C("range", "reproduce --quick --only budget --out rep --cost probe=1e300", "probe"),
    C("range", "reproduce --quick --only budget --out rep --jobs 0", "--jobs"),
    C("range", "reproduce --quick --only budget --out rep --jobs 65", "--jobs"),
    C("range", "reproduce --quick --only budget --out rep --jobs 1.5", "--jobs"),
    # 3. plans
    C("range", "plan check big.toml", "height", {"big.toml": plan_text(rect(height="1e6", width="1e6"))}),
    C("range", "plan check big.toml", "height", {"big.toml": plan_text(rect(height="1e300"))}),
    C("range", "plan check big.toml", "width", {"big.toml": plan_text(rect(width="1e7"))}),
    C("range", "plan check big.toml", "outer_radius", {"big.toml": plan_text(arc(outer_radius="1e7"))}),
    C("range", "plan check big.toml", "inner_radius",
      {"big.toml": plan_text(arc(inner_radius="1e300", outer_radius="1e301"))}),
    C("range", "plan check big.toml", "length", {"big.toml": plan_text(tri(length="1e9"))}),
    C("range", "plan check big.toml", "angle", {"big.toml": plan_text(tri(angle="1e300"))}),
    C("range", "plan check big.toml", "direction", {"big.toml": plan_text(tri(direction="1e300"))}),
    C("range", "plan check big.toml", "skip_rows", {"big.toml": plan_text(tri(skip_rows="1000000000000"))}),
    C("range", "plan check big.toml", "max_distance", {"big.toml": plan_text(tri(max_distance="1e300"))}),
    C("range", "plan check big.toml", "start_angle", {"big.toml": plan_text(arc(start_angle="-1e300"))}),
    C("range", "plan check big.toml", "picture.rows",
      {"big.toml": plan_text(top="picture = { rows = 1000000000, cols = 1000000000 }")}),
    C("range", "run --plan big.toml --strategy systematic --seconds 0.02", "picture.rows",
      {"big.toml": plan_text(top="picture = { rows = 1000000000, cols = 1000000000 }")}),
    C("range", "plan check big.toml", "marker_diameter", {"big.toml": plan_text(top="marker_diameter = 1e300")}),
    C("range", "plan check big.toml", "marker_diameter", {"big.toml": plan_text(top="marker_diameter = 1e-300")}),
    C("range", "plan check big.toml", "offset",
      {"big.toml": plan_text().replace("offset = [40, 150]", "offset = [1e308, 1e308]")}),
    C("range", "plan check big.toml", "spacing", {"big.toml": plan_text(defaults="spacing = 1e-9\nallow_sparse = true")}),
    C("range", "plan check big.toml", "spacing", {"big.toml": plan_text(defaults="spacing = 1e9\nallow_sparse = true")}),
    C("range", "plan check big.toml", "exclusion_radius", {"big.toml": plan_text(defaults="exclusion_radius = 1e300")}),
    C("range", "plan check big.toml", "anchor_range",
      {"big.toml": plan_text(rect(anchor_range="{ rows = [-1e308, 1e308], cols = [0, 10] }"))}),
    C("range", "run --trace t.npz --plan big.toml", "height",
      {"big.toml": plan_text(rect(height="1e6", width="1e6"))}),
    C("range", "render --trace t.npz --plan big.toml --out r", "outer_radius",
      {"big.toml": plan_text(arc(outer_radius="1e7"))}),
    # 4. decompression bombs and members larger than the header allows
    C("bomb", f"{RUN}", "t.npz", {"t.npz": bomb_trace("junk")}, ident="bomb: extra key of 4e9 zeros"),
    C("bomb", f"{RUN}", "t.npz", {"t.npz": bomb_trace("m_row", "<f8")}, ident="bomb: m_row of 4e9 bytes"),
    C("bomb", f"{RUN}", "t.npz", {"t.npz": bomb_trace("header")}, ident="bomb: header of 4e9 bytes"),
    C("bomb", "render --trace t.npz --out r", "t.npz", {"t.npz": bomb_trace("x_brightness", "<f8")},
      ident="bomb: render, x_brightness of 4e9 bytes"),
    C("bomb", f"{RUN}", "t.npz", {"t.npz": small_lie("m_col", (10**12,))}, ident="lie: m_col claims 1e12"),
    C("bomb", f"{RUN}", "t.npz", {"t.npz": small_lie("t_ns", (10**11,), "<i8")}, ident="lie: t_ns claims 1e11"),
    C("bomb", f"{RUN}", "t.npz", {"t.npz": small_lie("field_centres", (10**6, 10**6, 2))},
      ident="lie: field_centres claims 1e12"),
    # 5. trace headers and values
    C("header", RUN, "background", {"t.npz": bad_trace(_set("background", None))}),
    C("header", RUN, "background", {"t.npz": bad_trace(_set("background", "dark"))}, ident="background str"),
    C("header", RUN, "background", {"t.npz": bad_trace(_set("background", 1e300))}, ident="background 1e300"),
    C("header", RUN, "background", {"t.npz": bad_trace(_set("background", float("nan")))}, ident="background nan"),
    C("header", RUN, "camera", {"t.npz": bad_trace(_set("camera", [1]))}, ident="camera [1]"),
    C("header", "render --trace t.npz --out r", "camera", {"t.npz": bad_trace(_set("camera", [1]))},
      ident="render camera [1]"),
    C("header", RUN, "noise_sigma", {"t.npz": bad_trace(_set("camera", {"noise_sigma": 1e300}))}),
    C("header", RUN, "noise_sigma", {"t.npz": bad_trace(_set("camera", {"noise_sigma": "a"}))}, ident="noise str"),
    C("header", RUN, "noise_sigma", {"t.npz": bad_trace(_set("camera", {"noise_sigma": -1}))}, ident="noise -1"),
    C("header", RUN, "marker_names", {"t.npz": bad_trace(_set("marker_names", [1, 2, 3, 4, 5, 6]))}),
    C("header", RUN, "marker_names", {"t.npz": bad_trace(_set("marker_names", ["a"] * 6))}, ident="dup names"),
    C("header", RUN, "marker_names", {"t.npz": bad_trace(_set("marker_names", "trochanter"))}, ident="names str"),
    C("header", RUN, "marker_names", {"t.npz": bad_trace(_set("marker_names", [""] + list(MARKERS[1:])))},
      ident="empty name"),
    C("header", RUN, "extra_names", {"t.npz": bad_trace(_set("extra_names", [None]))}, ident="extra None"),
    C("header", RUN, "n_fields", {"t.npz": bad_trace(_set("n_fields", "ten"))}, ident="n_fields str"),
    C("header", RUN, "n_fields", {"t.npz": bad_trace(_set("n_fields", 10**15))}, ident="n_fields 1e15"),
    C("header", RUN, "n_fields", {"t.npz": bad_trace(_set("n_fields", 7))}, ident="n_fields wrong"),
    C("header", RUN, "fine_step_ns", {"t.npz": bad_trace(_set("fine_step_ns", -3))}, ident="fine_step -3"),
    C("header", RUN, "scene", {"t.npz": bad_trace(_set("scene", "gait"))}, ident="scene str"),
    C("header", RUN, "seed", {"t.npz": bad_trace(_set("seed", "x"))}, ident="seed str"),
    C("header", RUN, "version", {"t.npz": bad_trace(_set("version", 2))}, ident="version 2"),
    C("header", RUN, "t.npz", {"t.npz": bad_trace(lambda h: b"[1, 2]")}, ident="header a list"),
    C("header", RUN, "t.npz", {"t.npz": bad_trace(lambda h: b"\xff\xfe{}")}, ident="header not utf8"),
    C("header", RUN, "m_tilt_deg", {"t.npz": bad_trace(m_tilt_deg=_put("m_tilt_deg", (0, 0), np.nan))}),
    C("header", RUN, "m_tilt_deg", {"t.npz": bad_trace(m_tilt_deg=_put("m_tilt_deg", (0, 0), 1e300))},
      ident="tilt 1e300"),
    C("header", RUN, "m_diameter", {"t.npz": bad_trace(m_diameter=_put("m_diameter", (0, 0), 1e300))}),
    C("header", RUN, "m_diameter", {"t.npz": bad_trace(m_diameter=_put("m_diameter", (0, 0), -4))},
      ident="diameter -4"),
    C("header", RUN, "m_row", {"t.npz": bad_trace(m_row=_put("m_row", (0, 0), 1e300))}),
    C("header", RUN, "m_col", {"t.npz": bad_trace(m_col=_put("m_col", (3, 1), -1e300))}),
    C("header", RUN, "m_brightness", {"t.npz": bad_trace(m_brightness=_put("m_brightness", (0, 0), np.nan))}),
    C("header", RUN, "m_brightness", {"t.npz": bad_trace(m_brightness=_put("m_brightness", (0, 0), 1e300))},
      ident="brightness 1e300"),
    C("header", RUN, "m_tilt_axis_deg",
      {"t.npz": bad_trace(m_tilt_axis_deg=_put("m_tilt_axis_deg", (0, 0), np.inf))}),
    C("header", RUN, "t_ns", {"t.npz": bad_trace(t_ns=lambda a: a[::-1].copy())}, ident="t_ns reversed"),
    C("header", RUN, "field_centres",
      {"t.npz": bad_trace(field_centres=_put("field_centres", (0, 0, 0), 1e300))}),
    C("header", RUN, "field_row", {"t.npz": bad_trace(field_row=None)}, ident="field_row missing"),
    C("header", RUN, "m_visible", {"t.npz": bad_trace(m_visible=lambda a: a.astype(np.float64))},
      ident="m_visible float"),
    # 6. failures while saving
    C("write", "gait --seconds 0.1 --out /sys/g.npz", "/sys/g.npz"),
    C("write", "gait --seconds 0.1 --out /proc/g.npz", "/proc/g.npz"),
    C("write", "import w.csv --out /sys/w.npz", "/sys/w.npz"),
    C("write", "render --trace t.npz --fields 0:2 --out /sys/r.gif", "/sys/r.gif"),
    C("write", "render --trace t.npz --fields 0:2 --out /sys/r", "/sys/r"),
    C("write", "run --seconds 0.1 --log /sys/run.log", "/sys/run.log"),
    C("write", "reproduce --quick --only budget --out /sys/rep", "/sys/rep"),
    C("write", "gait --seconds 0.1 --out t.npz/g.npz", "t.npz"),
    # 7. degenerate data
    C("degenerate", "import one.csv --out o.npz", "one.csv",
      {"one.csv": _csv_walk(fn=lambda k, i, xyz: [5.0, 5.0, 5.0])}, ident="import every marker at one point"),
    C("degenerate", "import huge.csv --out o.npz", "huge.csv",
      {"huge.csv": _csv_walk(fn=lambda k, i, xyz: [1e300, xyz[1], xyz[2]] if k == 7 else xyz)},
      ident="import a coordinate of 1e300"),
    C("degenerate", "import huge.csv --out o.npz", "huge.csv",
      {"huge.csv": _csv_walk(fn=lambda k, i, xyz: [x * 1e290 for x in xyz])}, ident="import coordinates ~1e300"),
    C("degenerate", "import w.csv --axes x,z --out o.npz", "--axes", ident="import --axes x,z flat Z"),
    C("degenerate", "import flat.csv --axes x,y --out o.npz", "flat.csv",
      {"flat.csv": _csv_walk(fn=lambda k, i, xyz: [xyz[0], 0.0, xyz[2]])}, ident="import flat Y"),
    C("degenerate", "import long.csv --out o.npz", "long.csv",
      {"long.csv": _csv_walk(n=3, rate=1e-9)}, ident="import frames 1e9 s apart"),
    C("degenerate", "import dense.csv --out o.npz", "dense.csv",
      {"dense.csv": _csv_walk(n=3, rate=1e10)}, ident="import frames 0.1 ns apart"),
    C("degenerate", "import rate.trc --out o.npz", "rate.trc",
      {"rate.trc": _trc(rate="1e300")}, ident="import TRC DataRate 1e300"),
    C("degenerate", "import frames.trc --out o.npz", "frames.trc",
      {"frames.trc": _trc(frames="1000000000000")}, ident="import TRC NumFrames 1e12"),
    C("degenerate", "import units.trc --out o.npz", "units.trc",
      {"units.trc": _trc(units="furlongs")}, ident="import TRC units furlongs"),
    C("degenerate", "import nan.csv --out o.npz", "nan.csv",
      {"nan.csv": _csv_walk(fn=lambda k, i, xyz: ["", "", ""])}, ident="import all missing"),
    C("degenerate", "import empty.csv --out o.npz", "empty.csv", {"empty.csv": b""}),
    C("degenerate", "import junk.c3d --out o.npz", "junk.c3d", {"junk.c3d": b"\x00" * 4000}),
    C("degenerate", "import head.c3d --out o.npz", "head.c3d", {"head.c3d": b"\x02\x50" + b"\x00" * 510},
      ident="import C3D header only"),
    C("degenerate", "import one.c3d --out o.npz", "one.c3d",
      {"one.c3d": _c3d(fn=lambda k, i, xyz: [5.0, 5.0, 5.0])}, ident="import C3D every marker at one point"),
    C("degenerate", "import far.c3d --out o.npz", "far.c3d",
      {"far.c3d": _c3d(fn=lambda k, i, xyz: [1e30, xyz[1], xyz[2]] if k == 3 else xyz)},
      ident="import C3D a coordinate of 1e30 mm"),
    C("degenerate", "import flat.c3d --axes x,y --out o.npz", "--axes",
      {"flat.c3d": _c3d(fn=lambda k, i, xyz: [xyz[0], 0.0, xyz[2]])}, ident="import C3D flat Y axis"),
    C("degenerate", "import fast.c3d --out o.npz", "fast.c3d", {"fast.c3d": _c3d(rate=1e6)},
      ident="import C3D at 1 MHz"),
    C("degenerate", "import short.c3d --out o.npz", "short.c3d", {"short.c3d": _c3d(n=1)},
      ident="import C3D of one frame"),
    C("degenerate", "import other.c3d --out o.npz", "other.c3d",
      {"other.c3d": _c3d(labels=("A", "B", "C", "D", "E", "F"))}, ident="import C3D unknown labels"),
    C("degenerate", RUN, "t.npz", {"t.npz": bad_trace(
        _set("n_fields", 0), field_t_ns=np.zeros(0, np.int64), field_row=np.zeros((0, 6)),
        field_col=np.zeros((0, 6)), field_centres=np.zeros((0, 6, 2)))}, ident="run a zero-field trace"),
    C("degenerate", "render --trace t.npz --out r", "t.npz", {"t.npz": bad_trace(
        _set("n_fields", 0), field_t_ns=np.zeros(0, np.int64), field_row=np.zeros((0, 6)),
        field_col=np.zeros((0, 6)), field_centres=np.zeros((0, 6, 2)))}, ident="render a zero-field trace"),
    C("degenerate", "run --trace t.npz --seconds 0.1", "t.npz", {"t.npz": bad_trace(
        _set("marker_names", []), m_row=np.zeros((1051, 0)), m_col=np.zeros((1051, 0)),
        m_diameter=np.zeros((1051, 0)), m_tilt_deg=np.zeros((1051, 0)),
        m_tilt_axis_deg=np.zeros((1051, 0)), m_brightness=np.zeros((1051, 0)),
        m_visible=np.zeros((1051, 0), bool), field_row=np.zeros((10, 0)),
        field_col=np.zeros((10, 0)), field_centres=np.zeros((10, 0, 2)))}, ident="run a trace without markers"),
    # 8. messages that help
    C("message", "plan check latin.toml", "latin.toml", {"latin.toml": 'name = "caf\xe9"\n'.encode("latin-1")}),
    C("message", "run --trace t.npz --plan latin.toml", "latin.toml",
      {"latin.toml": 'name = "caf\xe9"\n'.encode("latin-1")}, ident="run plan not UTF-8"),
    C("message", "plan check many.toml", "many.toml", {"many.toml": many_matrices(10_000)}),
    C("message", "plan check long.toml", "long.toml", {"long.toml": plan_text(top="description = 5").replace(
        'name = "bad"', 'name = "' + "x" * 100_000 + '"')}, ident="plan long name, bad description"),
    C("message", "plan check list.toml", "list.toml",
      {"list.toml": plan_text(rect(height="[" + ",".join(["1"] * 20_000) + "]"))}, ident="plan huge list"),
    C("message", "import w.csv --out o.npz --map-file latin.toml", "latin.toml",
      {"latin.toml": '[map]\ntrochanter = "caf\xe9"\n'.encode("latin-1")}),
    C("message", "import w.csv --out o.npz --map-file bad.toml", "bad.toml", {"bad.toml": b"[map\n"}),
    C("message", ["import", "w.csv", "--out", "o.npz", "--map", "trochanter=" + "L" * 100_000],
      "trochanter", ident="import --map with a 100 kB label"),
    C("message", ["plan", "check", "gait6", "--cost", "probe=" + "9" * 100_000], "probe",
      ident="--cost with a 100 kB number"),
    C("message", ["run", "--seconds", "1", "--cost", "x" * 100_000 + "=1"], "--cost",
      ident="--cost with a 100 kB name"),
    C("message", ["render", "--trace", "t.npz", "--out", "r", "--fields", "a" * 100_000], "--fields",
      ident="--fields of 100 kB"),
    C("message", ["run", "--seconds", "1", "--exposure", "strobe:" + "1" * 100_000], "--exposure",
      ident="--exposure of 100 kB"),
    C("message", ["run", "--trace", "x" * 5000 + ".npz", "--plan", "gait6"], "--trace",
      ident="--trace with a 5 kB name"),
    C("message", "plan check gait6 --cost probe=0.1,probe=0.2", "probe"),
    C("message", ["run", "--seconds", "1", "--overrun", "o" * 100_000], "--overrun",
      ident="--overrun of 100 kB (an argparse choice)"),
    C("message", "run --seconds 1 --deadline soon", "--deadline"),
    C("message", ["run", "--seconds", "1", "--deadline", "d" * 100_000], "--deadline",
      ident="--deadline of 100 kB (an argparse choice)"),
    C("message", "run --seconds 1 --plan gait6 --deadline race --recovery --dropout 0.01",
      "--deadline"),
    C("message", ["plan", "check", "x" * 100_000 + ".toml"], "xxxx", ident="plan file of 100 kB name"),
    C("message", "plan check nofile.toml", "nofile.toml"),
    C("message", "run --trace w.csv --plan gait6", "w.csv"),
    C("message", "run --trace t.npz --plan gait6 --log .", "--log"),
    # LUTs
    C("lut", "run --seconds 0.1 --lut short.txt", "short.txt", {"short.txt": "0\n" * 255}),
    C("lut", "run --seconds 0.1 --lut long.txt", "long.txt", {"long.txt": "0\n" * 257}),
    C("lut", "run --seconds 0.1 --lut big.txt", "big.txt", {"big.txt": "300\n" * 256}),
    C("lut", "run --seconds 0.1 --lut neg.txt", "neg.txt", {"neg.txt": "-1\n" * 256}),
    C("lut", "run --seconds 0.1 --lut huge.txt", "huge.txt", {"huge.txt": ("9" * 400 + "\n") * 256}),
    C("lut", "run --seconds 0.1 --lut float.txt", "float.txt", {"float.txt": "1e300\n" * 256}),
    C("lut", "run --seconds 0.1 --lut latin.txt", "latin.txt", {"latin.txt": "0\n\xe9\n".encode("latin-1")}),
    C("lut", "run --seconds 0.1 --lut empty.txt", "empty.txt", {"empty.txt": b""}),
    C("lut", "run --seconds 0.1 --lut nofile.txt", "nofile.txt"),
    C("lut", "run --seconds 0.1 --lut .", "--lut"),
    C("lut", "run --seconds 0.1 --lut nan.npy", "nan.npy",
      {"nan.npy": lambda f: _npy_bytes(np.full(256, np.nan))}),
    C("lut", "run --seconds 0.1 --lut sq.npy", "sq.npy", {"sq.npy": lambda f: _npy_bytes(np.zeros((16, 16), np.int64))}),
    C("lut", "run --seconds 0.1 --lut obj.npy", "obj.npy",
      {"obj.npy": lambda f: _npy_bytes(np.array([None] * 256, dtype=object), pickle=True)}),
    C("lut", "run --seconds 0.1 --lut lie.npy", "lie.npy",
      {"lie.npy": lambda f: _npy_header("<i8", (10**12,)) + bytes(64)}),
    C("lut", "run --seconds 0.1 --lut junk.npy", "junk.npy", {"junk.npy": b"not an npy file"}),
    C("lut", "run --seconds 0.1 --lut w.csv --threshold 3", "--lut"),
]


def _npy_bytes(a: np.ndarray, pickle: bool = False) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=pickle)
    return buf.getvalue()


def _materialise(case: Case, base: dict[str, bytes], d: Path) -> None:
    files = dict(base)
    files.update(case.files)
    for name, content in files.items():
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if callable(content):
            content = content(base)
        p.write_bytes(content.encode() if isinstance(content, str) else content)
    if case.setup is not None:
        case.setup(d)


def snapshot(d: Path) -> dict[str, bytes | str]:
    """Every entry under ``d``: file bytes, a symlink's target, or 'dir'."""
    out: dict[str, bytes | str] = {}
    for p in sorted(d.rglob("*")):
        rel = str(p.relative_to(d))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_dir():
            out[rel] = "dir"
        elif not p.is_file():
            out[rel] = f"special {p.stat().st_mode:o}"    # a pipe: never read it
        else:
            out[rel] = p.read_bytes()
    return out


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout("the command ran for more than 20 s")


def check_result(rc, err: str, case_names: str, before: dict, after: dict) -> None:
    """The promise to a user: exit 2, one line naming the culprit, no traceback, nothing lost."""
    assert "Traceback" not in err, err[-2000:]
    assert rc == 2, f"exit {rc}; stderr: {err[-500:]}"
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"{len(lines)} lines: {err[:1000]!r}"
    assert len(lines[0]) <= MAX_LINE, f"line of {len(lines[0])} chars: {lines[0][:300]}..."
    assert case_names in lines[0], f"{case_names!r} not named in: {lines[0]}"
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"files changed, appeared or vanished: {changed}"


def test_corpus_is_large_and_covers_every_class():
    """At least 150 bad inputs, every class represented."""
    classes = {c.cls for c in CASES} | {"signal"}
    assert len(CASES) + len(SUBPROCESS_CASES) >= 150
    assert {"overwrite", "log", "range", "bomb", "header", "write", "degenerate", "message",
            "lut", "signal"} <= classes


@pytest.mark.parametrize("case", CASES, ids=[f"{c.cls}:{c.ident}" for c in CASES])
def test_bad_input(case, base_files, tmp_path, monkeypatch, capsys):
    """One bad input: exit 2, one line naming the file or parameter, every file untouched."""
    _materialise(case, base_files, tmp_path)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(20)
    try:
        try:
            rc = main(case.argv)
        except SystemExit as e:
            rc = e.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    err = capsys.readouterr().err
    check_result(rc, err, case.names, before, snapshot(tmp_path))


# -- cases that need a process of their own: write limits and signals -----------------------------

def _cli(args: list[str], cwd: Path, *, fsize_blocks: int | None = None) -> subprocess.Popen:
    pre = None
    if fsize_blocks is not None:
        def pre():
            import resource
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize_blocks * 1024, fsize_blocks * 1024))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-c", "import sys; from fir.cli.main import main; "
                             "sys.exit(main())", *args], cwd=cwd, env=env, preexec_fn=pre,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


SUBPROCESS_CASES = [
    C("write", "gait --seconds 4 --out g.npz", "g.npz"),
    C("write", "gait --seconds 4 --out old.log", "old.log"),
    C("write", "import long.csv --out o.npz", "o.npz", {"long.csv": lambda f: _csv_walk(n=3000).encode()}),
    C("write", "render --trace t.npz --plan gait6 --fields 0:3 --scale 2 --out r.gif", "r.gif"),
    C("write", "render --trace t.npz --plan gait6 --fields 0:3 --scale 2 --out r", "r"),
    C("write", "run --plan gait6 --seconds 2 --log old.log", "old.log"),
    C("write", "reproduce --quick --only spacing --out rep", "rep"),
]


@pytest.mark.parametrize("case", SUBPROCESS_CASES, ids=[f"{c.cls}:{c.ident}" for c in SUBPROCESS_CASES])
def test_write_limit(case, base_files, tmp_path):
    """With a 20 kB limit on file size (``ulimit -f 20``): one line, exit 2, nothing half-written."""
    _materialise(case, base_files, tmp_path)
    before = snapshot(tmp_path)
    p = _cli(case.argv, tmp_path, fsize_blocks=20)
    try:
        _, err = p.communicate(timeout=120)
    finally:
        p.kill()
    check_result(p.returncode, err, case.names, before, snapshot(tmp_path))


SIGNAL_CASES = [
    ("run --plan gait6 --seconds 600 --log old.log", signal.SIGINT, 130),
    ("run --plan gait6 --seconds 600 --log old.log", signal.SIGTERM, 143),
    ("render --trace long.npz --plan gait6 --fields 0:1500 --out old.gif", signal.SIGINT, 130),
    ("render --trace long.npz --plan gait6 --fields 0:1500 --out old.gif", signal.SIGTERM, 143),
]


@pytest.fixture(scope="module")
def long_trace(tmp_path_factory) -> bytes:
    """A 30 s trace (1500 fields): long enough that a render is still going when signalled."""
    from vme_sim.scene.gait import GaitScene
    from vme_sim.scene.trace import record_trace, save_trace
    d = tmp_path_factory.mktemp("long")
    save_trace(record_trace(GaitScene(seed=0), 1500, fine_rate_hz=50), d / "long.npz")
    return (d / "long.npz").read_bytes()


@pytest.mark.parametrize("argv,sig,code", SIGNAL_CASES,
                         ids=[f"signal:{s.name}:{a.split()[0]}" for a, s, _ in SIGNAL_CASES])
def test_signal(argv, sig, code, base_files, long_trace, tmp_path):
    """A signal while writing: exit 130 (SIGINT) or 143 (SIGTERM), temp file gone, old file intact."""
    files = dict(base_files, **{"long.npz": long_trace, "old.gif": b"GIF89a an earlier render"})
    for name, content in files.items():
        (tmp_path / name).write_bytes(content)
    before = snapshot(tmp_path)
    p = _cli(argv.split(), tmp_path)
    try:
        # wait until the output's temp file exists (the command is past its checks and
        # writing), or a few seconds: a GIF is drawn in memory and written only at the end
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not any(
                e.name.startswith(".old.") for e in tmp_path.iterdir()):
            time.sleep(0.05)
        time.sleep(0.3)
        p.send_signal(sig)
        _, err = p.communicate(timeout=180)
    finally:
        p.kill()
    assert p.returncode == code, f"exit {p.returncode}; stderr: {err[-500:]}"
    assert "Traceback" not in err and len(err.splitlines()) == 1, err[-1000:]
    after = snapshot(tmp_path)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"files changed, appeared or vanished: {changed}"


def test_documented_ranges_are_the_checked_ones():
    """docs/design.md holds the range tables exactly as the parsers' tables print them."""
    from fir.cli.ranges import ranges_markdown
    assert ranges_markdown() in (ROOT / "docs" / "design.md").read_text(encoding="utf-8")


def test_help_shows_each_range():
    """--help of each command shows the range of each ranged option."""
    from fir.cli.common import FLAG_RANGES
    from fir.cli.main import build_parser
    parser = build_parser()
    shown = ""
    sub = next(a for a in parser._actions if hasattr(a, "choices") and a.choices)
    for name in ("run", "gait", "import", "render", "reproduce"):
        shown += sub.choices[name].format_help()
    plan = sub.choices["plan"]
    plan_sub = next(a for a in plan._actions if hasattr(a, "choices") and a.choices)
    shown += plan_sub.choices["optimise"].format_help()
    for flag, r in FLAG_RANGES.items():
        if flag.startswith("--"):
            assert flag in shown and r.text() in " ".join(shown.split()), flag


def test_a_swallowed_signal_still_ends_the_command(monkeypatch, capsys):
    """A command that swallows the Stopped of a SIGINT (as a library's destructor would) still
    ends with exit 130 and one line, not 0."""
    import fir.cli.plan as plan_cmd
    from vme_sim.files import Stopped

    def swallowing(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except Stopped:
            pass
        return 0
    monkeypatch.setattr(plan_cmd, "_run", swallowing)
    assert main(["plan", "check", "gait6"]) == 130
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "interrupted" in err


def test_output_piped_into_head_is_not_an_error(tmp_path):
    """`fir-rig run ... | head -1`: the reader going away ends the command quietly with exit 0
    (a broken pipe is an OSError, but not a file the user named)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run(f"'{sys.executable}' -c 'import sys; from fir.cli.main import main; "
                       f"sys.exit(main())' run --seconds 0.2 | head -1", shell=True, cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120,
                       executable="/bin/bash")
    assert p.stdout.startswith("fir-rig run:") and p.stderr == ""
