"""Claims of section 3.1 and Fig. 3: round markers, and what the third chord buys.

Section 3.1: "The use of circular markers makes it possible to calculate the centre of the
markers by means of a simple algorithm, regardless of the orientation of the markers."
Fig. 3 and section 2: the centre is the middle of the vertical chord through the middle of the
horizontal chord through the first point P, "however, in practice it is found that, because the
image is not precisely round, the calculated centre can deviate from the real centre in a
horizontal direction when the first point P is located close to the upper or lower rim of the
marker"; a third, horizontal chord at the level M of that centre fixes its column.

Both are measured with fir's own centre finder, :func:`fir.centre.chord_centre`, through an
:class:`fir.port.ArrayPort`, starting from *every* white pixel of each marker as P:

* **round markers** (:func:`orientation_errors`): still markers filmed by the emulated camera
  (frame-transfer exposure, no blur) and digitised, at sub-pixel places; round ones, and an
  elongated one (an ellipse whose minor axis is ``aspect`` times its major axis, drawn as a disc
  turned out of the image plane) at orientations from 0 to 90 degrees.
* **third chord** (:func:`chord_errors`): the same centre with and without the third chord.
  Without it the centre's column is the exact middle of the first chord h1..h2 (the row, the
  middle of v1..v2, is the same in both), read with two ``port.run`` calls along P's line, the
  first two runs of :func:`~fir.centre.chord_centre` itself.  Measured on the fields the rig
  stores of the gait scene (interline exposure: moving markers are slanted streaks, "not
  precisely round") and, for comparison, through a 2 ms shutter (round images), and binned by
  where P lies between the marker's top and bottom rows.  Its cost: the third chord's reads
  (``width + 1`` pixels: its white pixels and the black one that ends each run), as a share
  of all the reads of a centre, times the cost table's ``centre``.

Errors are Euclidean in (field line, pixel) units against the camera's truth (the marker's
centre averaged over the exposure).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), sections 2 and 3.1, Fig. 3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vme_sim.camera import Camera, FrameTransfer, Shutter
from vme_sim.digimax import Digimax
from vme_sim.scene.builtin import LinearMarkers
from vme_sim.scene.gait import GaitScene

from ..centre import chord_centre, run_limits
from ..port import ArrayPort
from .claims import Claim, Rule
from .context import Context
from .film import Film, film_rig
from .figsave import save_figure
from .spacing import D_ROWS, MARKER_FRAME_LINES, tile_centres

__all__ = ["TITLE", "marker_image", "pixel_centres", "orientation_errors", "chord_errors",
           "gait_chord_errors", "ROUND_RULE", "THIRD_RULE", "run"]

TITLE = "round markers (3.1) and the third chord of Fig. 3"

RIM = 0.25
"""P is near the rim when it lies in the top or bottom quarter of the marker's rows."""
_BOX = (10, 16)
"""Half-size (field lines, pixels) of the box around a marker's truth whose white pixels are P."""


def marker_image(centres: np.ndarray, aspect: float = 1.0, orientation_deg: float = 0.0,
                 velocity: tuple[float, float] | None = None, camera: Camera | None = None
                 ) -> np.ndarray:
    """Film and digitise markers of diameter 1/25 of the picture (field 0, parity 0).

    Parameters
    ----------
    centres : ndarray, shape (n, 2)
        Centres (field line, pixel) at t = 0.
    aspect : float
        Minor over major axis, 0 < aspect <= 1 (1: round).  Drawn as a disc turned
        ``acos(aspect)`` out of the image plane about an axis at ``orientation_deg``.
    orientation_deg : float
        Direction of the major axis, degrees from the horizontal.
    velocity : (float, float), optional
        Frame lines and pixels per second, the same for every marker.
    camera : Camera, optional
        Default: frame-transfer exposure, one segment (a still marker, no blur).

    Returns
    -------
    ndarray of uint8, shape (256, 384)
    """
    if not (isinstance(aspect, (int, float)) and 0 < aspect <= 1):
        raise ValueError(f"aspect must lie in (0, 1], got {aspect!r}")
    c = np.asarray(centres, dtype=float)
    start = tuple((2.0 * r, col) for r, col in c.tolist())
    vel = None if velocity is None else tuple(tuple(velocity) for _ in start)
    scene = LinearMarkers(start=start, velocity=vel, diameter=MARKER_FRAME_LINES,
                          tilt_deg=math.degrees(math.acos(aspect)),
                          tilt_axis_deg=float(orientation_deg))
    cam = camera if camera is not None else Camera(FrameTransfer(), segments=1)
    return Digimax().digitise(cam.render(scene, 0))


