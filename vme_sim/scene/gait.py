"""A subject walking on a treadmill, filmed from the side: six markers on one leg.

The leg is three rigid links (thigh, shank, foot) hanging from the hip, as in
the paper (section 2, Fig. 1).  Hip, knee and ankle follow the normative
sagittal angles of :mod:`vme_sim.scene.normative` (Winter's table).  Two
markers sit on each link, top to bottom:

========== ===== ==========================================================
name       link  place
========== ===== ==========================================================
trochanter thigh greater trochanter, just below the hip joint centre
thigh      thigh lateral thigh, above the knee
shank      shank lateral shank, below the knee
malleolus  shank lateral malleolus (the ankle joint centre, seen from the side)
heel       foot  heel (posterior calcaneus)
metatarsal foot  fifth metatarsal head
========== ===== ==========================================================

The subject faces +col (walks to the right of the picture); the camera is
stationary and looks at the side of the filmed leg.  The hip moves only a
little in the picture: it bobs twice per stride and sways fore-aft twice per
stride, both derived from the leg itself so that the stance foot stays on
the belt surface and moves backwards at the belt speed (see
:class:`GaitParams`).  The subject also wanders slowly on the belt (seeded),
and cadence and joint-angle amplitude change a little from stride to stride
(seeded, smooth).

Positions are returned in frame coordinates: (row, col) in frame lines
(0..512, top to bottom) and pixels (0..384).  One picture height in metres
(``picture_height_m``) is 512 frame lines and 288 pixels (4:3 picture, see
:data:`vme_sim.video.PIXEL_ASPECT`).

Exposure blur needs nothing from the scene: the camera integrates the
markers over its exposure window by calling :meth:`GaitScene.markers` at
many instants.  The positions are smooth in time (continuous with
continuous velocities), so the blur the camera draws is the blur of the
true motion — fastest for the swinging foot, about 2.5 m/s at mid-swing.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74: section 2 (three links, six markers, treadmill, side view), section 4
(marker diameter 1/25 of the picture height).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from ..video import PICTURE_HEIGHT_LINES, FIELD_COLS
from . import normative
from .base import Blobs

__all__ = ["MARKER_NAMES", "GaitParams", "GaitScene", "PICTURE_WIDTH_PX"]

MARKER_NAMES: tuple[str, ...] = ("trochanter", "thigh", "shank", "malleolus", "heel", "metatarsal")
"""The six markers, top to bottom (greater trochanter ... fifth metatarsal head)."""

PICTURE_WIDTH_PX: int = FIELD_COLS
# One picture height is 512 frame lines and, on a 4:3 picture 384 px wide, 288 px.
_PX_PER_HEIGHT = FIELD_COLS * 3 / 4          # 288.0
_LINES_PER_HEIGHT = float(PICTURE_HEIGHT_LINES)  # 512.0

_GRID = 2048                                  # phase samples of the lookup tables
_SWAY_HARMONICS = 4                           # of the half-stride period (2, 4, 6, 8 per stride)
_N_SINES = 6                                  # random sines of each seeded process


@dataclass(frozen=True)
class GaitParams:
    """Parameters of the walking subject and of the camera's framing.

    Lengths in metres, times in seconds, angles in degrees.

    Parameters
    ----------
    thigh_m, shank_m : float
        Hip joint centre to knee, knee to ankle joint centre (adult: 0.44, 0.43).
    ankle_height_m : float
        Ankle joint centre above the sole (0.08).
    heel_back_m, toe_front_m : float
        Sole length behind and in front of the ankle (0.07, 0.19): the heel and
        toe points on which the foot rolls.
    trochanter_m, thigh_marker_m : float
        Trochanter and thigh marker, distance down the thigh from the hip
        joint centre (0.05, 0.34: 10 cm above the knee).
    shank_marker_m : float
        Shank marker, distance down the shank from the knee (0.10).
    heel_marker_m, metatarsal_marker_m : tuple of float
        (forward, up) of the heel and fifth-metatarsal markers in the foot's
        frame, from the ankle joint centre, forward along the sole
        ((-0.07, -0.045), (0.13, -0.065)).  The malleolus marker is at the
        ankle joint centre.
    stride_s : float
        Duration of one gait cycle (default Winter's 1.1396 s).
    belt_speed_m_s : float or None
        Belt speed.  ``None`` (default) takes the speed at which this leg,
        moved through Winter's angles at ``stride_s``, actually walks: the
        step length it makes divided by the step time (1.016 m/s with the
        default lengths).  A different speed is reached by scaling the hip's
        flexion-extension excursion about its mean (``hip_gain`` in
        :meth:`GaitScene.params`) until the leg's step fits it.  Winter's own
        1.325 m/s does not fit a planar three-link leg of adult length moved
        through Winter's angles at Winter's cadence: it would need a 1.36 times
        wider hip excursion (see docs/scenes.md).
    drift_m : float
        RMS of the subject's slow fore-aft wander on the belt (0.02 m).
    variability : float
        Relative RMS of the stride-to-stride changes of cadence and of the
        joint-angle amplitudes (0.02).
    picture_height_m : float or None
        Height of the picture at the subject's distance.  ``None`` fits the
        leg's motion into the picture with a margin of one marker diameter
        above and below the markers' edges (1.025 m with the defaults).
    marker_diameter_m : float or None
        Marker diameter; ``None`` is 1/25 of the picture height (the paper).
    brightness : float
        Analogue video level of a marker that covers a pixel for the whole
        exposure, in units of full white (2.0; any finite value > 0).
        Retroreflective markers lit from the camera's direction are brighter
        than the white level: the camera saturates at 1.0, so a marker above
        1 still crosses the digitiser's threshold (level 0.5) where it covers
        a pixel for part of the exposure only, and a blurred marker stays a
        streak (paper, Discussion: fast markers blur, they do not vanish).
        The paper gives no levels, only that the exposure is to be adjusted
        carefully.  With the interline camera's 40 ms exposure the level
        matters: at 1.0 the swinging foot's markers vanish from about one
        field in ten; from about 2.5 up, the heel's and malleolus's streaks
        touch in some swing fields.  2.0 (a pixel covered for a quarter of
        the exposure is white) lies between; see docs/scenes.md.
    background : float
        Analogue video level of everything else, 0..1 (0.05).
    """

    thigh_m: float = 0.44
    shank_m: float = 0.43
    ankle_height_m: float = 0.08
    heel_back_m: float = 0.07
    toe_front_m: float = 0.19
    trochanter_m: float = 0.05
    thigh_marker_m: float = 0.34
    shank_marker_m: float = 0.10
    heel_marker_m: tuple[float, float] = (-0.07, -0.045)
    metatarsal_marker_m: tuple[float, float] = (0.13, -0.065)
    stride_s: float = normative.CYCLE_S
    belt_speed_m_s: float | None = None
    drift_m: float = 0.02
    variability: float = 0.02
    picture_height_m: float | None = None
    marker_diameter_m: float | None = None
    brightness: float = 2.0
    background: float = 0.05

    def __post_init__(self) -> None:
        positive = ("thigh_m", "shank_m", "ankle_height_m", "heel_back_m", "toe_front_m",
                    "stride_s")
        for name in positive:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        for name in ("trochanter_m", "thigh_marker_m", "shank_marker_m", "drift_m", "variability"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.thigh_marker_m > self.thigh_m or self.trochanter_m > self.thigh_m:
            raise ValueError(f"thigh markers must lie on the thigh (0..{self.thigh_m} m), got "
                             f"trochanter_m={self.trochanter_m!r}, thigh_marker_m={self.thigh_marker_m!r}")
        if self.shank_marker_m > self.shank_m:
            raise ValueError(f"shank_marker_m must lie on the shank (0..{self.shank_m} m), "
                             f"got {self.shank_marker_m!r}")
        if self.variability > 0.2:
            raise ValueError(f"variability must be at most 0.2 (20 %), got {self.variability!r}")
        for name in ("heel_marker_m", "metatarsal_marker_m"):
            v = getattr(self, name)
            if (not isinstance(v, (tuple, list)) or len(v) != 2
                    or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v)):
                raise ValueError(f"{name} must be (forward, up) in metres, got {v!r}")
            object.__setattr__(self, name, (float(v[0]), float(v[1])))
        for name in ("belt_speed_m_s", "picture_height_m", "marker_diameter_m"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not math.isfinite(v) or v <= 0):
                raise ValueError(f"{name} must be None or a finite number > 0, got {v!r}")
        v = self.brightness
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ValueError(f"brightness must be a finite level > 0 (1 = white), got {v!r}")
        v = self.background
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
            raise ValueError(f"background must be a level between 0 and 1, got {v!r}")

    def to_json(self) -> dict[str, Any]:
        """Plain JSON form (tuples become lists)."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "GaitParams":
        """Inverse of :meth:`to_json`; unknown keys are refused."""
        if not isinstance(d, dict):
            raise TypeError(f"gait parameters must be a dict, got {type(d).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown gait parameters {unknown}; known: {sorted(known)}")
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**kw)


