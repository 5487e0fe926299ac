"""Tracked centres out to the tools gait laboratories use: CSV, TRC (OpenSim) and C3D.

A run gives, for every field, the centre FIR found for each marker, or
nothing.  :class:`CentresTable` collects them field by field
(:meth:`CentresTable.add` takes a :class:`vme_sim.rig.FieldRecord` or
anything with the same attributes) with the field's emulated timestamp
(``start_ns``, the instant the field began, an exact multiple of 20 ms), and
:func:`write_centres` writes them in the format its file's suffix names:

* ``.csv``: one row a field: ``time`` (s), ``field``, ``parity``, and for
  each marker ``NAME_x, NAME_y, NAME_z`` (metres), ``NAME_row`` (field
  lines), ``NAME_col`` (pixels), ``NAME_found`` (1 or 0) and ``NAME_reason``.
* ``.trc``: OpenSim's tab-separated marker file (version 4 layout), in mm;
  a marker not found is an empty cell.  TRC has no place for a reason (OpenSim's
  reader takes no extra header line and no extra column), so the reasons go
  into a companion file beside it, ``NAME.trc.reasons.csv``
  (:func:`reasons_path`): one row a TRC frame, ``Frame#``, ``Time`` and
  ``field`` as in the TRC, then each marker's reason.  The two are written
  together, both or neither (:func:`vme_sim.files.atomic_paths`); a reader of
  the TRC alone never sees the companion.
* ``.c3d``: binary, through the package ``c3d`` (``pip install
  'fir-rig[c3d]'``), in mm; a marker not found has residual -1.  The
  reasons are a parameter ``FIR:REASONS`` (one code a marker and field,
  ``FIR:REASON_NAMES`` the codes' names, code 0 = found right).

Gaps are gaps: a marker not found in a field is left empty (CSV, TRC) or
flagged invalid (C3D), never interpolated.  The *reason* of each marker in
each field is the first that holds of: ``skipped`` (the rig skipped the
field after an overrun), the field's own failure (``stale field``,
``deadline``, ``bus timeout``, ``bus error``: :func:`fir.accuracy.failure_kind`)
when the marker was not found, ``marker hidden`` (not found, and hidden in
the scene's truth), ``marker missed`` (not found though visible), ``marker
wrong`` (found, but nearer another marker's true centre than its own:
:func:`fir.accuracy.is_wrong`; the point is written, since it was found) or
empty (found right).

Metres.  A :class:`Picture` gives the picture's height in metres; the
metres are picture coordinates: origin at the picture's centre, X forward
(towards +col), Y up (towards -row) in CSV and TRC, Z up in C3D (the
laboratory convention), the remaining axis 0.  Field row ``r`` of a field of
parity ``p`` is frame line ``2*r + p``, so ``y = (centre_line - (2*r + p))
/ lines_per_m`` and ``x = (col - centre_col) / px_per_m``.  Each file
records its picture (CSV ``# picture_height_m``, TRC ``PictureHeight=`` and
``MarkerDiameter=`` after the file name on its first line, the one line of
the header OpenSim keeps as it is, C3D parameters
``FIR:PICTURE_HEIGHT`` and ``FIR:MARKER_DIAMETER``), so that ``fir-rig
import`` puts the centres back where they were
(:func:`vme_sim.scene.recording.import_recording`).

Precision: CSV and TRC write 9 significant decimals of a metre (1 nm) and
field lines and pixels to 1e-6; C3D stores 32-bit floats (about 0.1 µm at a
metre).

This module writes to the path it is given; the command line hands it a
temporary path and renames it when done (whole or nothing).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2 (the x and y
co-ordinates of the centre of each marker in every video field, 50 Hz).
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .accuracy import failure_kind, is_wrong

__all__ = ["Picture", "CentresTable", "CENTRE_FORMATS", "MARKER_REASONS", "centres_format",
           "marker_reason", "reasons_path", "write_centres"]

CENTRE_FORMATS: tuple[str, ...] = ("csv", "trc", "c3d")
"""File suffixes :func:`write_centres` knows."""

MARKER_REASONS: tuple[str, ...] = ("", "skipped", "stale field", "deadline", "bus timeout",
                                   "bus error", "marker hidden", "marker missed", "marker wrong",
                                   "race")
"""A marker's reason in a field; its index is its C3D code (0: found right; later reasons are
added at the end, so a code keeps its meaning)."""


@dataclass(frozen=True)
class Picture:
    """The picture's size in metres and where its centre is, for centres in metres.

    Attributes
    ----------
    height_m : float
        The picture's height (> 0).
    lines_per_m : float
        Frame lines a metre (frame lines of the whole picture / ``height_m``).
    px_per_m : float
        Pixels a metre.
    centre_line, centre_col : float
        The picture's centre in frame lines and pixels (the metres' origin).
    marker_diameter_m : float or None
        The markers' diameter, recorded in the file when known.
    """

    height_m: float
    lines_per_m: float
    px_per_m: float
    centre_line: float
    centre_col: float
    marker_diameter_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("height_m", "lines_per_m", "px_per_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a number > 0, got {v!r}")
        d = self.marker_diameter_m
        if d is not None and not (isinstance(d, (int, float)) and math.isfinite(d) and d > 0):
            raise ValueError(f"marker_diameter_m must be None or a number > 0, got {d!r}")

    def metres(self, row, col, parity) -> tuple[np.ndarray, np.ndarray]:
        """Forward and up positions (m) of field points (row, col) in fields of ``parity``."""
        line = 2.0 * np.asarray(row, float) + np.asarray(parity, float)
        return ((np.asarray(col, float) - self.centre_col) / self.px_per_m,
                (self.centre_line - line) / self.lines_per_m)


def marker_reason(name: str, record: Any) -> str:
    """The reason (one of :data:`MARKER_REASONS`) of marker ``name`` in one field's ``record``.

    ``record`` has ``skipped``, ``error``, ``truth`` (``{marker: [row, col] or
    None}``) and ``result`` (a :class:`fir.program.FirProgram` result), as a
    :class:`vme_sim.rig.FieldRecord` does.  See the module notes for the order.
    """
    if getattr(record, "skipped", False):
        return "skipped"
    result = getattr(record, "result", None) or {}
    truth = getattr(record, "truth", None) or {}
    got = (result.get("centres") or {}).get(name)
    if got is None:
        failed = result.get("failed") or getattr(record, "error", None)
        if failed:
            return failure_kind(failed)
        return "marker hidden" if truth.get(name) is None else "marker missed"
    if name in truth and is_wrong(got, name, truth):
        return "marker wrong"
    return ""


class CentresTable:
    """The centres a run found, field by field, for the markers of a plan.

    Parameters
    ----------
    markers : sequence of str
        The markers to record, in the order they are written.

    Attributes
    ----------
    markers : tuple of str
    """

    def __init__(self, markers: Sequence[str]) -> None:
        names = tuple(str(m) for m in markers)
        if not names:
            raise ValueError("markers must name at least one marker, got none")
        if len(set(names)) != len(names):
            raise ValueError(f"markers must be distinct, got {list(markers)!r}")
        self.markers = names
        self._t_ns: list[int] = []
        self._field: list[int] = []
        self._parity: list[int] = []
        self._rc: list[list[tuple[float, float]]] = []
        self._reason: list[list[str]] = []

    def __len__(self) -> int:
        return len(self._field)

    def add(self, record: Any) -> None:
        """Add one field (``field``, ``parity``, ``start_ns``, ``result``, ... of a FieldRecord)."""
        if self._t_ns and int(record.start_ns) <= self._t_ns[-1]:
            raise ValueError(f"fields must be added in time order; field {record.field} starts at "
                             f"{record.start_ns} ns, not after {self._t_ns[-1]} ns")
        centres = (getattr(record, "result", None) or {}).get("centres") or {}
        skipped = bool(getattr(record, "skipped", False))
        rc = []
        for nm in self.markers:
            c = None if skipped else centres.get(nm)
            rc.append((math.nan, math.nan) if c is None else (float(c[0]), float(c[1])))
        self._t_ns.append(int(record.start_ns))
        self._field.append(int(record.field))
        self._parity.append(int(record.parity))
        self._rc.append(rc)
        self._reason.append([marker_reason(nm, record) for nm in self.markers])

    @property
    def t_ns(self) -> np.ndarray:
        """Field start times, int64 (n,) in ns."""
        return np.array(self._t_ns, dtype=np.int64)

    @property
    def fields(self) -> np.ndarray:
        """Field numbers, int64 (n,)."""
        return np.array(self._field, dtype=np.int64)

    @property
    def parity(self) -> np.ndarray:
        """Field parities, int64 (n,)."""
        return np.array(self._parity, dtype=np.int64)

    @property
    def centres(self) -> np.ndarray:
        """Centres found, float (n, markers, 2) of (row, col) in field lines and pixels; NaN = not found."""
        return np.array(self._rc, dtype=float).reshape(len(self), len(self.markers), 2)

    @property
    def reasons(self) -> list[list[str]]:
        """Reason of each marker in each field (n lists of len(markers) strings)."""
        return [list(r) for r in self._reason]


def centres_format(path: str | os.PathLike) -> str:
    """The format (one of :data:`CENTRE_FORMATS`) a path's suffix names.

    Raises
    ------
    ValueError
        For any other suffix.
    """
    kind = Path(path).suffix.lower().lstrip(".")
    if kind not in CENTRE_FORMATS:
        raise ValueError(f"{path}: unknown centres format {Path(path).suffix or '(no suffix)'!r}; "
                         f"give a file ending in {', '.join('.' + k for k in CENTRE_FORMATS)}")
    return kind


def reasons_path(path: str | os.PathLike) -> Path:
    """The companion file of a TRC file that holds its markers' reasons: ``PATH.reasons.csv``."""
    return Path(f"{os.fspath(path)}.reasons.csv")


