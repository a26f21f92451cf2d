"""ChArUco as good as the checkerboard (issue 25 §5): on the webcam-grade synthetic rig the
detector finds at least the corners OpenCV's CharucoDetector finds, to a checkerboard's
accuracy, a partly seen tilted board counts in the skew coverage, and the calibration is within
2x the checkerboard's RMS."""

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.boards import detect, parse_board_spec
from stereorig.core.calibrate.boards.charuco import local_misfit
from stereorig.core.calibrate.quality import sample_params

SPEC = "charuco:9x6:25:18:DICT_5X5_100"


@pytest.fixture(scope="module")
def charuco_frames():
    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(board=SPEC, board_period=1, seed=0)
    return rig, [rig.read() for _ in range(8)]


def _truth(rig, spec, k):
    r, t = rig.board_pose(k)
    obj = spec.object_points().astype(np.float64)
    p, _ = cv2.projectPoints(obj, cv2.Rodrigues(r)[0], t, rig.left_intr.K, rig.left_intr.D)
    return p.reshape(-1, 2)


def test_charuco_finds_opencvs_corners_and_more_to_a_checkerboards_accuracy(charuco_frames):
    rig, frames = charuco_frames
    spec = parse_board_spec(SPEC)
    plain = cv2.aruco.CharucoDetector(spec.charuco_board())
    ours_n, theirs_n, errs, theirs_err = [], [], [], []
    for k, f in enumerate(frames):
        g = cv2.cvtColor(f.left, cv2.COLOR_BGR2GRAY)
        c, ids, _, _ = plain.detectBoard(g)
        theirs_n.append(0 if ids is None else len(ids))
        d = detect(f.left, spec)
        ours_n.append(len(d) if d.found else 0)
        truth = _truth(rig, spec, k)
        if d.found:
            errs.append(d.corners - truth[d.ids])
        if ids is not None:
            theirs_err.append(c.reshape(-1, 2) - truth[ids.ravel()])
    assert all(a >= b for a, b in zip(ours_n, theirs_n)), (ours_n, theirs_n)
    # measured (8 left views, seed 0): ours 38.3 of 40 corners per view, OpenCV's 8.9
    assert np.mean(ours_n) > 30 and np.mean(ours_n) > 2.5 * np.mean(theirs_n)
    rms = float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))
    theirs = float(np.sqrt(np.mean(np.concatenate(theirs_err) ** 2)))
    # measured: 0.008 px per axis on these 8 views (0.012 over 24 pairs, both views; the
    # checkerboard's on this rig: 0.011); OpenCV's 0.149 px
    assert rms < 0.025 and theirs > 4 * rms


def test_live_detection_finds_the_charuco_board(charuco_frames):
    """The live view shrank 640 px frames to 480 px, where 3 px marker modules are lost: it drew
    0-8 corners. Measured: 38.3 per view fast (at least 35), as many as the full detection finds."""
    _, frames = charuco_frames
    spec = parse_board_spec(SPEC)
    n = [len(d) if d.found else 0 for d in (detect(f.left, spec, fast=True) for f in frames)]
    assert np.mean(n) > 30 and min(n) >= 20


def test_a_corner_off_its_neighbours_grid_is_found():
    spec = parse_board_spec(SPEC)
    obj = spec.object_points()[:, :2].astype(np.float64)
    ids = np.arange(len(obj))
    corners = 40 + obj * 1.2  # 30 px squares
    assert np.nanmax(local_misfit(spec, corners, ids)) < 1e-6
    corners[14] += (3.0, 2.0)  # a marker found 3-4 px off moves its corners so
    m = local_misfit(spec, corners, ids)
    assert m[14] > 0.1 and np.nanmax(np.delete(m, 14)) < 0.1


def test_a_partly_seen_tilted_charuco_board_counts_in_the_skew_coverage(charuco_frames):
    rig, frames = charuco_frames
    spec = parse_board_spec(SPEC)
    k = 0
    truth = _truth(rig, spec, k).astype(np.float32)
    full = sample_params(truth, spec, (640, 480))
    assert full[3] > 0.05  # this pose is tilted: measured skew 0.19
    keep = np.sort(np.random.default_rng(0).choice(len(truth), 25, replace=False))
    part = sample_params(truth[keep], spec, (640, 480), keep)
    np.testing.assert_allclose(part[2:], full[2:], atol=0.01)  # size and skew as if whole
    assert sample_params(truth[keep], spec, (640, 480))[3] == 0.0  # without the ids: unknown


@pytest.mark.slow
def test_charuco_calibrates_within_twice_the_checkerboards_rms():
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.calibrate.calibration import calibrate, detect_pairs
    from stereorig.core.jobs import run_job

    rms, pairs = {}, {}
    for s in ("checkerboard:9x6:25", SPEC):
        rig = SyntheticRig(board=s, board_period=1, seed=0)
        items = [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(rig.read() for _ in range(24))]
        obs = run_job(detect_pairs(items, parse_board_spec(s)))
        rms[s], pairs[s] = run_job(calibrate(obs)).calibration.rms, len(obs.pairs)
    # measured (24 pairs, seed 0): checkerboard 0.0093 px from 19 pairs; ChArUco 0.0158 px from
    # 23 (before: 0.247 px from 5)
    assert rms[SPEC] < 2 * rms["checkerboard:9x6:25"]
    assert pairs[SPEC] >= pairs["checkerboard:9x6:25"]
