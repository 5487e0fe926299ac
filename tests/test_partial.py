"""A matrix stopped by a bus error or the deadline keeps the markers it had found (3.4, 3.9)."""

import numpy as np

from fir.plan import parse_plan
from fir.port import ArrayPort, PlainPort
from fir.program import FirProgram

from test_centre import draw_markers


def _two_marker_plan():
    """One rectangle, two markers, reaching below the picture, no bounds checks."""
    return parse_plan({
        "name": "two", "defaults": {"order": "raster"},
        "matrix": [{"markers": ["top", "bottom"], "shape": "rectangle", "height": 120,
                    "width": 60, "anchor": "fixed", "offset": [220, 100]}],
    }, "<two>")


def test_bus_error_keeps_marker_found_before():
    """The top marker is found; the scan then leaves the picture: failed, top kept."""
    img = draw_markers([(170, 100)])
    for port in (ArrayPort(img), PlainPort(ArrayPort(img))):
        res = FirProgram(_two_marker_plan())(port, None)
        assert res["failed"] is not None and res["failed"].startswith("bus error")
        assert res["centres"]["bottom"] is None
        top = res["centres"]["top"]
        assert top is not None and abs(top[0] - 170) <= 1 and abs(top[1] - 100) <= 1


def test_systematic_deadline_keeps_markers_found_before():
    """On the rig the systematic scan runs out of time but keeps the markers it had centred."""
    from vme_sim.costs import CostTable
    from vme_sim.rig import Rig
    from vme_sim.scene.gait import GaitScene

    rig = Rig(GaitScene(seed=2), costs=CostTable(), overrun="abandon", seed=2)
    records = list(rig.run(FirProgram("gait6", strategy="systematic"), 3))
    for rec in records:
        assert rec.result["failed"] == "deadline"
        got = rec.result["centres"]["trochanter"]
        true = rec.truth["trochanter"]
        assert got is not None and np.hypot(got[0] - true[0], got[1] - true[1]) < 5
