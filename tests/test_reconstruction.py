import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import depth_uncertainty, point_distance, roi_to_rectified
from stereorig.core.depth.pipeline import DepthPipeline
from stereorig.core.depth.pointcloud import depth_from_disparity, make_cloud
from stereorig.core.depth.rangecheck import summarise, synthetic_range_check
from stereorig.core.jobs import run_job
from stereorig.core.rectification import epipolar_errors, rectify_points


def test_depth_uncertainty_formula():
    assert depth_uncertainty(2.0, 600, 0.08, 0.25) == pytest.approx(4 * 0.25 / 48)


@pytest.mark.slow
def test_range_check_on_synthetic_rig_within_half_a_percent():
    rig = SyntheticRig(width=640, height=480, baseline_mm=80.0)
    rows = run_job(synthetic_range_check(rig, params=preset("balanced"), frames_per_step=2))
    assert [r.real_m for r in rows] == pytest.approx(list(np.arange(1.0, 4.0001, 0.2)))
    s = summarise(rows)
    # quality bar: max relative error <= 0.5 % (measured 0.12 %; the median alone gives ~1.9 %)
    assert s["max_rel_error_pct"] <= 0.5
    assert all(r.valid_fraction > 0.8 for r in rows)


@pytest.mark.slow
def test_range_check_with_a_calibrated_rig(synthetic_calibration):
    rig, _, res = synthetic_calibration
    scene = SyntheticRig(width=640, height=480, seed=3)
    rows = run_job(synthetic_range_check(scene, res.calibration, preset("balanced"), [1.0, 2.0, 3.0, 4.0], 1))
    assert summarise(rows)["max_rel_error_pct"] <= 0.5


@pytest.mark.slow
def test_two_point_distance_matches_known_card_width():
    rig = SyntheticRig(width=640, height=480)
    calib = rig.true_calibration()
    pipe = DepthPipeline(calib, preset("balanced"))
    f = rig.read()
    r = pipe.process(f.left, f.right)
    corners = rig.objects()["card 400 mm"]  # 400 x 600 mm card at 2.5 m
    inset = np.array([[40, 100, 0], [-40, 100, 0]], float)  # 320 mm apart, 100 mm below the top
    pts3 = np.array([corners[0] + inset[0], corners[1] + inset[1]])
    truth = np.linalg.norm(pts3[0] - pts3[1]) / 1000
    import cv2

    px, _ = cv2.projectPoints(pts3, np.zeros(3), np.zeros(3), calib.left.K, calib.left.D)
    rect = rectify_points(calib, pipe.geometry, px.reshape(-1, 2), "left")
    d = point_distance(pipe.geometry, r.disparity, rect[0], rect[1], r.rect_left, r.rect_right)
    # measured: 0.3200 m vs 0.3200 m (error < 1 mm)
    assert d == pytest.approx(truth, abs=0.003)


def test_cloud_is_metric_and_cut(synthetic_calibration):
    rig = SyntheticRig(width=320, height=240)
    calib = rig.true_calibration()
    pipe = DepthPipeline(calib, preset("fast", num_disparities=32))
    f = rig.read()
    r = pipe.process(f.left, f.right)
    cloud = make_cloud(r.disparity, pipe.geometry, r.rect_left, max_depth_m=5.0, step=1)
    assert len(cloud) > 1000 and cloud.rgb.shape == cloud.xyz.shape
    assert cloud.xyz[:, 2].max() <= 5.0 and cloud.xyz[:, 2].min() > 1.4  # box at 1.5 m is nearest
    far = make_cloud(r.disparity, pipe.geometry, max_depth_m=10.0, step=2)
    z = far.xyz[:, 2]
    assert np.mean(np.abs(z - 6.0) < 0.3) > 0.2  # much of the view is the 6 m wall
    cropped = make_cloud(r.disparity, pipe.geometry, max_depth_m=10.0, x_range_m=(0, 1), y_range_m=(-1, 0))
    assert cropped.xyz[:, 0].min() >= 0 and cropped.xyz[:, 1].max() <= 0
    z_mm = depth_from_disparity(r.disparity, pipe.geometry)
    assert np.nanpercentile(z_mm, 99) < 6500 and np.nanpercentile(z_mm, 1) > 1400


def test_roi_maps_into_rectified_image():
    rig = SyntheticRig(width=320, height=240)
    calib = rig.true_calibration()
    from stereorig.core.rectification import stereo_rectify

    g = stereo_rectify(calib)
    x, y, w, h = roi_to_rectified(calib, g, (100, 80, 60, 40))
    assert abs(x - 100) < 15 and abs(y - 80) < 15 and abs(w - 60) < 10 and abs(h - 40) < 10


def test_epipolar_error_of_true_calibration_is_zero():
    rig = SyntheticRig(width=320, height=240)
    rig.set_misalignment(roll_deg=1.5, pitch_deg=0.5, toe_in_deg=1.0)
    calib = rig.true_calibration()
    from stereorig.core.rectification import stereo_rectify

    g = stereo_rectify(calib)
    pts = np.array([[0, 0, 1500], [300, -200, 2500], [-400, 300, 4000]], float)
    import cv2

    pl, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), calib.left.K, calib.left.D)
    pr, _ = cv2.projectPoints(pts, cv2.Rodrigues(calib.R)[0], calib.T, calib.right.K, calib.right.D)
    (e,) = epipolar_errors(calib, g, [(pl.reshape(-1, 2), pr.reshape(-1, 2))])
    assert np.abs(e).max() < 1e-3


def test_the_reconstruction_module_still_offers_every_name():
    """depth.reconstruction re-exports pointcloud, measure and planefit (issue 24)."""
    from stereorig.core.depth import measure, planefit, pointcloud, reconstruction

    for name in reconstruction.__all__:
        home = next(m for m in (pointcloud, measure, planefit) if name in vars(m))
        assert getattr(reconstruction, name) is getattr(home, name), name
