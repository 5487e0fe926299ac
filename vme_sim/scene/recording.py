"""Real marker recordings (C3D, TRC, CSV) turned into traces of the six-marker leg.

A gait laboratory's marker set is not the paper's six markers (two per link,
Fig. 1).  Importing a recording therefore takes five steps, each reported:

1. **Read** the file (:func:`read_recording`): TRC (OpenSim's tab-separated
   text), CSV (the simple layout of :func:`read_csv_markers`) or C3D (binary,
   through the optional package ``c3d``: ``pip install 'fir-rig[c3d]'``).
   Units (mm, cm, m) are converted to metres.  Every reader is strict: a
   truncated or malformed file raises :class:`RecordingError` naming the
   file and the first problem.
2. **Map** labels to the chain (:func:`resolve_mapping`): ``trochanter``,
   ``thigh``, ``shank``, ``malleolus``, ``heel``, ``metatarsal``, each to one
   label of the file.  Labels the user does not map are looked up in a small
   table of common names (RGT, RTHI, RTIB, RANK / R.Ankle, RHEE / R.Heel /
   RCAL, RMT5 / R.MT5).  A marker left without a label is *missing*:
   :class:`MissingMarkers` names the missing ones and lists the file's
   labels, unless ``allow_missing`` is set (the marker is then invisible in
   every field).
3. **Project** onto the sagittal plane: keep a forward and a vertical axis,
   drop the lateral one.  ``axes="auto"`` takes as vertical the axis along
   which the mapped markers are most spread from top to bottom, as forward
   the remaining axis along which the foot points (heel to metatarsal) or,
   without both foot markers, along which the lowest marker moves most;
   the forward sign makes the toes point to +col.  ``axes="x,y"`` or
   ``"-x,z"`` (forward, up) overrides this.
4. **Treadmill**: the forward velocity of overground walking is removed by
   subtracting a straight-line fit of the forward position of the
   trochanter (or, when that is missing, of the highest mapped marker)
   against time, as a belt would.
5. **Gaps, scale, resample**: ``gaps="fill"`` interpolates linearly over
   gaps of at most ``max_gap_frames`` frames inside the recording; longer
   gaps, and gaps at the ends, stay missing.  ``gaps="flag"`` leaves every
   gap missing.  The motion is scaled to the picture like the gait scene:
   the picture height fits the markers' vertical span plus one diameter
   margin each side (and the width their fore-aft span), the marker
   diameter is 1/25 of the picture height unless given.  The trace keeps the
   recording's own frames as its fine samples (no invented detail) and the
   positions at the 50 Hz field instants, interpolated linearly; a field is
   missing where either neighbouring frame is.

A file that records its picture (``fir-rig run --centres`` writes one: TRC
``PictureHeight=``/``MarkerDiameter=`` after the file name on its first line,
CSV ``# picture_height_m``,
C3D parameters ``FIR:PICTURE_HEIGHT``/``FIR:MARKER_DIAMETER``) holds picture
coordinates already on a treadmill: it is placed back in that picture (origin
at its centre, the format's forward and up axes, no forward speed removed),
so that its centres come back where they were, unless ``marker_diameter_m``
or ``picture_height_m`` asks for a new framing.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2 (three links, two
markers each) and section 4 (marker diameter 1/25 of the picture height).
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..video import FIELD_COLS, FIELD_NS, PICTURE_HEIGHT_LINES
from .base import Blobs
from .gait import MARKER_NAMES, GaitParams
from .trace import TRACE_FORMAT, TRACE_VERSION, Trace, make_trace

__all__ = ["Recording", "RecordingError", "MissingMarkers", "ImportReport", "KNOWN_LABELS",
           "read_recording", "read_trc", "read_csv_markers", "read_c3d", "parse_map",
           "read_map_file", "resolve_mapping", "parse_axes", "import_recording", "IMPORT_RANGES",
           "DEFAULT_BRIGHTNESS", "BRIGHTNESS_RANGE"]

_CSV_FIELD_COLUMNS = ("field", "parity")
_CSV_MARKER_COLUMNS = ("row", "col", "found", "reason")

DEFAULT_BRIGHTNESS: float = GaitParams.brightness
"""Marker level of an imported recording: the synthetic scene's (see docs/scenes.md)."""
BRIGHTNESS_RANGE: tuple[float, float] = (0.5, 10.0)
"""Sane marker levels (1 = white): below 0.5 nothing passes the threshold."""

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "meters": 1.0, "metres": 1.0, "millimeters": 1e-3}

