"""The camera: parity lines, exposure windows, exact motion blur, tilt, strobe limits, jitter."""

import math

import numpy as np
import pytest

from vme_sim.camera import (Camera, FrameTransfer, Interline, Shutter, Strobe, max_strobe_hz)
from vme_sim.digimax import Digimax
from vme_sim.scene.builtin import LinearMarkers, MovingMarkers
from vme_sim.video import FIELD_NS, FRAME_NS, PIXEL_ASPECT, field_start_ns

DIGI = Digimax()


def white(scene, k, camera=None):
    """The stored (thresholded) field k of scene as a bool array."""
    cam = camera or Camera()
    return DIGI.digitise(cam.render(scene, k)) != 0


def test_exposure_windows_end_at_field_start():
    """Field k's window ends at field_start_ns(k) and is 40, 20 or the shutter's ms long."""
    assert Interline().intervals(3) == ([(20_000_000, 60_000_000)], FRAME_NS)
    assert FrameTransfer().intervals(3) == ([(40_000_000, 60_000_000)], FIELD_NS)
    assert Shutter(2_000_000).intervals(3) == ([(58_000_000, 60_000_000)], 2_000_000)


@pytest.mark.parametrize("k, rows", [(0, list(range(123, 134))), (1, list(range(123, 133)))])
def test_field_rows_sample_their_parity(still_marker, k, rows):
    """Field row i of parity p samples frame row 2i+p: a 20.48-line disc at frame row 256."""
    w = white(still_marker, k)
    assert np.flatnonzero(w[:, 192]).tolist() == rows
    # centre row width: |col - 192| <= 11.52 / 2
    centre_row = 128 if k == 0 else 127
    assert np.flatnonzero(w[centre_row]).tolist() == list(range(187, 198))
    assert w.sum() == w[:, 180:205].sum()          # nothing outside the patch


def test_truth_in_field_coordinates(still_marker):
    """Truth is ((frame_row - parity) / 2, col): 128.0 in even fields, 127.5 in odd ones."""
    cam = Camera()
    assert cam.render(still_marker, 4).truth == {"m0": [128.0, 192.0]}
    assert cam.render(still_marker, 5).truth == {"m0": [127.5, 192.0]}
    assert cam.truth(still_marker, 5) == {"m0": [127.5, 192.0]}


def test_truth_is_the_mean_over_the_exposure():
    """A marker moving at constant speed is truly at its window's midpoint on average."""
    v = 500.0                                        # pixels / s
    s = LinearMarkers(start=((256.0, 50.0),), velocity=((0.0, v),))
    k = 10
    mid_t = (field_start_ns(k) - FRAME_NS / 2) * 1e-9
    row, col = Camera().truth(s, k)["m0"]
    assert row == 128.0
    assert col == pytest.approx(50.0 + v * mid_t, abs=1e-3)


@pytest.mark.parametrize("vel, tilt, axis", [((0.0, 0.0), 0.0, 0.0), ((300.0, 800.0), 0.0, 0.0),
                                             ((-400.0, 250.0), 50.0, 30.0),
                                             ((0.0, -900.0), 70.0, 120.0)])
def test_coverage_is_the_time_integral(vel, tilt, axis):
    """Each pixel's level is background + brightness x (fraction of the window it is covered)."""
    s = LinearMarkers(start=((250.0, 190.0),), velocity=(vel,), tilt_deg=tilt,
                      tilt_axis_deg=axis, brightness=1.0, background=0.0)
    k = 7
    lev = Camera(exposure=FrameTransfer()).render(s, k).levels()
    a = field_start_ns(k) - FIELD_NS
    n = 2000
    ts = (a + (np.arange(n) + 0.5) * FIELD_NS / n) * 1e-9
    rows = s.start[0][0] + vel[0] * ts
    cols = s.start[0][1] + vel[1] * ts
    R = s.diameter / 2
    X0 = np.arange(384)
    for i in range(100, 150, 3):
        y = 2 * i + 1
        ref = np.zeros(384)
        for r, c in zip(rows, cols):
            xx = (X0 - c) / PIXEL_ASPECT
            yy = -(y - r)
            al = math.radians(axis)
            p = xx * math.cos(al) + yy * math.sin(al)
            q = -xx * math.sin(al) + yy * math.cos(al)
            bb = R * math.cos(math.radians(tilt))
            ref += (p * p / (R * R) + q * q / (bb * bb)) <= 1.0
        ref /= n
        assert np.abs(lev[i] - ref).max() < 2e-3, i


