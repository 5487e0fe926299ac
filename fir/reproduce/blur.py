"""Claim 6 (Discussion): blur spoils the chord centre; the centre of gravity is better but too
slow; a strobe or a shutter keeps the images round; an interline sensor allows strobing at 25 Hz
only, a frame-transfer sensor at 50 Hz.

The gait scene is filmed under six exposures (the paper's interline sensor integrating 40 ms, a
frame-transfer sensor integrating 20 ms, a 2 ms electronic shutter, a 25 Hz strobe on the
interline sensor, a 50 Hz strobe on the frame-transfer sensor, and a 50 Hz strobe forced onto the
interline sensor, which the camera refuses unless double images are allowed).  For each one:

* gait6 with the chord-midpoint centre (Fig. 3) runs on the rig as the paper's system did
  (20 ms per field, abandoned at the deadline);
* gait6 with the centre of gravity (fir's ``centre = "cog"``) runs on the rig too, where it
  cannot finish, and, to see how good it would be, on the *same stored fields* with unlimited
  time: the same host port and cost table, on a framestore that nothing overwrites
  (:func:`untimed_field`).  Its time per field is what the host charged.

Centre errors are distances from the camera's truth (the marker's centre averaged over the
exposure, or over the flashes) in field units (a field line and a pixel each count as one).  A
reported centre nearer another marker's truth than its own is counted as a *misidentified* find
(the plan's doing, e.g. gait6's malleolus triangle taking the heel) and left out of the centre
error, which is about the centre construction.

This module also holds the helpers the other rig experiments use (:func:`run_records`,
:func:`centre_stats`, :func:`untimed_field`, :func:`marker_speeds`).

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Fig. 3 and section 5 (Discussion).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Iterable, Sequence

import numpy as np

from vme_sim.camera import Camera, FrameTransfer, Interline, Shutter, Strobe
from vme_sim.clock import Clock
from vme_sim.framestore import Framestore
from vme_sim.host import Host
from vme_sim.rig import FieldInfo, FieldRecord, Rig
from vme_sim.digimax import Digimax
from vme_sim.scene.gait import GaitParams, GaitScene
from vme_sim.video import FIELD_NS, field_start_ns

from fir.centre import _Object
from fir.lattice import FIELD_ASPECT
from fir.plan import Plan, load_plan
from fir.program import FirProgram

from .claims import REPRODUCED, Claim, Rule
from .context import Context
from .film import Film, film_rig

__all__ = ["TITLE", "run", "parts", "part", "EXPOSURES", "cog_plan", "run_records", "untimed_field",
           "centre_stats", "pooled", "marker_speeds", "measure_exposure"]

TITLE = "blur at speed: chord centre, centre of gravity, shutter and strobe (claim 6)"

FAST = ("heel", "metatarsal")
"""The foot markers, the fastest of the gait (about 2.5 m/s at mid-swing)."""
SLOW = ("trochanter", "thigh")

EXPOSURES: tuple[tuple[str, str], ...] = (
    ("interline-40ms", "interline 40 ms (paper's camera)"),
    ("frame-transfer-20ms", "frame transfer 20 ms"),
    ("shutter-2ms", "electronic shutter 2 ms"),
    ("strobe-25hz-interline", "strobe 25 Hz, interline"),
    ("strobe-50hz-frame-transfer", "strobe 50 Hz, frame transfer"),
    ("strobe-50hz-interline", "strobe 50 Hz, interline (double images)"),
)
"""Key and label of each exposure, in report order."""


def _exposure(key: str):
    if key == "interline-40ms":
        return Interline()
    if key == "frame-transfer-20ms":
        return FrameTransfer()
    if key == "shutter-2ms":
        return Shutter(2_000_000)
    if key == "strobe-25hz-interline":
        return Strobe(25.0)
    if key == "strobe-50hz-frame-transfer":
        return Strobe(50.0, sensor=FrameTransfer())
    if key == "strobe-50hz-interline":
        return Strobe(50.0, allow_multiple=True)
    raise ValueError(f"unknown exposure {key!r}; known: {', '.join(k for k, _ in EXPOSURES)}")


# -- helpers shared by the rig experiments ------------------------------------------------------

def cog_plan(plan: Plan) -> Plan:
    """``plan`` with every matrix computing the centre of gravity instead of the chords."""
    if not isinstance(plan, Plan):
        raise TypeError(f"plan must be a Plan, got {plan!r}")
    return replace(plan, name=f"{plan.name}-cog",
                   matrices=tuple(replace(s, centre="cog") for s in plan.matrices))


def run_records(rig: Rig, program, fields: int, events: list | None = None) -> list[FieldRecord]:
    """Run ``program`` on ``rig`` for ``fields`` fields and keep every record."""
    return list(rig.run(program, fields, events=events))


def untimed_field(rig: Rig, program, k: int) -> tuple[dict, int, dict]:
    """Analyse the stored field ``k`` of ``rig`` with all the time the program needs.

    The field the rig would store (``rig.render(k)``) is written alone into a fresh
    framestore; a host with the rig's cost table analyses it from the usual start
    (``field_start_ns(k + 1)``) in overrun mode ``"late"``, so nothing stops it and
    nothing overwrites the memory.  This is the real port and cost table with the
    deadline taken away, to ask how good and how slow a method would be.

    Returns
    -------
    result : dict
        What the program returned.
    time_ns : int
        Virtual time the host charged.
    truth : dict
        The camera's truth for field ``k``.
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 0:
        raise ValueError(f"k must be a field index >= 0, got {k!r}")
    fs = Framestore()
    fs.write(k, rig.render(k))
    t0 = field_start_ns(k + 1)
    host = Host(fs, Clock(t0), rig.costs)
    port = host.port(k % 2, k & 1, k, field_start_ns(k + 2), overrun="late")
    info = FieldInfo(k, k & 1, k % 2, field_start_ns(k), t0, field_start_ns(k + 2))
    result = program(port, info)
    return result, port.elapsed_ns, rig.camera.truth(rig.scene, k)


