"""What the Align gauges measure from: point pairs between the two raw views, either the
corners of a calibration board in view (unambiguous: the same corner ids in both views) or ORB
feature matches (cross-checked; on a checkerboard's repeated squares many are wrong), the
robust fit of their vertical mismatch, and which way round the cameras are (the sign of the
horizontal offset over the scene)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.boards import BoardSpec, detect, orient_pair
from stereorig.core.calibrate.health import tukey_plane_fit

MIN_CONSISTENT = 20  # fewer consistent pairs on one vertical fit than this: no reading, say so
BOARD = "board corners"
FEATURES = "feature matches"
# The cameras read as swapped when the consistent matches lie left of their partner in the right
# view (disparity x_left - x_right < 0): over the scene by more than SWAP_MEDIAN_PX (median), and
# nearly all of them (at most SWAP_MAX_POSITIVE the other way). Measured: swapped pairs of the real
# sets have 0-4 % the other way and medians of -35 to -134 px (one pair -5 px), the synthetic rig
# swapped 0 % and -21 px. A right camera turned inwards moves the far scene the same way: 1° toe-in
# (synthetic) reads +10 px with 96 % positive, 2° -6 px with 11 % positive (not called swapped), 3°
# -12 px with 1 % (called swapped: by the sign alone it cannot be told from a swap, so the sentence
# names both).
SWAP_MEDIAN_PX = -3.0
SWAP_MAX_POSITIVE = 0.05


@dataclass(frozen=True)
class PointPairs:
    """Corresponding points (N, 2) in the left and right view, in the image's pixels, and what
    they are (BOARD or FEATURES)."""

    left: np.ndarray
    right: np.ndarray
    basis: str

    def __len__(self) -> int:
        return len(self.left)


@dataclass(frozen=True)
class VerticalFit:
    """dy = y_r - y_l = t + sin_roll (x - cx) + c (y - cy), fitted robustly on the consistent
    point pairs (``inliers``, a mask over the pairs); ``disparity_px`` is the median horizontal
    offset x_l - x_r of those, ``positive_share`` the share of them with x_l > x_r."""

    consistent: int
    t: float
    sin_roll: float
    c: float
    disparity_px: float
    positive_share: float
    inliers: np.ndarray

    @property
    def swapped(self) -> bool:
        """The cameras look exchanged: the left image's features sit LEFT of the same features in
        the right image over the scene (a correct rig has them to the right)."""
        return self.disparity_px < SWAP_MEDIAN_PX and self.positive_share <= SWAP_MAX_POSITIVE


_orb = None


def _detector():
    global _orb
    if _orb is None:
        _orb = cv2.ORB_create(nfeatures=1500, fastThreshold=10)
    return _orb


def feature_pairs(gl: np.ndarray, gr: np.ndarray) -> PointPairs:
    """ORB matches (cross-checked) that are not far apart vertically; either horizontal sign is
    kept (a swapped rig's true matches have x_left < x_right)."""
    empty = PointPairs(np.zeros((0, 2), np.float32), np.zeros((0, 2), np.float32), FEATURES)
    orb = _detector()
    kl, dl = orb.detectAndCompute(gl, None)
    kr, dr = orb.detectAndCompute(gr, None)
    if dl is None or dr is None or len(kl) < 8 or len(kr) < 8:
        return empty
    m = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(dl, dr)
    if not m:
        return empty
    pl = np.float32([kl[x.queryIdx].pt for x in m])
    pr = np.float32([kr[x.trainIdx].pt for x in m])
    keep = np.abs(pl[:, 1] - pr[:, 1]) < 0.15 * gl.shape[0]
    return PointPairs(pl[keep], pr[keep], FEATURES)


def board_pairs(gl: np.ndarray, gr: np.ndarray, spec: BoardSpec | None) -> PointPairs | None:
    """The board's corners found in both views, paired by id (None: no board given, or not in
    both views). The live (fast) detection: ~5 ms when no board is in view."""
    if spec is None:
        return None
    dl = detect(gl, spec, fast=True)
    if not dl.found:
        return None
    dr = detect(gr, spec, fast=True)
    if not dr.found:
        return None
    dr = orient_pair(spec, dl, dr)
    common, il, ir = np.intersect1d(dl.ids, dr.ids, return_indices=True)
    if len(common) < MIN_CONSISTENT:
        return None
    return PointPairs(dl.corners[il].astype(np.float32), dr.corners[ir].astype(np.float32), BOARD)


def fit_vertical(pairs: PointPairs, cx: float, cy: float, iters: int = 10) -> VerticalFit | None:
    """Robust fit of the vertical mismatch over the pairs (only the vertical component: the
    horizontal one carries the disparity, which depends on depth). None with fewer than 8."""
    if len(pairs) < 8:
        return None
    pl, pr = pairs.left, pairs.right
    x = pl[:, 0].astype(np.float64) - cx
    y = pl[:, 1].astype(np.float64) - cy
    dy = (pr[:, 1] - pl[:, 1]).astype(np.float64)
    fit = tukey_plane_fit(x, y, dy, 3.0, 1.0, iters)
    if fit is None:
        return None
    (t, a, c), _, k = fit
    inl = np.abs(dy - (t + a * x + c * y)) < k
    d = (pl[inl, 0] - pr[inl, 0]).astype(np.float64)
    if len(d) == 0:
        return None
    return VerticalFit(int(inl.sum()), t, a, c, float(np.median(d)), float(np.mean(d > 0)), inl)


def majority_side(pairs: PointPairs, cx: float, cy: float) -> PointPairs:
    """The pairs on the side (x_l > x_r or x_l < x_r) most of the vertically consistent ones are
    on: matches of repeated texture that land on the other side are dropped before the final
    fit (a rig's true matches all lie one way, whichever way round the cameras are)."""
    first = fit_vertical(pairs, cx, cy)
    if first is None:
        return pairs
    d = pairs.left[:, 0] - pairs.right[:, 0]
    keep = d > -2 if first.positive_share >= 0.5 else d < 2
    return PointPairs(pairs.left[keep], pairs.right[keep], pairs.basis)