@pytest.mark.parametrize("tilt, axis, rows, width", [(0.0, 0.0, 11, 11), (60.0, 0.0, 5, 11),
                                                     (60.0, 90.0, 11, 5)])
def test_tilt_foreshortens_across_its_axis(tilt, axis, rows, width):
    """A disc tilted 60 deg about a horizontal axis is half as tall; about a vertical one, half as wide."""
    s = LinearMarkers(start=((256.0, 192.0),), tilt_deg=tilt, tilt_axis_deg=axis)
    w = white(s, 0)
    assert w[:, 192].sum() == rows
    assert w[128].sum() == width


def _streak(scene, k, camera):
    w = white(scene, k, camera)
    return int(w[128].sum())


@pytest.mark.parametrize("exposure", [FrameTransfer(), Interline(), Shutter(8_000_000)])
def test_blur_length_is_speed_times_window(exposure):
    """A very bright marker's streak is longer than the still one by v x window, within a pixel."""
    v_px_s = 1000.0
    length = v_px_s * exposure.window_ns * 1e-9
    cam = Camera(exposure=exposure)
    diffs = []
    for off in np.linspace(0.0, 1.0, 8, endpoint=False):
        kw = dict(diameter=20.48, brightness=100.0, background=0.0)
        moving = LinearMarkers(start=((256.0, 100.0 + off),), velocity=((0.0, v_px_s),), **kw)
        k = 6
        # the still marker sits where the moving one is at the window's midpoint
        t_mid = (field_start_ns(k) - exposure.window_ns / 2) * 1e-9
        still = LinearMarkers(start=((256.0, 100.0 + off + v_px_s * t_mid),), **kw)
        d = _streak(moving, k, cam) - _streak(still, k, cam)
        # threshold 0.5 of brightness 100: the ends lose 2 x 0.005 x length
        expect = length * (1 - 2 * 0.5 / 100)
        assert abs(d - expect) <= 1.5
        diffs.append(d)
    assert abs(np.mean(diffs) - length) < 1.0


def test_blur_of_a_default_marker_crosses_the_threshold():
    """Brightness 3: the streak is w + L (1 - 2/6) long, still white where covered 1/3 of the time."""
    cam = Camera(exposure=FrameTransfer())
    L = 1500.0 * 0.02                                          # 30 px in 20 ms
    s = LinearMarkers(start=((256.0, 60.3),), velocity=((0.0, 1500.0),), background=0.0)
    expect = 11.52 + L * (1 - 2 * (0.5 / 3))
    assert abs(_streak(s, 6, cam) - expect) <= 1.0
    assert 11.52 / L < 0.5                                     # pixels covered < half the time


def test_strobe_limit_of_an_interline_sensor():
    """Interline (40 ms) strobes at 25 Hz at most, frame transfer (20 ms) at 50 Hz."""
    assert max_strobe_hz(Interline()) == 25.0
    assert max_strobe_hz(FrameTransfer()) == 50.0
    assert Strobe(25).max_strobe_hz == 25.0
    with pytest.raises(ValueError, match="rate_hz=26"):
        Strobe(26)
    with pytest.raises(ValueError, match="rate_hz=50"):
        Strobe(50)
    Strobe(50, sensor=FrameTransfer())
    Strobe(50, allow_multiple=True)


def test_one_flash_per_field_at_the_limit():
    """At the limit each field's window holds exactly one flash."""
    for st in (Strobe(25), Strobe(50, sensor=FrameTransfer())):
        for k in range(12):
            flashes, unit = st.intervals(k)
            assert len(flashes) == 1 and unit == st.flash_ns
    assert [len(Strobe(50, allow_multiple=True).intervals(k)[0]) for k in range(4)] == [2] * 4


