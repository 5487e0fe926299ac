"""Tests of the geometry reproductions: matrix spacing, search matrices, rotated markers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fir.lattice import Lattice
from fir.matrix import Rectangle, build_matrix
from fir.port import ArrayPort
from fir.reproduce import matrices, rotation, spacing
from fir.search import run_plan
from vme_sim.costs import CostTable


# -- spacing (claim 2) --------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweep():
    return spacing.measure([0.5, 0.7, 0.8, 1.0], n_fields=8, seed=3, continuous_n=2000)


def test_no_miss_at_half_diameter(sweep):
    """No digitised marker escapes a lattice at d/2, of either kind, in 320 placements."""
    assert sweep["placements"] == 8 * len(spacing.tile_centres())
    assert sweep["square"]["misses"][0] == 0 and sweep["hexagonal"]["misses"][0] == 0


def test_misses_above_the_limit(sweep):
    """At 0.8 d and 1.0 d the square lattice misses some markers; more at 1.0 d."""
    m = sweep["square"]["misses"]
    assert 0 < m[2] < m[3]


def test_sampled_misses_never_contradict_the_exact_test(sweep):
    """Where fir's covering-radius test guarantees a hit, no sampled marker is missed."""
    for kind in spacing.KINDS:
        for miss, ok in zip(sweep[kind]["misses"], sweep[kind]["guaranteed"]):
            assert not (ok and miss)


def test_whole_pixel_limit_of_the_square_lattice():
    """fir's square lattice stays safe up to nominal 8/10.24 = 0.78125 d, beyond 1/sqrt(2)."""
    limit = spacing.guarantee_limit("square", lo=0.70, hi=0.85)
    assert limit == pytest.approx(0.78125)


def test_marker_between_four_points_is_missed():
    """A marker centred between four points 8 lines x 9 px apart holds none of them (Fig. 5)."""
    lat = Lattice(8, 9, 0)
    centre = np.array([[100 + 4.0, 200 + 4.5]])
    img = spacing.digitise_markers(centre)
    assert spacing.lattice_misses(img, centre, lat, np.array([[100, 200]]))[0]
    lat7 = Lattice(7, 8, 0)
    centre7 = np.array([[100 + 3.5, 200 + 4.0]])
    img7 = spacing.digitise_markers(centre7)
    assert not spacing.lattice_misses(img7, centre7, lat7, np.array([[100, 200]]))[0]


def _misses_or_error(f, *args):
    try:
        return f(*args).tolist()
    except IndexError as exc:
        return ("IndexError", str(exc))


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12), row_step=st.integers(1, 12),
       col_step=st.integers(1, 14), shear=st.integers(0, 13), near_edge=st.booleans(),
       grid=st.sampled_from([1, 2, 4, 2**30]))
def test_lattice_misses_all_at_once_is_the_scan_marker_by_marker(seed, n, row_step, col_step,
                                                                 shear, near_edge, grid):
    """The markers' boxes read all at once give the per-marker scans' answers, and the same
    error where a box reaches off the picture before a white point."""
    rng = np.random.default_rng(seed)
    lat = Lattice(row_step, col_step, shear)
    lo, hi = ((-3.0, 259.0), (-3.0, 387.0)) if near_edge else ((20.0, 236.0), (20.0, 364.0))
    centres = np.stack([rng.uniform(*lo, n), rng.uniform(*hi, n)], axis=1)
    centres = np.round(centres * grid) / grid       # boxes' edges on whole pixels too
    img = spacing.digitise_markers(np.clip(centres, 8, [248, 376]))
    img[rng.random(img.shape) < 0.01] = 255                      # some white off the markers
    origins = np.stack([rng.integers(0, row_step, n), rng.integers(0, col_step, n)], axis=1)
    assert (_misses_or_error(spacing.lattice_misses, img, centres, lat, origins)
            == _misses_or_error(spacing._scanned_misses, img, centres, lat, origins))