def pixel_centres(image: np.ndarray, truths) -> np.ndarray:
    """Centres found from every white pixel P near each truth, with and without the third chord.

    Parameters
    ----------
    image : ndarray, shape (rows, cols)
        A stored field; non-zero is white.
    truths : sequence of (row, col)
        True centres (field line, pixel); the white pixels within ``_BOX`` of each are its P.

    Returns
    -------
    ndarray, shape (m, 7)
        One row per P: ``u`` (P's place from the marker's top row, 0, to its bottom row, 1),
        the error without and with the third chord, the horizontal error without and with it
        (all in (field line, pixel) units), the third chord's reads and the centre's reads.
    """
    port = ArrayPort(image)
    lim_r, lim_c = run_limits(D_ROWS)
    white = np.asarray(image) > 0
    hr, hc = _BOX
    out = []
    for r0, c0 in truths:
        a0, b0 = int(r0) - hr, int(c0) - hc
        pts = np.argwhere(white[max(a0, 0):a0 + 2 * hr + 1, max(b0, 0):b0 + 2 * hc + 1])
        if not len(pts):
            continue
        top, bot = int(pts[:, 0].min()), int(pts[:, 0].max())
        span = max(bot - top, 1)
        for pr, pc in pts.tolist():
            r, c = pr + max(a0, 0), pc + max(b0, 0)
            before = port.reads
            ch = chord_centre(port, r, c, lim_r, lim_c)
            reads = port.reads - before
            two_col = c + (port.run(r, c, 0, 1, lim_c) - port.run(r, c, 0, -1, lim_c)) / 2
            e2, e3 = abs(two_col - c0), abs(ch.col - c0)
            dr = ch.row - r0
            out.append(((pr - top) / span, math.hypot(dr, e2), math.hypot(dr, e3), e2, e3,
                        ch.width + 1, reads))
    return np.asarray(out, dtype=float).reshape(-1, 7)


def _placements(n: int, seed: int) -> np.ndarray:
    tiles = np.asarray(tile_centres(), dtype=float)[:n]
    return tiles + np.random.default_rng(seed).uniform(0.0, 1.0, tiles.shape)


def orientation_errors(aspect: float, orientations, n: int, seed: int) -> dict[str, Any]:
    """Worst and mean centre error (px) of round and elongated markers by orientation."""
    centres = _placements(n, seed)
    round_e = pixel_centres(marker_image(centres), centres)[:, 2]
    worst, mean = [], []
    for o in orientations:
        e = pixel_centres(marker_image(centres, aspect, o), centres)[:, 2]
        worst.append(float(e.max()))
        mean.append(float(e.mean()))
    return {"aspect": aspect, "orientations_deg": [float(o) for o in orientations],
            "placements": n, "round_worst_px": float(round_e.max()),
            "round_mean_px": float(round_e.mean()), "elongated_worst_px": worst,
            "elongated_mean_px": mean}


def chord_errors(rows: np.ndarray, bins: int = 8) -> dict[str, Any]:
    """Summary of :func:`pixel_centres` rows: horizontal errors by P's place, at the rim, cost."""
    u, e2, e3 = rows[:, 0], rows[:, 3], rows[:, 4]
    rim = (u < RIM) | (u > 1 - RIM)
    edges = np.linspace(0, 1, bins + 1)
    k = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, bins - 1)
    by_two = [float(e2[k == i].mean()) if np.any(k == i) else None for i in range(bins)]
    by_three = [float(e3[k == i].mean()) if np.any(k == i) else None for i in range(bins)]
    return {"points": int(len(rows)), "rim_points": int(rim.sum()),
            "rim_mean_two_px": float(e2[rim].mean()), "rim_mean_three_px": float(e3[rim].mean()),
            "rim_worst_two_px": float(e2[rim].max()), "rim_worst_three_px": float(e3[rim].max()),
            "middle_mean_two_px": float(e2[~rim].mean()),
            "middle_mean_three_px": float(e3[~rim].mean()),
            "bin_edges": edges.tolist(), "by_place_two_px": by_two, "by_place_three_px": by_three,
            "third_reads_mean": float(rows[:, 5].mean()),
            "centre_reads_mean": float(rows[:, 6].mean())}


