"""Drawing what the rig saw and did: a field, its probes, and the centres found.

Two pieces, both usable without the emulator:

* :class:`RecordingPort` wraps any :class:`fir.port.PixelPort` and forwards
  every call unchanged (``scan``, ``run``, ``read``, ``charge``, ``shape``,
  ``counts``, ``reads`` and any other attribute), remembering which points
  were actually read.  The wrapped port does all the reading and charging,
  so counts, costs and results are those of an unrecorded run.
* :func:`draw_field` draws one field as the paper's Fig. 4 brought to life:
  the black field with its white markers, a coloured dot for every matrix
  point scanned (one colour a matrix), a cross at every centre found, the
  true centres faintly, a ring at every marker that was missed, every
  marker's name beside it and a table of the centres found.
  :func:`probe_groups` cuts a field's probes into its matrices.

Geometry.  Coordinates are (row, col) in field lines and pixels, as
everywhere in FIR, and the axes are in the same units, so a point drawn at
(r, c) is the point a plan's matrix offset names.  A field holds every other
frame line, so a field line is drawn ``FIELD_ASPECT`` = 1.125 pixels tall:
the picture keeps its 4:3 proportions and a round marker is drawn round.
(Field row ``r`` of a field of parity ``p`` is frame line ``2*r + p``.)

Text the user chose (marker and matrix names, the plan's name) is drawn as
plain text: a ``$`` in a name is a dollar sign, not the start of a formula.

Matplotlib is imported only when something is drawn, with the Agg backend.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74, section 2 and Fig. 4 ("Each dot represents a scanned position").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .lattice import FIELD_ASPECT
from .port import ForwardingPort

__all__ = ["ScanRecord", "RunRecord", "RecordingPort", "probe_groups", "draw_field",
           "name_points", "PROBE_COLOURS", "CHORD_COLOUR"]

PROBE_COLOURS: tuple[str, ...] = ("#ff7f0e", "#2ca02c", "#1f9fff", "#d62728", "#e377c2",
                                  "#bcbd22", "#17becf", "#9467bd", "#8c564b", "#7f7f7f")
"""Colours of the probe groups (matrices), in plan order, repeated if needed."""

CHORD_COLOUR: str = "#ff00ff"
"""Colour of the centre finder's chords (``--chords``): magenta shows on black and on white."""

_CENTRE_COLOUR = "#ff2020"
_TRUTH_COLOUR = "#00e5ff"
_MISS_COLOUR = "#ff3030"
_WRONG_COLOUR = "#ffd700"
_NAME_COLOUR = "#ffffa0"
_PLAIN = {"parse_math": False, "usetex": False}   # user-given text is never a formula


# -- the recording proxy ---------------------------------------------------------------

@dataclass(frozen=True)
class ScanRecord:
    """One call of ``scan``: the points it actually read, in order.

    Attributes
    ----------
    op : str
        The operation charged (``"probe"`` for matrix points).
    rows, cols : ndarray of int64, shape (n,)
        Points read (field lines, pixels); a scan stops at its first white
        point, at a point outside the field or at the deadline, so ``n`` may
        be less than the points asked for.
    hit : bool
        The last point read was white.
    """

    op: str
    rows: np.ndarray
    cols: np.ndarray
    hit: bool


@dataclass(frozen=True)
class RunRecord:
    """One call of ``run`` (a chord of the centre finder, Fig. 3).

    Attributes
    ----------
    row, col, drow, dcol : int
        Start point (not read) and step, field lines and pixels.
    read : int
        Pixels read: (row + i*drow, col + i*dcol) for i = 1..read.
    """

    row: int
    col: int
    drow: int
    dcol: int
    read: int


