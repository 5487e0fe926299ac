"""Compiling the fast paths: a cache that cannot be written never fails a run."""

from __future__ import annotations

import importlib.util

import pytest

from vme_sim.jit import compile_cached

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba (the optional fast path) is not installed: "
                                        "pip install '.[fast]'")


def _twice(x):          # compiled in place by the first test
    return _plus_one(x) + _plus_one(x)


def _plus_one(x):
    return x + 1


@needs_numba
def test_a_cache_that_cannot_be_written_compiles_again_without_it():
    """The first warm-up raises OSError as numba's cache write does under ``ulimit -f``:
    the functions are compiled again without the cache, and the kernel gives its answer."""
    import numba
    ns = globals()         # a kernel sees the functions it calls through its module's globals
    calls = []

    def warm_up():
        calls.append(ns["_twice"])
        if len(calls) == 1:
            raise OSError(27, "File too large")
        assert ns["_twice"](3) == 8

    assert compile_cached(numba, ns, ("_plus_one", "_twice"), warm_up) is False
    assert len(calls) == 2 and calls[0] is not calls[1]
    assert all(isinstance(ns[n], numba.core.registry.CPUDispatcher)
               for n in ("_twice", "_plus_one"))
    py = ns["_twice"].py_func                          # compiled from the Python function
    assert py.__name__ == "_twice" and not hasattr(py, "py_func")


@needs_numba
def test_a_second_failure_is_not_swallowed():
    import numba
    ns = {"_plus_one": _plus_one}

    def warm_up():
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        compile_cached(numba, ns, ("_plus_one",), warm_up)


@needs_numba
def test_the_cache_is_kept_when_it_can_be_written():
    import numba
    ns = {"_plus_one": _plus_one}
    assert compile_cached(numba, ns, ("_plus_one",), lambda: ns["_plus_one"](1)) is True
    assert ns["_plus_one"](1) == 2


def test_a_signal_while_compiling_is_delivered_after_it():
    """SIGTERM sent while the kernels compile reaches the program's handler only once they
    are compiled (inside LLVM's callbacks its exception could stop nothing), whichever
    thread of the process the signal is delivered to."""
    import os
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals are held only in the main thread")
    got = []

    class FakeNumba:                   # compile_cached without numba: njit leaves f as it is
        @staticmethod
        def njit(**kw):
            return lambda f: f

    def warm_up():
        os.kill(os.getpid(), signal.SIGTERM)
        got.append("compiled")         # the handler has not run yet

    old = signal.signal(signal.SIGTERM, lambda s, f: got.append("signal"))
    try:
        compile_cached(FakeNumba, {"f": _plus_one}, ("f",), warm_up)
    finally:
        signal.signal(signal.SIGTERM, old)
    assert got == ["compiled", "signal"]
