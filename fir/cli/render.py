"""``fir-rig render``: draw the digitised fields of a trace, with the probes and centres of a plan.

The fields are made by the real rig (:class:`vme_sim.rig.Rig`: camera,
Digimax-7, Framestore-7 and 68000 host) playing the trace back
(:class:`vme_sim.scene.trace.TraceScene`).  With ``--plan`` the plan runs on
every field through a :class:`fir.render.RecordingPort` wrapped round the
host's port, which forwards every call unchanged and remembers the points
read; costs, times and results are those of an unrecorded run.  Each field
is drawn with :func:`fir.render.draw_field`, into a folder of PNG files
(``field_00000.png``, ... named by field number) or an animated GIF.

The pixels drawn are those the rig stored (:meth:`Rig.render` makes field
``k`` again exactly: the camera's noise and jitter are seeded by the field
number).  In the rig's default overrun mode, ``abandon``, no analysis reads
past its deadline, so what the program read is what is drawn.

Output is written whole or not at all: a GIF through
:func:`vme_sim.files.atomic_path`, a folder into a hidden sibling folder
renamed at the end.  An existing folder is replaced only if it holds nothing
but ``field_*.png`` files (an earlier render).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2 and Fig. 4.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, Iterator

from vme_sim.camera import Camera
from vme_sim.files import atomic_dir, atomic_path, check_writable
from vme_sim.rig import FieldRecord, Rig
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_COLS, FIELD_NS, FIELD_ROWS, FIELDS_PER_S

from ..render import RecordingPort, draw_field, probe_groups
from .common import (FLAG_RANGES, UsageError, add_cost_option, cost_table, progress, range_text,
                     ranged)
from .fir_options import add_plan_arguments, build_fir_program, load_trace_scene
from .run import EXPOSURE_HELP, parse_exposure

__all__ = ["register", "command", "parse_fields", "MAX_GIF_FRAMES", "DEFAULT_SECONDS",
           "BARE_PAGE_PLAN", "RenderedField", "rendered_fields", "render_scene", "scene_name",
           "render_rig", "field_title"]

MAX_GIF_FRAMES: int = 1500
"""Most fields one GIF may hold (30 s of video); longer renders go to a folder of PNGs."""

DEFAULT_SECONDS: float = 2.0
"""Fields drawn when ``--fields`` is not given: the first 2 s (100 fields), or fewer."""

BARE_PAGE_PLAN: str = "gait6"
"""The plan of ``render --html`` without ``--trace`` and ``--plan``: the synthetic scene's own."""

_FIG_IN = (5.75, 3.85)      # figure (w, h) in inches at dpi 100 * scale
_AX_RECT = (0.095, 0.115, 0.668, 0.748)   # axes: 384 x 288 display px at scale 1
_PNG_RE = re.compile(r"^field_\d{5,}\.png$")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".mp4", ".avi", ".mov", ".svg", ".pdf")


