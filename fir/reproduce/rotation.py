"""Claim 5 (Discussion): a marker turned out of the image plane makes the chord centre err.

The paper: rotation on a vertical or horizontal axis introduces no error; the largest error is
when the axis meets the horizontal at 45 degrees; up to 30 degrees the calculated centre is off
by less than 2 % of the marker's diameter, at 45 degrees by 10 %.

A round marker of diameter ``d`` turned by ``tilt`` about an axis in the image plane at ``axis``
degrees from the horizontal is seen as an ellipse: semi-axis ``d/2`` along the axis and
``d/2 * cos(tilt)`` across it.  Two models of the Fig. 3 construction (horizontal chord through
the first point P, vertical chord at its middle, horizontal chord at the middle M of that, whose
middle is the centre) are computed:

* the **continuous model** (:func:`chord_construction`, :func:`continuous_worst_error`): exact
  chord geometry on the continuous ellipse.  For the ellipse ``q^T A q <= 1`` (``q`` = (row, col)
  from the true centre) the middle of a horizontal chord at row ``y`` is at col
  ``-A_rc / A_cc * y`` and the middle of a vertical chord at col ``x`` is at row
  ``-A_rc / A_rr * x``, so the construction returns row ``k * P_row`` and col
  ``-A_rc / A_cc * k * P_row`` with ``k = A_rc^2 / (A_rr * A_cc)``: the error depends only on
  P's row and is largest for a P at the ellipse's top or bottom, ``|P_row| = sqrt(M_rr)`` (``M``
  = ``A^-1``).  It is zero when ``A_rc = 0``, i.e. for a horizontal or vertical axis.
  Non-square pixels do not change it: scaling rows and columns maps chord middles to chord
  middles, so the model is computed in physical units and the error is the same fraction of
  ``d`` in field units.
* the **pixel model**: the real centre finder :func:`fir.centre.chord_centre` through
  :class:`fir.port.ArrayPort` on ellipses filmed by the emulated camera and digitised by the
  Digimax, at random sub-pixel places, starting from *every* white pixel of each marker as P.
  Its errors include the quantisation of whole pixels (a field line is two frame lines, about
  10 % of d), which is there even without rotation; the same placements are used at every
  (tilt, axis), so the excess over the untilted marker is the rotation's part.

Errors are Euclidean, in physical units (frame lines; a pixel is 1/0.5625 frame line wide), as a
fraction of the diameter ``d``; they are also given as a fraction of the radius ``d/2`` and of the
ellipse's minor axis ``d * cos(tilt)``, to see which reading matches the paper's figures.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Fig. 3 and section 5 (Discussion).
"""

from __future__ import annotations

import math

import numpy as np

from vme_sim.video import PIXEL_ASPECT

from ..centre import chord_centre, run_limits
from ..port import ArrayPort
from .claims import Claim, Rule
from .context import Context
from .spacing import D_COLS, D_ROWS, MARKER_FRAME_LINES, digitise_markers, tile_centres

__all__ = ["TITLE", "ellipse_form", "chord_construction", "continuous_worst_error",
           "continuous_grid", "pixel_errors", "run"]

TITLE = "rotation out of the image plane and the chord centre (Discussion)"

PAPER_30_PCT = 2.0
PAPER_45_PCT = 10.0