def _nearest(pos, own, others) -> bool:
    """True if ``pos`` is at least as near ``own`` as every position in ``others``."""
    e = math.hypot(pos[0] - own[0], pos[1] - own[1])
    for o in others:
        if o is not None and math.hypot(pos[0] - o[0], pos[1] - o[1]) < e:
            return False
    return True


def centre_stats(pairs: Iterable[tuple[dict, dict]], names: Sequence[str],
                 decoys: Iterable[Sequence] | None = None) -> dict[str, dict[str, Any]]:
    """Centre errors per marker over fields given as ``(truth, centres)`` pairs.

    Parameters
    ----------
    pairs : iterable of (dict, dict)
        ``truth`` {marker: [row, col] or None} and ``centres`` {marker: [row, col] or
        None} of each field (field lines and pixels).
    names : sequence of str
        Markers to report.
    decoys : iterable of sequences of [row, col], optional
        Per field, the true centres of other bright objects (reflections); a find
        nearer one of them than its own marker is misidentified too.

    Returns
    -------
    dict
        ``{marker: {visible, found, right, misidentified, rms_px, max_px, errors}}``:
        ``rms_px``/``max_px`` over the right finds (None if none), ``errors`` the
        list of their errors (for pooling and figures).
    """
    out = {nm: {"visible": 0, "found": 0, "right": 0, "misidentified": 0, "errors": [],
                "fields": []} for nm in names}
    dec = iter(decoys) if decoys is not None else None
    for j, (truth, centres) in enumerate(pairs):
        extra = list(next(dec)) if dec is not None else []
        for nm in names:
            t = truth.get(nm)
            if t is None:
                continue
            st = out[nm]
            st["visible"] += 1
            c = centres.get(nm)
            if c is None:
                continue
            st["found"] += 1
            others = [truth.get(o) for o in truth if o != nm] + extra
            if _nearest(c, t, others):
                st["right"] += 1
                st["errors"].append(math.hypot(c[0] - t[0], c[1] - t[1]))
                st["fields"].append(j)
            else:
                st["misidentified"] += 1
    for st in out.values():
        e = np.asarray(st["errors"])
        st["rms_px"] = float(np.sqrt(np.mean(e * e))) if e.size else None
        st["max_px"] = float(e.max()) if e.size else None
    return out


def pooled(stats: dict, names: Sequence[str]) -> dict[str, Any]:
    """rms and max error pooled over ``names`` from :func:`centre_stats` output."""
    e = np.concatenate([np.asarray(stats[nm]["errors"], float) for nm in names]) if names else np.zeros(0)
    vis = sum(stats[nm]["visible"] for nm in names)
    right = sum(stats[nm]["right"] for nm in names)
    return {"rms_px": float(np.sqrt(np.mean(e * e))) if e.size else None,
            "max_px": float(e.max()) if e.size else None,
            "found_rate": right / vis if vis else None,
            "misidentified": sum(stats[nm]["misidentified"] for nm in names),
            "n": int(e.size)}


def marker_speeds(scene, fields: int) -> np.ndarray:
    """Speed of each marker over the 20 ms before each field's charge transfer.

    Returns
    -------
    ndarray, shape (fields, n_markers)
        Field units per field time: ``hypot(d_frame_rows / 2, d_cols)`` over
        ``[field_start_ns(k) - 20 ms, field_start_ns(k)]`` (clipped at 0).
    """
    k = np.arange(fields, dtype=np.int64)
    t1 = k * FIELD_NS
    t0 = np.maximum(t1 - FIELD_NS, 0)
    a, b = scene.markers(t0), scene.markers(t1)
    return np.hypot((b.row - a.row) / 2, b.col - a.col)


def _strip(stats: dict) -> dict:
    return {nm: {k: (round(v, 4) if isinstance(v, float) else v) for k, v in st.items()
                 if k not in ("errors", "fields")} for nm, st in stats.items()}


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.2f}"


# -- the experiment ------------------------------------------------------------------------------

def measure_exposure(scene, exposure, fields: int, costs, seed: int = 0,
                     plan: Plan | None = None, *, film: Film | None = None) -> dict[str, Any]:
    """Chord centre on the rig, centre of gravity on the rig and untimed, for one exposure
    (filmed through ``film`` if given).

    Returns
    -------
    dict
        ``chords`` and ``cog`` (:func:`centre_stats` per marker), ``cog_rig`` (the same
        on the rig, abandoned at the deadline), ``chord_time_ms`` and ``cog_time_ms``
        (mean and max per field), ``cog_over_budget`` (fields whose untimed centre of
        gravity needed more than a field time), failures, and the records.
    """
    plan = plan if plan is not None else load_plan("gait6")
    names = plan.markers
    rig = film_rig(film, scene, camera=Camera(exposure=exposure), costs=costs, seed=seed)
    recs = run_records(rig, FirProgram(plan), fields)
    chords = centre_stats(((r.truth, r.result.get("centres", {})) for r in recs), names)
    cplan = cog_plan(plan)
    cog_rig_recs = run_records(rig, FirProgram(cplan), fields)
    cog_rig = centre_stats(((r.truth, r.result.get("centres", {})) for r in cog_rig_recs), names)
    cprog = FirProgram(cplan)
    cog_pairs, cog_t = [], []
    for k in range(fields):
        res, t_ns, truth = untimed_field(rig, cprog, k)
        cog_pairs.append((truth, res["centres"]))
        cog_t.append(t_ns)
    cog = centre_stats(cog_pairs, names)
    ct = np.asarray([r.time_used_ns for r in recs], float) / 1e6
    gt = np.asarray(cog_t, float) / 1e6
    return {
        "chords": chords, "cog": cog, "cog_rig": cog_rig, "records": recs,
        "chord_time_ms": {"mean": float(ct.mean()), "max": float(ct.max())},
        "chord_failed": sum(bool(r.result.get("failed")) for r in recs),
        "chord_overruns": sum(r.overrun for r in recs),
        "cog_time_ms": {"mean": float(gt.mean()), "max": float(gt.max()), "min": float(gt.min())},
        "cog_over_budget": int(np.count_nonzero(np.asarray(cog_t) > FIELD_NS)),
        "cog_rig_deadline": sum(r.result.get("failed") == "deadline" for r in cog_rig_recs),
        "cog_rig_found_per_field": float(np.mean([sum(c is not None for c in
                                                      r.result.get("centres", {}).values())
                                                  for r in cog_rig_recs])),
    }


