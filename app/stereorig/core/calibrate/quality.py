"""Sample quality for calibration capture, after ROS camera_calibration: each board view gets
x, y, size and skew parameters in 0..1; coverage is how much of each range has been seen; a
view too close to an earlier one is a near-duplicate. Plus blur and motion checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.boards import BoardSpec

PARAM_RANGES = (0.7, 0.7, 0.4, 0.5)  # x, y, size, skew ranges that count as full coverage
DUPLICATE_DISTANCE = 0.2  # ROS: a new sample must differ by this much (sum of |dp|)


def outside_corners(corners: np.ndarray, spec: BoardSpec, ids: np.ndarray | None = None) -> np.ndarray | None:
    """The four outermost corners (up-left, up-right, down-right, down-left) of a full board; of
    a partly seen ChArUco board (*ids* given, at least 6 corners), where the homography of the
    corners seen puts the grid's outer corners (so that a tilted ChArUco board counts in the
    skew coverage: it did not, its corners are seldom all found)."""
    cols, rows = spec.inner_corners
    pts = np.asarray(corners, np.float64).reshape(-1, 2)
    if len(pts) == cols * rows and (
        ids is None or np.array_equal(np.asarray(ids).ravel(), np.arange(len(pts)))
    ):
        c = pts.reshape(rows, cols, 2)
        return np.array([c[0, 0], c[0, -1], c[-1, -1], c[-1, 0]], np.float64)
    if ids is None or len(pts) < 6 or len(ids) != len(pts):
        return None
    ids = np.asarray(ids, int).ravel()
    grid = np.stack([ids % cols, ids // cols], 1).astype(np.float64)
    if np.linalg.matrix_rank(grid - grid.mean(axis=0)) < 2:  # all on one line
        return None
    h, _ = cv2.findHomography(grid, pts, 0)
    if h is None:
        return None
    outer = np.array([[0, 0], [cols - 1, 0], [cols - 1, rows - 1], [0, rows - 1]], np.float64)
    quad = cv2.perspectiveTransform(outer.reshape(-1, 1, 2), h).reshape(4, 2)
    return quad if np.all(np.isfinite(quad)) else None


def _cross2(u, v) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def sample_params(
    corners: np.ndarray, spec: BoardSpec, image_size, ids: np.ndarray | None = None
) -> tuple[float, float, float, float]:
    """(x, y, size, skew) of one board view, each in 0..1; *ids* (which of the board's corners
    these are) let a partly seen ChArUco board count its size and skew."""
    w, h = image_size
    pts = np.asarray(corners, np.float64).reshape(-1, 2)
    quad = outside_corners(pts, spec, ids)
    if quad is None:
        hull = cv2.convexHull(pts.astype(np.float32)).reshape(-1, 2).astype(np.float64)
        area = float(cv2.contourArea(hull.astype(np.float32)))
        skew = 0.0
    else:
        a, b, c, d = quad
        area = 0.5 * abs(_cross2(b - a, c - a)) + 0.5 * abs(_cross2(c - a, d - a))
        ab, cb = a - b, c - b
        angle = math.acos(np.clip(np.dot(ab, cb) / (np.linalg.norm(ab) * np.linalg.norm(cb) + 1e-12), -1, 1))
        skew = min(1.0, 2.0 * abs(math.pi / 2 - angle))
    border = math.sqrt(max(area, 0.0))
    mx, my = pts.mean(axis=0)
    px = min(1.0, max(0.0, (mx - border / 2) / max(1.0, w - border)))
    py = min(1.0, max(0.0, (my - border / 2) / max(1.0, h - border)))
    size = math.sqrt(area / (w * h))
    return float(px), float(py), float(size), float(skew)


def coverage(params: list[tuple[float, float, float, float]]) -> dict[str, float]:
    """Fraction of each parameter's useful range covered so far (ROS's progress bars)."""
    names = ("x", "y", "size", "skew")
    if not params:
        return {n: 0.0 for n in names}
    p = np.asarray(params)
    span = p.max(axis=0) - p.min(axis=0)
    return {n: float(min(1.0, s / r)) for n, s, r in zip(names, span, PARAM_RANGES)}


def is_near_duplicate(p, previous, threshold: float = DUPLICATE_DISTANCE) -> bool:
    if not previous:
        return False
    d = np.abs(np.asarray(previous) - np.asarray(p)).sum(axis=1)
    return bool(d.min() < threshold)


def sharpness(gray: np.ndarray, corners: np.ndarray | None = None) -> float:
    """Mean Sobel gradient energy (|gx|^2 + |gy|^2, grey levels^2 / px) over the board's
    bounding box, or the whole image. Higher is sharper."""
    g = gray
    if corners is not None and len(corners):
        x0, y0 = np.floor(corners.min(axis=0)).astype(int)
        x1, y1 = np.ceil(corners.max(axis=0)).astype(int)
        g = gray[max(0, y0) : max(y0 + 2, y1), max(0, x0) : max(x0 + 2, x1)]
    g = g.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    return float(np.mean(gx * gx + gy * gy))


def board_edge_sharpness(gray: np.ndarray, corners: np.ndarray) -> float:
    """How steep the board's edges are: the 95th percentile of the Sobel gradient magnitude in
    the board's box, divided by the black-white contrast there (1/px; a sharp edge ~ 0.5)."""
    x0, y0 = np.floor(corners.min(axis=0)).astype(int)
    x1, y1 = np.ceil(corners.max(axis=0)).astype(int)
    g = gray[max(0, y0) : max(y0 + 2, y1), max(0, x0) : max(x0 + 2, x1)].astype(np.float32)
    if g.size < 16:
        return 0.0
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=1 / 8.0)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=1 / 8.0)
    mag = np.sqrt(gx * gx + gy * gy)
    lo, hi = np.percentile(g, [5, 95])
    return float(np.percentile(mag, 95) / max(1.0, hi - lo))


def motion_px(a: np.ndarray | None, b: np.ndarray | None) -> float:
    """Mean displacement of the same corners between two frames (inf if not comparable)."""
    if a is None or b is None or len(a) != len(b):
        return math.inf
    a, b = np.asarray(a), np.asarray(b)
    # a symmetric board may be reported in reverse order by one of the two detections
    return float(min(np.mean(np.linalg.norm(a - b, axis=1)), np.mean(np.linalg.norm(a - b[::-1], axis=1))))


@dataclass(frozen=True)
class QualityLimits:
    min_edge_sharpness: float = (
        0.2  # below: blurred (measured: sharp real boards 0.25-0.44, Gaussian sigma 2 blur 0.18)
    )
    max_motion_px: float = 2.0  # corner motion between the last two frames
    duplicate_distance: float = DUPLICATE_DISTANCE


def corner_heatmap(corner_sets, image_size, bins: tuple[int, int] = (32, 24)) -> np.ndarray:
    """How many corners fell in each cell of a bins[0] x bins[1] grid over the image (float32,
    rows = y). Shows where the image has not been covered yet."""
    w, h = image_size
    acc = np.zeros((bins[1], bins[0]), np.float32)
    for c in corner_sets:
        if c is None or len(c) == 0:
            continue
        c = np.asarray(c, np.float64).reshape(-1, 2)
        hist, _, _ = np.histogram2d(c[:, 1], c[:, 0], bins=(bins[1], bins[0]), range=((0, h), (0, w)))
        acc += hist.astype(np.float32)
    return acc
