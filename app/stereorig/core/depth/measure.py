"""Measurements: a box's distance (:func:`measure_box`, :class:`RegionMeasurement`) with its
σ from the fit, the resampling floor and the calibration, why a box cannot be measured, the
check of its disparity against a direct match, boxes mapped from raw to rectified pixels, and
3D points and distances at pixels.

Frames: the *rectified left* camera frame (what Q gives, x right, y down, z forward) and the
*raw left* camera frame (what a user means by "distance from the camera"): X_raw = R1^T X_rect.
Units: metres for measurements, millimetres inside calibrations.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.depth.noise import box_noise_of, noise_sigma_px, sigma_sentence
from stereorig.core.depth.planefit import refine_plane
from stereorig.core.rectification import RectifyGeometry, rectify_points

# The smallest disparity σ a box is given: OpenCV's remap places samples on a 1/32-px grid in
# each view, a uniform error of √2·(1/32)/√12 = 0.013 px between the two, rounded up. It is
# the same in every frame of a still scene, so averaging frames does not shrink it.
SIGMA_FLOOR_PX = 0.015


def calibration_depth_sigma(calib) -> tuple[float, float]:
    """What the calibration's own uncertainty (its ``std``: focal lengths, baseline, the
    relative rotation) adds to every depth: a relative σ from focal length and baseline, and a
    disparity σ in px from the yaw (a yaw error δψ shifts every disparity by f·δψ, so its
    share of the depth error grows with distance). (0, 0) for a calibration without std."""
    std = getattr(calib, "std", None) or {}
    f = float(calib.left.fx)
    rel2 = (std.get("baseline_mm", 0.0) / max(1e-9, calib.baseline_mm)) ** 2
    rel2 += (0.5 * np.hypot(std.get("left.fx", 0.0), std.get("right.fx", 0.0)) / f) ** 2
    disp_px = f * np.radians(std.get("R.y_deg", 0.0))
    return float(np.sqrt(rel2)), float(disp_px)


def depth_uncertainty(z_m, focal_px: float, baseline_m: float, sigma_d_px: float = 0.25):
    """Expected depth error sigma_Z = Z^2 * sigma_d / (f * B) in metres."""
    z = np.asarray(z_m, float)
    return z * z * sigma_d_px / (focal_px * baseline_m)


@dataclass(frozen=True)
class RegionMeasurement:
    """A region's distance. ``point_rect_m`` is the region's centre in the rectified left
    frame, ``point_raw_m`` the same point in the raw left camera frame."""

    distance_m: float
    depth_m: float
    disparity_px: float
    median_disparity_px: float
    valid_fraction: float
    uncertainty_m: float
    point_rect_m: np.ndarray
    point_raw_m: np.ndarray
    refined: bool
    roi_rect: tuple[int, int, int, int]
    uncertainty_floor_m: float = 0.0  # the part of uncertainty_m that averaging frames keeps
    # the box's own limits (see core/depth/noise.py): the noise measured in its pixels (grey
    # levels), the Cramér–Rao bound of its disparity (px) and the disparity σ it is given (px)
    noise_sigma: float = float("nan")
    bound_px: float = float("nan")
    sigma_px: float = float("nan")
    sigma_decided_by: str = ""  # which term sets the ±: one of noise.SIGMA_TERMS

    @property
    def sigma_reason(self) -> str:
        """One sentence on what sets the ± (for the Depth read-out)."""
        return sigma_sentence(self.sigma_decided_by, self.noise_sigma, self.bound_px, self.sigma_px)

    def as_dict(self) -> dict:
        return {
            "distance_m": self.distance_m,
            "depth_m": self.depth_m,
            "disparity_px": self.disparity_px,
            "median_disparity_px": self.median_disparity_px,
            "valid_fraction": self.valid_fraction,
            "uncertainty_m": self.uncertainty_m,
            "point_m": self.point_raw_m.tolist(),
            "refined": self.refined,
            "roi_rectified": list(self.roi_rect),
            **{k: _finite(getattr(self, k)) for k in ("noise_sigma", "bound_px", "sigma_px")},
            "sigma_decided_by": self.sigma_decided_by,
        }


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None  # JSON has no NaN


def roi_to_rectified(
    calib, geom: RectifyGeometry, roi: tuple[int, int, int, int]
) -> tuple[int, int, int, int]:
    """Map a box in raw left-image pixels to the rectified left image (bounding box of its
    rectified outline), clipped to the image."""
    x, y, w, h = roi
    n = 8
    t = np.linspace(0, 1, n)
    outline = np.concatenate(
        [
            np.stack([x + t * w, np.full(n, y)], 1),
            np.stack([np.full(n, x + w), y + t * h], 1),
            np.stack([x + w - t * w, np.full(n, y + h)], 1),
            np.stack([np.full(n, x), y + h - t * h], 1),
        ]
    )
    r = rectify_points(calib, geom, outline, "left")
    W, H = geom.size
    x0, y0 = np.clip(np.floor(r.min(0)), 0, [W - 1, H - 1]).astype(int)
    x1, y1 = np.clip(np.ceil(r.max(0)), 0, [W, H]).astype(int)
    return int(x0), int(y0), int(max(1, x1 - x0)), int(max(1, y1 - y0))


def _point_from(geom: RectifyGeometry, x: float, y: float, d: float) -> np.ndarray:
    v = geom.Q @ np.array([x, y, d, 1.0])
    return v[:3] / v[3] * 1e-3


class RawViews:
    """The raw pair behind a rectified result, resampled precisely on demand: refine_plane asks
    for the window it needs (see RectifyMaps.resample_window)."""

    def __init__(self, maps, left: np.ndarray, right: np.ndarray):
        self.maps, self.left, self.right = maps, left, right

    def window(self, x0: int, y0: int, x1: int, y1: int):
        return self.maps.resample_window(self.left, self.right, x0, y0, x1, y1)

    def coarse_window(self, x0: int, y0: int, x1: int, y1: int):
        """The same window resampled bilinearly: for checks that correlate, not measure."""
        return self.maps.resample_window(self.left, self.right, x0, y0, x1, y1, cv2.INTER_LINEAR)


MIN_VALID_SHARE = 0.25  # of the box's pixels with a disparity, to give the box a distance
MAX_REFINE_PIXELS = 1600  # a bigger box is refined on a regular subgrid of about this many


def region_problem(
    geom: RectifyGeometry,
    disp: np.ndarray,
    roi_rect: tuple[int, int, int, int],
    search_range: tuple[float, float] | None = None,
) -> str:
    """Why a box of the rectified left view gets no distance, in one sentence ("" if it can
    be measured): off the part both cameras see, too small a valid share, or a disparity at
    the edge of the matcher's search range (min, max px)."""
    x, y, w, h = (int(v) for v in roi_rect)
    vx, vy, vw, vh = geom.valid_roi
    inside = max(0, min(x + w, vx + vw) - max(x, vx)) * max(0, min(y + h, vy + vh) - max(y, vy))
    if vw > 0 and vh > 0 and inside < 0.5 * max(1, w * h):
        return "the box is off the part of the image both cameras see: move it onto the target"
    sub = disp[y : y + h, x : x + w]
    valid = np.isfinite(sub) & (sub > 0)
    frac = float(valid.sum()) / max(1, sub.size)
    if valid.sum() < 8 or frac < MIN_VALID_SHARE:
        return (
            f"only {100 * frac:.0f} % of the box has a disparity (at least {100 * MIN_VALID_SHARE:.0f} % "
            "needed): too little texture there, or the box is off the target"
        )
    if search_range is not None:
        lo, hi = (float(v) for v in search_range)
        med = float(np.median(sub[valid]))
        if med >= hi - 1.5:
            return (
                f"the box's disparity ({med:.1f} px) is at the top of the search range "
                f"({lo:.0f}-{hi:.0f} px): the target is nearer than the matcher can see; "
                "raise the disparities searched (num_disparities)"
            )
        if lo > 0 and med <= lo + 0.5:
            return (
                f"the box's disparity ({med:.1f} px) is at the bottom of the search range ({lo:.0f}-{hi:.0f} "
                "px): the target is farther than the matcher can see; lower the min disparity (min_disparity)"
            )
    return ""


