"""Tests of the page of ``fir-rig render --html``: its data (here) and its drawing in a browser."""

import base64
import gzip
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from fir.cli.main import main
from fir.page import STEP_KINDS, TimedRecordingPort, white_runs
from fir.port import ArrayPort
from fir.program import FirProgram
from vme_sim.costs import CostTable
from vme_sim.rig import Rig
from vme_sim.scene.trace import TraceScene
from vme_sim.video import FIELD_NS

TRACE = Path(__file__).resolve().parents[1] / "traces" / "gait_seed0.npz"
N_FIELDS = 3


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """A page of the first three fields of gait6 on the committed gait trace."""
    path = tmp_path_factory.mktemp("page") / "r.html"
    assert main(["render", "--trace", str(TRACE), "--plan", "gait6", "--fields",
                 f"0:{N_FIELDS}", "--html", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def records():
    """The same fields run on the rig without any recording: what the page must show."""
    return list(Rig(TraceScene(TRACE)).run(FirProgram("gait6"), N_FIELDS))


def _data(path):
    text = path.read_text()
    packed = re.search(r'const PACKED = "([A-Za-z0-9+/=]+)";', text).group(1)
    return json.loads(gzip.decompress(base64.b64decode(packed)))


def test_white_runs_give_the_field_back():
    """The run lengths of a field draw exactly its white pixels."""
    rng = np.random.default_rng(0)
    img = (rng.random((20, 30)) < 0.3).astype(np.uint8) * 255
    runs = np.array(white_runs(img)).reshape(-1, 3)
    back = np.zeros_like(img)
    for r, c, n in runs:
        back[r, c:c + n] = 255
    np.testing.assert_array_equal(back, img)


def test_timed_port_changes_nothing_and_times_every_call():
    """Wrapped round a port, results and counts are those of the bare port; every call noted."""
    img = np.zeros((256, 384), np.uint8)
    img[100:111, 200:212] = 255
    bare = ArrayPort(img)
    wrapped = TimedRecordingPort(ArrayPort(img))
    program = FirProgram("gait6")
    assert program(wrapped) == FirProgram("gait6")(bare)
    assert wrapped.counts == bare.counts
    verbs = {v for v, *_ in wrapped.steps}
    assert "scan" in verbs and len(wrapped.steps) >= len(wrapped.scans) + len(wrapped.runs)


def test_page_replays_the_rig(page, records):
    """Each field's probes are the rig's, in order, and its last operation ends at its time used."""
    d = _data(page)
    assert [f["field"] for f in d["fields"]] == list(range(N_FIELDS))
    assert d["markers"] == list(FirProgram("gait6").plan.markers)
    assert d["budget_ns"] == FIELD_NS and d["budget_probes"] == CostTable().budget_probes()
    for f, rec in zip(d["fields"], records):
        ev = np.array(f["ev"]).reshape(-1, 6)
        probe = ev[:, 0] == STEP_KINDS.index("probe")
        assert probe.sum() == rec.probes == f["probes"]
        t = ev[ev[:, 3] >= 0, 3]
        assert np.all(np.diff(t) >= 0)                 # time only moves forward
        assert t[-1] == rec.time_used_ns == f["used_ns"]
        assert {k for k, v in f["centres"].items() if v} == \
            {k for k, v in rec.result["centres"].items() if v}


def test_page_is_small_and_self_contained(page):
    """No address outside the file, and about a kilobyte or two a field."""
    text = page.read_text()
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', text)
    assert "http://" not in text.replace("http://www.w3.org", "") and "https://" not in text
    assert len(text.encode()) < 12_000 + 3_000 * N_FIELDS


@pytest.mark.parametrize("argv, needle", [
    (["--html", "{d}/r.html"], "needs --plan"),
    (["--plan", "gait6", "--html", "{d}/r.png"], "ending in .html"),
    (["--plan", "gait6", "--html", "{d}/r.html", "--out", "{d}/x.gif"], "not both"),
    (["--plan", "gait6", "--html", "{d}/no/r.html"], "does not exist"),
    (["--plan", "gait6", "--html", "{d}/r.html", "--fields", "0:2000"], "the trace has"),
])
def test_bad_html_option(argv, needle, tmp_path, fir_cli):
    """A bad --html: one line on stderr, exit 2, nothing written."""
    argv = [a.format(d=tmp_path) for a in argv]
    rc, _, err = fir_cli(["render", "--trace", str(TRACE), *argv])
    assert rc == 2 and needle in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


# -- in a real browser -------------------------------------------------------------------------

def _browser_path():
    for p in (os.environ.get("FIR_CHROMIUM"), shutil.which("chromium"),
              shutil.which("chromium-browser"), shutil.which("google-chrome")):
        if p:
            return p
    return None


@pytest.fixture(scope="module")
def browser():
    """Chromium driven by playwright; skipped, saying what is missing, where there is none."""
    sync = pytest.importorskip("playwright.sync_api",
                               reason="playwright is not installed (pip install '.[browser]')")
    exe = _browser_path()
    if exe is None:
        pytest.skip("no Chromium on this machine (Debian: apt-get install chromium)")
    with sync.sync_playwright() as p:
        try:
            b = p.chromium.launch(executable_path=exe)
        except Exception as exc:          # a browser that cannot start here is no browser
            pytest.skip(f"Chromium at {exe} does not start: {str(exc).splitlines()[0]}")
        yield b
        b.close()


def _red_pixels(pg):
    """Canvas pixels in the red of a centre's cross."""
    return pg.evaluate("""() => { const c = document.getElementById('field');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i] > 230 && d[i+1] < 50 && d[i+2] < 50) n++;
        return n; }""")


def test_page_in_a_browser(browser, page, records, tmp_path):
    """Step to a probe, to a field's end and to the next field; what is shown is the rig's."""
    pg = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(page.as_uri())
    pg.wait_for_selector("body[data-ready='1']", timeout=15_000)
    rec = records[0]
    costs = CostTable()
    assert pg.inner_text("#probe-counter") == f"probe 0 of {rec.probes}"
    assert pg.inner_text("#clock-text") == "0.00 of 20 ms"
    assert _red_pixels(pg) == 0                             # no centre found yet
    for name in FirProgram("gait6").plan.markers:
        assert name in pg.inner_text("#marker-list")
    pg.click("#next-probe")
    assert pg.inner_text("#probe-counter") == f"probe 1 of {rec.probes}"
    assert pg.inner_text("#clock-text") == f"{costs.probe_ns / 1e6:.2f} of 20 ms"
    pg.fill("#step-slider", "100000")                       # scrub to the field's end
    assert pg.inner_text("#probe-counter") == f"probe {rec.probes} of {rec.probes}"
    assert pg.inner_text("#clock-text") == f"{rec.time_used_ns / 1e6:.2f} of 20 ms"
    assert f"{rec.probes} of {costs.budget_probes()} probes used" in pg.inner_text("#budget")
    found = [m for m, c in rec.result["centres"].items() if c]
    for name in found:
        assert f"{name}: found" in pg.inner_text("#marker-list")
    assert _red_pixels(pg) > 20 * len(found)                # a cross at each centre
    width = pg.evaluate("document.getElementById('clock-bar').style.width")
    assert float(width.rstrip("%")) == pytest.approx(100 * rec.time_used_ns / FIELD_NS, abs=1e-6)
    pg.screenshot(path=str(tmp_path / "field0_end.png"))
    pg.click("#next-field")
    assert pg.inner_text("#field-counter").startswith("field 1 ")
    assert pg.inner_text("#probe-counter") == f"probe 0 of {records[1].probes}"
    pg.click("#play")
    pg.wait_for_function("document.getElementById('step-slider').value > 3", timeout=10_000)
    pg.click("#play")                                       # pause
    held = pg.evaluate("document.getElementById('step-slider').value")
    pg.wait_for_timeout(400)
    assert pg.evaluate("document.getElementById('step-slider').value") == held
    assert errors == []
    pg.close()


@pytest.fixture(scope="module")
def bare_page(tmp_path_factory):
    """``fir-rig render --html r.html`` exactly as typed, in an empty folder: no trace, no plan."""
    folder = tmp_path_factory.mktemp("bare")
    here = os.getcwd()
    os.chdir(folder)
    try:
        assert main(["render", "--html", "r.html"]) == 0
    finally:
        os.chdir(here)
    assert sorted(p.name for p in folder.iterdir()) == ["r.html"]
    return folder / "r.html"


def test_bare_page_is_gait6_on_the_synthetic_scene(bare_page):
    """Without --trace the page holds the first 2 s of the synthetic gait scene under gait6."""
    from fir.cli.render import DEFAULT_SECONDS
    from vme_sim.scene.gait import GaitScene
    d = _data(bare_page)
    n = round(DEFAULT_SECONDS * 50)
    assert [f["field"] for f in d["fields"]] == list(range(n))
    assert d["markers"] == list(FirProgram("gait6").plan.markers)
    recs = list(Rig(GaitScene(seed=0)).run(FirProgram("gait6"), 3))
    for f, rec in zip(d["fields"], recs):
        assert f["probes"] == rec.probes and f["used_ns"] == rec.time_used_ns
    assert "synthetic gait scene (seed 0)" in bare_page.read_text()


def test_bare_page_in_a_browser(browser, bare_page, tmp_path):
    """The bare page opens, names the markers and, stepped to field 0's end, draws its centres."""
    from vme_sim.scene.gait import GaitScene
    rec = next(iter(Rig(GaitScene(seed=0)).run(FirProgram("gait6"), 1)))
    pg = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(bare_page.as_uri())
    pg.wait_for_selector("body[data-ready='1']", timeout=15_000)
    assert pg.inner_text("#probe-counter") == f"probe 0 of {rec.probes}"
    assert _red_pixels(pg) == 0
    pg.fill("#step-slider", "100000")
    assert pg.inner_text("#probe-counter") == f"probe {rec.probes} of {rec.probes}"
    assert pg.inner_text("#clock-text") == f"{rec.time_used_ns / 1e6:.2f} of 20 ms"
    found = [m for m, c in rec.result["centres"].items() if c]
    assert len(found) == 6
    for name in found:
        assert f"{name}: found" in pg.inner_text("#marker-list")
    assert _red_pixels(pg) > 20 * len(found)
    shots = Path(os.environ.get("FIR_SCREENSHOTS") or tmp_path)
    pg.screenshot(path=str(shots / "bare_field0_end.png"))
    assert (shots / "bare_field0_end.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert errors == []
    pg.close()