def _angles_table(phase: np.ndarray) -> np.ndarray:
    """(3, n) normative hip, knee, ankle angles (deg) at ``phase``."""
    return np.stack(normative.joint_angles_deg(phase))


class _Sines:
    """sum_k w_k sin(2 pi f_k t + psi_k) with random f, psi: smooth, bounded, rms 1."""

    __slots__ = ("f", "psi", "w")

    def __init__(self, rng: np.random.Generator, f_lo: float, f_hi: float, n: int = _N_SINES):
        self.f = rng.uniform(f_lo, f_hi, n)
        self.psi = rng.uniform(0, 2 * np.pi, n)
        self.w = np.full(n, math.sqrt(2.0 / n))

    def value(self, t: np.ndarray) -> np.ndarray:
        return np.sin(np.multiply.outer(t, 2 * np.pi * self.f) + self.psi) @ self.w

    def integral(self, t: np.ndarray) -> np.ndarray:
        """Integral from 0 to t of the sum of cosines with the same f, psi, w."""
        om = 2 * np.pi * self.f
        return (np.sin(np.multiply.outer(t, om) + self.psi) - np.sin(self.psi)) @ (self.w / om)


class GaitScene:
    """Six markers on the leg of a subject walking on a treadmill (Scene protocol).

    Parameters
    ----------
    params : GaitParams, optional
        Subject and framing (defaults: adult leg, Winter's cadence).
    seed : int
        Seed of the slow wander on the belt and the stride-to-stride changes.

    Examples
    --------
    >>> import numpy as np
    >>> s = GaitScene(seed=0)
    >>> b = s.markers(np.arange(0, 40_000_000, 2_000_000))
    >>> b.shape
    (20, 6)

    References
    ----------
    Keemink, Hoek van Dijke and Snijders (1991), section 2 and Fig. 1.
    """

    marker_names: tuple[str, ...] = MARKER_NAMES

    def __init__(self, params: GaitParams | None = None, seed: int = 0) -> None:
        if params is None:
            params = GaitParams()
        if not isinstance(params, GaitParams):
            raise TypeError(f"params must be a GaitParams, got {type(params).__name__}")
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        self._p = params
        self._seed = int(seed)
        self.background = float(params.background)
        p = params

        self._phase_grid = np.arange(_GRID + 1) / _GRID
        ang = _angles_table(self._phase_grid)                    # (3, G+1), deg
        self._mean_deg = ang[:, :-1].mean(axis=1)
        self._dev_rad = np.radians(ang - self._mean_deg[:, None])  # excursion about the mean
        self._mean_rad = np.radians(self._mean_deg)

        natural = self._walk_speed(1.0)
        if p.belt_speed_m_s is None:
            self._gain, self._belt = 1.0, natural
        else:
            self._gain = self._solve_gain(p.belt_speed_m_s)
            self._belt = float(p.belt_speed_m_s)
        self._natural = natural
        sway, bob = self._hip_path(self._gain, self._belt)
        self._sway, self._bob = sway, bob

        rng = np.random.default_rng(self._seed)
        self._drift = _Sines(rng, 0.02, 0.15)
        self._cadence = _Sines(rng, 0.15, 0.45)
        self._amplitude = _Sines(rng, 0.15, 0.45)

        # Framing, from the nominal cycle (no wander, no variability).
        x, y = self._chain_m(self._phase_grid[:-1], np.ones(_GRID), np.zeros(_GRID))
        xmin, xmax, ymin, ymax = x.min(), x.max(), y.min(), y.max()
        if p.picture_height_m is None:
            # marker span + one diameter (two radii) + one diameter margin each side
            height = float((ymax - ymin) / (1 - 3 / 25))
        else:
            height = float(p.picture_height_m)
        self._height_m = height
        self._diameter_m = float(p.marker_diameter_m) if p.marker_diameter_m else height / 25
        self._lines_per_m = _LINES_PER_HEIGHT / height
        self._px_per_m = _PX_PER_HEIGHT / height
        self._row0 = float((_LINES_PER_HEIGHT - 1) / 2 + (ymax + ymin) / 2 * self._lines_per_m)
        self._col0 = float((PICTURE_WIDTH_PX - 1) / 2 - (xmax + xmin) / 2 * self._px_per_m)
        self._diameter_lines = self._diameter_m * self._lines_per_m
        self._build_tables()

    def _build_tables(self) -> None:
        """Frame positions on the phase grid at amplitude 1, and their rate per unit amplitude.

        :meth:`markers` interpolates these linearly in phase and adds the
        amplitude change to first order: with 2048 samples a cycle and
        amplitude changes of a few per cent, the error is below 0.1 frame line
        (0.05 line for ``variability=0.02``; exactly zero when ``variability=0``).
        """
        g = self._phase_grid
        n = g.size
        eps = 1e-3
        x0, y0 = self._chain_m(g, np.ones(n), np.zeros(n))
        x1, y1 = self._chain_m(g, np.full(n, 1 + eps), np.zeros(n))
        xm, ym = self._chain_m(g, np.full(n, 1 - eps), np.zeros(n))
        r0, c0 = self.to_frame(x0, y0)
        dr = -(y1 - ym) / (2 * eps) * self._lines_per_m
        dc = (x1 - xm) / (2 * eps) * self._px_per_m
        table = np.concatenate([r0, c0, dr, dc], axis=1)          # (G+1, 24)
        self._table = table[:-1].copy()
        self._table_step = np.diff(table, axis=0)
        s = (self._cadence, self._amplitude, self._drift)
        self._om = np.concatenate([2 * np.pi * q.f for q in s])
        self._psi = np.concatenate([q.psi for q in s])
        p = self._p
        mix = np.zeros((3 * _N_SINES, 3))
        w = self._cadence.w
        mix[:_N_SINES, 0] = p.variability * w / self._om[:_N_SINES] / p.stride_s
        mix[_N_SINES:2 * _N_SINES, 1] = p.variability * w
        mix[2 * _N_SINES:, 2] = p.drift_m * w * self._px_per_m
        self._mix = mix
        self._phase0 = float(np.sin(self._psi[:_N_SINES]) @ mix[:_N_SINES, 0])
        self._const: dict[int, tuple[np.ndarray, ...]] = {}

    # -- the leg on the phase grid ----------------------------------------------
    def _links(self, hip, knee, ankle):
        """Unit vectors: thigh and shank pointing down the link, foot forward along the sole."""
        ts = hip - knee
        beta = ts + ankle
        return (np.sin(hip), -np.cos(hip)), (np.sin(ts), -np.cos(ts)), (np.cos(beta), np.sin(beta))

    def _points_rel_hip(self, hip, knee, ankle):
        """Joint and marker positions relative to the hip joint centre, metres (x fwd, y up)."""
        p = self._p
        (tx, ty), (sx, sy), (fx, fy) = self._links(hip, knee, ankle)
        kx, ky = p.thigh_m * tx, p.thigh_m * ty
        ax, ay = kx + p.shank_m * sx, ky + p.shank_m * sy

        def foot(u, v):
            return ax + u * fx - v * fy, ay + u * fy + v * fx

        hu, hv = p.heel_marker_m
        mu, mv = p.metatarsal_marker_m
        hmx, hmy = foot(hu, hv)
        mmx, mmy = foot(mu, mv)
        xs = np.stack([p.trochanter_m * tx, p.thigh_marker_m * tx, kx + p.shank_marker_m * sx,
                       ax, hmx, mmx], axis=-1)
        ys = np.stack([p.trochanter_m * ty, p.thigh_marker_m * ty, ky + p.shank_marker_m * sy,
                       ay, hmy, mmy], axis=-1)
        heel = foot(-p.heel_back_m, -p.ankle_height_m)
        toe = foot(p.toe_front_m, -p.ankle_height_m)
        return xs, ys, heel, toe

    def _grid_angles(self, gain: float):
        hip = self._mean_rad[0] + gain * self._dev_rad[0]
        return hip, self._mean_rad[1] + self._dev_rad[1], self._mean_rad[2] + self._dev_rad[2]

    def _contact(self, gain: float):
        """Contact point (x, y rel. hip) and its belt offset on the half cycle [0, 0.5]."""
        half = _GRID // 2
        hip, knee, ankle = (a[:half + 1] for a in self._grid_angles(gain))
        _, _, (hx, hy), (tx, ty) = self._points_rel_hip(hip, knee, ankle)
        on_toe = ty < hy
        cx = np.where(on_toe, tx, hx)
        cy = np.where(on_toe, ty, hy)
        sole = self._p.heel_back_m + self._p.toe_front_m
        offset = np.where(on_toe, sole, 0.0)    # belt position of the toe point, flat foot
        return cx, cy, offset

    def _walk_speed(self, gain: float) -> float:
        """Speed at which the leg walks: the step it makes per half stride."""
        cx, _, off = self._contact(gain)
        step = (off[-1] - off[0]) + (cx[0] - cx[-1])
        return float(step / (self._p.stride_s / 2))

    def _solve_gain(self, speed: float) -> float:
        lo, hi = 0.2, 3.0
        v_lo, v_hi = self._walk_speed(lo), self._walk_speed(hi)
        if not v_lo <= speed <= v_hi:
            raise ValueError(f"belt_speed_m_s={speed!r} cannot be walked with stride_s="
                             f"{self._p.stride_s!r} by this leg (range {v_lo:.2f}..{v_hi:.2f} m/s)")
        for _ in range(50):
            mid = (lo + hi) / 2
            if self._walk_speed(mid) < speed:
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    def _hip_path(self, gain: float, speed: float):
        """Hip fore-aft sway and height over one cycle (tables on the phase grid)."""
        cx, cy, off = self._contact(gain)
        half = _GRID // 2
        ph = self._phase_grid[:half + 1]
        # stance foot's belt point moves back at the belt speed; hip = belt point - contact
        x = off - speed * self._p.stride_s * ph - cx
        y = -cy
        # the other leg carries the hip through the second half: period half a stride
        out = []
        for v in (x, y):
            coef = normative.fit_fourier(2 * ph[:-1], v[:-1], _SWAY_HARMONICS)
            coef[0] = coef[0] if v is y else 0.0
            out.append(normative.evaluate(coef, 2 * self._phase_grid))
        return out[0], out[1]

    def _chain_m(self, phase, amp, drift):
        """Marker (x, y) in metres, belt frame with the floor at y = 0, shape (k, 6)."""
        idx = np.asarray(phase) % 1.0
        g = self._phase_grid
        dev = np.stack([np.interp(idx, g, d) for d in self._dev_rad])
        hip = self._mean_rad[0] + amp * self._gain * dev[0]
        knee = self._mean_rad[1] + amp * dev[1]
        ankle = self._mean_rad[2] + amp * dev[2]
        xs, ys, _, _ = self._points_rel_hip(hip, knee, ankle)
        hx = np.interp(idx, g, self._sway) + drift
        hy = np.interp(idx, g, self._bob)
        return xs + hx[:, None], ys + hy[:, None]

    # -- time ------------------------------------------------------------------
    def phase(self, t_ns) -> np.ndarray:
        """Gait phase (cycles since heel strike at t = 0; float) at ``t_ns``."""
        t = np.asarray(t_ns, dtype=np.float64) * 1e-9
        var = self._p.variability
        return (t + var * self._cadence.integral(t)) / self._p.stride_s

    def joint_angles_deg(self, t_ns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hip, knee, ankle) angles in degrees that drive the leg at ``t_ns``."""
        t = np.asarray(t_ns, dtype=np.int64)
        idx = self.phase(t) % 1.0
        amp = 1 + self._p.variability * self._amplitude.value(t * 1e-9)
        dev = np.degrees(np.stack([np.interp(idx, self._phase_grid, d) for d in self._dev_rad]))
        gains = np.array([self._gain, 1.0, 1.0])
        return tuple(self._mean_deg[j] + amp * gains[j] * dev[j] for j in range(3))  # type: ignore

    def positions_m(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        """Marker (x forward, y up) in metres over the belt at ``t_ns``, each (k, 6)."""
        t_ns = self._check_times(t_ns)
        t = t_ns * 1e-9
        p = self._p
        amp = 1 + p.variability * self._amplitude.value(t) if p.variability else np.ones_like(t)
        drift = p.drift_m * self._drift.value(t) if p.drift_m else np.zeros_like(t)
        return self._chain_m(self.phase(t_ns), amp, drift)

    @staticmethod
    def _check_times(t_ns) -> np.ndarray:
        t = np.asarray(t_ns)
        if t.ndim != 1:
            raise ValueError(f"t_ns must be a 1-D array of instants, got shape {t.shape}")
        if t.size and t.dtype.kind not in "iu":
            raise TypeError(f"t_ns must hold whole nanoseconds (integer dtype), got {t.dtype}")
        return t.astype(np.int64, copy=False)

    # -- the Scene protocol -------------------------------------------------------
    def to_frame(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) in frame lines and pixels of points (x forward, y up) in metres."""
        return (self._row0 - np.asarray(y_m) * self._lines_per_m,
                self._col0 + np.asarray(x_m) * self._px_per_m)

    def markers(self, t_ns: np.ndarray) -> Blobs:
        """The six markers at instants ``t_ns`` (int64 ns), frame coordinates, shape (k, 6)."""
        t_ns = self._check_times(t_ns)
        t = t_ns * 1e-9
        mod = np.sin(np.multiply.outer(t, self._om) + self._psi) @ self._mix   # (k, 3)
        phase = t / self._p.stride_s + mod[:, 0] - self._phase0
        u = (phase % 1.0) * _GRID
        i = u.astype(np.intp)
        np.minimum(i, _GRID - 1, out=i)
        v = self._table[i] + (u - i)[:, None] * self._table_step[i]            # (k, 24)
        # rows and cols with their first-order amplitude change in one operation each
        # (element by element the same sums as row = v0 + da*v12, col = v6 + da*v18 + m2)
        rc = v[:, 0:12] + mod[:, 1:2] * v[:, 12:24]
        row = rc[:, 0:6]
        col = rc[:, 6:12] + mod[:, 2:3]
        k = len(t)
        const = self._const.get(k)
        if const is None:
            diam = np.full((k, 6), self._diameter_lines)
            zeros = np.zeros((k, 6))
            bright = np.full((k, 6), float(self._p.brightness))
            vis = np.ones((k, 6), bool)
            for a in (diam, zeros, bright, vis):
                a.flags.writeable = False
            const = (diam, zeros, bright, vis)
            if len(self._const) < 16:
                self._const[k] = const
        diam, zeros, bright, vis = const
        return Blobs(row=row, col=col, diameter=diam, tilt_deg=zeros, tilt_axis_deg=zeros,
                     brightness=bright, visible=vis, names=MARKER_NAMES)

    def extras(self, t_ns: np.ndarray) -> Blobs:
        """No other bright objects (see :mod:`vme_sim.scene.disturb` for some)."""
        return Blobs.empty(len(self._check_times(t_ns)))

    # -- description ------------------------------------------------------------------
    @property
    def gait_params(self) -> GaitParams:
        """The parameters the scene was built with."""
        return self._p

    @property
    def seed(self) -> int:
        return self._seed

    @property
    def belt_speed_m_s(self) -> float:
        """Belt speed (m/s): the stance foot's backward speed over the floor."""
        return self._belt

    @property
    def hip_gain(self) -> float:
        """Factor on the hip's flexion-extension excursion (1 at the natural speed)."""
        return self._gain

    @property
    def picture_height_m(self) -> float:
        return self._height_m

    @property
    def marker_diameter_m(self) -> float:
        return self._diameter_m

    @property
    def diameter_lines(self) -> float:
        """Marker diameter in frame lines (20.48 with the default framing)."""
        return self._diameter_lines

    @property
    def lines_per_m(self) -> float:
        return self._lines_per_m

    @property
    def px_per_m(self) -> float:
        return self._px_per_m

    def params(self) -> dict[str, Any]:
        """JSON description; ``GaitScene.from_params`` builds the same scene again."""
        return {
            "scene": "gait",
            "seed": self._seed,
            "gait": self._p.to_json(),
            "derived": {
                "belt_speed_m_s": self._belt,
                "natural_speed_m_s": self._natural,
                "hip_gain": self._gain,
                "picture_height_m": self._height_m,
                "marker_diameter_m": self._diameter_m,
                "diameter_lines": self._diameter_lines,
                "lines_per_m": self._lines_per_m,
                "px_per_m": self._px_per_m,
                "origin_row": self._row0,
                "origin_col": self._col0,
            },
        }

    @classmethod
    def from_params(cls, d: dict[str, Any]) -> "GaitScene":
        """Rebuild a scene from :meth:`params` (the ``derived`` part is ignored)."""
        if not isinstance(d, dict) or d.get("scene") != "gait":
            raise ValueError(f"not the parameters of a gait scene: {d!r:.80}")
        return cls(GaitParams.from_json(d.get("gait", {})), seed=int(d.get("seed", 0)))

    def __repr__(self) -> str:
        return f"GaitScene(seed={self._seed}, belt_speed_m_s={self._belt:.3f})"
