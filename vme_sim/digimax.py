"""The Datacube Digimax-7: an 8-bit digitiser followed by a programmable lookup table.

The analogue level 0..1 of a pixel is converted to 0..255 (clipped, rounded
half up) and the 256-entry lookup table (LUT) maps that grey level to the
value stored.  The paper programs the LUT as a luminance threshold: the
markers become white (255), everything else black (0).  Any other table of
256 whole numbers 0..255 may be loaded.

Because the background of a field is one constant (see
:mod:`vme_sim.camera`), the LUT is applied to the objects' patches only and
the rest of the field gets the background's one output value.  The rig films
and stores a field in one step (:meth:`Digimax.capture`): where the camera's
compiled coverage serves it, the kernel writes the stored values straight
into the field without making the analogue patches, the same bytes as
:meth:`Digimax.digitise` of :meth:`vme_sim.camera.Camera.render`.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 2.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from .camera import AnalogField, Camera, _store
from .framestore import field_image
from .files import read_npy

__all__ = ["Digimax", "threshold_lut", "check_lut", "load_lut", "adc", "white_from",
           "DEFAULT_THRESHOLD"]

DEFAULT_THRESHOLD: int = 128
"""Default grey level at and above which a pixel becomes white."""


def threshold_lut(threshold: int = DEFAULT_THRESHOLD) -> np.ndarray:
    """The paper's two-level table: 255 for grey levels >= ``threshold``, else 0.

    Parameters
    ----------
    threshold : int
        0..256 (0: all white, 256: all black).

    Returns
    -------
    ndarray of uint8, shape (256,)
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, np.integer)) \
            or not 0 <= threshold <= 256:
        raise ValueError(f"threshold must be a whole grey level in 0..256, got {threshold!r}")
    lut = np.zeros(256, np.uint8)
    lut[int(threshold):] = 255
    return lut


def check_lut(lut: Any) -> np.ndarray:
    """Validate a lookup table and return it as a fresh uint8 array of 256 entries.

    Raises
    ------
    ValueError
        If it does not have exactly 256 entries, is not of an integer dtype
        (float, bool and object tables are refused) or has values outside 0..255.
    """
    arr = np.asarray(lut)
    if arr.ndim != 1 or arr.shape[0] != 256:
        raise ValueError(f"lut must have exactly 256 entries (one per grey level), got shape "
                         f"{arr.shape}" + (f" ({arr.size} entries)" if arr.ndim == 1 else ""))
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"lut must hold whole numbers 0..255, got dtype {arr.dtype}")
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi > 255:
        raise ValueError(f"lut values must lie in 0..255, got values from {lo} to {hi}")
    return arr.astype(np.uint8)


def load_lut(path: str | os.PathLike) -> np.ndarray:
    """Read a LUT file: 256 whole numbers 0..255 (one a line or whitespace-separated), or .npy.

    Raises
    ------
    ValueError
        Naming the file, when it is missing, unreadable or not a valid table.
    """
    p = Path(path)
    try:
        if p.suffix.lower() == ".npy":
            def check(dtype, shape):   # refuse a huge declared table before reading it
                if len(shape) != 1 or shape[0] != 256:
                    raise ValueError(f"lut must have exactly 256 entries (one per grey level), "
                                     f"got shape {shape}")
            with open(p, "rb") as fh:
                arr = read_npy(fh, check)
        else:
            text = p.read_text(encoding="utf-8")
            words = text.split()
            vals = []
            for i, w in enumerate(words):
                try:
                    v = int(w)
                except ValueError:
                    raise ValueError(f"entry {i + 1} ({w[:20]!r}) is not a whole number") from None
                if not 0 <= v <= 255:
                    raise ValueError(f"entry {i + 1} ({w[:20]}) is outside the range 0..255")
                vals.append(v)
            arr = np.asarray(vals, dtype=np.int64)
        return check_lut(arr)
    except FileNotFoundError:
        raise ValueError(f"{p}: no such LUT file") from None
    except IsADirectoryError:
        raise ValueError(f"{p}: is a folder, not a LUT file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read LUT file ({exc})") from None
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None