def register(subparsers: Any) -> None:
    """Add the ``render`` command."""
    p = subparsers.add_parser(
        "render", help="draw the digitised fields of a trace with a plan's probes and centres",
        description="Play a trace through the emulated rig (camera, Digimax-7, Framestore-7, "
                    "68000) and draw every field as it was stored: black field, white markers; "
                    "with --plan, a coloured dot for every matrix point scanned (one colour a "
                    "matrix), a cross at every centre found, the true centres faintly and a ring "
                    "at every marker missed, as in the paper's Fig. 4.  Output: a folder of PNG "
                    "files (one a field), an animated GIF (--out ending in .gif), or with "
                    "--html one self-contained page that steps through each field's probes "
                    "against the 20 ms clock.")
    p.add_argument("--trace", default=None, metavar="FILE",
                   help="trace file (.npz) made by 'fir-rig gait' or 'fir-rig import'; without "
                        "it, the synthetic gait scene that 'fir-rig run --plan' films (seed "
                        "--seed), and for --html the plan gait6 unless --plan is given")
    add_plan_arguments(p)
    p.add_argument("--fields", default=None, metavar="A:B",
                   help="fields A to B-1 (numbered from 0; 'A:' to the end of the trace, ':B' "
                        "from 0, 'A' one field); default the first 2 s (0:100), of the trace or "
                        "of the synthetic scene")
    add_cost_option(p)
    p.add_argument("--exposure", default="interline", metavar="KIND", help=EXPOSURE_HELP)
    p.add_argument("--seed", type=ranged("--seed"), default=0, metavar="N",
                   help="seed of the camera's noise, when the trace records noise (default 0)")
    p.add_argument("--out", default=None, metavar="FILE.gif|DIR",
                   help="an animated GIF (a name ending in .gif) or a folder for one PNG a "
                        "field (default: folder 'render')")
    p.add_argument("--html", default=None, metavar="FILE.html",
                   help="instead of images, one self-contained page to open in a browser: "
                        "play, pause and scrub the fields and, in each, its probes in order "
                        "against the 20 ms clock (needs --plan)")
    p.add_argument("--fps", type=ranged("--fps"), default=10.0, metavar="N",
                   help=f"GIF frames a second, {range_text('--fps')} (default 10: five times slower than "
                        "the rig's 50 fields a second)")
    p.add_argument("--scale", type=ranged("--scale"), default=1.0, metavar="N",
                   help=f"image size: N screen pixels a field pixel, {range_text('--scale')} (default 1: "
                        f"{round(_FIG_IN[0] * 100)} x {round(_FIG_IN[1] * 100)} pixels)")
    p.add_argument("--chords", action="store_true",
                   help="also draw the pixels the centre finder read (Fig. 3 chords)")
    p.set_defaults(func=command)


# -- options ----------------------------------------------------------------------------

def parse_fields(text: str | None, n_fields: int | None) -> tuple[int, int]:
    """Fields ``(start, stop)`` of ``--fields`` for a trace of ``n_fields`` fields.

    ``"A:B"`` is A to B-1, ``"A:"`` to the end, ``":B"`` from 0, ``"A"`` one
    field; ``None`` gives the first :data:`DEFAULT_SECONDS` (or the whole
    trace if shorter).  ``n_fields`` None is a scene without an end (the
    synthetic gait scene): ``"A:"`` is refused and B may reach the longest
    run, ``--seconds``' upper end.

    Raises
    ------
    UsageError
        For text that is not of that form, an empty range, or a range that
        goes beyond the trace.
    """
    endless = n_fields is None
    if endless:
        n_fields = round(FLAG_RANGES["--seconds"].hi * FIELDS_PER_S)
    if text is None:
        return 0, min(n_fields, round(DEFAULT_SECONDS * FIELDS_PER_S))
    t = text.strip()
    a_text, sep, b_text = t.partition(":")
    if endless and sep and not b_text.strip():
        raise UsageError(f"--fields {text!r}: the synthetic scene has no end; give A:B")
    try:
        a = int(a_text) if a_text.strip() else 0
        if sep:
            b = int(b_text) if b_text.strip() else n_fields
        else:
            b = a + 1
    except ValueError:
        raise UsageError(f"--fields {text!r}: expected A:B with whole field numbers, "
                         f"e.g. 0:100") from None
    if a < 0 or b < 0:
        raise UsageError(f"--fields {text!r}: field numbers must not be negative")
    if b <= a:
        raise UsageError(f"--fields {text!r}: no fields (A:B draws fields A to B-1; B must be "
                         f"greater than A)")
    if b > n_fields:
        if endless:
            raise UsageError(f"--fields {text!r}: at most {n_fields} fields "
                             f"({range_text('--seconds')} of video)")
        raise UsageError(f"--fields {text!r}: the trace has {n_fields} fields (0 to "
                         f"{n_fields - 1})")
    return a, b


def _output_kind(out: str) -> str:
    p = Path(out)
    if p.suffix.lower() == ".gif":
        return "gif"
    if p.suffix.lower() in _IMAGE_SUFFIXES:
        raise UsageError(f"--out {out}: give an animated .gif or a folder for PNG files")
    return "dir"


