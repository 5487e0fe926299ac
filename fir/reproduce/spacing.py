"""Claim 2 (3.2, Figs 2 and 5): matrix points no farther apart than d/sqrt(2), or a marker is missed.

Markers of the paper's size (1/25 of the picture height: 10.24 field lines tall, 11.52 pixels
wide, since a field pixel is not square) are filmed by the emulated camera and digitised by the
Digimax at random places relative to the lattice, and fir's lattices are asked, through
:class:`fir.port.ArrayPort`, whether any of their points falls on a white pixel.  Each placement
draws a random whole-pixel origin for the lattice within one lattice cell and a random sub-pixel
position for the marker, so the marker's place relative to the lattice is uniform over a cell.

Nominal spacing ``s`` (in marker diameters) is what one asks of :func:`fir.lattice.make_lattice`;
the lattice it builds has whole-pixel steps ``floor(s * d)`` per axis, never coarser than asked.
That rounding is the pixel effect: a whole range of nominal spacings maps onto one lattice, and
the last safe lattice has steps a little *below* ``d/sqrt(2)`` while nominal spacings a little
*above* it still build it.  Because lattice points are pixel centres and a still marker's pixel is
white exactly when its centre lies inside the marker, a digitised marker holds a lattice point
exactly when the continuous one does; so the sampled misses and the exact covering-radius test
of :meth:`fir.lattice.Lattice.guarantees` must agree (a zero in the sample near the limit can
also be luck: the escape region there is tiny).  The continuous model (steps exactly ``s * d``,
no pixels) is sampled alongside for the curve.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), section 3.2, Figs 2 and 5.
"""

from __future__ import annotations

import contextlib
import logging
import math
from typing import Iterator

import numpy as np

from vme_sim.camera import Camera, FrameTransfer
from vme_sim.digimax import Digimax
from vme_sim.scene.builtin import LinearMarkers
from vme_sim.video import FIELD_COLS, FIELD_ROWS, PICTURE_HEIGHT_LINES, PIXEL_ASPECT

from ..lattice import HEX_LIMIT, SQUARE_LIMIT, Lattice, hex_saving, make_lattice, sparsest_lattice
from ..port import ArrayPort
from .claims import REPRODUCED, Claim, Rule
from .context import Context

__all__ = ["TITLE", "MARKER_FRAME_LINES", "D_ROWS", "D_COLS", "KINDS", "quiet_lattice",
           "digitise_markers", "tile_centres", "lattice_misses", "continuous_miss_fraction", "guarantee_limit",
           "measure", "run"]

TITLE = "spacing of matrix points against the marker diameter (3.2, Figs 2 and 5)"

MARKER_FRAME_LINES: float = PICTURE_HEIGHT_LINES / 25
"""The paper's marker: 1/25 of the picture height, 20.48 frame lines."""
D_ROWS: float = MARKER_FRAME_LINES / 2
"""Marker diameter in field lines (10.24)."""
D_COLS: float = MARKER_FRAME_LINES * PIXEL_ASPECT
"""Marker diameter in pixels (11.52)."""
KINDS: tuple[str, ...] = ("square", "hexagonal")

_TILE = (48, 48)
"""Field lines x pixels of the tile holding one marker in a test field."""

log = logging.getLogger(__name__)


@contextlib.contextmanager
def quiet_lattice() -> Iterator[None]:
    """Silence fir.lattice's warning about sparse spacings while the sweep builds them on purpose."""
    lg = logging.getLogger("fir.lattice")
    old = lg.level
    lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        lg.setLevel(old)


def _lattice(kind: str, spacing: float) -> Lattice:
    with quiet_lattice():
        return make_lattice(kind, D_ROWS, spacing, allow_sparse=True)


