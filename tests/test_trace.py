"""Tests of the trace format and of playing a trace back (vme_sim.scene.trace)."""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from vme_sim.scene import GaitParams, GaitScene
from vme_sim.scene.disturb import DisturbedScene, Hide, Tilt, scene_from_params
from vme_sim.scene.trace import (TRACE_VERSION, Trace, TraceError, TraceScene, load_trace,
                                 record_trace, save_trace)
from vme_sim.video import FIELD_NS

from conftest import ACROSS_MACHINES_ATOL_PX

MS = 1_000_000
FIELDS = ("t_ns", "field_t_ns", "field_row", "field_col", "field_centres")
BLOB = ("row", "col", "diameter", "tilt_deg", "tilt_axis_deg", "brightness", "visible")


def _scene():
    return DisturbedScene(GaitScene(GaitParams(drift_m=0.02), seed=5), reflections=2, light=True,
                          hide=[Hide("heel", 0.2, 0.3)], tilt=[Tilt("shank", 30, 45)],
                          noise_sigma=0.03, seed=2)


@pytest.fixture
def trace_file(tmp_path):
    tr = record_trace(_scene(), 40, fine_rate_hz=500)
    return save_trace(tr, tmp_path / "t.npz"), tr


def _same(a: Trace, b: Trace):
    assert a.header == b.header
    for k in FIELDS:
        assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), k
    for blobs in ("markers", "extras"):
        for k in BLOB:
            assert np.array_equal(getattr(getattr(a, blobs), k), getattr(getattr(b, blobs), k)), k
        assert getattr(a, blobs).names == getattr(b, blobs).names


def test_round_trip_exact(trace_file):
    """Saving and loading gives back every array and the header exactly."""
    path, tr = trace_file
    _same(tr, load_trace(path))


def test_layout(trace_file):
    """Field k is at k*20 ms; fine samples start a frame before field 0; names and seed stored."""
    path, tr = trace_file
    assert np.array_equal(tr.field_t_ns, np.arange(40) * FIELD_NS)
    assert tr.t_ns[0] == -40 * MS and tr.t_ns[-1] == 40 * FIELD_NS
    assert tr.header["version"] == TRACE_VERSION
    assert tr.header["marker_names"][0] == "trochanter"
    assert tr.header["extra_names"] == ["reflection0", "reflection1", "light0"]
    assert tr.header["camera"]["noise_sigma"] == 0.03
    assert tr.header["scene"]["base"]["seed"] == 5
    assert tr.field_centres.shape == (40, 6, 2)
    with np.load(path, allow_pickle=False) as z:
        assert z["header"].dtype == np.uint8


def test_field_centres_in_field_coordinates(trace_file):
    """Field centre row = (frame row - parity)/2; NaN while a marker is hidden."""
    _, tr = trace_file
    k = np.arange(40)
    want = (tr.field_row - (k % 2)[:, None]) / 2
    vis = tr.field_visible()
    assert np.allclose(tr.field_centres[..., 0][vis], want[vis])
    assert np.array_equal(tr.field_centres[..., 1][vis], tr.field_col[vis])
    hidden = (k * 20 >= 200) & (k * 20 < 300)
    assert not vis[hidden, 4].any() and vis[~hidden, 4].all()


def test_trace_scene_equals_scene_at_stored_instants(trace_file):
    """TraceScene gives exactly the generating scene's markers and extras at stored instants."""
    path, tr = trace_file
    s, ts = _scene(), TraceScene(path)
    for fn in ("markers", "extras"):
        a, b = getattr(s, fn)(tr.t_ns), getattr(ts, fn)(tr.t_ns)
        for k in BLOB:
            assert np.array_equal(getattr(a, k), getattr(b, k)), (fn, k)
    f = ts.markers(tr.field_t_ns)
    assert np.array_equal(f.row, tr.field_row) and np.array_equal(f.col, tr.field_col)


def test_trace_scene_interpolates_between_samples(trace_file):
    """Between 500 Hz samples the playback is within 0.02 line of the scene; ends are held."""
    path, _ = trace_file
    s, ts = _scene(), TraceScene(path)
    t = np.arange(0, 800 * MS, 333_333, dtype=np.int64)
    assert np.max(np.abs(ts.markers(t).row - s.markers(t).row)) < 0.02
    first = ts.markers(np.array([-10_000 * MS, ts.t_range_ns[0]], dtype=np.int64))
    assert np.array_equal(first.row[0], first.row[1])
    assert ts.noise_sigma == 0.03 and ts.marker_names == s.marker_names


def test_a_few_instants_are_played_as_many(trace_file, monkeypatch):
    """A camera's few instants (the short path, worked out in Python) give exactly what the
    array path gives for them: stored instants, instants between samples, before the first
    and after the last, markers hidden and extras."""
    from hypothesis import given, settings, strategies as st

    import vme_sim.scene.trace as trace_mod

    path, tr = trace_file
    ts = TraceScene(path)
    lo, hi = int(tr.t_ns[0]), int(tr.t_ns[-1])
    stored = st.sampled_from(tr.t_ns.tolist())
    anywhere = st.integers(lo - 50 * MS, hi + 50 * MS)
    # the stored instants where a marker is hidden or shown, and the ones just before them
    vis = np.asarray(tr.markers.visible)
    turns = np.flatnonzero((vis[1:] != vis[:-1]).any(axis=1))
    assert turns.size                                   # the scene hides the heel a while
    turning = st.sampled_from(np.concatenate([tr.t_ns[turns], tr.t_ns[turns + 1]]).tolist())
    instants = st.lists(st.one_of(stored, anywhere, turning, st.just(lo), st.just(hi)),
                        min_size=1, max_size=trace_mod._FEW)

    @settings(max_examples=150, deadline=None)
    @given(t=instants)
    def check(t):
        t = np.array(t, np.int64)
        few = {fn: getattr(ts, fn)(t) for fn in ("markers", "extras")}
        with monkeypatch.context() as m:
            m.setattr(trace_mod, "_FEW", 0)               # every call through the array path
            many = {fn: getattr(ts, fn)(t) for fn in ("markers", "extras")}
        for fn in few:
            for k in BLOB:
                a, b = getattr(few[fn], k), getattr(many[fn], k)
                assert a.dtype == b.dtype and np.array_equal(a, b), (fn, k)

    check()