def _check_dir_out(out: str) -> Path:
    p = Path(out)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"--out: {p}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"--out: {p}: folder {parent} is not writable")
    if p.exists() or p.is_symlink():
        if not p.is_dir() or p.is_symlink():
            raise UsageError(f"--out: {p} exists and is not a folder")
        others = [e.name for e in p.iterdir() if not _PNG_RE.match(e.name)]
        if others:
            raise UsageError(f"--out: {p} exists and holds other files than an earlier render "
                             f"({others[0]}); choose a new folder")
    return p


# -- the frames ---------------------------------------------------------------------------

class RenderedField:
    """One field ready to draw: its record, its stored pixels and what the program read.

    Attributes
    ----------
    record : FieldRecord
    image : ndarray of uint8, shape (256, 384)
        The field as stored.
    recording : RecordingPort or None
        The points read (None without a plan).
    """

    __slots__ = ("record", "image", "recording")

    def __init__(self, record: FieldRecord, image, recording: RecordingPort | None) -> None:
        self.record = record
        self.image = image
        self.recording = recording


def rendered_fields(rig: Rig, program: Any, start: int, stop: int,
                    recorder: type = RecordingPort) -> Iterator[RenderedField]:
    """Run ``program`` (or nothing) on fields 0..stop-1; yield fields start..stop-1 to draw.

    Fields before ``start`` are analysed too (a tracking strategy carries its
    state from field to field, so the drawn fields are those of a run from 0)
    but not recorded.  ``recorder`` wraps the port of each recorded field (a
    :class:`fir.render.RecordingPort` or a subclass).
    """
    recordings: dict[int, RecordingPort] = {}

    def recorded(port, info):
        if program is None:
            return {}
        if info.index < start:
            return program(port, info)
        rp = recorder(port)
        recordings[info.index] = rp
        return program(rp, info)

    for rec in rig.run(recorded, stop):
        rp = recordings.pop(rec.field, None)
        if rec.field >= start:
            yield RenderedField(rec, rig.render(rec.field), rp)


def render_scene(args: argparse.Namespace) -> Any:
    """What is drawn: the trace of ``--trace``, or the synthetic gait scene of ``--seed``."""
    if args.trace is not None:
        return load_trace_scene(args.trace)
    return GaitScene(seed=args.seed)


def scene_name(args: argparse.Namespace) -> str:
    """The scene in words, for titles: the trace's file name or the synthetic scene's seed."""
    if args.trace is not None:
        return Path(args.trace).name
    return f"the synthetic gait scene (seed {args.seed})"


def render_rig(args: argparse.Namespace, scene: Any, costs: Any, exposure: Any) -> Rig:
    """The rig that plays the trace: its camera with the trace's noise, the cost table, the seed."""
    try:
        camera = Camera(exposure=exposure, noise=float(getattr(scene, "noise_sigma", 0.0)))
    except (ValueError, TypeError) as exc:
        raise UsageError(f"--trace: {args.trace}: {exc}") from None
    return Rig(scene, camera=camera, costs=costs, seed=args.seed)


def field_title(record: FieldRecord, budget_probes: int, plan_name: str | None = None) -> str:
    """Two title lines: field, time and parity; probes and time used against the budget."""
    ms = record.start_ns / 1e6
    line1 = f"field {record.field}  t = {ms:.0f} ms  (parity {record.parity})"
    if plan_name is None:
        return line1
    used = record.time_used_ns / 1e6
    line2 = (f"{plan_name}: {record.probes} of {budget_probes} probes, "
             f"{used:.2f} of {FIELD_NS / 1e6:g} ms")
    res = record.result or {}
    if record.skipped:
        line2 = f"{plan_name}: skipped"
    elif record.error:
        line2 += f", {record.error.split(':')[0]}"
    elif res.get("failed"):
        line2 += f", failed: {str(res['failed']).split(':')[0]}"
    elif record.overrun:
        line2 += ", overrun"
    track = res.get("tracking")
    if isinstance(track, dict) and track.get("state"):
        line2 += f", {track['state']}" + (" (stale)" if track.get("stale") else "")
    return line1 + "\n" + line2


