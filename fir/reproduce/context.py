"""What every experiment of the reproduction is given."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from vme_sim.camera import Camera
from vme_sim.costs import CostTable
from vme_sim.rig import Rig

from .film import Film

__all__ = ["Context"]

log = logging.getLogger(__name__)


@dataclass
class Context:
    """Settings shared by the experiments of one reproduction run.

    Attributes
    ----------
    costs : CostTable
        The host's cost table; every figure that depends on time comes from it.
    out_dir : Path
        Where figures are written (PNG).
    quick : bool
        Smaller samples and shorter traces (the ``--quick`` run, under a minute).
    seed : int
        Seed of every random draw of the run.
    say : callable
        ``say(text)`` reports progress to the user (stderr in the CLI).
    figures : dict of str to str
        File name -> caption of every figure written so far, in order.
    scene : dict
        Parameters of the scenes used, for results.json.
    film : Film
        The fields filmed so far in this process (:mod:`fir.reproduce.film`), shared by the
        rigs :meth:`rig` builds; a new one by default.
    parts : dict
        Parts of a split experiment already computed elsewhere, by key (see :meth:`part`);
        empty by default, when the experiment computes each part itself.
    """

    costs: CostTable
    out_dir: Path
    quick: bool = False
    seed: int = 1
    say: Callable[[str], None] = field(default=lambda text: None)
    figures: dict[str, str] = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    film: Film = field(default_factory=Film, repr=False)
    parts: dict = field(default_factory=dict, repr=False)

    def rig(self, scene, camera: Camera | None = None, **kwargs) -> Rig:
        """A :class:`vme_sim.rig.Rig` filming ``scene`` through :attr:`film`, with the run's
        cost table and seed unless ``kwargs`` say otherwise (see :meth:`Film.rig`)."""
        kwargs.setdefault("costs", self.costs)
        kwargs.setdefault("seed", self.seed)
        return self.film.rig(scene, camera, **kwargs)

    def part(self, key: str, compute: Callable[["Context", str], Any]) -> Any:
        """Part ``key`` of a split experiment: from :attr:`parts` when it was computed there,
        else ``compute(self, key)``.

        An experiment split into parts (a module with ``parts(ctx)`` and ``part(ctx, key)``)
        asks for each of them through this method, so that it gives the same results whether
        the runner computed its parts on other processes or not.  A part depends only on the
        run's settings and its key, and writes no figure and no scene.
        """
        if key in self.parts:
            return self.parts[key]
        return compute(self, key)

    def figure_path(self, name: str, caption: str) -> Path:
        """Path for figure ``name`` (a PNG file name) in the output folder.

        ``caption`` is one or two sentences that say what the figure shows and
        how to read it; the report prints it under the figure.
        """
        if not name.endswith(".png") or "/" in name:
            raise ValueError(f"figure name must be a plain .png file name, got {name!r}")
        self.figures[name] = caption
        return self.out_dir / name

    def pick(self, full, quick):
        """``quick`` in a quick run, ``full`` otherwise."""
        return quick if self.quick else full
