"""Claim of the Discussion: out-of-plane rotation moves a gait marker's centre by about a pixel.

"For our research, concerning the side view of a gait pattern, the deviation of the calculated
centre of the markers caused by rotation out of the sagittal plane is estimated at one pixel."

The markers are flat discs on the thigh, the shank and the foot, facing the camera.  In
walking each segment also turns about its own long axis (transverse-plane rotation), which
turns its discs out of the image plane about an axis along the segment: in the picture, an
axis at the segment's angle, which swings through the gait cycle - at 45 degrees the worst
case of the rotation claim.  Hip ab- and adduction turn the discs about the walking direction,
a horizontal axis in the picture, which gives no error (rotation claim) and is left out.

:class:`AxialRotation` is the gait scene with that rotation added: a marker on segment ``s``
is tilted by ``|amplitude[s] * sin(2 pi t / stride)|`` about the segment's direction in the
picture at that instant (thigh: trochanter to thigh marker; shank: shank marker to malleolus;
foot: heel to metatarsal).  *Assumption*: the amplitudes, by default 8 degrees for the thigh
and 10 for the shank and the foot, are typical peak transverse rotations of normal gait
(ranges of about 15-20 degrees over the cycle); the paper gives none.

Measured on the rig: FIR with ``gait6`` on the same fields of the same scene with and without
the rotation (the same seed, camera and cost table), and the deviation of every centre found
in both, in (field line, pixel) units.  Beside it the geometry alone, without pixels: the
continuous model of :mod:`fir.reproduce.rotation` at each marker's tilt and axis, worst over
where the first point P lies, in pixels.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 5 (Discussion).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from vme_sim.scene.base import Blobs
from vme_sim.scene.gait import GaitScene
from vme_sim.video import FIELD_NS, PIXEL_ASPECT

from ..program import FirProgram
from .claims import Claim, Rule
from .context import Context
from .film import Film, film_rig
from .figsave import save_figure
from .rotation import chord_construction, continuous_worst_error
from .spacing import MARKER_FRAME_LINES

__all__ = ["TITLE", "SEGMENTS", "AMPLITUDE_DEG", "AxialRotation", "rotation_deviation",
           "GAIT_ROTATION_RULE", "run"]

TITLE = "out-of-plane rotation of gait markers: the one-pixel estimate (Discussion)"

SEGMENTS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "thigh": ("trochanter", "thigh", ("trochanter", "thigh")),
    "shank": ("shank", "malleolus", ("shank", "malleolus")),
    "foot": ("heel", "metatarsal", ("heel", "metatarsal")),
}
"""Segment -> (marker at one end, marker at the other, markers on it)."""

AMPLITUDE_DEG: dict[str, float] = {"thigh": 8.0, "shank": 10.0, "foot": 10.0}
"""Assumed peak rotation of each segment about its long axis in normal gait (degrees)."""


class AxialRotation:
    """The gait scene with every marker turned out of the image plane about its segment's axis.

    Parameters
    ----------
    base : GaitScene
    amplitude_deg : mapping of str to float
        Peak rotation of each segment of :data:`SEGMENTS`, 0 <= value < 90 degrees.
    """

    def __init__(self, base: GaitScene, amplitude_deg: Mapping[str, float]) -> None:
        if not isinstance(base, GaitScene):
            raise TypeError(f"base must be a GaitScene, got {type(base).__name__}")
        if set(amplitude_deg) != set(SEGMENTS):
            raise ValueError(f"amplitude_deg must give {', '.join(SEGMENTS)}, got "
                             f"{dict(amplitude_deg)!r}")
        for k, v in amplitude_deg.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 90:
                raise ValueError(f"amplitude_deg[{k!r}] must lie in [0, 90) degrees, got {v!r}")
        self._base = base
        self._amp = {k: float(v) for k, v in amplitude_deg.items()}
        self.marker_names = base.marker_names
        self.background = base.background
        self._stride_ns = base.gait_params.stride_s * 1e9

    def markers(self, t_ns: np.ndarray) -> Blobs:
        """The base markers with each one's tilt and tilt axis at every instant."""
        b = self._base.markers(t_ns)
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        phase = np.sin(2 * np.pi * t / self._stride_ns)
        tilt = np.array(b.tilt_deg, dtype=float, copy=True)
        axis = np.array(b.tilt_axis_deg, dtype=float, copy=True)
        names = self.marker_names
        for seg, (a, z, on) in SEGMENTS.items():
            i, j = names.index(a), names.index(z)
            ang = np.degrees(np.arctan2(-(b.row[:, j] - b.row[:, i]),
                                        (b.col[:, j] - b.col[:, i]) / PIXEL_ASPECT))
            for m in on:
                k = names.index(m)
                tilt[:, k] = np.abs(self._amp[seg] * phase)
                axis[:, k] = ang
        return replace(b, tilt_deg=tilt, tilt_axis_deg=axis)

    def extras(self, t_ns: np.ndarray) -> Blobs:
        return self._base.extras(t_ns)

    def params(self) -> dict[str, Any]:
        return {"kind": "axial-rotation", "amplitude_deg": dict(self._amp),
                "base": self._base.params()}