def test_continuous_model_limits():
    """The continuous model misses nothing below 1/sqrt(2) (square) and sqrt(3)/2 (hex)."""
    rng = np.random.default_rng(0)
    assert spacing.continuous_miss_fraction("square", 0.70, 5000, rng) == 0
    assert spacing.continuous_miss_fraction("hexagonal", 0.86, 5000, rng) == 0
    assert spacing.continuous_miss_fraction("square", 0.9, 5000, rng) > 0.05


# -- matrices (claim 4) ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def fields():
    return matrices.gait_fields(12, seed=2)


def test_arc_verdict_flips_with_the_arc_point_cost():
    """The arc wins when arc points are free and loses when they are dear; break-even in between."""
    free = matrices.arc_comparison(CostTable.parse("arc_point=0"))
    dear = matrices.arc_comparison(CostTable.parse("arc_point=1"))
    assert not free["straight_faster"] and dear["straight_faster"]
    s = free["best_straight"]
    be = free[s]["break_even_arc_point_ns"]
    n_arc, n_s = free["arc"]["points"], free[s]["points"]
    assert be == pytest.approx(100_000 * (n_s - n_arc) / n_arc)
    just_above = matrices.arc_comparison(CostTable(arc_point_ns=int(be) + 1))
    just_below = matrices.arc_comparison(CostTable(arc_point_ns=int(be) - 1))
    assert just_above["straight_faster"] and not just_below["straight_faster"]


def test_arc_worst_case_prices_every_point():
    """The arc's worst case is n probes, n arc points and one centre, exactly."""
    c = CostTable()
    a = matrices.arc_comparison(c)
    n = a["arc"]["points"]
    assert a["arc"]["worst_ns"] == n * (c.probe_ns + c.arc_point_ns) + c.centre_ns


def test_helper_reduces_points_for_hip_to_ankle():
    """Via the shank marker as helper the malleolus needs fewer points than with one big matrix."""
    hp = matrices.helper_plans(1)
    pts = {k: sum(s.matrix.n_points for s in p.matrices[1:]) for k, p in hp.items()}
    assert pts["helper"] < pts["big"]
    assert hp["helper"].matrices[1].helper and not hp["centred"].matrices[1].helper
    c = CostTable()
    assert matrices.worst_ns(hp["helper"], c) < matrices.worst_ns(hp["big"], c)


def test_middle_out_mean_below_raster_on_centred_markers():
    """Markers spread around a rectangle's middle are found in fewer probes scanning middle-out."""
    rng = np.random.default_rng(5)
    lat = Lattice(5, 5, 0)
    shape = Rectangle(30, 30)
    tiles = np.asarray(spacing.tile_centres(), dtype=float)
    centres = tiles + np.clip(rng.normal(0, 4, tiles.shape), -9, 9)
    img = spacing.digitise_markers(centres)
    means = {}
    for order in ("middle", "raster"):
        m = build_matrix(shape, lat, order)
        port = ArrayPort(img)
        probes = []
        for r, c in tiles.astype(int):
            i = port.scan(*m.place(int(r), int(c)))
            assert i >= 0
            probes.append(i + 1)
        means[order] = np.mean(probes)
    assert means["middle"] < means["raster"]


def test_order_comparison_on_gait_fields(fields):
    """On gait fields gait6 needs fewer probes middle-out; the static worst case is the same."""
    oc = matrices.order_comparison(fields, CostTable())
    assert oc["middle"]["field_mean_probes"] < oc["raster"]["field_mean_probes"]
    assert oc["middle"]["worst_ns"] == oc["raster"]["worst_ns"]
    assert oc["middle"]["points"] == oc["raster"]["points"]


