"""Cross-validation in depth terms (issue 14.1) and the calibration covariance it rests on."""

import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import calibrate, detect_pairs
from stereorig.core.calibrate.covariance import calibration_covariance, depth_sigma_pct
from stereorig.core.calibrate.crossval import MIN_PAIRS, cross_validate, depth_difference_pct
from stereorig.core.errors import CalibrationError
from stereorig.core.jobs import run_job

SPEC = "checkerboard:9x6:30"


def _calibrate(frames):
    spec = parse_board_spec(SPEC)
    obs = run_job(detect_pairs([(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], spec))
    return run_job(calibrate(obs))


def test_the_covariance_predicts_the_true_depth_error(synthetic_calibration):
    """On the webcam-profile rig the covariance's depth σ is about the calibration's real depth
    error against the true rig (measured over seeds 0-5: true/σ 0.65-1.43 at 1-4 m)."""
    rig, _, res = synthetic_calibration
    cov = calibration_covariance(res)
    true = rig.true_calibration()
    for z in (1.0, 2.0, 3.0, 4.0):
        sigma = depth_sigma_pct(cov, res.calibration, z)
        err = depth_difference_pct(true, res.calibration, z)
        assert 0.002 < sigma < 1.0, (z, sigma)  # measured 0.0056 % at 1 m
        # neither too small nor 10x too large (measured for this seed: err/σ 0.92-1.02)
        assert 0.3 * sigma < err < 3 * sigma, (z, err, sigma)
    # the focal length's σ is of the order of its real error, not 10x it
    assert cov.std()[0] < 0.5
    assert abs(res.calibration.left.fx - true.left.fx) < 4 * cov.std()[0]


def test_the_jacobian_is_the_derivative_of_the_reprojection(synthetic_calibration):
    """Every column of the analytic Jacobian (projectPoints and composeRT's derivatives, as
    the covariance uses them) against central differences of the reprojection itself."""
    import cv2

    from stereorig.core.calibrate.covariance import N_INTR, _pose_rows, rig_theta, with_theta

    _, _, res = synthetic_calibration
    c = res.calibration
    obj = res.observations.board.object_points().astype(np.float64)
    p, rv, tv = res.used_pairs()[0], res.rvecs[0], res.tvecs[0]
    pts = obj[p.ids]
    ni = N_INTR + c.left.D.size
    n_rig = 2 * ni + 6
    J, _, _ = _pose_rows(c, pts, rv, tv, 0, ni, n_rig, n_rig + 6)

    def project(theta, pose):
        cc = with_theta(c, theta)
        r, t = pose[:3], pose[3:]
        pl, _ = cv2.projectPoints(pts, r, t, cc.left.K, cc.left.D)
        Rl, _ = cv2.Rodrigues(r)
        rr, _ = cv2.Rodrigues(cc.R @ Rl)
        pr, _ = cv2.projectPoints(pts, rr, cc.R @ t + cc.T.ravel(), cc.right.K, cc.right.D)
        return np.concatenate([pl.ravel(), pr.ravel()])

    theta, pose = rig_theta(c), np.concatenate([rv, tv]).astype(float)
    worst = 0.0
    for j in range(n_rig + 6):
        h = 1e-6 * max(1.0, abs((theta if j < n_rig else pose)[j if j < n_rig else j - n_rig]))
        a, b = theta.copy(), theta.copy()
        pa, pb = pose.copy(), pose.copy()
        if j < n_rig:
            a[j] += h
            b[j] -= h
        else:
            pa[j - n_rig] += h
            pb[j - n_rig] -= h
        num = (project(a, pa) - project(b, pb)) / (2 * h)
        col = J[:, j]
        worst = max(worst, np.abs(num - col).max() / max(1e-9, np.abs(col).max()))
    assert worst < 1e-4, worst


def test_two_halves_of_a_good_capture_agree(synthetic_calibration):
    _, _, res = synthetic_calibration
    cv = run_job(cross_validate(res))
    n = len(res.calibration.pairs_used)
    assert sum(cv.halves) == n and abs(cv.halves[0] - cv.halves[1]) <= 1
    assert cv.consistent, cv.verdict
    assert "agree" in cv.verdict
    # measured over seeds 0-5: the largest difference/predicted ratio 0.70-1.65
    assert cv.ratio() < 3.0
    d = cv.as_dict()
    assert set(d["depth_difference_pct"]) >= {"1.0", "2.0", "3.0", "4.0"}
    assert all(v is not None and v > 0 for v in d["predicted_sigma_pct"].values())


@pytest.fixture(scope="module")
def moved_capture():
    """24 pairs of the webcam rig, the right camera turned by 0.05° after the first 12."""
    rig = SyntheticRig(board=SPEC, board_period=1, seed=1)
    frames = [rig.read() for _ in range(12)]
    rig.set_misalignment(toe_in_deg=0.05)
    frames += [rig.read() for _ in range(12)]
    return _calibrate(frames)


@pytest.mark.slow
def test_kappa_is_one_for_independent_corner_noise_and_large_for_a_moved_camera(
    synthetic_calibration, moved_capture
):
    import cv2

    from stereorig.core.calibrate.covariance import rig_information

    _, _, still = synthetic_calibration
    # measured: 1.00-1.26 on seeds 0-5 (an estimate from 20-23 boards; under 1 is taken as 1)
    assert 1.0 <= rig_information(still).inflation < 1.6
    kappa = rig_information(moved_capture).inflation
    assert kappa > 10  # measured 25-35 on seeds 0-5
    # with the board's bow solved (the default) the intrinsics' standard deviations are the
    # joint covariance's (κ included)
    from stereorig.core.calibrate.calibration import CalibOptions

    assert moved_capture.board_warp is not None
    sd = calibration_covariance(moved_capture).std()
    assert moved_capture.calibration.std["left.fx"] == pytest.approx(float(sd[0]), rel=1e-9)
    # held flat, they are OpenCV's widened by √κ
    res = run_job(calibrate(moved_capture.observations, CalibOptions(board_warp=False)))
    kappa = rig_information(res).inflation
    used = res.used_pairs()
    obj = res.observations.board.object_points().astype(np.float32)
    objp = [obj[p.ids].reshape(-1, 1, 3) for p in used]
    ipl = [p.left.astype(np.float32).reshape(-1, 1, 2) for p in used]
    size = tuple(int(v) for v in res.observations.image_size)
    _, _, _, _, _, std, _, _ = cv2.calibrateCameraExtended(objp, ipl, size, np.eye(3), None)
    assert res.calibration.std["left.fx"] == pytest.approx(float(std[0, 0]) * np.sqrt(kappa), rel=1e-3)


@pytest.mark.slow
def test_a_camera_moved_during_capture_makes_the_halves_disagree(moved_capture):
    """The right camera turned by 0.05° half-way through: the RMS stays 'good' (0.11 px) but
    the halves' depths disagree by 13-92 × their predicted σ (seeds 0-5; the first/second
    split, each half at the smaller κ of the two: the interleaved halves both hold the move, and
    their κ of 25-35 widens their σ)."""
    res = moved_capture
    assert res.calibration.rms < 0.5  # what the RMS alone would call good
    cv = run_job(cross_validate(res))
    assert not cv.consistent
    assert "disagree" in cv.verdict and "capture again" in cv.verdict
    assert cv.ratio() > 3.0
    # and the verdict says "redo" for it (the window showed "usable" beside "capture again")
    from stereorig.core.calibrate.calibration import verdict

    assert verdict(res).grade != "redo"
    v = verdict(res, cross_validation=cv)
    assert v.grade == "redo" and any("disagree" in r for r in v.deciding)


def test_too_few_pairs_for_two_halves_get_a_sentence(board_rig_frames):
    _, frames = board_rig_frames
    res = _calibrate(frames[: MIN_PAIRS - 2])
    with pytest.raises(CalibrationError, match=f"at least {MIN_PAIRS} pairs"):
        run_job(cross_validate(res))


def test_cancelling_stops_between_the_halves(synthetic_calibration):
    _, _, res = synthetic_calibration
    job = cross_validate(res)
    seen = [next(job) for _ in range(3)]
    job.close()  # what run_job's cancel and the GUI's quit() do
    assert all(0 <= p.fraction <= 1 for p in seen)
    with pytest.raises(StopIteration):
        next(job)


@pytest.mark.slow
def test_calibrate_json_carries_the_cross_validation(tmp_path, capsys, board_rig_frames):
    import cv2

    from stereorig.cli import main

    _, frames = board_rig_frames
    for i, f in enumerate(frames[:20]):
        cv2.imwrite(str(tmp_path / f"left{i:02d}.png"), f.left)
        cv2.imwrite(str(tmp_path / f"right{i:02d}.png"), f.right)
    argv = ["calibrate", "--pairs", str(tmp_path), "--board", SPEC, "-o", str(tmp_path / "c.yaml"), "-q"]
    assert main(argv + ["--json", "--working-distance", "1.5"]) == 0
    import json

    j = json.loads(capsys.readouterr().out)
    cvd = j["cross_validation"]
    assert cvd["halves"] == [10, 10]
    assert set(cvd["depth_difference_pct"]) == {"1.0", "1.5", "2.0", "3.0", "4.0"}
    assert cvd["working_distance_m"] == 1.5
    assert all(np.isfinite(v) for v in cvd["depth_difference_pct"].values())
    # too few pairs: the calibration is written, the cross-validation says what is missing
    for i in range(8, 20):
        (tmp_path / f"left{i:02d}.png").unlink()
        (tmp_path / f"right{i:02d}.png").unlink()
    assert main(argv + ["--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert "at least 10 pairs" in j["cross_validation"]["problem"]
    assert main(argv) == 0
    assert "cross-validation needs at least 10 pairs" in capsys.readouterr().out


def test_the_working_distance_has_one_valid_range(capsys):
    """The rig took 0.05-100 m, the spin boxes 0.1-50 and the command line 0-1000."""
    from stereorig.cli import main
    from stereorig.core.rig import WORKING_DISTANCE_RANGE_M, Rig

    lo, hi = WORKING_DISTANCE_RANGE_M
    argv = ["calibrate", "--pairs", "nowhere", "--board", "checkerboard:9x6:25", "-o", "x.yaml"]
    assert main(argv + ["--working-distance", str(hi * 2)]) == 2
    assert f"{lo:g}-{hi:g}" in capsys.readouterr().err
    with pytest.raises(ValueError, match=f"{lo:g}-{hi:g} m"):
        Rig(sync=True).set_working_distance(hi * 2)