def measure_box(
    geom: RectifyGeometry,
    disp: np.ndarray,
    roi_rect: tuple[int, int, int, int],
    rect_left: np.ndarray | None = None,
    rect_right: np.ndarray | None = None,
    refine: bool = True,
    sigma_floor_px: float = SIGMA_FLOOR_PX,
    views: RawViews | None = None,
    calib_sigma: tuple[float, float] = (0.0, 0.0),
    search_range: tuple[float, float] | None = None,
) -> tuple[RegionMeasurement | None, str]:
    """Distance to a region of the rectified left view: the median disparity of the region's
    valid pixels, then (given the rectified images, or better *views* of the raw pair) a
    sub-pixel refinement that fits a plane d = a + b*dx + c*dy with photometric gain and offset
    to the image intensities of the inlier pixels. The σ combines the fit's (a sandwich
    estimate, never below noise.NOISE_OVER_BOUND x the box's Cramér–Rao bound from the noise
    measured in its pixels: core/depth/noise.py), the resampling floor and *calib_sigma* (see
    calibration_depth_sigma); ``sigma_decided_by`` names the largest. Returns
    (measurement, "") or (None, why the box cannot be measured, in one sentence)."""
    problem = region_problem(geom, disp, roi_rect, search_range)
    if problem:
        return None, problem
    x, y, w, h = (int(v) for v in roi_rect)
    sub = disp[y : y + h, x : x + w]
    valid = np.isfinite(sub) & (sub > 0)
    n = int(valid.sum())
    frac = n / max(1, sub.size)
    vals = sub[valid]
    med = float(np.median(vals))
    mad = float(np.median(np.abs(vals - med))) * 1.4826
    tol = max(1.0, 3 * mad, 0.05 * med)
    inl = valid & (np.abs(sub - med) <= tol)
    ys, xs = np.nonzero(inl)
    xc, yc = x + (w - 1) / 2.0, y + (h - 1) / 2.0
    d_centre, refined, sigma_fit = med, False, None
    have_images = views is not None or (rect_left is not None and rect_right is not None)
    if len(xs) > MAX_REFINE_PIXELS:
        # a big box: refine on a regular subgrid (its σ stays far below the floor; the live
        # Depth step measured 11 ms a frame for an 80 x 60 box without this, 2x its matching)
        k = int(np.ceil(np.sqrt(len(xs) / MAX_REFINE_PIXELS)))
        on_grid = (xs % k == 0) & (ys % k == 0)
        xs, ys = xs[on_grid], ys[on_grid]
    if refine and have_images and len(xs) >= 30:
        crop = views.window if views is not None else None
        out = refine_plane(rect_left, rect_right, xs + x, ys + y, med, (xc, yc), crop=crop, size=geom.size)
        if out is not None:
            d_centre, sigma_fit = out
            refined = True
    if sigma_fit is None:
        sigma_fit = mad / np.sqrt(max(1, len(xs)))
    if search_range is not None and (views is not None or (rect_left is not None and rect_right is not None)):
        win = views.coarse_window if views is not None else None
        problem = box_match_problem(rect_left, rect_right, (x, y, w, h), med, search_range, window=win)
        if problem:
            return None, problem
    noise = (
        box_noise_of(geom.size, views, rect_left, rect_right, (x, y, w, h), d_centre, inl)
        if have_images
        else None
    )
    sigma_d, decided = noise_sigma_px(sigma_fit, noise)
    p_rect = _point_from(geom, xc, yc, d_centre)
    p_raw = geom.R1.T @ p_rect
    f, b = geom.focal_px, geom.baseline_mm * 1e-3
    z = float(p_raw[2])
    noise_m = float(depth_uncertainty(p_rect[2], f, b, sigma_d))
    rel, cal_px = calib_sigma
    floor_m = float(np.hypot(depth_uncertainty(p_rect[2], f, b, np.hypot(sigma_floor_px, cal_px)), rel * z))
    if floor_m > noise_m:
        decided = "calibration"
    m = RegionMeasurement(
        float(np.linalg.norm(p_raw)),
        z,
        float(d_centre),
        med,
        float(frac),
        float(np.hypot(noise_m, floor_m)),
        p_rect,
        p_raw,
        refined,
        (x, y, w, h),
        floor_m,
        noise.sigma if noise is not None else float("nan"),
        noise.bound_px if noise is not None else float("nan"),
        float(sigma_d),
        decided,
    )
    return m, ""


