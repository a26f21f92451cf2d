"""Is a box's ± honest? Webcam-grade range targets on the synthetic rig (a textured card,
fronto-parallel, at 1-4 m; boxes of 36 px at 1 m down to 12 px at 4 m, placed at random on the
card), each box measured on one frame with the rig's true calibration and judged against the
truth and against its Cramér–Rao bound from the rig's noise-free images. Used by
scripts/sigma_bench.py and tests/test_sigma_bound.py."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.colour import to_gray
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import (
    calibration_depth_sigma,
    depth_uncertainty,
    measure_box,
    roi_to_rectified,
)
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.rangecheck import disparity_bound_px, small_box_px


@dataclass(frozen=True)
class BoxTrial:
    seed: int
    z_m: float
    box_px: int
    error_m: float  # measured depth - true depth
    sigma_m: float  # the ± the measurement reports
    bound_m: float  # the box's Cramér–Rao bound, from the noise-free images (the truth)
    bound_px: float
    noise_true: float  # grey levels: the frame minus the noise-free image over the box
    noise_measured: float  # what measure_box measured from the images
    bound_px_measured: float
    decided_by: str
    sigma_px: float  # the noise part of the ±, px
    floor_m: float  # the part of the ± that is not the image's (calibration, resampling)
    m_per_px: float  # depth change per px of disparity at this box

    def sigma_with(self, noise_over_bound: float) -> float:
        """The ± this box would report with another NOISE_OVER_BOUND (sigma_px taken as the
        fit's σ, i.e. measured with NOISE_OVER_BOUND = 0)."""
        px = max(self.sigma_px, noise_over_bound * self.bound_px_measured)
        return float(np.hypot(px * self.m_per_px, self.floor_m))


def true_bound_px(rig, pipe, frame, roi_raw) -> tuple[float, float]:
    """(bound px, noise σ) of a box from the rig's noise-free left image: σ what the frame
    differs from it by over the box, the gradient of the noise-free rectified view (Lanczos)."""
    x, y, w, h = roi_raw
    clean = to_gray(rig.clean_images(frame.index)[0])
    sigma = float(
        np.std(to_gray(frame.left).astype(np.float32)[y : y + h, x : x + w] - clean[y : y + h, x : x + w])
    )
    rect = cv2.remap(clean, *pipe.maps.float_maps()[0], cv2.INTER_LANCZOS4)
    return disparity_bound_px(rect, roi_to_rectified(pipe.calib, pipe.geometry, roi_raw), sigma), sigma


def box_trials(make_rig, seeds, distances_m, params=None, spread: float = 0.25):
    """Yield a BoxTrial for every seed and distance: a new rig per seed, *make_rig*(seed) (e.g.
    SyntheticRig(seed=seed): its own textures and noise), the box of small_box_px(z) px moved
    off the target's centre by up to *spread* of the target's size."""
    for seed in seeds:
        rig = make_rig(int(seed))
        calib = rig.true_calibration()
        pipe = DepthPipeline(calib, params or preset("fast"), PipelineOptions(make_cloud=False))
        g, rel = pipe.geometry, calibration_depth_sigma(calib)
        rng = np.random.default_rng([int(seed), 26])
        rig.open()
        try:
            for z in distances_m:
                rig.set_target(float(z) * 1000.0)
                b = small_box_px(z)
                bx, by, _, _ = rig.target_roi(box_px=b)
                tx, ty, tw, th = rig.target_roi(shrink=0.0)
                dx, dy = rng.uniform(-spread, spread, 2) * (tw - b, th - b)
                roi = (int(round(bx + dx)), int(round(by + dy)), b, b)
                f = rig.read()
                r = pipe.process(f.left, f.right)
                rr = roi_to_rectified(calib, g, roi)
                m, why = measure_box(
                    g,
                    r.disparity,
                    rr,
                    r.rect_left,
                    r.rect_right,
                    views=r.views,
                    calib_sigma=rel,
                    search_range=(pipe.params.min_disparity, pipe.params.max_disparity),
                )
                if m is None:
                    raise AssertionError(f"seed {seed}, {z} m: {why}")
                bpx, sigma = true_bound_px(rig, pipe, f, roi)
                bound_m = float(depth_uncertainty(z, g.focal_px, g.baseline_mm * 1e-3, bpx))
                yield BoxTrial(
                    int(seed),
                    float(z),
                    b,
                    m.depth_m - float(z),
                    m.uncertainty_m,
                    bound_m,
                    bpx,
                    sigma,
                    m.noise_sigma,
                    m.bound_px,
                    m.sigma_decided_by,
                    m.sigma_px,
                    m.uncertainty_floor_m,
                    float(depth_uncertainty(m.depth_m, g.focal_px, g.baseline_mm * 1e-3, 1.0)),
                )
        finally:
            rig.set_target(None)


def coverage(trials) -> dict:
    """Within 2 and 3 σ (%), the worst |error| / σ, error / bound RMS, σ / bound (min, median)
    and how many boxes report a σ below their bound."""
    t = list(trials)
    e = np.abs([x.error_m for x in t])
    s = np.array([x.sigma_m for x in t])
    b = np.array([x.bound_m for x in t])
    return {
        "boxes": len(t),
        "within_2_sigma_pct": float(100 * np.mean(e <= 2 * s)),
        "within_3_sigma_pct": float(100 * np.mean(e <= 3 * s)),
        "worst_error_over_sigma": float(np.max(e / s)),
        "error_over_bound_rms": float(np.sqrt(np.mean((e / b) ** 2))),
        "sigma_over_bound_min": float(np.min(s / b)),
        "sigma_over_bound_median": float(np.median(s / b)),
        "below_bound": int(np.sum(s < b)),
        "median_abs_z": float(np.median(e / s)),
    }