KNOWN_LABELS: dict[str, tuple[str, ...]] = {
    "trochanter": ("RGT", "RTRO", "R.Trochanter", "R.GT", "RGTR", "trochanter"),
    "thigh": ("RTHI", "R.Thigh", "thigh"),
    "shank": ("RTIB", "R.Shank", "RSHN", "shank"),
    "malleolus": ("RANK", "RLMAL", "R.Ankle", "R.Ankle.Lat", "RLM", "malleolus"),
    "heel": ("RHEE", "RCAL", "R.Heel", "heel"),
    "metatarsal": ("RMT5", "R.MT5", "RVMH", "metatarsal"),
}
"""Common laboratory labels tried, in order, for a marker the user does not map."""


class RecordingError(ValueError):
    """A recording that cannot be imported: one line naming the file and the problem."""


class MissingMarkers(RecordingError):
    """Some of the six markers have no label in the file."""

    def __init__(self, path, missing, labels) -> None:
        self.missing = tuple(missing)
        self.labels = tuple(labels)
        super().__init__(f"{path}: no label for marker(s) {', '.join(self.missing)}; map them with "
                         f"--map NAME=LABEL or import without them with --allow-missing; labels "
                         f"in the file: {', '.join(self.labels)}")


@dataclass(frozen=True)
class Recording:
    """Marker trajectories as read from a file.

    Attributes
    ----------
    path : str
    format : str
        ``"trc"``, ``"csv"`` or ``"c3d"``.
    labels : tuple of str
    rate_hz : float
        Frame rate.
    t_s : ndarray, shape (n,)
        Frame times from 0 (s).
    xyz_m : ndarray, shape (n, len(labels), 3)
        Positions in metres, NaN where the marker was not seen.
    units : str
        Units of the file.
    axes_note : str
        What the format's convention says about the axes (informative).
    picture : dict or None
        The picture the positions are placed in, when the file records one
        (a file ``fir-rig run --centres`` wrote): ``height_m``,
        ``marker_diameter_m`` (or None) and ``axes`` (forward, up).  Its
        positions are then picture coordinates, origin at the picture's
        centre, already without a forward speed.
    """

    path: str
    format: str
    labels: tuple[str, ...]
    rate_hz: float
    t_s: np.ndarray
    xyz_m: np.ndarray
    units: str
    axes_note: str = ""
    picture: dict | None = None


IMPORT_RANGES: dict[str, tuple[float, float]] = {
    "rate_hz": (1.0, 10_000.0), "duration_s": (0.0, 3600.0), "position_m": (-10_000.0, 10_000.0),
    "diameter_lines": (1.0, 128.0),
}
"""Sane ranges of what a recording holds, checked by :func:`import_recording`: its frame rate
(Hz), its length (s; a trace holds at most an hour), every coordinate (m, after the unit
scale) and the marker diameter it gets in the picture (frame lines of 512)."""


def _range_text(key: str) -> str:
    lo, hi = IMPORT_RANGES[key]
    unit = {"rate_hz": "Hz", "duration_s": "s", "position_m": "m", "diameter_lines": "lines"}[key]
    return f"{lo:g}..{hi:g} {unit}"


def _err(path, msg) -> RecordingError:
    return RecordingError(f"{path}: {msg}")


def _unit_scale(path, units: str) -> float:
    u = units.strip().lower()
    if u not in _UNITS:
        raise _err(path, f"unknown units {units!r} (known: mm, cm, m)")
    return _UNITS[u]


