"""Tests of the tracked centres written by ``fir-rig run --centres`` and read back by import."""

import csv
import math

import numpy as np
import pytest

from fir.cli.main import main
from fir.export import MARKER_REASONS, CentresTable, Picture, marker_reason, write_centres
from fir.program import FirProgram
from vme_sim.rig import FieldRecord, Rig
from vme_sim.scene import load_trace
from vme_sim.scene.trace import TraceScene

# How far a centre may move on the way out and back, in field lines or pixels: text formats
# write a nanometre (a pixel is about 3.6 mm here), C3D 32-bit floats (about 3e-5 mm at 0.4 m).
PRECISION_PX = {"csv": 1e-5, "trc": 1e-5, "c3d": 1e-4}
N_FIELDS = 40


@pytest.fixture(scope="module")
def hidden_heel_trace(tmp_path_factory):
    """A 0.8 s gait trace whose heel is hidden from 0.2 s to 0.4 s (a gap of about 10 fields)."""
    path = tmp_path_factory.mktemp("trace") / "t.npz"
    assert main(["gait", "--seconds", "0.8", "--seed", "1", "--hide", "heel:0.2-0.4",
                 "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def expected(hidden_heel_trace):
    """What gait6 finds in every field of that trace, run from Python: (F, 6, 2), NaN = none."""
    program = FirProgram("gait6")
    rig = Rig(TraceScene(hidden_heel_trace))
    out = []
    for rec in rig.run(program, N_FIELDS):
        cs = rec.result["centres"]
        out.append([cs[m] if cs[m] is not None else [math.nan, math.nan]
                    for m in program.plan.markers])
    return np.array(out, dtype=float)


@pytest.mark.parametrize("kind", ["csv", "trc", "c3d"])
def test_centres_round_trip(kind, hidden_heel_trace, expected, tmp_path, fir_cli):
    """Each format imports back to the same centres within its precision, and gaps stay gaps."""
    if kind == "c3d":
        pytest.importorskip("c3d")
    out = tmp_path / f"c.{kind}"
    back = tmp_path / "back.npz"
    rc, _, err = fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6",
                          "--seconds", str(N_FIELDS / 50), "--centres", str(out)])
    assert rc == 0, err
    rc, text, err = fir_cli(["import", str(out), "--out", str(back), "--gaps", "flag"])
    assert rc == 0, err
    assert "placed in the file's picture" in text
    got = load_trace(back).field_centres
    assert got.shape == expected.shape
    gaps = np.isnan(expected[..., 0])
    assert gaps.sum() >= 5                       # the hidden heel: the test has gaps to keep
    np.testing.assert_array_equal(np.isnan(got[..., 0]), gaps)
    assert np.nanmax(np.abs(got - expected)) < PRECISION_PX[kind]


def test_import_fill_closes_only_short_gaps(hidden_heel_trace, tmp_path, fir_cli):
    """Importing with the default --gaps fill interpolates a gap of at most --max-gap frames."""
    out = tmp_path / "c.trc"
    assert fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6", "--seconds",
                    str(N_FIELDS / 50), "--centres", str(out)])[0] == 0
    for max_gap, closed in ((0, False), (30, True)):
        back = tmp_path / f"back{max_gap}.npz"
        assert fir_cli(["import", str(out), "--out", str(back), "--max-gap",
                        str(max_gap)])[0] == 0
        heel = load_trace(back).field_centres[:, 4, 0]
        assert bool(np.isfinite(heel).all()) is closed


def test_csv_gives_units_found_and_reason(hidden_heel_trace, expected, tmp_path, fir_cli):
    """CSV rows: the field's time, field-line/pixel and metre centres, found and the reason."""
    out = tmp_path / "c.csv"
    assert fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6", "--seconds",
                    str(N_FIELDS / 50), "--centres", str(out)])[0] == 0
    text = out.read_text()
    meta = dict(line[2:].split(": ", 1) for line in text.splitlines() if line.startswith("# "))
    height = float(meta["picture_height_m"])
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    assert [r["time"] for r in rows[:3]] == ["0.000000000", "0.020000000", "0.040000000"]
    assert [int(r["field"]) for r in rows] == list(range(N_FIELDS))
    for i, r in enumerate(rows):
        heel_gap = np.isnan(expected[i, 4, 0])
        assert r["heel_found"] == ("0" if heel_gap else "1")
        assert r["heel_reason"] == ("marker hidden" if heel_gap else "")
        if heel_gap:
            assert r["heel_x"] == r["heel_y"] == r["heel_row"] == ""
        else:
            assert float(r["heel_row"]) == pytest.approx(expected[i, 4, 0], abs=1e-6)
            # up in metres: (255.5 - frame line) / (512 lines a picture height)
            line = 2 * float(r["heel_row"]) + int(r["parity"])
            assert float(r["heel_y"]) == pytest.approx((255.5 - line) * height / 512, abs=2e-9)
            assert float(r["heel_x"]) == pytest.approx(
                (float(r["heel_col"]) - 191.5) * height / 288, abs=2e-9)