class RecordingPort(ForwardingPort):
    """A port that forwards everything to ``port`` and remembers the points read.

    Parameters
    ----------
    port : PixelPort
        The port that really reads and charges (the emulator's host port,
        an :class:`fir.port.ArrayPort`, ...).

    Attributes
    ----------
    scans : list of ScanRecord
        Every ``scan`` call, in order.
    runs : list of RunRecord
        Every ``run`` call, in order.
    point_reads : list of (op, rows, cols)
        Every ``read`` call: the points read.

    Notes
    -----
    How many points a call read is taken from the wrapped port's
    ``counts`` (the difference before and after the call, so a scan stopped
    by a read outside the picture or by the deadline is recorded up to where
    it stopped).  A port without ``counts`` is recorded from the return
    value; a scan it ends with an exception is then recorded only up to the
    first point outside the field (none for a deadline).  The proxy never
    writes to the wrapped port's state: reading ``counts[op]`` of a
    :class:`collections.Counter` does not add the key.

    Examples
    --------
    >>> import numpy as np
    >>> from fir.port import ArrayPort
    >>> img = np.zeros((10, 10), np.uint8); img[5, 5] = 255
    >>> p = RecordingPort(ArrayPort(img))
    >>> p.scan(np.array([1, 5, 9]), np.array([1, 5, 9]))
    1
    >>> p.probe_points().tolist(), p.counts["probe"]
    ([[1, 1], [5, 5]], 2)
    """

    def __init__(self, port: Any) -> None:
        for name in ("scan", "run", "read", "charge"):
            if not callable(getattr(port, name, None)):
                raise TypeError(f"port must be a PixelPort (scan, run, read, charge, shape), "
                                f"got {port!r} without {name}()")
        super().__init__(port)
        self.scans: list[ScanRecord] = []
        self.runs: list[RunRecord] = []
        self.point_reads: list[tuple[str, np.ndarray, np.ndarray]] = []

    # -- forwarded state: port, shape, counts, reads from ForwardingPort; the rest here --
    def __getattr__(self, name: str) -> Any:
        # only called for names not found on the proxy: the port's other attributes
        if name.startswith("__") or name == "_port":
            raise AttributeError(name)
        return getattr(self._port, name)

    def __repr__(self) -> str:
        return f"RecordingPort({self._port!r}, scans={len(self.scans)}, runs={len(self.runs)})"

    def _count(self, op: str) -> int | None:
        counts = getattr(self._port, "counts", None)
        if counts is None:
            return None
        try:
            return int(counts[op])
        except (KeyError, TypeError):
            return 0

    # -- forwarded calls ------------------------------------------------------------
    def scan(self, rows, cols, op: str = "probe") -> int:
        """Forward ``scan``; remember the points it read."""
        before = self._count(op)
        done = False
        i = -1
        try:
            i = self._port.scan(rows, cols, op)
            done = True
            return i
        finally:
            r = np.asarray(rows, dtype=np.int64).ravel()
            c = np.asarray(cols, dtype=np.int64).ravel()
            if before is not None:
                n = self._count(op) - before
            elif done:
                n = len(r) if i < 0 else i + 1
            else:
                n = _first_outside(r, c, self._port.shape)
            n = max(0, min(n, len(r)))
            self.scans.append(ScanRecord(op, r[:n].copy(), c[:n].copy(),
                                         bool(done and i >= 0)))

    def run(self, row: int, col: int, drow: int, dcol: int, limit: int) -> int:
        """Forward ``run``; remember the chord and the pixels it read."""
        before = self._count("pixel")
        done = False
        n = 0
        try:
            n = self._port.run(row, col, drow, dcol, limit)
            done = True
            return n
        finally:
            if before is not None:
                read = self._count("pixel") - before
            else:
                read = min(int(n) + 1, int(limit)) if done else 0
            self.runs.append(RunRecord(int(row), int(col), int(drow), int(dcol), int(read)))

    def read(self, rows, cols, op: str = "pixel") -> np.ndarray:
        """Forward ``read``; remember the points it read."""
        before = self._count(op)
        done = False
        try:
            out = self._port.read(rows, cols, op)
            done = True
            return out
        finally:
            r = np.asarray(rows, dtype=np.int64).ravel()
            c = np.asarray(cols, dtype=np.int64).ravel()
            if before is not None:
                n = self._count(op) - before
            else:
                n = len(r) if done else _first_outside(r, c, self._port.shape)
            n = max(0, min(n, len(r)))
            self.point_reads.append((op, r[:n].copy(), c[:n].copy()))

    def charge(self, op: str, count: int = 1) -> None:
        """Forward ``charge`` (nothing is read, nothing recorded)."""
        return self._port.charge(op, count)

    # -- what was recorded ----------------------------------------------------------
    def probe_points(self, op: str = "probe") -> np.ndarray:
        """Every point scanned as ``op``, in order: int64 array (n, 2) of (row, col)."""
        parts = [np.stack([s.rows, s.cols], axis=1) for s in self.scans if s.op == op]
        return np.concatenate(parts) if parts else np.zeros((0, 2), np.int64)

    def hit_points(self, op: str = "probe") -> np.ndarray:
        """The white points at which scans stopped: int64 array (n, 2) of (row, col)."""
        pts = [(int(s.rows[-1]), int(s.cols[-1])) for s in self.scans if s.op == op and s.hit]
        return np.array(pts, dtype=np.int64).reshape(-1, 2)

    def chord_pixels(self) -> np.ndarray:
        """Every pixel read along a chord (``run``), in order: int64 array (n, 2)."""
        parts = []
        for r in self.runs:
            i = np.arange(1, r.read + 1)
            parts.append(np.stack([r.row + i * r.drow, r.col + i * r.dcol], axis=1))
        return np.concatenate(parts).astype(np.int64) if parts else np.zeros((0, 2), np.int64)

    def chord_segments(self) -> np.ndarray:
        """Every chord that read a pixel, from its start to its last pixel read.

        Returns
        -------
        ndarray of int64, shape (n, 4)
            ``(row0, col0, row1, col1)`` in field lines and pixels, in call order.
        """
        segs = [(r.row, r.col, r.row + r.read * r.drow, r.col + r.read * r.dcol)
                for r in self.runs if r.read > 0]
        return np.array(segs, dtype=np.int64).reshape(-1, 4)