def _number(path, text: str, where: str) -> float:
    t = text.strip()
    if t == "" or t.lower() == "nan":
        return math.nan
    try:
        return float(t)
    except ValueError:
        raise _err(path, f"{where}: {t!r} is not a number") from None


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise _err(path, f"cannot read ({exc.strerror or exc})") from None
    if b"\0" in data[:4096]:
        raise _err(path, "is a binary file, not a text marker file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _picture(path, height, diameter, scale: float, axes: str) -> dict:
    """The picture a file records (height and diameter in the file's units, times ``scale``)."""
    out = {"axes": axes, "marker_diameter_m": None}
    for key, v in (("height_m", height), ("marker_diameter_m", diameter)):
        if v is None:
            continue
        x = _number(path, str(v), f"picture {key}") * scale
        if not (math.isfinite(x) and x > 0):
            raise _err(path, f"picture {key} must be a number > 0, got {v!r}")
        out[key] = x
    return out


def read_trc(path: str | os.PathLike) -> Recording:
    """Read an OpenSim TRC file (version 4 layout, tab-separated).

    Raises
    ------
    RecordingError
        For a header that is not TRC, a frame count the data do not reach
        (truncated file), a row of the wrong length or a non-number.
    """
    p = Path(path)
    lines = _read_text(p).splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise _err(p, "not a TRC file (first line must start with 'PathFileType')")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    keys = [k.strip() for k in keys if k.strip()]
    vals = [v.strip() for v in vals if v.strip()]
    if len(vals) < len(keys) or not {"DataRate", "NumFrames", "NumMarkers", "Units"} <= set(keys):
        raise _err(p, "TRC header lines 2-3 must give DataRate, NumFrames, NumMarkers and Units")
    h = dict(zip(keys, vals))
    try:
        rate = float(h["DataRate"])
        n_frames = int(h["NumFrames"])
        n_markers = int(h["NumMarkers"])
    except ValueError:
        raise _err(p, f"TRC header has a bad DataRate/NumFrames/NumMarkers: {h}") from None
    if not rate > 0 or n_frames < 1 or n_markers < 1:
        raise _err(p, f"TRC header values out of range: {h}")
    scale = _unit_scale(p, h["Units"])
    names = lines[3].split("\t")
    if len(names) < 2 or names[0].strip() != "Frame#":
        raise _err(p, "line 4 must start with 'Frame#' and 'Time'")
    labels = tuple(n.strip() for n in names[2:] if n.strip())
    if len(labels) != n_markers:
        raise _err(p, f"header says {n_markers} markers, line 4 names {len(labels)}")
    if len(set(labels)) != len(labels):
        raise _err(p, "marker labels are not unique")
    rows = []
    width = 2 + 3 * n_markers
    for i, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = line.rstrip("\r\n").split("\t")
        while len(cells) > width and cells[-1].strip() == "":
            cells.pop()
        if len(cells) < width:
            raise _err(p, f"line {i} has {len(cells)} values, expected {width} "
                          f"(truncated or malformed file)")
        if len(cells) > width:
            raise _err(p, f"line {i} has {len(cells)} values, expected {width}")
        rows.append([_number(p, c, f"line {i}") for c in cells])
    if len(rows) < n_frames:
        raise _err(p, f"truncated: header says {n_frames} frames, found {len(rows)}")
    if len(rows) > n_frames:
        raise _err(p, f"header says {n_frames} frames, found {len(rows)}")
    a = np.array(rows)
    t = a[:, 1]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise _err(p, "the Time column must hold increasing numbers")
    xyz = a[:, 2:].reshape(len(rows), n_markers, 3) * scale
    # a picture recorded after the file name on the first line: PictureHeight=H MarkerDiameter=D
    first = dict(t.partition("=")[::2] for t in lines[0].split("\t")[4:] if "=" in t)
    picture = None
    if "PictureHeight" in first:
        picture = _picture(p, first["PictureHeight"], first.get("MarkerDiameter"), scale, "x,y")
    return Recording(str(p), "trc", labels, rate, t - t[0], xyz, h["Units"],
                     "OpenSim convention: X forward, Y up, Z to the right", picture)


def read_csv_markers(path: str | os.PathLike) -> Recording:
    """Read a CSV marker file.

    Layout: optional comment lines ``# key: value`` (``units: mm``, default
    m), then a header row ``time,LABEL_x,LABEL_y,LABEL_z,...`` (``_x/_y/_z`` or
    ``.X/.Y/.Z``, any case; ``time`` in seconds), then one row per frame;
    an empty cell is a missing value.  The columns a centres file of
    ``fir-rig run --centres`` adds are read past: ``field``, ``parity`` and,
    after a marker's three, ``LABEL_row``, ``LABEL_col``, ``LABEL_found``,
    ``LABEL_reason``; its ``# picture_height_m`` (and ``#
    marker_diameter_m``) give the picture.

    Raises
    ------
    RecordingError
        For a header that is not that layout, rows of the wrong length,
        non-numbers or times that do not increase.
    """
    p = Path(path)
    text = _read_text(p)
    meta: dict[str, str] = {}
    body = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            key, sep, val = s[1:].partition(":")
            if sep:
                meta[key.strip().lower()] = val.strip()
            continue
        body.append((i, line))
    if not body:
        raise _err(p, "no header row")
    header = next(csv.reader([body[0][1]]))
    header = [h.strip() for h in header]
    if not header or header[0].lower() not in ("time", "t", "time_s"):
        raise _err(p, "the first column of the header must be 'time' (seconds)")
    labels, keep = [], []
    j = 1
    while j < len(header):
        if header[j] in _CSV_FIELD_COLUMNS or (
                labels and header[j] in {f"{labels[-1]}_{s}" for s in _CSV_MARKER_COLUMNS}):
            j += 1
            continue
        trio = header[j:j + 3]
        if len(trio) < 3:
            raise _err(p, f"expected three columns (x, y, z) per marker after 'time', got "
                          f"{trio} at the end")
        m = [re.fullmatch(r"(.+?)[_.:]([xyzXYZ])", c) for c in trio]
        if not all(m) or [x.group(2).lower() for x in m] != ["x", "y", "z"] \
                or len({x.group(1) for x in m}) != 1:
            raise _err(p, f"header columns {trio} are not LABEL_x, LABEL_y, LABEL_z")
        labels.append(m[0].group(1))
        keep += [j, j + 1, j + 2]
        j += 3
    if not labels:
        raise _err(p, "expected three columns (x, y, z) per marker after 'time', got none")
    if len(set(labels)) != len(labels):
        raise _err(p, "marker labels are not unique")
    rows = []
    for i, line in body[1:]:
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            raise _err(p, f"line {i} has {len(cells)} values, expected {len(header)}")
        rows.append([_number(p, cells[k], f"line {i}") for k in [0] + keep])
    if len(rows) < 2:
        raise _err(p, f"needs at least 2 frames, found {len(rows)}")
    a = np.array(rows)
    t = a[:, 0]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise _err(p, "the time column must hold increasing numbers")
    units = meta.get("units", "m")
    scale = _unit_scale(p, units)
    xyz = a[:, 1:].reshape(len(rows), len(labels), 3) * scale
    rate = float(1.0 / np.median(np.diff(t)))
    picture = None
    if "picture_height_m" in meta:
        picture = _picture(p, meta["picture_height_m"], meta.get("marker_diameter_m"), 1.0, "x,y")
    return Recording(str(p), "csv", tuple(labels), rate, t - t[0], xyz, units,
                     meta.get("axes", ""), picture)


def read_c3d(path: str | os.PathLike) -> Recording:
    """Read a C3D file with the optional package ``c3d`` (``pip install 'fir-rig[c3d]'``).

    Points with a negative residual are missing.

    Raises
    ------
    RecordingError
        If ``c3d`` is not installed, or for a corrupt or truncated file.
    """
    p = Path(path)
    try:
        import c3d  # type: ignore[import-not-found]
    except ImportError:
        raise _err(p, "reading .c3d files needs the optional package c3d: "
                      "pip install 'fir-rig[c3d]'") from None
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise _err(p, f"cannot read ({exc.strerror or exc})") from None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = c3d.Reader(io.BytesIO(data))
            labels = tuple(str(x).strip() for x in reader.point_labels)
            n_points = int(reader.point_used)
            frames = []
            for _, points, _analog in reader.read_frames(copy=True):
                frames.append(np.asarray(points[:, :4], dtype=float))
            rate = float(reader.point_rate)
            expected = int(reader.last_frame) - int(reader.first_frame) + 1
            units_param = reader.get("POINT:UNITS")
            units = units_param.string_value.strip() if units_param is not None else "mm"
            height = reader.get("FIR:PICTURE_HEIGHT")
            diameter = reader.get("FIR:MARKER_DIAMETER")
            height = None if height is None else float(height.float_value)
            diameter = None if diameter is None else float(diameter.float_value)
    except Exception as exc:  # the c3d package raises many kinds on corrupt input
        raise _err(p, f"corrupt or truncated C3D file ({type(exc).__name__}: {exc})") from None
    eof = [w for w in caught if "end of file" in str(w.message).lower()]
    if eof or len(frames) < expected:
        raise _err(p, f"truncated C3D file: header says {expected} frames, read {len(frames)}")
    if not frames or n_points < 1 or not rate > 0:
        raise _err(p, "C3D file holds no point data")
    labels = labels[:n_points]
    if len(labels) < n_points:
        labels = labels + tuple(f"point{i}" for i in range(len(labels), n_points))
    a = np.stack(frames)                                  # (n, points, 4)
    xyz = a[:, :, :3].copy()
    xyz[a[:, :, 3] < 0] = np.nan
    xyz *= _unit_scale(p, units or "mm")
    t = np.arange(len(frames)) / rate
    picture = None
    if height is not None:
        picture = _picture(p, height, diameter, _unit_scale(p, units or "mm"), "x,z")
    return Recording(str(p), "c3d", labels, rate, t, xyz, units or "mm",
                     "laboratory convention: X forward, Z up", picture)


def read_recording(path: str | os.PathLike) -> Recording:
    """Read a .trc, .csv or .c3d file (by its suffix)."""
    p = Path(path)
    if not p.is_file():
        raise _err(p, "no such file")
    suffix = p.suffix.lower()
    if suffix == ".trc":
        return read_trc(p)
    if suffix == ".csv":
        return read_csv_markers(p)
    if suffix == ".c3d":
        return read_c3d(p)
    raise _err(p, f"unknown recording format {suffix!r} (known: .c3d, .trc, .csv)")


# -- mapping -----------------------------------------------------------------------------

def _check_name(name: str, where: str) -> None:
    """A marker name of a mapping: one of the six, or an extra one (letters, digits, _ and -)."""
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]{0,31}", name) or name == "fixed":
        raise ValueError(f"{where}: marker name {name!r} must be one of {', '.join(MARKER_NAMES)} "
                         f"or a name of letters, digits, _ and - (at most 32, not 'fixed')")