def _clear(ax) -> None:
    """Remove the last frame's artists but keep the axes, its ticks and labels (a new frame
    costs a third of a full ``ax.clear()``, which rebuilds every tick)."""
    for a in (*ax.images, *ax.lines, *ax.patches, *ax.texts, *ax.collections):
        a.remove()
    if ax.legend_ is not None:
        ax.legend_.remove()


def _draw(ax, f: RenderedField, program, budget: int, chords: bool) -> None:
    _clear(ax)
    rec = f.record
    plan = program.plan if program is not None else None
    probes = centres = segs = None
    if f.recording is not None:
        probes = probe_groups(f.recording.probe_points(), plan, rec.result)
        centres = (rec.result or {}).get("centres")
        if chords:
            segs = f.recording.chord_segments()
    draw_field(ax, f.image, rec.parity, probes=probes, centres=centres, truth=rec.truth,
               wrong_rows=None if plan is None else plan.marker_diameter / 2,
               diameter_rows=None if plan is None else plan.marker_diameter,
               chords=segs, title=field_title(rec, budget, None if plan is None else plan.name),
               axes=False)


class _Canvas:
    """The figure all frames share: the axes, ticks and labels are drawn once, and each frame
    redraws only its own artists over a copy of them (blitting; a whole-figure draw spends most
    of its time on the ticks, which never change).

    Parameters
    ----------
    scale : float
        Screen pixels a field pixel (the figure's dpi is ``100 * scale``).
    shape : (int, int)
        The fields' shape (field lines, pixels), for the axes' limits.
    """

    def __init__(self, scale: float, shape: tuple[int, int]) -> None:
        import numpy as np
        from matplotlib.figure import Figure

        from ..glyphs import GlyphCanvas

        self.fig = Figure(figsize=_FIG_IN, dpi=100 * scale)
        self.ax = self.fig.add_axes(_AX_RECT)
        self.canvas = GlyphCanvas(self.fig)
        draw_field(self.ax, np.zeros(shape, np.uint8), 0, legend=False, names=False)
        _clear(self.ax)
        self.canvas.draw()
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self._grid = None

    def _paint(self, im) -> bool:
        """Put a field drawn grey (uint8, 0 black to 255 white, nearest pixel) straight into
        the canvas's pixels, as matplotlib's resampling would, in a fraction of its time;
        False for any other image (matplotlib draws it)."""
        import numpy as np

        a = im.get_array()
        norm = im.norm
        if (a is None or a.dtype != np.uint8 or a.ndim != 2 or im.get_cmap().name != "gray"
                or norm.vmin != 0 or norm.vmax != 255 or np.ma.is_masked(a)
                or tuple(im.get_extent()) != (-0.5, a.shape[1] - 0.5, a.shape[0] - 0.5, -0.5)
                or tuple(self.ax.get_xlim()) != (-0.5, a.shape[1] - 0.5)
                or tuple(self.ax.get_ylim()) != (a.shape[0] - 0.5, -0.5)):
            return False
        key = a.shape
        if self._grid is None or self._grid[0] != key:
            w, h = self.canvas.get_width_height(physical=True)
            x0, y0, x1, y1 = self.ax.bbox.extents        # display pixels, y up
            js = np.arange(math.ceil(x0), math.floor(x1))
            cols = np.floor((js + 0.5 - x0) / (x1 - x0) * a.shape[1]).astype(np.intp)
            top = h - y1                                  # rows of the buffer, top down
            ks = np.arange(math.ceil(top), math.floor(h - y0))
            rows = np.floor((ks + 0.5 - top) / (y1 - y0) * a.shape[0]).astype(np.intp)
            self._grid = (key, slice(ks[0], ks[-1] + 1), slice(js[0], js[-1] + 1),
                          np.clip(rows, 0, a.shape[0] - 1), np.clip(cols, 0, a.shape[1] - 1))
        _, ks, js, rows, cols = self._grid
        buf = np.asarray(self.canvas.buffer_rgba())
        grey = np.asarray(a).take(rows, axis=0).take(cols, axis=1)
        buf[ks, js, :3] = grey[..., None]
        buf[ks, js, 3] = 255
        return True

    def image(self):
        """The figure as it is drawn now, over the background: an RGB ``PIL.Image``."""
        from PIL import Image

        ax = self.ax
        self.canvas.restore_region(self._background)
        for a in ax.images:
            if not self._paint(a):
                ax.draw_artist(a)
        for a in (*ax.patches, *ax.lines, *ax.texts, *ax.collections):
            ax.draw_artist(a)
        for a in (ax.title, ax._left_title, ax._right_title, ax.legend_):
            if a is not None and (a is ax.legend_ or a.get_text()):
                ax.draw_artist(a)
        w, h = self.canvas.get_width_height()
        return Image.frombuffer("RGBA", (w, h), bytes(self.canvas.buffer_rgba()), "raw",
                                "RGBA", 0, 1).convert("RGB")