def _blob_extent(img: np.ndarray, r: float, c: float, d_rows: float, d_cols: float):
    """Height (lines) and width (pixels) of the white blob nearest (r, c), or None if none."""
    h, w = img.shape
    r0, r1 = max(int(r - 2 * d_rows), 0), min(int(r + 2 * d_rows) + 2, h)
    c0, c1 = max(int(c - 3 * d_cols), 0), min(int(c + 3 * d_cols) + 2, w)
    win = img[r0:r1, c0:c1] != 0
    if not win.any():
        return None
    rr, cc = np.nonzero(win)
    dist = np.hypot((rr + r0 - r) / d_rows, (cc + c0 - c) / d_cols)
    i = int(dist.argmin())
    if dist[i] > 0.75:
        return None
    mask = np.zeros_like(win)
    mask[rr[i], cc[i]] = True
    while True:  # grow the component by 4-neighbour dilation inside the white pixels
        grown = mask.copy()
        grown[1:] |= mask[:-1]
        grown[:-1] |= mask[1:]
        grown[:, 1:] |= mask[:, :-1]
        grown[:, :-1] |= mask[:, 1:]
        grown &= win
        if (grown == mask).all():
            break
        mask = grown
    rr, cc = np.nonzero(mask)
    return int(rr.max() - rr.min() + 1), int(cc.max() - cc.min() + 1)


def roundness(rig: Rig, records: Sequence[FieldRecord], names: Sequence[str], d_rows: float,
              d_cols: float, fields: Sequence[int]) -> dict[str, Any]:
    """Shape of the stored images of ``names`` in ``fields``: extents in diameters.

    Returns ``{"vanished": n, "images": n, "elong_mean", "elong_max"}`` where the
    elongation of an image is max(h/d, w/d_px) / min(h/d, w/d_px) (1 for a round one,
    up to about 1.2 from the pixels alone) and ``vanished`` counts visible markers
    with no white image near their truth.
    """
    el, vanished, n, wmax, hmax = [], 0, 0, 0, 0
    for k in fields:
        img = rig.render(k)
        for nm in names:
            t = records[k].truth.get(nm)
            if t is None:
                continue
            n += 1
            ext = _blob_extent(img, t[0], t[1], d_rows, d_cols)
            if ext is None:
                vanished += 1
                continue
            hmax, wmax = max(hmax, ext[0]), max(wmax, ext[1])
            a, b = ext[0] / d_rows, ext[1] / d_cols
            el.append(max(a, b) / max(min(a, b), 1e-9))
    return {"images": n, "vanished": vanished, "max_height_lines": hmax, "max_width_px": wmax,
            "elong_mean": float(np.mean(el)) if el else None,
            "elong_max": float(np.max(el)) if el else None}


def _min_distance_d(records, a: str, b: str, d_rows: float, d_cols: float) -> float:
    """Smallest distance between the truths of markers ``a`` and ``b``, in marker diameters."""
    best = math.inf
    for r in records:
        p, q = r.truth.get(a), r.truth.get(b)
        if p is not None and q is not None:
            best = min(best, math.hypot((p[0] - q[0]) / d_rows, (p[1] - q[1]) / d_cols))
    return best


def _vanish_length_d() -> float:
    """Streak length, in marker diameters, beyond which no pixel of it reaches the threshold."""
    p = GaitParams()
    return p.brightness / (Digimax().threshold / 255 - p.background)


ISOLATED_D = 2.5
"""A marker counts as isolated in a field when no other marker's truth lies within this many
diameters (per axis): a round image (half a diameter from its centre) and a neighbour's cannot
then touch, even with a diameter of blur between them, so P's image holds one marker only."""


def _isolated(stats: dict, records, names, d_rows: float, d_cols: float) -> dict[str, Any]:
    """:func:`pooled` over the finds of ``names`` in fields where the marker is isolated."""
    errs = []
    for nm in names:
        for f, e in zip(stats[nm]["fields"], stats[nm]["errors"]):
            t = records[f].truth
            p = t[nm]
            if all(q is None or o == nm or math.hypot((p[0] - q[0]) / d_rows,
                                                      (p[1] - q[1]) / d_cols) >= ISOLATED_D
                   for o, q in t.items()):
                errs.append(e)
    e = np.asarray(errs)
    return {"rms_px": float(np.sqrt(np.mean(e * e))) if e.size else None,
            "max_px": float(e.max()) if e.size else None, "n": int(e.size)}


def white_images(img: np.ndarray, min_pixels: int = 3) -> int:
    """Separate white images in a stored field: 8-connected sets of at least ``min_pixels``.

    Parameters
    ----------
    img : ndarray, shape (rows, cols)
        A stored (two-level) field, (row, col); non-zero is white.
    min_pixels : int
        Smaller sets (stray pixels at a streak's faint end) are not counted; 1 to 1000.
    """
    if isinstance(min_pixels, bool) or not isinstance(min_pixels, int) or not 1 <= min_pixels <= 1000:
        raise ValueError(f"min_pixels must be a whole number from 1 to 1000, got {min_pixels!r}")
    white = set(map(tuple, np.argwhere(np.asarray(img) != 0).tolist()))
    n = 0
    while white:
        image = _Object()   # the centre of gravity's own 8-connected fill
        image.fill([white.pop()], white)
        n += image.n >= min_pixels
    return n


