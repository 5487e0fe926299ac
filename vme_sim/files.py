"""Writing output files so that a user never finds one half-written.

:func:`atomic_path` and :func:`atomic_dir` write beside the target and rename onto it only when
everything succeeded; on any exception (an error, a full disk, a file-size limit, a signal) the
temporary file or folder is removed and the target is left as it was.

:func:`stop_on_signals` turns SIGINT and SIGTERM into a :class:`Stopped` exception, so that a
program stopped from outside unwinds like one that failed: every temporary file is removed.
The signal is also remembered, and :func:`atomic_path` and :func:`atomic_dir` refuse to rename
after one arrived even if the exception was swallowed on the way (an exception raised inside a
destructor or a callback of a library is printed and dropped by Python).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import BinaryIO, Callable, Iterator

import numpy as np

__all__ = ["atomic_path", "atomic_paths", "atomic_dir", "check_writable", "same_file", "Stopped",
           "stop_on_signals", "check_stopped", "read_npy"]


class Stopped(BaseException):
    """A signal asked the program to stop (a BaseException, like KeyboardInterrupt).

    Attributes
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``); the conventional exit code is
        ``128 + signum``.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


_stopped: list[int] = []     # the signals received inside stop_on_signals (normally 0 or 1)


def check_stopped() -> None:
    """Raise :class:`Stopped` again if a signal arrived inside :func:`stop_on_signals`."""
    if _stopped:
        raise Stopped(_stopped[0])


@contextlib.contextmanager
def stop_on_signals(signums=(signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`Stopped` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        _stopped.append(signum)
        raise Stopped(signum)

    old = {s: signal.signal(s, handler) for s in signums}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _stopped.clear()


def check_writable(path: str | os.PathLike) -> Path:
    """Refuse early, with a clear message, an output path that cannot be written.

    Raises
    ------
    ValueError
        If the folder does not exist, is not a folder, or the path is a folder, a device
        or a pipe.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ValueError(f"{p}: is a folder, not a file")
    if p.exists() and not p.is_file():
        # a device or a pipe: renaming a new file onto it would replace it (/dev/null!)
        raise ValueError(f"{p}: is not a regular file (a device or a pipe)")
    if not parent.is_dir():
        raise ValueError(f"{p}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"{p}: folder {parent} is not writable")
    return p


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True if ``a`` and ``b`` are the same file: the same resolved path, or the same inode
    (a hard link, a symbolic link, another spelling of the path)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.resolve() == pb.resolve():
            return True
        return os.path.samefile(pa, pb)
    except (OSError, ValueError):
        return False


def _umask_mode(base: int) -> int:
    umask = os.umask(0)
    os.umask(umask)
    return base & ~umask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is left as it
    was (absent, or the user's previous file).

    Raises
    ------
    ValueError
        From :func:`check_writable`.
    OSError
        If the temporary file cannot be made or written (its ``filename`` is ``path``).
    """
    final = check_writable(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.",
                                   suffix=suffix or final.suffix or ".tmp",
                                   dir=final.parent if str(final.parent) else ".")
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(final)) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp makes the file private (0600); give it the mode a plain open() would, or
        # the mode of the file it replaces.
        try:
            mode = final.stat().st_mode & 0o777
        except FileNotFoundError:
            mode = _umask_mode(0o666)
        os.chmod(tmp_path, mode)
        yield tmp_path
        check_stopped()
        os.replace(tmp_path, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike) -> Iterator[tuple[Path, ...]]:
    """Yield temporary paths beside ``paths``; on success rename every one onto its path.

    Files that belong together (a marker file and its companion) are written both or
    neither: on any exception every temporary file is removed and every path is left as it
    was, and if a rename fails the files already renamed are removed again, so no new file
    stands without its companions.

    Raises
    ------
    ValueError
        From :func:`check_writable`, or for fewer than one path or twice the same path.
    OSError
        As :func:`atomic_path`.
    """
    if not paths:
        raise ValueError("paths must name at least one file, got none")
    finals = [check_writable(p) for p in paths]
    if len({str(f.resolve()) for f in finals}) != len(finals):
        raise ValueError(f"paths must be distinct files, got {[str(p) for p in paths]}")
    with contextlib.ExitStack() as stack:
        # each atomic_path renames when its block ends; end them by hand, in order, instead
        managers = [atomic_path(p) for p in finals]
        tmps = tuple(stack.enter_context(m) for m in managers)
        yield tmps
        check_stopped()
        stack.pop_all()
    done: list[Path] = []
    try:
        for m, final in zip(managers, finals):
            m.__exit__(None, None, None)
            done.append(final)
    except BaseException:
        for m in managers[len(done) + 1:]:
            with contextlib.suppress(BaseException):
                m.__exit__(RuntimeError, RuntimeError("an earlier rename failed"), None)
        for f in done:
            with contextlib.suppress(FileNotFoundError):
                f.unlink()
        raise


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike, *, replace: bool = True) -> Iterator[Path]:
    """Yield a hidden temporary folder beside ``path``; on success it becomes ``path``.

    With ``replace`` the folder takes the place of ``path`` whole (an old folder there is
    removed); without, its files are moved into ``path`` (made if absent), replacing files
    of the same names and keeping the others.  On any exception the temporary folder is
    removed and ``path`` is left as it was.

    Raises
    ------
    OSError
        If the temporary folder cannot be made (its ``filename`` is ``path``).
    """
    final = Path(path)
    parent = final.parent if str(final.parent) else Path(".")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(final)) from None
    try:
        os.chmod(tmp, _umask_mode(0o777))
        yield tmp
        check_stopped()
        if not final.is_dir():
            os.replace(tmp, final)
        elif replace:
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".old", dir=parent))
            os.rmdir(old)
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            for entry in sorted(tmp.iterdir()):
                os.replace(entry, final / entry.name)
            os.rmdir(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def read_npy(fh: BinaryIO, check: Callable[[np.dtype, tuple[int, ...]], None]) -> np.ndarray:
    """Read one ``.npy`` array from ``fh``, letting ``check`` refuse it before its data are read.

    ``check(dtype, shape)`` sees what the array's header declares and raises ValueError for
    anything unexpected (a dtype, a shape, a size); only then are the declared bytes read, so
    a header that claims a huge array costs nothing.  Object arrays (pickles) are refused.

    Raises
    ------
    ValueError
        For a file that is not ``.npy``, an object dtype, a refusal of ``check``, or fewer
        bytes than the header declares.
    """
    from numpy.lib import format as npformat
    try:
        version = npformat.read_magic(fh)
        read_header = (npformat.read_array_header_1_0 if version == (1, 0)
                       else npformat.read_array_header_2_0)
        shape, fortran, dtype = read_header(fh)
    except (ValueError, OSError, EOFError, SyntaxError) as exc:
        raise ValueError(f"not a .npy array ({exc})") from None
    if dtype.hasobject:
        raise ValueError("holds Python objects (a pickle), not numbers")
    check(dtype, tuple(shape))
    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
    data = bytearray(fh.read(nbytes))
    if len(data) != nbytes:
        raise ValueError(f"truncated: {len(data)} of {nbytes} bytes")
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
