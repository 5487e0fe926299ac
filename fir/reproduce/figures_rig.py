"""Figures of the rig not tied to one claim: Figs 3 and 4 redrawn, a field's timeline, and the
probes per field over the gait cycle (FIR against the systematic scan).

* Fig. 3: the centre construction on a digitised field of the gait scene, read through a port
  that records every call the centre finder makes (P, h1, h2, v1, v2, M and the last chord).
* Fig. 4: one field with every point gait6 scanned, the points of each placed matrix, their
  outlines and the centres found.
* The 20 ms race of a few fields: writing into the two memories, analysis, probes, centres and
  deadlines (:func:`vme_sim.timeline.plot_field_timeline`).
* Probes per field over one or two strides: gait6, the systematic scan on the rig (stopped at
  the deadline), and the probes the systematic scan would need with unlimited time.

References
----------
Keemink, Hoek van Dijke and Snijders (1991), Figs 3 and 4, sections 2 and 4.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from vme_sim.rig import Rig
from vme_sim.scene.gait import GaitScene
from vme_sim.timeline import plot_field_timeline
from vme_sim.video import FIELD_NS

from fir.lattice import FIELD_ASPECT
from fir.plan import load_plan
from fir.port import ArrayPort
from fir.program import FirProgram

from .blur import _save, run_records, untimed_field
from .claims import Claim
from .context import Context

__all__ = ["TITLE", "run", "RecordingPort"]

TITLE = "rig figures: Figs 3 and 4 redrawn, a field's timeline, probes over the gait cycle"


class RecordingPort:
    """A :class:`fir.port.PixelPort` that passes every call to ``port`` and records it.

    Attributes
    ----------
    scans : list of (rows, cols, index)
        Every ``scan`` call: the points offered and the index of the white one (-1: none).
    runs : list of (row, col, drow, dcol, count)
        Every ``run`` call and the white pixels it counted.
    """

    def __init__(self, port) -> None:
        self._port = port
        self.scans: list = []
        self.runs: list = []

    @property
    def shape(self):
        return self._port.shape

    @property
    def counts(self) -> Counter:
        return self._port.counts

    @property
    def reads(self) -> int:
        return self._port.reads

    def scan(self, rows, cols, op: str = "probe") -> int:
        rows = np.asarray(rows)
        cols = np.asarray(cols)
        try:
            i = self._port.scan(rows, cols, op)
        except IndexError:
            self.scans.append((rows.copy(), cols.copy(), -2))
            raise
        self.scans.append((rows.copy(), cols.copy(), i))
        return i

    def run(self, row, col, drow, dcol, limit) -> int:
        n = self._port.run(row, col, drow, dcol, limit)
        self.runs.append((int(row), int(col), int(drow), int(dcol), int(n)))
        return n

    def read(self, rows, cols, op: str = "pixel"):
        return self._port.read(rows, cols, op)

    def charge(self, op: str, count: int = 1) -> None:
        self._port.charge(op, count)

    def matrices(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Per placed matrix: (all rows, all cols, scanned rows, scanned cols)."""
        out = []
        prev = None
        for rows, cols, i in self.scans:
            cont = (prev is not None and prev[2] >= 0 and len(rows) == len(prev[0]) - prev[2] - 1
                    and np.array_equal(rows, prev[0][prev[2] + 1:])
                    and np.array_equal(cols, prev[1][prev[2] + 1:]))
            n = len(rows) if i < 0 else i + 1
            if cont:
                a = out[-1]
                out[-1] = (a[0], a[1], np.concatenate([a[2], rows[:n]]),
                           np.concatenate([a[3], cols[:n]]))
            else:
                out.append((rows, cols, rows[:n], cols[:n]))
            prev = (rows, cols, i)
        return out


