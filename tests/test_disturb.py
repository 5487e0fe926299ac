"""Tests of the disturbances (vme_sim.scene.disturb): each switch changes only what it names."""

import json

import numpy as np
import pytest

from vme_sim.scene import GaitScene
from vme_sim.scene.disturb import (DisturbedScene, Hide, Tilt, parse_hide, parse_tilt,
                                   scene_from_params)

MS = 1_000_000
T = np.arange(0, 3000 * MS, 10 * MS, dtype=np.int64)
BLOB = ("row", "col", "diameter", "tilt_deg", "tilt_axis_deg", "brightness", "visible")


def _same_markers(a, b, skip=()):
    for k in BLOB:
        if k not in skip:
            assert np.array_equal(getattr(a, k), getattr(b, k)), k


def test_no_disturbance_is_the_base_scene():
    """With every switch off the scene is its base scene."""
    g = GaitScene(seed=1)
    d = DisturbedScene(g)
    _same_markers(d.markers(T), g.markers(T))
    assert d.extras(T).shape == (len(T), 0)


def test_reflections_small_near_shank_and_ankle_moving_with_leg():
    """Reflections are smaller than a marker, lie near the shank-ankle segment, and leave markers alone."""
    g = GaitScene(seed=1)
    d = DisturbedScene(g, reflections=4, seed=3)
    m, x = d.markers(T), d.extras(T)
    _same_markers(m, g.markers(T))
    assert x.names == ("reflection0", "reflection1", "reflection2", "reflection3")
    assert np.all(x.diameter < m.diameter[:, :1]) and np.all(x.diameter > 0.2 * m.diameter[:, :1])
    # within 1.2 marker diameters (in lines) of the line from the shank marker to the malleolus
    dist = np.hypot(x.row - m.row[:, 3:4], (x.col - m.col[:, 3:4]) / 0.5625)
    shank_len = np.hypot(m.row[:, 3] - m.row[:, 2], (m.col[:, 3] - m.col[:, 2]) / 0.5625)
    assert np.all(dist < shank_len[:, None] + 1.2 * m.diameter[:, :1])
    assert np.ptp(x.col[:, 0]) > 50        # they move with the leg
    assert x.visible.all()


def test_reflections_seeded():
    """The same seed places the reflections the same way; another seed elsewhere."""
    g = GaitScene(seed=1)
    a = DisturbedScene(g, reflections=2, seed=3).extras(T)
    b = DisturbedScene(g, reflections=2, seed=3).extras(T)
    c = DisturbedScene(g, reflections=2, seed=4).extras(T)
    assert np.array_equal(a.row, b.row) and not np.allclose(a.row, c.row)


def test_light_in_corner_far_from_leg():
    """The interfering light is one bright disc near the top-right corner, far from every marker."""
    g = GaitScene(seed=0)
    d = DisturbedScene(g, light=True)
    m, x = d.markers(T), d.extras(T)
    _same_markers(m, g.markers(T))
    assert x.names == ("light0",)
    assert np.all(x.row < 60) and np.all(x.col > 340)
    gap = np.hypot(m.row - x.row, (m.col - x.col) / 0.5625)
    assert gap.min() > 3 * m.diameter.max()


def test_hide_only_that_marker_only_then():
    """Hiding the heel for 1.0-1.5 s makes only the heel invisible, only then."""
    g = GaitScene(seed=0)
    d = DisturbedScene(g, hide=[Hide("heel", 1.0, 1.5)])
    m = d.markers(T)
    _same_markers(m, g.markers(T), skip=("visible",))
    when = (T >= 1000 * MS) & (T < 1500 * MS)
    assert not m.visible[when, 4].any() and m.visible[~when, 4].all()
    assert m.visible[:, [0, 1, 2, 3, 5]].all()


def test_tilt_only_that_marker():
    """Tilting the shank marker 30 deg about 45 deg changes only its tilt."""
    g = GaitScene(seed=0)
    m = DisturbedScene(g, tilt=[Tilt("shank", 30, 45)]).markers(T)
    _same_markers(m, g.markers(T), skip=("tilt_deg", "tilt_axis_deg"))
    assert np.all(m.tilt_deg[:, 2] == 30) and np.all(m.tilt_axis_deg[:, 2] == 45)
    assert np.all(np.delete(m.tilt_deg, 2, axis=1) == 0)


def test_noise_only_recorded():
    """Noise changes nothing in the scene; its sigma is in params()['camera']."""
    g = GaitScene(seed=0)
    d = DisturbedScene(g, noise_sigma=0.05)
    _same_markers(d.markers(T), g.markers(T))
    assert d.params()["camera"]["noise_sigma"] == 0.05 and d.noise_sigma == 0.05


def test_params_rebuild_same_scene():
    """params() is JSON and rebuilds the same disturbed scene."""
    d = DisturbedScene(GaitScene(seed=2), reflections=3, light=True, hide=[Hide("thigh", 0.5, 0.7)],
                       tilt=[Tilt("heel", 20, 0)], noise_sigma=0.01, seed=9)
    d2 = scene_from_params(json.loads(json.dumps(d.params())))
    _same_markers(d.markers(T), d2.markers(T))
    _same_markers(d.extras(T), d2.extras(T))


def test_parsers():
    """MARKER:START-END and MARKER:DEG[:AXIS] parse; bad text is refused."""
    assert parse_hide("heel:1-1.5") == Hide("heel", 1.0, 1.5)
    assert parse_tilt("shank:30") == Tilt("shank", 30.0, 45.0)
    assert parse_tilt("shank:30:0") == Tilt("shank", 30.0, 0.0)
    for bad in ("heel", "heel:1", "heel:a-b", "heel:2-1"):
        with pytest.raises(ValueError):
            parse_hide(bad)
    for bad in ("shank", "shank:x", "shank:95", "a:1:2:3"):
        with pytest.raises(ValueError):
            parse_tilt(bad)


@pytest.mark.parametrize("kw,match", [
    (dict(reflections=-1), "reflections"), (dict(reflections=1.5), "reflections"),
    (dict(noise_sigma=2.0), "noise_sigma"), (dict(hide=[Hide("elbow", 0, 1)]), "unknown marker"),
    (dict(tilt=[Tilt("heel", 10), Tilt("heel", 20)]), "twice"), (dict(seed=-2), "seed"),
])
def test_bad_arguments(kw, match):
    """Bad disturbance options are refused, naming them."""
    with pytest.raises(ValueError, match=match):
        DisturbedScene(GaitScene(), **kw)