def test_strobe_freezes_motion_and_can_double_the_image():
    """A strobed fast marker is as wide as a still one; two flashes make two images."""
    s = LinearMarkers(start=((256.0, 50.0),), velocity=((0.0, 2000.0),))
    sharp = white(s, 6, Camera(exposure=Strobe(25)))
    assert sharp[128].sum() in (11, 12)
    double = white(s, 6, Camera(exposure=Strobe(50, allow_multiple=True)))
    row = double[128].astype(int)
    assert np.count_nonzero(np.diff(row) == 1) == 2             # two separate runs
    truth = Camera(exposure=Strobe(25)).truth(s, 6)["m0"]
    flash = Strobe(25).intervals(6)[0][0]
    assert truth[1] == pytest.approx(50 + 2000 * (flash[0] + 25_000) * 1e-9, abs=1e-3)


def test_hidden_marker_has_no_image_and_no_truth(hidden_after):
    """A marker hidden during the whole exposure is absent and its truth is None."""
    s = hidden_after(off_ns=0)
    a = Camera().render(s, 3)
    assert a.truth == {"m0": None}
    assert a.patches == ()
    assert not white(s, 3).any()


def test_jitter_is_reproducible_per_field():
    """The same seed and field give the same jitter; another seed gives another."""
    s = MovingMarkers()
    cam = Camera(jitter_px=1.0)
    a = DIGI.digitise(cam.render(s, 9, seed=3))
    b = DIGI.digitise(cam.render(s, 9, seed=3))
    c = DIGI.digitise(cam.render(s, 9, seed=4))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert not np.array_equal(a, DIGI.digitise(Camera().render(s, 9)))


def test_noise_computes_the_whole_field(still_marker):
    """With noise every pixel has its own level; without, the background is one constant."""
    quiet = Camera().render(still_marker, 2)
    assert quiet.full is None
    noisy = Camera(noise=0.05).render(still_marker, 2, seed=1)
    assert noisy.full is not None and noisy.patches == ()
    lev = noisy.levels()
    assert lev.std() > 0.03
    assert lev[128, 192] > 3.0


def test_builtin_scene_renders_six_disjoint_patches(builtin_scene):
    """The built-in scene gives six markers, each a separate patch, all with truth."""
    a = Camera().render(builtin_scene, 20)
    assert len(a.patches) == 6
    assert all(v is not None for v in a.truth.values())
    w = DIGI.digitise(a) != 0
    for r, c in a.truth.values():
        assert w[round(r), round(c)]


@pytest.mark.parametrize("kwargs, word", [({"jitter_px": -1}, "jitter_px"),
                                          ({"noise": float("nan")}, "noise"),
                                          ({"segments": 0}, "segments"),
                                          ({"exposure": "interline"}, "exposure")])
def test_bad_camera_arguments(kwargs, word):
    """Bad camera settings are refused naming the parameter."""
    with pytest.raises((ValueError, TypeError), match=word):
        Camera(**kwargs)


def test_bad_exposure_arguments():
    """Shutter and strobe refuse bad lengths and rates."""
    with pytest.raises(ValueError, match="length_ns"):
        Shutter(0)
    with pytest.raises(ValueError, match="rate_hz"):
        Strobe(-1)
    with pytest.raises(ValueError, match="flash_ns"):
        Strobe(25, flash_ns=50_000_000)
    with pytest.raises(ValueError, match="k must"):
        Camera().render(MovingMarkers(), -1)


def test_overlapping_boxes_merge_in_order():
    """Boxes merge pairwise until disjoint, members in the order their coverage is summed;
    an empty box is left out."""
    from vme_sim.coverage import merge_boxes
    # A overlaps C, the merged box then overlaps B; D is empty, E stands apart
    fr0, fc0, fr1, fc1 = [0, 10, 4, 7, 40], [0, 10, 4, 7, 40], [5, 15, 11, 7, 45], [5, 15, 11, 9, 45]
    assert merge_boxes(fr0, fc0, fr1, fc1) == [(0, 0, 15, 15, [0, 2, 1]), (40, 40, 45, 45, [4])]
    assert merge_boxes([], [], [], []) == []