def parse_map(text: str) -> dict[str, str]:
    """Parse ``trochanter=LABEL,toe=LABEL,...`` into {marker: label}.

    A name may be one of the six markers of the chain or any extra name (``toe=R.Toe``): the
    extra marker is imported after the six, under that name.
    """
    out: dict[str, str] = {}
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, label = item.partition("=")
        name, label = name.strip(), label.strip()
        if not sep or not name or not label:
            raise ValueError(f"--map entry {item!r} is not NAME=LABEL")
        _check_name(name, "--map")
        if name in out:
            raise ValueError(f"--map: marker {name!r} mapped twice")
        out[name] = label
    return out


def read_map_file(path: str | os.PathLike) -> dict[str, str]:
    """Read a TOML mapping file: a table ``[map]`` of ``name = "LABEL"``."""
    import tomllib
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not valid TOML ({exc})") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not UTF-8 text (byte {exc.start}); a mapping file is UTF-8 "
                         f"TOML") from None
    table = doc.get("map")
    if not isinstance(table, dict):
        raise ValueError(f"{p}: needs a table [map] of name = \"LABEL\"")
    out = {}
    for name, label in table.items():
        _check_name(name, str(p))
        if not isinstance(label, str) or not label:
            raise ValueError(f"{p}: label of {name!r} must be a string, got {label!r}")
        out[name] = label
    return out