def measure_region(*args, **kwargs) -> RegionMeasurement | None:
    """measure_box without the reason: the measurement, or None."""
    return measure_box(*args, **kwargs)[0]


def box_match_problem(rect_left, rect_right, roi_rect, d: float, search_range, window=None) -> str:
    """Check a box's disparity *d* against a direct match of the box along its row (ZNCC over
    twice the search range): "" when the views agree there, else why not — the best match lies
    beyond the matcher's search range (the target is too near: SGBM then returns plausible but
    wrong disparities, 1.06 m for a target at 0.5 m measured here), or elsewhere (a repeated
    pattern, an occlusion), or nowhere (the views do not show the same surface). *window*
    (x0, y0, x1, y1) -> (left, right), e.g. RawViews.window, gives the views' strip instead of
    the rectified images (only the strip is resampled)."""
    x, y, w, h = (int(v) for v in roi_rect)
    lo, hi = (float(v) for v in search_range)
    x0 = max(0, x - int(2 * hi + 8))

    def grey(img, x_from, x_to):
        part = img[y : y + h, x_from:x_to]
        return (cv2.cvtColor(part, cv2.COLOR_BGR2GRAY) if part.ndim == 3 else part).astype(np.float32)

    if window is not None:
        wl, wr = window(x0, y, x + w, y + h)
        tmpl, strip = np.ascontiguousarray(wl[:, x - x0 :], np.float32), wr.astype(np.float32, copy=False)
    else:
        tmpl, strip = grey(rect_left, x, x + w), grey(rect_right, x0, x + w)
    if tmpl.size < 16 or float(tmpl.std()) < 2.0:
        return ""  # no texture to judge by: the valid share decides
    if strip.shape[1] < w + 2:
        return ""
    res = cv2.matchTemplate(strip, tmpl, cv2.TM_CCOEFF_NORMED).ravel()
    shifts = x - (x0 + np.arange(len(res)))
    near = np.abs(shifts - d) <= 1.0
    c_d = float(res[near].max()) if near.any() else -1.0
    k = int(np.argmax(res))
    s_best, c_best = int(shifts[k]), float(res[k])
    # a repeated pattern (a checkerboard) matches almost as well at every period: there the
    # best match beyond the search range, even slightly better, means the box's is an alias
    beyond = s_best >= hi and c_best > c_d + 0.02
    if beyond or (c_best - c_d > 0.15 and c_d < 0.75):
        if s_best >= hi:
            return (
                f"the box's best match is at {s_best} px, beyond the matcher's search range "
                f"({lo:.0f}-{hi:.0f} px): the target is nearer than the matcher can see; "
                "raise the disparities searched (num_disparities)"
            )
        return (
            f"the matcher's disparity in the box ({d:.1f} px) is not where the two views match best "
            f"({s_best} px): a repeated pattern or an occlusion; move the box"
        )
    if c_best < 0.3:
        return "the two views do not show the same surface in the box (an occlusion or a reflection)"
    return ""


def point_3d(
    geom: RectifyGeometry, disp: np.ndarray, xy, rect_left=None, rect_right=None, radius: int = 7, views=None
):
    """3D point (metres, rectified left frame) at a pixel of the rectified left view, from a
    small refined region around it; None where there is no valid disparity."""
    x, y = float(xy[0]), float(xy[1])
    H, W = disp.shape
    x0, y0 = int(max(0, round(x) - radius)), int(max(0, round(y) - radius))
    x1, y1 = int(min(W, round(x) + radius + 1)), int(min(H, round(y) + radius + 1))
    m = measure_region(geom, disp, (x0, y0, x1 - x0, y1 - y0), rect_left, rect_right, views=views)
    if m is None:
        return None
    # evaluate at the exact pixel (the region's centre is within half a pixel of it)
    return _point_from(geom, x, y, m.disparity_px)


def point_distance(geom, disp, p1, p2, rect_left=None, rect_right=None, views=None) -> float | None:
    """3D distance in metres between two pixels of the rectified left view (object size)."""
    a = point_3d(geom, disp, p1, rect_left, rect_right, views=views)
    b = point_3d(geom, disp, p2, rect_left, rect_right, views=views)
    if a is None or b is None:
        return None
    return float(np.linalg.norm(a - b))
