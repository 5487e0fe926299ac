"""The CCD camera: turns a scene into the analogue video of one field.

Field ``k`` has parity ``p = k & 1``; its field row ``i`` samples frame row
``2*i + p`` and its pixel ``c`` samples column ``c`` (pixel centres at whole
numbers).  The charge of field ``k`` is transferred in the vertical blanking
just before the field is sent, so its exposure window *ends* at
``field_start_ns(k)`` and starts one exposure length earlier.

Exposure models
---------------
:class:`Interline`
    The paper's Sony AVC-D5CE: every sensor line integrates for a whole
    frame time (40 ms), so the windows of consecutive fields overlap by half.
:class:`FrameTransfer`
    Integrates for one field time (20 ms).
:class:`Shutter`
    An electronic shutter: the window is ``length_ns`` long.
:class:`Strobe`
    Stroboscopic light of ``rate_hz`` with flashes of ``flash_ns``; the image
    is made by the flashes that start inside the sensor's window.  The paper's
    limit (Discussion): a sensor integrating for ``window_ns`` allows at most
    ``1e9 / window_ns`` flashes a second if each field is to show one image,
    so 25 Hz for an interline sensor and 50 Hz for a frame-transfer one.

Motion blur is the integral over the exposure, not a filter: for every pixel
centre the camera computes the fraction of the exposure during which the
pixel lies inside each (elliptic) object.  An object's path over an
exposure interval is approximated by ``segments`` straight pieces between
instants at which the scene is sampled; over each piece the time the pixel
spends inside the moving ellipse is the interval between the two roots of a
quadratic, found in closed form.  Shape, brightness and visibility are taken
as constant over a piece (their mean, and visible only if visible at both
ends).

The analogue level of a pixel is ``background + sum(coverage * brightness)``
over the objects, saturating at 1.0 in the digitiser.  Reflective markers lit
from the camera's direction are far brighter than the threshold needs, so a
scene may give a brightness above 1 (the built-in scene uses 3.0): a blurred
streak then still crosses the threshold where each pixel is covered for
about a third of the exposure.  This is a modelling choice; the paper gives
no levels.

Only patches around the objects are computed (the background is one
constant), unless additive noise is asked for: then the whole field is
computed, which is much slower.

Coordinates are (row, col): frame lines and pixels for the scene, field lines
and pixels for what the camera delivers.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74, sections 2 and 5 (Discussion).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from .coverage import (MAX_PIECES, coverage, coverage_available, digitise_coverage,
                       merge_boxes)
from .scene.base import Blobs, Scene
from .video import (FIELD_COLS, FIELD_NS, FIELD_ROWS, FRAME_NS, PIXEL_ASPECT, field_parity,
                    field_start_ns)

__all__ = ["Interline", "FrameTransfer", "Shutter", "Strobe", "Exposure", "Camera",
           "AnalogField", "max_strobe_hz"]


# -- exposure models ---------------------------------------------------------------

@dataclass(frozen=True)
class Interline:
    """Interline-transfer sensor: integrates during a whole frame time (40 ms).

    This is the paper's camera (Sony AVC-D5CE).
    """

    @property
    def window_ns(self) -> int:
        """Length of the exposure window (ns)."""
        return FRAME_NS

    def intervals(self, k: int) -> tuple[list[tuple[int, int]], int]:
        """Exposure intervals ``[(start_ns, end_ns)]`` of field ``k`` and the unit (ns)
        that one full coverage corresponds to."""
        end = field_start_ns(k)
        return [(end - self.window_ns, end)], self.window_ns

    def params(self) -> dict[str, Any]:
        """JSON description."""
        return {"kind": "interline", "window_ms": self.window_ns / 1e6}


@dataclass(frozen=True)
class FrameTransfer(Interline):
    """Frame-transfer sensor: integrates during one field time (20 ms)."""

    @property
    def window_ns(self) -> int:
        return FIELD_NS

    def params(self) -> dict[str, Any]:
        return {"kind": "frame-transfer", "window_ms": self.window_ns / 1e6}


@dataclass(frozen=True)
class Shutter(Interline):
    """An electronic shutter open for ``length_ns`` before each field's charge transfer.

    Parameters
    ----------
    length_ns : int
        Exposure time, 0 < length_ns <= 40 ms (a frame time).
    """

    length_ns: int = 2_000_000

    def __post_init__(self) -> None:
        if (not isinstance(self.length_ns, int) or isinstance(self.length_ns, bool)
                or not 0 < self.length_ns <= FRAME_NS):
            raise ValueError(f"length_ns must be a whole number of ns in 1..{FRAME_NS}, "
                             f"got {self.length_ns!r}")

    @property
    def window_ns(self) -> int:
        return self.length_ns

    def params(self) -> dict[str, Any]:
        return {"kind": "shutter", "window_ms": self.length_ns / 1e6}


def max_strobe_hz(sensor: Interline) -> float:
    """Highest strobe rate at which every field shows one image: ``1e9 / window_ns``.

    25 Hz for :class:`Interline` (40 ms), 50 Hz for :class:`FrameTransfer`.
    """
    return 1e9 / sensor.window_ns


@dataclass(frozen=True)
class Strobe:
    """Stroboscopic exposure: flashes at ``phase_ns + n / rate_hz`` lasting ``flash_ns``.

    A flash belongs to field ``k`` when it starts inside the sensor's window
    of field ``k``; its whole duration is counted.  One full coverage is one
    flash, so with several flashes in a window (``allow_multiple=True``) each
    image is as bright as a single one and overlapping images add up.

    Parameters
    ----------
    rate_hz : float
        Flashes per second, > 0 and at most :func:`max_strobe_hz` of the
        sensor unless ``allow_multiple``.
    flash_ns : int
        Flash length (ns), > 0 and shorter than the flash period and the window.
    sensor : Interline or FrameTransfer
        The sensor that integrates the flashes (default the paper's interline).
    allow_multiple : bool
        Accept a rate above the limit: each field then shows a multiple image.
    phase_ns : int
        Time of one flash (ns); the others follow every ``1e9 / rate_hz`` ns.

    Raises
    ------
    ValueError
        Naming ``rate_hz`` when it is faster than the sensor allows.
    """

    rate_hz: float
    flash_ns: int = 50_000
    sensor: Interline = field(default_factory=Interline)
    allow_multiple: bool = False
    phase_ns: int = 0

    def __post_init__(self) -> None:
        if (isinstance(self.rate_hz, bool) or not isinstance(self.rate_hz, (int, float))
                or not math.isfinite(self.rate_hz) or self.rate_hz <= 0):
            raise ValueError(f"rate_hz must be a finite number > 0, got {self.rate_hz!r}")
        if not isinstance(self.sensor, Interline) or isinstance(self.sensor, Shutter):
            raise TypeError(f"sensor must be Interline() or FrameTransfer(), got {self.sensor!r}")
        if not isinstance(self.flash_ns, int) or isinstance(self.flash_ns, bool) or self.flash_ns <= 0:
            raise ValueError(f"flash_ns must be a whole number of ns > 0, got {self.flash_ns!r}")
        if not isinstance(self.phase_ns, int) or isinstance(self.phase_ns, bool):
            raise ValueError(f"phase_ns must be a whole number of ns, got {self.phase_ns!r}")
        limit = max_strobe_hz(self.sensor)
        if self.rate_hz * self.sensor.window_ns > 1e9 and not self.allow_multiple:
            raise ValueError(
                f"rate_hz={self.rate_hz!r} is faster than the {limit:g} Hz a sensor integrating "
                f"{self.sensor.window_ns / 1e6:g} ms allows (each field would show several "
                f"flashes); use a frame-transfer sensor or allow_multiple=True")
        if self.flash_ns >= self.period_ns or self.flash_ns > self.sensor.window_ns:
            raise ValueError(f"flash_ns={self.flash_ns!r} must be shorter than the flash period "
                             f"({self.period_ns} ns) and the window")

    @property
    def period_ns(self) -> int:
        """Time between flashes (ns), rounded to whole ns."""
        return round(1e9 / self.rate_hz)

    @property
    def window_ns(self) -> int:
        """The sensor's window (ns)."""
        return self.sensor.window_ns

    @property
    def max_strobe_hz(self) -> float:
        """The sensor's limit, see :func:`max_strobe_hz`."""
        return max_strobe_hz(self.sensor)

    def intervals(self, k: int) -> tuple[list[tuple[int, int]], int]:
        """The flashes of field ``k`` as ``[(start_ns, end_ns)]``, and the unit (one flash)."""
        end = field_start_ns(k)
        start = end - self.sensor.window_ns
        p = self.period_ns
        n0 = -((self.phase_ns - start) // p)  # first n with phase + n*p >= start
        out = []
        n = n0
        while self.phase_ns + n * p < end:
            f = self.phase_ns + n * p
            out.append((f, f + self.flash_ns))
            n += 1
        return out, self.flash_ns

    def params(self) -> dict[str, Any]:
        return {"kind": "strobe", "rate_hz": self.rate_hz, "flash_ms": self.flash_ns / 1e6,
                "sensor": self.sensor.params(), "allow_multiple": self.allow_multiple,
                "phase_ms": self.phase_ns / 1e6}


Exposure = Union[Interline, FrameTransfer, Shutter, Strobe]
"""Any exposure model: something with ``intervals(k)``, ``window_ns`` and ``params()``."""


# -- the analogue picture ------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class AnalogField:
    """The analogue video of one field, as the camera delivers it.

    Attributes
    ----------
    field : int
        Field index ``k``.
    parity : int
        ``k & 1``.
    background : float
        Level of every pixel not in a patch (when ``full`` is None).
    patches : tuple of (int, int, ndarray)
        ``(row0, col0, level)``: disjoint rectangles of the field, ``level`` of
        shape (h, w) with the analogue level (not clipped), top-left corner at
        field row ``row0`` and pixel ``col0``.
    full : ndarray of float, shape (FIELD_ROWS, FIELD_COLS), or None
        The whole field's level (only when the camera adds noise); then
        ``patches`` is empty.
    truth : dict
        Marker name -> [row, col] in field coordinates, the time-averaged
        centre over the exposure, or None when not visible.
    stack : tuple or None
        An optimisation for the digitiser: ``(levels, places, others)`` where
        ``levels`` (n, H, W) holds most patches in one array, ``places`` lists
        ``(j, row0, col0, h, w)`` (patch ``levels[j, :h, :w]`` goes at (row0,
        col0)) and ``others`` holds the remaining patches ``(row0, col0,
        level)``.  Together they are exactly ``patches``.
    """

    field: int
    parity: int
    background: float
    patches: tuple
    full: np.ndarray | None
    truth: dict
    stack: tuple | None = None

    def levels(self) -> np.ndarray:
        """The whole field's level, shape (FIELD_ROWS, FIELD_COLS) (slow; for plots and tests)."""
        if self.full is not None:
            return self.full.copy()
        out = np.full((FIELD_ROWS, FIELD_COLS), self.background)
        for r0, c0, lev in self.patches:
            out[r0:r0 + lev.shape[0], c0:c0 + lev.shape[1]] = lev
        return out


# -- the camera -------------------------------------------------------------------------

_EPS_D2 = 1e-18
"""Squared displacement (transformed units) below which a piece counts as standing still."""

_ONCE = np.arange(max(FIELD_ROWS, FIELD_COLS) + 1, dtype=np.float64)
_TWICE = 2.0 * _ONCE
_ROW_WINDOWS = tuple(np.lib.stride_tricks.sliding_window_view(
    np.arange(p, p + 2 * (2 * FIELD_ROWS + 1), 2, dtype=np.float64), FIELD_ROWS + 1)
    for p in (0, 1))
"""Per parity, row ``r`` holds the frame rows ``2*(r + i) + parity``, i = 0..FIELD_ROWS."""
_COL_WINDOWS = np.lib.stride_tricks.sliding_window_view(
    np.arange(2 * FIELD_COLS + 1, dtype=np.float64), FIELD_COLS + 1)
"""Row ``c`` holds the pixels ``c + j``, j = 0..FIELD_COLS."""
_ZERO32 = np.float32(0.0)
_ONE32 = np.float32(1.0)
_SHAPES: dict = {}
"""Objects' ellipse constants by their diameters and tilts (a scene's rarely change)."""


def _shape(diam: np.ndarray, tilt: np.ndarray, axis: np.ndarray) -> tuple:
    """``(tilted, l00, l11, l10, ext_r, ext_c)`` of objects of these shapes (cached).

    ``L = [[l00, 0], [l10, l11]]`` maps an ellipse in (row, col) pixels to the unit
    circle; ``ext_r``, ``ext_c`` are its half extents (frame lines, pixels) as lists.
    The arrays are read-only.
    """
    key = (diam.tobytes(), tilt.tobytes(), axis.tobytes())
    got = _SHAPES.get(key)
    if got is not None:
        return got
    R = diam * 0.5                                                       # (n,) frame lines
    tilted = bool(tilt.any())
    if tilted:
        tl = np.radians(tilt)
        ax = np.radians(axis)
        sa, ca = np.sin(ax), np.cos(ax)
        c2 = np.maximum(np.cos(tl), 1e-6) ** 2
        r2 = R * R
        # the ellipse's "radius matrix" M in (row, col) pixels; A = M^-1
        m_rr = r2 * (sa * sa + c2 * ca * ca)
        m_rc = r2 * sa * ca * (c2 - 1.0) * PIXEL_ASPECT
        m_cc = r2 * (ca * ca + c2 * sa * sa) * (PIXEL_ASPECT * PIXEL_ASPECT)
        det = m_rr * m_cc - m_rc * m_rc
        a_rr, a_rc, a_cc = m_cc / det, -m_rc / det, m_rr / det
        l11 = np.sqrt(a_cc)
        l10 = a_rc / l11
        l00 = np.sqrt(np.maximum(a_rr - l10 * l10, 0.0))
        ext_r, ext_c = np.sqrt(m_rr).tolist(), np.sqrt(m_cc).tolist()
        l10.setflags(write=False)
    else:
        l00 = 1.0 / R
        l11 = l00 * (1.0 / PIXEL_ASPECT)
        l10 = None
        ext_r = R.tolist()
        ext_c = (R * PIXEL_ASPECT).tolist()
    l00.setflags(write=False)
    l11.setflags(write=False)
    got = (tilted, l00, l11, l10, tuple(ext_r), tuple(ext_c))
    if len(_SHAPES) < 256:
        _SHAPES[key] = got
    return got


@dataclass(frozen=True)
class Camera:
    """A CCD camera with an exposure model, sync jitter and noise.

    Parameters
    ----------
    exposure : Interline, FrameTransfer, Shutter or Strobe
        How light is integrated (default the paper's interline sensor, 40 ms).
    jitter_px : float
        Standard deviation (pixels) of a per-line horizontal offset caused by
        imperfect synchronisation of camera and digitiser (default 0; the
        paper estimates an error of about one pixel).
    noise : float
        Standard deviation of additive noise on the analogue level (default
        0).  With noise the whole field is computed, which is much slower.
    segments : int
        Straight pieces that approximate a path over one continuous exposure
        (>= 1, default 2); a strobe flash is always one piece.  A path with
        acceleration ``a`` (lines/s^2) over a window ``T`` departs from its
        pieces by about ``a T^2 / (8 segments^2)``: for the built-in scene
        (a <= ~2500 lines/s^2, T = 40 ms) up to 0.13 frame lines with two
        pieces.  Rendering time grows with ``segments``.

    Notes
    -----
    The random offsets and noise of field ``k`` are drawn from
    ``np.random.default_rng([seed, k])``, so any field can be made again on
    its own.  Before t = 0 the scene is taken as standing still (its state at
    0), since the exposure of the first fields starts before the run does.
    An object's shape (diameter, tilt) and brightness are those of the
    middle sample of the exposure; its position follows the pieces.  The
    per-pixel arithmetic is done in float32 (coverage to about 1e-6).
    """

    exposure: Exposure = field(default_factory=Interline)
    jitter_px: float = 0.0
    noise: float = 0.0
    segments: int = 2

    def __post_init__(self) -> None:
        if not hasattr(self.exposure, "intervals"):
            raise TypeError(f"exposure must be Interline(), FrameTransfer(), Shutter(...) or "
                            f"Strobe(...), got {self.exposure!r}")
        for name in ("jitter_px", "noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not isinstance(self.segments, int) or isinstance(self.segments, bool) or self.segments < 1:
            raise ValueError(f"segments must be a whole number >= 1, got {self.segments!r}")

    def params(self) -> dict[str, Any]:
        """JSON description."""
        return {"exposure": self.exposure.params(), "jitter_px": self.jitter_px,
                "noise": self.noise, "segments": self.segments}

    # -- sampling -----------------------------------------------------------------
    def pieces(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample instants of field ``k``'s exposure and the finest straight pieces.

        Returns
        -------
        t_ns : ndarray of int64, shape (m,)
            Instants at which the scene is sampled (clipped at 0).
        i0, i1 : ndarray of intp, shape (s,)
            Piece ``j`` runs from instant ``i0[j]`` to ``i1[j]``.
        weight : ndarray of float, shape (s,)
            Duration of each piece in units of full coverage (the window, or
            one flash).
        """
        intervals, unit = self.exposure.intervals(k)
        if not isinstance(self.exposure, Strobe):
            (a, b), = intervals
            off, i0, i1, w = _continuous_pattern(b - a, self.segments, unit)
            t = off + a
            if a < 0:
                t = np.maximum(t, 0)
            return t, i0, i1, w
        ts: list[int] = []
        for a, b in intervals:
            ts.extend((a, b))
        t = np.maximum(np.asarray(ts, dtype=np.int64), 0)
        i0 = np.arange(0, len(ts), 2, dtype=np.intp)
        w = np.asarray([(b - a) / unit for a, b in intervals], dtype=np.float64)
        return t, i0, i0 + 1, w

    def truth(self, scene: Scene, k: int) -> dict[str, list[float] | None]:
        """Each marker's time-averaged centre over field ``k``'s exposure.

        Returns ``{name: [row, col] or None}`` in field coordinates
        (``(frame_row - parity) / 2``, col); None where the marker is not
        visible during the exposure (flash instants for a strobe).
        """
        t, i0, i1, w = self.pieces(k)
        return _truth(scene.markers(t), i0, i1, w, field_parity(k))

    def render(self, scene: Scene, k: int, seed: int = 0) -> AnalogField:
        """The analogue video of field ``k`` of ``scene``.

        Parameters
        ----------
        scene : Scene
            What is filmed.
        k : int
            Field index (>= 0); parity ``k & 1``.
        seed : int
            Seed of the field's jitter and noise (with ``k``).

        Returns
        -------
        AnalogField
        """
        got = self._exposed(scene, k, seed)
        return got if got.__class__ is AnalogField else self._analog(got)

    def _exposed(self, scene: Scene, k: int, seed: int):
        """Field ``k`` up to its objects' patches.

        Returns the :class:`AnalogField` when it is complete already (no object or piece,
        sync jitter, noise), else ``(k, parity, background, truth, objects, i0, i1, w)``
        for :meth:`_analog` (or for the Digimax to store straight from the coverage,
        :meth:`vme_sim.digimax.Digimax.capture`).
        """
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"k must be a field index >= 0, got {k!r}")
        k = int(k)
        p = k & 1
        t, i0, i1, w = self.pieces(k)
        mk = scene.markers(t)
        ex = scene.extras(t)
        truth = _truth(mk, i0, i1, w, p)
        bg = float(scene.background)
        jitter = None
        full = None
        if self.jitter_px > 0 or self.noise > 0:
            rng = np.random.default_rng([int(seed), k])
            if self.jitter_px > 0:
                jitter = rng.normal(0.0, self.jitter_px, FIELD_ROWS)
            if self.noise > 0:
                full = bg + rng.normal(0.0, self.noise, (FIELD_ROWS, FIELD_COLS))
        objs = _concat(mk, ex) if ex.shape[1] else mk
        if not objs.shape[1] or not len(i0):
            return AnalogField(k, p, bg, (), full, truth)
        if jitter is None and full is None:
            return (k, p, bg, truth, objs, i0, i1, w)
        patches, stack = _render(objs, i0, i1, w, p, jitter, bg)
        if full is not None:
            for r0, c0, lev in patches:
                h, wd = lev.shape
                full[r0:r0 + h, c0:c0 + wd] += lev - bg
            return AnalogField(k, p, bg, (), full, truth)
        return AnalogField(k, p, bg, tuple(patches), None, truth, stack)

    @staticmethod
    def _analog(got: tuple) -> AnalogField:
        """The :class:`AnalogField` of :meth:`_exposed`'s objects."""
        k, p, bg, truth, objs, i0, i1, w = got
        patches, stack = _render(objs, i0, i1, w, p, None, bg)
        return AnalogField(k, p, bg, tuple(patches), None, truth, stack)


@functools.lru_cache(maxsize=64)
def _continuous_pattern(length_ns: int, segments: int, unit_ns: int):
    off = np.asarray([length_ns * j // segments for j in range(segments + 1)], dtype=np.int64)
    i0 = np.arange(segments, dtype=np.intp)
    w = np.diff(off) / unit_ns
    for x in (off, i0, w):
        x.setflags(write=False)
    i1 = i0 + 1
    i1.setflags(write=False)
    return off, i0, i1, w


def _concat(a: Blobs, b: Blobs) -> Blobs:
    return Blobs(*(np.concatenate([getattr(a, f), getattr(b, f)], axis=1)
                   for f in ("row", "col", "diameter", "tilt_deg", "tilt_axis_deg",
                             "brightness", "visible")),
                 names=tuple(a.names) + tuple(b.names))


_WEIGHTS: dict = {}


_LAST_WEIGHTS: tuple = (None, None, None, 0, None)
"""The last ``(i0, i1, w, m, weights)`` for read-only pieces: a continuous exposure passes
the same (cached, read-only) arrays field after field."""


def _instant_weights(i0, i1, w, m: int) -> np.ndarray:
    """Weights of the m sampled instants whose sum gives the time average (cached)."""
    global _LAST_WEIGHTS
    last = _LAST_WEIGHTS
    if i0 is last[0] and i1 is last[1] and w is last[2] and m == last[3]:
        return last[4]
    wi = _weights_by_value(i0, i1, w, m)
    if not (i0.flags.writeable or i1.flags.writeable or w.flags.writeable):
        _LAST_WEIGHTS = (i0, i1, w, m, wi)
    return wi


def _weights_by_value(i0, i1, w, m: int) -> np.ndarray:
    key = (i0.tobytes(), i1.tobytes(), w.tobytes(), m)
    wi = _WEIGHTS.get(key)
    if wi is None:
        wi = np.zeros(m)
        half = w * (0.5 / w.sum())
        wi[i0] += half
        wi[i1] += half
        wi.setflags(write=False)
        if len(_WEIGHTS) < 256:
            _WEIGHTS[key] = wi
    return wi


def _truth(mk: Blobs, i0, i1, w, parity: int) -> dict[str, list[float] | None]:
    """Time-averaged centres (field coordinates) of the markers over the pieces.

    A piece's mean position is the mean of its ends (linear motion), so the
    average is a weighted sum of the sampled instants.
    """
    names = tuple(mk.names)
    if not names or len(i0) == 0:
        return {name: None for name in names}
    vis = mk.visible
    if np.count_nonzero(vis) == vis.size:                 # vis.all(), in a third of the time
        wi = _instant_weights(i0, i1, w, mk.row.shape[0])
        rows = (wi @ mk.row).tolist()
        cols = (wi @ mk.col).tolist()
        return {name: [round((r - parity) * 0.5, 4), round(c, 4)]
                for name, r, c in zip(names, rows, cols)}
    vis = np.asarray(vis, bool)
    ww = w[:, None] * (vis[i0] & vis[i1])
    tot = ww.sum(axis=0)
    safe = np.where(tot > 0, tot, 1.0)
    row = (((mk.row[i0] + mk.row[i1]) * 0.5) * ww).sum(axis=0) / safe
    col = (((mk.col[i0] + mk.col[i1]) * 0.5) * ww).sum(axis=0) / safe
    rows = np.round((row - parity) * 0.5, 4).tolist()
    cols = np.round(col, 4).tolist()
    return {name: ([r, c] if tt > 0 else None)
            for name, r, c, tt in zip(names, rows, cols, tot.tolist())}


def _render(b: Blobs, i0, i1, w, parity: int, jitter, background: float) -> tuple[list, tuple | None]:
    """Disjoint patches ``(row0, col0, level)`` of the objects in ``b`` over the pieces.

    Each object's ellipse is mapped to the unit circle (``q' = L q`` with
    ``A = L^T L`` its quadratic form in (row, col) pixels).  Over a piece the
    pixel, seen from the circle, moves on a straight line; it is inside for
    the fraction ``s`` of the piece with ``along/|d| - sqrt(1 - perp^2)/|d|
    <= s <= along/|d| + sqrt(1 - perp^2)/|d|`` (``along`` and ``perp`` its
    coordinates along and across the displacement ``d``), clipped to [0, 1].
    Shape and brightness are those of the middle sample instant.
    """
    obj = _objects(b, i0, i1)
    if obj is None:
        return [], None
    row, col, vis, allvis, sv, bright, tilted, l00, l11, l10, ext_r, ext_c = obj
    if jitter is None and 1 <= len(i0) <= MAX_PIECES and coverage_available():
        fr0, fc0, fr1, fc1, cov = coverage(
            row, col, np.asarray(vis, bool), i0, i1, w, bright, l00, l11, l10, ext_r, ext_c,
            parity)
        if cov is None:
            return [], None
    else:
        got = _cover_numpy(row, col, vis, allvis, sv, i0, i1, w, bright, tilted, l00, l11, l10,
                           ext_r, ext_c, parity, jitter)
        if got is None:
            return [], None
        fr0, fc0, fr1, fc1, cov = got
    # cut each object's patch to its box and merge boxes that overlap
    boxes = merge_boxes(fr0, fc0, fr1, fc1)
    out = []
    places = []
    merged = []
    for a0, b0, a1, b1, members in boxes:
        if len(members) == 1:
            j = members[0]
            lev = cov[j, :a1 - a0, :b1 - b0]
            places.append((j, a0, b0, a1 - a0, b1 - b0))
        else:
            lev = np.zeros((a1 - a0, b1 - b0), np.float32)
            for j in members:
                h_, w_ = fr1[j] - fr0[j], fc1[j] - fc0[j]
                lev[fr0[j] - a0:fr0[j] - a0 + h_, fc0[j] - b0:fc0[j] - b0 + w_] += cov[j, :h_, :w_]
            lev += background
            merged.append((a0, b0, lev))
        out.append((a0, b0, lev))
    cov += background
    return out, (cov, tuple(places), tuple(merged))


def _objects(b: Blobs, i0, i1) -> tuple | None:
    """The objects of ``b`` that are visible over some piece, ready for the coverage.

    Returns ``(row, col, vis, allvis, sv, bright, tilted, l00, l11, l10, ext_r, ext_c)``
    (``sv`` (n, s) where each object is visible over each piece, None when all are always
    visible; the shapes of :func:`_shape`), or None when no object is visible over a piece.
    """
    row, col = b.row, b.col
    vis = b.visible
    allvis = np.count_nonzero(vis) == vis.size            # vis.all()
    mid = row.shape[0] // 2
    if allvis:
        sv = None
        sel = None
    else:
        vis = np.asarray(vis, bool)
        sv = (vis[i0] & vis[i1]).T                                       # (n, s)
        keep = sv.any(axis=1)
        if not keep.any():
            return None
        sel = None if keep.all() else np.flatnonzero(keep)
        if sel is not None:
            row, col, vis, sv = row[:, sel], col[:, sel], vis[:, sel], sv[sel]
    diam = b.diameter[mid]
    bright = b.brightness[mid]
    tilt = b.tilt_deg[mid]
    axis = b.tilt_axis_deg[mid]
    if sel is not None:
        diam, bright, tilt, axis = diam[sel], bright[sel], tilt[sel], axis[sel]
    tilted, l00, l11, l10, ext_r, ext_c = _shape(diam, tilt, axis)
    return row, col, vis, allvis, sv, bright, tilted, l00, l11, l10, ext_r, ext_c


def _store(b: Blobs, i0, i1, w, parity: int, background: float, lut: np.ndarray, least,
           out: np.ndarray) -> bool:
    """Write the stored values of the objects' patches into the field ``out``, if compiled.

    The same bytes as ``lut[adc(level)]`` of :func:`_render`'s patches (no jitter), written
    by :func:`vme_sim.coverage.digitise_coverage` straight from the coverage (``least``: the
    least white float32 level of a two-level table, else NaN); ``out``
    holds the background's stored value elsewhere.  Returns False, with nothing written,
    where the compiled coverage does not serve these pieces (then the caller renders).
    """
    if not (1 <= len(i0) <= MAX_PIECES and coverage_available()):
        return False
    obj = _objects(b, i0, i1)
    if obj is not None:
        row, col, vis, _, _, bright, _, l00, l11, l10, ext_r, ext_c = obj
        digitise_coverage(row, col, vis, i0, i1, w, bright, l00, l11, l10, ext_r, ext_c,
                          parity, background, lut, least, out)
    return True

def _cover_numpy(row, col, vis, allvis: bool, sv, i0, i1, w, bright, tilted: bool, l00, l11,
                 l10, ext_r, ext_c, parity: int, jitter):
    """The reference of :func:`vme_sim.coverage.coverage`: boxes and coverage, in numpy.

    Returns ``(fr0, fc0, fr1, fc1, cov)`` (lists of int; float32 (n, H, W)), or None
    when every box is empty.  With sync ``jitter`` (one offset a field row) too.
    """
    # the sampled centres as Python floats: instants x objects
    rl, cl = row.tolist(), col.tolist()
    # bounding box of the sampled centres, grown by the ellipse's extent (Python: n is small)
    if allvis:
        # a few instants of a few objects: the extremes in Python, exactly numpy's
        rt, ct = list(zip(*rl)), list(zip(*cl))
        rmin, rmax = list(map(min, rt)), list(map(max, rt))
        cmin, cmax = list(map(min, ct)), list(map(max, ct))
    else:
        rmin = np.where(vis, row, np.inf).min(axis=0).tolist()
        rmax = np.where(vis, row, -np.inf).max(axis=0).tolist()
        cmin = np.where(vis, col, np.inf).min(axis=0).tolist()
        cmax = np.where(vis, col, -np.inf).max(axis=0).tolist()
    jmax = float(np.abs(jitter).max()) if jitter is not None else 0.0
    n = len(rmin)
    ceil, floor = math.ceil, math.floor
    fr0 = [ceil((a - e - parity) * 0.5) for a, e in zip(rmin, ext_r)]
    fr1 = [floor((a + e - parity) * 0.5) + 1 for a, e in zip(rmax, ext_r)]
    fc0 = [ceil(a - e - jmax) for a, e in zip(cmin, ext_c)]
    fc1 = [floor(a + e + jmax) + 1 for a, e in zip(cmax, ext_c)]
    # clip to the field; a box of an object off the field ends up empty
    fr0 = [x if x > 0 else 0 for x in fr0]
    fc0 = [x if x > 0 else 0 for x in fc0]
    fr1 = [x if x < FIELD_ROWS else FIELD_ROWS for x in fr1]
    fc1 = [x if x < FIELD_COLS else FIELD_COLS for x in fc1]
    H = max(map(int.__sub__, fr1, fr0))
    W = max(map(int.__sub__, fc1, fc0))
    if H <= 0 or W <= 0:
        return None
    # frame rows 2*(fr0 + i) + parity and pixels fc0 + j: whole numbers, so a window of a
    # table of them is exactly the sums the arithmetic would give
    if max(fr0) <= FIELD_ROWS:
        ys = _ROW_WINDOWS[parity][np.array(fr0), :H]                   # (n, H) frame rows
    else:
        ys = (np.array(fr0) * 2.0 + parity)[:, None] + _TWICE[:H]
    if max(fc0) <= FIELD_COLS:
        xs = _COL_WINDOWS[np.array(fc0), :W]                           # (n, W) pixels
    else:
        xs = np.array(fc0, dtype=np.float64)[:, None] + _ONCE[:W]
    u = (l00[:, None] * ys)[:, None, :, None]                          # (n, 1, H, 1)
    if jitter is not None:
        rows_idx = np.minimum(np.array(fr0)[:, None] + np.arange(H), FIELD_ROWS - 1)
        # a line shifted right by j shows at pixel c what lies at c - j
        xj = xs[:, None, :] - jitter[rows_idx][:, :, None]             # (n, H, W)
        v = l11[:, None, None] * xj
        if tilted:
            v = v + (l10[:, None] * ys)[:, :, None]
        v = v[:, None, :, :]                                           # (n, 1, H, W)
    elif tilted:
        v = ((l11[:, None] * xs)[:, None, :] + (l10[:, None] * ys)[:, :, None])[:, None, :, :]
    else:
        v = (l11[:, None] * xs)[:, None, None, :]                      # (n, 1, 1, W)
    # each piece of each object in Python floats, operation for operation numpy's:
    # start and displacement in the circle's units, 1/|d|^2 and the direction over |d|
    s = len(i0)
    i0l, i1l, wl = i0.tolist(), i1.tolist(), w.tolist()
    a00, a11 = l00.tolist(), l11.tolist()
    a10 = l10.tolist() if tilted else None
    f_u0, f_v0, f_eu, f_ev, f_inv = [], [], [], [], []                 # flat (n, s)
    for j in range(n):
        p00, p11 = a00[j], a11[j]
        p10 = a10[j] if tilted else 0.0
        for q in range(s):
            ra, ca = rl[i0l[q]][j], cl[i0l[q]][j]
            dr = rl[i1l[q]][j] - ra
            dc = cl[i1l[q]][j] - ca
            du = p00 * dr
            dv = p11 * dc
            f_u0.append(p00 * ra)
            if tilted:
                f_v0.append(p11 * ca + p10 * ra)
                dv = dv + p10 * dr
            else:
                f_v0.append(p11 * ca)
            dd = du * du + dv * dv
            if dd < _EPS_D2:
                du, dv, dd = 1e-9, 0.0, 1e-18
            inv = 1.0 / dd
            f_eu.append(du * inv)
            f_ev.append(dv * inv)
            f_inv.append(inv)
    brl = bright.tolist()
    if sv is None:
        wts = [wq * bj for wq in wl for bj in brl]                   # flat (s, n)
    else:
        svl = sv.tolist()
        wts = [(wq * bj) * (1.0 if svl[j][q] else 0.0)
               for q, wq in enumerate(wl) for j, bj in enumerate(brl)]
    f4 = np.float32
    ns_ = n * s
    flat = np.array(f_u0 + f_v0 + f_eu + f_ev + f_inv + wts)         # one array of them all
    start = flat[:2 * ns_].reshape(2, n, s, 1, 1)
    e32 = flat[2 * ns_:5 * ns_].astype(f4).reshape(3, n, s, 1, 1)
    wts = flat[5 * ns_:].reshape(s, n)
    eu, ev, inv32 = e32[0], e32[1], e32[2]                             # (n, s, 1, 1)
    U = (u - start[0]).astype(f4)                                      # (n, s, H, 1)
    V = (v - start[1]).astype(f4)                                      # (n, s, 1|H, W)
    perp = np.subtract(U * ev, V * eu)                                 # perp / |d|
    along = np.add(U * eu, V * ev)                                     # along / |d|
    np.square(perp, out=perp)
    h = np.subtract(inv32, perp, out=perp)
    np.maximum(h, _ZERO32, out=h)
    np.sqrt(h, out=h)                                                  # sqrt(1 - perp^2) / |d|
    hi = np.add(along, h)
    lo = np.subtract(along, h, out=along)
    np.minimum(hi, _ONE32, out=hi)
    np.maximum(lo, _ZERO32, out=lo)
    hi -= lo
    np.maximum(hi, _ZERO32, out=hi)                                    # covered part of the piece
    cov = np.matmul(wts.T.astype(f4)[:, None, :], hi.reshape(n, s, -1)).reshape(n, H, W)
    return fr0, fc0, fr1, fc1, cov