def _first_outside(rows: np.ndarray, cols: np.ndarray, shape) -> int:
    h, w = shape
    bad = (rows < 0) | (rows >= h) | (cols < 0) | (cols >= w)
    return int(bad.argmax()) if bad.any() else len(rows)


# -- probes by matrix --------------------------------------------------------------------

def probe_groups(points: np.ndarray, plan: Any = None, result: Mapping | None = None
                 ) -> dict[str, np.ndarray]:
    """Cut a field's probes, in scan order, into the matrices that scanned them.

    Parameters
    ----------
    points : array-like, shape (n, 2)
        The probes of one field in the order read (:meth:`RecordingPort.probe_points`).
    plan : Plan, optional
        The plan that ran; without it (or without ``result``) every probe is
        one group ``"probes"``.
    result : dict, optional
        What :class:`fir.program.FirProgram` returned for the field: its
        ``strategy`` and its per-marker ``markers[name]["probes"]``.

    Returns
    -------
    dict
        ``{matrix name: int64 array (k, 2) of (row, col)}`` in plan order,
        with only the matrices that scanned something; the systematic scan
        is one group ``"systematic"``.  Points the per-marker counts do not
        account for (there should be none) go into a last group ``"other"``.

    Notes
    -----
    The program counts each matrix's probes from the port's counts around
    the matrix, so consecutive runs of the probe sequence belong to
    consecutive matrices of the plan.  A matrix of several markers with
    boundary checks counts the points it skipped outside the picture as
    well; its group may then take some probes of the next matrix.
    """
    pts = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    if plan is None or not result:
        return {"probes": pts} if len(pts) else {}
    if result.get("strategy") == "systematic":
        return {"systematic": pts} if len(pts) else {}
    stats = result.get("markers") or {}
    out: dict[str, np.ndarray] = {}
    at = 0
    for spec in plan.matrices:
        n = 0
        for nm in spec.markers:
            p = (stats.get(nm) or {}).get("probes")
            if isinstance(p, (int, np.integer)) and p > 0:
                n += int(p)
        if n and at < len(pts):
            out[spec.name] = pts[at:at + n]
            at += n
    if at < len(pts):
        out["other"] = pts[at:]
    return out