def _save_gif(frames: list, path, fps: float) -> None:
    """Write 256-colour frames as a looping GIF, ``1000 / fps`` ms a frame."""
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(1000 / fps), loop=0)


def _palette(im):
    """A frame as a 256-colour image (a third of the memory of RGB; what the GIF stores)."""
    from PIL import Image
    return im.quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)


# -- the command ----------------------------------------------------------------------------

def command(args: argparse.Namespace) -> int:
    """``fir-rig render``."""
    if args.trace is None and args.html is not None and args.plan is None:
        args.plan = BARE_PAGE_PLAN
    scene = render_scene(args)
    program = build_fir_program(args)
    if program is not None:
        missing = [m for m in program.plan.markers if m not in scene.marker_names]
        if missing:
            raise UsageError(f"--plan {args.plan}: the scene has no marker {', '.join(missing)} "
                             f"(it has {', '.join(scene.marker_names)})")
    costs = cost_table(args)
    try:
        exposure = parse_exposure(args.exposure)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    start, stop = parse_fields(args.fields, None if args.trace is None else scene.trace.n_fields)
    n = stop - start
    if args.html is not None:
        from .render_html import write_page     # the page's own room
        return write_page(args, scene, program, costs, exposure, start, stop)
    if args.out is None:
        args.out = "render"
    kind = _output_kind(args.out)
    if kind == "gif":
        if n > MAX_GIF_FRAMES:
            raise UsageError(f"--fields: {n} fields is too many for one GIF (at most "
                             f"{MAX_GIF_FRAMES}, {MAX_GIF_FRAMES / FIELDS_PER_S:g} s); draw fewer "
                             f"or render PNGs into a folder")
        try:
            check_writable(args.out)
        except ValueError as exc:
            raise UsageError(f"--out: {exc}") from None
    else:
        out_dir = _check_dir_out(args.out)
    rig = render_rig(args, scene, costs, exposure)
    budget = costs.budget_probes()
    canvas = _Canvas(args.scale, (FIELD_ROWS, FIELD_COLS))
    frames = rendered_fields(rig, program, start, stop)
    try:
        if kind == "gif":
            images = []
            for i, f in enumerate(frames, start=1):
                _draw(canvas.ax, f, program, budget, args.chords)
                images.append(_palette(canvas.image()))
                progress(i, n)
            with atomic_path(args.out) as tmp:
                _save_gif(images, tmp, args.fps)
            what = f"a GIF of {n} fields"
        else:
            with atomic_dir(out_dir) as tmp:
                for i, f in enumerate(frames, start=1):
                    _draw(canvas.ax, f, program, budget, args.chords)
                    canvas.image().save(tmp / f"field_{f.record.field:05d}.png", format="PNG")
                    progress(i, n)
            what = f"{n} PNG files"
    except OSError as exc:
        raise UsageError(f"--out: cannot write {args.out} ({exc.strerror or exc})") from None
    sys.stdout.write(f"fir-rig render: wrote {what} (fields {start} to {stop - 1}) to "
                     f"{args.out}\n")
    return 0