def _rewrite(src, dst, **changes):
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            del arrays[k]
        else:
            arrays[k] = v
    np.savez(dst, **arrays)
    return dst


def _header(h: dict) -> np.ndarray:
    return np.frombuffer(json.dumps(h).encode(), dtype=np.uint8)


@pytest.mark.parametrize("change,match", [
    (dict(m_row=None), "'m_row' is missing"),
    (dict(t_ns=np.arange(3.0)), "'t_ns' must be int64"),
    (dict(m_col=np.zeros((3, 6))), "'m_col' has shape"),
    (dict(header=np.frombuffer(b"{not json", dtype=np.uint8)), "not UTF-8 JSON"),
    (dict(field_t_ns=np.arange(40, dtype=np.int64)), "k \\* 20000000"),
])
def test_corrupt_trace_refused(trace_file, tmp_path, change, match):
    """A missing key, wrong dtype or shape, bad header or field times is refused, naming the file."""
    path, _ = trace_file
    bad = _rewrite(path, tmp_path / "bad.npz", **change)
    with pytest.raises(TraceError, match=match) as e:
        load_trace(bad)
    assert "bad.npz" in str(e.value)


def test_wrong_version_and_format_refused(trace_file, tmp_path):
    """An unknown version or format in the header is refused."""
    path, tr = trace_file
    h = dict(tr.header, version=99)
    with pytest.raises(TraceError, match="version 99"):
        load_trace(_rewrite(path, tmp_path / "v.npz", header=_header(h)))
    h = dict(tr.header, format="other")
    with pytest.raises(TraceError, match="format"):
        load_trace(_rewrite(path, tmp_path / "f.npz", header=_header(h)))


def test_truncated_and_foreign_files_refused(trace_file, tmp_path):
    """A truncated archive, a text file and a missing file give a TraceError naming them."""
    path, _ = trace_file
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[:2000])
    txt = tmp_path / "x.npz"
    txt.write_text("hello")
    for p in (cut, txt, tmp_path / "none.npz"):
        with pytest.raises(TraceError, match=p.name):
            load_trace(p)


def test_pickled_arrays_refused(trace_file, tmp_path):
    """An object array (which would need pickle) is refused, not unpickled."""
    path, _ = trace_file
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["m_row"] = np.array([object()] * 3, dtype=object)
    bad = tmp_path / "pk.npz"
    np.savez(bad, **arrays)
    with pytest.raises(TraceError, match="pk.npz"):
        load_trace(bad)


def test_save_is_atomic(tmp_path, trace_file):
    """A failed save leaves no file behind."""
    _, tr = trace_file
    with pytest.raises(TypeError):
        save_trace("not a trace", tmp_path / "o.npz")
    assert not (tmp_path / "o.npz").exists()
    with pytest.raises(ValueError, match="does not exist"):
        save_trace(tr, tmp_path / "nodir" / "o.npz")
    assert zipfile.is_zipfile(save_trace(tr, tmp_path / "o.npz"))


def test_record_bad_arguments():
    """Bad field counts and fine rates are refused, naming the parameter."""
    s = GaitScene()
    with pytest.raises(ValueError, match="n_fields"):
        record_trace(s, 0)
    with pytest.raises(ValueError, match="fine_rate_hz"):
        record_trace(s, 5, fine_rate_hz=300)
    with pytest.raises(TypeError, match="scene"):
        record_trace("gait", 5)


COMMITTED = Path(__file__).resolve().parents[1] / "traces"


def test_rerun_is_bit_identical():
    """Recording the same scene twice on one machine gives the same arrays bit for bit."""
    _same(record_trace(_scene(), 12, fine_rate_hz=500), record_trace(_scene(), 12, fine_rate_hz=500))


@pytest.mark.committed_data
@pytest.mark.parametrize("name", ["gait_seed0.npz", "gait_disturbed_seed1.npz"])
def test_committed_traces_match_their_scene(name):
    """Each committed trace loads, is small, and equals its scene within the cross-machine bound."""
    path = COMMITTED / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    assert path.stat().st_size < 300_000
    tr = load_trace(path)
    scene = scene_from_params(tr.header["scene"])
    for fn in ("markers", "extras"):
        got = getattr(TraceScene(tr), fn)(tr.t_ns)
        want = getattr(scene, fn)(tr.t_ns)
        assert got.names == want.names
        for k in ("row", "col"):
            # positions come from numpy's sin/cos, whose last bits depend on the CPU's SIMD path
            assert np.allclose(getattr(got, k), getattr(want, k), rtol=0,
                               atol=ACROSS_MACHINES_ATOL_PX, equal_nan=True), (fn, k)
        for k in ("diameter", "tilt_deg", "tilt_axis_deg", "brightness", "visible"):
            # set by the scene's parameters, not by a transcendental function: exact everywhere
            assert np.array_equal(getattr(got, k), getattr(want, k)), (fn, k)