def test_trc_keeps_to_what_opensim_reads(hidden_heel_trace, expected, tmp_path, fir_cli):
    """TRC: OpenSim's eight header keys exactly, its label lines, 2 + 3 cells a marker in every row."""
    out = tmp_path / "c.trc"
    assert fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6", "--seconds",
                    str(N_FIELDS / 50), "--centres", str(out)])[0] == 0
    lines = out.read_text().split("\n")
    first = lines[0].split("\t")
    assert first[:4] == ["PathFileType", "4", "(X/Y/Z)", "c.trc"]
    assert [t.split("=")[0] for t in first[4:]] == ["PictureHeight", "MarkerDiameter"]
    assert lines[1].split("\t") == ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                                    "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"]
    assert lines[2].split("\t") == ["50", "50", str(N_FIELDS), "6", "mm", "50", "1",
                                    str(N_FIELDS)]
    names = [c for c in lines[3].split("\t") if c]
    assert names == ["Frame#", "Time", *FirProgram("gait6").plan.markers]
    assert [c for c in lines[4].split("\t") if c] == [f"{a}{k}" for k in range(1, 7)
                                                      for a in "XYZ"]
    rows = [line.split("\t") for line in lines[5:] if line]
    assert len(rows) == N_FIELDS and all(len(r) == 2 + 3 * 6 for r in rows)
    heel = np.array([r[2 + 3 * 4] == "" for r in rows])
    np.testing.assert_array_equal(heel, np.isnan(expected[:, 4, 0]))


def test_trc_reasons_beside_it(hidden_heel_trace, tmp_path, fir_cli):
    """TRC's reasons go into NAME.trc.reasons.csv, row for row the CSV's, and import ignores it."""
    trc, csv_out = tmp_path / "c.trc", tmp_path / "c.csv"
    for out in (trc, csv_out):
        assert fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6", "--seconds",
                        str(N_FIELDS / 50), "--centres", str(out)])[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv", "c.trc", "c.trc.reasons.csv"]
    markers = FirProgram("gait6").plan.markers
    reasons = list(csv.DictReader(trc.with_name("c.trc.reasons.csv").open()))
    rows = list(csv.DictReader(line for line in csv_out.read_text().splitlines()
                               if not line.startswith("#")))
    trc_rows = [line.split("\t") for line in trc.read_text().split("\n")[5:] if line]
    assert len(reasons) == len(rows) == len(trc_rows) == N_FIELDS
    for r, c, t in zip(reasons, rows, trc_rows):
        assert [r["Frame#"], r["Time"]] == t[:2] and r["field"] == c["field"]
        assert [r[m] for m in markers] == [c[f"{m}_reason"] for m in markers]
    assert sum(r["heel"] == "marker hidden" for r in reasons) >= 5
    back = tmp_path / "back.npz"
    rc, _, err = fir_cli(["import", str(trc), "--out", str(back), "--gaps", "flag"])
    assert rc == 0, err


def test_trc_and_its_reasons_are_written_together(hidden_heel_trace, tmp_path, fir_cli,
                                                  monkeypatch):
    """A failure while writing the reasons leaves neither file (nor a temporary one)."""
    import fir.export as export

    def failing(table):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "_reasons_text", failing)
    rc, _, err = fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6",
                          "--seconds", "0.2", "--centres", str(tmp_path / "c.trc")])
    assert rc == 2 and "No space left" in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_c3d_reasons_and_residuals(hidden_heel_trace, expected, tmp_path, fir_cli):
    """C3D: a gap has residual -1 and FIR:REASONS holds each marker's reason by its code."""
    c3d = pytest.importorskip("c3d")
    out = tmp_path / "c.c3d"
    assert fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6", "--seconds",
                    str(N_FIELDS / 50), "--centres", str(out)])[0] == 0
    with open(out, "rb") as fh, pytest.warns(UserWarning):
        reader = c3d.Reader(fh)
        codes = reader.get("FIR:REASONS").int16_array
        names = [s.strip() for s in reader.get("FIR:REASON_NAMES").string_array]
        residual = np.array([p[:, 3] for _, p, _ in reader.read_frames()])
    assert names == list(MARKER_REASONS)
    assert codes.shape == (N_FIELDS, 6)
    gaps = np.isnan(expected[..., 0])
    np.testing.assert_array_equal(residual < 0, gaps)
    np.testing.assert_array_equal(codes == names.index("marker hidden"), gaps)