def _continuous_px(tilt_deg: float, axis_deg: float) -> float:
    """The continuous model's worst centre error in (field line, pixel) units."""
    _, p_row = continuous_worst_error(tilt_deg, axis_deg)
    r, c = chord_construction(tilt_deg, axis_deg, p_row)        # in diameters, physical
    return math.hypot(r * MARKER_FRAME_LINES / 2, c * MARKER_FRAME_LINES * PIXEL_ASPECT)


def rotation_deviation(amplitude_deg: Mapping[str, float], costs, fields: int,
                       seed: int, *, film: Film | None = None) -> dict[str, Any]:
    """Centres found with and without the rotation on the same fields; their deviation (px).
    Both rigs film through ``film`` if given."""
    base = GaitScene(seed=seed)
    rotated = AxialRotation(base, amplitude_deg)
    program = "gait6"
    a = list(film_rig(film, base, costs=costs, seed=seed).run(FirProgram(program), fields))
    b = list(film_rig(film, rotated, costs=costs, seed=seed).run(FirProgram(program), fields))
    names = base.marker_names
    dev = {n: [] for n in names}
    for ra, rb in zip(a, b):
        for n in names:
            ca, cb = ra.result["centres"].get(n), rb.result["centres"].get(n)
            if ca is not None and cb is not None:
                dev[n].append(math.hypot(ca[0] - cb[0], ca[1] - cb[1]))
    # geometry alone: the continuous model's worst P at each marker's tilt and axis
    t = np.arange(fields, dtype=np.int64) * FIELD_NS
    m = rotated.markers(t)
    cont_px = np.zeros(m.tilt_deg.shape)
    for (i, k), tilt in np.ndenumerate(m.tilt_deg):
        cont_px[i, k] = _continuous_px(float(tilt), float(m.tilt_axis_deg[i, k]))
    per = {n: {"fields": len(v), "max_px": max(v) if v else None,
               "rms_px": float(np.sqrt(np.mean(np.square(v)))) if v else None,
               "continuous_max_px": float(cont_px[:, names.index(n)].max()),
               "tilt_max_deg": float(m.tilt_deg[:, names.index(n)].max())}
           for n, v in dev.items()}
    every = [x for v in dev.values() for x in v]
    return {"amplitude_deg": dict(amplitude_deg), "fields": fields, "plan": program,
            "markers": per, "max_px": max(every), "rms_px": float(np.sqrt(np.mean(np.square(every)))),
            "moved_fraction": float(np.mean(np.asarray(every) > 0)),
            "continuous_max_px": float(cont_px.max()),
            "deviation_by_field": {n: v for n, v in dev.items()}}


GAIT_ROTATION_RULE = Rule.holds(
    "reproduced when the deviation the rotation causes is at most one pixel (field line / pixel "
    "units): both the geometric worst case (continuous ellipse, worst P) at every marker's tilt "
    "in the gait fields and the rms change of FIR's centres on the rig",
    lambda d: d["continuous_max_px"] <= 1.0 and d["rms_px"] <= 1.0)