def gait_chord_errors(camera: Camera | None, fields, seed: int, *,
                      film: Film | None = None) -> dict[str, Any]:
    """:func:`chord_errors` over the fields the rig stores of the gait scene (filmed through
    ``film`` if given).

    Markers within 16 lines and 30 pixels of another visible marker (the malleolus and the
    heel in stance) are left out, so that every P belongs to the marker it is measured against.
    """
    scene = GaitScene(seed=seed)
    rig = film_rig(film, scene, camera=camera, seed=seed)
    rows = []
    for k in fields:
        truth = {n: p for n, p in rig.camera.truth(scene, k).items() if p is not None}
        alone = [p for n, p in truth.items()
                 if not any(abs(p[0] - q[0]) < 16 and abs(p[1] - q[1]) < 30
                            for m, q in truth.items() if m != n)]
        rows.append(pixel_centres(rig.render(k), alone))
    return chord_errors(np.concatenate(rows))


def _round_decide(d: dict) -> bool:
    w = d["elongated_worst_px"]
    ends = max(w[0], w[-1])
    return d["round_worst_px"] <= 1.0 and max(w) > max(d["round_worst_px"], ends)


ROUND_RULE = Rule.holds(
    "reproduced when the chord centre of a round marker errs by at most 1 pixel wherever P is, "
    "and an elongated marker errs more at some orientation than both the round marker and "
    "itself with its axes horizontal and vertical (so orientation matters only when the marker "
    "is not round)", _round_decide)

THIRD_RULE = Rule.holds(
    "reproduced when, on the rig's gait fields, the third chord at least halves the mean "
    "horizontal error of the centre for P in the top or bottom quarter of the marker",
    lambda d: d["gait"]["rim_mean_three_px"] <= 0.5 * d["gait"]["rim_mean_two_px"])


