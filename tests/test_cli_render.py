"""Tests of ``fir-rig render``, the recording port and the field drawing."""

from pathlib import Path

import numpy as np
import pytest

import fir.cli.render as render_cli
from fir.cli.main import main
from fir.port import ArrayPort, OffPicture
from fir.program import FirProgram
from fir.render import CHORD_COLOUR, RecordingPort, draw_field, probe_groups
from vme_sim.rig import Rig
from vme_sim.scene.trace import TraceScene

REPO = Path(__file__).resolve().parents[1]
TRACE = REPO / "traces" / "gait_seed0.npz"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def scene():
    """The committed undisturbed gait trace, played back."""
    return TraceScene(TRACE)


def _run(scene, strategy, fields, wrap):
    program = FirProgram("gait6", strategy, points_per_field=40 if strategy == "tracking" else None)
    kept = {}

    def prog(port, info):
        if not wrap:
            return program(port, info)
        rp = RecordingPort(port)
        kept[info.index] = rp
        return program(rp, info)

    events = []
    recs = [r.to_json() for r in Rig(scene).run(prog, fields, events=events)]
    return recs, events, kept, program


@pytest.mark.committed_data
@pytest.mark.parametrize("strategy", ["plan", "systematic", "tracking"])
def test_recording_changes_nothing(scene, strategy):
    """With the recording port the records (results, counts, times) and every charge are identical."""
    plain, ev_plain, _, _ = _run(scene, strategy, 30, wrap=False)
    recorded, ev_rec, kept, _ = _run(scene, strategy, 30, wrap=True)
    assert recorded == plain
    assert ev_rec == ev_plain
    # and the recording holds exactly the probes the host charged, deadlines included
    for rec in recorded:
        assert len(kept[rec["field"]].probe_points()) == rec["probes"]
    if strategy == "systematic":   # a whole-picture scan cannot fit: the deadline cuts it
        assert all(r["result"]["failed"] == "deadline" for r in recorded)


@pytest.mark.committed_data
def test_recorded_probes_are_the_stored_pixels(scene):
    """Every scan stops at a white stored pixel and reads only black ones before it."""
    rig = Rig(scene)
    recs, _, kept, program = _run(scene, "plan", 12, wrap=True)
    hits = 0
    for rec in recs:
        img = rig.render(rec["field"])
        for s in kept[rec["field"]].scans:
            vals = img[s.rows, s.cols] != 0
            assert not vals[:-1].any()
            assert bool(vals[-1]) == s.hit if len(vals) else not s.hit
            hits += s.hit
    assert hits > 12 * 4


@pytest.mark.committed_data
def test_probe_groups_follow_the_matrices(scene):
    """Probes are cut into the plan's matrices with the program's per-marker counts."""
    recs, _, kept, program = _run(scene, "plan", 10, wrap=True)
    for rec in recs:
        g = probe_groups(kept[rec["field"]].probe_points(), program.plan, rec["result"])
        assert "other" not in g
        assert sum(len(v) for v in g.values()) == rec["probes"]
        m = rec["result"]["markers"]
        for name in ("trochanter", "thigh", "shank", "malleolus"):
            assert len(g.get(name, ())) == m[name]["probes"]
        assert len(g.get("foot", ())) == m["heel"]["probes"] + m["metatarsal"]["probes"]
    assert list(probe_groups(np.zeros((3, 2)), None, None)) == ["probes"]


def test_recording_port_on_an_array():
    """On an ArrayPort: a scan cut by a read outside is recorded up to the fault; runs and reads too."""
    img = np.zeros((20, 20), np.uint8)
    img[10, 10:13] = 255
    p = RecordingPort(ArrayPort(img))
    assert p.scan([1, 10], [1, 10]) == 1
    with pytest.raises(OffPicture):
        p.scan([2, 3, 25, 4], [2, 3, 3, 4])
    assert p.probe_points().tolist() == [[1, 1], [10, 10], [2, 2], [3, 3]]
    assert p.hit_points().tolist() == [[10, 10]]
    assert p.run(10, 10, 0, 1, 5) == 2 and p.counts["pixel"] == 3
    assert p.chord_pixels().tolist() == [[10, 11], [10, 12], [10, 13]]
    p.read([10, 0], [10, 0], op="cog_pixel")
    assert p.point_reads[0][0] == "cog_pixel" and p.reads == 4 + 3 + 2
    assert p.shape == (20, 20)
    with pytest.raises(TypeError, match="PixelPort"):
        RecordingPort(object())


