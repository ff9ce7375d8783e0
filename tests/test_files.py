"""chaosmeas._files: outputs appear whole, with the permissions of any other program's."""

from __future__ import annotations

import os
import stat

import pytest

from chaosmeas._files import atomic_open, atomic_write
from chaosmeas.errors import InputError


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_text_bytes_and_writer_function_get_0644_under_umask_022(tmp_path, umask_022):
    a = atomic_write(tmp_path / "a.txt", "hello\n")
    b = atomic_write(tmp_path / "sub" / "b.bin", b"\x00\x01")
    c = atomic_write(tmp_path / "c.bin", lambda stream: stream.write(b"xyz"))
    assert a.read_text() == "hello\n" and b.read_bytes() == b"\x00\x01"
    assert c.read_bytes() == b"xyz"
    assert {_mode(a), _mode(b), _mode(c)} == {0o644}


def test_mode_follows_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        path = atomic_write(tmp_path / "private.txt", "x")
    finally:
        os.umask(old)
    assert _mode(path) == 0o600


def test_failure_inside_the_block_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path) as stream:
        stream.write("new, half")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_a_folder_is_refused_with_the_option_name(tmp_path):
    with pytest.raises(InputError, match=r"--out .* is a folder"):
        atomic_write(tmp_path, "x", what="--out")
