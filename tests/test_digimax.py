"""The Digimax-7: 8-bit conversion and the programmable lookup table."""

import numpy as np
import pytest

from vme_sim.camera import AnalogField
from vme_sim.digimax import Digimax, adc, check_lut, load_lut, threshold_lut


def test_adc_rounds_and_clips():
    """0..1 maps to 0..255, rounded half up, clipped outside."""
    assert adc(np.array([0.0, 1.0, 0.5, -0.3, 3.0, 127.5 / 255, 127.49 / 255])).tolist() == \
        [0, 255, 128, 0, 255, 128, 127]
    assert int(adc(0.1)) == 26


def test_default_lut_is_the_paper_threshold():
    """Default: grey levels >= 128 become white (255), the rest black (0)."""
    d = Digimax()
    assert d.threshold == 128
    assert d.lut[:128].tolist() == [0] * 128
    assert d.lut[128:].tolist() == [255] * 128
    assert d.convert(np.array([0.49, 0.5, 1.0])).tolist() == [0, 255, 255]


def test_threshold_lut_edges():
    """threshold 0 is all white, 256 all black, 200 splits at 200."""
    assert threshold_lut(0).tolist() == [255] * 256
    assert threshold_lut(256).tolist() == [0] * 256
    t = threshold_lut(200)
    assert (t[199], t[200]) == (0, 255)
    with pytest.raises(ValueError, match="threshold"):
        threshold_lut(300)


def test_custom_lut_is_applied():
    """A loaded table maps each grey level to its entry (here: a band of grey levels)."""
    lut = np.zeros(256, np.uint8)
    lut[100:150] = 7
    d = Digimax(lut=lut)
    assert d.threshold is None
    assert d.convert(np.array([99 / 255, 100 / 255, 149 / 255, 150 / 255])).tolist() == [0, 7, 7, 0]
    assert d.params()["lut"] == "custom" and d.params()["lut_nonzero"] == 50
    lut[:] = 1                                   # the digitiser kept its own copy
    assert d.lut[0] == 0
    with pytest.raises(ValueError):
        d.lut[0] = 5


@pytest.mark.parametrize("bad, word", [
    (np.zeros(255, np.uint8), "256 entries"), (np.zeros(257, int), "256 entries"),
    (np.zeros((16, 16), np.uint8), "256 entries"), (np.zeros(256), "dtype float64"),
    (np.zeros(256, bool), "dtype bool"), (np.array([0] * 256, dtype=object), "dtype object"),
    (np.arange(256) + 1, "0..255"), (np.arange(256) - 1, "0..255")])
def test_bad_luts_are_refused(bad, word):
    """Wrong length, dtype or range is refused naming the problem."""
    with pytest.raises(ValueError, match=word):
        check_lut(bad)
    with pytest.raises(ValueError, match=word):
        Digimax(lut=bad)


def test_load_lut_text_and_npy(tmp_path):
    """A LUT file: 256 numbers one a line or space-separated, or a .npy array."""
    lines = tmp_path / "lines.lut"
    lines.write_text("\n".join(str(255 if i >= 90 else 0) for i in range(256)) + "\n")
    assert load_lut(lines).tolist() == threshold_lut(90).tolist()
    spaced = tmp_path / "spaced.txt"
    spaced.write_text(" ".join(str(i) for i in range(256)))
    assert load_lut(spaced).tolist() == list(range(256))
    npy = tmp_path / "t.npy"
    np.save(npy, threshold_lut(10))
    assert load_lut(npy).tolist() == threshold_lut(10).tolist()


def test_load_lut_errors_name_the_file(tmp_path):
    """Missing, short, non-numeric and folder LUT files are refused naming the file."""
    short = tmp_path / "short.lut"
    short.write_text("\n".join(["0"] * 255))
    with pytest.raises(ValueError, match=r"short\.lut: lut must have exactly 256 entries"):
        load_lut(short)
    word = tmp_path / "word.lut"
    word.write_text("0 1 two")
    with pytest.raises(ValueError, match=r"word\.lut: entry 3 \('two'\)"):
        load_lut(word)
    with pytest.raises(ValueError, match="no such LUT file"):
        load_lut(tmp_path / "absent.lut")
    with pytest.raises(ValueError, match="folder"):
        load_lut(tmp_path)


def test_digitise_applies_the_lut_to_patches_only():
    """The background maps to one constant; each patch is converted in place."""
    lev = np.array([[0.2, 0.6], [0.9, 0.1]])
    a = AnalogField(0, 0, 0.55, ((10, 20, lev),), None, {})
    f = Digimax().digitise(a)
    assert f.dtype == np.uint8 and f.shape == (256, 384)
    assert f[10:12, 20:22].tolist() == [[0, 255], [255, 0]]
    assert np.count_nonzero(f) == 256 * 384 - 2
    dark = AnalogField(0, 0, 0.1, ((0, 0, lev),), None, {})
    assert np.count_nonzero(Digimax().digitise(dark)) == 2


@pytest.mark.parametrize("t", [0, 1, 77, 128, 255, 256])
def test_threshold_shortcut_equals_the_table(t):
    """Applying a threshold table as a comparison gives exactly lut[adc(level)]."""
    rng = np.random.default_rng(t)
    lev = rng.uniform(-0.2, 1.3, (3, 9, 11)).astype(np.float32)
    lev[0, 0, :6] = (np.array([t - 1, t, t + 1, 0, 255, 256]) - 0.5) / 255   # the edges
    places = tuple((j, 20 * j, 30, 9, 11) for j in range(3))
    patches = tuple((20 * j, 30, lev[j]) for j in range(3))
    a = AnalogField(0, 0, 0.1, patches, None, {}, (lev, places, ()))
    got = Digimax(threshold=t).digitise(a)
    lut = threshold_lut(t)
    for j in range(3):
        assert np.array_equal(got[20 * j:20 * j + 9, 30:41], lut[adc(lev[j])])
    assert np.array_equal(Digimax(lut=lut.astype(int)).digitise(a), got)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_white_from_is_the_exact_adc_boundary(dtype):
    """For every grey level the boundary level converts to it and the level just below does not."""
    from vme_sim.digimax import white_from

    for step in range(1, 256):
        x = white_from(step, dtype)
        below = np.nextafter(x, dtype(-1))
        assert int(adc(np.array([x], dtype))[0]) >= step
        assert int(adc(np.array([below], dtype))[0]) == step - 1


def test_white_from_refuses_bad_steps():
    """Only grey levels 1..255 and float dtypes have a boundary."""
    from vme_sim.digimax import white_from

    for bad in (0, 256, 1.5, True):
        with pytest.raises(ValueError, match="step"):
            white_from(bad)
    with pytest.raises(ValueError, match="dtype"):
        white_from(10, np.int32)