def test_draw_field_geometry_and_misses():
    """The axes are in field lines and pixels like a plan's offsets, 4:3 kept; misses reported."""
    from matplotlib.figure import Figure
    fig = Figure()
    ax = fig.add_subplot()
    img = np.zeros((256, 384), np.uint8)
    info = draw_field(ax, img, 1, probes={"a": [[5, 6], [7, 8]], "b": np.zeros((0, 2))},
                      centres={"m0": None, "m1": (100.0, 50.0), "m2": (10.0, 10.0)},
                      truth={"m0": (20.0, 30.0), "m1": (100.5, 50.0), "m2": (40.0, 10.0),
                             "m3": (1.0, 1.0)},
                      title="t", wrong_rows=5.0)
    assert info == {"missed": ["m0"], "wrong": ["m2"], "probes": 2}
    assert ax.get_ylim() == (255.5, -0.5) and ax.get_xlim() == (-0.5, 383.5)
    assert ax.get_aspect() == pytest.approx(1.125)     # a field line is 1.125 pixels tall
    assert ax.get_ylabel().startswith("field line") and ax.get_xlabel() == "pixel"
    line = ax.get_lines()[0]
    assert line.get_ydata().tolist() == [5.0, 7.0] and line.get_xdata().tolist() == [6.0, 8.0]
    with pytest.raises(ValueError, match="parity"):
        draw_field(ax, img, 2)
    with pytest.raises(ValueError, match="shape"):
        draw_field(ax, img, 0, probes=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="chords"):
        draw_field(ax, img, 0, chords=np.zeros((3, 2)))


def test_draw_field_names_every_marker_and_its_centre():
    """Each marker's name is written at it, and the table gives each centre found or 'missed'."""
    from matplotlib.figure import Figure
    ax = Figure().add_subplot()
    draw_field(ax, np.zeros((256, 384), np.uint8), 0,
               centres={"hip": (20.3, 100.0), "knee": None, "toe": (200.0, 300.5)},
               truth={"hip": (20.0, 100.0), "knee": (90.0, 110.0), "toe": (200.0, 300.0)})
    labels = {t.get_text(): t.xy for t in ax.texts if hasattr(t, "xy")}
    assert set(labels) == {"hip", "knee", "toe"}
    assert labels["hip"][1] == 20.3 and labels["knee"][1] == 90.0   # a missed one at its truth
    table = [t.get_text() for t in ax.texts if not hasattr(t, "xy") and t.get_gid() != "key"]
    assert len(table) == 1
    assert [t.get_text() for t in ax.texts if t.get_gid() == "key"] == \
        ["centre found", "true centre", "missed"]
    rows = table[0].splitlines()
    assert rows[1].split() == ["hip", "20.3", "100.0"]
    assert rows[2].split() == ["knee", "missed"] and rows[3].split() == ["toe", "200.0", "300.5"]
    ax = Figure().add_subplot()                   # a centre on another marker is starred
    draw_field(ax, np.zeros((256, 384), np.uint8), 0, centres={"hip": (90.0, 110.0)},
               truth={"hip": (20.0, 100.0)}, wrong_rows=5.0)
    table = [t.get_text() for t in ax.texts
             if not hasattr(t, "xy") and t.get_gid() != "key"][0].splitlines()
    assert table[1].split() == ["hip", "90.0", "110.0", "*"] and table[-1] == "* wrong find"


