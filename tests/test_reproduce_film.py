"""The reproduction's film: rigs that share filmed fields make the records plain rigs make."""

import dataclasses

from vme_sim.camera import Camera, Shutter
from vme_sim.rig import Rig
from vme_sim.scene.disturb import DisturbedScene, Hide
from vme_sim.scene.gait import GaitScene

from fir.program import FirProgram
from fir.reproduce.film import Film, FilmedCamera


def _records(rig, fields=6, overrun="abandon"):
    return [dataclasses.asdict(r) for r in rig.run(FirProgram("gait6"), fields)]


def test_filmed_rigs_make_the_plain_rigs_records():
    """Same records, field for field, for the gait, a disturbed scene and a jittered camera."""
    film = Film()
    gait = GaitScene(seed=1)
    hidden = DisturbedScene(GaitScene(seed=1), hide=[Hide("shank", 0.02, 0.08)], seed=1)
    for scene, camera in ((gait, None), (hidden, None), (gait, Camera(jitter_px=1.0)),
                          (gait, Camera(Shutter(2_000_000)))):
        for _ in range(2):          # the second time every field comes from the film
            assert _records(film.rig(scene, camera, seed=1)) == \
                _records(Rig(scene, camera=camera, seed=1))


def test_each_field_is_filmed_once_and_told_apart_by_what_changes_it():
    """Equal scenes share fields; another camera, scene or (with jitter) seed is filmed anew."""
    film = Film()
    film.rig(GaitScene(seed=1), seed=1).render(3)
    film.rig(GaitScene(seed=1), seed=2).render(3)       # no jitter: the seed draws nothing
    assert film.filmed == 1
    film.rig(GaitScene(seed=2), seed=1).render(3)
    film.rig(GaitScene(seed=1), Camera(Shutter(2_000_000)), seed=1).render(3)
    assert film.filmed == 3
    jit = Camera(jitter_px=1.0)
    a = film.rig(GaitScene(seed=1), jit, seed=1).render(3)
    b = film.rig(GaitScene(seed=1), jit, seed=2).render(3)
    assert film.filmed == 5 and (a != b).any()


def test_a_filmed_camera_describes_itself_as_the_plain_one():
    """The logs and headers see the plain camera's parameters."""
    cam = Film().camera(Camera(Shutter(2_000_000), jitter_px=0.5))
    assert isinstance(cam, FilmedCamera)
    assert cam.params() == Camera(Shutter(2_000_000), jitter_px=0.5).params()
    assert cam.plain == Camera(Shutter(2_000_000), jitter_px=0.5)


def test_a_truth_handed_out_is_the_callers_own():
    """Changing a truth one rig got changes no other rig's."""
    film = Film()
    scene = GaitScene(seed=1)
    t = film.camera().truth(scene, 4)
    name = next(n for n, p in t.items() if p is not None)
    t[name][0] += 100.0
    assert film.camera().truth(scene, 4) == Camera().truth(scene, 4)
    a = film.camera().render(scene, 4)
    a.truth[name][0] += 100.0
    assert film.camera().render(scene, 4).truth == Camera().render(scene, 4).truth
