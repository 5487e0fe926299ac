"""Built-in scenes: round markers on smooth paths, and markers on straight lines.

:class:`MovingMarkers` is what ``fir-rig run`` films when no other scene is
given: ``n`` round markers, each on its own Lissajous-like path inside its own
cell of the picture, so that markers never overlap.  :class:`LinearMarkers`
moves markers at constant velocity; tests use it to check motion blur.

Positions are (row, col) in frame lines (0..512) and pixels (0..384).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 4: markers of 1/25 of
the picture height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..video import FIELD_COLS, PICTURE_HEIGHT_LINES, PIXEL_ASPECT
from .base import Blobs

__all__ = ["MovingMarkers", "LinearMarkers"]

_TWO_PI = 2.0 * math.pi


def _check_pos(name: str, v: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return float(v)


def _check_level(name: str, v: float, high: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= high:
        raise ValueError(f"{name} must be a number in 0..{high:g}, got {v!r}")
    return float(v)


class MovingMarkers:
    """``n`` round markers on smooth Lissajous-like paths inside the picture.

    The picture (512 frame lines x 384 pixels) is cut into a grid of cells,
    one for each marker (2 rows x 3 columns for six markers); marker ``i``
    moves about its cell's centre as ``row = rc + ar sin(2 pi fr t + pr)``,
    ``col = cc + ac sin(2 pi fc t + pc)`` with frequencies drawn from
    ``freq_hz`` and amplitudes filling its cell less one marker radius, so
    markers never leave the picture and never touch each other.

    Parameters
    ----------
    n : int
        Number of markers (1..24), named ``m0``, ``m1``, ...
    diameter : float
        Physical marker diameter in frame lines (default 1/25 of the picture
        height, 20.48 lines, as in the paper).
    seed : int
        Seed of the frequencies and phases.
    freq_hz : (float, float)
        Range of the path frequencies (Hz).
    fill : float
        Fraction (0..1] of the free room in its cell that a path may use.
    brightness : float
        Analogue level of a marker (may exceed 1; see :mod:`vme_sim.camera`).
    background : float
        Analogue level of the rest of the picture, 0..1.

    Examples
    --------
    >>> s = MovingMarkers(n=6)
    >>> s.marker_names
    ('m0', 'm1', 'm2', 'm3', 'm4', 'm5')
    >>> s.markers(np.array([0, 20_000_000])).shape
    (2, 6)
    """

    def __init__(self, n: int = 6, diameter: float = PICTURE_HEIGHT_LINES / 25, seed: int = 0,
                 freq_hz: Sequence[float] = (0.2, 0.8), fill: float = 0.9,
                 brightness: float = 3.0, background: float = 0.1) -> None:
        if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= 24:
            raise ValueError(f"n must be a whole number of markers in 1..24, got {n!r}")
        self.diameter = _check_pos("diameter", diameter)
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        try:
            f_lo, f_hi = (float(x) for x in freq_hz)
        except (TypeError, ValueError):
            raise ValueError(f"freq_hz must be two numbers (low, high), got {freq_hz!r}") from None
        if not (0 <= f_lo <= f_hi and math.isfinite(f_hi)):
            raise ValueError(f"freq_hz must satisfy 0 <= low <= high, got {freq_hz!r}")
        if isinstance(fill, bool) or not isinstance(fill, (int, float)) or not 0 < fill <= 1:
            raise ValueError(f"fill must be a number in (0, 1], got {fill!r}")
        self.n = n
        self.seed = seed
        self.freq_hz = (f_lo, f_hi)
        self.fill = float(fill)
        self.brightness = _check_pos("brightness", brightness)
        self.background = _check_level("background", background, 1.0)
        self.marker_names = tuple(f"m{i}" for i in range(n))
        cols_cells = math.ceil(math.sqrt(n * 1.5))
        cols_cells = min(cols_cells, n)
        rows_cells = math.ceil(n / cols_cells)
        cell_h = PICTURE_HEIGHT_LINES / rows_cells
        cell_w = FIELD_COLS / cols_cells
        rad_r = self.diameter / 2
        rad_c = self.diameter * PIXEL_ASPECT / 2
        if cell_h < 2 * rad_r + 2 or cell_w < 2 * rad_c + 2:
            raise ValueError(f"diameter={diameter!r} is too large for {n} markers in the picture")
        idx = np.arange(n)
        self._rc = (idx // cols_cells + 0.5) * cell_h
        self._cc = (idx % cols_cells + 0.5) * cell_w
        # one pixel of margin to the cell edge, and half a pixel of rounding
        self._ar = np.full(n, self.fill * (cell_h / 2 - rad_r - 1.0))
        self._ac = np.full(n, self.fill * (cell_w / 2 - rad_c - 1.0))
        rng = np.random.default_rng(seed)
        self._fr = rng.uniform(f_lo, f_hi, n)
        self._fc = rng.uniform(f_lo, f_hi, n)
        self._pr = rng.uniform(0, _TWO_PI, n)
        self._pc = rng.uniform(0, _TWO_PI, n)
        self._wr = _TWO_PI * self._fr * 1e-9          # rad / ns
        self._wc = _TWO_PI * self._fc * 1e-9
        self._const: dict[int, tuple[np.ndarray, ...]] = {}

    def markers(self, t_ns: np.ndarray) -> Blobs:
        """The markers at instants ``t_ns`` (1-D, ns): :class:`Blobs` of shape (k, n)."""
        t = np.asarray(t_ns, dtype=np.float64).reshape(-1, 1)
        row = np.sin(self._wr * t + self._pr)
        row *= self._ar
        row += self._rc
        col = np.sin(self._wc * t + self._pc)
        col *= self._ac
        col += self._cc
        k = row.shape[0]
        const = self._const.get(k)
        if const is None:
            # shape, tilt, brightness and visibility never change: shared read-only arrays
            shape = (k, self.n)
            const = (np.full(shape, self.diameter), np.zeros(shape),
                     np.full(shape, self.brightness), np.ones(shape, bool))
            for a in const:
                a.setflags(write=False)
            if len(self._const) < 16:
                self._const[k] = const
        diam, zeros, bright, vis = const
        return Blobs(row, col, diam, zeros, zeros, bright, vis, self.marker_names)

    def extras(self, t_ns: np.ndarray) -> Blobs:
        """No other bright objects."""
        return Blobs.empty(len(np.asarray(t_ns).reshape(-1)))

    def max_speed(self) -> tuple[float, float]:
        """Highest speed of any marker: (frame lines / s, pixels / s)."""
        return (float((_TWO_PI * self._fr * self._ar).max()),
                float((_TWO_PI * self._fc * self._ac).max()))

    def params(self) -> dict[str, Any]:
        """JSON description, enough to build the same scene again."""
        return {"kind": "moving-markers", "n": self.n, "diameter": self.diameter,
                "seed": self.seed, "freq_hz": list(self.freq_hz), "fill": self.fill,
                "brightness": self.brightness, "background": self.background}

    def __repr__(self) -> str:
        return (f"MovingMarkers(n={self.n}, diameter={self.diameter!r}, seed={self.seed}, "
                f"freq_hz={self.freq_hz!r})")


@dataclass(frozen=True)
class LinearMarkers:
    """Round markers moving at constant velocity: ``pos(t) = start + velocity * t``.

    Parameters
    ----------
    start : sequence of (row, col)
        Positions at t = 0, frame lines and pixels.
    velocity : sequence of (row/s, col/s)
        Frame lines per second and pixels per second; default all still.
    diameter : float
        Physical diameter in frame lines.
    tilt_deg, tilt_axis_deg : float
        Out-of-plane rotation of every marker and its axis (degrees).
    brightness, background : float
        Analogue levels.
    """

    start: tuple = ((256.0, 192.0),)
    velocity: tuple | None = None
    diameter: float = PICTURE_HEIGHT_LINES / 25
    tilt_deg: float = 0.0
    tilt_axis_deg: float = 0.0
    brightness: float = 3.0
    background: float = 0.1

    def __post_init__(self) -> None:
        s = np.asarray(self.start, dtype=float)
        if s.ndim != 2 or s.shape[1] != 2 or len(s) == 0:
            raise ValueError(f"start must be a sequence of (row, col), got {self.start!r}")
        v = np.zeros_like(s) if self.velocity is None else np.asarray(self.velocity, dtype=float)
        if v.shape != s.shape:
            raise ValueError(f"velocity must have one (row/s, col/s) per marker, got {self.velocity!r}")
        _check_pos("diameter", self.diameter)
        _check_pos("brightness", self.brightness)
        _check_level("background", self.background, 1.0)
        object.__setattr__(self, "start", tuple(map(tuple, s.tolist())))
        object.__setattr__(self, "velocity", tuple(map(tuple, v.tolist())))

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(f"m{i}" for i in range(len(self.start)))

    def markers(self, t_ns: np.ndarray) -> Blobs:
        t = np.asarray(t_ns, dtype=np.float64).reshape(-1, 1) * 1e-9
        s = np.asarray(self.start)
        v = np.asarray(self.velocity)
        row = s[:, 0] + v[:, 0] * t
        col = s[:, 1] + v[:, 1] * t
        shape = row.shape
        return Blobs(row, col, np.full(shape, float(self.diameter)), np.full(shape, float(self.tilt_deg)),
                     np.full(shape, float(self.tilt_axis_deg)), np.full(shape, float(self.brightness)),
                     np.ones(shape, bool), self.marker_names)

    def extras(self, t_ns: np.ndarray) -> Blobs:
        return Blobs.empty(len(np.asarray(t_ns).reshape(-1)))

    def params(self) -> dict[str, Any]:
        return {"kind": "linear-markers", "start": [list(p) for p in self.start],
                "velocity": [list(p) for p in self.velocity], "diameter": self.diameter,
                "tilt_deg": self.tilt_deg, "tilt_axis_deg": self.tilt_axis_deg,
                "brightness": self.brightness, "background": self.background}
