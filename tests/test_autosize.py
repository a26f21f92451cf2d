"""A board that names its own size (issue 26 §4): ``checkerboard:auto[:SQUARE_MM]`` finds the
inner-corner count from the images (boards/autosize.py), canonical (larger count first) whether
the board was held landscape or portrait, and calibrates with it."""

from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.calibrate.boards import AutoBoard, find_board_size, parse_auto, parse_board_request
from stereorig.core.calibrate.boards.autosize import candidates
from stereorig.core.errors import BoardError
from stereorig.core.jobs import run_job


def test_auto_specs_parse():
    assert parse_auto("checkerboard:auto:25") == AutoBoard(25.0)
    assert parse_auto("Checkerboard:AUTO") == AutoBoard(None)
    assert parse_auto("checkerboard:9x6:25") is None
    assert parse_board_request("checkerboard:9x6:25").cols == 9
    assert isinstance(parse_board_request("checkerboard:auto:24.5"), AutoBoard)
    with pytest.raises(BoardError, match="square size"):
        parse_auto("checkerboard:auto:-3")
    b = AutoBoard(None).board(9, 6)
    assert (b.cols, b.rows, b.square_mm) == (9, 6, 1.0)  # lengths in squares


def test_the_largest_common_grid_is_tried_first():
    # the grid sizes OpenCV's sector detector grew to on the 752x480 rig's first 20 views
    # (measured): the whole 11x8 board in 9, parts of it in the others, one stray 12x4
    votes = Counter({(11, 8): 9, (8, 3): 3, (11, 3): 2, (7, 3): 2, (5, 4): 2, (12, 4): 1, (4, 3): 1})
    assert candidates(votes, 20)[0] == (11, 8)
    assert (12, 4) in candidates(votes, 20)[1:] or len(candidates(votes, 20)) == 4


def _pairs(folder: Path):
    return list(zip(sorted(folder.glob("left*")), sorted(folder.glob("right*"))))


@pytest.mark.slow
def test_the_shared_sets_name_their_boards(shared):
    opencv = run_job(find_board_size(_pairs(shared / "opencv-stereo-calib"), AutoBoard(25)))
    # measured: found in 13 of 13 pairs (4 s)
    assert (opencv.cols, opencv.rows) == (9, 6) and opencv.pairs_found == opencv.pairs == 13
    assert opencv.describe().startswith("found a 9x6 board (inner corners) in 13 of 13 pairs")
    rig = run_job(find_board_size(_pairs(shared / "rig-752x480-11x8")))
    # measured: 20 of 20 pairs (6 s)
    assert (rig.cols, rig.rows) == (11, 8) and rig.pairs_found == 20
    assert rig.spec.square_mm == 1.0 and "in squares" in rig.describe()


@pytest.mark.slow
def test_boards_held_portrait_and_landscape_are_one_board(shared):
    """Half the pairs turned by 90° (the board held upright): the same 9x6, found in all."""
    pairs = []
    for k, (lp, rp) in enumerate(_pairs(shared / "opencv-stereo-calib")):
        li, ri = cv2.imread(str(lp)), cv2.imread(str(rp))
        if k % 2:
            li, ri = cv2.rotate(li, cv2.ROTATE_90_CLOCKWISE), cv2.rotate(ri, cv2.ROTATE_90_CLOCKWISE)
        pairs.append((li, ri))
    size = run_job(find_board_size(pairs))
    assert (size.cols, size.rows) == (9, 6) and size.pairs_found == 13  # measured: 13 of 13


@pytest.mark.slow
def test_a_portrait_board_on_the_synthetic_rig_calibrates_as_the_given_spec():
    """The synthetic rig's 6x9 board is a 9x6 board held upright: auto names it 9x6 and the
    calibration matches the one with the spec given as 6x9."""
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import calibrate, detect_pairs

    rig = SyntheticRig(board="checkerboard:6x9:25", board_period=1, seed=0)
    items = [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(rig.read() for _ in range(16))]
    auto = run_job(detect_pairs(items, AutoBoard(25)))
    given = run_job(detect_pairs(items, parse_board_spec("checkerboard:6x9:25")))
    assert (auto.board.cols, auto.board.rows) == (9, 6)
    assert auto.board_found.startswith("found a 9x6 board (inner corners) in")
    # measured: 9 pairs kept with 9x6, 10 with 6x9 (pair 9's right view, near the image edge,
    # passes the edge check only with 6x9): the same pairs otherwise
    ka, kg = {p.index for p in auto.pairs}, {p.index for p in given.pairs}
    assert len(ka ^ kg) <= 1 and len(ka) >= 6
    a, g = run_job(calibrate(auto)).calibration, run_job(calibrate(given)).calibration
    # measured: fx 621.x both, baseline 80.0 mm both
    assert a.left.fx == pytest.approx(g.left.fx, rel=1e-3)
    assert a.baseline_mm == pytest.approx(g.baseline_mm, rel=1e-3)
    assert a.baseline_mm == pytest.approx(80.0, rel=0.01)


@pytest.mark.slow
def test_calibrate_with_an_auto_board_says_what_it_found(shared, tmp_path, capsys):
    d = shared / "opencv-stereo-calib"
    out = tmp_path / "c.yaml"
    rc = main(["calibrate", "--board", "checkerboard:auto", "--left", str(d / "left*.jpg"),
               "--right", str(d / "right*.jpg"), "-o", str(out), "--no-cross-validation", "-q"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0 and out.exists()
    assert "found a 9x6 board (inner corners) in 13 of 13 pairs" in text
    # "baseline 3.326 squares (no square size was given)", not "(units of the square size, mm)"
    assert "squares (no square size was given)" in text and "square size, mm" not in text


def test_no_board_in_the_images_is_said_in_one_sentence():
    blank = np.full((240, 320), 128, np.uint8)
    with pytest.raises(BoardError, match="no checkerboard found"):
        run_job(find_board_size([(blank, blank)] * 2))
