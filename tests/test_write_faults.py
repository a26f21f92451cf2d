"""Faults that lose nothing (issue 25 §7): a full disk or a read-only folder meets every write path
with one sentence naming the folder, what was kept and what to do, and nothing half-written left
behind. The write is made to fail (os.write / mkstemp raising ENOSPC / EROFS / EACCES); the
capture is also run on a real 3 MB tmpfs (a user+mount namespace: `unshare -r -m`)."""

import errno
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from stereorig.core.atomic import atomic_write_bytes, atomic_write_files, staged_folder
from stereorig.core.errors import StereorigError, WriteError


def _fail_writes_after(monkeypatch, n: int, err=errno.ENOSPC):
    real, calls = os.write, []

    def write(fd, data):
        calls.append(1)
        if len(calls) > n:
            raise OSError(err, os.strerror(err))
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)
    return calls


def _leftovers(folder):
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp") or p.name.startswith(".staged.")]


@pytest.mark.parametrize(
    "err, words",
    [
        (errno.ENOSPC, "the disk is full; free some space on that disk"),
        (errno.EROFS, "the folder is on a read-only disk; choose a folder"),
        (errno.EACCES, "this user may not write there; choose a folder you can write to"),
    ],
)
def test_a_failed_write_is_one_sentence_and_leaves_the_old_file(tmp_path, monkeypatch, err, words):
    target = tmp_path / "out" / "a.bin"
    atomic_write_bytes(target, b"old")
    _fail_writes_after(monkeypatch, 0, err)
    with pytest.raises(WriteError) as e:
        atomic_write_bytes(target, b"new content")
    assert str(e.value).startswith(f"cannot write in {tmp_path / 'out'}: {words}")
    assert isinstance(e.value, StereorigError) and e.value.errno == err
    assert target.read_bytes() == b"old" and not _leftovers(tmp_path)