def test_user_text_is_drawn_plain():
    """A name with TeX in it (marker, matrix, title) is drawn as it is, not parsed as a formula."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    name = r"$\frac{$"
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_field(ax, np.zeros((256, 384), np.uint8), 0, probes={name: [[5, 6]]},
               centres={name: (50.0, 60.0)}, truth={name: (50.0, 60.0)}, title=name)
    fig.canvas.draw()                       # matplotlib's formula parser would raise here
    texts = [t.get_text() for t in ax.texts]
    assert name in texts and f"{name} (1)" in texts and ax.get_title(loc="left") == name


def _frames(tmp_path, fields, extra=()):
    """The RGB frames of a GIF rendered by the command line, and their records."""
    from PIL import Image, ImageSequence
    out = tmp_path / "f.gif"
    assert main(["render", "--trace", str(TRACE), "--plan", "gait6", "--fields", fields,
                 "--out", str(out), *extra]) == 0
    with Image.open(out) as im:
        return [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(im)]


def _near(img, rgb, tol=40):
    return np.abs(img - np.array(rgb)).max(axis=-1) <= tol


def _hex(colour):
    return [int(colour[i:i + 2], 16) for i in (1, 3, 5)]


@pytest.mark.committed_data
def test_gif_frames_show_centres_names_and_probes(tmp_path, scene):
    """Each frame: a red cross at every centre found, its name in the names' colour right of it,
    every matrix's probes in its colour, and a title that changes with the field."""
    import fir.render as fr
    frames = _frames(tmp_path, "40:43")
    program = FirProgram("gait6")
    kept = {}

    def prog(port, info):
        kept[info.index] = RecordingPort(port)
        return program(kept[info.index], info)

    recs = list(Rig(scene).run(prog, 43))[40:]
    canvas = render_cli._Canvas(1.0, (256, 384))           # the frames' geometry
    to_px = canvas.ax.transData.transform
    h = frames[0].shape[0]
    for img, rec in zip(frames, recs):
        centres = {m: c for m, c in rec.result["centres"].items() if c is not None}
        assert len(centres) >= 4
        for name, (r, c) in centres.items():
            x, y = to_px((c, r))
            col, row = int(x), int(h - y)
            cross = _near(img[row - 2:row + 3, col - 2:col + 3], _hex(fr._CENTRE_COLOUR))
            assert cross.sum() >= 5, name
            label = img[row - 8:row + 8, col + 4:col + 12 + 6 * len(name)]
            # the names' pale yellow (and the wrong finds' gold), antialiased: yellow, not white
            named = (label[..., 0] > 100) & (label[..., 1] > 100) & (label[..., 2] < label[..., 0] - 30)
            assert named.sum() >= 4 * len(name), name
        groups = probe_groups(kept[rec.field].probe_points(), program.plan, rec.result)
        cs = np.array(list(centres.values()))
        for j, pts in enumerate(groups.values()):
            # the probes clear of the markers (a hit lies under its marker's cross and name)
            far = np.hypot(*(pts[:, None, :] - cs[None, :, :]).transpose(2, 0, 1)).min(axis=1) > 9
            pts = pts[far]
            if len(pts) < 3:
                continue
            xy = to_px(np.stack([pts[:, 1], pts[:, 0]], axis=1))
            px = img[(h - xy[:, 1]).astype(int), xy[:, 0].astype(int)]
            shown = _near(px, _hex(fr.PROBE_COLOURS[j]), 60).mean()
            assert shown >= 0.6, (rec.field, j, shown)
    x0, y0, dx, dy = render_cli._AX_RECT
    title = (slice(0, h - int((y0 + dy) * h)), slice(int(x0 * frames[0].shape[1]), None))
    for a, b in zip(frames, frames[1:]):
        assert (a[title] != b[title]).any(axis=-1).sum() > 50      # field, time, probes


@pytest.mark.committed_data
def test_fast_frames_are_matplotlibs_drawing(scene):
    """A frame drawn over the blitted background with cached glyphs is, to a few pixels of text,
    the frame matplotlib draws whole: nothing is lost on the way to speed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    program = FirProgram("gait6")
    f = next(render_cli.rendered_fields(Rig(scene), program, 40, 41))
    canvas = render_cli._Canvas(1.0, (256, 384))
    render_cli._draw(canvas.ax, f, program, 200, True)
    fast = np.asarray(canvas.image()).astype(int)
    fig = Figure(figsize=render_cli._FIG_IN, dpi=100)
    ax = fig.add_axes(render_cli._AX_RECT)
    ref_canvas = FigureCanvasAgg(fig)
    render_cli._draw(ax, f, program, 200, True)
    draw_field(ax, np.zeros((256, 384), np.uint8), 0, legend=False, names=False)  # axes' labels
    ax.images[-1].remove()
    ref_canvas.draw()
    ref = np.asarray(ref_canvas.buffer_rgba())[..., :3].astype(int)
    assert fast.shape == ref.shape
    differ = (np.abs(fast - ref).max(axis=-1) > 60).mean()
    assert differ < 0.01


def test_chords_are_visible(tmp_path, scene):
    """--chords changes, inside the field, at least eight screen pixels for every pixel a chord read,
    five of them in the chords' magenta (at --scale 2: a line 2.4 points wide over every chord, over
    the white markers and either side of a centre's cross)."""
    from PIL import Image
    imgs = []
    for extra in ([], ["--chords"]):
        out = tmp_path / f"f{len(imgs)}"
        assert main(["render", "--trace", str(TRACE), "--plan", "gait6", "--fields", "40",
                     "--scale", "2", "--out", str(out), *extra]) == 0
        with Image.open(out / "field_00040.png") as im:
            imgs.append(np.asarray(im.convert("RGB")))
    h, w = imgs[0].shape[:2]
    x0, y0, dx, dy = render_cli._AX_RECT
    inside = (slice(h - int((y0 + dy) * h) + 2, h - int(y0 * h) - 2),
              slice(int(x0 * w) + 2, int((x0 + dx) * w) - 2))
    changed = int((imgs[0][inside] != imgs[1][inside]).any(axis=-1).sum())
    program = FirProgram("gait6")
    kept = {}

    def prog(port, info):
        kept[info.index] = RecordingPort(port)
        return program(kept[info.index], info)

    list(Rig(scene).run(prog, 41))
    read = len(kept[40].chord_pixels())
    magenta = int(_near(imgs[1][inside], _hex(CHORD_COLOUR)).sum())
    assert read > 100 and changed >= 8 * read and magenta >= 5 * read


