"""Tests of the treadmill gait scene (vme_sim.scene.gait)."""

import json

import numpy as np
import pytest

from vme_sim.scene import Blobs, GaitParams, GaitScene, MARKER_NAMES, Scene
from vme_sim.scene import normative
from vme_sim.video import PIXEL_ASPECT

MS = 1_000_000


def _angles_from_markers(b: Blobs, scene: GaitScene):
    """Hip, knee, ankle (deg) from the marker pairs of each link, in metres."""
    x = (b.col - scene.params()["derived"]["origin_col"]) / scene.px_per_m
    y = (scene.params()["derived"]["origin_row"] - b.row) / scene.lines_per_m

    def down_angle(i, j):
        return np.degrees(np.arctan2(x[:, j] - x[:, i], -(y[:, j] - y[:, i])))

    thigh = down_angle(0, 1)
    shank = down_angle(2, 3)
    p = scene.gait_params
    (hu, hv), (mu, mv) = p.heel_marker_m, p.metatarsal_marker_m
    neutral = np.degrees(np.arctan2(mv - hv, mu - hu))
    foot = np.degrees(np.arctan2(y[:, 5] - y[:, 4], x[:, 5] - x[:, 4])) - neutral
    return thigh, thigh - shank, foot - shank


def test_marker_names_and_protocol():
    """The scene has the six agreed marker names, top to bottom, and is a Scene."""
    s = GaitScene()
    assert s.marker_names == ("trochanter", "thigh", "shank", "malleolus", "heel", "metatarsal")
    assert MARKER_NAMES == s.marker_names
    assert isinstance(s, Scene)
    b = s.markers(np.arange(5, dtype=np.int64) * 20 * MS)
    assert b.shape == (5, 6) and b.names == MARKER_NAMES
    assert s.extras(np.arange(5, dtype=np.int64)).shape == (5, 0)


def test_default_diameter_is_one_25th_of_picture():
    """Default marker: 1/25 of 512 frame lines = 20.48 lines (11.52 px wide)."""
    s = GaitScene()
    b = s.markers(np.array([0], dtype=np.int64))
    assert b.diameter[0, 0] == pytest.approx(20.48)
    assert b.diameter[0, 0] * PIXEL_ASPECT == pytest.approx(11.52)
    assert s.marker_diameter_m == pytest.approx(s.picture_height_m / 25)


def test_given_diameter_and_picture_height():
    """Marker diameter and picture height in metres set the scale."""
    s = GaitScene(GaitParams(picture_height_m=1.28, marker_diameter_m=0.05))
    assert s.lines_per_m == pytest.approx(400.0)
    assert s.px_per_m == pytest.approx(225.0)
    assert s.diameter_lines == pytest.approx(20.0)


def test_recovered_angles_match_normative_curves():
    """Angles between the marker pairs per link equal Winter's curves within 0.05 deg."""
    s = GaitScene(GaitParams(drift_m=0.0, variability=0.0), seed=3)
    t = np.arange(0, 3000 * MS, 5 * MS, dtype=np.int64)
    hip, knee, ankle = _angles_from_markers(s.markers(t), s)
    phase = t * 1e-9 / normative.CYCLE_S
    ref = normative.joint_angles_deg(phase)
    for got, want in zip((hip, knee, ankle), ref):
        assert np.max(np.abs(got - want)) < 0.05


def test_recovered_angles_with_variability_follow_the_driving_angles():
    """With stride-to-stride changes the markers still follow the angles driving them (0.2 deg)."""
    s = GaitScene(GaitParams(variability=0.05), seed=1)
    t = np.arange(0, 6000 * MS, 7 * MS, dtype=np.int64)
    got = _angles_from_markers(s.markers(t), s)
    want = s.joint_angles_deg(t)
    for g, w in zip(got, want):
        assert np.max(np.abs(g - w)) < 0.2
    # and they do differ from the plain normative curves
    ref = normative.joint_angles_deg(t * 1e-9 / normative.CYCLE_S)
    assert np.max(np.abs(want[1] - ref[1])) > 2.0


def _stance_speed(scene, marker, lo=0.15, hi=0.40):
    t = np.arange(0, 8000 * MS, MS, dtype=np.int64)
    b = scene.markers(t)
    vx_px = np.gradient(b.col[:, marker], 1e-3)
    ph = scene.phase(t) % 1.0
    m = (ph > lo) & (ph < hi)
    return vx_px[m] / scene.px_per_m


@pytest.mark.parametrize("marker", [4, 5])
def test_stance_foot_moves_back_at_belt_speed(marker):
    """In foot-flat stance the heel and metatarsal move backwards at about the belt speed."""
    s = GaitScene(GaitParams(drift_m=0.0, variability=0.0))
    v = _stance_speed(s, marker)
    assert np.mean(v) == pytest.approx(-s.belt_speed_m_s, rel=0.03)
    assert np.all(np.abs(v + s.belt_speed_m_s) < 0.12 * s.belt_speed_m_s)


