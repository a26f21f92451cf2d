"""One folder holding both cameras' images, as a technician has them (issue 12, part 2)."""

import json

import cv2
import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.acquire.factory import open_source
from stereorig.core.acquire.replay import ImageFolderSource
from stereorig.core.errors import SourceError
from stereorig.core.io.images import pair_folder


def _touch(folder, names):
    folder.mkdir(parents=True, exist_ok=True)
    img = np.zeros((24, 32, 3), np.uint8)
    for i, n in enumerate(names):
        img[:] = i  # different images
        cv2.imwrite(str(folder / n), img)


def test_opencv_and_real_rig_sets_pair_by_name(shared):
    f = pair_folder(shared / "opencv-stereo-calib")
    assert len(f.pairs) == 13 and (f.pairs[0][0].name, f.pairs[0][1].name) == ("left01.jpg", "right01.jpg")
    assert "left*/right*" in f.describe() and f.unpaired == []
    g = pair_folder(shared / "rig-752x480-11x8")
    assert len(g.pairs) == 20 and g.pairs[-1][1].name == "right000019.jpg"
    m = pair_folder(shared / "middlebury2014-quarter" / "Piano")
    assert [(a.name, b.name) for a, b in m.pairs] == [("im0.png", "im1.png")]


@pytest.mark.parametrize(
    "names, first, n, unpaired",
    [
        (["a_L.png", "a_R.png", "b_L.png", "b_R.png", "c_L.png"], ("a_L.png", "a_R.png"), 2, 1),
        (["shot2_left.png", "shot2_right.png", "shot10_left.png", "shot10_right.png"],
         ("shot2_left.png", "shot2_right.png"), 2, 0),
        (["L_001.png", "R_001.png"], ("L_001.png", "R_001.png"), 1, 0),
        (["cam0_7.png", "cam1_7.png"], ("cam0_7.png", "cam1_7.png"), 1, 0),
    ],
)  # fmt: skip
def test_name_rules(tmp_path, names, first, n, unpaired):
    _touch(tmp_path / "d", names)
    f = pair_folder(tmp_path / "d")
    assert (f.pairs[0][0].name, f.pairs[0][1].name) == first
    assert len(f.pairs) == n and len(f.unpaired) == unpaired
    assert (f"{len(f.unpaired)} file(s) left unpaired" in f.describe()) == bool(unpaired)


@pytest.mark.parametrize("sub", [("left", "right"), ("cam0", "cam1")])
def test_two_subfolders(tmp_path, sub):
    _touch(tmp_path / "d" / sub[0], ["1.png", "2.png"])
    _touch(tmp_path / "d" / sub[1], ["1.png", "2.png"])
    f = pair_folder(tmp_path / "d")
    assert len(f.pairs) == 2 and f.pairs[0][0].parent.name == sub[0] and f"{sub[0]}/" in f.rule


def test_a_folder_without_a_rule_says_how_to_name_them(tmp_path):
    _touch(tmp_path / "d", ["a.png", "b.png"])
    with pytest.raises(SourceError, match="cannot tell the left and right images apart.*left\\*/right\\*"):
        pair_folder(tmp_path / "d")


def test_replay_and_the_source_spec_take_one_folder(shared):
    src = ImageFolderSource(shared / "opencv-stereo-calib", None)
    src.open()
    assert len(src) == 13
    f = src.read()
    assert f.left.shape == (480, 640, 3) and not np.array_equal(f.left, f.right)
    src.close()
    s = open_source(f"folders:{shared / 'opencv-stereo-calib'}")
    assert isinstance(s, ImageFolderSource) and s.right is None


@pytest.mark.slow
def test_calibrate_pairs_dir_matches_two_globs(capsys, shared, tmp_path):
    d = shared / "opencv-stereo-calib"
    common = ["--board", "checkerboard:9x6:25", "--json", "-q"]
    assert main(["calibrate", "--pairs", str(d), "-o", str(tmp_path / "a.yaml"), *common]) == 0
    a = json.loads(capsys.readouterr().out)
    argv = ["calibrate", "--left", f"{d}/left*.jpg", "--right", f"{d}/right*.jpg"]
    assert main([*argv, "-o", str(tmp_path / "b.yaml"), *common]) == 0
    b = json.loads(capsys.readouterr().out)
    assert (
        a["rms"] == pytest.approx(b["rms"], abs=1e-12) and "13 pairs by the rule left*/right*" in a["pairing"]
    )


