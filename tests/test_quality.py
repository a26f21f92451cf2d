"""The Depth Quality Tool's metrics: exact on a made-up disparity, sensible on the rig."""

import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.quality import QualityError, flat_wall_metrics
from stereorig.core.rectification import stereo_rectify


@pytest.fixture(scope="module")
def geom():
    return stereo_rectify(SyntheticRig(width=640, height=480).true_calibration())


def test_metrics_of_a_known_noisy_plane(geom):
    """A fronto-parallel wall at 2 m with disparity noise σ 0.1 px: subpixel RMS ≈ 0.1 px,
    plane-fit RMS ≈ Z²/(f·B)·0.1, fill rate from the holes put in, Z accuracy from the offset."""
    f, b = geom.focal_px, geom.baseline_mm
    z = 2000.0
    d_true = f * b / z
    rng = np.random.default_rng(1)
    disp = np.full((480, 640), np.nan, np.float32)
    box = (250, 180, 120, 100)
    x, y, w, h = box
    disp[y : y + h, x : x + w] = d_true + rng.normal(0, 0.1, (h, w))
    holes = rng.random((h, w)) < 0.2
    disp[y : y + h, x : x + w][holes] = np.nan
    m = flat_wall_metrics(geom, disp, box, true_distance_m=2.0)
    assert m.fill_rate_pct == pytest.approx(100 * (1 - holes.mean()), abs=1e-6)
    # the trimmed 1 % of the tails takes a little off the RMS of a normal sample
    assert m.subpixel_rms_px == pytest.approx(0.1, rel=0.06)
    assert m.plane_fit_rms_mm == pytest.approx(z * z / (f * b) * 0.1, rel=0.08)
    assert m.plane_fit_rms_pct == pytest.approx(100 * m.plane_fit_rms_mm / z, rel=0.01)
    off = np.hypot(x + (w - 1) / 2 + geom.Q[0, 3], y + (h - 1) / 2 + geom.Q[1, 3])  # from the centre
    assert m.distance_m == pytest.approx(2.0 * np.hypot(1, off / f), rel=1e-3)
    assert abs(m.z_accuracy_pct) < 0.1
    # a wall measured 1 % too far (disparity 1 % small) reads +1 %
    disp2 = disp.copy()
    disp2[y : y + h, x : x + w] = d_true / 1.01 + rng.normal(0, 0.1, (h, w))
    assert flat_wall_metrics(geom, disp2, box, true_distance_m=2.0).z_accuracy_pct == pytest.approx(
        1.0, abs=0.1
    )


def test_a_slanted_plane_is_fitted_not_counted_as_noise(geom):
    f, b = geom.focal_px, geom.baseline_mm
    ys, xs = np.mgrid[0:480, 0:640].astype(np.float64)
    # a plane tilted 40° about the vertical axis: 1/Z is linear in the image coordinates
    z0, slope = 2500.0, np.tan(np.radians(40))
    cx = -geom.Q[0, 3]
    inv_z = (1.0 - slope * (xs - cx) / f) / z0
    disp = (f * b * inv_z).astype(np.float32)
    m = flat_wall_metrics(geom, disp, (200, 150, 200, 150))
    assert m.subpixel_rms_px < 1e-3 and m.plane_fit_rms_mm < 0.05
    assert m.fill_rate_pct == 100
    assert m.flat and m.as_dict()["flat"] is True


def test_a_box_across_an_edge_is_said_not_to_be_flat(geom):
    """A box across a card's edge (a card at 1.5 m before a wall at 5.7 m) read "plane-fit RMS
    202.8 mm" as if it were a wall's figure: it is flagged not flat, a noisy wall is not."""
    f, b = geom.focal_px, geom.baseline_mm
    disp = np.full((480, 640), f * b / 5700.0, np.float32)
    disp[:, 320:] = f * b / 1500.0
    rng = np.random.default_rng(2)
    noisy = (f * b / 2000.0 + rng.normal(0, 0.3, disp.shape)).astype(np.float32)
    edge = flat_wall_metrics(geom, disp, (280, 200, 80, 60))
    assert not edge.flat and edge.subpixel_rms_px > 2  # measured 2.4 px
    wall = flat_wall_metrics(geom, noisy, (100, 200, 80, 60))  # a wall at 2 m, 0.3 px of noise
    assert wall.flat and wall.subpixel_rms_px == pytest.approx(0.3, rel=0.1)