def adc(level: np.ndarray | float) -> np.ndarray:
    """8-bit conversion of analogue levels: ``clip(floor(level * 255 + 0.5), 0, 255)`` as uint8."""
    x = np.asarray(level, dtype=np.float64) * 255.0 + 0.5
    if x.ndim == 0:
        return np.uint8(min(max(float(x), 0.0), 255.0))
    np.minimum(x, 255.0, out=x)
    np.maximum(x, 0.0, out=x)
    return x.astype(np.uint8)


def white_from(step: int, dtype=np.float64) -> float:
    """The least level of ``dtype`` that the ADC turns into a grey level >= ``step``.

    For levels ``x`` of that dtype, ``floor(clip(x*255 + 0.5, 0, 255)) >= step``
    (the arithmetic in float64, as :func:`adc` does it) holds exactly when
    ``x >= white_from(step, dtype)``: the left side is monotonic in ``x``, so
    the level is found by bisection over the dtype's ordered bit patterns and
    checked at the boundary with ``np.nextafter``.

    Parameters
    ----------
    step : int
        Grey level 1..255.
    dtype : numpy float dtype
        ``np.float32`` or ``np.float64``.

    Returns
    -------
    numpy scalar of ``dtype``
    """
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or not 1 <= step <= 255:
        raise ValueError(f"step must be a grey level in 1..255, got {step!r}")
    ft = np.dtype(dtype)
    if ft not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"dtype must be float32 or float64, got {ft}")
    it = np.dtype(np.uint32 if ft.itemsize == 4 else np.uint64)

    def value(i: int):
        return np.array(i, it).view(ft)[()]

    def reaches(x) -> bool:
        return float(x) * 255.0 + 0.5 >= step

    lo, hi = 0, int(np.array(np.inf, ft).view(it))       # +0.0 does not reach, +inf does
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if reaches(value(mid)):
            hi = mid
        else:
            lo = mid
    least = value(hi)
    below = np.nextafter(least, ft.type(-np.inf))
    if not (reaches(least) and not reaches(below)
            and adc(np.array([below, least], ft)).tolist() == [step - 1, step]):
        raise AssertionError(f"no exact threshold level for grey level {step}")  # pragma: no cover
    return least