# -- drawing ---------------------------------------------------------------------------

def _as_groups(probes) -> list[tuple[str, np.ndarray]]:
    if probes is None:
        return []
    if isinstance(probes, Mapping):
        items = list(probes.items())
    else:
        items = [("probes", probes)]
    out = []
    for name, pts in items:
        a = np.asarray(pts, dtype=float)
        if a.size == 0:
            continue
        if a.ndim != 2 or a.shape[1] != 2:
            raise ValueError(f"probes[{name!r}] must be an array of (row, col) pairs, shape (n, 2), "
                             f"got shape {a.shape}")
        out.append((str(name), a))
    return out


def _position(v) -> tuple[float, float] | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=float).ravel()
    if a.size != 2 or not np.all(np.isfinite(a)):
        return None
    return float(a[0]), float(a[1])


def _points(d: Mapping | None, name: str) -> dict[str, tuple[float, float] | None]:
    if d is None:
        return {}
    if not isinstance(d, Mapping):
        raise TypeError(f"{name} must be a dict {{marker: (row, col) or None}}, got "
                        f"{type(d).__name__}")
    return {str(k): _position(v) for k, v in d.items()}


def _segments(chords) -> np.ndarray:
    a = np.asarray(chords, dtype=float)
    if a.size == 0:
        return np.zeros((0, 4))
    if a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"chords must be an array of (row0, col0, row1, col1) segments, shape "
                         f"(n, 4), got shape {a.shape}")
    return a