def resolve_mapping(rec: Recording, mapping: dict[str, str] | None = None,
                    allow_missing: bool = False) -> dict[str, str | None]:
    """Label of each of the six markers (None = missing).

    Raises
    ------
    RecordingError
        For a mapped label the file does not have.
    MissingMarkers
        Naming the markers without a label, unless ``allow_missing``.
    """
    mapping = dict(mapping or {})
    for name in mapping:
        _check_name(name, "mapping")
    have = set(rec.labels)
    out: dict[str, str | None] = {}
    extras = [n for n in mapping if n not in MARKER_NAMES]
    for name in (*MARKER_NAMES, *extras):
        if name in mapping:
            if mapping[name] not in have:
                raise _err(rec.path, f"label {mapping[name]!r} (for {name}) is not in the file; "
                                     f"labels: {', '.join(rec.labels)}")
            out[name] = mapping[name]
        else:
            out[name] = next((lab for lab in KNOWN_LABELS[name] if lab in have), None)
    used: dict[str, str] = {}
    for name, lab in out.items():
        if lab is not None and lab in used:
            raise _err(rec.path, f"label {lab!r} is mapped to both {used[lab]} and {name}")
        if lab is not None:
            used[lab] = name
    missing = [n for n, lab in out.items() if lab is None]
    if missing and not allow_missing:
        raise MissingMarkers(rec.path, missing, rec.labels)
    return out


# -- axes --------------------------------------------------------------------------------

_AXIS = {"x": 0, "y": 1, "z": 2}


def parse_axes(text: str) -> tuple[tuple[int, float], tuple[int, float]]:
    """Parse ``"x,y"`` / ``"-x,z"`` (forward, up) into ((axis, sign), (axis, sign))."""
    parts = [s.strip().lower() for s in str(text).split(",")]
    out = []
    if len(parts) != 2:
        raise ValueError(f"--axes {text!r} is not FORWARD,UP (e.g. x,y or -x,z)")
    for s in parts:
        sign = -1.0 if s.startswith("-") else 1.0
        a = s.lstrip("+-")
        if a not in _AXIS:
            raise ValueError(f"--axes {text!r}: {s!r} is not x, y or z (optionally signed)")
        out.append((_AXIS[a], sign))
    if out[0][0] == out[1][0]:
        raise ValueError(f"--axes {text!r}: forward and up must be different axes")
    return out[0], out[1]


def _axes_name(ax: tuple[int, float]) -> str:
    return ("-" if ax[1] < 0 else "") + "xyz"[ax[0]]


