"""What the camera looks at: the scene protocol and its bright objects.

A scene says, for any instants, where its bright round markers are and what
other bright objects (reflections, interfering lights) there are.  Positions
are in *frame* coordinates: (row, col) in frame lines (0..512, top to bottom)
and pixels (0..384, left to right), pixel centres at whole numbers.  A
round object's ``diameter`` is its physical height in frame lines; the camera
turns it into an ellipse of ``diameter * PIXEL_ASPECT`` pixels width (see
:data:`vme_sim.video.PIXEL_ASPECT`).  Out-of-plane rotation is given by
``tilt_deg`` (how far the disc is turned out of the image plane) about an
axis in the image plane at ``tilt_axis_deg`` from the horizontal.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Blobs", "Scene"]


@dataclass(frozen=True)
class Blobs:
    """Bright round objects at ``k`` instants: every array has shape (k, n).

    Attributes
    ----------
    row, col : ndarray of float, shape (k, n)
        Centre in frame lines and pixels.
    diameter : ndarray of float, shape (k, n)
        Physical diameter in frame lines (> 0).
    tilt_deg, tilt_axis_deg : ndarray of float, shape (k, n)
        Rotation out of the image plane and the direction of its axis.
    brightness : ndarray of float, shape (k, n)
        Analogue video level the object would give a pixel it covers for the whole exposure,
        0 (black) upwards; above 1 the sensor saturates, so an over-exposed marker (a
        retro-reflector lit from the camera) stays white even when motion blur spreads it.
    visible : ndarray of bool, shape (k, n)
        False where the object is hidden (a marker covered, a light off).
    names : tuple of str, length n
        Marker names; non-marker objects are named too (``"reflection0"``...).
    """

    row: np.ndarray
    col: np.ndarray
    diameter: np.ndarray
    tilt_deg: np.ndarray
    tilt_axis_deg: np.ndarray
    brightness: np.ndarray
    visible: np.ndarray
    names: tuple[str, ...] = field(default=())

    @property
    def shape(self) -> tuple[int, int]:
        """(k instants, n objects)."""
        return self.row.shape

    @classmethod
    def empty(cls, k: int) -> "Blobs":
        """No objects at ``k`` instants (one value for each ``k``: its arrays have no
        elements, so nothing can change them)."""
        got = _EMPTY.get(k)
        if got is None:
            z = np.zeros((k, 0))
            got = cls(z, z, z, z, z, z, np.zeros((k, 0), bool), ())
            if len(_EMPTY) < 64:
                _EMPTY[k] = got
        return got

    @classmethod
    def made(cls, row, col, diameter, tilt_deg, tilt_axis_deg, brightness, visible,
             names) -> "Blobs":
        """``Blobs(row, ..., names)``, made without the frozen dataclass's ``__init__``
        (which sets one field at a time through ``object.__setattr__``): the same value,
        a few microseconds less for a scene that makes one a field."""
        obj = object.__new__(cls)
        obj.__dict__.update(row=row, col=col, diameter=diameter, tilt_deg=tilt_deg,
                            tilt_axis_deg=tilt_axis_deg, brightness=brightness,
                            visible=visible, names=names)
        return obj


_EMPTY: dict = {}


@runtime_checkable
class Scene(Protocol):
    """Anything the camera can film.

    ``markers`` and ``extras`` take a 1-D int64 array of instants (ns) and
    return :class:`Blobs` with one row per instant; they are called with many
    instants at once so that a camera can integrate an exposure window
    without a Python loop per instant.
    """

    marker_names: tuple[str, ...]
    """Stable names of the markers, in the order ``markers`` returns them."""
    background: float
    """Analogue level of everything that is not a bright object, 0..1."""

    def markers(self, t_ns: np.ndarray) -> Blobs:
        """The markers at instants ``t_ns``, shape (k, len(marker_names))."""
        ...

    def extras(self, t_ns: np.ndarray) -> Blobs:
        """Other bright objects (reflections, lights) at instants ``t_ns``."""
        ...

    def params(self) -> dict[str, Any]:
        """JSON-serialisable description, enough to build the same scene again."""
        ...