def draw_field(ax, field_image, parity: int, probes=None, centres: Mapping | None = None,
               truth: Mapping | None = None, title: str | None = None, *,
               wrong_rows: float | None = None, diameter_rows: float | None = None,
               legend: bool = True, chords=None, scale: float = 1.0,
               names: bool = True, axes: bool = True) -> dict[str, Any]:
    """Draw one stored field with its probes and centres on ``ax``, like the paper's Fig. 4.

    Parameters
    ----------
    ax : matplotlib Axes
        Drawn into as it is (clear it first to reuse it).
    field_image : ndarray, shape (rows, cols)
        The field as stored (uint8 0/255 from the Digimax, or bool); drawn
        black to white, a field line ``FIELD_ASPECT`` pixels tall.
    parity : {0, 1}
        The field's parity: field row ``r`` is frame line ``2*r + parity``
        (the axes are in field lines; the y label says how to get frame lines).
    probes : array (n, 2) or dict of name -> array (k, 2), optional
        Points scanned, (row, col) in field lines and pixels; a dict gives
        one colour per group (matrix), in its order (:func:`probe_groups`).
    centres : dict of marker -> (row, col) or None, optional
        Centres found (field lines, pixels), drawn as crosses.  A marker named
        here with ``None`` whose true centre is known is drawn as missed.
    truth : dict of marker -> (row, col) or None, optional
        True centres (field lines, pixels), drawn faintly.
    title : str, optional
        Drawn as plain text.
    wrong_rows : float, optional
        A centre farther than this from its marker's true centre (in field
        lines, columns converted with ``FIELD_ASPECT``) is marked as a wrong
        find (for example another marker found in its place).
    diameter_rows : float, optional
        Marker diameter in field lines, for the size of the rings (default 10.24).
    legend : bool
        Put a legend of the probe groups (with their counts) beside the field.
    chords : array (n, 4), optional
        The centre finder's chords (Fig. 3) as ``(row0, col0, row1, col1)``
        segments in field lines and pixels (:meth:`RecordingPort.chord_segments`),
        drawn as magenta lines over the markers.
    scale : float
        Multiplies marker and font sizes (for bigger figures).
    names : bool
        Write every marker's name beside it (at its centre found, or at its
        true centre if it has none or is missed or wrong) and, beside the
        field, a table of the centres found (field line, pixel).
    axes : bool
        Set the ticks' size and the axes' labels (field lines, pixels).  False when
        they are already set on ``ax`` by an earlier call with the same ``scale``, as
        for the frames of a render drawn over one background.

    Returns
    -------
    dict
        ``{"missed": [names], "wrong": [names], "probes": n}``.

    Examples
    --------
    Fig. 4 for one field, without the emulator (``image`` a stored field of
    parity 0, ``truth`` its true centres)::

        from matplotlib.figure import Figure
        from fir import ArrayPort, FirProgram
        program = FirProgram("gait6")
        port = RecordingPort(ArrayPort(image))
        result = program(port)
        ax = Figure().add_subplot()
        draw_field(ax, image, 0, probe_groups(port.probe_points(), program.plan, result),
                   result["centres"], truth)

    References
    ----------
    Keemink, Hoek van Dijke and Snijders (1991), Figs 3 and 4.
    """
    img = np.asarray(field_image)
    if img.ndim != 2:
        raise ValueError(f"field_image must be 2-D (rows, cols), got shape {img.shape}")
    if isinstance(parity, bool) or parity not in (0, 1):
        raise ValueError(f"parity must be 0 or 1, got {parity!r}")
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a number > 0, got {scale!r}")
    groups = _as_groups(probes)
    segs = _segments(chords) if chords is not None else np.zeros((0, 4))
    found = _points(centres, "centres")
    true = _points(truth, "truth")
    d_rows = 10.24 if diameter_rows is None else float(diameter_rows)
    if img.dtype == bool:
        img = img.astype(np.uint8) * 255
    vmax = 255 if img.dtype == np.uint8 else max(float(np.nanmax(img)) if img.size else 1.0, 1.0)
    rows_n, cols_n = img.shape
    ax.set_facecolor("black")
    ax.imshow(img, cmap="gray", vmin=0, vmax=vmax, interpolation="nearest",
              extent=(-0.5, cols_n - 0.5, rows_n - 0.5, -0.5), zorder=0)
    ax.set_xlim(-0.5, cols_n - 0.5)
    ax.set_ylim(rows_n - 0.5, -0.5)
    ax.set_aspect(FIELD_ASPECT)             # a field line is 1.125 pixels tall on a 4:3 picture
    fs = 7 * scale
    if axes:
        ax.tick_params(labelsize=fs * 0.85, length=2 * scale)
        ax.set_xlabel("pixel", fontsize=fs)
        ax.set_ylabel("field line (frame line = 2 x field line + parity)", fontsize=fs)
    n_probes = 0
    for j, (name, pts) in enumerate(groups):
        n_probes += len(pts)
        ax.plot(pts[:, 1], pts[:, 0], "o", ms=2.2 * scale, mew=0,
                color=PROBE_COLOURS[j % len(PROBE_COLOURS)], zorder=2,
                label=f"{name} ({len(pts)})")
    if len(segs):
        xs = np.column_stack([segs[:, 1], segs[:, 3], np.full(len(segs), np.nan)]).ravel()
        ys = np.column_stack([segs[:, 0], segs[:, 2], np.full(len(segs), np.nan)]).ravel()
        ax.plot(xs, ys, "-", color=CHORD_COLOUR, lw=2.4 * scale, solid_capstyle="projecting",
                zorder=3, label=f"chords ({len(segs)})")
    # true centres, faintly
    for nm, pos in true.items():
        if pos is not None:
            ax.plot(pos[1], pos[0], "o", ms=3.0 * scale, mfc="none",
                    mec=_TRUTH_COLOUR, mew=0.7 * scale, alpha=0.55, zorder=3)
    # centres found
    xs = [(pos[1], pos[0]) for pos in found.values() if pos is not None]
    if xs:
        a = np.array(xs)
        ax.plot(a[:, 0], a[:, 1], "+", ms=7 * scale, mew=1.3 * scale, color=_CENTRE_COLOUR,
                zorder=4, label="centre found")
    # missed and wrong markers
    missed, wrong = [], []
    ring_h = 0.8 * d_rows                           # field lines
    ring_w = 0.8 * d_rows * FIELD_ASPECT            # pixels
    from matplotlib.patches import Ellipse
    bad_colour: dict[str, str] = {}
    for nm, pos in found.items():
        t = true.get(nm)
        if t is None:
            continue
        if pos is None:
            missed.append(nm)
            bad_colour[nm] = _MISS_COLOUR
        elif wrong_rows is not None and math.hypot(pos[0] - t[0], (pos[1] - t[1]) / FIELD_ASPECT) > wrong_rows:
            wrong.append(nm)
            bad_colour[nm] = _WRONG_COLOUR
        else:
            continue
        ax.add_patch(Ellipse((t[1], t[0]), 2 * ring_w, 2 * ring_h, fill=False,
                             ec=bad_colour[nm], lw=1.2 * scale, ls="--", zorder=5))
    if names:
        _name_markers(ax, found, true, bad_colour, fs * 0.85, d_rows)
        _centre_table(ax, found, true, bad_colour, fs * 0.85)
    if title is not None:
        ax.set_title(title, fontsize=fs, loc="left", **_PLAIN)
    if legend and (groups or xs or len(segs) or any(v is not None for v in true.values())):
        key = [(f"{name} ({len(pts)})", dict(marker="o", ms=3.3 * scale, mew=0,
                                             color=PROBE_COLOURS[j % len(PROBE_COLOURS)]))
               for j, (name, pts) in enumerate(groups)]
        if len(segs):
            key.append((f"chords ({len(segs)})", dict(ls="-", color=CHORD_COLOUR,
                                                      lw=1.5 * scale)))
        if xs:
            key.append(("centre found", dict(marker="+", ms=7 * scale, mew=1.3 * scale,
                                             color=_CENTRE_COLOUR)))
        if true:
            key.append(("true centre", dict(marker="o", ms=4.5 * scale, mfc="none",
                                            mec=_TRUTH_COLOUR, mew=0.7 * scale, alpha=0.55)))
        for who, colour, what in ((missed, _MISS_COLOUR, "missed"),
                                  (wrong, _WRONG_COLOUR, "wrong find")):
            if who:
                key.append((what, dict(marker="o", ms=7.5 * scale, mfc="none", mec=colour,
                                       mew=1.0 * scale)))
        _draw_key(ax, key, fs * 0.9)
    return {"missed": missed, "wrong": wrong, "probes": n_probes}