def test_paced_replay_holds_each_still_and_can_pause_step_and_loop(shared):
    src = ImageFolderSource(shared / "opencv-stereo-calib", None, loop=False, fps=1000.0)
    src.open()
    poses = [src.read().pose for _ in range(3)]
    assert poses == sorted(poses) and poses[0] == 0
    src.pause()
    held = {src.read().pose for _ in range(5)}
    assert len(held) == 1  # paused: the same still, delivered again
    p = held.pop()
    src.step(+1)
    assert src.read().pose == p + 1 and src.read().pose == p + 1  # next, and still paused
    src.step(-1)
    assert src.read().pose == p
    src.step(-(p + 1))  # before the first: wraps to the last
    assert src.read().pose == len(src) - 1
    src.resume()
    with pytest.raises(Exception, match="end of the recorded pairs"):
        for _ in range(100):
            src.read()
    src.close()


@pytest.mark.slow
def test_timed_capture_on_a_replay_of_stills_judges_no_motion_between_them(shared, tmp_path):
    """Consecutive stills show different boards: that is not a board moving during a shot."""
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.capture import timed_capture
    from stereorig.core.calibrate.session import Session
    from stereorig.core.rig import Rig

    rig = Rig()
    rig.set_source(ImageFolderSource(shared / "rig-752x480-11x8", None, loop=True, fps=4.0))
    s = Session.create(tmp_path / "s", parse_board_spec("checkerboard:11x8:30"))
    try:
        events = list(timed_capture(rig, s, count=6, interval_s=0.3, max_shots=200))
    finally:
        rig.shutdown()
    reasons = [e.result.reason for e in events if e.kind == "rejected"]
    assert sum(e.kind == "kept" for e in events) == 6
    assert not [r for r in reasons if "moved" in r], reasons


def test_rectify_and_disparity_take_one_folder(capsys, shared, tmp_path, synthetic_calibration):
    from stereorig.core.io import save_calibration
    from stereorig.core.rectification import stereo_rectify

    rig, _, _ = synthetic_calibration
    calib = rig.true_calibration()
    save_calibration(tmp_path / "c.yaml", calib, stereo_rectify(calib))
    d = tmp_path / "pairs"
    d.mkdir()
    for i in range(3):
        f = rig.read()
        cv2.imwrite(str(d / f"left{i}.png"), f.left)
        cv2.imwrite(str(d / f"right{i}.png"), f.right)
    assert main(["rectify", "--calib", str(tmp_path / "c.yaml"), str(d), "-o", str(tmp_path / "r")]) == 0
    assert len(list((tmp_path / "r").glob("*.png"))) >= 6  # each pair's two rectified views
    scene = shared / "middlebury2014-quarter" / "Piano"
    out = tmp_path / "piano.pfm"
    assert main(["disparity", "--rectified", str(scene), "-o", str(out), "-q"]) == 0 and out.exists()
    capsys.readouterr()
    assert (
        main(["disparity", "--calib", str(tmp_path / "c.yaml"), str(d), "-o", str(tmp_path / "x.pfm")]) == 2
    )
    assert "holds 3 pairs" in capsys.readouterr().err
    im = d / "left0.png"
    assert main(["disparity", "--rectified", str(im), str(im), "-o", str(tmp_path / "y.pfm")]) == 2
    assert "same images" in capsys.readouterr().err and not (tmp_path / "y.pfm").exists()


def test_an_empty_folder_field_asks_for_the_folders():
    """Start with the folder fields empty said "no images found in ."."""
    for left, right in (("", ""), ("", None), ("  ", "")):
        with pytest.raises(SourceError, match="choose the image folders"):
            ImageFolderSource(left, right).open()