class Digimax:
    """The digitiser: ADC and lookup table.

    Parameters
    ----------
    lut : array-like of 256 ints 0..255, optional
        The table; if omitted, :func:`threshold_lut` of ``threshold``.
    threshold : int
        Threshold of the default table (only when ``lut`` is not given).

    Examples
    --------
    >>> d = Digimax(threshold=100)
    >>> int(d.lut[99]), int(d.lut[100])
    (0, 255)
    """

    def __init__(self, lut: Any = None, threshold: int = DEFAULT_THRESHOLD) -> None:
        if lut is None:
            self._lut = threshold_lut(threshold)
            self._threshold: int | None = int(threshold)
        else:
            self._lut = check_lut(lut)
            self._threshold = None
        self._lut.setflags(write=False)
        # a two-level table 0.. / 255.. with its step inside 1..255 is applied as a comparison:
        # floor(clip(x*255 + 0.5, 0, 255)) >= t  <=>  x*255 + 0.5 >= t  for 1 <= t <= 255
        nz = np.flatnonzero(self._lut)
        self._step: int | None = None
        if len(nz) and 1 <= nz[0] <= 255 and (self._lut[nz[0]:] == 255).all():
            self._step = int(nz[0])
        # ... and so as one comparison of the level itself with the least level of its
        # dtype that reaches the step (the arithmetic is monotonic in the level)
        self._white_from: dict = {}
        if self._step is not None:
            self._white_from = {np.dtype(np.float32): white_from(self._step, np.float32),
                                np.dtype(np.float64): white_from(self._step, np.float64)}
        self._bg_value: dict = {}
        self._least32 = self._white_from.get(np.dtype(np.float32), np.float32(np.nan))

    @property
    def lut(self) -> np.ndarray:
        """The table (read-only uint8 array of 256)."""
        return self._lut

    @property
    def threshold(self) -> int | None:
        """Threshold of a default table, None for a loaded table."""
        return self._threshold

    def convert(self, level: np.ndarray | float) -> np.ndarray:
        """ADC then LUT: analogue levels -> stored values (uint8, same shape)."""
        return self._lut[adc(level)]

    def _apply(self, level: np.ndarray) -> np.ndarray:
        """:meth:`convert` of an array: one comparison for a two-level table."""
        least = self._white_from.get(getattr(level, "dtype", None))
        if least is None:
            return self._lut[adc(level)]
        return np.greater_equal(level, least).view(np.uint8) * np.uint8(255)

    def capture(self, camera: Camera, scene, k: int, seed: int = 0) -> tuple[np.ndarray, dict]:
        """Field ``k`` of ``scene`` filmed by ``camera`` and stored, and the camera's truth.

        The same field and truth as ``digitise(camera.render(scene, k, seed))`` and that
        field's ``truth``.  Where the camera's compiled coverage serves the field (no
        jitter, no noise, one to three pieces, ``camera.render`` not overridden), the
        stored values are written straight from the coverage, without the analogue
        patches (:func:`vme_sim.coverage.digitise_coverage`).

        Returns
        -------
        field : ndarray of uint8, shape (FIELD_ROWS, FIELD_COLS)
            A :func:`vme_sim.framestore.field_image`.
        truth : dict
            As :attr:`vme_sim.camera.AnalogField.truth`.
        """
        if type(camera).render is not Camera.render:     # a camera that films its own way
            a = camera.render(scene, k, seed)
            return self.digitise(a), a.truth
        got = camera._exposed(scene, k, seed)
        if got.__class__ is not AnalogField:
            _, p, bg, truth, objs, i0, i1, w = got
            out = self._background(bg)
            if _store(objs, i0, i1, w, p, bg, self._lut, self._least32, out):
                return out, truth
            got = camera._analog(got)
        return self.digitise(got), got.truth

    def _background(self, bg: float) -> np.ndarray:
        """A new field image holding the stored value of the background level ``bg``."""
        value = self._bg_value.get(bg)
        if value is None:
            value = self._lut[adc(bg)]
            if len(self._bg_value) < 64:
                self._bg_value[bg] = value
        out = field_image()
        if value:
            out.fill(value)
        return out

    def digitise(self, analog: AnalogField) -> np.ndarray:
        """The stored field: uint8 array of shape (FIELD_ROWS, FIELD_COLS).

        Written into a :func:`vme_sim.framestore.field_image` (memory the host
        reads as bytes without a copy).
        """
        if analog.full is not None:
            out = field_image()
            out[...] = self._apply(np.asarray(analog.full))
            return out
        out = self._background(analog.background)
        patches = analog.patches
        if analog.stack is not None:
            levels, places, patches = analog.stack
            conv = self._apply(levels)
            for j, r0, c0, h, w in places:
                out[r0:r0 + h, c0:c0 + w] = conv[j, :h, :w]
        for r0, c0, lev in patches:
            h, w = lev.shape
            out[r0:r0 + h, c0:c0 + w] = self._apply(lev)
        return out

    def params(self) -> dict[str, Any]:
        """JSON summary of the table: threshold (or None), white entries, a digest."""
        return {"threshold": self._threshold,
                "lut": "threshold" if self._threshold is not None else "custom",
                "lut_nonzero": int(np.count_nonzero(self._lut)),
                "lut_sha256": hashlib.sha256(self._lut.tobytes()).hexdigest()[:16]}

    def __repr__(self) -> str:
        if self._threshold is not None:
            return f"Digimax(threshold={self._threshold})"
        return f"Digimax(lut=<custom, {np.count_nonzero(self._lut)} non-zero>)"