def _draw_key(ax, key: list[tuple[str, dict]], fs: float) -> None:
    """The legend beside the field, top left of the space right of the axes: one line an entry,
    its symbol drawn as on the field and its label as plain text.  (Plain artists rather than
    matplotlib's Legend, whose layout costs a frame of ``fir-rig render`` more than the rest of
    its drawing.)"""
    from matplotlib.lines import Line2D

    ax.apply_aspect()
    height_pt = ax.get_window_extent().height * 72.0 / ax.figure.dpi
    step = 1.7 * fs / height_pt                      # one line, in axes fractions
    width_pt = ax.get_window_extent().width * 72.0 / ax.figure.dpi
    em = fs / width_pt                               # one em across, in axes fractions
    for i, (label, style) in enumerate(key):
        y = 1.0 - (i + 0.5) * step
        x = [1.01 + 0.5 * em, 1.01 + 1.5 * em] if style.get("ls") == "-" else [1.01 + em]
        ax.add_line(Line2D(x, [y] * len(x), transform=ax.transAxes, clip_on=False, zorder=10,
                           gid="key", **style))
        ax.text(1.01 + 2.3 * em, y, label, transform=ax.transAxes, ha="left", va="center",
                fontsize=fs, color="black", zorder=10, gid="key", **_PLAIN)


