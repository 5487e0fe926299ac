"""End-to-end: the built-in gait6 plan tracks the gait scene through the emulated rig."""

import math

import numpy as np
import pytest

from fir.check import worst_case_counts
from fir.plan import load_plan
from fir.program import FirProgram
from vme_sim.costs import CostTable
from vme_sim.rig import Rig
from vme_sim.scene.gait import GaitScene
from vme_sim.scene.trace import TraceScene, record_trace
from vme_sim.video import FIELD_NS

NAMES = ("trochanter", "thigh", "shank", "malleolus", "heel", "metatarsal")
D_ROWS = 10.24       # marker diameter in field lines

# Centre-error bounds (field lines / pixels, Euclidean) with the 40 ms interline exposure.
# The three top markers move slowly and stay round: the Fig. 3 centre is within a pixel or
# so.  The foot's markers are streaks in swing (up to ~30 px of travel per exposure), where
# the chord midpoints miss the exposure-averaged centre by several pixels (paper,
# Discussion); measured on 9,000 fields: max 4.7 (malleolus), 7.1 (heel), 6.0 (metatarsal).
MAX_ERR = {"trochanter": 1.5, "thigh": 1.5, "shank": 1.5,
           "malleolus": 6.0, "heel": 8.0, "metatarsal": 7.0}
RMS_ERR = {"trochanter": 0.5, "thigh": 0.5, "shank": 0.5,
           "malleolus": 1.2, "heel": 2.0, "metatarsal": 1.6}


@pytest.fixture(scope="module")
def records():
    """Ten seconds of a seed-1 gait trace (the acceptance run), analysed by gait6 on the rig."""
    trace = record_trace(GaitScene(seed=1), 500, fine_rate_hz=1000)
    rig = Rig(TraceScene(trace), costs=CostTable(), overrun="abandon")
    return list(rig.run(FirProgram("gait6"), fields=500))


def test_gait6_worst_case_fits_the_field():
    """gait6's static worst case with the paper's costs is under 20 ms."""
    costs = CostTable()
    total = sum(costs.ns(op) * n for op, n in worst_case_counts(load_plan("gait6")).items())
    assert total <= FIELD_NS


def test_no_field_over_budget(records):
    """No field overruns, errs or fails, and none needs more than 20 ms."""
    assert len(records) == 500
    for r in records:
        assert not r.overrun and r.error is None and r.result["failed"] is None, r.field
        assert r.time_used_ns <= FIELD_NS


def test_all_six_markers_found_in_every_field(records):
    """Every field reports all six markers, each nearer its own true centre than any other."""
    for r in records:
        got = r.result["centres"]
        for name in NAMES:
            g = got[name]
            assert g is not None, (r.field, name)
            dist = {m: math.dist(g, r.truth[m]) for m in NAMES}
            assert min(dist, key=dist.get) == name, (r.field, name, g)
            assert dist[name] < D_ROWS, (r.field, name, dist[name])


def test_centre_errors_within_stated_bounds(records):
    """Per-marker rms and max centre errors against the exposure-averaged truth stay in bounds."""
    for name in NAMES:
        e = np.array([math.dist(r.result["centres"][name], r.truth[name]) for r in records])
        assert e.max() <= MAX_ERR[name], (name, e.max())
        assert math.sqrt(np.mean(e ** 2)) <= RMS_ERR[name], name
