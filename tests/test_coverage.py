"""The camera's compiled coverage against its numpy reference: the same pictures."""

import numpy as np
import pytest

from vme_sim import camera as cam
from vme_sim.camera import AnalogField, Camera, Shutter, Strobe, FrameTransfer
from vme_sim.coverage import MAX_PIECES, coverage_available
from vme_sim.digimax import Digimax, threshold_lut
from vme_sim.scene.base import Blobs

pytestmark = pytest.mark.skipif(not coverage_available(),
                                reason="the compiled coverage needs numba (pip install "
                                       "'.[fast]') and VME_COMPILED not 0")


def _blas_sums_in_order() -> bool:
    """Whether this machine's float32 matmul adds up to three products in order, each rounded.

    Only then can the reference (``np.matmul``) and the kernel agree to the last bit.
    """
    rng = np.random.default_rng(7)
    for s in range(1, MAX_PIECES + 1):
        w = rng.random((6, 1, s)).astype(np.float32)
        h = rng.random((6, s, 500)).astype(np.float32)
        got = np.matmul(w, h)[:, 0]
        want = w[:, 0, 0, None] * h[:, 0]
        for q in range(1, s):
            want = want + w[:, 0, q, None] * h[:, q]
        if not np.array_equal(got, want):
            return False
    return True


EXACT = _blas_sums_in_order()


def random_blobs(rng, m: int, n: int) -> Blobs:
    """n objects at m instants: random places (some off the field), sizes, tilts, visibility."""
    row = rng.uniform(-30, 540, n) + np.cumsum(rng.normal(0, 15, (m, n)), axis=0)
    col = rng.uniform(-30, 410, n) + np.cumsum(rng.normal(0, 25, (m, n)), axis=0)
    if rng.random() < 0.3:                       # some objects standing still
        still = rng.random(n) < 0.5
        row[:, still] = row[0, still]
        col[:, still] = col[0, still]
    diam = np.broadcast_to(rng.uniform(3, 40, n), (m, n)).copy()
    tilt = np.zeros((m, n))
    axis = np.zeros((m, n))
    if rng.random() < 0.5:
        tilt[:] = rng.uniform(0, 70, n) * (rng.random(n) < 0.6)
        axis[:] = rng.uniform(0, 180, n)
    bright = np.broadcast_to(rng.uniform(0.2, 4.0, n), (m, n)).copy()
    vis = np.ones((m, n), bool)
    if rng.random() < 0.4:
        vis = rng.random((m, n)) < 0.8
    return Blobs(row, col, diam, tilt, axis, bright, vis, tuple(f"o{j}" for j in range(n)))


def both(monkeypatch, b, i0, i1, w, parity, bg):
    fast = cam._render(b, i0, i1, w, parity, None, bg)
    with monkeypatch.context() as mp:
        mp.setattr(cam, "coverage_available", lambda: False)
        ref = cam._render(b, i0, i1, w, parity, None, bg)
    return fast, ref


def same(fast, ref, exact: bool) -> None:
    (out_f, st_f), (out_r, st_r) = fast, ref
    assert len(out_f) == len(out_r)
    for (a0, b0, lf), (a1, b1, lr) in zip(out_f, out_r):
        assert (a0, b0) == (a1, b1)
        assert lf.shape == lr.shape and lf.dtype == lr.dtype == np.float32
        if exact:
            assert np.array_equal(lf, lr)
        else:
            np.testing.assert_allclose(lf, lr, rtol=0, atol=1e-6)
    if st_r is None:
        assert st_f is None
    else:
        assert st_f[1] == st_r[1]


@pytest.mark.parametrize("seed", range(40))
def test_kernel_gives_the_reference_patches(monkeypatch, seed):
    """Random objects over one to three pieces: the patches of the reference, bit for bit here."""
    rng = np.random.default_rng(seed)
    s = int(rng.integers(1, MAX_PIECES + 1))
    n = int(rng.integers(1, 9))
    m = s + 1
    i0 = np.arange(s, dtype=np.intp)
    i1 = i0 + 1
    w = rng.uniform(0.05, 1.0, s)
    b = random_blobs(rng, m, n)
    same(*[x for x in both(monkeypatch, b, i0, i1, w, seed & 1, float(rng.uniform(0, 0.3)))],
         EXACT)


@pytest.mark.parametrize("camera", [Camera(), Camera(exposure=FrameTransfer(), segments=3),
                                    Camera(exposure=Shutter(3_000_000), segments=1),
                                    Camera(exposure=Strobe(25.0))])
def test_stored_fields_are_the_reference_fields(monkeypatch, camera, builtin_scene):
    """The digitised fields of the built-in scene: byte for byte those of the reference here."""
    digi = Digimax()
    for k in (0, 1, 7, 30, 55):
        a = camera.render(builtin_scene, k)
        with monkeypatch.context() as mp:
            mp.setattr(cam, "coverage_available", lambda: False)
            r = camera.render(builtin_scene, k)
        if EXACT:
            assert np.array_equal(digi.digitise(a), digi.digitise(r))
        assert a.truth == r.truth
        np.testing.assert_allclose(a.levels(), r.levels(), rtol=0, atol=1e-6)


