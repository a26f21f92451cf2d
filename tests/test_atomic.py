"""Atomic writes honour the umask (files a technician can share) and keep a replaced file's mode."""

import os
import stat

import numpy as np
import pytest

from stereorig.core.atomic import atomic_write_image, atomic_write_text, current_umask

pytestmark = pytest.mark.skipif(os.name != "posix", reason="file modes are POSIX")


@pytest.fixture
def umask():
    old = os.umask(0o022)
    os.umask(old)

    def set_mask(m):
        os.umask(m)
        return m

    yield set_mask
    os.umask(old)


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.mark.parametrize("mask, want", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_get_the_mode_the_umask_gives(tmp_path, umask, mask, want):
    umask(mask)
    assert current_umask() == mask
    atomic_write_text(tmp_path / "calib.yaml", "x")
    atomic_write_image(tmp_path / "left.png", np.zeros((4, 4, 3), np.uint8))
    assert _mode(tmp_path / "calib.yaml") == want and _mode(tmp_path / "left.png") == want
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left


def test_a_replaced_file_keeps_its_mode_and_content_is_replaced_whole(tmp_path, umask):
    umask(0o022)
    p = tmp_path / "report.txt"
    p.write_text("old")
    os.chmod(p, 0o600)
    atomic_write_text(p, "new")
    assert p.read_text() == "new" and _mode(p) == 0o600


def test_a_failed_write_leaves_the_old_file(tmp_path):
    from stereorig.core.atomic import atomic_write_with

    p = tmp_path / "a.bin"
    p.write_bytes(b"old")

    def boom(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write_with(p, boom)
    assert p.read_bytes() == b"old" and not list(tmp_path.glob(".*.tmp"))
