"""The two real calibration sets in ../shared/data: the app's calibration against plain OpenCV
with its own corner detection, and the stereo distance to the board's middle against the
board's own pose (solvePnP) with the app's ±."""

import glob

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import calibrate_images
from stereorig.core.depth.boardcheck import board_distance_check, summarise_checks
from stereorig.core.io.images import read_image
from stereorig.core.jobs import run_job

SETS = {
    # name: (folder, board spec, pairs)
    "opencv": ("opencv-stereo-calib", "checkerboard:9x6:1", 13),
    "rig752": ("rig-752x480-11x8", "checkerboard:11x8:3", 20),
}


def _pairs(shared, folder):
    d = shared / folder
    return list(zip(sorted(glob.glob(str(d / "left*.jpg"))), sorted(glob.glob(str(d / "right*.jpg")))))


def plain_opencv(pairs, pattern, square):
    """The hand-written OpenCV script: findChessboardCorners, cornerSubPix 11x11, calibrateCamera
    per camera, stereoCalibrate with the intrinsics fixed."""
    cols, rows = pattern
    objp = np.zeros((cols * rows, 3), np.float32)
    objp[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    obj, ipl, ipr, size = [], [], [], None
    for lp, rp in pairs:
        gl = cv2.imread(lp, cv2.IMREAD_GRAYSCALE)
        gr = cv2.imread(rp, cv2.IMREAD_GRAYSCALE)
        size = gl.shape[::-1]
        okl, cl = cv2.findChessboardCorners(gl, pattern)
        okr, cr = cv2.findChessboardCorners(gr, pattern)
        if not (okl and okr):
            continue
        obj.append(objp)
        ipl.append(cv2.cornerSubPix(gl, cl, (11, 11), (-1, -1), crit))
        ipr.append(cv2.cornerSubPix(gr, cr, (11, 11), (-1, -1), crit))
    _, K1, D1, _, _ = cv2.calibrateCamera(obj, ipl, size, None, None)
    _, K2, D2, _, _ = cv2.calibrateCamera(obj, ipr, size, None, None)
    rms, *_ = cv2.stereoCalibrate(obj, ipl, ipr, K1, D1, K2, D2, size, flags=cv2.CALIB_FIX_INTRINSIC)
    return rms, len(obj)


@pytest.fixture(scope="module", params=sorted(SETS))
def real_set(request, shared):
    folder, board, n = SETS[request.param]
    pairs = _pairs(shared, folder)
    assert len(pairs) == n
    spec = parse_board_spec(board)
    return request.param, pairs, spec, run_job(calibrate_images(pairs, spec))


@pytest.mark.slow
def test_calibration_is_at_least_as_good_as_plain_opencv(real_set):
    name, pairs, spec, res = real_set
    rms, used = plain_opencv(pairs, (spec.cols, spec.rows), spec.square_mm)
    c = res.calibration
    # every pair plain OpenCV uses is used, or left out with its reason shown
    assert len(c.pairs_used) + len(res.observations.rejected) >= used
    assert all(r.reason for r in res.observations.rejected)
    assert len(c.pairs_used) == used  # measured: 13 of 13 and 20 of 20
    # measured: opencv 0.172 px against plain 0.448 px; rig752 0.027 px against 0.248 px (with
    # cornerSubPix alone, before the corner model fit: 0.194 and 0.069 px)
    assert c.rms <= rms + 1e-6, (name, c.rms, rms)
    # normal lenses: no "calibrate with the fisheye model" (a 130° lens gets it); the 752x480
    # rig's radial fit folds back at 78 % of the way to its corners, and is told so; OpenCV's
    # pairs' does not fold
    assert not [n for n in res.notes if "fisheye model" in n]
    folds = [n for n in res.notes if "folds back" in n]
    assert bool(folds) == (name == "rig752"), folds


@pytest.mark.slow
def test_stereo_distance_agrees_with_the_boards_pose(real_set):
    name, pairs, spec, res = real_set
    images = [(lp.rsplit("/", 1)[-1], read_image(lp), read_image(rp)) for lp, rp in pairs]
    checks = run_job(board_distance_check(res.calibration, images, spec))
    s = summarise_checks(checks)
    # measured: opencv 13 of 13 compared, median 0.039 %, max 0.26 %, 100 % within 2 σ;
    # rig752 19 of 20 (one refused with the reason), median 0.045 %, max 0.56 %, 89 % within 2 σ
    # and 95 % within 3 σ
    assert s["compared"] >= len(pairs) - 2
    assert all(c.problem for c in checks if not np.isfinite(c.stereo_mm))
    assert s["median_difference_pct"] <= 0.15
    assert s["max_difference_pct"] <= 0.8
    assert s["within_3_sigma_pct"] >= 90
    assert s["within_2_sigma_pct"] >= 80


def test_the_health_check_finds_the_calibration_fits_its_own_rig(real_set):
    from stereorig.core.calibrate.health import HealthError, check_health

    name, pairs, spec, res = real_set
    values = []
    for lp, rp in pairs[:8]:
        try:
            values.append(check_health(res.calibration, read_image(lp), read_image(rp)).vertical_error_px)
        except HealthError as e:
            assert "feature matches" in str(e)  # a sentence, never a number that looks valid
    # measured: opencv -0.18 to +0.02 px (7 of 8 pairs), rig752 -0.01 to +0.06 px (8 of 8)
    assert len(values) >= 6
    assert max(abs(v) for v in values) < 0.3


def test_two_halves_of_a_real_capture_agree_within_their_predicted_sigma(real_set):
    from stereorig.core.calibrate.crossval import board_distance_m, cross_validate

    name, pairs, spec, res = real_set
    zb = board_distance_m(res)
    cv = run_job(cross_validate(res, working_distance_m=zb))
    i = cv.distances_m.index(zb)
    # measured at the boards' distance: opencv halves 0.21 % apart against a predicted 0.31 %;
    # rig752 0.48 % against 0.66 %. The predictions take in κ, the residuals' correlation within a
    # board (5.4-7.7 and 11-24 on these sets' halves): without it they were 0.12 % and 0.16 %,
    # and rig752's halves "disagreed" at 3 x. Distances
    # far beyond a rig this small (the sets' square sizes are in units, not mm) get no figure.
    assert cv.consistent, (name, cv.verdict)
    assert 0.02 < cv.predicted_sigma_pct[i] < 1.0
    assert cv.depth_difference_pct[i] < 3 * cv.predicted_sigma_pct[i]
    assert not np.isfinite(cv.depth_difference_pct[-1])  # 4 m: beyond the range of these rigs
    # the first/second-half split gets no figure where its own σ is beyond range either (it
    # printed "σ 9184 %" at 4 m on OpenCV's pairs)
    sig = np.asarray(cv.chronological_sigma_pct, float)
    assert np.all(~np.isfinite(sig) | (sig <= 20.0)) and np.isfinite(sig[i])
    assert np.all(np.isfinite(cv.chronological_pct) == np.isfinite(sig))