def _analog_of(b, i0, i1, w, parity, bg) -> AnalogField:
    patches, stack = cam._render(b, i0, i1, w, parity, None, bg)
    return AnalogField(0, parity, bg, tuple(patches), None, {}, stack)


@pytest.mark.parametrize("seed", range(40))
def test_fields_stored_from_the_coverage_are_the_digitised_patches(monkeypatch, seed):
    """Random objects (some crowded into one merged patch), random tables and backgrounds:
    the kernel's stored field is the Digimax's field of the patches, byte for byte."""
    rng = np.random.default_rng(1000 + seed)
    s = int(rng.integers(1, MAX_PIECES + 1))
    n = int(rng.integers(1, 9))
    i0 = np.arange(s, dtype=np.intp)
    w = rng.uniform(0.05, 1.0, s)
    b = random_blobs(rng, s + 1, n)
    if seed % 3 == 0:                            # crowded: overlapping boxes, merged in chains
        b = Blobs(b.row * 0.1 + 250, b.col * 0.1 + 180, b.diameter, b.tilt_deg,
                  b.tilt_axis_deg, b.brightness, b.visible, b.names)
    bg = float(rng.uniform(0, 0.6))
    parity = seed & 1
    table = (threshold_lut(int(rng.integers(1, 256))) if seed % 2
             else rng.integers(0, 256, 256).astype(np.uint8))
    d = Digimax(lut=table)
    got = d._background(bg)
    assert cam._store(b, i0, i0 + 1, w, parity, bg, d.lut, d._least32, got)
    assert np.array_equal(got, d.digitise(_analog_of(b, i0, i0 + 1, w, parity, bg)))
    if EXACT:
        with monkeypatch.context() as mp:
            mp.setattr(cam, "coverage_available", lambda: False)
            ref = d.digitise(_analog_of(b, i0, i0 + 1, w, parity, bg))
        assert np.array_equal(got, ref)


def test_crowded_objects_are_merged_into_one_patch():
    """The crowded case above does merge: a field where every box overlaps the next."""
    row = np.array([[250.0, 254.0, 258.0]] * 3)
    col = np.array([[180.0, 185.0, 190.0]] * 3)
    ones = np.ones((3, 3))
    b = Blobs(row, col, ones * 16.0, ones * 0.0, ones * 0.0, ones * 3.0, ones > 0,
              ("a", "b", "c"))
    i0 = np.arange(2, dtype=np.intp)
    patches, _ = cam._render(b, i0, i0 + 1, np.array([0.5, 0.5]), 0, None, 0.1)
    assert len(patches) == 1
    d = Digimax()
    got = d._background(0.1)
    assert cam._store(b, i0, i0 + 1, np.array([0.5, 0.5]), 0, 0.1, d.lut, d._least32, got)
    assert np.array_equal(got, d.digitise(_analog_of(b, i0, i0 + 1, np.array([0.5, 0.5]), 0,
                                                     0.1)))
    assert got.any()


@pytest.mark.parametrize("camera", [Camera(), Camera(exposure=Strobe(25.0)),
                                    Camera(exposure=FrameTransfer(), segments=4),
                                    Camera(jitter_px=0.7), Camera(noise=0.05)])
def test_capture_is_digitise_of_render(camera, builtin_scene):
    """Digimax.capture: the field and truth of digitise(render), whichever path serves it."""
    for d in (Digimax(), Digimax(lut=np.arange(256, dtype=np.uint8)[::-1])):
        for k in (0, 1, 7, 30):
            a = camera.render(builtin_scene, k, 3)
            field, truth = d.capture(camera, builtin_scene, k, 3)
            assert np.array_equal(field, d.digitise(a))
            assert truth == a.truth


@pytest.mark.parametrize("seed", range(4))
def test_rig_stores_the_reference_fields_of_random_scenes(monkeypatch, seed):
    """Gait scenes with reflections, a light, hidden and tilted markers: the fields the rig
    stores are those of the numpy reference digitised, and the truth is the same."""
    from vme_sim.rig import Rig
    from vme_sim.scene.disturb import DisturbedScene, Hide, Tilt
    from vme_sim.scene.gait import GaitScene
    rng = np.random.default_rng(seed)
    base = GaitScene(seed=seed)
    names = base.marker_names
    scene = DisturbedScene(base, reflections=int(rng.integers(0, 6)), light=bool(seed & 1),
                           hide=(Hide(names[seed % len(names)], 0.05, 0.3),),
                           tilt=(Tilt(names[(seed + 1) % len(names)], 50.0, 30.0),), seed=seed)
    rig = Rig(scene, digimax=Digimax(threshold=int(rng.integers(60, 200))))
    ks = rng.choice(40, 8, replace=False).tolist()
    got = [rig.render(k) for k in ks]
    truths = [rig.digimax.capture(rig.camera, scene, k)[1] for k in ks]
    with monkeypatch.context() as mp:
        mp.setattr(cam, "coverage_available", lambda: False)
        for k, field, truth in zip(ks, got, truths):
            a = rig.camera.render(scene, k)
            if EXACT:
                assert np.array_equal(field, rig.digimax.digitise(a))
            assert truth == a.truth
