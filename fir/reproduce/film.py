"""Fields filmed once a run: the camera's work shared by every rig that films the same scene.

Most experiments of the reproduction run several programs on the same scene through the same
camera: the capacity claim runs nine plans on the gait scene, the blur claim films every field
of each exposure five times over (two rig runs, the untimed analysis, the roundness and the
strobe count).  What the camera delivers for field ``k`` is a function of the camera, the
scene, ``k`` and the seed alone (:meth:`vme_sim.camera.Camera.render`: its jitter and noise
come from ``default_rng([seed, k])``), so a :class:`Film` computes each analogue field once and
hands the same one to every rig after that.  Nothing else changes: the rig still digitises the
field, writes it into its memories, injects its faults and times the analysis, so every record
is the one the rig would have made without the film.

A scene is recognised by value where its ``params()`` are documented to rebuild it (a
:class:`~vme_sim.scene.gait.GaitScene`, and a
:class:`~vme_sim.scene.disturb.DisturbedScene` of one), so that two experiments that each build
``GaitScene(seed=1)`` share their fields; any other scene only by identity.  A film lives in
one process for one run, in memory: nothing is written to disk.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

from vme_sim.camera import AnalogField, Camera
from vme_sim.rig import Rig
from vme_sim.scene.disturb import DisturbedScene
from vme_sim.scene.gait import GaitScene

__all__ = ["Film", "FilmedCamera", "film_rig"]


def _by_value(scene) -> bool:
    if type(scene) is GaitScene:
        return True
    return type(scene) is DisturbedScene and type(scene.base) is GaitScene


def _copy_truth(truth: dict) -> dict:
    return {name: None if p is None else list(p) for name, p in truth.items()}


class Film:
    """The analogue fields and truths filmed so far in one run, for every camera and scene.

    Examples
    --------
    >>> from vme_sim.scene.gait import GaitScene
    >>> film = Film()
    >>> a = film.rig(GaitScene(seed=1), seed=1).render(3)
    >>> b = film.rig(GaitScene(seed=1), seed=1).render(3)   # filmed once, digitised twice
    >>> bool((a == b).all()), film.filmed
    (True, 1)
    """

    def __init__(self) -> None:
        self._fields: dict[tuple, AnalogField] = {}
        self._truths: dict[tuple, dict] = {}
        self._keys: dict[int, tuple[Any, tuple]] = {}   # id(scene) -> (scene, its key)

    @property
    def filmed(self) -> int:
        """Analogue fields computed (not counting those handed out again)."""
        return len(self._fields)

    def camera(self, camera: Camera | None = None) -> "FilmedCamera":
        """``camera`` (default ``Camera()``) filming through this film."""
        camera = camera if camera is not None else Camera()
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be a Camera, got {camera!r}")
        if isinstance(camera, FilmedCamera):
            camera = camera.plain
        return FilmedCamera(exposure=camera.exposure, jitter_px=camera.jitter_px,
                            noise=camera.noise, segments=camera.segments, film=self)

    def rig(self, scene, camera: Camera | None = None, **kwargs) -> Rig:
        """A :class:`vme_sim.rig.Rig` on ``scene`` whose camera films through this film;
        ``kwargs`` go to the rig as they are."""
        return Rig(scene, camera=self.camera(camera), **kwargs)

    def _scene_key(self, scene) -> tuple:
        known = self._keys.get(id(scene))
        if known is not None and known[0] is scene:
            return known[1]
        if _by_value(scene):
            key = (type(scene).__name__, json.dumps(scene.params(), sort_keys=True))
        else:
            key = ("object", id(scene))
        self._keys[id(scene)] = (scene, key)       # the scene stays alive, so its id stays its own
        return key

    def render(self, camera: "FilmedCamera", scene, k: int, seed: int) -> AnalogField:
        """Field ``k`` of ``scene`` as ``camera`` delivers it (computed on first use)."""
        # the seed draws only the jitter and the noise (Camera.render's notes)
        drawn = camera.jitter_px > 0 or camera.noise > 0
        key = (camera.plain, self._scene_key(scene), int(k), int(seed) if drawn else None)
        a = self._fields.get(key)
        if a is None:
            a = Camera.render(camera.plain, scene, k, seed)
            self._fields[key] = a
        # each caller gets its own truth, as from a fresh render; the levels are read only
        return replace(a, truth=_copy_truth(a.truth))

    def truth(self, camera: "FilmedCamera", scene, k: int) -> dict:
        """The markers' true centres of field ``k`` (computed on first use)."""
        key = (camera.plain, self._scene_key(scene), int(k))
        t = self._truths.get(key)
        if t is None:
            t = Camera.truth(camera.plain, scene, k)
            self._truths[key] = t
        return _copy_truth(t)


def film_rig(film: "Film | None", scene, camera: Camera | None = None, **kwargs) -> Rig:
    """``film.rig(scene, camera, **kwargs)``, or a plain rig when ``film`` is None."""
    if film is None:
        return Rig(scene, camera=camera, **kwargs)
    return film.rig(scene, camera, **kwargs)


@dataclass(frozen=True)
class FilmedCamera(Camera):
    """A :class:`vme_sim.camera.Camera` whose fields come from a :class:`Film`.

    It films exactly as the plain camera with the same settings (:attr:`plain`), and
    describes itself the same (:meth:`params`).
    """

    film: Film | None = field(default=None, compare=False, repr=False)

    @cached_property
    def plain(self) -> Camera:
        """The camera with the same settings, without the film."""
        return Camera(exposure=self.exposure, jitter_px=self.jitter_px, noise=self.noise,
                      segments=self.segments)

    def render(self, scene, k: int, seed: int = 0) -> AnalogField:
        if self.film is None:
            return super().render(scene, k, seed)
        return self.film.render(self, scene, k, seed)

    def truth(self, scene, k: int) -> dict:
        if self.film is None:
            return super().truth(scene, k)
        return self.film.truth(self, scene, k)
