"""Tests of the Fig. 3 centre finder, the centre of gravity and the diameter check."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fir.centre import chord_centre, cog_box_limits, cog_centre, diameter_ok, run_limits
from fir.lattice import FIELD_ASPECT
from fir.port import ArrayPort

D_R = 10.24
D_C = D_R * FIELD_ASPECT


def draw_markers(centres, shape=(256, 384), d_r=D_R, aspect=FIELD_ASPECT):
    """A field with filled ellipses (d_r lines x d_r*aspect px) at (row, col) centres."""
    img = np.zeros(shape, np.uint8)
    rr, cc = np.ogrid[:shape[0], :shape[1]]
    for r, c in centres:
        img[((rr - r) / (d_r / 2)) ** 2 + ((cc - c) / (d_r * aspect / 2)) ** 2 <= 1] = 1
    return img


def draw_streak(centre, length_d, angle_deg, shape=(256, 384), d_r=D_R, aspect=FIELD_ASPECT):
    """A blurred marker: the points within d/2 of a segment (a stadium) ``length_d`` diameters long.

    Drawn in round units (a pixel is ``1 / aspect`` field lines); ``angle_deg`` is measured from
    the pixel axis towards increasing rows.  The shape is symmetric about ``centre``.
    """
    half = (length_d - 1) * d_r / 2
    rr, cc = np.mgrid[:shape[0], :shape[1]].astype(float)
    y = rr - centre[0]
    x = (cc - centre[1]) / aspect
    ux, uy = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    t = np.clip(x * ux + y * uy, -half, half)
    return (np.hypot(x - t * ux, y - t * uy) <= d_r / 2).astype(np.uint8)


def final_cog_box(img, row, col):
    """The box the growth rule ends with for a single convex image: start box, or image +- 1."""
    hr, hc, _, _ = cog_box_limits()
    rr, cc = np.nonzero(img)
    return (min(row - hr, rr.min() - 1), max(row + hr, rr.max() + 1),
            min(col - hc, cc.min() - 1), max(col + hc, cc.max() + 1))


def test_fig3_centre_uses_six_runs_and_one_centre_charge():
    """The chord method reads only through port.run and charges 'centre' once."""
    img = draw_markers([(100.0, 200.0)])
    port = ArrayPort(img)
    calls = []
    orig = port.run
    port.run = lambda *a: calls.append(a) or orig(*a)
    ch = chord_centre(port, 97, 197)
    assert len(calls) == 6
    assert port.counts["centre"] == 1
    assert (ch.row, ch.col) == (100.0, 200.0)


def test_fig3_centre_exact_chord_midpoints():
    """The returned centre is the exact midpoint of the vertical and last chords."""
    img = np.zeros((20, 20), np.uint8)
    img[5:10, 4:12] = 1      # rows 5..9, cols 4..11: centre (7, 7.5)
    ch = chord_centre(ArrayPort(img), 5, 4)
    assert (ch.row, ch.col, ch.height, ch.width) == (7.0, 7.5, 5, 8)


@settings(max_examples=60, deadline=None)
@given(st.floats(6, 249), st.floats(7, 376), st.floats(0, 1), st.floats(0, 2 * math.pi))
def test_centre_error_within_one_pixel_anywhere(r, c, u, th):
    """On an ideal round marker the centre is within one pixel, from any first point."""
    img = draw_markers([(r, c)])
    rr, cc = np.nonzero(img)
    k = int(u * (len(rr) - 1))
    ch = chord_centre(ArrayPort(img), int(rr[k]), int(cc[k]), *run_limits())
    assert abs(ch.row - r) <= 1.0 and abs(ch.col - c) <= 1.0


def test_chord_off_picture_raises_without_clip_and_not_with_clip():
    """A marker cut by the edge makes a run leave the picture unless runs are clipped."""
    img = draw_markers([(100.0, 2.0)])
    with pytest.raises(IndexError):
        chord_centre(ArrayPort(img), 100, 0)
    port = ArrayPort(img)
    ch = chord_centre(port, 100, 0, clip=True)
    assert port.counts["bounds_check"] == 6 and 95 <= ch.row <= 105


def test_cog_reads_box_and_charges_cog_pixel():
    """On a round marker the box does not grow: exactly the starting box is read, one cog_pixel each."""
    img = draw_markers([(100.3, 200.6)])
    port = ArrayPort(img)
    ch = cog_centre(port, 100, 200)
    hr, hc = math.ceil(D_R), math.ceil(D_C)
    assert port.counts["cog_pixel"] == port.reads == (2 * hr + 1) * (2 * hc + 1)
    assert abs(ch.row - 100.3) < 0.3 and abs(ch.col - 200.6) < 0.3


STREAK = (100.3, 200.6)
DIAG = draw_streak(STREAK, 3.0, 35.0)


def test_cog_of_blurred_streak_is_its_centroid_and_chords_are_not():
    """On a diagonal streak 3 d long the centre of gravity is within half a pixel, the chords are not."""
    rr, cc = np.nonzero(DIAG)
    assert cc.max() - cc.min() + 1 > 2 * math.ceil(D_C) + 1   # longer than the starting box
    p = (int(rr[0]), int(cc[0]))     # the first white pixel in raster order: one end of the streak
    ch = cog_centre(ArrayPort(DIAG), *p)
    assert (ch.row, ch.col) == pytest.approx((rr.mean(), cc.mean()), abs=1e-9)
    assert math.hypot(ch.row - STREAK[0], ch.col - STREAK[1]) < 0.5
    assert (ch.height, ch.width) == (rr.max() - rr.min() + 1, cc.max() - cc.min() + 1)
    chords = chord_centre(ArrayPort(DIAG), *p, *run_limits())
    assert math.hypot(chords.row - STREAK[0], chords.col - STREAK[1]) > 0.5


@settings(max_examples=25, deadline=None)
@given(st.floats(0, 1))
def test_cog_of_streak_does_not_depend_on_first_point(u):
    """From any white point of the streak the same whole image is summed."""
    rr, cc = np.nonzero(DIAG)
    k = int(u * (len(rr) - 1))
    ch = cog_centre(ArrayPort(DIAG), int(rr[k]), int(cc[k]))
    assert (ch.row, ch.col) == pytest.approx((rr.mean(), cc.mean()), abs=1e-9)


@pytest.mark.parametrize("angle", [0.0, 35.0, 90.0, 150.0])
def test_cog_charge_is_the_final_box_area(angle):
    """Every pixel of the final box is read once and charged one cog_pixel, nothing else."""
    img = draw_streak(STREAK, 3.0, angle)
    rr, cc = np.nonzero(img)
    p = (int(rr[-1]), int(cc[-1]))
    port = ArrayPort(img)
    cog_centre(port, *p)
    r0, r1, c0, c1 = final_cog_box(img, *p)
    assert port.counts["cog_pixel"] == port.reads == (r1 - r0 + 1) * (c1 - c0 + 1)
    assert set(port.counts) == {"cog_pixel"}


def test_cog_on_the_host_charges_pixels_read_times_cog_pixel():
    """On the emulated host the time used is the pixels read times the cost of cog_pixel."""
    from vme_sim.clock import Clock
    from vme_sim.costs import CostTable
    from vme_sim.framestore import Framestore
    from vme_sim.host import Host
    from vme_sim.video import field_start_ns

    fs = Framestore()
    fs.write(0, DIAG * 255)
    costs = CostTable.from_ms(cog_pixel=0.013)
    host = Host(fs, Clock(field_start_ns(1)), costs)
    port = host.port(0, 0, 0, field_start_ns(2), "late")
    rr, cc = np.nonzero(DIAG)
    ch = cog_centre(port, int(rr[0]), int(cc[0]))
    r0, r1, c0, c1 = final_cog_box(DIAG, int(rr[0]), int(cc[0]))
    assert port.reads == port.counts["cog_pixel"] == (r1 - r0 + 1) * (c1 - c0 + 1)
    assert port.elapsed_ns == port.reads * 13_000
    assert (ch.row, ch.col) == pytest.approx((rr.mean(), cc.mean()), abs=1e-9)


def test_cog_leaves_out_a_neighbour_in_the_box():
    """A second marker inside the box but not touching the first is read, not summed."""
    alone = draw_markers([(100.0, 200.0)])
    both = draw_markers([(100.0, 200.0), (100.0, 214.0)])   # 14 px apart: 2.5 px gap
    assert both[100, 206:209].tolist() == [0, 0, 0]
    ra, ca = np.nonzero(alone)
    ch = cog_centre(ArrayPort(both), 100, 195)
    assert (ch.row, ch.col) == pytest.approx((ra.mean(), ca.mean()), abs=1e-9)
    joined = draw_markers([(100.0, 200.0), (100.0, 210.0)])  # touching: one image
    rj, cj = np.nonzero(joined)
    ch = cog_centre(ArrayPort(joined), 100, 195)
    assert (ch.row, ch.col) == pytest.approx((rj.mean(), cj.mean()), abs=1e-9)


def test_cog_box_stops_at_its_limit():
    """A streak longer than the limit is cut off there: the box is at most limit x limit."""
    img = draw_streak((128.0, 192.0), 9.0, 0.0)
    _, _, max_r, max_c = cog_box_limits(max_diameters=4.0)
    assert (max_r, max_c) == (math.ceil(4 * D_R), math.ceil(4 * D_C))
    port = ArrayPort(img)
    ch = cog_centre(port, 128, 192, max_diameters=4.0)
    assert port.counts["cog_pixel"] == (2 * math.ceil(D_R) + 1) * max_c
    assert ch.width == max_c and abs(ch.col - 192.0) <= 0.5


def test_cog_at_the_edge_clips_or_faults():
    """A streak running off the picture: with clip the box stops at the edge, without it faults."""
    img = draw_streak((5.0, 100.0), 3.0, 90.0)     # vertical, cut by the top edge
    with pytest.raises(IndexError):
        cog_centre(ArrayPort(img), 5, 100)
    port = ArrayPort(img)
    ch = cog_centre(port, 5, 100, clip=True)
    rr, cc = np.nonzero(img)
    assert (ch.row, ch.col) == pytest.approx((rr.mean(), cc.mean()), abs=1e-9)
    hr = math.ceil(D_R)
    # the starting box, the top side refused at the edge, then one per line grown downwards
    assert port.counts["bounds_check"] == 1 + 1 + (rr.max() + 1 - (5 + hr))


class RecordingPort(ArrayPort):
    """An ArrayPort that logs every read (its points and op) and every charge, in order."""

    def __init__(self, image):
        super().__init__(image)
        self.log = []

    def read(self, rows, cols, op="pixel"):
        self.log.append(("read", op, np.asarray(rows).tolist(), np.asarray(cols).tolist()))
        return super().read(rows, cols, op)

    def charge(self, op, count=1):
        self.log.append(("charge", op, count))
        self.counts[op] += count


def _cog_outcome(centre, image, row, col, limits, clip, *grow):
    """What one centre-of-gravity path did: its result or error, the port's log and counts."""
    port = RecordingPort(image)
    try:
        got = centre(port, row, col, limits, clip, *grow)
    except (IndexError, ValueError) as exc:
        got = (type(exc).__name__, str(exc))
    return got, port.log, dict(port.counts), port.reads