def test_render_pngs(tmp_path, capsys):
    """One PNG a field, named by field number, written into the folder; a rerun replaces it."""
    out = tmp_path / "frames"
    assert main(["render", "--trace", str(TRACE), "--plan", "gait6", "--fields", "10:13",
                 "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["field_00010.png", "field_00011.png", "field_00012.png"]
    assert all((out / n).read_bytes()[:8] == PNG_MAGIC for n in names)
    from PIL import Image
    with Image.open(out / names[0]) as im:
        assert im.size == (575, 385)
    assert "wrote 3 PNG files" in capsys.readouterr().out
    assert main(["render", "--trace", str(TRACE), "--fields", "7", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["field_00007.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames"]


def test_render_gif(tmp_path, capsys):
    """A GIF holds one frame a field at the asked rate."""
    out = tmp_path / "walk.gif"
    assert main(["render", "--trace", str(TRACE), "--plan", "gait6", "--strategy", "tracking",
                 "--fields", "3:7", "--fps", "25", "--out", str(out)]) == 0
    assert out.read_bytes()[:6] == b"GIF89a"
    from PIL import Image
    with Image.open(out) as im:
        assert im.n_frames == 4 and im.info["duration"] == 40
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.gif"]
    capsys.readouterr()


def _bad(argv, capsys):
    try:
        rc = main(["render", *argv])
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    return rc, err


@pytest.mark.parametrize("argv,match", [
    (["--trace", "nope.npz"], "no such trace file"),
    (["--trace", "CORRUPT"], "not a readable trace"),
    (["--fields", "5:3"], "B must be greater than A"),
    (["--fields", "x"], "whole field numbers"),
    (["--fields", "0:999"], "the trace has 200 fields"),
    (["--fields=-2:3"], "negative"),
    (["--plan", "gait7"], "no such file or built-in plan"),
    (["--strategy", "tracking"], "--strategy needs --plan"),
    (["--plan", "gait6", "--points-per-field", "30"], "applies to --strategy tracking"),
    (["--cost", "probe=x"], "--cost"),
    (["--exposure", "shutter:99"], "shutter time"),
    (["--fps", "60"], "outside its range 0.1..50"),
    (["--scale", "0"], "outside its range 0.25..8"),
    (["--out", "NOFOLDER/x.gif"], "does not exist"),
    (["--out", "NOFOLDER/frames"], "does not exist"),
    (["--out", "OTHER"], "holds other files"),
    (["--out", "x.png"], "give an animated .gif or a folder"),
])
def test_render_bad_input(tmp_path, capsys, argv, match):
    """Bad input: one line on stderr, exit 2, nothing written."""
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip")
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    subs = {"CORRUPT": str(corrupt), "NOFOLDER": str(tmp_path / "no"), "OTHER": str(other),
            "x.png": str(tmp_path / "x.png")}
    argv = [subs.get(a, a.replace("NOFOLDER", str(tmp_path / "no"))) for a in argv]
    if "--trace" not in argv:
        argv = ["--trace", str(TRACE), *argv]
    if "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out.gif")]
    rc, err = _bad(argv, capsys)
    assert rc == 2 and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["corrupt.npz", "other"]
    assert [p.name for p in other.iterdir()] == ["notes.txt"]


def test_render_gif_frame_limit(tmp_path, capsys, monkeypatch):
    """A GIF of more fields than the limit is refused before any work."""
    monkeypatch.setattr(render_cli, "MAX_GIF_FRAMES", 3)
    rc, err = _bad(["--trace", str(TRACE), "--fields", "0:4", "--out", str(tmp_path / "a.gif")],
                   capsys)
    assert rc == 2 and "too many for one GIF (at most 3" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("out", ["a.gif", "frames"])
def test_render_failure_leaves_nothing(tmp_path, capsys, monkeypatch, out):
    """A write failure half-way leaves neither a partial output nor a temporary file."""
    calls = []
    real = render_cli._draw

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*a, **k)

    monkeypatch.setattr(render_cli, "_draw", failing)
    rc, err = _bad(["--trace", str(TRACE), "--fields", "0:3", "--out", str(tmp_path / out)],
                   capsys)
    assert rc == 2 and "No space left on device" in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
