"""Compiling the optional fast paths with numba, cached on disk, never failing for the cache.

numba writes a kernel's machine code beside its module (``__pycache__``) the first time
it is compiled.  Where that write fails for a reason numba does not expect -- a limit on
file size (``ulimit -f``), a full disk -- it raises ``OSError`` from the first call, and a
run would fail for its cache.  :func:`compile_cached` then compiles the kernels again
without the cache: slower to start, the same machine code.

A signal that arrives while numba compiles or loads lands inside LLVM's callbacks, where
the exception the program's handler raises cannot stop anything (Python prints it as
ignored, a traceback on stderr, and the compile goes on).  So SIGINT and SIGTERM are only
noted while the kernels are compiled, and handed to the program's handler when they are done.

numba itself is imported on first need (:func:`numba_module`), not with the modules that
hold kernels: it takes about a third of a second, which a process that never compiles (the
command line's help, a run's parent process that hands the work to others) need not spend.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Any, Callable, Iterable, Iterator

__all__ = ["compile_cached", "numba_module"]

_NUMBA: Any = None
_LOOKED = False


def numba_module():
    """The ``numba`` module, imported on the first call, or None if it is not installed (or
    does not import: then the pure-Python paths run, as without it)."""
    global _NUMBA, _LOOKED
    if not _LOOKED:
        _LOOKED = True
        try:
            import numba
        except ImportError:
            numba = None
        _NUMBA = numba
    return _NUMBA


def compile_cached(numba, namespace: dict, names: Iterable[str],
                   warm_up: Callable[[], None]) -> bool:
    """Replace ``namespace[name]`` by its numba-compiled function, for each of ``names``.

    Parameters
    ----------
    numba : module
        The ``numba`` module.
    namespace : dict
        The module's globals: a kernel sees the compiled functions it calls through them.
    names : iterable of str
        The functions to compile (plain Python functions, or dispatchers compiled before).
    warm_up : callable
        Calls the kernels once with the argument types they are always given, so that
        they are compiled (or loaded from the cache) now.

    Returns
    -------
    bool
        Whether the kernels are cached on disk (False: the cache could not be written).
    """
    names = tuple(names)
    with _signals_held():
        return _compile(numba, namespace, names, warm_up)


def _compile(numba, namespace: dict, names: tuple, warm_up: Callable[[], None]) -> bool:
    for cache in (True, False):
        jit = numba.njit(cache=cache, nogil=True)
        for name in names:
            f = namespace[name]
            namespace[name] = jit(getattr(f, "py_func", f))
        try:
            warm_up()
        except OSError:
            if not cache:
                raise
            continue
        return cache
    raise AssertionError("unreachable")  # pragma: no cover


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM noted within the block, handled after it (main thread only).

    The program's handlers are swapped for one that only notes the signal (a blocked signal
    mask would not do: it holds back only the calling thread's signals, and a signal
    delivered to another thread, BLAS's for one, still runs the handler in this one), and
    the first signal noted is handed to the handler that was in place, once it is back.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []
    signums = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.signal(s, lambda signum, frame: noted.append(signum)) for s in signums}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if noted:
            h = old[noted[0]]
            if callable(h):
                h(noted[0], None)
            elif h == signal.SIG_DFL:
                signal.raise_signal(noted[0])
