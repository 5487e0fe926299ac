"""Trace files: a scene written down, and a scene that plays one back.

A trace holds everything needed to film exactly the same fields again and
to score a tracker against the truth.  The file is a numpy ``.npz`` archive
(compressed, written by :func:`numpy.savez_compressed` from plain arrays; read
with ``allow_pickle=False``, so opening a trace never runs code).  Keys, with
``N`` fine samples, ``M`` markers, ``E`` other bright objects, ``F`` fields:

=================== ================ ===========================================
key                 dtype, shape     meaning
=================== ================ ===========================================
header              uint8 (B,)       UTF-8 JSON object, see below
t_ns                int64 (N,)       fine instants, strictly increasing (ns)
m_row, m_col        float64 (N, M)   marker centres, FRAME lines and pixels
m_diameter          float64 (N, M)   marker diameter (frame lines)
m_tilt_deg          float64 (N, M)   out-of-plane rotation
m_tilt_axis_deg     float64 (N, M)   direction of its axis
m_brightness        float64 (N, M)   video level 0..1
m_visible           bool (N, M)      False where hidden or not recorded
x_row ... x_visible (N, E)           the same for the other bright objects
field_t_ns          int64 (F,)       field instants, field k at k * 20 ms
field_row/field_col float64 (F, M)   marker centres at the field instants, FRAME
field_centres       float64 (F, M, 2) true (row, col) in FIELD lines and pixels
                                     (field row = (frame row - parity) / 2,
                                     parity = k mod 2); NaN where not visible
=================== ================ ===========================================

Positions of a recording that are missing (gaps left open) are NaN with
``visible`` False.  The header holds ``format`` (``"fir-rig trace"``),
``version`` (:data:`TRACE_VERSION`), ``marker_names``, ``extra_names``,
``background``, ``fine_step_ns``, ``scene`` (the scene's ``params()``, seed
included), ``camera`` (``noise_sigma``), ``faults`` (None, or the faults of
tape and bus the rig should inject: an object whose keys and ranges are
:data:`vme_sim.faults.FAULT_PARAMS`), ``source`` (how the trace was made)
and, for recordings, ``gaps``.

The "true centre" of a field is the marker's position at the field's
nominal instant ``k * 20 ms``; where within its exposure the camera puts a
field is the camera's business.

:class:`TraceScene` plays a trace back.  Between fine samples it
interpolates linearly (rows, columns, diameters, tilts, brightness) and
holds the visibility of the sample at or before the instant; at a stored
instant it returns the stored values exactly.  Before the first sample and
after the last it holds the end samples.  Linear interpolation at 1 kHz is
off the true gait curve by less than 0.01 frame line (the foot's
acceleration is at most about 60 m/s^2).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2 (50 Hz fields).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..faults import NO_FAULTS, Faults
from ..files import atomic_path, read_npy
from ..video import FIELD_NS, FRAME_NS
from .base import Blobs, Scene
from .trace_schema import ARRAY_SPECS, MAX_HEADER_BYTES, check_header, max_fine_samples

__all__ = ["TRACE_FORMAT", "TRACE_VERSION", "Trace", "TraceError", "TraceScene", "record_trace",
           "load_trace", "save_trace", "field_centres", "make_trace"]

TRACE_FORMAT = "fir-rig trace"
TRACE_VERSION = 1
_BLOB_KEYS = ("row", "col", "diameter", "tilt_deg", "tilt_axis_deg", "brightness", "visible")
_OFF_PICTURE = -1000.0
_FEW = 16
"""Up to this many instants a uniform trace is interpolated with Python scalars (a camera
asks for three a field); the numbers are the same as numpy's."""


class TraceError(ValueError):
    """A trace file that cannot be read: one line naming the file and the problem."""


@dataclass(frozen=True)
class Trace:
    """A recorded scene, as held in a trace file (see the module notes).

    Attributes
    ----------
    header : dict
        The JSON header.
    t_ns : ndarray of int64, shape (N,)
        Fine instants.
    markers, extras : Blobs
        Markers (N, M) and other bright objects (N, E) at the fine instants.
    field_t_ns : ndarray of int64, shape (F,)
    field_row, field_col : ndarray, shape (F, M)
        Marker centres at the field instants in frame coordinates.
    field_centres : ndarray, shape (F, M, 2)
        True centres in field coordinates, NaN where not visible.
    """

    header: dict
    t_ns: np.ndarray
    markers: Blobs
    extras: Blobs
    field_t_ns: np.ndarray
    field_row: np.ndarray
    field_col: np.ndarray
    field_centres: np.ndarray

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(self.header["marker_names"])

    @property
    def n_fields(self) -> int:
        return int(self.field_t_ns.size)

    def field_visible(self) -> np.ndarray:
        """(F, M) bool: True where the field's true centre is known and the marker visible."""
        return np.isfinite(self.field_centres[..., 0])


