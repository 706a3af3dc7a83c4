"""Atomic outputs (flowmo.io): the final name holds a whole file or none, with the mode the umask gives a new file."""

import os
import stat

import pytest

from flowmo.io import atomic_dir, atomic_write_bytes, atomic_write_text, new_file_mode


@pytest.fixture
def umask():
    """Set the process's umask for one test, and set it back."""
    saved = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(saved)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("mask, file_mode, dir_mode", [(0o022, 0o644, 0o755), (0o027, 0o640, 0o750),
                                                       (0o002, 0o664, 0o775)])
def test_outputs_get_the_mode_the_umask_gives_a_new_file(tmp_path, umask, mask, file_mode, dir_mode):
    umask(mask)
    assert new_file_mode() == file_mode and new_file_mode(directory=True) == dir_mode
    atomic_write_bytes(tmp_path / "a" / "x.bin", b"1")
    atomic_write_text(tmp_path / "y.txt", "2")
    with atomic_dir(tmp_path / "d") as d:
        (d / "z.npy").write_bytes(b"3")
    assert mode(tmp_path / "a" / "x.bin") == mode(tmp_path / "y.txt") == file_mode
    assert mode(tmp_path / "d") == dir_mode
    plain = tmp_path / "plain.txt"  # what an ordinary open() makes under the same umask
    plain.write_text("4")
    assert mode(plain) == file_mode


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.csv"
    atomic_write_text(target, "old\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom):
        with atomic_dir(tmp_path / "folder") as d:
            (d / "part").write_text("half")
            raise Boom
    assert not (tmp_path / "folder").exists()
    assert target.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]