def tile_centres() -> list[tuple[int, int]]:
    """Whole-pixel centres (field line, pixel) of the tiles of a test field, raster order."""
    th, tw = _TILE
    return [(th * i + th // 2, tw * j + tw // 2)
            for i in range(FIELD_ROWS // th) for j in range(FIELD_COLS // tw)]


def digitise_markers(centres_field: np.ndarray, tilt_deg: float = 0.0,
                     tilt_axis_deg: float = 0.0) -> np.ndarray:
    """Film still round markers with the emulated camera and digitise them (field 0, parity 0).

    Parameters
    ----------
    centres_field : ndarray, shape (n, 2)
        Marker centres (field line, pixel), sub-pixel.
    tilt_deg, tilt_axis_deg : float
        Rotation out of the image plane and its axis (degrees from the horizontal).

    Returns
    -------
    ndarray of uint8, shape (256, 384)
        The stored field: 255 where white.
    """
    c = np.asarray(centres_field, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2 or not len(c):
        raise ValueError(f"centres_field must have shape (n, 2), got {c.shape}")
    start = tuple((2.0 * r, col) for r, col in c.tolist())   # field row i is frame row 2i (parity 0)
    scene = LinearMarkers(start=start, diameter=MARKER_FRAME_LINES, tilt_deg=float(tilt_deg),
                          tilt_axis_deg=float(tilt_axis_deg))
    cam = Camera(FrameTransfer(), segments=1)
    return Digimax().digitise(cam.render(scene, 0))


def lattice_misses(image: np.ndarray, centres: np.ndarray, lattice: Lattice,
                   origins: np.ndarray) -> np.ndarray:
    """Whether ``lattice`` misses each marker of ``image`` (bool array, shape (n,)).

    Marker ``j`` (centre ``centres[j]``) is tested against the lattice translated to the
    whole-pixel origin ``origins[j]``: the lattice's points inside the marker's bounding box
    (plus a pixel) are read, and the marker is missed when none is white.  The points are
    those of :meth:`fir.lattice.Lattice.points` over the box, computed for every marker at
    once with the same floating-point operations; a marker whose points reach off the
    picture is scanned point by point through an :class:`~fir.port.ArrayPort`
    (:func:`_scanned_misses`, the reference), which stops at the first white point and
    otherwise raises at the edge as the port does.
    """
    image = np.asarray(image)
    cen = np.asarray(centres, dtype=float).reshape(-1, 2)
    org = np.asarray(origins).reshape(-1, 2).astype(np.int64)
    n = len(cen)
    if not n:
        return np.zeros(0, bool)
    hr, hc = D_ROWS / 2 + 1, D_COLS / 2 + 1
    rs, cs, sh = lattice.row_step, lattice.col_step, lattice.shear
    # Lattice.points(row_lo, row_hi, col_lo, col_hi) for each marker, as arrays over markers
    row_lo = cen[:, 0] - hr - org[:, 0]
    row_hi = cen[:, 0] + hr - org[:, 0]
    col_lo = cen[:, 1] - hc - org[:, 1]
    col_hi = cen[:, 1] + hc - org[:, 1]
    i0 = np.ceil(row_lo / rs).astype(np.int64)
    i1 = np.floor(row_hi / rs).astype(np.int64)
    j0 = np.floor((col_lo - cs) / cs).astype(np.int64)
    j1 = np.ceil(col_hi / cs).astype(np.int64)
    ki = max(int((i1 - i0).max()) + 1, 0)
    kj = int((j1 - j0).max()) + 1
    i = i0[:, None] + np.arange(ki)                              # (n, ki)
    j = j0[:, None] + np.arange(kj)                              # (n, kj)
    cols = ((i * sh) % cs)[:, :, None] + (j * cs)[:, None, :]    # (n, ki, kj)
    rows = np.broadcast_to((i * rs)[:, :, None], cols.shape)
    keep = ((i <= i1[:, None])[:, :, None] & (j <= j1[:, None])[:, None, :]
            & (cols >= col_lo[:, None, None]) & (cols <= col_hi[:, None, None]))
    rows = rows + org[:, 0, None, None]
    cols = cols + org[:, 1, None, None]
    h, w = image.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    white = np.zeros(cols.shape, bool)
    white[keep & inside] = image[rows[keep & inside], cols[keep & inside]] != 0
    out = ~white.reshape(n, -1).any(axis=1)
    edge = (keep & ~inside).reshape(n, -1).any(axis=1)
    for j in np.flatnonzero(edge).tolist():     # off the picture: as the port reads them
        out[j] = _scanned_misses(image, cen[j:j + 1], lattice, org[j:j + 1])[0]
    return out


def _scanned_misses(image: np.ndarray, centres: np.ndarray, lattice: Lattice,
                    origins: np.ndarray) -> np.ndarray:
    """:func:`lattice_misses` one marker at a time, each box's points scanned through an
    :class:`~fir.port.ArrayPort` (the reference)."""
    port = ArrayPort(image)
    hr, hc = D_ROWS / 2 + 1, D_COLS / 2 + 1
    out = np.zeros(len(centres), bool)
    for j, ((r, c), (o_r, o_c)) in enumerate(zip(np.asarray(centres).tolist(),
                                                 np.asarray(origins).tolist())):
        rows, cols = lattice.points(r - hr - o_r, r + hr - o_r, c - hc - o_c, c + hc - o_c)
        out[j] = port.scan(rows + int(o_r), cols + int(o_c)) < 0
    return out


def continuous_miss_fraction(kind: str, spacing: float, n: int, rng: np.random.Generator) -> float:
    """Continuous model: fraction of uniformly placed discs of diameter 1 that hold no lattice point.

    The lattice has steps of exactly ``spacing`` (square) or nearest-neighbour distance
    ``spacing`` (hexagonal), in marker diameters; no pixels.
    """
    if kind == "square":
        a, b, shear = spacing, spacing, 0.0
    elif kind == "hexagonal":
        a, b, shear = spacing * math.sqrt(3) / 2, spacing, spacing / 2
    else:
        raise ValueError(f"kind must be 'square' or 'hexagonal', got {kind!r}")
    y = rng.uniform(0, a, n)
    x = rng.uniform(0, b, n)
    best = np.full(n, np.inf)
    for i in (-1, 0, 1, 2):
        for j in (-2, -1, 0, 1, 2):
            py = i * a
            px = i * shear + j * b
            best = np.minimum(best, (y - py) ** 2 + (x - px) ** 2)
    return float(np.mean(best > 0.25))


def guarantee_limit(kind: str, lo: float = 0.3, hi: float = 1.2) -> float:
    """Smallest nominal spacing at which fir's lattice of ``kind`` loses the guarantee.

    A lattice's whole-pixel steps change only where ``spacing * d`` (or ``spacing * d *
    sqrt(3)/2`` for the hexagonal rows) crosses a whole number, so only those spacings in
    ``[lo, hi)`` are tried, in increasing order; returns ``hi`` if none fails.
    """
    scales = (D_ROWS, D_COLS, D_ROWS * math.sqrt(3) / 2)
    cands = sorted({k / sc for sc in scales for k in range(1, int(hi * sc) + 2)
                    if lo <= k / sc < hi} | {lo})
    for s in cands:
        if not _lattice(kind, float(s)).guarantees(D_ROWS):
            return round(float(s), 5)
    return hi


def measure(spacings, n_fields: int, seed: int, continuous_n: int = 20000) -> dict:
    """Miss counts against nominal spacing for both lattice kinds.

    Parameters
    ----------
    spacings : sequence of float
        Nominal spacings in marker diameters.
    n_fields : int
        Test fields; each holds one marker per 48 x 48 tile (40 markers).
    seed : int
    continuous_n : int
        Samples of the continuous model per spacing.

    Returns
    -------
    dict
        ``{"spacings", "placements", kind: {"steps", "guaranteed", "misses", "rate",
        "continuous"}}``.
    """
    spacings = [float(s) for s in spacings]
    if not spacings or min(spacings) <= 0:
        raise ValueError(f"spacings must be positive numbers, got {spacings!r}")
    if isinstance(n_fields, bool) or not isinstance(n_fields, int) or n_fields < 1:
        raise ValueError(f"n_fields must be a whole number >= 1, got {n_fields!r}")
    rng = np.random.default_rng(seed)
    tiles = np.asarray(tile_centres(), dtype=float)
    lattices = {k: [_lattice(k, s) for s in spacings] for k in KINDS}
    unique = {k: sorted(set(v), key=lambda L: (L.row_step, L.col_step, L.shear))
              for k, v in lattices.items()}
    misses = {k: {L: 0 for L in unique[k]} for k in KINDS}
    placed = 0
    for _ in range(n_fields):
        centres = tiles + rng.uniform(0.0, 1.0, tiles.shape)
        image = digitise_markers(centres)
        placed += len(centres)
        for k in KINDS:
            for L in unique[k]:
                origins = np.stack([rng.integers(0, L.row_step, len(centres)),
                                    rng.integers(0, L.col_step, len(centres))], axis=1)
                misses[k][L] += int(lattice_misses(image, centres, L, origins).sum())
    out: dict = {"spacings": spacings, "placements": placed}
    crng = np.random.default_rng(seed + 1)
    for k in KINDS:
        ls = lattices[k]
        out[k] = {
            "steps": [[L.row_step, L.col_step, L.shear] for L in ls],
            "guaranteed": [bool(L.guarantees(D_ROWS)) for L in ls],
            "covering_radius_d": [round(L.covering_radius(D_ROWS), 4) for L in ls],
            "misses": [misses[k][L] for L in ls],
            "rate": [misses[k][L] / placed for L in ls],
            "continuous": [continuous_miss_fraction(k, s, continuous_n, crng) for s in spacings],
        }
    return out


def _summary(m: dict, kind: str, limit: float) -> dict:
    """Largest zero-miss spacing, largest guaranteed spacing and the first rate above, for a kind."""
    s = m["spacings"]
    d = m[kind]
    zero = None
    for i, x in enumerate(s):
        if d["misses"][i]:
            break
        zero = i
    guar = None
    for i, g in enumerate(d["guaranteed"]):
        if not g:
            break
        guar = i
    above = guar + 1 if guar is not None and guar + 1 < len(s) else None
    out = {"limit_d": limit}
    if zero is not None:
        out["largest_zero_miss_spacing"] = s[zero]
    if guar is not None:
        rs, cs, sh = d["steps"][guar]
        out.update(largest_guaranteed_spacing=s[guar], guaranteed_steps=[rs, cs, sh],
                   guaranteed_steps_d=[round(rs / D_ROWS, 4), round(cs / D_COLS, 4)])
    if above is not None:
        rs, cs, sh = d["steps"][above]
        out.update(first_unsafe_spacing=s[above], first_unsafe_steps=[rs, cs, sh],
                   first_unsafe_steps_d=[round(rs / D_ROWS, 4), round(cs / D_COLS, 4)],
                   first_unsafe_rate=d["rate"][above], first_unsafe_misses=d["misses"][above],
                   first_unsafe_continuous=d["continuous"][above])
    out["exact_limit_nominal"] = guarantee_limit(kind)
    out["agree"] = all((mm == 0) or not g for mm, g in zip(d["misses"], d["guaranteed"]))
    return out


def _figures(ctx: Context, m: dict) -> tuple[str, str, str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse, Rectangle

    aspect = 2 * PIXEL_ASPECT

    def panel(ax, lattice: Lattice, centre, title):
        r0, c0 = 14, 14
        img = digitise_markers(np.array([[centre[0] + r0, centre[1] + c0]]))[:2 * r0, :2 * c0]
        ax.imshow(img > 0, cmap="gray", vmin=0, vmax=1.6, aspect=aspect,
                  extent=(-c0 - 0.5, c0 - 0.5, r0 - 0.5, -r0 - 0.5))
        rows, cols = lattice.points(-r0, r0 - 1, -c0, c0 - 1)
        hit = (img > 0)[rows + r0, cols + c0]
        ax.plot(cols[~hit], rows[~hit], "o", color="tab:blue", ms=4, label="matrix point")
        ax.plot(cols[hit], rows[hit], "o", color="tab:red", ms=6, label="point on the marker")
        ax.add_patch(Ellipse((centre[1], centre[0]), D_COLS, D_ROWS, fill=False, color="tab:orange",
                             lw=1.2, label="marker outline"))
        ax.add_patch(Rectangle((0, 0), 0, 0, facecolor=(0.62, 0.62, 0.62),
                               label="white pixels of the digitised marker"))
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("column (pixels)")
        ax.set_ylabel("row (field lines)")

    # Fig. 2: a lattice at d/2 and a marker on pixels
    f2 = "spacing_fig2.png"
    fig, ax = plt.subplots(figsize=(4.6, 4.4))
    lat = _lattice("square", 0.5)
    panel(ax, lat, (1.3, 0.6), f"Fig. 2 redrawn: a square lattice at d/2\n({lat.row_step} field "
                               f"lines x {lat.col_step} pixels) and a marker")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8, ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(ctx.figure_path(f2, "Fig. 2 redrawn: a digitised marker of the paper's size "
                                    "(white pixels; a field line drawn 1.125 pixels tall so the "
                                    "marker looks round) on a square lattice at half its "
                                    "diameter; red points fall on the marker."), dpi=110)
    plt.close(fig)

    # Fig. 5: the disc that fits between four points above d/sqrt(2)
    f5 = "spacing_fig5.png"
    safe = _lattice("square", SQUARE_LIMIT)
    wide = _lattice("square", 0.8)
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 4.4))
    panel(axes[0], safe, (safe.row_step / 2, safe.col_step / 2),
          f"nominal d/sqrt(2): {safe.row_step} lines x {safe.col_step} px\nthe marker still "
          f"covers the four points")
    panel(axes[1], wide, (wide.row_step / 2, wide.col_step / 2),
          f"nominal 0.8 d: {wide.row_step} lines x {wide.col_step} px\nthe marker fits between "
          f"them")
    h, lab = axes[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle("Fig. 5 redrawn: above d/sqrt(2) a marker fits between four matrix points",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    fig.savefig(ctx.figure_path(f5, "Fig. 5 redrawn: a marker centred between four lattice points. "
                                    "Left, at the nominal spacing d/sqrt(2) the marker still covers "
                                    "points (red); right, at 0.8 d it fits between them (no red "
                                    "point) and would be missed."), dpi=110)
    plt.close(fig)

    fc = "spacing_miss.png"
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    s = np.asarray(m["spacings"])
    for kind, color in (("square", "tab:blue"), ("hexagonal", "tab:green")):
        ax.plot(s, m[kind]["rate"], "o-", color=color, ms=3, label=f"{kind}, digitised (fir lattice)")
        ax.plot(s, m[kind]["continuous"], "--", color=color, lw=1, label=f"{kind}, continuous model")
    ax.axvline(0.5, color="gray", lw=0.8, ls=":", label="d/2, the paper's spacing")
    ax.axvline(SQUARE_LIMIT, color="tab:blue", lw=0.8, ls=":", label="d/sqrt(2), square limit")
    ax.axvline(HEX_LIMIT, color="tab:green", lw=0.8, ls=":",
               label="d*sqrt(3)/2, hexagonal limit")
    ax.set_xlabel("nominal spacing of matrix points / marker diameter d")
    ax.set_ylabel("probability that the marker is missed")
    ax.set_title(f"Missed markers against lattice spacing ({m['placements']} placements per "
                 f"spacing)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(ctx.figure_path(fc, "Miss probability against nominal spacing: solid, digitised "
                                    "markers against fir's whole-pixel lattices; dashed, the "
                                    "continuous model. Dotted lines: d/2, d/sqrt(2) and "
                                    "d*sqrt(3)/2. The solid curves stay at zero a little beyond "
                                    "the dotted limits because steps are rounded down to whole "
                                    "pixels."), dpi=110)
    plt.close(fig)
    return f2, f5, fc


def limit_data(m: dict) -> dict:
    """What :data:`SPACING_RULE` reads from a sweep of :func:`measure` (which must hold 0.5)."""
    return {"square": _summary(m, "square", SQUARE_LIMIT),
            "hexagonal": _summary(m, "hexagonal", HEX_LIMIT),
            "misses_at_half": m["square"]["misses"][m["spacings"].index(0.5)]}


def _limit_shown(d) -> bool:
    sq, hx = d["square"], d["hexagonal"]
    return (sq.get("largest_guaranteed_spacing") is not None and d["misses_at_half"] == 0
            and sq.get("first_unsafe_misses", 0) > 0 and sq["agree"] and hx["agree"])


SPACING_RULE = Rule.holds(
    "reproduced when a square lattice at d/2 misses no marker, some spacing of the sweep is "
    "guaranteed by the exact covering test, the first spacing beyond it misses markers, and on "
    "both lattices no marker is missed where the test guarantees a hit", _limit_shown)


def run(ctx: Context) -> list[Claim]:
    """Measure the miss probability against spacing and compare with the paper's rule."""
    spacings = [round(x, 2) for x in np.arange(0.30, 1.0001, ctx.pick(0.02, 0.05))]
    if 0.5 not in spacings:
        spacings = sorted(set(spacings) | {0.5})
    n_fields = ctx.pick(40, 8)
    m = measure(spacings, n_fields, ctx.seed, continuous_n=ctx.pick(40000, 8000))
    ctx.scene["spacing"] = {"marker_frame_lines": MARKER_FRAME_LINES, "d_field_lines": D_ROWS,
                            "d_pixels": D_COLS, "fields": n_fields, "markers_per_field":
                            len(tile_centres()), "camera": "frame-transfer, still markers",
                            "placement": "uniform sub-pixel marker centre, uniform whole-pixel "
                                         "lattice origin within one cell"}
    lim = limit_data(m)
    sq, hx, half_misses = lim["square"], lim["hexagonal"], lim["misses_at_half"]
    figs = _figures(ctx, m)
    sq_best = sparsest_lattice("square", D_ROWS)
    hx_best = sparsest_lattice("hexagonal", D_ROWS)
    saving_px = hex_saving(D_ROWS)
    saving_cont = hex_saving()
    n_sq = len(sq_best.points(0, FIELD_ROWS - 1, 0, FIELD_COLS - 1)[0])
    n_hx = len(hx_best.points(0, FIELD_ROWS - 1, 0, FIELD_COLS - 1)[0])
    zs = sq.get("largest_zero_miss_spacing", float("nan"))
    gs = sq.get("largest_guaranteed_spacing", float("nan"))
    gsd = sq.get("guaranteed_steps_d", [float("nan")] * 2)
    gst = sq.get("guaranteed_steps", [0, 0, 0])
    ust = sq.get("first_unsafe_steps", [0, 0, 0])
    usd = sq.get("first_unsafe_steps_d", [float("nan")] * 2)
    note = (
        f"{m['placements']} digitised markers of {D_ROWS:.2f} field lines x {D_COLS:.2f} pixels per "
        f"spacing (nominal spacings {m['spacings'][0]:g}..{m['spacings'][-1]:g} d). Square lattice: "
        f"no miss at d/2 ({half_misses} misses); the largest nominal spacing with no miss in the "
        f"sample is {zs:g} d, and the exact covering-radius test of fir's lattice holds up to {gs:g} d "
        f"in this sweep and, scanned finely, for every nominal spacing below "
        f"{sq['exact_limit_nominal']:.3f} d: {sq['exact_limit_nominal'] - SQUARE_LIMIT:+.3f} d "
        f"({100 * (sq['exact_limit_nominal'] / SQUARE_LIMIT - 1):+.1f} %) from the continuous limit "
        f"1/sqrt(2) = {SQUARE_LIMIT:.3f}. Why: steps are whole pixels, floor(s*d) per axis, so nominal spacings "
        f"from {gst[0] / D_ROWS:.3f} d up to just below {(gst[0] + 1) / D_ROWS:.3f} d all build the "
        f"lattice of {gst[0]} lines x {gst[1]} px = {gsd[0]:.3f} d x {gsd[1]:.3f} d, whose cell "
        f"diagonal {math.hypot(*gsd):.3f} d is below one diameter; in real steps the safe limit is "
        f"thus {100 * (min(gsd) / SQUARE_LIMIT - 1):+.1f} % from d/sqrt(2), because d/sqrt(2) itself "
        f"({D_ROWS * SQUARE_LIMIT:.2f} lines, {D_COLS * SQUARE_LIMIT:.2f} px) is not a whole number "
        f"of pixels. Just above ({sq.get('first_unsafe_spacing', float('nan')):g} d nominal: {ust[0]} "
        f"lines x {ust[1]} px = {usd[0]:.3f} d x {usd[1]:.3f} d) {sq.get('first_unsafe_misses', 0)} "
        f"markers were missed, a rate of {100 * sq.get('first_unsafe_rate', float('nan')):.2f} % "
        f"(continuous model at that nominal spacing: "
        f"{100 * sq.get('first_unsafe_continuous', float('nan')):.2f} %). Sampled misses and the "
        f"exact test {'agree' if sq['agree'] and hx['agree'] else 'DISAGREE'} (no miss where the "
        f"test guarantees a hit). Hexagonal lattice: limit d*sqrt(3)/2 = {HEX_LIMIT:.3f}; no miss up "
        f"to {hx.get('largest_zero_miss_spacing', float('nan')):g} d nominal, guaranteed up to "
        f"{hx.get('largest_guaranteed_spacing', float('nan')):g} d in the sweep and below "
        f"{hx['exact_limit_nominal']:.3f} d nominal by the exact test. Saving in points of the "
        f"hexagonal lattice at the same guarantee: {100 * saving_cont:.1f} % in the continuous model "
        f"(cells d^2/2 against 3*sqrt(3)/8 d^2), {100 * saving_px:.1f} % for the sparsest "
        f"whole-pixel lattices ({sq_best.row_step} x {sq_best.col_step} against "
        f"{hx_best.row_step} x {hx_best.col_step} shear {hx_best.shear}: {n_sq} against {n_hx} "
        f"points over the whole field). The paper's d/2 is safe with room to spare "
        f"(covering radius {_lattice('square', 0.5).covering_radius(D_ROWS):.3f} d against 0.5).")
    data = lim | {
            "placements": m["placements"], "hex_saving_continuous": saving_cont,
            "hex_saving_pixels": saving_px, "sparsest_square": [sq_best.row_step, sq_best.col_step],
            "sparsest_hex": [hx_best.row_step, hx_best.col_step, hx_best.shear],
            "field_points_sparsest_square": n_sq, "field_points_sparsest_hex": n_hx,
            "curve": m}
    ok = SPACING_RULE(data) == REPRODUCED
    return [Claim(
        id="spacing-limit",
        claim="Matrix points must be no farther apart than d/sqrt(2), or a marker can fit between "
              "them and be missed; d/2 is satisfactory.",
        section="3.2, Figs 2 and 5",
        paper="spacing <= d/sqrt(2) = 0.707 d; d/2 satisfactory",
        emulator=(f"no miss at d/2; square lattice safe below {sq['exact_limit_nominal']:.3f} d nominal ({gsd[0]:.3f} d x "
                  f"{gsd[1]:.3f} d in whole pixels); {100 * sq.get('first_unsafe_rate', 0):.2f} % "
                  f"missed just above; hexagonal saves {100 * saving_px:.1f} % of the points"),
        rule=SPACING_RULE,
        note=note if ok else note + " The sweep did not show the expected pattern (see data).",
        data=data,
        figures=figs,
    )]