def _hull(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of points, as an (m, 2) array of (col, row), closed."""
    pts = sorted(set(zip(cols.tolist(), rows.tolist())))
    if len(pts) < 3:
        return np.asarray(pts + pts[:1], float)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    h = lower[:-1] + upper[:-1]
    return np.asarray(h + h[:1], float)


def _pick_field(rig: Rig, plan, fields: int) -> int:
    """A field in which gait6 finds all six markers without failing (the first such)."""
    prog = FirProgram(plan)
    for k in range(2, fields):
        res = prog(ArrayPort(rig.render(k)), None)
        if not res["failed"] and all(c is not None for c in res["centres"].values()):
            return k
    return 2


def run(ctx: Context) -> list[Claim]:
    """Draw the four figures."""
    plan = load_plan("gait6")
    scene = GaitScene(seed=ctx.seed)
    rig = ctx.rig(scene)
    k = _pick_field(rig, plan, 60)
    img = rig.render(k)
    port = RecordingPort(ArrayPort(img))
    res = FirProgram(plan)(port, None)
    ctx.scene["figures_rig"] = {"scene": scene.params(), "field": k, "plan": plan.name}
    _fig3(ctx, img, port, res, k)
    _fig4(ctx, img, port, res, k, plan)
    _timeline(ctx, scene, plan)
    _probes(ctx, scene, plan)
    return []


def _fig3(ctx, img, port: RecordingPort, res, k: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    mats = port.matrices()
    runs = port.runs
    # choose the marker whose P lies furthest from its centre's row (the case Fig. 3 is about)
    best, best_j = -1.0, 0
    for j in range(min(len(runs) // 6, len(mats))):
        r, c = runs[6 * j][0], runs[6 * j][1]
        mid = runs[6 * j + 4][0]
        if abs(r - mid) > best:
            best, best_j = abs(r - mid), j
    six = runs[6 * best_j:6 * best_j + 6]
    (pr, pc, _, _, left), (_, _, _, _, right) = six[0], six[1]
    (_, mc, _, _, up), (_, _, _, _, down) = six[2], six[3]
    (mr, _, _, _, left2), (_, _, _, _, right2) = six[4], six[5]
    h1, h2 = (pr, pc - left), (pr, pc + right)
    v1, v2 = (pr - up, mc), (pr + down, mc)
    cr, cc = pr + (down - up) / 2, mc + (right2 - left2) / 2
    fig = Figure(figsize=(5.6, 5.4), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    r0, c0 = int(cr) - 9, int(cc) - 11
    crop = img[max(r0, 0):r0 + 19, max(c0, 0):c0 + 23]
    ax.imshow(crop != 0, cmap="Greys", vmin=0, vmax=3, aspect=FIELD_ASPECT,
              interpolation="nearest",
              extent=(c0 - 0.5, c0 + crop.shape[1] - 0.5, r0 + crop.shape[0] - 0.5, r0 - 0.5))
    for x in range(crop.shape[1] + 1):
        ax.axvline(c0 - 0.5 + x, color="white", linewidth=0.3)
    for y in range(crop.shape[0] + 1):
        ax.axhline(r0 - 0.5 + y, color="white", linewidth=0.3)
    ax.plot([h1[1], h2[1]], [pr, pr], "-", color="tab:blue", linewidth=2,
            label="first chord h1-h2, through P")
    ax.plot([mc, mc], [v1[0], v2[0]], "-", color="tab:green", linewidth=2,
            label="second chord v1-v2, at the middle of h1-h2")
    ax.plot([mc - left2, mc + right2], [mr, mr], "-", color="tab:red", linewidth=2,
            label="third chord, through M (middle of v1-v2)")
    # each label on its own side of its point: P and h1 (and v1) can be one pixel apart
    sides = {"h1": (-7, 0, "right", "center"), "h2": (7, 0, "left", "center"),
             "v1": (0, 8, "center", "bottom"), "v2": (0, -8, "center", "top"),
             "P": (-6, -9, "right", "top"), "M": (-7, -7, "right", "top")}
    for (r, c), lab in ((h1, "h1"), (h2, "h2"), (v1, "v1"), (v2, "v2"), ((pr, pc), "P"),
                        ((mr, mc), "M")):
        dx, dy, ha, va = sides[lab]
        ax.plot(c, r, "o", color="black", markersize=4)
        ax.annotate(lab, (c, r), xytext=(dx, dy), textcoords="offset points", ha=ha, va=va,
                    fontsize=10, color="black", fontweight="bold")
    ax.plot([], [], "o", color="black", markersize=4, label="P, and the chords' end points")
    ax.plot(cc, cr, "*", color="tab:red", markersize=12, label="centre: middle of the third chord")
    ax.add_patch(Rectangle((0, 0), 0, 0, facecolor=matplotlib.colormaps["Greys"](1 / 3),
                           label="white pixel of the stored field"))
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), frameon=False,
              ncol=2)
    ax.set_xlabel("column (pixels)")
    ax.set_ylabel("row (field lines)")
    ax.set_title(f"Fig. 3: the centre of a marker from three chords (field {k})", fontsize=10)
    fig.tight_layout()
    name = "fig3_centre.png"
    path = ctx.figure_path(name, f"Fig. 3 redrawn on field {k} of the gait scene as the rig stores "
                           f"it (grey: white pixels; rows drawn {FIELD_ASPECT:g} times a pixel's "
                           f"width): from the first white point P the chord h1-h2, at its "
                           f"midpoint the chord v1-v2, at its midpoint M the last chord, whose "
                           f"midpoint is the centre (star). The marker shown is the one whose P "
                           f"lies farthest from the centre's row, the case Fig. 3 is about: "
                           f"{abs(pr - cr):.1f} field lines from it, near the marker's edge, "
                           f"where the first chord is short ({left + right + 1} pixels) and P, "
                           f"h1 and v1 lie close together.")
    _save(fig, path)


def _fig4(ctx, img, port: RecordingPort, res, k: int, plan) -> None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from matplotlib.patches import Rectangle

    from fir.render import name_points

    fig = Figure(figsize=(8.6, 5.0), dpi=100)
    ax = fig.add_axes((0.08, 0.1, 0.6, 0.8))
    ax.imshow(img != 0, cmap="Greys", vmin=0, vmax=2.5, aspect=FIELD_ASPECT,
              interpolation="nearest")
    n_scanned = 0
    mats = port.matrices()
    for i, (rows, cols, sr, sc) in enumerate(mats):
        hull = _hull(rows, cols)
        ax.plot(hull[:, 0], hull[:, 1], "-", color="tab:blue", linewidth=0.8)
        ax.plot(cols, rows, ".", color="#9ecae1", markersize=2)
        ax.plot(sc, sr, ".", color="black", markersize=3)
        n_scanned += len(sr)
    n_found = 0
    where = []
    for nm, c in res["centres"].items():
        if c is not None:
            n_found += 1
            ax.plot(c[1], c[0], "+", color="red", markersize=10, markeredgewidth=1.5)
            where.append((nm, c[0], c[1], "red"))
    ax.set_xlim(-0.5, img.shape[1] - 0.5)
    ax.set_ylim(img.shape[0] - 0.5, -0.5)
    name_points(ax, where, 8, dx=9)
    ax.set_xlabel("column (pixels)")
    ax.set_ylabel("row (field lines)")
    ax.set_title(f"Fig. 4 redrawn: gait6 on field {k} of the gait scene, {n_scanned} points "
                 f"scanned, {n_found} centres", fontsize=10)
    ax.plot([], [], "-", color="tab:blue", linewidth=0.8,
            label=f"outline of a placed matrix ({len(mats)})")
    ax.plot([], [], ".", color="#9ecae1", markersize=5, label="matrix point not scanned (found before)")
    ax.plot([], [], ".", color="black", markersize=6, label="matrix point scanned")
    ax.plot([], [], "+", color="red", markersize=10, markeredgewidth=1.5,
            label="centre found (marker's name beside it)")
    ax.add_patch(Rectangle((0, 0), 0, 0, facecolor=matplotlib.colormaps["Greys"](1 / 2.5),
                           label="marker: white pixels of the field"))
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    name = "fig4_scanned.png"
    path = ctx.figure_path(name, f"Fig. 4 redrawn: field {k} of the gait scene with gait6's "
                           f"matrices placed as in that field (blue outlines, light dots), the "
                           f"{n_scanned} points actually scanned (black) and the centres found "
                           f"(red); each matrix is placed from the marker found before it.")
    _save(fig, path, crop=True)      # no layout: the legend stands right of the axes


def _timeline(ctx, scene, plan) -> None:
    rig = ctx.rig(scene)
    events: list = []
    recs = run_records(rig, FirProgram(plan), 4, events=events)
    recs = recs[2:]
    first = recs[0].field
    events = [e for e in events if e[4] >= first]
    name = "timeline_gait6.png"
    path = ctx.figure_path(name, "Two fields of gait6 on the rig in virtual time: bars at the top "
                           "are the fields being written into memories 0 and 1, the bottom bars "
                           "each field's analysis with its probes (ticks) and centres, dashed "
                           "lines the deadlines, when the next field of the same memory starts "
                           "to overwrite it.")
    plot_field_timeline(recs, path, events, title="gait6 on the rig: two fields")


def _probes(ctx, scene, plan) -> None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    stride = scene.gait_params.stride_s * 1e9 / FIELD_NS
    fields = int(round(stride * ctx.pick(2, 1)))
    rig = ctx.rig(scene)
    fir_recs = run_records(rig, FirProgram(plan), fields)
    sys_recs = run_records(rig, FirProgram(plan, "systematic"), fields)
    sprog = FirProgram(plan, "systematic")
    step = ctx.pick(1, 3)
    need_k = list(range(0, fields, step))
    need = []
    for k in need_k:
        r, _, _ = untimed_field(rig, sprog, k)
        m = r["markers"]
        first = next(iter(m.values()), {})
        need.append(first.get("total_probes", sum(v.get("probes", 0) or 0 for v in m.values())))
    phase = scene.phase(np.arange(fields, dtype=np.int64) * FIELD_NS) % 1.0
    budget = ctx.costs.budget_probes()
    fig = Figure(figsize=(8.6, 4.4), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(fields)
    ax.axhline(budget, color="grey", linestyle="--", linewidth=1.0, zorder=1,
               label=f"budget: {budget} probes in 20 ms (a centre costs "
                     f"{ctx.costs.centre_ns / ctx.costs.probe_ns:g} of them)")
    ax.plot(x, [r.probes for r in fir_recs], "-", color="tab:green", linewidth=1.5, zorder=3,
            label="FIR gait6 on the rig")
    ax.plot(x, [r.probes for r in sys_recs], "o-", color="tab:red", markersize=2.5,
            linewidth=1.2, zorder=3, label="systematic scan on the rig (stopped at the deadline)")
    ax.plot(need_k, need, "s", color="tab:orange", markersize=3.5, zorder=3,
            label="systematic scan: probes it needs to find all six (unlimited time)")
    ax.set_yscale("log")
    ax.set_xlabel("field (50 a second, 20 ms each)")
    ax.set_ylabel("probes in the field (log scale)")
    ax2 = ax.twiny()
    ax2.set_xlim(ax.get_xlim())
    ticks = x[::max(1, fields // 6)]
    ax2.set_xticks(ticks)
    ax2.set_xticklabels([f"{p:.2f}" for p in phase[ticks]], fontsize=7)
    ax2.set_xlabel("gait phase (0 = heel strike)", fontsize=8)
    ax.set_ylim(top=max(max(need, default=budget), budget) * 4)
    ax.legend(fontsize=7, loc="upper left", ncol=2, frameon=False)
    ax.set_title("Probes per field over the gait cycle: FIR against the systematic scan",
                 fontsize=10, pad=28)
    fig.tight_layout()
    failed = sum(bool(r.result.get("failed")) for r in sys_recs)
    name = "probes_per_field.png"
    path = ctx.figure_path(name, f"Probes per field over {fields} fields of the gait cycle: gait6 "
                           f"on the rig, the systematic scan of the whole picture on the rig "
                           f"(it reached the deadline in {failed} of {fields} fields), and the "
                           f"probes the systematic scan would need to find all six markers; "
                           f"log scale, the dashed line is the field's budget. The systematic "
                           f"scan on the rig runs just under the budget line: it probes until "
                           f"the deadline, less the time of the centres it found.")
    _save(fig, path)
