"""The Align step's gauges (issue 25 §1): a swapped rig is seen from the sign of the matches'
horizontal offset, a board in view is read from its corners, too few consistent matches give
a sentence instead of a number, and a replay's median takes every pair seen."""

import math

import cv2
import numpy as np
import pytest

from stereorig.core import lens
from stereorig.core.acquire.replay import ImageFolderSource
from stereorig.core.acquire.swap import SwappedSource, swap_source, swapped_spec
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.alignment import (
    BOARD,
    MIN_CONSISTENT,
    AlignAnalysis,
    PointPairs,
    analyse,
    fit_vertical,
)
from stereorig.core.calibrate.boards import parse_board_spec

REAL = "rig-752x480-11x8"
REAL_BOARD = "checkerboard:11x8:3"


def _replay(shared, swapped: bool) -> ImageFolderSource:
    left, right = str(shared / REAL / "left*.jpg"), str(shared / REAL / "right*.jpg")
    return ImageFolderSource(*((right, left) if swapped else (left, right))).open()


@pytest.mark.slow
def test_a_swapped_synthetic_rig_is_seen_and_a_correct_one_is_not():
    rig = SyntheticRig(seed=0)
    ok = analyse(*_pair(rig.read()))
    f = SwappedSource(rig).read()
    swapped = analyse(f.left, f.right)
    # measured: the scene's median disparity +20.9 px the right way round, -21.0 px swapped
    assert not ok.swapped and ok.disparity_px > 10
    assert swapped.swapped and swapped.disparity_px < -10 and swapped.valid
    assert swapped.advice[0].startswith("The cameras look swapped: ")
    assert "Swap left and right" in swapped.advice[0]
    # a right camera turned inwards moves the far scene left: 1° reads +10 px (96 % of the
    # matches positive), 2° -6 px (11 % positive); neither is called swapped
    for toe in (1.0, 2.0):
        toed = analyse(*_pair(SyntheticRig(seed=0, toe_in_deg=toe).read()))
        assert toed.valid and not toed.swapped, (toe, toed.disparity_px)


def _pair(f):
    return f.left, f.right


@pytest.mark.parametrize("board", [pytest.param(None, marks=pytest.mark.slow), REAL_BOARD])
def test_the_real_rig_replayed_swapped_is_seen_over_the_replay(shared, board):
    """The 20 pairs of the real 752x480 rig with their folders exchanged: every pair measured
    reads swapped (features: 15 of 20 measured, median disparity -49 px; board: 20 of 20,
    -50 px); the same pairs the right way round read not swapped (+49 / +50 px)."""
    for swapped in (True, False):
        src = _replay(shared, swapped)
        job = AlignAnalysis(health=False, board=board)
        for _ in range(len(src)):
            res = job(src.read())
        r = res.report
        assert r.valid and r.swapped is swapped, (swapped, r.disparity_px)
        assert abs(r.disparity_px) > 30 and (r.disparity_px < 0) is swapped
        assert res.seen == 20 and res.stills >= 14


def test_swapping_the_source_undoes_the_exchange(shared):
    """The Align step's button: the replayed folders exchanged back; the settings' left and
    right fields exchanged where they name one camera each; any other source's frames."""
    src = _replay(shared, True)
    back, spec = swap_source(src, {})
    assert str(back.left).endswith("left*.jpg") and str(back.right).endswith("right*.jpg")
    assert spec["swapped"] is True
    f = back.open().read()
    assert not analyse(f.left, f.right).swapped
    settings = {"kind": "folders", "width": 752, "left_folder": "/a", "right_folder": "/b", "fps": 2}
    assert swapped_spec(settings) | {} == settings | {"left_folder": "/b", "right_folder": "/a"}
    assert swapped_spec({"kind": "folders", "left_folder": "/both", "right_folder": ""}) is None
    rig = SyntheticRig(seed=0)
    wrapped, spec = swap_source(rig, {"kind": "synthetic"})
    assert isinstance(wrapped, SwappedSource) and spec["swapped"]
    assert swap_source(wrapped, spec)[0] is rig  # swapped back: the rig itself


def _true_reading(rig, spec, w=640, h=480):
    """What the gauges must read for the board pose on screen: its corners projected through
    the synthetic rig's true cameras (lens distortion included), fitted as the gauges fit."""
    r, t = rig.current_board_pose
    pts = (r @ spec.object_points().reshape(-1, 3).T).T + np.ravel(t)
    r_wc, c = rig.config.right_pose()
    pl = lens.project(rig.left_intr, pts).astype(np.float32)
    pr = lens.project(rig.right_intr, (r_wc.T @ (pts - c).T).T).astype(np.float32)
    fit = fit_vertical(PointPairs(pl, pr, BOARD), w / 2, h / 2)
    return fit.t, -math.degrees(math.asin(fit.sin_roll))