def _finish(ctx: Context, fig, ax, name: str, title: str, xlabel: str, ylabel: str,
            caption: str) -> str:
    """Label, save and close a one-axes figure; its file name."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    return save_figure(ctx, fig, name, caption)


def _figure(ctx: Context, orient: dict, gait: dict, shutter: dict) -> tuple[str, str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    o = orient["orientations_deg"]
    ax.plot(o, orient["elongated_worst_px"], "o-", color="tab:red",
            label=f"elongated marker (axes {orient['aspect']:g} : 1), worst P")
    ax.plot(o, orient["elongated_mean_px"], "o:", color="tab:red", ms=3,
            label="elongated marker, mean over P")
    ax.axhline(orient["round_worst_px"], color="tab:blue",
               label="round marker, worst P (any orientation)")
    ax.axhline(orient["round_mean_px"], color="tab:blue", ls=":", label="round marker, mean over P")
    n1 = _finish(ctx, fig, ax, "round_markers.png",
                 "Section 3.1: the chord centre needs a round marker",
                 "orientation of the marker's major axis (deg from horizontal)",
                 "centre error (field lines / pixels)",
                 "Centre error of fir's chord centre on still digitised markers, started from "
                 "every white pixel, against the orientation of an elongated marker; the round "
                 "marker (blue) looks the same at every orientation.")

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    mid = 0.5 * (np.asarray(gait["bin_edges"][:-1]) + np.asarray(gait["bin_edges"][1:]))
    for d, colour, label in ((gait, "tab:red", "interline 40 ms (gait as filmed)"),
                             (shutter, "tab:green", "2 ms shutter (round images)")):
        ax.plot(mid, d["by_place_two_px"], "o--", color=colour, label=f"{label}, two chords")
        ax.plot(mid, d["by_place_three_px"], "o-", color=colour, label=f"{label}, three chords")
    for x in (RIM, 1 - RIM):
        ax.axvline(x, color="gray", lw=0.8, ls=":",
                   label="rim: top and bottom quarter" if x == RIM else None)
    n2 = _finish(ctx, fig, ax, "third_chord.png", "Fig. 3: what the third horizontal chord buys",
                 "where P lies on the marker (0 = top row, 1 = bottom row)",
                 "mean horizontal centre error (pixels)",
                 "Mean horizontal error of the centre on the rig's gait fields with two chords "
                 "(dashed) and three (solid), by where the first point P lies; dotted lines "
                 "bound the top and bottom quarters (the rim).")
    return n1, n2


def run(ctx: Context) -> list[Claim]:
    """Round and elongated markers by orientation; the third chord on the gait fields."""
    n = ctx.pick(24, 8)
    orient = orientation_errors(0.5, np.arange(0, 91, 15), n, ctx.seed)
    fields = range(0, ctx.pick(120, 40), 4)
    gait = gait_chord_errors(None, fields, ctx.seed, film=ctx.film)
    shutter = gait_chord_errors(Camera(Shutter()), fields, ctx.seed, film=ctx.film)
    ctx.scene["chords"] = {"placements": n, "gait_fields": [fields.start, fields.stop,
                                                            fields.step], "seed": ctx.seed}
    fig_round, fig_third = _figure(ctx, orient, gait, shutter)
    w = orient["elongated_worst_px"]
    o = orient["orientations_deg"]
    k = int(np.argmax(w))
    round_claim = Claim(
        id="round-markers",
        claim="Circular markers let a simple algorithm find the centre regardless of the "
              "markers' orientation.",
        section="3.1",
        paper="the centre by a simple algorithm, regardless of orientation",
        emulator=(f"round: worst {orient['round_worst_px']:.2f} px (mean "
                  f"{orient['round_mean_px']:.2f}); elongated {orient['aspect']:g}:1: worst "
                  f"{w[0]:.2f} px at {o[0]:g} deg, {w[k]:.2f} px at {o[k]:g} deg, "
                  f"{w[-1]:.2f} px at {o[-1]:g} deg"),
        rule=ROUND_RULE,
        note=(f"fir's chord centre from every white pixel of {n} still markers (1/25 of the "
              f"picture, frame-transfer exposure, digitised), at random sub-pixel places. A round "
              f"marker's image is the same at every orientation, and its worst error, "
              f"{orient['round_worst_px']:.2f} px, is pixel quantisation. An elongated marker "
              f"(minor axis {orient['aspect']:g} of the major) is symmetric about the picture's "
              f"axes only with its major axis horizontal or vertical ({w[0]:.2f} and "
              f"{w[-1]:.2f} px); turned to {o[k]:g} deg the chord middles walk off the centre "
              f"and the error grows to {w[k]:.2f} px, so with such markers the centre would "
              f"depend on how each is stuck on."),
        data=orient, figures=(fig_round,))
    cost_ms = ctx.costs.centre_ns / 1e6
    share = gait["third_reads_mean"] / gait["centre_reads_mean"]
    third_claim = Claim(
        id="third-chord",
        claim="Because the image is not precisely round, the centre found from two chords can "
              "deviate horizontally when P lies near the upper or lower rim; a third "
              "horizontal chord at the centre's level corrects it (Fig. 3).",
        section="2, Fig. 3",
        paper="a deviation in a horizontal direction when P is close to the rim; the third "
              "chord removes it",
        emulator=(f"P near the rim: {gait['rim_mean_two_px']:.2f} px mean horizontal error with "
                  f"two chords, {gait['rim_mean_three_px']:.2f} px with three (worst "
                  f"{gait['rim_worst_two_px']:.1f} -> {gait['rim_worst_three_px']:.1f}); "
                  f"round images: {shutter['rim_mean_two_px']:.2f} -> "
                  f"{shutter['rim_mean_three_px']:.2f} px; cost "
                  f"{gait['third_reads_mean']:.1f} of {gait['centre_reads_mean']:.1f} reads, "
                  f"~{share * cost_ms:.2f} ms of the {cost_ms:g} ms centre"),
        rule=THIRD_RULE,
        note=(f"fir's chord centre from every white pixel P of the markers in {len(fields)} "
              f"fields of the gait scene as the rig stores them (interline camera: moving "
              f"markers are slanted streaks) and through a 2 ms shutter (round images), "
              f"{gait['points']} and {shutter['points']} starting points; markers within 16 "
              f"lines and 30 pixels of another are left out. Without the third chord the column "
              f"is the middle of the chord through P. Near the rim (P in the top or bottom "
              f"quarter of the marker's rows, {gait['rim_points']} points) the mean horizontal "
              f"error falls from {gait['rim_mean_two_px']:.2f} to "
              f"{gait['rim_mean_three_px']:.2f} px; in the middle rows from "
              f"{gait['middle_mean_two_px']:.2f} to {gait['middle_mean_three_px']:.2f} px. On "
              f"round images the third chord changes little ({shutter['rim_mean_two_px']:.2f} "
              f"-> {shutter['rim_mean_three_px']:.2f} px at the rim): what it buys is for the "
              f"images that are not round. The cost table charges a centre as one block "
              f"(`centre` = {cost_ms:g} ms); the third chord is {100 * share:.0f} % of a "
              f"centre's pixel reads, about {share * cost_ms:.2f} ms if the centre's time is "
              f"in proportion to its reads."),
        data={"gait": gait, "shutter": shutter, "third_share_of_reads": share,
              "third_chord_ms_estimate": share * cost_ms},
        figures=(fig_third,))
    return [round_claim, third_claim]
