"""Output files are written whole or not at all."""

import os

import pytest

from vme_sim.files import atomic_path, check_writable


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