def strobe_images(scene, exposure, fields: int, seed: int = 1,
                  look: Sequence[int] | None = None, *, film: Film | None = None) -> dict[str, Any]:
    """What a camera with ``exposure`` delivers over ``fields`` fields of ``scene``.

    Counts, on the stored fields, the white images against the visible markers (a field with
    more images than markers shows a multiple image), and, from the camera's truth (the
    markers' places averaged over the exposure), the fields whose markers stand anywhere else
    than in the field before (a new sample).

    Parameters
    ----------
    scene : Scene
        The filmed scene.
    exposure : Interline, FrameTransfer, Shutter or Strobe
        The camera's exposure.
    fields : int
        Fields filmed, 2 to 1000.
    seed : int
        Seed of the rig.
    look : sequence of int, optional
        Fields whose images are counted, each from 0 to ``fields - 1`` (default all).
    film : Film, optional
        Films the fields (:mod:`fir.reproduce.film`); default: a camera of its own.

    Returns
    -------
    dict
        ``fields_counted``, ``multiple_image_fields`` (more images than visible markers),
        ``images``, ``markers`` (summed over the fields counted) and
        ``new_sample_fraction`` (over fields 1..fields-1).
    """
    if isinstance(fields, bool) or not isinstance(fields, int) or not 2 <= fields <= 1000:
        raise ValueError(f"fields must be a whole number from 2 to 1000, got {fields!r}")
    rig = film_rig(film, scene, camera=Camera(exposure=exposure), seed=seed)
    cam = rig.camera
    ks = list(range(fields)) if look is None else [int(k) for k in look]
    if any(not 0 <= k < fields for k in ks):
        raise ValueError(f"look must hold fields from 0 to {fields - 1}, got {list(look)!r}")
    multiple = images = markers = 0
    for k in ks:
        n_img = white_images(rig.render(k))
        n_mk = sum(p is not None for p in cam.truth(scene, k).values())
        multiple += n_img > n_mk
        images += n_img
        markers += n_mk
    # in frame lines (2 * row + parity), so that fields of both parities compare
    frame = [{nm: None if p is None else (round(2 * p[0] + (k & 1), 6), round(p[1], 6))
              for nm, p in cam.truth(scene, k).items()} for k in range(fields)]
    new = sum(frame[k] != frame[k - 1] for k in range(1, fields))
    return {"fields_counted": len(ks), "multiple_image_fields": int(multiple),
            "images": int(images), "markers": int(markers),
            "new_sample_fraction": new / (fields - 1)}