def test_bounds_checks_cost_exactly_one_check_a_point():
    """On an empty field gait6 with checks costs n_points x bounds_check more, exactly."""
    c = CostTable()
    plain = matrices.load_plan("gait6")
    checked = matrices._with_defaults("gait6", bounds_check=True)
    empty = np.zeros((256, 384), np.uint8)
    p0, p1 = ArrayPort(empty), ArrayPort(empty)
    run_plan(p0, plain)
    run_plan(p1, checked)
    n = plain.matrices[0].matrix.n_points          # only the fixed first matrix can be placed
    assert p1.counts["bounds_check"] == n
    assert matrices.price_ns(p1.counts, c) - matrices.price_ns(p0.counts, c) == n * c.bounds_check_ns
    bc_plan = sum(s.matrix.n_points for s in plain.matrices)
    added = matrices.worst_ns(checked, c) - matrices.worst_ns(plain, c)
    assert added == (bc_plan + 6 * 6) * c.bounds_check_ns


def test_off_picture_is_a_failed_field_not_a_crash(fields):
    """Without checks the shifted field ends in a bus error on the host; with them it completes."""
    bc = matrices.bounds_comparison(fields, CostTable())
    demo = matrices._edge_demo(fields, bc["plans"], CostTable())
    assert demo["failed_without"].startswith("bus error")
    assert demo["failed_with"] is None
    assert "trochanter" in demo["found_without"]


def test_host_time_equals_priced_counts(fields):
    """The emulated host's clock charges exactly the operations ArrayPort counts, priced."""
    c = CostTable.parse("probe=0.07,centre=0.3,exclusion_check=0.01")
    plan = matrices.load_plan("gait6")
    img = fields.images[3]
    _, hport = matrices.host_run(plan, img, c)
    aport = ArrayPort(img)
    run_plan(aport, plan)
    assert hport.elapsed_ns == matrices.price_ns(aport.counts, c)


def test_exclusion_worst_case_counts():
    """gait6's two-marker foot matrix of n points, excluding k earlier markers, costs n*k + n - 1 checks.

    Every point may be white and is tested against the k excluded earlier markers; every point
    after the first marker is also tested against that marker's area.
    """
    from fir.check import worst_case_counts
    plan = matrices.load_plan("gait6")
    foot = next(s for s in plan.matrices if len(s.markers) == 2)
    n, k = foot.matrix.n_points, len(foot.exclude)
    assert worst_case_counts(plan)["exclusion_check"] == n * k + (n - 1)


# -- rotation (claim 5) ------------------------------------------------------------------------

def test_no_error_on_horizontal_or_vertical_axis():
    """The continuous construction is exact for axes at 0 and 90 degrees, at any tilt."""
    for t in (10, 30, 45, 60):
        assert rotation.continuous_worst_error(t, 0)[0] < 1e-12
        assert rotation.continuous_worst_error(t, 90)[0] < 1e-12


def test_error_largest_near_45_degrees():
    """The worst axis lies within a few degrees of 45 and the error grows with tilt."""
    axes = np.arange(0, 91, 1.0)
    g = rotation.continuous_grid([20, 30, 45, 60], axes)
    for row in g:
        assert 43 <= axes[row.argmax()] <= 50
    assert np.all(np.diff(g.max(axis=1)) > 0)


def test_closed_form_matches_brute_force_chords():
    """The closed form equals chords intersected numerically on the ellipse for many P."""
    tilt, axis = 40.0, 30.0
    a, m = rotation.ellipse_form(tilt, axis)

    def chord_mid(fixed, along_row):
        # solve q^T A q = 1 on a line; returns the midpoint coordinate along the line
        if along_row:   # vertical line col = fixed: a_rr r^2 + 2 a_rc r c + a_cc c^2 = 1
            co = [a[0, 0], 2 * a[0, 1] * fixed, a[1, 1] * fixed ** 2 - 1]
        else:           # horizontal line row = fixed
            co = [a[1, 1], 2 * a[0, 1] * fixed, a[0, 0] * fixed ** 2 - 1]
        roots = np.roots(co)
        assert np.all(np.isreal(roots))
        return float(np.real(roots).mean())

    for py in np.linspace(-0.99, 0.99, 9) * math.sqrt(m[0, 0]):
        mc = chord_mid(py, False)
        mr = chord_mid(mc, True)
        cc = chord_mid(mr, False)
        got = rotation.chord_construction(tilt, axis, py)
        assert got == pytest.approx((mr, cc), abs=1e-12)