def write_centres(table: CentresTable, path: str | os.PathLike, picture: Picture, *,
                  kind: str | None = None, note: str = "", name: str | None = None,
                  reasons: str | os.PathLike | None = None) -> Path:
    """Write ``table`` to ``path`` as CSV, TRC or C3D (``kind``, default from the suffix).

    Parameters
    ----------
    table : CentresTable
        At least two fields (a marker file needs a frame rate).
    path : path
        Written as it is (the caller makes it atomic).
    picture : Picture
        For the metres.
    kind : {"csv", "trc", "c3d"}, optional
    note : str
        One line saying where the centres came from (CSV comment, C3D parameter).
    name : str, optional
        The file's name as the TRC header gives it (default the name of ``path``).
    reasons : path, optional
        TRC only: where the companion file of reasons goes (default
        :func:`reasons_path` of ``path``; the command line gives a temporary
        path it renames with the TRC).  CSV and C3D hold their reasons.

    Raises
    ------
    ValueError
        For fewer than two fields or an unknown kind.
    RuntimeError
        For C3D without the package ``c3d``.
    """
    if not isinstance(table, CentresTable):
        raise TypeError(f"table must be a CentresTable, got {type(table).__name__}")
    if not isinstance(picture, Picture):
        raise TypeError(f"picture must be a Picture, got {type(picture).__name__}")
    kind = centres_format(path) if kind is None else kind
    if kind not in CENTRE_FORMATS:
        raise ValueError(f"kind must be one of {CENTRE_FORMATS}, got {kind!r}")
    if len(table) < 2:
        raise ValueError(f"table must hold at least 2 fields (a marker file needs a rate), "
                         f"got {len(table)}")
    p = Path(path)
    if kind == "csv":
        p.write_text(_csv_text(table, picture, note), encoding="utf-8", newline="")
    elif kind == "trc":
        p.write_text(_trc_text(table, picture, name or p.name), encoding="utf-8", newline="")
        Path(reasons_path(p) if reasons is None else reasons).write_text(
            _reasons_text(table), encoding="utf-8", newline="")
    else:
        p.write_bytes(_c3d_bytes(table, picture, note))
    return p