@pytest.mark.slow
@pytest.mark.parametrize(
    "mis",
    [
        {"pitch_deg": 0.5, "roll_deg": 1.0},
        {"pitch_deg": -1.0, "roll_deg": -0.5},
        {"pitch_deg": 1.5, "roll_deg": 2.0, "vertical_offset_mm": 3.0},
    ],
)
def test_the_board_corners_read_the_synthetic_rigs_known_misalignment(mis):
    """Measured over 8 board poses (seed 0, 640x480): from the corners the offset is within
    0.07 px and the roll within 0.02° of the truth; from ORB matches alone (the board's repeated
    squares among them) up to 4.8-6.5 px and 0.3-3.0° off."""
    spec = parse_board_spec("checkerboard:9x6:25")
    rig = SyntheticRig(seed=0, board=spec.to_spec(), board_period=1, **mis)
    on_board, err_board, err_orb = 0, [], []
    for _ in range(8):
        f = rig.read()
        true_dy, true_roll = _true_reading(rig, spec)
        b = analyse(f.left, f.right, board=spec)
        o = analyse(f.left, f.right)
        if b.basis == BOARD:
            on_board += 1
            err_board.append((abs(b.vertical_offset_px - true_dy), abs(b.roll_deg - true_roll)))
        if o.valid:
            err_orb.append(abs(o.vertical_offset_px - true_dy))
    assert on_board >= 6  # the live (fast) detection found it in 7-8 of 8 poses
    assert max(e[0] for e in err_board) < 0.25 and max(e[1] for e in err_board) < 0.1
    assert max(err_orb) > 2.0  # what the corners are for


def test_the_real_swapped_rig_reads_its_board_not_the_features(shared):
    """The tester's pairs: features said +36.9 px on one of them, the corners about 25 px.
    Measured over the 20 swapped pairs: corners median +25.2 px (range 22.0-30.0, one pair
    without the board at +10.0 from features), ORB alone median +18.8 px (range -17 to +26)."""
    src = _replay(shared, True)
    job = AlignAnalysis(health=False, board=REAL_BOARD)
    for _ in range(len(src)):
        res = job(src.read())
    assert res.on_board >= 18  # 19 of 20
    assert res.report.vertical_offset_px == pytest.approx(25.2, abs=1.0)


def _sparse_pair(amp: float, shift: int = 15, dy: int = 3):
    """A faint smooth texture (a blank wall): ORB finds few corners; the right view is the left
    one moved *shift* px left and *dy* px down."""
    rng = np.random.default_rng(0)
    tex = cv2.resize(rng.uniform(-1, 1, (30, 40)), (640, 480), interpolation=cv2.INTER_CUBIC)
    left = np.clip(128 + amp * tex, 0, 255).astype(np.uint8)
    m = np.float32([[1, 0, -shift], [0, 1, dy]])
    return left, cv2.warpAffine(left, m, (640, 480), borderMode=cv2.BORDER_REFLECT)


def test_too_few_consistent_matches_are_said_not_measured():
    # measured: amplitude 16 gives 14 consistent matches (the version before read +3.33 px
    # from them as a valid reading); amplitude 30 gives 241 and reads +3.00 px
    few = analyse(*_sparse_pair(16))
    assert 0 < few.matches < MIN_CONSISTENT and not few.valid
    assert math.isnan(few.vertical_offset_px) and math.isnan(few.roll_deg)
    assert few.advice == (
        f"Too few consistent matches ({few.matches}) to measure: point the rig at a textured scene "
        "or hold the board in view.",
    )
    many = analyse(*_sparse_pair(30))
    assert many.valid and many.vertical_offset_px == pytest.approx(3.0, abs=0.1) and not many.swapped


def test_the_median_takes_every_pair_of_a_replay(shared):
    """The replay goes round twice (40 frames, 20 pairs): every pair is counted once, and the
    median is that of all of them, not of the first six (it froze at 36.91 px over 6)."""
    src = _replay(shared, False)
    src.loop = True
    job = AlignAnalysis(health=False, board=REAL_BOARD)
    readings, shown = {}, []
    for _ in range(40):
        f = src.read()
        res = job(f)
        if f.pose not in readings:
            readings[f.pose] = analyse(f.left, f.right, board=job.board).vertical_offset_px
        shown.append((res.seen, res.stills))
    assert res.seen == 20 and res.stills == 20  # measured: all 20 (19 on the board's corners)
    assert shown[6] == (7, 7) and shown[19] == (20, 20) and shown[-1] == (20, 20)
    assert res.report.vertical_offset_px == pytest.approx(float(np.median(list(readings.values()))), abs=1e-9)


def test_pairs_that_cannot_be_measured_are_counted_as_seen():
    job = AlignAnalysis(health=False, board=None)
    from stereorig.core.acquire.frames import StereoFrame

    for pose, amp in enumerate((16, 30, 16, 30, 30)):
        left, right = _sparse_pair(amp)
        res = job(StereoFrame(left, right, 0.0, 0.0, pose, pose=pose))
    assert (res.seen, res.stills) == (5, 3)
    assert res.report.valid and res.report.vertical_offset_px == pytest.approx(3.0, abs=0.1)


def test_a_live_source_without_the_board_looks_for_it_twice_a_second(monkeypatch):
    """The board search costs as much as the matching on a textured scene: a live source with
    no board in view looks again only every BOARD_RETRY_S (stills: once per pair anyway)."""
    from stereorig.core.calibrate.alignment import matches

    looked = []
    real = matches.detect
    monkeypatch.setattr(matches, "detect", lambda *a, **k: looked.append(1) or real(*a, **k))
    now = [0.0]
    job = AlignAnalysis(clock=lambda: now[0], health=False, board="checkerboard:9x6:25")
    left, right = _sparse_pair(30)
    from stereorig.core.acquire.frames import StereoFrame

    for i in range(4):
        job(StereoFrame(left, right, 0.0, 0.0, i))
    assert len(looked) == 1
    now[0] = AlignAnalysis.BOARD_RETRY_S + 0.01
    assert job(StereoFrame(left, right, 0.0, 0.0, 5)).report.valid
    assert len(looked) == 2
