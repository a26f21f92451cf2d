import glob

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import (
    CalibOptions,
    Observations,
    calibrate,
    calibrate_images,
    detect_pairs,
)
from stereorig.core.errors import CalibrationError, Cancelled
from stereorig.core.jobs import run_job


def test_synthetic_rig_recovers_truth(synthetic_calibration):
    rig, obs, res = synthetic_calibration
    truth = rig.true_calibration()
    c = res.calibration
    assert len(obs.pairs) >= 24
    for side in ("left", "right"):
        a, b = getattr(c, side), getattr(truth, side)
        # quality bar: focal lengths within 0.05 % (measured 0.02-0.04 %)
        assert a.fx == pytest.approx(b.fx, rel=5e-4)
        assert a.fy == pytest.approx(b.fy, rel=5e-4)
        assert a.cx == pytest.approx(b.cx, abs=0.5)
        assert a.cy == pytest.approx(b.cy, abs=0.5)
    # quality bar: baseline within 0.1 % (measured < 0.01 %)
    assert c.baseline_mm == pytest.approx(truth.baseline_mm, rel=1e-3)
    assert res.calibration.rms < 0.1  # rendered corners: measured 0.045 px
    assert res.epipolar_rms_px < 0.1
    assert np.asarray(c.per_view_errors).shape == (len(obs.pairs), 2)
    assert c.std["left.fx"] > 0 and c.std["baseline_mm"] > 0
    assert np.all(np.isfinite(c.E)) and np.all(np.isfinite(c.F))


def test_exclude_and_recalibrate_needs_no_detection(synthetic_calibration, monkeypatch):
    rig, obs, res = synthetic_calibration
    import stereorig.core.calibrate.observations as observations

    monkeypatch.setattr(observations, "detect", lambda *a, **k: pytest.fail("re-detected"))
    drop = {obs.pairs[0].index, obs.pairs[1].index}
    res2 = run_job(calibrate(obs, CalibOptions(exclude=frozenset(drop))))
    assert set(res2.calibration.pairs_used) == {p.index for p in obs.pairs} - drop
    assert len(res2.calibration.per_view_errors) == len(obs.pairs) - 2
    assert res2.calibration.rms != res.calibration.rms


def test_options_change_the_model(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    r2 = run_job(calibrate(obs, CalibOptions(model="radial2", tangential=False)))
    d = r2.calibration.left.D.ravel()
    assert d[4] == 0 and d[2] == 0 and d[3] == 0
    rat = run_job(calibrate(obs, CalibOptions(model="rational")))
    assert rat.calibration.left.D.size == 8
    fpp = run_job(calibrate(obs, CalibOptions(fix_principal_point=True, fix_aspect_ratio=True)))
    K = fpp.calibration.left.K
    w, h = obs.image_size
    # fixed for each camera, refined by nothing: the principal point stays at the centre
    assert K[0, 2] == pytest.approx((w - 1) / 2, abs=0.51) and K[1, 2] == pytest.approx((h - 1) / 2, abs=0.51)
    assert K[0, 0] == pytest.approx(K[1, 1], rel=1e-9)


def test_too_few_pairs_is_a_clear_error(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    few = Observations(obs.board, obs.image_size, obs.pairs[:2])
    with pytest.raises(CalibrationError, match="too few pairs: 2 usable"):
        run_job(calibrate(few))


def test_board_never_found_is_reported_per_pair():
    spec = parse_board_spec("checkerboard:9x6:30")
    blank = np.full((240, 320), 120, np.uint8)
    obs = run_job(detect_pairs([(i, f"pair {i}", blank, blank) for i in range(4)], spec))
    assert obs.pairs == () and {r.reason for r in obs.rejected} == {
        "board found in neither view (is it 9x6? a checkerboard's COLSxROWS counts inner corners)"
    }
    with pytest.raises(CalibrationError, match="too few pairs.*board found in neither view"):
        run_job(calibrate(obs))


def test_mismatched_sizes_are_rejected(board_rig_frames):
    _, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    small = cv2.resize(frames[1].right, (320, 240))
    items = [(0, "a", frames[0].left, frames[0].right), (1, "b", frames[1].left, small)]
    obs = run_job(detect_pairs(items, spec))
    assert [r.reason for r in obs.rejected] == ["the left and right images differ in size"]


def test_cancel_between_steps(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    seen = []
    with pytest.raises(Cancelled):
        run_job(calibrate(obs), seen.append, lambda: len(seen) >= 1)
    assert seen[0].stage == "calibrate"


def test_opencv_sample_pairs_match_plain_opencv(shared):
    d = shared / "opencv-stereo-calib"
    left = sorted(glob.glob(str(d / "left*.jpg")))
    right = sorted(glob.glob(str(d / "right*.jpg")))
    spec = parse_board_spec("checkerboard:9x6:1")
    res = run_job(calibrate_images(list(zip(left, right)), spec))
    assert len(res.calibration.pairs_used) == 13
    obs = res.observations
    objp = [spec.object_points()[p.ids] for p in obs.pairs]
    ipl = [p.left for p in obs.pairs]
    ipr = [p.right for p in obs.pairs]
    _, K1, D1, _, _ = cv2.calibrateCamera(objp, ipl, obs.image_size, None, None)
    _, K2, D2, _, _ = cv2.calibrateCamera(objp, ipr, obs.image_size, None, None)
    plain = cv2.stereoCalibrate(
        objp, ipl, ipr, K1, D1, K2, D2, obs.image_size, flags=cv2.CALIB_FIX_INTRINSIC
    )[0]
    # quality bar: at least as good as plain OpenCV on the same corners (measured 0.1937 vs 0.1953)
    assert res.calibration.rms <= plain + 1e-9
    assert res.calibration.rms < 0.3
    assert res.epipolar_rms_px < 0.3


@pytest.mark.slow
def test_real_752x480_rig(shared):
    d = shared / "rig-752x480-11x8"
    pairs = list(zip(sorted(glob.glob(str(d / "left*.jpg"))), sorted(glob.glob(str(d / "right*.jpg")))))
    res = run_job(calibrate_images(pairs, parse_board_spec("checkerboard:11x8:3")))
    c = res.calibration
    assert len(c.pairs_used) == 20
    assert c.rms < 0.3  # SOURCES.md: plain OpenCV about 0.25 px
    assert c.left.fx == pytest.approx(442, rel=0.03)
    assert c.baseline_mm / 3.0 == pytest.approx(4, rel=0.1)  # about 4 square widths
    assert max(abs(a) for a in c.rotation_angles_deg()) < 0.5


@pytest.mark.slow
def test_charuco_board_calibrates_with_partial_views():
    from stereorig.core.acquire.synthetic import SyntheticRig

    spec = parse_board_spec("charuco:7x5:40:30:DICT_5X5_100")
    rig = SyntheticRig(board=spec.to_spec(), board_period=1, seed=4)
    items = [(i, f"p{i}", *(lambda f: (f.left, f.right))(rig.read())) for i in range(25)]
    obs = run_job(detect_pairs(items, spec))
    assert len(obs.pairs) >= 15
    assert any(len(p.ids) < spec.corner_count for p in obs.pairs) or obs.rejected  # partial views happen
    res = run_job(calibrate(obs))
    truth = rig.true_calibration()
    # measured: RMS 0.066 px, fx within 0.044 %, baseline 79.996 mm
    assert res.calibration.rms < 0.15
    assert res.calibration.left.fx == pytest.approx(truth.left.fx, rel=1e-3)
    assert res.calibration.baseline_mm == pytest.approx(80.0, rel=1e-3)