# -- the formats ----------------------------------------------------------------------------

def _rate_hz(table: CentresTable) -> float:
    return 1e9 / float(np.median(np.diff(table.t_ns)))


def _xy_m(table: CentresTable, picture: Picture) -> tuple[np.ndarray, np.ndarray]:
    rc = table.centres
    return picture.metres(rc[..., 0], rc[..., 1], table.parity[:, None])


def _num(v: float, fmt: str) -> str:
    return "" if not math.isfinite(v) else format(v, fmt)


def _seconds(t_ns: int) -> str:
    return f"{t_ns // 1_000_000_000}.{t_ns % 1_000_000_000:09d}"


def _csv_text(table: CentresTable, picture: Picture, note: str) -> str:
    out = io.StringIO()
    meta = [("source", note or "fir-rig run"), ("units", "m"),
            ("picture_height_m", repr(float(picture.height_m)))]
    if picture.marker_diameter_m is not None:
        meta.append(("marker_diameter_m", repr(float(picture.marker_diameter_m))))
    meta += [("axes", "x forward (+col), y up (-row), z 0; origin at the picture's centre"),
             ("row", "field lines, top to bottom; col: pixels, left to right"),
             ("time", "the field's emulated start, s")]
    for k, v in meta:
        out.write(f"# {k}: {v}\n")
    w = csv.writer(out, lineterminator="\n")
    head = ["time", "field", "parity"]
    for nm in table.markers:
        head += [f"{nm}_{s}" for s in ("x", "y", "z", "row", "col", "found", "reason")]
    w.writerow(head)
    x, y = _xy_m(table, picture)
    rc = table.centres
    for i, (t, f, par, reasons) in enumerate(zip(table.t_ns, table.fields, table.parity,
                                                 table.reasons)):
        row = [_seconds(int(t)), int(f), int(par)]
        for j in range(len(table.markers)):
            found = math.isfinite(rc[i, j, 0])
            row += [_num(x[i, j], ".9f"), _num(y[i, j], ".9f"), "0" if found else "",
                    _num(rc[i, j, 0], ".6f"), _num(rc[i, j, 1], ".6f"), int(found), reasons[j]]
        w.writerow(row)
    return out.getvalue()