def _blobs(seed, shape, n_blobs, noise):
    """A field of random ellipses and streaks, some touching, some cut by the edge, plus noise."""
    rng = np.random.default_rng(seed)
    img = rng.random(shape) < noise
    rr, cc = np.mgrid[:shape[0], :shape[1]]
    for _ in range(n_blobs):
        r, c = rng.uniform(-4, shape[0] + 4), rng.uniform(-4, shape[1] + 4)
        a, b = rng.uniform(0.5, 9), rng.uniform(0.5, 14)
        t = rng.uniform(0, math.pi)
        y, x = rr - r, cc - c
        u, v = x * math.cos(t) + y * math.sin(t), -x * math.sin(t) + y * math.cos(t)
        img |= (u / b) ** 2 + (v / a) ** 2 <= 1
    return img.astype(np.uint8)


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_blobs=st.integers(0, 6),
       noise=st.sampled_from([0.0, 0.0, 0.02, 0.2, 0.6]),
       d=st.floats(0.6, 9.0), aspect=st.floats(0.5, 2.0), max_d=st.floats(0.3, 8.0),
       clip=st.booleans(), white_p=st.booleans(), pick=st.integers(0, 2**32 - 1))
def test_cog_compiled_fill_is_the_reference(seed, n_blobs, noise, d, aspect, max_d, clip,
                                            white_p, pick):
    """The compiled fill gives the reference's centre and extent, reads the same pixels in
    the same order, charges the same and raises the same IndexError, on random fields."""
    from fir import centre as C
    from fir.cog_fill import kernel

    grow = kernel()
    if grow is None:
        pytest.skip("the compiled fill needs numba (pip install '.[fast]'; FIR_COMPILED=0 "
                    "turns it off)")
    img = _blobs(seed, (40, 56), n_blobs, noise)
    rr, cc = np.nonzero(img)
    if white_p and len(rr):
        row, col = int(rr[pick % len(rr)]), int(cc[pick % len(rr)])
    else:                       # any point, some of them off the picture
        row, col = pick % 60 - 10, (pick // 60) % 76 - 10
    limits = cog_box_limits(d, aspect, max_d)
    ref = _cog_outcome(C._cog_reference, img, row, col, limits, clip)
    fast = _cog_outcome(C._cog_compiled, img, row, col, limits, clip, grow)
    assert fast == ref


def test_cog_centre_takes_the_compiled_fill_when_there_is_one(monkeypatch):
    """cog_centre runs the compiled fill when numba gives one and the reference when not."""
    from fir import centre as C

    calls = []
    monkeypatch.setattr(C, "_cog_compiled", lambda *a: calls.append("compiled"))
    monkeypatch.setattr(C, "_cog_reference", lambda *a: calls.append("reference"))
    monkeypatch.setattr(C, "fill_kernel", lambda: None)
    cog_centre(ArrayPort(draw_markers([(100.0, 200.0)])), 100, 200)
    monkeypatch.setattr(C, "fill_kernel", lambda: object())
    cog_centre(ArrayPort(draw_markers([(100.0, 200.0)])), 100, 200)
    assert calls == ["reference", "compiled"]


@pytest.mark.parametrize("kw", [{"max_diameters": 0.0}, {"max_diameters": float("nan")},
                                {"diameter_rows": -1.0}, {"aspect": 0}])
def test_cog_rejects_bad_sizes(kw):
    """Sizes must be finite numbers > 0; the message names the parameter."""
    with pytest.raises(ValueError, match=next(iter(kw))):
        cog_centre(ArrayPort(draw_markers([(100.0, 200.0)])), 100, 200, **kw)


def test_diameter_check_charged_and_rejects_small():
    """The diameter check is charged once and rejects a reflection smaller than a marker."""
    img = np.zeros((50, 50), np.uint8)
    img[20:23, 20:23] = 1
    port = ArrayPort(img)
    ch = chord_centre(port, 21, 21)
    assert not diameter_ok(port, ch, 0.7 * D_R, 0.7 * D_C)
    assert port.counts["diameter_check"] == 1
    big = chord_centre(ArrayPort(draw_markers([(25, 25)], (50, 50))), 25, 25)
    assert diameter_ok(ArrayPort(img), big, 0.7 * D_R, 0.7 * D_C)