def test_faster_belt_scales_hip_excursion():
    """Winter's 1.325 m/s is reached with a wider hip excursion; the foot follows the belt."""
    s = GaitScene(GaitParams(belt_speed_m_s=1.325, drift_m=0.0, variability=0.0))
    assert 1.2 < s.hip_gain < 1.5
    assert np.mean(_stance_speed(s, 5)) == pytest.approx(-1.325, rel=0.03)


def test_impossible_belt_speed_refused():
    """A belt speed the leg cannot walk is refused, naming the parameter."""
    with pytest.raises(ValueError, match="belt_speed_m_s"):
        GaitScene(GaitParams(belt_speed_m_s=9.0))


@pytest.mark.parametrize("seed", range(5))
def test_markers_stay_inside_picture(seed):
    """Over 10 s every marker stays inside the picture with at least half a diameter to spare."""
    s = GaitScene(seed=seed)
    t = np.arange(0, 10_000 * MS, 2 * MS, dtype=np.int64)
    b = s.markers(t)
    d = s.diameter_lines
    top = b.row - d / 2
    bottom = b.row + d / 2
    left = b.col - d * PIXEL_ASPECT / 2
    right = b.col + d * PIXEL_ASPECT / 2
    assert top.min() > 0.5 * d and bottom.max() < 511 - 0.5 * d
    assert left.min() > 0.5 * d * PIXEL_ASPECT and right.max() < 383 - 0.5 * d * PIXEL_ASPECT


def test_framing_trochanter_top_feet_bottom():
    """The trochanter stays near the top moving little; the foot markers reach the bottom."""
    s = GaitScene(seed=0)
    b = s.markers(np.arange(0, 10_000 * MS, 5 * MS, dtype=np.int64))
    assert b.row[:, 0].max() < 60 and np.ptp(b.row[:, 0]) < 25 and np.ptp(b.col[:, 0]) < 70
    assert b.row[:, 4:].max() > 440
    # markers are ordered top to bottom at every instant
    assert np.all(np.diff(b.row[:, :4], axis=1) > 0)


def test_seed_reproducible_and_different():
    """The same seed gives the same scene, another seed another wander."""
    t = np.arange(0, 5000 * MS, 20 * MS, dtype=np.int64)
    a = GaitScene(seed=7).markers(t)
    b = GaitScene(seed=7).markers(t)
    c = GaitScene(seed=8).markers(t)
    assert np.array_equal(a.row, b.row) and np.array_equal(a.col, b.col)
    assert not np.allclose(a.col, c.col)


def test_no_drift_no_variability_is_periodic():
    """Without wander and variability the leg repeats every stride exactly (within 1e-6 line)."""
    p = GaitParams(drift_m=0.0, variability=0.0, stride_s=1.2)
    s = GaitScene(p)
    t = np.arange(0, 1200 * MS, 10 * MS, dtype=np.int64)
    a, b = s.markers(t), s.markers(t + 1200 * MS)
    assert np.allclose(a.row, b.row, atol=1e-6) and np.allclose(a.col, b.col, atol=1e-6)


def test_drift_moves_whole_leg_sideways_only():
    """The wander on the belt shifts all markers by the same number of pixels, rows unchanged."""
    t = np.arange(0, 4000 * MS, 20 * MS, dtype=np.int64)
    still = GaitScene(GaitParams(drift_m=0.0, variability=0.0), seed=2).markers(t)
    moving = GaitScene(GaitParams(drift_m=0.03, variability=0.0), seed=2).markers(t)
    shift = moving.col - still.col
    assert np.allclose(shift, shift[:, :1])
    assert np.array_equal(moving.row, still.row)
    assert np.ptp(shift) > 5


def test_params_round_trip_json():
    """params() is JSON and rebuilds the same scene."""
    s = GaitScene(GaitParams(drift_m=0.01, belt_speed_m_s=1.1), seed=4)
    d = json.loads(json.dumps(s.params()))
    s2 = GaitScene.from_params(d)
    t = np.arange(0, 2000 * MS, 20 * MS, dtype=np.int64)
    assert np.array_equal(s.markers(t).col, s2.markers(t).col)


@pytest.mark.parametrize("kw", [dict(thigh_m=-0.4), dict(stride_s=0), dict(variability=0.5),
                                dict(heel_marker_m=(1.0,)), dict(background=2.0),
                                dict(marker_diameter_m=0.0), dict(shank_marker_m=1.0)])
def test_bad_params_refused(kw):
    """Bad parameters raise ValueError naming the parameter."""
    name = next(iter(kw))
    with pytest.raises(ValueError, match=name):
        GaitParams(**kw)


def test_bad_times_and_seed_refused():
    """Float or 2-D instants and a negative seed are refused."""
    s = GaitScene()
    with pytest.raises(TypeError, match="t_ns"):
        s.markers(np.array([0.5]))
    with pytest.raises(ValueError, match="t_ns"):
        s.markers(np.zeros((2, 2), dtype=np.int64))
    with pytest.raises(ValueError, match="seed"):
        GaitScene(seed=-1)
    with pytest.raises(TypeError, match="params"):
        GaitScene(params={"thigh_m": 0.4})