def _trc_text(table: CentresTable, picture: Picture, name: str) -> str:
    n, m = len(table), len(table.markers)
    rate = _rate_hz(table)
    # OpenSim wants exactly these eight keys; the picture goes on the first line, which it keeps
    keys = ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
            "OrigDataStartFrame", "OrigNumFrames"]
    vals = [f"{rate:g}", f"{rate:g}", str(n), str(m), "mm", f"{rate:g}", "1", str(n)]
    first = ["PathFileType", "4", "(X/Y/Z)", name, f"PictureHeight={picture.height_m * 1000:.9g}"]
    if picture.marker_diameter_m is not None:
        first.append(f"MarkerDiameter={picture.marker_diameter_m * 1000:.9g}")
    lines = ["\t".join(first), "\t".join(keys), "\t".join(vals),
             "\t".join(["Frame#", "Time"] + [f"{nm}\t\t" for nm in table.markers]).rstrip("\t"),
             "\t".join(["", ""] + [f"X{k}\tY{k}\tZ{k}" for k in range(1, m + 1)]), ""]
    x, y = _xy_m(table, picture)
    for i, t in enumerate(table.t_ns):
        cells = [str(i + 1), _seconds(int(t))]
        for j in range(m):
            if math.isfinite(x[i, j]):
                cells += [f"{x[i, j] * 1000:.6f}", f"{y[i, j] * 1000:.6f}", "0"]
            else:
                cells += ["", "", ""]
        lines.append("\t".join(cells))
    return "\n".join(lines) + "\n"


def _reasons_text(table: CentresTable) -> str:
    """The TRC's companion: per TRC frame, its time, field and every marker's reason."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["Frame#", "Time", "field", *table.markers])
    for i, (t, f, reasons) in enumerate(zip(table.t_ns, table.fields, table.reasons)):
        w.writerow([i + 1, _seconds(int(t)), int(f), *reasons])
    return out.getvalue()


def _c3d_bytes(table: CentresTable, picture: Picture, note: str) -> bytes:
    try:
        import c3d  # type: ignore[import-not-found]
    except ImportError:
        raise RuntimeError("writing .c3d files needs the optional package c3d: "
                           "pip install 'fir-rig[c3d]'") from None
    n, m = len(table), len(table.markers)
    x, y = _xy_m(table, picture)
    writer = c3d.Writer(point_rate=_rate_hz(table), analog_rate=0.0, point_scale=-1.0)
    found = np.isfinite(x)
    for i in range(n):
        pts = np.zeros((m, 5), dtype=np.float32)
        pts[:, 0] = np.where(found[i], x[i] * 1000.0, 0.0)
        pts[:, 2] = np.where(found[i], y[i] * 1000.0, 0.0)
        pts[:, 3] = np.where(found[i], 0.0, -1.0)
        writer.add_frames([(pts, np.zeros((0, 0), dtype=np.float32))])
    writer.set_point_labels(list(table.markers))
    codes = np.array([[MARKER_REASONS.index(r) for r in rs] for rs in table.reasons],
                     dtype=np.int16)
    group = writer.get_create("FIR")
    group.add("PICTURE_HEIGHT", "picture height, mm", 4, "<f", picture.height_m * 1000.0)
    if picture.marker_diameter_m is not None:
        group.add("MARKER_DIAMETER", "marker diameter, mm", 4, "<f",
                  picture.marker_diameter_m * 1000.0)
    # C3D dimensions run first-fastest: (markers, fields) is the bytes of a C-order (fields, markers)
    group.add("REASONS", "reason code of each marker in each field (FIR:REASON_NAMES)", 2, None,
              codes.tobytes(), m, n)
    width = max(len(r) for r in MARKER_REASONS)
    group.add_str("REASON_NAMES", "reason codes' names, code 0 = found right",
                  "".join(r.ljust(width) for r in MARKER_REASONS), width, len(MARKER_REASONS))
    if note:
        group.add_str("SOURCE", "where the centres came from", note, len(note))
    buf = io.BytesIO()
    with warnings.catch_warnings():          # a marker file has no analog channels, as meant
        warnings.filterwarnings("ignore", message="No analog data found")
        writer.write(buf)
    return buf.getvalue()

