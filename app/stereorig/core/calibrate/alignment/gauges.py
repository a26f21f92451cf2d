"""Alignment gauges for lining the cameras up (the thesis' Appendix A): vertical offset, roll
and relative scale from the board's corners when a board is in view, else from feature
matches; which way round the cameras are; sharpness from Sobel gradient energy, a brightness
comparison, and an edge view that shows where texture is missing."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.alignment.matches import (
    BOARD,
    FEATURES,
    MIN_CONSISTENT,
    board_pairs,
    feature_pairs,
    fit_vertical,
    majority_side,
)
from stereorig.core.calibrate.quality import sharpness
from stereorig.core.colour import to_gray


@dataclass(frozen=True)
class AlignTolerance:
    vertical_px: float = 2.0
    roll_deg: float = 0.3
    scale: float = 0.01  # relative
    sharpness_ratio: float = 0.7  # the softer camera must reach this fraction of the sharper
    brightness_ratio: float = 0.85
    min_sharpness: float = 150.0  # Sobel energy below which a view is out of focus / textureless


@dataclass(frozen=True)
class AlignmentReport:
    matches: int  # consistent point pairs the offset, roll and scale were fitted on
    vertical_offset_px: float  # right minus left at the image centre (+ = right view lower)
    roll_deg: float  # roll of the right camera relative to the left (+ = clockwise seen from behind)
    scale: float  # right / left (vertical)
    sharpness_left: float
    sharpness_right: float
    brightness_left: float
    brightness_right: float
    ok_vertical: bool
    ok_roll: bool
    ok_scale: bool
    ok_focus: bool
    ok_brightness: bool
    advice: tuple[str, ...]
    lens_offset_px: float = 0.0  # the part of the offset the lenses' principal points make
    notes: tuple[str, ...] = ()  # what the technician should know but need not act on
    basis: str = FEATURES  # what the point pairs were: BOARD (corners) or FEATURES (ORB)
    swapped: bool = False  # the left image's features sit left of the right image's: exchanged
    disparity_px: float = float("nan")  # median x_left - x_right of the consistent pairs

    @property
    def aligned(self) -> bool:
        return self.ok_vertical and self.ok_roll and self.ok_scale

    @property
    def valid(self) -> bool:
        return self.matches >= MIN_CONSISTENT and math.isfinite(self.vertical_offset_px)


def analyse(
    left: np.ndarray,
    right: np.ndarray,
    tol: AlignTolerance | None = None,
    max_width: int = 640,
    lens_offset_px: float = 0.0,
    board=None,
) -> AlignmentReport:
    """Compare the two raw views. With *board* (a BoardSpec) in view in both, its corners (the
    same ids in both views) are the point pairs; else ORB matches (cross-checked), at most
    *max_width* wide. A robust fit of their vertical mismatch gives roll, vertical scale and the
    vertical offset at the image centre; the sign of their horizontal offset tells a swapped
    rig. *lens_offset_px* is the offset the two lenses make by themselves (their principal
    points' row difference, from a calibration): the reported offset is the rest, what the mount
    can fix."""
    tol = tol or AlignTolerance()
    gl, gr = to_gray(left), to_gray(right)
    h, w = gl.shape
    s = min(1.0, max_width / w)
    sl, sr = gl, gr
    if s < 1.0:
        sl = cv2.resize(gl, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        sr = cv2.resize(gr, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    sh_l, sh_r = sharpness(sl), sharpness(sr)
    b_l, b_r = float(sl.mean()), float(sr.mean())
    pairs, scale_px = board_pairs(gl, gr, board), 1.0
    if pairs is None:
        pairs, scale_px = feature_pairs(sl, sr), s
        pairs = majority_side(pairs, w * s / 2, h * s / 2)
    n, dy, roll, scale, swapped, disp = 0, float("nan"), float("nan"), float("nan"), False, float("nan")
    fit = fit_vertical(pairs, w * scale_px / 2, h * scale_px / 2)
    if fit is not None:
        n = fit.consistent
        roll = -math.degrees(math.asin(float(np.clip(fit.sin_roll, -1, 1))))
        scale = (1 + fit.c) / math.cos(math.radians(roll))
        dy = fit.t / scale_px - lens_offset_px
        swapped, disp = fit.swapped, fit.disparity_px / scale_px
    return judge(
        n, dy, roll, scale, sh_l, sh_r, b_l, b_r, tol, lens_offset_px,
        basis=pairs.basis, swapped=swapped, disparity_px=disp,
    )  # fmt: skip


def judge(
    n, dy, roll, scale, sh_l, sh_r, b_l, b_r, tol=None, lens_offset_px: float = 0.0,
    basis: str = FEATURES, swapped: bool = False, disparity_px: float = float("nan"),
) -> AlignmentReport:  # fmt: skip
    """The report for measured values: which gauges are within tolerance and the advice. Below
    MIN_CONSISTENT matches there is no reading: offset, roll and scale are NaN."""
    tol = tol or AlignTolerance()
    if n < MIN_CONSISTENT:
        dy = roll = scale = float("nan")
        swapped = False
    ok_v = bool(abs(dy) <= tol.vertical_px) if math.isfinite(dy) else False
    ok_r = bool(abs(roll) <= tol.roll_deg) if math.isfinite(roll) else False
    ok_s = bool(abs(scale - 1) <= tol.scale) if math.isfinite(scale) else False
    soft, sharp_ = min(sh_l, sh_r), max(sh_l, sh_r)
    ok_f = soft >= tol.min_sharpness and soft >= tol.sharpness_ratio * sharp_
    ok_b = min(b_l, b_r) >= tol.brightness_ratio * max(b_l, b_r)
    advice = _advice(n, dy, roll, scale, ok_v, ok_r, ok_s, sh_l, sh_r, b_l, b_r, ok_f, ok_b, tol)
    if swapped:
        advice = (swap_sentence(disparity_px, basis),)
    notes = ()
    if lens_offset_px and n >= MIN_CONSISTENT:  # not advice: nothing to do about it
        notes = (
            f"The vertical offset leaves out the {lens_offset_px:+.1f} px the lenses make by themselves "
            "(their principal points, from the calibration): no mount can remove that part.",
        )
    return AlignmentReport(
        n, dy, roll, scale, sh_l, sh_r, b_l, b_r, ok_v, ok_r, ok_s, ok_f, ok_b, advice, lens_offset_px,
        notes, basis, bool(swapped), float(disparity_px),
    )  # fmt: skip


def swap_sentence(disparity_px: float, basis: str = FEATURES) -> str:
    what = "the board's corners" if basis == BOARD else "the scene's features"
    return (
        f"The cameras look swapped: {what} sit {abs(disparity_px):.0f} px further LEFT in the left "
        "image than in the right one (in a rig the right way round they sit further right). "
        "Swap left and right before aligning or capturing (if they are not swapped, the right camera "
        "is turned far inwards: turn it back)."
    )


def too_few_sentence(n: int) -> str:
    return (
        f"Too few consistent matches ({n}) to measure: point the rig at a textured scene or hold the "
        "board in view."
    )


def _advice(n, dy, roll, scale, ok_v, ok_r, ok_s, sh_l, sh_r, b_l, b_r, ok_f, ok_b, tol) -> tuple[str, ...]:
    out = []
    if n < MIN_CONSISTENT:
        return (too_few_sentence(n),)
    if not ok_r:
        way = "anticlockwise" if roll > 0 else "clockwise"  # undo the measured roll
        out.append(f"Roll the right camera {abs(roll):.2f}° {way} (as seen from behind the rig).")
    if not ok_v:
        # content lower in the right view = the right camera sits (or points) too high
        way, tilt = ("Lower", "down") if dy > 0 else ("Raise", "up")
        out.append(
            f"{way} the right camera or tilt it {tilt}: the scene sits {abs(dy):.1f} px "
            f"{'lower' if dy > 0 else 'higher'} in its view."
        )
    if not ok_s:
        out.append(
            f"The right view is {100 * (scale - 1):+.1f} % in scale: match the zoom/focus or the distance."
        )
    if not ok_f:
        which = "left" if sh_l < sh_r else "right"
        if min(sh_l, sh_r) < tol.min_sharpness:
            out.append(f"The {which} camera looks out of focus (or the scene lacks texture).")
        else:
            out.append(f"The {which} camera is less sharp than the other: refocus it.")
    if not ok_b:
        which = "left" if b_l < b_r else "right"
        out.append(
            f"The {which} view is darker ({min(b_l, b_r):.0f} vs {max(b_l, b_r):.0f}): "
            "match exposure and gain."
        )
    if not out:
        out.append("Aligned: vertical offset, roll and scale are within tolerance.")
    return tuple(out)


def edge_view(image: np.ndarray, threshold: float = 40.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Sobel gradient magnitude (8-bit, scaled), the thresholded edge map, and the fraction of
    16x16 cells with too little texture for stereo matching."""
    g = to_gray(image).astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    mag = cv2.magnitude(gx, gy)
    edges = (mag > threshold).astype(np.uint8) * 255
    h, w = g.shape
    cells = cv2.resize(mag, (max(1, w // 16), max(1, h // 16)), interpolation=cv2.INTER_AREA)
    poor = float(np.mean(cells < threshold * 0.5))
    return cv2.convertScaleAbs(mag, alpha=255.0 / max(1.0, float(np.percentile(mag, 99)))), edges, poor