def _auto_axes(xyz: np.ndarray, present: list[int], path) -> tuple[tuple[int, float], tuple[int, float]]:
    """Up: most top-to-bottom spread of the mapped markers; forward: where the foot points."""
    top, bottom = present[0], present[-1]
    if top == bottom:
        raise _err(path, "cannot detect the axes from one marker; give --axes FORWARD,UP")
    spread = np.nanmean(xyz[:, top, :] - xyz[:, bottom, :], axis=0)
    up = int(np.nanargmax(np.abs(spread)))
    up_sign = 1.0 if spread[up] > 0 else -1.0
    others = [a for a in range(3) if a != up]
    heel, meta = MARKER_NAMES.index("heel"), MARKER_NAMES.index("metatarsal")
    if heel in present and meta in present:
        d = np.nanmean(xyz[:, meta, :] - xyz[:, heel, :], axis=0)
        fwd = max(others, key=lambda a: abs(d[a]))
        sign = 1.0 if d[fwd] > 0 else -1.0
    else:
        low = xyz[:, bottom, :]
        rng = np.nanmax(low, axis=0) - np.nanmin(low, axis=0)
        fwd = max(others, key=lambda a: rng[a])
        hi = xyz[:, top, fwd]
        ok = np.isfinite(hi)
        slope = np.polyfit(np.nonzero(ok)[0], hi[ok], 1)[0] if ok.sum() >= 2 else 1.0
        sign = 1.0 if slope >= 0 else -1.0
    return (fwd, sign), (up, up_sign)


# -- gaps --------------------------------------------------------------------------------

