"""Output files are written whole or not at all."""

import os

import pytest

from vme_sim.files import atomic_path, atomic_paths, check_writable


def test_atomic_path_renames_on_success(tmp_path):
    """A successful write appears under the final name, with no temporary left."""
    out = tmp_path / "a.txt"
    with atomic_path(out) as tmp:
        tmp.write_text("hello")
        assert not out.exists()
    assert out.read_text() == "hello"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_atomic_path_keeps_old_file_on_error(tmp_path):
    """An error while writing leaves the user's previous file untouched and no temporary."""
    out = tmp_path / "a.txt"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_atomic_paths_writes_both_or_neither(tmp_path, monkeypatch):
    """Two files written together: both appear, or on an error or a failed rename neither."""
    a, b = tmp_path / "a.trc", tmp_path / "a.trc.reasons.csv"
    with atomic_paths(a, b) as (ta, tb):
        ta.write_text("A")
        tb.write_text("B")
        assert not a.exists() and not b.exists()
    assert a.read_text() == "A" and b.read_text() == "B"
    a.unlink()
    b.unlink()
    with pytest.raises(RuntimeError):
        with atomic_paths(a, b) as (ta, tb):
            ta.write_text("A")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    real = os.replace

    def second_fails(src, dst):
        if str(dst) == str(b):
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", second_fails)
    with pytest.raises(OSError):
        with atomic_paths(a, b) as (ta, tb):
            ta.write_text("A")
            tb.write_text("B")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="distinct"):
        with atomic_paths(a, tmp_path / "." / "a.trc"):
            pass


def test_atomic_path_mode_is_not_private(tmp_path):
    """A new file gets the umask's mode, a replaced file keeps its own."""
    out = tmp_path / "b.txt"
    with atomic_path(out) as tmp:
        tmp.write_text("x")
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    out.chmod(0o640)
    with atomic_path(out) as tmp:
        tmp.write_text("y")
    assert out.stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("make", ["missing-folder", "folder"])
def test_check_writable_refuses(tmp_path, make):
    """A path in a missing folder, or a folder itself, is refused with its name."""
    path = tmp_path / "nope" / "x.txt" if make == "missing-folder" else tmp_path
    with pytest.raises(ValueError, match=str(path.name)):
        check_writable(path)


def test_same_file_sees_links_and_spellings(tmp_path):
    """Another spelling, a symbolic link and a hard link are the same file; a copy is not."""
    from vme_sim.files import same_file
    a = tmp_path / "a.npz"
    a.write_bytes(b"x")
    (tmp_path / "sub").mkdir()
    os.symlink(a, tmp_path / "sym")
    os.link(a, tmp_path / "hard")
    (tmp_path / "copy").write_bytes(b"x")
    assert same_file(a, tmp_path / "sub" / ".." / "a.npz")
    assert same_file(tmp_path / "sym", a) and same_file(tmp_path / "hard", a)
    assert not same_file(tmp_path / "copy", a) and not same_file(tmp_path / "absent", a)


@pytest.mark.parametrize("replace", [True, False])
def test_atomic_dir(tmp_path, replace):
    """A folder appears whole on success (replacing, or merging into, the old one); an error
    leaves the old folder as it was and no temporary folder."""
    from vme_sim.files import atomic_dir
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.png").write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_dir(out, replace=replace) as tmp:
            (tmp / "new.png").write_bytes(b"new")
            raise RuntimeError("stopped")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == ["old.png"]
    with atomic_dir(out, replace=replace) as tmp:
        (tmp / "new.png").write_bytes(b"new")
    assert sorted(p.name for p in out.iterdir()) == (["new.png"] if replace else
                                                     ["new.png", "old.png"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_signal_swallowed_on_the_way_still_stops_the_rename(tmp_path):
    """If the Stopped a signal raised is swallowed (as Python drops an exception raised in a
    destructor), atomic_path still refuses to rename: the old file stays."""
    import signal
    from vme_sim.files import Stopped, stop_on_signals
    out = tmp_path / "a.gif"
    out.write_bytes(b"old")
    with stop_on_signals():
        with pytest.raises(Stopped):
            with atomic_path(out) as tmp:
                tmp.write_bytes(b"new")
                try:
                    os.kill(os.getpid(), signal.SIGTERM)
                except Stopped:
                    pass   # swallowed
    assert out.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["a.gif"]


def test_read_npy_refuses_before_reading(tmp_path):
    """read_npy lets the check refuse what the header declares; no data are read for it."""
    import io
    import numpy as np
    from vme_sim.files import read_npy
    buf = io.BytesIO()
    np.save(buf, np.arange(6.0).reshape(2, 3))
    seen = []

    def check(dtype, shape):
        seen.append((dtype.str, shape))
    buf.seek(0)
    assert read_npy(buf, check).tolist() == [[0, 1, 2], [3, 4, 5]]
    assert seen == [("<f8", (2, 3))]
    buf.seek(0)
    pos = []

    def refuse(dtype, shape):
        pos.append(buf.tell())
        raise ValueError("no")
    with pytest.raises(ValueError, match="no"):
        read_npy(buf, refuse)
    assert buf.tell() == pos[0] == 128        # stopped right after the header