def _setting(ctx: Context):
    """What every exposure of the run shares: fields, scene, plan, speeds and the fastest fields."""
    fields = int(round(ctx.pick(4.0, 1.0) * 50))
    scene = GaitScene(seed=ctx.seed)
    plan = load_plan("gait6")
    speeds = marker_speeds(scene, fields)
    fast_idx = [plan.markers.index(nm) for nm in FAST]
    fast_speed = speeds[:, fast_idx].max(axis=1)
    n_fast = max(1, fields // 10)
    fastest = [int(k) for k in np.argsort(fast_speed)[::-1][:n_fast]]
    return fields, scene, plan, speeds, n_fast, fastest


def parts(ctx: Context) -> tuple[str, ...]:
    """The claim's independent parts: one per exposure (:data:`EXPOSURES`), see :func:`part`."""
    return tuple(k for k, _ in EXPOSURES)


def part(ctx: Context, key: str) -> dict[str, Any]:
    """Exposure ``key`` measured (:func:`measure_exposure`), with the roundness and the strobe
    images of the fastest fields; what :func:`run` needs of it, whichever process ran it."""
    fields, scene, plan, _speeds, _n_fast, fastest = _setting(ctx)
    exp = _exposure(key)
    m = measure_exposure(scene, exp, fields, ctx.costs, seed=ctx.seed, plan=plan, film=ctx.film)
    rig = ctx.rig(scene, camera=Camera(exposure=exp))
    m["round_fast"] = roundness(rig, m["records"], FAST, plan.marker_diameter, plan.diameter_px,
                                fastest)
    m["images_fastest"] = strobe_images(scene, exp, fields, ctx.seed, look=fastest, film=ctx.film)
    return m


def run(ctx: Context) -> list[Claim]:
    """Film the gait under each exposure; compare chords and centre of gravity."""
    fields, scene, plan, speeds, n_fast, fastest = _setting(ctx)
    d_rows = plan.marker_diameter
    d_cols = plan.diameter_px
    ctx.scene["blur"] = {"scene": scene.params(), "fields": fields, "plan": plan.name,
                         "exposures": {k: _exposure(k).params() for k, _ in EXPOSURES}}
    ctx.say(f"  blur: {len(EXPOSURES)} exposures x {fields} fields")
    try:
        Strobe(50.0, sensor=Interline())
        refused = None
    except ValueError as exc:
        refused = str(exc)
    names = plan.markers
    res = {key: ctx.part(key, part) for key in parts(ctx)}
    fig_err = _figure_errors(ctx, res, speeds, names)
    fig_img = _figure_images(ctx, scene, fastest[0] if fastest else 0, plan)
    data = {key: {
        "chords": _strip(m["chords"]), "cog_untimed": _strip(m["cog"]),
        "cog_on_rig": _strip(m["cog_rig"]),
        "chords_fast": pooled(m["chords"], FAST), "chords_slow": pooled(m["chords"], SLOW),
        "cog_fast": pooled(m["cog"], FAST), "cog_slow": pooled(m["cog"], SLOW),
        "chord_time_ms": m["chord_time_ms"], "chord_failed_fields": m["chord_failed"],
        "chord_overruns": m["chord_overruns"],
        "cog_time_ms": m["cog_time_ms"], "cog_fields_over_budget": m["cog_over_budget"],
        "cog_rig_deadline_fields": m["cog_rig_deadline"],
        "cog_rig_found_per_field": m["cog_rig_found_per_field"],
        "round_fast": m["round_fast"],
        "images_fastest": m["images_fastest"],
        "heel_malleolus_min_d": _min_distance_d(m["records"], "heel", "malleolus", d_rows, d_cols),
        "cog_fast_isolated": _isolated(m["cog"], m["records"], FAST, d_rows, d_cols),
        "chords_fast_isolated": _isolated(m["chords"], m["records"], FAST, d_rows, d_cols),
    } for key, m in res.items()}
    return _claims(ctx, data, fields, refused, fig_err, fig_img, n_fast, d_rows, d_cols)


def _rms(stats: dict) -> float | None:
    return stats.get("rms_px")


def _chord_spoiled(d) -> bool:
    a, b = d["interline"], d["shutter"]
    return (a["rms_px"] is not None and b["rms_px"] is not None
            and a["rms_px"] >= 1.5 * b["rms_px"] and a["max_px"] >= b["max_px"] + 1.0)


CHORD_CENTRE_RULE = Rule.holds(
    "reproduced when, on the foot markers, the chord centre's rms error under the interline "
    "sensor is at least 1.5 times that under a 2 ms shutter and its largest error at least 1 "
    "field unit larger", _chord_spoiled)


def _cog_better_but_slow(d) -> bool:
    g, a = d["interline_cog_fast"], d["interline_chords_fast"]
    better = g["rms_px"] is not None and a["rms_px"] is not None and g["rms_px"] < a["rms_px"]
    return better and d["cog_time_ms"]["min"] > d["budget_ms"]


COG_RULE = Rule.holds(
    "reproduced when the centre of gravity's rms error on the blurred foot markers is below the "
    "chord centre's and even its fastest field takes longer than the 20 ms field",
    _cog_better_but_slow)


def _sharp_and_round(d) -> bool:
    rounds = d["roundness_fastest_fields"]
    slow = d["slow_shutter_rms_px"] or 0
    return (all(v is not None and v <= 1.2 * slow + 0.1 for v in d["foot_rms_sharp"].values())
            and all((rounds[k]["elong_max"] or 99) < (rounds["interline-40ms"]["elong_max"] or 0)
                    for k in d["foot_rms_sharp"]))


STROBE_SHUTTER_RULE = Rule.holds(
    "reproduced when under the shutter and both strobes the foot markers' chord rms is within "
    "1.2 x + 0.1 of the slow markers' under the shutter and their worst elongation is below the "
    "interline sensor's", _sharp_and_round)


def _rates_as_paper(d) -> bool:
    im = d["images_fastest"]
    il50, il25, ft50 = (im["strobe-50hz-interline"], im["strobe-25hz-interline"],
                        im["strobe-50hz-frame-transfer"])
    return (il50["fields_counted"] > 0
            and il50["multiple_image_fields"] >= 0.5 * il50["fields_counted"]
            and il25["multiple_image_fields"] == 0 and ft50["multiple_image_fields"] == 0
            and abs(il25["new_sample_fraction"] - 0.5) <= 0.05
            and ft50["new_sample_fraction"] >= 0.95)


STROBE_RATE_RULE = Rule.holds(
    "reproduced when, measured on the stored fields where a foot marker moves fastest (a "
    "tenth of them), strobing the interline sensor at 50 Hz shows more white images than "
    "markers in at least half of them, while strobing it at 25 Hz or a frame-transfer sensor "
    "at 50 Hz shows one image a marker in all of them; and the markers' places change in "
    "half of the fields (+-5 points) at 25 Hz and in at least 95 % of them at 50 Hz on "
    "frame transfer", _rates_as_paper)


def _claims(ctx, data, fields, refused, fig_err, fig_img, n_fast, d_rows: float = 10.24,
            d_cols: float = 11.52) -> list[Claim]:
    il, sh = data["interline-40ms"], data["shutter-2ms"]
    ft = data["frame-transfer-20ms"]
    s25, s50, s50i = (data["strobe-25hz-interline"], data["strobe-50hz-frame-transfer"],
                      data["strobe-50hz-interline"])
    budget_ms = FIELD_NS / 1e6
    claims = []
    # 1. blur spoils the chord centre
    a, b = il["chords_fast"], sh["chords_fast"]
    d1 = {"interline": il["chords_fast"], "shutter": sh["chords_fast"],
          "frame_transfer": ft["chords_fast"], "slow_interline": il["chords_slow"],
          "per_exposure": data}
    spoils = CHORD_CENTRE_RULE(d1) == REPRODUCED
    lost = (1 - (a["found_rate"] or 0), 1 - (b["found_rate"] or 0))
    claims.append(Claim(
        id="blur-chord-centre",
        claim="Centres computed from chords are wrong when the images blur at high speed.",
        section="5 Discussion",
        paper="errors occur in calculating the centres if the images blur at high speeds",
        emulator=(f"foot markers, chord centre: rms {_fmt(a['rms_px'])} / max {_fmt(a['max_px'])} "
                  f"(interline 40 ms) against {_fmt(b['rms_px'])} / {_fmt(b['max_px'])} "
                  f"(2 ms shutter); slow markers {_fmt(il['chords_slow']['rms_px'])} / "
                  f"{_fmt(il['chords_slow']['max_px'])}"),
        rule=CHORD_CENTRE_RULE,
        note=(f"{fields} fields of the gait scene, gait6 on the rig, errors against the camera's "
              f"truth (the centre averaged over the exposure) in field units. Foot markers "
              f"(heel, metatarsal): rms/max {_fmt(a['rms_px'])}/{_fmt(a['max_px'])} under the "
              f"paper's interline sensor, {_fmt(ft['chords_fast']['rms_px'])}/"
              f"{_fmt(ft['chords_fast']['max_px'])} with frame transfer (20 ms), "
              f"{_fmt(b['rms_px'])}/{_fmt(b['max_px'])} with a 2 ms shutter. Blur also loses "
              f"markers: {100 * lost[0]:.0f} % of the visible foot markers were not found "
              f"(or taken for another marker) under the interline sensor against "
              f"{100 * lost[1]:.0f} % with the shutter; a streak longer than about "
              f"{_vanish_length_d():.1f} diameters stays below the threshold everywhere and "
              f"vanishes (the scene's markers are at level {GaitParams().brightness:g} on a "
              f"{GaitParams().background:g} background, threshold {Digimax().threshold}/255: a "
              f"pixel must be covered for a fraction (threshold - background) / level of the "
              f"exposure). "
              f"Misidentified finds (nearer another marker's truth; the plan's doing, not the "
              f"centre's) are left out of the errors. Criterion: interline rms at least 1.5 "
              f"times the shutter's and its maximum at least 1 unit larger."
              + ("" if spoils else " Not met: the blur of this scene is too small to spoil "
                                   "the chord centre by that much.")),
        data=d1,
        figures=tuple(f for f in (fig_err, fig_img) if f),
    ))
    # 2. the centre of gravity: better, but too slow
    g = il["cog_fast"]
    better = g["rms_px"] is not None and a["rms_px"] is not None and g["rms_px"] < a["rms_px"]
    slow = il["cog_time_ms"]["min"] > budget_ms
    d2 = {"interline_cog_fast": g, "interline_chords_fast": a,
          "cog_time_ms": il["cog_time_ms"], "budget_ms": budget_ms,
          "cog_fields_over_budget": il["cog_fields_over_budget"],
          "cog_rig_deadline_fields": il["cog_rig_deadline_fields"],
          "cog_fast_isolated": il["cog_fast_isolated"],
          "chords_fast_isolated": il["chords_fast_isolated"]}
    claims.append(Claim(
        id="blur-centre-of-gravity",
        claim="The centre of gravity would be better under blur, but takes too much time.",
        section="5 Discussion",
        paper="calculating the centre of gravity would be a better alternative, but it takes "
              "too much time",
        emulator=(f"interline, foot markers: centre of gravity rms {_fmt(g['rms_px'])} / max "
                  f"{_fmt(g['max_px'])} against chords {_fmt(a['rms_px'])} / {_fmt(a['max_px'])}; "
                  f"it needs {il['cog_time_ms']['mean']:.1f} ms a field (min "
                  f"{il['cog_time_ms']['min']:.1f}) against {budget_ms:g} ms"),
        rule=COG_RULE,
        note=(f"The centre of gravity starts from a box of 2*ceil(d)+1 lines by 2*ceil(d*aspect)+1 "
              f"pixels around the first white point P and grows it a line or a column at a time "
              f"while a side of the box still holds a pixel of P's image (the white pixels "
              f"8-connected to P), up to 6 diameters a side; it averages P's image only and "
              f"charges `cog_pixel` ({ctx.costs.cog_pixel_ns / 1e6:g} ms) for every pixel of the "
              f"final box, so a streak costs more than a round marker. Its accuracy is measured "
              f"on the same stored fields with the deadline taken away (the host's port and cost "
              f"table on a framestore nothing overwrites); its time is what the host charged: mean "
              f"{il['cog_time_ms']['mean']:.1f} ms, max {il['cog_time_ms']['max']:.1f} ms per "
              f"field, {il['cog_fields_over_budget']} of {fields} fields over {budget_ms:g} ms. "
              f"On the rig itself it reached the deadline in {il['cog_rig_deadline_fields']} of "
              f"{fields} fields and found {il['cog_rig_found_per_field']:.1f} of 6 markers a "
              f"field. Chords on the rig took {il['chord_time_ms']['mean']:.1f} ms (max "
              f"{il['chord_time_ms']['max']:.1f}). Slow markers, centre of gravity: rms "
              f"{_fmt(il['cog_slow']['rms_px'])}, chords {_fmt(il['chords_slow']['rms_px'])}. "
              f"The fastest foot images here are streaks up to "
              f"{il['round_fast']['max_width_px']} pixels wide and "
              f"{il['round_fast']['max_height_lines']} lines tall; the chord construction assumes "
              f"an image symmetric about its midlines, which a diagonal streak is not. In this "
              f"trace the heel came within {il['heel_malleolus_min_d']:.2f} diameters of the "
              f"malleolus, centre to centre; where the two images touch, P's image holds both. On "
              f"the foot finds with no other marker within {ISOLATED_D:g} diameters the centre of "
              f"gravity has rms {_fmt(il['cog_fast_isolated']['rms_px'])} / max "
              f"{_fmt(il['cog_fast_isolated']['max_px'])} (n = {il['cog_fast_isolated']['n']}) "
              f"against the chords' {_fmt(il['chords_fast_isolated']['rms_px'])} / "
              f"{_fmt(il['chords_fast_isolated']['max_px'])} (n = "
              f"{il['chords_fast_isolated']['n']}). The paper does not say over which pixels its "
              f"centre of gravity would be taken; this is one reasonable rule."
              + ("" if better else " The centre of gravity is not better here: its rms is not "
                                   "below the chords'.")
              + ("" if slow else " It is not too slow under this cost table: some fields fit.")),
        data=d2,
        figures=tuple(f for f in (fig_err,) if f),
    ))
    # 3. strobe or shutter keep the images round
    rounds = {k: data[k]["round_fast"] for k in data}
    sharp = [sh, s25, s50]
    sharp_rms = [x["chords_fast"]["rms_px"] for x in sharp]
    d3 = {"roundness_fastest_fields": rounds,
          "foot_rms_sharp": dict(zip(("shutter-2ms", "strobe-25hz-interline",
                                      "strobe-50hz-frame-transfer"), sharp_rms)),
          "slow_shutter_rms_px": sh["chords_slow"]["rms_px"]}
    claims.append(Claim(
        id="blur-strobe-shutter",
        claim="Stroboscopic exposure, or an electronic shutter, keeps the marker images round.",
        section="5 Discussion",
        paper="stroboscopic exposure preserves the circular images; a camera with an electronic "
              "shutter is a more expensive solution",
        emulator=(f"fastest foot images, worst elongation: interline "
                  f"{_fmt(rounds['interline-40ms']['elong_max'])}, shutter "
                  f"{_fmt(rounds['shutter-2ms']['elong_max'])}, strobe 25 Hz "
                  f"{_fmt(rounds['strobe-25hz-interline']['elong_max'])}, strobe 50 Hz FT "
                  f"{_fmt(rounds['strobe-50hz-frame-transfer']['elong_max'])}; foot rms "
                  f"{', '.join(_fmt(v) for v in sharp_rms)}"),
        rule=STROBE_SHUTTER_RULE,
        note=(f"Elongation of an image: its white extent in diameters along the longer axis over "
              f"the shorter (1 for a round image; pixels alone give up to about 1.2), on the "
              f"{n_fast} fields where a foot marker moves fastest. Interline: mean "
              f"{_fmt(rounds['interline-40ms']['elong_mean'])}, "
              f"{rounds['interline-40ms']['vanished']} of {rounds['interline-40ms']['images']} "
              f"images vanished; frame transfer: mean "
              f"{_fmt(rounds['frame-transfer-20ms']['elong_mean'])}, "
              f"{rounds['frame-transfer-20ms']['vanished']} vanished; shutter, strobes: "
              f"{rounds['shutter-2ms']['vanished']}, {rounds['strobe-25hz-interline']['vanished']}, "
              f"{rounds['strobe-50hz-frame-transfer']['vanished']} vanished. Foot-marker chord "
              f"rms under the shutter and the strobes ({', '.join(_fmt(v) for v in sharp_rms)}) "
              f"against {_fmt(sh['chords_slow']['rms_px'])} for the slow markers under the "
              f"shutter: the fast markers are centred as well as the still ones. Criterion: each "
              f"sharp exposure's foot rms within 1.2 x + 0.1 of the slow markers' and its worst "
              f"elongation below the interline sensor's."),
        data=d3,
        figures=tuple(f for f in (fig_img,) if f),
    ))
    # 4. strobe rates, measured on the camera's output
    im = {k: data[k]["images_fastest"] for k in data}
    il50, il25, ft50 = (im["strobe-50hz-interline"], im["strobe-25hz-interline"],
                        im["strobe-50hz-frame-transfer"])
    d = s50i["chords_fast"]
    d4 = {"images_fastest": im, "fields": fields, "fastest_fields": n_fast,
          "camera_refuses_50hz_interline": refused,
          "double_image_chords_fast": d, "frame_transfer_50hz_chords_fast": s50["chords_fast"]}

    def imgs(x):
        return (f"{x['multiple_image_fields']} of {x['fields_counted']} fields with more images "
                f"than markers ({x['images']} images of {x['markers']} markers)")

    claims.append(Claim(
        id="blur-strobe-rate",
        claim="An interline sensor (40 ms) allows strobing at 25 Hz only; a frame-transfer "
              "sensor (20 ms) at 50 Hz.",
        section="5 Discussion",
        paper="interline sensor integrates 40 ms: maximum strobe rate 25 Hz; frame transfer "
              "(20 ms): 50 Hz",
        emulator=(f"fastest fields: interline at 50 Hz {il50['multiple_image_fields']}/"
                  f"{il50['fields_counted']} with double images, at 25 Hz "
                  f"{il25['multiple_image_fields']}/{il25['fields_counted']}, frame transfer at "
                  f"50 Hz {ft50['multiple_image_fields']}/{ft50['fields_counted']}; new sample in "
                  f"{100 * il25['new_sample_fraction']:.0f} % of the fields at 25 Hz, "
                  f"{100 * ft50['new_sample_fraction']:.0f} % at 50 Hz on frame transfer"),
        rule=STROBE_RATE_RULE,
        note=(f"The interline camera strobed at 50 Hz (the camera accepts it only when told to "
              f"allow multiple images; otherwise: \"{refused}\") and filmed for {fields} fields "
              f"of the gait scene: on the {n_fast} stored fields where a foot marker moves "
              f"fastest, {imgs(il50)}; each 40 ms window holds two flashes 20 ms apart, and a "
              f"foot marker moving more than its diameter in 20 ms leaves two separate images "
              f"(slower markers' two images run together into one longer one). Strobed at 25 Hz: "
              f"{imgs(il25)}, but a flash lies in the windows of two consecutive fields (one of "
              f"each parity), so the markers' places change in only "
              f"{100 * il25['new_sample_fraction']:.0f} % of the fields: a 25 Hz sample rate. A "
              f"frame-transfer sensor strobed at 50 Hz: {imgs(ft50)}, places changing in "
              f"{100 * ft50['new_sample_fraction']:.0f} % of the fields. Images are 8-connected "
              f"white sets of 3 pixels or more in the stored field; places are the camera's "
              f"truth in frame lines. On the double images the chord centre of the foot markers "
              f"has rms {_fmt(d['rms_px'])} / max {_fmt(d['max_px'])} (found "
              f"{_fmt(d['found_rate'])}) against {_fmt(s50['chords_fast']['rms_px'])} / "
              f"{_fmt(s50['chords_fast']['max_px'])} at 50 Hz on frame transfer; the chords "
              f"find one of the two images while the truth is their mean."),
        data=d4,
    ))
    return claims


# -- figures ----------------------------------------------------------------------------------

def _figure_errors(ctx, res, speeds, names) -> str | None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.6), dpi=100)
    ax = fig.add_subplot(1, 2, 1)
    show = (("interline-40ms", "chords", "tab:red", "interline 40 ms, chords (Fig. 3)"),
            ("interline-40ms", "cog", "tab:purple", "interline 40 ms, centre of gravity"),
            ("shutter-2ms", "chords", "tab:blue", "shutter 2 ms, chords (Fig. 3)"))
    for key, kind, colour, label in show:
        st = res[key][kind]
        xs, ys = [], []
        for nm in names:
            j = names.index(nm)
            for f, e in zip(st[nm]["fields"], st[nm]["errors"]):
                xs.append(speeds[f, j])
                ys.append(e)
        ax.plot(xs, ys, ".", color=colour, markersize=3, alpha=0.6, label=label)
    ax.set_xlabel("marker speed (pixels or field lines per 20 ms)")
    ax.set_ylabel("centre error (pixels or field lines)")
    ax.legend(fontsize=8, markerscale=3)
    ax.set_title("every marker found: error against speed", fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    keys = [k for k, _ in EXPOSURES]
    x = np.arange(len(keys))
    ch = [pooled(res[k]["chords"], FAST)["rms_px"] or 0 for k in keys]
    cg = [pooled(res[k]["cog"], FAST)["rms_px"] or 0 for k in keys]
    ax2.bar(x - 0.2, ch, 0.4, label="chords (Fig. 3), on the rig", color="tab:red")
    ax2.bar(x + 0.2, cg, 0.4, label="centre of gravity, given unlimited time", color="tab:purple")
    ax2.set_xticks(x)
    ax2.set_xticklabels([label.replace(" (paper's camera)", "\n(paper's)")
                         .replace(" (double images)", "\n(double\nimages)")
                         .replace("frame transfer", "frame\ntransfer").replace(", ", ",\n")
                         .replace("electronic shutter", "shutter") for _, label in EXPOSURES],
                        fontsize=7.5)
    ax2.set_xlabel("exposure (sensor, integration time or strobe rate)")
    ax2.set_ylabel("rms centre error (pixels or field lines)")
    ax2.legend(fontsize=8)
    ax2.set_title("the two foot markers (heel, metatarsal) by exposure", fontsize=10)
    fig.suptitle("Blur at speed: the chord centre against the centre of gravity", fontsize=11)
    fig.tight_layout()
    name = "blur_errors.png"
    path = ctx.figure_path(name, "Left: centre error of every found marker against its speed, for "
                           "the chord centre and the centre of gravity under the paper's "
                           "interline sensor and for the chord centre with a 2 ms shutter. Right: "
                           "rms error of the two foot markers under each exposure (chords on the "
                           "rig, centre of gravity given unlimited time). Distances count a pixel "
                           "and a field line each as one; speeds are over the 20 ms before each "
                           "field.")
    _save(fig, path)
    return name


def _figure_images(ctx, scene, k: int, plan: Plan) -> str | None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from fir.port import ArrayPort

    names = plan.markers
    fig = Figure(figsize=(10, 5.4), dpi=100)
    for i, (key, label) in enumerate(EXPOSURES):
        rig = ctx.rig(scene, camera=Camera(exposure=_exposure(key)))
        cam = rig.camera
        img = rig.render(k)
        truth = cam.truth(scene, k)
        found = FirProgram(plan)(ArrayPort(img), None)["centres"]
        t = truth.get("heel") or truth.get(names[-1])
        ax = fig.add_subplot(2, 3, i + 1)
        if t is not None:
            r0, c0 = int(t[0]) - 16, int(t[1]) - 36
            r0, c0 = max(r0, 0), max(c0, 0)
            crop = img[r0:r0 + 32, c0:c0 + 72]
            ax.imshow(crop, cmap="gray", aspect=FIELD_ASPECT,
                      interpolation="nearest", extent=(c0 - 0.5, c0 + crop.shape[1] - 0.5,
                                                       r0 + crop.shape[0] - 0.5, r0 - 0.5))
            for nm in names:
                p, q = truth.get(nm), found.get(nm)
                if p is not None:
                    ax.plot(p[1], p[0], "+", color="red", markersize=9, markeredgewidth=1.5)
                if q is not None:
                    ax.plot(q[1], q[0], "x", color="#1f9fff", markersize=7, markeredgewidth=1.5)
            ax.set_xlim(c0 - 0.5, c0 + crop.shape[1] - 0.5)
            ax.set_ylim(r0 + crop.shape[0] - 0.5, r0 - 0.5)
        ax.set_title(label, fontsize=9)
        ax.tick_params(labelsize=7)
        if i >= 3:
            ax.set_xlabel("column (pixels)", fontsize=8)
        if i % 3 == 0:
            ax.set_ylabel("row (field lines)", fontsize=8)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    fig.legend(handles=[Patch(facecolor="white", edgecolor="black",
                              label="white pixels of the stored field"),
                        Line2D([], [], marker="+", color="red", markersize=9, markeredgewidth=1.5,
                               linestyle="none", label="true centre (mean over the exposure)"),
                        Line2D([], [], marker="x", color="#1f9fff", markersize=7,
                               markeredgewidth=1.5, linestyle="none",
                               label="centre gait6's chords found")],
               loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(f"The foot in field {k}, where it moves fastest, under six exposures",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    name = "blur_images.png"
    path = ctx.figure_path(name, f"The stored (thresholded) images around the heel in field {k}, "
                           f"where the foot moves fastest, under each exposure; red crosses are "
                           f"the true centres, blue ones the centres gait6's chords found in "
                           f"that field (untimed). A field line is drawn {FIELD_ASPECT:g} pixels "
                           f"tall so that the picture has its true proportions.")
    _save(fig, path)
    return name


def _save(fig, path, crop: bool = False) -> None:
    """Write ``fig`` as a PNG at ``path`` through a temporary file.

    A figure laid out with ``tight_layout`` fills its canvas already and is written as it is;
    ``crop=True`` (a figure with no layout, whose legend may stand outside the canvas) cuts the
    canvas to what is drawn, at the price of drawing it twice.
    """
    from vme_sim.files import atomic_path
    with atomic_path(path) as tmp:
        if crop:
            fig.savefig(tmp, format="png", bbox_inches="tight", pad_inches=0.12)
        else:
            fig.savefig(tmp, format="png")