def field_centres(row: np.ndarray, col: np.ndarray, visible: np.ndarray,
                  field_t_ns: np.ndarray) -> np.ndarray:
    """True centres in FIELD coordinates, (F, M, 2), from frame positions at field instants."""
    k = np.asarray(field_t_ns, dtype=np.int64) // FIELD_NS
    parity = (k & 1)[:, None]
    out = np.stack([(row - parity) / 2.0, np.asarray(col, dtype=float)], axis=-1)
    out[~np.asarray(visible, bool)] = np.nan
    return out


def _check_count(name: str, v) -> int:
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{name} must be a whole number >= 1, got {v!r}")
    return int(v)


def record_trace(scene: Scene, n_fields: int, *, fine_rate_hz: int = 1000,
                 source: dict[str, Any] | None = None) -> Trace:
    """Sample ``scene`` into a trace of ``n_fields`` fields.

    Fine samples run from one frame time (40 ms, the longest exposure) before
    field 0 to the start of field ``n_fields``, at ``fine_rate_hz``.

    Parameters
    ----------
    scene : Scene
    n_fields : int
        Fields of 20 ms.
    fine_rate_hz : int
        Fine sampling rate; its period must divide 20 ms (50, 100, 250, 500, 1000, ... Hz).
    source : dict, optional
        Stored in the header under ``source`` (what made the trace).
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a Scene, got {type(scene).__name__}")
    n_fields = _check_count("n_fields", n_fields)
    fine_rate_hz = _check_count("fine_rate_hz", fine_rate_hz)
    step = 1_000_000_000 // fine_rate_hz
    if step * fine_rate_hz != 1_000_000_000 or FIELD_NS % step:
        raise ValueError(f"fine_rate_hz must be a rate whose period divides 20 ms, got {fine_rate_hz!r}")
    t = np.arange(-FRAME_NS, n_fields * FIELD_NS + step, step, dtype=np.int64)
    m = scene.markers(t)
    x = scene.extras(t)
    ft = np.arange(n_fields, dtype=np.int64) * FIELD_NS
    fm = scene.markers(ft)
    params = scene.params()
    header = {
        "format": TRACE_FORMAT,
        "version": TRACE_VERSION,
        "marker_names": list(scene.marker_names),
        "extra_names": list(x.names),
        "background": float(scene.background),
        "fine_step_ns": int(step),
        "n_fields": n_fields,
        "seed": params.get("seed"),
        "scene": params,
        "camera": {"noise_sigma": float(params.get("camera", {}).get("noise_sigma", 0.0))},
        "faults": params.get("faults"),
        "source": source or {"kind": "synthetic"},
        "gaps": None,
    }
    return make_trace(header, t, m, x, ft, fm.row, fm.col, fm.visible)


def make_trace(header: dict, t_ns, markers: Blobs, extras: Blobs, field_t_ns, field_row,
               field_col, field_visible) -> Trace:
    """Assemble a :class:`Trace` (centres in field coordinates are derived here)."""
    fr = np.asarray(field_row, dtype=float)
    fc = np.asarray(field_col, dtype=float)
    vis = np.asarray(field_visible, bool) & np.isfinite(fr) & np.isfinite(fc)
    return Trace(header=header, t_ns=np.asarray(t_ns, dtype=np.int64), markers=markers,
                 extras=extras, field_t_ns=np.asarray(field_t_ns, dtype=np.int64),
                 field_row=fr, field_col=fc,
                 field_centres=field_centres(fr, fc, vis, field_t_ns))


def _arrays(trace: Trace) -> dict[str, np.ndarray]:
    out = {"header": np.frombuffer(json.dumps(trace.header).encode("utf-8"), dtype=np.uint8),
           "t_ns": trace.t_ns}
    for prefix, b in (("m_", trace.markers), ("x_", trace.extras)):
        for k in _BLOB_KEYS:
            a = getattr(b, k)
            out[prefix + k] = np.asarray(a, dtype=bool if k == "visible" else np.float64)
    out["field_t_ns"] = trace.field_t_ns
    out["field_row"] = trace.field_row
    out["field_col"] = trace.field_col
    out["field_centres"] = trace.field_centres
    return out


def save_trace(trace: Trace, path: str | os.PathLike) -> Path:
    """Write ``trace`` to ``path`` (an ``.npz`` file), atomically; returns the path."""
    if not isinstance(trace, Trace):
        raise TypeError(f"trace must be a Trace, got {type(trace).__name__}")
    arrays = _arrays(trace)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return Path(path)


_DTYPES = {"i": np.dtype("<i8"), "f": np.dtype("<f8"), "b": np.dtype("bool"),
           "u": np.dtype("uint8")}
_NPY_HEADER_MAX = 4096      # bytes of a member's .npy header, beyond its data


class _Archive:
    """The members of a trace's npz archive, each read only after its declared size and its
    .npy header were checked (see :mod:`vme_sim.scene.trace_schema`)."""

    def __init__(self, zf: zipfile.ZipFile, path: Path) -> None:
        self._zf = zf
        self._path = path
        self._infos = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith(".npy")}
        self.context = ""     # what the expected shapes come from, for messages

    def refuse_oversized(self, budget: int) -> None:
        """Refuse (unread) any member that declares more bytes than ``budget``, the most a
        whole trace of this header can hold: a member no trace needs is never read, but one
        this large is a decompression bomb, not a trace."""
        for info in self._zf.infolist():
            if info.file_size > budget:
                raise TraceError(f"{self._path}: member {info.filename!r} declares "
                                 f"{info.file_size} bytes, more than a whole trace of this "
                                 f"header holds ({budget}); not read")

    def read(self, key: str, kind: str, shape: tuple[int | None, ...],
             max_items: int | None = None) -> np.ndarray:
        """Member ``key`` of dtype kind ``kind`` and ``shape`` (None: any length, at most
        ``max_items``), refused before its data are read if it declares anything else."""
        p = self._path
        info = self._infos.get(key)
        if info is None:
            raise TraceError(f"{p}: not a complete trace: key {key!r} is missing")
        want = _DTYPES[kind]

        def check(dtype: np.dtype, got: tuple[int, ...]) -> None:
            if dtype.kind != want.kind or len(got) != len(shape):
                raise TraceError(f"{p}: key {key!r} must be {want} with {len(shape)} "
                                 f"dimension(s), got {dtype} with shape {got}")
            if any(w is not None and g != w for g, w in zip(got, shape)):
                raise TraceError(f"{p}: key {key!r} has shape {got}, expected {shape}"
                                 f"{self.context}")
            n = math.prod(got)
            if max_items is not None and n > max_items:
                raise TraceError(f"{p}: key {key!r} declares {n} values; at most {max_items} "
                                 f"for this trace")
            if info.file_size > _NPY_HEADER_MAX + n * dtype.itemsize:
                raise TraceError(f"{p}: key {key!r} holds {info.file_size} bytes, more than its "
                                 f"shape {got} needs; not read")

        # the archive's declared size first: nothing is decompressed beyond what the shape allows
        limit = max_items if max_items is not None else math.prod(s or 1 for s in shape)
        if info.file_size > _NPY_HEADER_MAX + limit * want.itemsize:
            raise TraceError(f"{p}: key {key!r} holds {info.file_size} bytes, more than a trace "
                             f"of this header may hold; not read")
        try:
            with self._zf.open(info) as fh:
                return read_npy(fh, check)
        except TraceError:
            raise
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise TraceError(f"{p}: key {key!r}: {exc}") from None


def _check_values(path: Path, key: str, a: np.ndarray) -> None:
    spec = ARRAY_SPECS[key]
    if spec.lo is None or a.size == 0:
        return
    bad = ~((a >= spec.lo) & (a <= spec.hi))
    if spec.nan_ok:
        bad &= ~np.isnan(a)
    if bad.any():
        i = tuple(int(x) for x in np.argwhere(bad)[0])
        raise TraceError(f"{path}: key {key!r} holds {a[i]!r} at {i}, outside its range "
                         f"{spec.lo:g}..{spec.hi:g}" + (" (or NaN)" if spec.nan_ok else ""))


def load_trace(path: str | os.PathLike) -> Trace:
    """Read and check a trace file (against :mod:`vme_sim.scene.trace_schema`).

    Only the members a trace has are read, each after its declared size and shape were
    checked against the header, so a file cannot make this read more than the header's
    fields allow.

    Raises
    ------
    TraceError
        Naming the file and the key: unreadable, not an npz archive, a missing key, a
        wrong dtype, shape or size, a value out of range, an unknown format or version,
        bad header JSON or a header entry of the wrong type or range.
    """
    p = Path(path)
    if not p.is_file():
        raise TraceError(f"{p}: no such trace file")
    try:
        with zipfile.ZipFile(p) as zf:
            return _load(_Archive(zf, p), p)
    except (OSError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise TraceError(f"{p}: not a readable trace file ({type(exc).__name__}: {exc})") from None


def _load(z: _Archive, p: Path) -> Trace:
    raw = z.read("header", "u", (None,), max_items=MAX_HEADER_BYTES)
    try:
        header = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TraceError(f"{p}: header is not UTF-8 JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != TRACE_FORMAT:
        raise TraceError(f"{p}: header does not say format {TRACE_FORMAT!r}")
    if header.get("version") != TRACE_VERSION:
        raise TraceError(f"{p}: trace format version {header.get('version')!r} is not supported "
                         f"(this program reads version {TRACE_VERSION})")
    msg = check_header(header)
    if msg:
        raise TraceError(f"{p}: {msg}")
    try:
        Faults.from_params(header.get("faults"))
    except (TypeError, ValueError) as exc:
        raise TraceError(f"{p}: header entry 'faults': {exc}") from None
    names = tuple(header["marker_names"])
    extra_names = tuple(header["extra_names"])
    f = header["n_fields"]
    sizes = {"M": len(names), "E": len(extra_names), "F": f, "2": 2}
    z.context = (f" (from the header: n_fields {f}, {len(names)} marker_names, "
                 f"{len(extra_names)} extra_names)")
    n_max = max_fine_samples(f)
    z.refuse_oversized(MAX_HEADER_BYTES + 8 * (
        n_max * (1 + 7 * (len(names) + len(extra_names))) + f * (1 + 4 * len(names))))
    t = z.read("t_ns", "i", (None,), max_items=n_max)
    n = t.size
    if n < 1 or np.any(np.diff(t) <= 0):
        raise TraceError(f"{p}: t_ns must be non-empty and strictly increasing")
    sizes["N"] = n
    arrays = {}
    for key, spec in ARRAY_SPECS.items():
        if key == "t_ns":
            continue
        a = z.read(key, spec.kind, tuple(sizes[d] for d in spec.shape))
        _check_values(p, key, a)
        arrays[key] = a
    _check_values(p, "t_ns", t)
    ft = arrays["field_t_ns"]
    if not np.array_equal(ft, np.arange(f, dtype=np.int64) * FIELD_NS):
        raise TraceError(f"{p}: field_t_ns must be k * {FIELD_NS} ns for k = 0, 1, ...")
    blobs = [Blobs(names=nm, **{k: arrays[prefix + k] for k in _BLOB_KEYS})
             for prefix, nm in (("m_", names), ("x_", extra_names))]
    return Trace(header=header, t_ns=t.astype(np.int64), markers=blobs[0], extras=blobs[1],
                 field_t_ns=ft.astype(np.int64), field_row=arrays["field_row"],
                 field_col=arrays["field_col"], field_centres=arrays["field_centres"])


class _Player:
    """Linear interpolation of one set of blobs over the fine instants."""

    def __init__(self, t: np.ndarray, b: Blobs) -> None:
        self.t = t
        self.names = b.names
        self.n = b.shape[1]
        row, col = _fill(b.row), _fill(b.col)
        stack = np.concatenate([row, col, _fill(b.diameter, 1.0), b.tilt_deg, b.tilt_axis_deg,
                                b.brightness], axis=1)
        self.vals = stack
        self.step = np.diff(stack, axis=0)
        self.visible = np.asarray(b.visible, bool) & np.isfinite(b.row) & np.isfinite(b.col)
        d = np.diff(t)
        self.uniform = bool(d.size and np.all(d == d[0]))
        self.dt = int(d[0]) if d.size else 1

    def __call__(self, t_ns: np.ndarray) -> Blobs:
        t = np.asarray(t_ns, dtype=np.int64)
        if self.n == 0:  # nothing to interpolate (a trace without extras)
            return Blobs.empty(t.size)
        n_t = self.t.size
        if self.uniform and 1 < n_t and t.ndim == 1 and t.size <= _FEW:
            return self._few(t.tolist())
        if n_t == 1:
            i = np.zeros(t.shape, np.intp)
            w = np.zeros(t.shape)
        elif self.uniform:
            rel = t - self.t[0]
            i = np.clip(rel // self.dt, 0, n_t - 2).astype(np.intp)
            w = np.clip((rel - i * self.dt) / self.dt, 0.0, 1.0)
        else:
            i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n_t - 2)
            w = np.clip((t - self.t[i]) / (self.t[i + 1] - self.t[i]), 0.0, 1.0)
        if n_t == 1:
            v = np.broadcast_to(self.vals[0], (t.size, self.vals.shape[1]))
            vis = np.broadcast_to(self.visible[0], (t.size, self.n))
        else:
            v = self.vals[i] + w[:, None] * self.step[i]
            v = np.where((w == 0)[:, None], self.vals[i], v)       # exact at stored instants
            at = np.where(w >= 1.0, i + 1, i)
            vis = self.visible[at]
        return self._blobs(v, np.array(vis))

    def _few(self, ts: list) -> Blobs:
        """The uniform case for a few instants: the same numbers, with the indices and
        weights worked out in Python (``float(a) / float(b)`` is numpy's int64 true
        division) and no arithmetic at all when every instant is a stored one."""
        t0, dt, hi = int(self.t[0]), self.dt, self.t.size - 2
        fdt = float(dt)
        idx, wts, at = [], [], []
        exact = True
        for x in ts:
            rel = x - t0
            j = rel // dt
            j = 0 if j < 0 else (hi if j > hi else j)
            f = float(rel - j * dt) / fdt
            f = 0.0 if f < 0.0 else (1.0 if f > 1.0 else f)
            idx.append(j)
            wts.append(f)
            at.append(j + 1 if f >= 1.0 else j)
            if f != 0.0:
                exact = False
        # take() with an index array: a third of the time of indexing with a list
        i = np.array(idx, np.intp)
        if exact:                # every instant a stored one: at == idx
            return self._blobs(self.vals.take(i, axis=0), self.visible.take(i, axis=0))
        w = np.array(wts)
        base = self.vals.take(i, axis=0)
        v = np.where((w == 0)[:, None], base, base + w[:, None] * self.step.take(i, axis=0))
        return self._blobs(v, self.visible.take(np.array(at, np.intp), axis=0))

    def _blobs(self, v: np.ndarray, vis: np.ndarray) -> Blobs:
        n = self.n
        return Blobs.made(v[:, 0:n], v[:, n:2 * n], v[:, 2 * n:3 * n], v[:, 3 * n:4 * n],
                          v[:, 4 * n:5 * n], v[:, 5 * n:6 * n], vis, self.names)


def _fill(a: np.ndarray, default: float = _OFF_PICTURE) -> np.ndarray:
    """Non-finite entries replaced by the last finite one before (else after, else default)."""
    a = np.array(a, dtype=float, copy=True)
    if np.all(np.isfinite(a)):
        return a
    n = a.shape[0]
    for j in range(a.shape[1]):
        ok = np.isfinite(a[:, j])
        if not ok.any():
            a[:, j] = default
            continue
        idx = np.where(ok, np.arange(n), -1)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(ok))
        idx[idx < 0] = first
        a[:, j] = a[idx, j]
    return a


class TraceScene:
    """A scene that plays a trace back (Scene protocol); see the module notes.

    Parameters
    ----------
    source : str, path or Trace
        A trace file or a loaded trace.
    """

    def __init__(self, source: "str | os.PathLike | Trace") -> None:
        if isinstance(source, Trace):
            trace, path = source, None
        elif isinstance(source, (str, os.PathLike)):
            trace, path = load_trace(source), str(source)
        else:
            raise TypeError(f"source must be a trace file or a Trace, got {type(source).__name__}")
        self._trace = trace
        self._path = path
        self.marker_names: tuple[str, ...] = trace.marker_names
        self.background = float(trace.header.get("background", 0.0))
        self._m = _Player(trace.t_ns, trace.markers)
        self._x = _Player(trace.t_ns, trace.extras)

    @property
    def trace(self) -> Trace:
        return self._trace

    @property
    def t_range_ns(self) -> tuple[int, int]:
        """First and last stored instants."""
        return int(self._trace.t_ns[0]), int(self._trace.t_ns[-1])

    @property
    def noise_sigma(self) -> float:
        """Video noise recorded for the camera (0 if none)."""
        return float((self._trace.header.get("camera") or {}).get("noise_sigma", 0.0))

    @property
    def faults(self) -> Faults:
        """Faults of tape and bus recorded for the rig (none if the header has none)."""
        f = self._trace.header.get("faults")
        return NO_FAULTS if f is None else Faults.from_params(f)

    def markers(self, t_ns: np.ndarray) -> Blobs:
        """Markers at ``t_ns`` interpolated from the trace, frame coordinates."""
        return self._m(t_ns)

    def extras(self, t_ns: np.ndarray) -> Blobs:
        """Other bright objects at ``t_ns`` interpolated from the trace."""
        return self._x(t_ns)

    def params(self) -> dict[str, Any]:
        """The trace's file (if any) and the parameters of the scene it was made from."""
        return {"scene": "trace", "path": self._path, "recorded": self._trace.header.get("scene"),
                "seed": self._trace.header.get("seed"),
                "camera": self._trace.header.get("camera") or {"noise_sigma": 0.0}}