def test_a_box_without_enough_valid_pixels_is_refused(geom):
    disp = np.full((480, 640), np.nan, np.float32)
    disp[100:103, 100:105] = 30
    with pytest.raises(QualityError, match="only 15 of 1600 pixels"):
        flat_wall_metrics(geom, disp, (100, 100, 40, 40))


@pytest.mark.slow
def test_metrics_on_the_webcam_rig_target():
    rig = SyntheticRig(seed=0)
    calib = rig.true_calibration()
    pipe = DepthPipeline(calib, preset("fast"), PipelineOptions(make_cloud=False))
    out = {}
    for z in (1.0, 2.0, 3.5):
        rig.set_target(z * 1000)
        f = rig.read()
        r = pipe.process(f.left, f.right)
        roi = roi_to_rectified(calib, pipe.geometry, rig.target_roi())
        out[z] = flat_wall_metrics(pipe.geometry, r.disparity, roi, true_distance_m=z)
    f, b = pipe.geometry.focal_px, pipe.geometry.baseline_mm
    for z, m in out.items():
        assert m.fill_rate_pct > 95
        # SGBM's per-pixel disparity is in 1/16 px steps: its median is off by up to ~1/16 px
        # (measured -0.8 % to +0.8 % at 1-3.5 m), the refined box distance is not (test_accuracy)
        assert abs(m.z_accuracy_pct) < 2.0
        assert 0.02 < m.subpixel_rms_px < 0.5  # SGBM's sub-pixel noise (measured 0.04-0.18)
        # the two RMS agree through dZ = Z² / (f·B) · dd on a fronto-parallel wall
        assert m.plane_fit_rms_mm == pytest.approx(z * z * 1e6 / (f * b) * m.subpixel_rms_px, rel=0.25)


@pytest.mark.slow
def test_the_live_metrics_of_a_half_scale_match_take_each_matched_pixel_once():
    """Matched at scale 0.5, the live read-out computes the metrics on every second pixel of
    the box (the matched ones; the others are their copies): the same figures from a quarter
    of the points at a quarter of the cost (measured, seeds 0-2 at 1-4 m: the same fill, the
    RMS within 0.5 %). A big box is read on a subgrid of at most 16000 pixels."""
    from stereorig.core.depth.live import LIVE_WALL_PIXELS, live_wall_step

    assert live_wall_step((0, 0, 80, 60), 1) == 1
    assert live_wall_step((0, 0, 80, 60), 2) == 2
    k = live_wall_step((0, 0, 640, 360), 2)
    assert k == 4 and (640 // k) * (360 // k) <= LIVE_WALL_PIXELS
    rig = SyntheticRig(width=1280, height=720, seed=1)
    calib = rig.true_calibration()
    pipe = DepthPipeline(
        calib, preset("fast", num_disparities=128, scale=0.5), PipelineOptions(make_cloud=False)
    )
    for z in (1.5, 3.0):
        rig.set_target(z * 1000)
        f = rig.read()
        r = pipe.process(f.left, f.right)
        x, y, w, h = roi_to_rectified(calib, pipe.geometry, rig.target_roi())
        for roi in ((x, y, w, h), (x + 1, y + 1, w - 1, h - 1)):  # odd and even corners
            every = flat_wall_metrics(pipe.geometry, r.disparity, roi, true_distance_m=z)
            half = flat_wall_metrics(pipe.geometry, r.disparity, roi, true_distance_m=z, step=2)
            assert half.points < 0.3 * every.points
            assert abs(half.fill_rate_pct - every.fill_rate_pct) < 0.5
            assert half.subpixel_rms_px == pytest.approx(every.subpixel_rms_px, rel=0.03)
            assert half.plane_fit_rms_mm == pytest.approx(every.plane_fit_rms_mm, rel=0.03)
            assert half.distance_m == pytest.approx(every.distance_m, rel=1e-3)
    # the Depth step's live job reads the matched pixels; the Range check step's takes every one
    from stereorig.core.depth.live import DepthJob

    for every_pixel, expected in ((False, half), (True, every)):
        job = DepthJob(pipe.params, wall_every_pixel=every_pixel, roi=roi)
        got = job.measure(r, pipe.geometry, 0.0).wall
        assert got is not None and got.points == expected.points
