"""Issue 26 §5: a box's ± never claims more than its pixels allow. The σ of a box is never below
its Cramér–Rao bound (from the noise-free images: what no unbiased estimate beats), the noise it
is built from is measured from the images, and the read-out names the term that sets it."""

import json

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.acquire.synthetic.raytrace import noise_texture
from stereorig.core.depth import noise
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import measure_box, roi_to_rectified
from stereorig.core.depth.noise import SIGMA_TERMS, box_noise, shift_bound_px
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.sigmacheck import box_trials, coverage, true_bound_px


def _pair(seed: int, sigma: float, d: float, h: int = 14, w: int = 14, span: int = 16):
    """A textured strip, its copy shifted by *d* px, each with white noise σ; the left box
    window (h+2 x w+2) and the right strip as box_noise takes them, and the clean left box."""
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(noise_texture(rng, 200, 40)[..., 1].astype(np.float32), (0, 0), 0.8)
    ys = np.arange(h + 2, dtype=np.float32)[:, None].repeat(w + 2 + span, 1) + 10
    xs = np.arange(w + 2 + span, dtype=np.float32)[None, :].repeat(h + 2, 0) + 60
    right_clean = cv2.remap(tex, xs, ys, cv2.INTER_CUBIC)
    left_clean = cv2.remap(tex, xs[:, span:] - np.float32(d), ys[:, span:], cv2.INTER_CUBIC)
    left = left_clean + rng.normal(0, sigma, left_clean.shape).astype(np.float32)
    right = right_clean + rng.normal(0, sigma, right_clean.shape).astype(np.float32)
    return left, right, left_clean


def test_box_noise_measures_the_noise_and_the_bound_of_a_shifted_texture():
    ratios, bounds = [], []
    for seed in range(8):
        left, right, clean = _pair(seed, 3.0, 7.3)
        n = box_noise(left, right, 7.3)
        assert n is not None
        ratios.append(n.sigma / 3.0)
        gx = (clean[1:-1, 2:] - clean[1:-1, :-2]) * 0.5
        bounds.append(n.bound_px / shift_bound_px(float(np.sum(gx.astype(np.float64) ** 2)), 3.0))
    # measured over seeds 0-7: noise 0.87-1.04 x the true σ, bound 0.86-1.03 x the clean one
    assert 0.8 < min(ratios) and max(ratios) < 1.15
    assert 0.8 < min(bounds) and max(bounds) < 1.15
    # the ± takes 1.2 x the measured bound: above the clean bound even at the lowest reading
    assert noise.NOISE_OVER_BOUND * min(bounds) >= 1.0


def test_box_noise_needs_room_for_the_shifted_box():
    left, right, _ = _pair(0, 3.0, 7.3, span=8)
    assert box_noise(left, right, 7.3) is None  # 8 columns cannot hold a 7.3 px shift plus the kernel


def _rig(seed: int) -> SyntheticRig:
    return SyntheticRig(seed=seed)


def _box(seed: int, z: float, box_px: int, calib_sigma=(0.0, 0.0)):
    rig = SyntheticRig(seed=seed)
    calib = rig.true_calibration()
    pipe = DepthPipeline(calib, preset("fast"), PipelineOptions(make_cloud=False))
    rig.set_target(z * 1000)
    roi = rig.target_roi(box_px=box_px)
    f = rig.read()
    r = pipe.process(f.left, f.right)
    rr = roi_to_rectified(calib, pipe.geometry, roi)
    m, why = measure_box(pipe.geometry, r.disparity, rr, views=r.views, calib_sigma=calib_sigma)
    assert m is not None, why
    bound_px, sigma = true_bound_px(rig, pipe, f, roi)
    return m, bound_px, sigma


def test_small_far_boxes_are_never_given_a_sigma_below_their_bound():
    # seed 3, 14-16 px boxes at 4.0 and 3.7 m placed off the card's centre: before this change
    # the fit's σ of the 3.7 m box was 0.71 x its bound (no estimate can do better); now the
    # noise term is 1.2 x the bound measured from the images (σ/bound measured 1.37 and 1.49)
    trials = list(box_trials(_rig, [3], [4.0, 3.7]))
    for t in trials:
        assert t.sigma_m >= t.bound_m
        assert t.noise_measured == pytest.approx(t.noise_true, rel=0.25)  # 3.71 / 4.31, 4.09 / 4.34
    assert [t.decided_by for t in trials] == ["noise", "noise"]


def test_the_read_out_names_the_image_noise_when_it_sets_the_sigma():
    m, bound_px, _ = _box(0, 4.0, 12)
    assert m.sigma_px >= bound_px  # measured 1.36 x
    assert m.sigma_decided_by == "noise"
    assert "image noise" in m.sigma_reason
    assert m.as_dict()["sigma_decided_by"] == "noise"


def test_a_box_measured_without_its_images_has_no_bound_and_still_writes_json():
    rig = SyntheticRig(seed=0)
    calib = rig.true_calibration()
    pipe = DepthPipeline(calib, preset("fast"), PipelineOptions(make_cloud=False))
    rig.set_target(2000)
    f = rig.read()
    r = pipe.process(f.left, f.right)
    rr = roi_to_rectified(calib, pipe.geometry, rig.target_roi(box_px=30))
    m, _ = measure_box(pipe.geometry, r.disparity, rr)  # the disparities alone: no noise to measure
    assert m is not None and not np.isfinite(m.bound_px)
    assert m.sigma_decided_by in ("texture", "calibration")
    d = json.loads(json.dumps(m.as_dict(), allow_nan=False))
    assert d["noise_sigma"] is None and d["bound_px"] is None and d["sigma_px"] >= 0


def test_the_calibration_decides_the_sigma_when_its_own_uncertainty_is_larger():
    # a calibration with a yaw σ of 0.01° (0.11 px on every disparity) outweighs a 36 px box's noise
    m, _, _ = _box(1, 1.0, 36, calib_sigma=(0.0, 620 * np.radians(0.01)))
    assert m.sigma_decided_by == "calibration"
    assert "calibration" in m.sigma_reason
    assert m.sigma_decided_by in SIGMA_TERMS


@pytest.mark.slow
def test_every_box_gets_at_least_its_bound_and_the_plus_minus_covers_the_errors():
    """48 boxes (seeds 0-3 x 12 distances, 1-4 m, 36 -> 12 px, at random on the card), one
    frame each, the true calibration. Measured (scripts/sigma_bench.py, seeds 0-7, 96 boxes):
    before, 12 boxes below their bound (σ/bound min 0.76), 94.8 % within 2 σ; now none below
    (min 1.21), 97.9 % within 2 σ, 100 % within 3 σ, error/bound RMS 1.52."""
    trials = list(box_trials(_rig, range(4), np.linspace(1.0, 4.0, 12)))
    assert len(trials) == 48
    for t in trials:
        assert t.sigma_m >= t.bound_m, t
        assert t.decided_by in SIGMA_TERMS
    c = coverage(trials)
    assert c["within_2_sigma_pct"] >= 90
    assert c["within_3_sigma_pct"] >= 97.5
    assert c["error_over_bound_rms"] <= 1.7  # the measurement itself: 1.52 over seeds 0-7
    assert c["median_abs_z"] > 0.3  # not inflated into uselessness (0.48 measured)