def _name_markers(ax, found: dict, true: dict, bad_colour: dict, fs: float, d_rows: float) -> None:
    """Each marker's name to the right of it: at its centre found, or at its true centre if it
    was missed or found wrong (then in the ring's colour)."""
    where = []
    for nm in list(found) + [n for n in true if n not in found]:
        pos = true.get(nm) if nm in bad_colour else (found.get(nm) or true.get(nm))
        if pos is not None:
            where.append((nm, pos[0], pos[1], bad_colour.get(nm, _NAME_COLOUR)))
    name_points(ax, where, fs, dx=d_rows * FIELD_ASPECT / 2)


def name_points(ax, where, fontsize: float, dx: float = 0.0) -> list:
    """Write names beside points, to the right, each moved down as far as it must not to cover
    another (names of nearby markers, such as the foot's three, stay readable).

    Parameters
    ----------
    ax : matplotlib Axes
        With its limits and aspect set (the overlap is judged in points on the page).
    where : iterable of (name, row, col, colour)
        Each name, the point it names (row, col in the axes' data units: field lines and
        pixels) and the colour of its text.  Names are drawn as plain text.
    fontsize : float
        Points.
    dx : float
        Gap in data units (pixels) between a point and the start of its name.

    Returns
    -------
    list of matplotlib Annotation
    """
    where = list(where)
    if not where:
        return []
    ax.apply_aspect()
    to_pt = 72.0 / ax.figure.dpi
    placed: list[tuple[float, float, float]] = []            # x0, x1, y of names, in points
    out = []
    for nm, r, c, colour in sorted(where, key=lambda w: (w[1], w[2])):
        x, y = ax.transData.transform((c + dx, r)) * to_pt
        x0, x1 = x + 2, x + 2 + 0.62 * fontsize * len(nm)
        y_new = y
        moved = True
        while moved:
            moved = False
            for px0, px1, py in placed:
                if x0 < px1 and px0 < x1 and abs(py - y_new) < 1.1 * fontsize:
                    y_new = py - 1.1 * fontsize
                    moved = True
        placed.append((x0, x1, y_new))
        out.append(ax.annotate(nm, (c + dx, r), xytext=(2, y_new - y), textcoords="offset points",
                               color=colour, fontsize=fontsize, va="center", zorder=6,
                               annotation_clip=True, clip_on=True, **_PLAIN))
    return out


def _centre_table(ax, found: dict, true: dict, bad_colour: dict, fs: float) -> None:
    """Beside the field, below the legend: every marker and where it was found."""
    rows = list(found) if found else list(true)
    if not rows:
        return
    w = max(len(nm) for nm in rows)
    head = "found: line, pixel" if found else "true: line, pixel"
    lines = [head]
    for nm in rows:
        pos = found.get(nm) if found else true.get(nm)
        if nm in bad_colour and bad_colour[nm] == _MISS_COLOUR:
            where = "missed"
        elif pos is None:
            where = "-"
        else:
            where = f"{pos[0]:5.1f} {pos[1]:5.1f}" + (" *" if nm in bad_colour else "")
        lines.append(f"{nm:<{w}} {where}")
    if any(c == _WRONG_COLOUR for c in bad_colour.values()):
        lines.append("* wrong find")
    ax.text(1.02, 0.0, "\n".join(lines), transform=ax.transAxes, ha="left", va="bottom",
            fontsize=fs, family="monospace", color="black", **_PLAIN)