def _figure(ctx: Context, d: dict) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(d["markers"])
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    x = np.arange(len(names))
    ax.bar(x - 0.2, [d["markers"][n]["max_px"] or 0 for n in names], 0.4, color="tab:orange",
           label="rig: largest change of FIR's centre")
    ax.bar(x + 0.2, [d["markers"][n]["rms_px"] or 0 for n in names], 0.4, color="tab:blue",
           label="rig: rms change")
    ax.plot(x, [d["markers"][n]["continuous_max_px"] for n in names], "kD", ms=5,
            label="geometry alone: worst P, continuous ellipse")
    ax.axhline(1.0, color="tab:red", ls="--", label="the paper's estimate, 1 pixel")
    ax.set_xticks(x, [f"{n}\n(up to {d['markers'][n]['tilt_max_deg']:.0f} deg)" for n in names],
                  fontsize=8)
    ax.set_ylabel("centre deviation (field lines / pixels)")
    ax.set_xlabel("marker (largest out-of-plane rotation in the run)")
    ax.set_title("Discussion: centre deviation from out-of-plane rotation in gait")
    ax.set_ylim(0, max(1.2, 1.1 * d["max_px"]))
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(ctx, fig, "rotation_gait.png",
                       "How far each marker's centre, as FIR finds it on the rig, moves when "
                       "the segments turn about their long axes as in normal gait (bars), "
                       "against the continuous model's worst case (diamonds) and the paper's "
                       "one-pixel estimate.")


def run(ctx: Context) -> list[Claim]:
    """gait6 on the gait scene with and without the segments' axial rotation."""
    fields = ctx.pick(200, 50)
    d = rotation_deviation(AMPLITUDE_DEG, ctx.costs, fields, ctx.seed, film=ctx.film)
    ctx.scene["gait_rotation"] = {"amplitude_deg": dict(AMPLITUDE_DEG), "fields": fields,
                                  "seed": ctx.seed}
    fig = _figure(ctx, d)
    worst = max(d["markers"], key=lambda n: d["markers"][n]["max_px"] or 0)
    data = {k: v for k, v in d.items() if k != "deviation_by_field"}
    amp = ", ".join(f"{k} {v:g}" for k, v in AMPLITUDE_DEG.items())
    return [Claim(
        id="rotation-gait-pixel",
        claim="In the side view of gait, rotation of the markers out of the sagittal plane "
              "moves their calculated centres by about one pixel.",
        section="5 Discussion",
        paper="estimated at one pixel",
        emulator=(f"geometry: at most {d['continuous_max_px']:.2g} px; rig: rms "
                  f"{d['rms_px']:.2f} px, {100 * (1 - d['moved_fraction']):.0f} % of centres "
                  f"unchanged, largest {d['max_px']:.2f} px ({worst})"),
        rule=GAIT_ROTATION_RULE,
        note=(f"{fields} fields of the gait scene (seed {ctx.seed}) through the rig with gait6, "
              f"once as they are and once with each segment turned about its long axis by "
              f"amplitude x sin(2 pi t / stride) (assumed peak rotations, degrees: {amp}); the "
              f"tilt axis in the picture is the segment's direction, which swings through the "
              f"cycle. Of the centres found in both runs, {100 * d['moved_fraction']:.0f} % "
              f"moved at all: the rms change is {d['rms_px']:.2f} px and the largest "
              f"{d['max_px']:.2f} px ({worst}). Those changes are steps of the pixel grid - a "
              f"slightly narrower ellipse loses a pixel at the end of a chord, or another pixel "
              f"of a blurred streak becomes the first point P, and the middle moves by half a "
              f"pixel or more - while the geometry of the construction alone (continuous "
              f"ellipse, worst first point) moves the centre by at most "
              f"{d['continuous_max_px']:.2g} px at these tilts: the error grows with about the "
              f"fourth power of the tilt and is negligible at the 8-10 degrees of gait. The "
              f"paper's one pixel is an upper estimate; what comes near it on the rig is the "
              f"pixel grid, not the rotation."),
        data=data, figures=(fig,))]