def test_paper_percentages_match_the_radius():
    """At 45 deg the worst error is about 5 % of d (10 % of d/2); at 30 deg under 1 % of d."""
    axes = np.arange(0, 91, 1.0)
    w30 = rotation.continuous_grid([30], axes).max()
    w45 = rotation.continuous_grid([45], axes).max()
    assert w30 < 0.01 and 2 * w30 < 0.02
    assert 0.050 < w45 < 0.052


def test_pixel_centre_exact_for_untilted_marker_on_pixel_centre():
    """An untilted marker centred on a pixel is found from every white pixel within half a line."""
    c = np.array([[100.0, 200.0]])
    e = rotation.pixel_errors(0.0, 0.0, c)
    assert e[0] <= 1.0 / spacing.MARKER_FRAME_LINES + 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), tilt=st.floats(0, 70), axis=st.floats(0, 90),
       noise=st.sampled_from([0.0, 0.02, 0.1]), bars=st.integers(0, 8))
def test_chord_errors_from_one_pixel_a_run_are_those_from_every_pixel(seed, tilt, axis, noise,
                                                                      bars):
    """Finding the centre once for each short closed run gives every marker the worst error
    found from every one of its pixels, on tilted markers with noise and long bars."""
    rng = np.random.default_rng(seed)
    tiles = np.asarray(spacing.tile_centres(), dtype=float)
    edge = tiles[(tiles[:, 1] < 40) | (tiles[:, 1] > 344)]     # windows near the side edges
    centres = np.concatenate([tiles[rng.choice(len(tiles), 3, replace=False)],
                              edge[rng.choice(len(edge), 1)]]) + rng.uniform(0.0, 1.0, (4, 2))
    img = spacing.digitise_markers(centres, tilt, axis)
    img[rng.random(img.shape) < noise] = 255
    for _ in range(bars):       # runs up to past the run limit through a window, some to an edge
        k = int(rng.integers(0, 4))
        r, c = int(centres[k, 0]) + int(rng.integers(-20, 21)), int(centres[k, 1])
        img[r, max(c - int(rng.integers(0, 40)), 0):c + int(rng.integers(0, 40))] = 255

    def worst(every_pixel):
        try:
            return rotation._worst_errors(img, centres, every_pixel).tolist()
        except IndexError as exc:               # a chord run off the picture
            return ("IndexError", str(exc))

    assert worst(False) == worst(True)


def test_chord_errors_of_a_run_longer_than_the_limit_from_every_pixel():
    """A closed run longer than the horizontal run limit is followed from each of its pixels:
    its worst chord centre is one no single pixel of it gives."""
    c = np.array([[100.3, 200.6]])
    img = spacing.digitise_markers(c)
    img[115, 185:225] = 255                     # 40 pixels, black at both ends; the limit is 24
    every = rotation._worst_errors(img, c, every_pixel=True)
    assert rotation._worst_errors(img, c).tolist() == every.tolist()
    img[115, 185:205] = 0                       # the 20 pixels left share their chords
    assert rotation._worst_errors(img, c).tolist() == rotation._worst_errors(
        img, c, every_pixel=True).tolist()


def test_bad_angles_refused():
    """A tilt outside [0, 90) is refused naming the parameter."""
    with pytest.raises(ValueError, match="tilt_deg"):
        rotation.ellipse_form(90, 0)
    with pytest.raises(ValueError, match="p_row"):
        rotation.chord_construction(30, 45, 1.0)