def _runs(bad: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of runs of True, end exclusive."""
    d = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))


def _fill_gaps(v: np.ndarray, max_frames: int) -> tuple[np.ndarray, dict[str, int]]:
    """Interpolate interior gaps of <= max_frames frames in each column of v (n, 2)."""
    bad = ~np.all(np.isfinite(v), axis=1)
    out = v.copy()
    filled = 0
    gaps = _runs(bad)
    n = len(v)
    for s, e in gaps:
        if s > 0 and e < n and e - s <= max_frames:
            idx = np.arange(s, e)
            for c in range(v.shape[1]):
                out[s:e, c] = np.interp(idx, [s - 1, e], [v[s - 1, c], v[e, c]])
            filled += e - s
    out[bad & ~np.all(np.isfinite(out), axis=1)] = np.nan
    left = ~np.all(np.isfinite(out), axis=1)
    return out, {"gaps": len(gaps), "filled_frames": filled,
                 "missing_frames": int(left.sum()), "unfilled": _unfilled(left)}


def _unfilled(missing: np.ndarray) -> list[list[int]]:
    """Every gap left unfilled as ``[first frame, length in frames]``."""
    return [[int(a), int(b - a)] for a, b in _runs(missing)]


# -- import --------------------------------------------------------------------------------

@dataclass(frozen=True)
class ImportReport:
    """What :func:`import_recording` did (also stored in the trace header)."""

    mapping: dict
    missing: tuple[str, ...]
    axes: str
    reference_marker: str
    forward_speed_m_s: float
    gaps_mode: str
    max_gap_frames: int
    gaps: dict
    picture_height_m: float
    marker_diameter_m: float
    lines_per_m: float
    duration_s: float
    n_fields: int
    rate_hz: float
    n_frames: int
    placement: str = "fitted"

    def to_json(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def import_recording(rec: Recording, mapping: dict[str, str] | None = None, *,
                     allow_missing: bool = False, axes: str = "auto", gaps: str = "fill",
                     max_gap_frames: int = 10, marker_diameter_m: float | None = None,
                     picture_height_m: float | None = None,
                     brightness: float = DEFAULT_BRIGHTNESS) -> tuple[Trace, ImportReport]:
    """Turn a recording into a trace of the six-marker leg (see the module notes).

    ``brightness`` is the markers' level (1 = white), as :class:`GaitParams`'s and with its
    default (2.0) and reasoning: at 1.0 a marker that moves more than its own width in one
    40 ms exposure vanishes after the threshold; it must lie in :data:`BRIGHTNESS_RANGE`.

    Returns
    -------
    (Trace, ImportReport)
    """
    if not isinstance(rec, Recording):
        raise TypeError(f"rec must be a Recording, got {type(rec).__name__}")
    if gaps not in ("fill", "flag"):
        raise ValueError(f"gaps must be 'fill' or 'flag', got {gaps!r}")
    if not isinstance(max_gap_frames, int) or isinstance(max_gap_frames, bool) or max_gap_frames < 0:
        raise ValueError(f"max_gap_frames must be a whole number >= 0, got {max_gap_frames!r}")
    for name, v in (("marker_diameter_m", marker_diameter_m), ("picture_height_m", picture_height_m)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be None or a number > 0, got {v!r}")
    if not (isinstance(rec.rate_hz, (int, float)) and
            IMPORT_RANGES["rate_hz"][0] <= rec.rate_hz <= IMPORT_RANGES["rate_hz"][1]):
        raise _err(rec.path, f"frame rate {rec.rate_hz:.3g} Hz is outside its range "
                             f"{_range_text('rate_hz')}")
    if rec.t_s.size and not rec.t_s[-1] <= IMPORT_RANGES["duration_s"][1]:
        raise _err(rec.path, f"lasts {rec.t_s[-1]:.3g} s, longer than {_range_text('duration_s')}")
    if not (isinstance(brightness, (int, float)) and not isinstance(brightness, bool)
            and BRIGHTNESS_RANGE[0] <= brightness <= BRIGHTNESS_RANGE[1]):
        raise ValueError(f"brightness must lie in {BRIGHTNESS_RANGE[0]:g}..{BRIGHTNESS_RANGE[1]:g}"
                         f" (1 = white), got {brightness!r}")
    labels = resolve_mapping(rec, mapping, allow_missing)
    names = tuple(labels)                  # the six of the chain, then any extra ones
    present = [i for i, n in enumerate(names) if labels[n] is not None]
    if not present:
        raise _err(rec.path, "none of the six markers is mapped")
    n = rec.t_s.size
    if n < 2:
        raise _err(rec.path, f"needs at least 2 frames, has {n}")
    xyz = np.full((n, len(names), 3), np.nan)
    for i in present:
        xyz[:, i] = rec.xyz_m[:, rec.labels.index(labels[names[i]])]
    for i in present:
        if not np.isfinite(xyz[:, i]).all(axis=1).any():
            raise _err(rec.path, f"marker {names[i]} ({labels[names[i]]}) "
                                 f"is never seen in the file")
    lim = IMPORT_RANGES["position_m"][1]
    with np.errstate(invalid="ignore"):
        far = np.abs(xyz) > lim
    if far.any():
        f, m, a = (int(v) for v in np.argwhere(far)[0])
        raise _err(rec.path, f"marker {names[m]} at frame {f} has coordinate "
                             f"{xyz[f, m, a]:.3g} m, outside its range {_range_text('position_m')}")
    # a file that records its picture is placed in it as it was, unless the user resizes it
    placed = rec.picture is not None and picture_height_m is None and marker_diameter_m is None
    if axes == "auto" and placed:
        fwd, up = parse_axes(rec.picture["axes"])
    elif axes == "auto":
        chain = [i for i in present if i < len(MARKER_NAMES)]
        fwd, up = _auto_axes(xyz, chain if len(chain) >= 2 else present, rec.path)
    else:
        fwd, up = parse_axes(axes)
    up_values = xyz[:, present, up[0]]
    if np.nanmax(up_values) - np.nanmin(up_values) == 0:
        how = "found by --axes auto" if axes == "auto" else f"given by --axes {axes}"
        raise _err(rec.path, f"the up axis {_axes_name(up)} ({how}) is flat: every marker is at "
                             f"{float(np.nanmax(up_values)):g} on it in every frame; give "
                             f"--axes FORWARD,UP with the file's vertical axis")
    x = xyz[:, :, fwd[0]] * fwd[1]
    y = xyz[:, :, up[0]] * up[1]
    bad = ~(np.isfinite(x) & np.isfinite(y))
    x[bad] = np.nan
    y[bad] = np.nan

    # gaps
    gap_info = {}
    for i in present:
        v = np.stack([x[:, i], y[:, i]], axis=1)
        if gaps == "fill":
            v, info = _fill_gaps(v, max_gap_frames)
        else:
            b = ~np.all(np.isfinite(v), axis=1)
            info = {"gaps": len(_runs(b)), "filled_frames": 0, "missing_frames": int(b.sum()),
                    "unfilled": _unfilled(b)}
        x[:, i], y[:, i] = v[:, 0], v[:, 1]
        gap_info[names[i]] = info

    # treadmill: remove the forward velocity of the reference marker
    ref = 0 if 0 in present else present[0]
    ok = np.isfinite(x[:, ref])
    if ok.sum() < 2:
        raise _err(rec.path, f"reference marker {names[ref]} seen in fewer than 2 frames")
    slope = 0.0 if placed else float(np.polyfit(rec.t_s[ok], x[ok, ref], 1)[0])
    x = x - slope * rec.t_s[:, None]

    # scale to the picture
    xmin, xmax, ymin, ymax = np.nanmin(x), np.nanmax(x), np.nanmin(y), np.nanmax(y)
    vspan, hspan = ymax - ymin, xmax - xmin
    if placed:
        height = float(rec.picture["height_m"])
        marker_diameter_m = rec.picture.get("marker_diameter_m")
    elif picture_height_m is not None:
        height = float(picture_height_m)
    elif marker_diameter_m is not None:
        d = float(marker_diameter_m)
        height = max(vspan + 3 * d, (hspan + 3 * d) * 0.75)
    else:
        height = max(vspan / (1 - 3 / 25), hspan / (4 / 3 - 3 / 25))
    diameter_m = float(marker_diameter_m) if marker_diameter_m is not None else height / 25
    lines_per_m = PICTURE_HEIGHT_LINES / height
    px_per_m = FIELD_COLS * 0.75 / height
    centre = (0.0, 0.0) if placed else ((ymax + ymin) / 2, (xmax + xmin) / 2)
    row0 = (PICTURE_HEIGHT_LINES - 1) / 2 + centre[0] * lines_per_m
    col0 = (FIELD_COLS - 1) / 2 - centre[1] * px_per_m
    row = row0 - y * lines_per_m
    col = col0 + x * px_per_m
    d_lines = diameter_m * lines_per_m
    lo_d, hi_d = IMPORT_RANGES["diameter_lines"]
    if not lo_d <= d_lines <= hi_d:
        raise _err(rec.path, f"the marker diameter is {d_lines:.3g} frame lines of the picture, "
                             f"outside its range {_range_text('diameter_lines')}: change "
                             f"--marker-diameter or --picture-height")
    with np.errstate(invalid="ignore"):
        outside = (row < -d_lines) | (row > PICTURE_HEIGHT_LINES + d_lines) | \
                  (col < -d_lines) | (col > FIELD_COLS + d_lines)
    if outside.any():
        f, m = (int(v) for v in np.argwhere(outside)[0])
        raise _err(rec.path, f"marker {MARKER_NAMES[m]} at frame {f} lands at (row {row[f, m]:.0f}, "
                             f"col {col[f, m]:.0f}), outside the picture of "
                             f"{PICTURE_HEIGHT_LINES} x {FIELD_COLS}: give a larger --picture-height")
    # fine samples: the recording's frames; field samples: linear interpolation
    t_ns = np.round(rec.t_s * 1e9).astype(np.int64)
    if np.any(np.diff(t_ns) <= 0):
        raise _err(rec.path, "frame times closer than 1 ns")
    vis = np.isfinite(row) & np.isfinite(col)
    shape = row.shape
    zeros = np.zeros(shape)
    fine = Blobs(row=row, col=col, diameter=np.full(shape, d_lines), tilt_deg=zeros,
                 tilt_axis_deg=zeros, brightness=np.full(shape, float(brightness)), visible=vis, names=names)
    n_fields = int((t_ns[-1]) // FIELD_NS) + 1
    ft = np.arange(n_fields, dtype=np.int64) * FIELD_NS
    j = np.clip(np.searchsorted(t_ns, ft, side="right") - 1, 0, n - 2)
    w = ((ft - t_ns[j]) / (t_ns[j + 1] - t_ns[j]))[:, None]
    exact = (w == 0)
    fr = np.where(exact, row[j], row[j] + w * (row[j + 1] - row[j]))
    fc = np.where(exact, col[j], col[j] + w * (col[j + 1] - col[j]))
    fvis = np.where(exact, vis[j], vis[j] & vis[j + 1])
    fr[~fvis] = np.nan
    fc[~fvis] = np.nan

    missing = tuple(n_ for n_ in names if labels[n_] is None)
    report = ImportReport(
        mapping={k: v for k, v in labels.items() if v is not None}, missing=missing,
        axes=f"{_axes_name(fwd)},{_axes_name(up)}", reference_marker=names[ref],
        forward_speed_m_s=float(slope), gaps_mode=gaps, max_gap_frames=max_gap_frames,
        gaps=gap_info, picture_height_m=float(height), marker_diameter_m=diameter_m,
        lines_per_m=float(lines_per_m), duration_s=float(rec.t_s[-1]), n_fields=n_fields,
        rate_hz=float(rec.rate_hz), n_frames=int(n),
        placement="the file's picture" if placed else "fitted")
    header = {
        "format": TRACE_FORMAT,
        "version": TRACE_VERSION,
        "marker_names": list(names),
        "extra_names": [],
        "background": 0.05,
        "fine_step_ns": None,
        "n_fields": n_fields,
        "seed": None,
        "scene": {"scene": "recording", "file": Path(rec.path).name, "format": rec.format,
                  "units": rec.units, "import": report.to_json()},
        "camera": {"noise_sigma": 0.0},
        "source": {"kind": "recording", "file": Path(rec.path).name, "format": rec.format,
                   "rate_hz": float(rec.rate_hz), "frames": int(n)},
        "gaps": {"mode": gaps, "max_frames": max_gap_frames if gaps == "fill" else 0,
                 "per_marker": gap_info},
    }
    empty = Blobs.empty(n)
    trace = make_trace(header, t_ns, fine, empty, ft, fr, fc, fvis)
    return trace, report