def _check_angles(tilt_deg: float, axis_deg: float) -> tuple[float, float]:
    for name, v in (("tilt_deg", tilt_deg), ("axis_deg", axis_deg)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number of degrees, got {v!r}")
    if not 0 <= tilt_deg < 90:
        raise ValueError(f"tilt_deg must lie in [0, 90), got {tilt_deg!r}")
    return float(tilt_deg), float(axis_deg)


def ellipse_form(tilt_deg: float, axis_deg: float, diameter: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic form of a tilted round marker's image, in physical (row, col) units.

    Parameters
    ----------
    tilt_deg : float
        Rotation out of the image plane, 0 <= tilt < 90.
    axis_deg : float
        Direction of the rotation axis in the image, degrees from the horizontal
        (counter-clockwise on the picture, as :mod:`vme_sim.camera` draws it).
    diameter : float
        Marker diameter (default 1: errors come out in diameters).

    Returns
    -------
    A, M : ndarray, shape (2, 2)
        The ellipse is ``q^T A q <= 1`` for ``q`` = (row, col) from its centre; ``M = A^-1``.
    """
    tilt_deg, axis_deg = _check_angles(tilt_deg, axis_deg)
    r = diameter / 2
    c2 = math.cos(math.radians(tilt_deg)) ** 2
    sa, ca = math.sin(math.radians(axis_deg)), math.cos(math.radians(axis_deg))
    m = r * r * np.array([[sa * sa + c2 * ca * ca, sa * ca * (c2 - 1.0)],
                          [sa * ca * (c2 - 1.0), ca * ca + c2 * sa * sa]])
    return np.linalg.inv(m), m


def chord_construction(tilt_deg: float, axis_deg: float, p_row: float,
                       diameter: float = 1.0) -> tuple[float, float]:
    """Continuous model of Fig. 3: the centre found from a first point P on row ``p_row``.

    ``p_row`` is P's row offset from the true centre (physical units); P's column does not
    matter.  Returns the (row, col) offset of the computed centre from the true one.
    """
    a, m = ellipse_form(tilt_deg, axis_deg, diameter)
    half = math.sqrt(m[0, 0])
    if abs(p_row) > half + 1e-12:
        raise ValueError(f"p_row must lie inside the ellipse, |p_row| <= {half:.6g}, got {p_row!r}")
    mid_col = -a[0, 1] / a[1, 1] * p_row          # middle of the horizontal chord through P
    m_row = -a[0, 1] / a[0, 0] * mid_col           # middle M of the vertical chord there
    c_col = -a[0, 1] / a[1, 1] * m_row             # middle of the horizontal chord through M
    return float(m_row), float(c_col)


def continuous_worst_error(tilt_deg: float, axis_deg: float) -> tuple[float, float]:
    """Worst error of the continuous construction over every P inside the ellipse.

    Returns
    -------
    error_d : float
        Distance from the true centre, in marker diameters.
    p_row_d : float
        Row of the worst P from the centre (its top or bottom edge), in diameters.
    """
    _, m = ellipse_form(tilt_deg, axis_deg)
    y = math.sqrt(m[0, 0])
    r, c = chord_construction(tilt_deg, axis_deg, y)
    return math.hypot(r, c), y


def continuous_grid(tilts, axes) -> np.ndarray:
    """Worst continuous error (diameters), shape (len(tilts), len(axes)).

    The same closed form as :func:`continuous_worst_error`, evaluated on a grid at once.
    """
    t = np.radians(np.asarray(tilts, dtype=float))[:, None]
    a = np.radians(np.asarray(axes, dtype=float))[None, :]
    if np.any(t < 0) or np.any(t >= math.pi / 2):
        raise ValueError(f"tilts must lie in [0, 90) degrees, got {tilts!r}")
    c2 = np.cos(t) ** 2
    sa, ca = np.sin(a), np.cos(a)
    m_rr = 0.25 * (sa * sa + c2 * ca * ca)
    m_rc = 0.25 * sa * ca * (c2 - 1.0)
    m_cc = 0.25 * (ca * ca + c2 * sa * sa)
    det = m_rr * m_cc - m_rc * m_rc
    a_rr, a_rc, a_cc = m_cc / det, -m_rc / det, m_rr / det
    k = a_rc * a_rc / (a_rr * a_cc)
    return k * np.sqrt(m_rr) * np.hypot(1.0, a_rc / a_cc)


def pixel_errors(tilt_deg: float, axis_deg: float, centres: np.ndarray) -> np.ndarray:
    """Worst error of fir's chord centre over every white pixel as P, for each placed marker.

    Parameters
    ----------
    tilt_deg, axis_deg : float
    centres : ndarray, shape (n, 2)
        Marker centres (field line, pixel), one per 48 x 48 tile of
        :func:`fir.reproduce.spacing.tile_centres` (within a few pixels of its centre).

    Returns
    -------
    ndarray, shape (n,)
        For each marker, the largest distance (in marker diameters, physical units) between
        the centre found from any of its white pixels and the true centre.
    """
    _check_angles(tilt_deg, axis_deg)
    return _worst_errors(digitise_markers(centres, tilt_deg, axis_deg), centres)


def _worst_errors(image: np.ndarray, centres: np.ndarray, every_pixel: bool = False) -> np.ndarray:
    """:func:`pixel_errors` on ``image``: for each marker, the worst error of the chord centre
    found from a white pixel of the 41 x 41 window around its centre.

    Pixels of one horizontal run share their chords when the run is black at both ends and
    no longer than the horizontal run limit: from any of them the first scan finds both ends
    (it reads at most the limit), its midpoint column is then the run's own, and every later
    scan starts from that line and column.  So the centre is found from one pixel of such a
    run and counts for all of them; with ``every_pixel`` (the reference) from every pixel.
    """
    port = ArrayPort(image)
    lim_r, lim_c = run_limits(D_ROWS)
    white = image > 0
    out = np.zeros(len(centres))
    for j, (r0, c0) in enumerate(np.asarray(centres).tolist()):
        a0, b0 = int(r0) - 20, int(c0) - 20
        if every_pixel:
            starts = (np.argwhere(white[a0:a0 + 41, b0:b0 + 41]) + (a0, b0)).tolist()
        else:
            starts = _run_starts(white, a0, b0, 41, lim_c)
        worst = 0.0
        for pr, pc in starts:
            ch = chord_centre(port, pr, pc, lim_r, lim_c)
            e = math.hypot(2.0 * (ch.row - r0), (ch.col - c0) / PIXEL_ASPECT)
            worst = e if e > worst else worst
        out[j] = worst / MARKER_FRAME_LINES
    return out


def _run_starts(white: np.ndarray, a0: int, b0: int, size: int, lim_c: int) -> list:
    """White pixels (row, col) of ``white[a0:a0 + size, b0:b0 + size]`` to find a centre
    from: the first of each horizontal run that is black at both ends and at most ``lim_c``
    pixels from end to end (its pixels share their chords), every pixel of the others."""
    w = white.shape[1]
    sub = white[a0:a0 + size, b0:b0 + size]
    out = []
    for i in np.flatnonzero(sub.any(axis=1)).tolist():
        row = a0 + i
        line = white[row]
        cols = (np.flatnonzero(sub[i]) + b0).tolist()
        k = 0
        while k < len(cols):
            a = b = cols[k]
            while a > 0 and line[a - 1]:
                a -= 1
            while b < w - 1 and line[b + 1]:
                b += 1
            m = k
            while m < len(cols) and cols[m] <= b:    # the window's pixels of this run
                m += 1
            if a > 0 and b < w - 1 and b - a <= lim_c:
                out.append((row, cols[k]))
            else:
                out.extend((row, c) for c in cols[k:m])
            k = m
    return out


def _figure(ctx: Context, tilts, axes, cont, ptilts, paxes, pix_max, pix_mean) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = "rotation_error.png"
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2), sharey=False)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(paxes)))
    for j, a in enumerate(paxes):
        k = int(np.argmin(np.abs(np.asarray(axes) - a)))
        ax[0].plot(tilts, 100 * cont[:, k], color=colors[j], label=f"axis {a:g} deg")
        ax[1].plot(ptilts, 100 * pix_max[:, j], "o-", color=colors[j], ms=3,
                   label=f"axis {a:g} deg, worst")
        ax[1].plot(ptilts, 100 * pix_mean[:, j], ":", color=colors[j], lw=1)
    k45 = int(np.argmin(np.abs(np.asarray(axes) - 45)))
    ax[0].plot(tilts, 200 * cont[:, k45], "--", color="gray", lw=1,
               label="axis 45 deg, as % of the radius")
    for a_ in ax:
        a_.plot([30, 45], [PAPER_30_PCT, PAPER_45_PCT], "kx", ms=8, mew=2,
                label=f"paper: {PAPER_30_PCT:g} % at 30 deg, {PAPER_45_PCT:g} % at 45 deg")
        a_.set_xlabel("tilt out of the image plane (deg)")
        a_.set_ylabel("centre error, % of marker diameter")
    ax[0].set_title("continuous model (worst P)", fontsize=9)
    ax[1].set_title("fir's chord centre on digitised ellipses (worst P; dotted: mean over "
                    "placements)", fontsize=8)
    ax[1].plot([], [], ":", color="grey", lw=1, label="dotted: mean over placements of P")
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=6.5)
    fig.suptitle("Rotation out of the image plane: the error of the chord centre", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(ctx.figure_path(name, "Centre error of the Fig. 3 construction against tilt, for "
                                      "several directions of the tilt axis, worst case over where "
                                      "the first point P lies. Left: exact chords on the "
                                      "continuous ellipse (dashed: the 45-degree curve as a percentage of the radius "
                                      "instead of the diameter); right: fir's centre finder on "
                                      "digitised ellipses, whose floor at zero tilt is pixel "
                                      "quantisation. Crosses: the paper's 2 % at 30 deg and 10 % "
                                      "at 45 deg."), dpi=110)
    plt.close(fig)
    return name


ROTATION_30_RULE = Rule.holds(
    f"reproduced when the continuous model's worst centre error for every tilt up to 30 deg is "
    f"below the paper's {PAPER_30_PCT:g} % of d",
    lambda d: 100 * d["continuous_worst_up_to_30_d"] < PAPER_30_PCT)

ROTATION_45_RULE = Rule.holds(
    f"reproduced when the continuous model's worst centre error at 45 deg is within 1 point of "
    f"the paper's {PAPER_45_PCT:g} % of d",
    lambda d: abs(100 * d["continuous_worst_45_d"] - PAPER_45_PCT) <= 1.0)

ROTATION_AXIS_RULE = Rule.holds(
    "reproduced when the continuous model's error for in-plane axes at 0 and 90 deg is below "
    "1e-9 d and the worst axis lies between 40 and 50 deg at every tilt",
    lambda d: (d["continuous_error_axis_0_and_90_d"] < 1e-9
               and 40 <= d["continuous_argmax_axis_by_tilt"]["min"]
               and d["continuous_argmax_axis_by_tilt"]["max"] <= 50))


def _against_2pct(errors_d) -> str:
    """Whether each of the 30-degree errors (in d) is under the paper's 2 %, in words."""
    under = [100 * e < PAPER_30_PCT for e in errors_d]
    if all(under):
        return f"under {PAPER_30_PCT:g} % whichever the reference"
    if not any(under):
        return f"over {PAPER_30_PCT:g} % whichever the reference"
    return f"under {PAPER_30_PCT:g} % for {sum(under)} of the {len(under)} references"


def _radius_reading_matches(data) -> bool:
    """The 45-degree error measured against the radius d/2 is within 1 point of the paper's."""
    return abs(100 * data["continuous_worst_45_radius"] - PAPER_45_PCT) <= 1.0


def run(ctx: Context) -> list[Claim]:
    """Continuous and pixel centre errors over tilt and axis; verdicts on the paper's figures."""
    tilts = np.arange(0, 61, 1.0)
    axes = np.arange(0, 91, 1.0)
    cont = continuous_grid(tilts, axes)
    i30, i45 = int(np.flatnonzero(tilts == 30)[0]), int(np.flatnonzero(tilts == 45)[0])
    w30, w45 = float(cont[i30].max()), float(cont[i45].max())
    a30, a45 = float(axes[cont[i30].argmax()]), float(axes[cont[i45].argmax()])
    up_to_30 = float(cont[:i30 + 1].max())
    ti, ai = np.unravel_index(int(cont.argmax()), cont.shape)
    zero_axes = float(max(cont[:, 0].max(), cont[:, -1].max()))
    argmax_axis = [float(axes[cont[i].argmax()]) for i in range(1, len(tilts))]

    ptilts = [0.0, 10.0, 20.0, 30.0, 40.0, 45.0, 50.0, 60.0]
    paxes = [0.0, 22.5, 45.0, 67.5, 90.0]
    rng = np.random.default_rng(ctx.seed)
    n_place = ctx.pick(40, 8)
    tiles = np.asarray(tile_centres(), dtype=float)[:n_place]
    centres = tiles + rng.uniform(0.0, 1.0, tiles.shape)
    pix = np.zeros((len(ptilts), len(paxes), n_place))
    for i, t in enumerate(ptilts):
        for j, a in enumerate(paxes):
            if t == 0 and j > 0:
                pix[i, j] = pix[i, 0]
                continue
            pix[i, j] = pixel_errors(t, a, centres)
    pix_max = pix.max(axis=2)
    pix_mean = pix.mean(axis=2)
    floor = float(pix_max[0, 0])
    p30 = float(pix_max[ptilts.index(30.0)].max())
    p45 = float(pix_max[ptilts.index(45.0)].max())
    p30_mean = float(pix_mean[ptilts.index(30.0)].max())
    p45_mean = float(pix_mean[ptilts.index(45.0)].max())
    floor_mean = float(pix_mean[0, 0])
    pi, pj = np.unravel_index(int(pix_max.argmax()), pix_max.shape)
    fig = _figure(ctx, tilts, axes, cont, ptilts, paxes, pix_max, pix_mean)
    ctx.scene["rotation"] = {"marker_frame_lines": MARKER_FRAME_LINES, "d_field_lines": D_ROWS,
                             "d_pixels": D_COLS, "continuous_tilts_deg": [0, 60, 1],
                             "continuous_axes_deg": [0, 90, 1], "pixel_tilts_deg": ptilts,
                             "pixel_axes_deg": paxes, "pixel_placements": n_place}
    minor30 = w30 / math.cos(math.radians(30))
    minor45 = w45 / math.cos(math.radians(45))
    data = {
        "continuous_worst_30_d": w30, "continuous_worst_45_d": w45,
        "continuous_worst_up_to_30_d": up_to_30,
        "continuous_worst_30_radius": 2 * w30, "continuous_worst_45_radius": 2 * w45,
        "continuous_worst_30_minor_axis": minor30, "continuous_worst_45_minor_axis": minor45,
        "continuous_axis_of_worst_30_deg": a30, "continuous_axis_of_worst_45_deg": a45,
        "continuous_worst_overall": {"tilt_deg": float(tilts[ti]), "axis_deg": float(axes[ai]),
                                     "error_d": float(cont[ti, ai])},
        "continuous_error_axis_0_and_90_d": zero_axes,
        "continuous_argmax_axis_by_tilt": {"min": min(argmax_axis), "max": max(argmax_axis)},
        "pixel_floor_untilted_d": floor, "pixel_floor_untilted_mean_d": floor_mean,
        "pixel_worst_30_d": p30, "pixel_worst_45_d": p45,
        "pixel_mean_worst_30_d": p30_mean, "pixel_mean_worst_45_d": p45_mean,
        "pixel_worst_overall": {"tilt_deg": ptilts[pi], "axis_deg": paxes[pj],
                                "error_d": float(pix_max[pi, pj])},
        "pixel_grid": {"tilts_deg": ptilts, "axes_deg": paxes, "worst_d": pix_max.tolist(),
                       "mean_d": pix_mean.tolist()},
        "continuous_curves": {"tilts_deg": tilts.tolist(),
                              "axes_deg": paxes,
                              "error_d": [cont[:, int(a)].tolist() for a in paxes[::2]]},
    }
    common = (
        f"Continuous model: exact chords on the ellipse of a disc tilted about an in-plane axis, "
        f"worst over every first point P (the worst P is at the ellipse's top or bottom edge). "
        f"Pixel model: fir's chord_centre on {n_place} digitised markers per (tilt, axis) at random "
        f"sub-pixel places, from every white pixel as P; its worst error without any tilt is "
        f"already {100 * floor:.1f} % of d (mean over placements {100 * floor_mean:.1f} %), the "
        f"quantisation of whole pixels and field lines (one field line is "
        f"{100 * 2 / MARKER_FRAME_LINES:.1f} % of d).")
    c30 = Claim(
        id="rotation-30deg",
        claim="Rotations of a marker out of the image plane up to 30 degrees move the calculated "
              "centre by less than 2 % of the marker's diameter.",
        section="5 Discussion",
        paper="< 2 % of the diameter up to 30 deg",
        emulator=(f"continuous: at most {100 * up_to_30:.2f} % of d up to 30 deg (worst axis "
                  f"{a30:g} deg); pixels: {100 * p30:.1f} % worst at 30 deg, {100 * floor:.1f} % "
                  f"without tilt"),
        rule=ROTATION_30_RULE,
        note=common + (
            f" At 30 deg the continuous worst case over all axes is {100 * w30:.2f} % of d "
            f"({100 * 2 * w30:.2f} % of the radius d/2, {100 * minor30:.2f} % of the minor axis "
            f"d cos 30); {_against_2pct((w30, 2 * w30, minor30))}. On pixels the rotation's "
            f"part is "
            f"hidden under quantisation: worst {100 * p30:.1f} % against {100 * floor:.1f} % "
            f"untilted at the same placements (means {100 * p30_mean:.1f} % and "
            f"{100 * floor_mean:.1f} %)."),
        data=data, figures=(fig,))
    match45 = _radius_reading_matches(data)
    c45 = Claim(
        id="rotation-45deg",
        claim="At 45 degrees of rotation the calculated centre deviates by 10 % of the marker's "
              "diameter.",
        section="5 Discussion",
        paper="10 % of the diameter at 45 deg",
        emulator=(f"continuous: {100 * w45:.2f} % of d ({100 * 2 * w45:.1f} % of the radius) at 45 "
                  f"deg, worst axis {a45:g} deg; pixels: {100 * p45:.1f} % worst"),
        rule=ROTATION_45_RULE,
        note=common + (
            f" At 45 deg the continuous worst case is {100 * w45:.2f} % of d, "
            f"{100 * w45 / PAPER_45_PCT:.2f} times the paper's {PAPER_45_PCT:g} %; as a fraction of the minor axis d cos 45 it is {100 * minor45:.1f} %, "
            f"and as a fraction of the radius d/2 it is {100 * 2 * w45:.1f} %"
            + (", which matches the paper's figure; with that reading the 30-degree figure is "
               f"{100 * 2 * w30:.2f} % ({'under' if 100 * 2 * w30 < PAPER_30_PCT else 'not under'} "
               f"{PAPER_30_PCT:g} %). The paper's percentages are consistent "
               f"with errors measured against the radius, not the diameter"
               if match45 else "")
            + f". On pixels the worst error at 45 deg is {100 * p45:.1f} % of d against "
              f"{100 * floor:.1f} % untilted (means {100 * p45_mean:.1f} % and "
              f"{100 * floor_mean:.1f} %)."),
        data=data, figures=(fig,))
    cax = Claim(
        id="rotation-axis",
        claim="Rotation on a vertical or horizontal axis introduces no error; the major error is "
              "when the axis meets the horizontal at 45 degrees.",
        section="5 Discussion",
        paper="no error for a horizontal or vertical axis; worst at 45 deg",
        emulator=(f"continuous: {zero_axes:.1e} d at axes 0 and 90 deg; worst axis "
                  f"{min(argmax_axis):g}..{max(argmax_axis):g} deg (by tilt); overall worst at "
                  f"tilt {tilts[ti]:g}, axis {axes[ai]:g} deg; pixels: worst at tilt "
                  f"{ptilts[pi]:g}, axis {paxes[pj]:g} deg"),
        rule=ROTATION_AXIS_RULE,
        note=common + (
            f" A horizontal or vertical axis keeps the ellipse symmetric about both picture axes "
            f"(A_rc = 0), so every chord middle lies on the centre line: error "
            f"{zero_axes:.1e} d. The worst axis is not exactly 45 deg: it drifts from 45 deg at "
            f"small tilts to {max(argmax_axis):g} deg at 60 deg, because the error also depends "
            f"on the ellipse's vertical extent (the worst P's row), which grows as the axis, along "
            f"which the marker keeps its full size, turns towards the vertical. On pixels, axes 0 and 90 deg show only the quantisation of the "
            f"untilted marker (worst {100 * float(pix_max[:, 0].max()):.1f} % and "
            f"{100 * float(pix_max[:, -1].max()):.1f} % of d over all tilts, against "
            f"{100 * floor:.1f} % untilted), and the worst pixel case is at tilt "
            f"{ptilts[pi]:g}, axis {paxes[pj]:g} deg ({100 * float(pix_max[pi, pj]):.1f} % of d)."),
        data=data, figures=(fig,))
    return [c30, c45, cax]