class _Rec:
    """A field record's attributes that the reasons read."""

    def __init__(self, centres, truth, failed=None, skipped=False, error=None, field=0):
        self.result = {"centres": centres, "failed": failed}
        self.truth = truth
        self.skipped = skipped
        self.error = error
        self.field = field
        self.start_ns = 20_000_000 * field
        self.parity = field % 2


def test_marker_reasons_in_order():
    """Skipped, the field's failure, hidden, missed, wrong, found right: first that holds."""
    truth = {"a": [10.0, 10.0], "b": [50.0, 50.0], "h": None}
    assert marker_reason("a", _Rec({"a": None}, truth, skipped=True)) == "skipped"
    assert marker_reason("a", _Rec({"a": None}, truth, failed="deadline")) == "deadline"
    assert marker_reason("a", _Rec({"a": None}, truth, error="bus error: bus timeout at 3")) \
        == "bus timeout"
    assert marker_reason("h", _Rec({"h": None}, truth)) == "marker hidden"
    assert marker_reason("a", _Rec({"a": None}, truth)) == "marker missed"
    assert marker_reason("a", _Rec({"a": [49.0, 50.0]}, truth)) == "marker wrong"
    # found right in a field that ran out of time after it: found, no reason
    assert marker_reason("a", _Rec({"a": [10.5, 10.0]}, truth, failed="deadline")) == ""


def test_skipped_field_is_a_gap(tmp_path):
    """A skipped field is written as a gap even if its result held centres."""
    t = CentresTable(["a"])
    t.add(_Rec({"a": [10.0, 20.0]}, {"a": [10.0, 20.0]}, field=0))
    t.add(_Rec({"a": [10.0, 20.0]}, {"a": [10.0, 20.0]}, skipped=True, field=1))
    assert np.isnan(t.centres[1]).all() and t.reasons == [[""], ["skipped"]]
    pic = Picture(1.0, 512.0, 288.0, 255.5, 191.5)
    text = write_centres(t, tmp_path / "c.trc", pic).read_text().splitlines()
    assert text[-1].split("\t")[2:] == ["", "", ""]


def test_table_refuses_bad_input():
    """No markers, repeated markers, fields out of time order: ValueError naming the problem."""
    with pytest.raises(ValueError, match="markers"):
        CentresTable([])
    with pytest.raises(ValueError, match="distinct"):
        CentresTable(["a", "a"])
    t = CentresTable(["a"])
    t.add(_Rec({"a": None}, {}, field=3))
    with pytest.raises(ValueError, match="time order"):
        t.add(_Rec({"a": None}, {}, field=2))
    with pytest.raises(ValueError, match="height_m"):
        Picture(0.0, 512.0, 288.0, 255.5, 191.5)


def test_centres_never_overwrite_the_trace(hidden_heel_trace, fir_cli):
    """--centres naming the trace itself is refused before anything is run or written."""
    before = hidden_heel_trace.read_bytes()
    rc, _, err = fir_cli(["run", "--trace", str(hidden_heel_trace), "--plan", "gait6",
                          "--centres", str(hidden_heel_trace)])
    assert rc == 2 and "--centres" in err and err.count("\n") == 1
    assert hidden_heel_trace.read_bytes() == before


@pytest.mark.parametrize("argv, needle", [
    (["--plan", "gait6", "--seconds", "0.1", "--centres", "{d}/c.txt"], "unknown centres format"),
    (["--seconds", "0.1", "--centres", "{d}/c.csv"], "needs --plan"),
    (["--plan", "gait6", "--seconds", "0.02", "--centres", "{d}/c.csv"], "at least 2 fields"),
    (["--plan", "gait6", "--seconds", "0.1", "--centres", "{d}/no/c.csv"], "does not exist"),
])
def test_bad_centres_option(argv, needle, tmp_path, fir_cli):
    """A bad --centres: one line on stderr, exit 2, nothing written."""
    argv = [a.format(d=tmp_path) for a in argv]
    rc, _, err = fir_cli(["run", *argv])
    assert rc == 2 and needle in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_field_record_is_what_the_table_reads():
    """The table reads a real FieldRecord (the attributes it needs exist there)."""
    rec = FieldRecord(field=0, parity=0, memory=0, start_ns=0, analysis_start_ns=0,
                      analysis_end_ns=0, deadline_ns=0, time_used_ns=0, probes=0, reads=0,
                      centres=0, truth={"a": None}, result={"centres": {"a": None}})
    t = CentresTable(["a"])
    t.add(rec)
    assert t.reasons == [["marker hidden"]]