def test_a_read_only_folder_fails_at_the_temporary_file(tmp_path, monkeypatch):
    def mkstemp(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    with pytest.raises(WriteError, match="read-only disk"):
        atomic_write_bytes(tmp_path / "x.bin", b"1")
    assert not (tmp_path / "x.bin").exists()


def test_several_files_are_written_all_or_nothing(tmp_path, monkeypatch):
    _fail_writes_after(monkeypatch, 1)  # the first file's bytes go through, the second's do not
    with pytest.raises(WriteError, match="disk is full"):
        atomic_write_files({tmp_path / "l.png": b"left", tmp_path / "r.png": b"right"})
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    with pytest.raises(RuntimeError):
        with staged_folder(tmp_path / "scene") as st:
            atomic_write_bytes(st / "a", b"1")
            raise RuntimeError("the writer failed")
    assert list((tmp_path / "scene").iterdir()) == []


def test_a_capture_into_a_full_disk_keeps_whole_pairs_and_says_so(tmp_path, board_rig_frames, monkeypatch):
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.session import Session

    _, frames = board_rig_frames
    s = Session.create(tmp_path / "s", parse_board_spec("checkerboard:9x6:30"))
    kept = 0
    for f in frames[:6]:
        if s.add_pair(f.left, f.right, check_quality=False).accepted:
            kept += 1
        if kept == 2:
            break
    assert kept == 2
    f = frames[6]
    _fail_writes_after(monkeypatch, 1)  # left/03.png is written, right/03.png meets the full disk
    with pytest.raises(WriteError) as e:
        s.add_pair(f.left, f.right, check_quality=False)
    monkeypatch.undo()
    assert str(e.value).startswith(
        f"cannot write in {tmp_path / 's' / 'right'}: the disk is full; 2 pairs kept in"
    )
    assert "capture into it again to go on" in str(e.value)
    assert sorted(p.name for p in (tmp_path / "s" / "left").iterdir()) == ["01.png", "02.png"]
    assert sorted(p.name for p in (tmp_path / "s" / "right").iterdir()) == ["01.png", "02.png"]
    assert len(Session.open(tmp_path / "s").pairs) == 2 and not _leftovers(tmp_path)
    # the manifest write failing drops the pair's images too (the manifest stays at 2 pairs)
    real_replace, calls = os.replace, []

    def replace(a, b):
        calls.append(b)
        if str(b).endswith("session.json"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(a, b)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(WriteError, match="2 pairs kept"):
        s.add_pair(f.left, f.right, check_quality=False)
    monkeypatch.undo()
    assert sorted(p.name for p in (tmp_path / "s" / "left").iterdir()) == ["01.png", "02.png"]
    assert len(Session.open(tmp_path / "s").pairs) == 2 and len(s.pairs) == 2


def test_an_export_into_a_full_disk_writes_none_of_its_files(tmp_path, monkeypatch):
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.io.export import export
    from stereorig.core.rectification import rectification_of

    calib = SyntheticRig(width=320, height=240).true_calibration()
    _fail_writes_after(monkeypatch, 2)  # the YAML and ROS left.yaml go through, right.yaml does not
    with pytest.raises(WriteError, match="the disk is full; no file of the export was written"):
        export(tmp_path / "rig.yaml", calib, rectification_of(calib))
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def depth_result():
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions

    rig = SyntheticRig(width=320, height=240).open()
    f = rig.read()
    pipe = DepthPipeline(rig.true_calibration(), preset("fast", num_disparities=32), PipelineOptions())
    return pipe.process(f.left, f.right), pipe.geometry


def test_a_saved_scene_has_both_views_in_colour(tmp_path, depth_result):
    import cv2

    from stereorig.core.depth.scene import save_scene

    res, geom = depth_result
    files = save_scene(tmp_path / "scene", res, geom)
    assert sorted(p.name for p in files) == sorted(p.name for p in (tmp_path / "scene").iterdir())
    left = cv2.imread(str(tmp_path / "scene" / "rect_left.png"), cv2.IMREAD_UNCHANGED)
    right = cv2.imread(str(tmp_path / "scene" / "rect_right.png"), cv2.IMREAD_UNCHANGED)
    assert left.shape == right.shape == (240, 320, 3)  # rect_right.png was 240x320 grey
    # colour: the channels differ (a grey image saved as BGR would have b == g == r)
    assert np.abs(right[..., 0].astype(int) - right[..., 2]).mean() > 2
    # the same rectification: its grey is the grey view the matcher used (measured: mean 0.3 level)
    grey = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY).astype(float)
    assert np.abs(grey - res.rect_right.astype(float)).mean() < 1.5


def test_a_scene_into_a_full_disk_leaves_nothing(tmp_path, depth_result, monkeypatch):
    from stereorig.core.depth.scene import save_scene

    res, geom = depth_result
    (tmp_path / "scene").mkdir()
    (tmp_path / "scene" / "notes.txt").write_text("mine")
    _fail_writes_after(monkeypatch, 3)  # three files of six, then the disk is full
    with pytest.raises(WriteError) as e:
        save_scene(tmp_path / "scene", res, geom)
    assert str(e.value).startswith(f"cannot write in {tmp_path / 'scene'}: the disk is full; no file of this")
    assert [p.name for p in (tmp_path / "scene").iterdir()] == ["notes.txt"]


@pytest.mark.slow
@pytest.mark.skipif(not shutil.which("unshare"), reason="needs unshare(1)")
def test_capture_on_a_real_full_tmpfs(tmp_path):
    """The command line capture into a 3 MB tmpfs (~1 MB a 640x480 pair): it stops with the
    sentence, exit 2, and the folder holds whole pairs only. Needs user+mount namespaces."""
    probe = subprocess.run(["unshare", "-r", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("user+mount namespaces are not allowed here")
    mnt = tmp_path / "disk"
    mnt.mkdir()
    script = (
        f"mount -t tmpfs -o size=3m none {mnt} && "
        f"{sys.executable} -m stereorig capture --count 8 --interval 0.3 --no-quality -o {mnt}/s; "
        f"echo rc=$?; ls {mnt}/s/left; echo --; ls {mnt}/s/right; echo --; ls -a {mnt}/s"
    )
    r = subprocess.run(
        ["unshare", "-r", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=240
    )
    out, err = r.stdout, r.stderr
    if "mount:" in err:
        pytest.skip(f"tmpfs cannot be mounted here: {err.strip()}")
    assert "rc=2" in out, (out, err)
    left, right, rest = out.split("rc=2", 1)[1].split("--")
    assert left.split() == right.split() and left.split()  # whole pairs only, at least one
    assert ".tmp" not in rest and "No space left on device" not in err
    assert f"cannot write in {mnt}/s" in err and "the disk is full" in err
    assert f"{len(left.split())} pairs kept in {mnt}/s" in err
