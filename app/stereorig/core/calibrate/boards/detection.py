"""Corner detection: :func:`detect` finds a board's inner corners with sub-pixel accuracy
(``refine_corners``, then the corner model of ``cornerfit``) and rejects boards cut by the
image edge or found inside a larger grid; :func:`orient_pair` matches a pair's corner order.

Image corners are pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.boards.charuco import MIN_CHARUCO_CORNERS, detect_charuco
from stereorig.core.calibrate.boards.spec import BoardSpec
from stereorig.core.calibrate.cornerfit import fit_corner_model
from stereorig.core.colour import to_gray


@dataclass(frozen=True)
class Detection:
    """Corners found in one image: ``corners`` (N, 2) float32 pixels and ``ids`` (N,) indices
    into ``BoardSpec.object_points()``; ``found`` False with a ``reason`` otherwise."""

    found: bool
    corners: np.ndarray | None = None
    ids: np.ndarray | None = None
    reason: str = ""

    def __len__(self) -> int:
        return 0 if self.corners is None else len(self.corners)


def _touches_border(corners: np.ndarray, shape, cols: int) -> bool:
    """A board cut by the image edge can be found shifted by a whole square (the edge looks like
    a row of corners): require the outer corners to lie at least half a square inside."""
    h, w = shape[:2]
    grid = corners.reshape(-1, cols, 2)
    spacing = float(np.median(np.linalg.norm(np.diff(grid, axis=1), axis=2))) if cols > 1 else 10.0
    m = max(3.0, 0.5 * spacing)
    x, y = corners[:, 0], corners[:, 1]
    return bool(x.min() < m or y.min() < m or x.max() > w - 1 - m or y.max() > h - 1 - m)


def _saddle_scores(gray: np.ndarray, corners: np.ndarray, pattern) -> np.ndarray:
    """How much each corner looks like an inner chessboard corner: the four diagonal neighbours
    (at 0.3 square) alternate dark and light. About 1 for a real corner, about 0.5 where a black
    square meets the white margin (a board half out of view is found shifted by one square)."""
    cols, rows = pattern
    g = corners.reshape(rows, cols, 2).astype(np.float32)
    du = np.gradient(g, axis=1)  # one square along a row
    dv = np.gradient(g, axis=0)  # one square down a column
    offs = [(0.3, 0.3), (0.3, -0.3), (-0.3, -0.3), (-0.3, 0.3)]
    pts = np.stack([g + a * du + b * dv for a, b in offs], 0).reshape(4, -1, 2)
    f = gray.astype(np.float32)
    vals = cv2.remap(
        f,
        pts[..., 0].reshape(4, -1),
        pts[..., 1].reshape(4, -1),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    q1, q2, q3, q4 = vals
    contrast = np.maximum(vals.max(0) - vals.min(0), 1.0)
    return np.abs((q1 + q3) - (q2 + q4)) / (2 * contrast)


GRID_CONTINUES_SCORE = 0.75  # saddle score beyond a side that means more corners lie there


def _grid_continues(gray: np.ndarray, corners: np.ndarray, pattern) -> str:
    """The side ("top", "bottom", "left", "right") beyond which the grid of corners goes on,
    or "": findChessboardCorners finds an 8x6 grid inside a 9x6 board, and the calibration from
    such pairs is quietly wrong (12 of OpenCV's 13 pairs used, epipolar error up to 3 px). One
    square beyond the outer corners lies the board's margin, where the saddle score is about
    0.5 (0.49–0.61 over the real sets and the synthetic rigs, measured); on a board with more
    corners, another corner, 0.83–1.0 (the real sets given one column too few; one of 13 pairs of
    the 752x480 rig read 0.64)."""
    cols, rows = pattern
    if cols < 2 or rows < 2:
        return ""
    g = corners.reshape(rows, cols, 2).astype(np.float64)
    e = np.zeros((rows + 2, cols + 2, 2))
    e[1:-1, 1:-1] = g
    e[1:-1, 0], e[1:-1, -1] = 2 * g[:, 0] - g[:, 1], 2 * g[:, -1] - g[:, -2]
    e[0], e[-1] = 2 * e[1] - e[2], 2 * e[-2] - e[-3]
    sc = _saddle_scores(gray, e.reshape(-1, 2).astype(np.float32), (cols + 2, rows + 2))
    sc = sc.reshape(rows + 2, cols + 2)
    h, w = gray.shape[:2]
    m = 0.5 * float(np.median(np.linalg.norm(np.diff(g, axis=1), axis=2)))
    inside = (e[..., 0] >= m) & (e[..., 1] >= m) & (e[..., 0] <= w - 1 - m) & (e[..., 1] <= h - 1 - m)
    sides = (("top", 0, slice(1, -1)), ("bottom", -1, slice(1, -1)))
    sides += (("left", slice(1, -1), 0), ("right", slice(1, -1), -1))
    for name, a, b in sides:
        v, ok = sc[a, b], inside[a, b]
        if ok.sum() >= 3 and float(np.median(v[ok])) > GRID_CONTINUES_SCORE:
            return f"{name} side"
    return ""


def _local_spacing(corners: np.ndarray, cols: int) -> np.ndarray:
    """Per corner: the distance to its nearest neighbour along the board's rows and columns (px)."""
    g = corners.reshape(-1, cols, 2).astype(np.float64)
    rows = g.shape[0]
    sp = np.full(g.shape[:2], np.inf)
    for dy, dx in ((0, 1), (1, 0)):
        if rows - dy <= 0 or cols - dx <= 0:
            continue
        d = np.linalg.norm(g[dy:, dx:] - g[: rows - dy, : cols - dx], axis=2)
        sp[dy:, dx:] = np.minimum(sp[dy:, dx:], d)
        sp[: rows - dy, : cols - dx] = np.minimum(sp[: rows - dy, : cols - dx], d)
    sp[~np.isfinite(sp)] = 20.0
    return sp.ravel()


_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
SUBPIX_BLUR_SIGMA = 1.0
SUBPIX_BLUR_MIN_SPACING = 10.0  # px; squares smaller than this are refined on the raw image
SUBPIX_WINDOW_FRACTION = 0.45  # of the distance to the nearest corner
SUBPIX_MAX_HALF_WINDOW = 7  # 15x15: larger windows see the lens's curvature on real images


def refine_corners(gray: np.ndarray, corners: np.ndarray, cols: int) -> np.ndarray:
    """Sub-pixel corners by cv2.cornerSubPix, each with a window of 0.45 x its distance to the
    nearest corner (so that it never reaches a neighbour; at most 15x15), on the image smoothed
    by a Gaussian of σ 1 px where the squares are 10 px or larger: the smoothing keeps the
    gradients of aliased, noisy and compressed edges from pulling the solution, but on smaller
    squares it merges neighbouring corners. Against an 11x11 window on the raw image (measured,
    seed 0): RMS error against the true corners 0.046 → 0.029 px on the webcam-grade rig and
    0.065 → 0.039 px on the 130° fisheye rig (squares down to 6 px); stereo RMS on the real sets
    0.215 → 0.194 px (OpenCV's 13 pairs) and 0.082 → 0.069 px (752x480 rig).

    Those corners are then the start of a model of each corner fitted to the raw pixels
    (cornerfit.fit_corner_model): 0.026 → 0.011 px on the webcam-grade rig, stereo RMS 0.194 →
    0.172 px and 0.069 → 0.027 px on the real sets."""
    c = np.ascontiguousarray(corners, np.float32).reshape(-1, 2)
    spacing = _local_spacing(c, cols)
    wins = np.clip(np.floor(SUBPIX_WINDOW_FRACTION * spacing), 2, SUBPIX_MAX_HALF_WINDOW).astype(int)
    blurred = None
    out = c.copy()
    for smooth in (True, False):
        sel = spacing >= SUBPIX_BLUR_MIN_SPACING if smooth else spacing < SUBPIX_BLUR_MIN_SPACING
        if not sel.any():
            continue
        if smooth:
            blurred = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), SUBPIX_BLUR_SIGMA)
        img = blurred if smooth else gray
        for w in np.unique(wins[sel]):
            m = sel & (wins == w)
            sub = np.ascontiguousarray(c[m]).reshape(-1, 1, 2)
            out[m] = cv2.cornerSubPix(img, sub, (int(w), int(w)), (-1, -1), _SUBPIX).reshape(-1, 2)
    out = fit_corner_model(gray, out, cols).astype(np.float32)
    return out.reshape(-1, 1, 2)


def detect(image: np.ndarray, spec: BoardSpec, fast: bool = False) -> Detection:
    """Find the board's inner corners with sub-pixel accuracy.

    ``fast`` is for live feedback: it searches a copy downscaled to at most 480 px wide with
    OpenCV's fast check (returns quickly when no board is in view) and refines only lightly.
    """
    gray = to_gray(image)
    if spec.kind == "charuco":
        return _detect_charuco(gray, spec, fast)
    pattern = spec.inner_corners
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    if fast:
        scale = min(1.0, 480.0 / gray.shape[1])
        small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        ok, corners = cv2.findChessboardCorners(small, pattern, flags | cv2.CALIB_CB_FAST_CHECK)
        if not ok:
            return Detection(False, reason="board not in view")
        corners = (corners.reshape(-1, 2) + 0.5) / scale - 0.5
        corners = corners.astype(np.float32).reshape(-1, 1, 2)
        cv2.cornerSubPix(gray, corners, (3, 3), (-1, -1), (cv2.TERM_CRITERIA_MAX_ITER, 5, 0.01))
    else:
        ok, corners = cv2.findChessboardCorners(gray, pattern, flags)
        if ok:
            corners = refine_corners(gray, corners, pattern[0])
        else:
            ok, corners = cv2.findChessboardCornersSB(
                gray, pattern, cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_ACCURACY
            )
            if not ok:
                return Detection(False, reason="board not found")
    c = corners.reshape(-1, 2).astype(np.float32)
    if _touches_border(c, gray.shape, pattern[0]):
        return Detection(False, reason="board touches the image edge")
    if _saddle_scores(gray, c, pattern).min() < 0.5:
        return Detection(False, reason="board partly out of view (a corner is not a chessboard corner)")
    side = _grid_continues(gray, c, pattern)
    if side:
        cols, rows = pattern
        return Detection(
            False,
            reason=f"the board has more inner corners than {cols}x{rows}: another row of them lies "
            f"beyond the {side} of the corners found (check the board spec: count the inner "
            "corners, where four squares meet, along each side)",
        )
    return Detection(True, c, np.arange(len(c), dtype=np.int32))


def _detect_charuco(gray: np.ndarray, spec: BoardSpec, fast: bool) -> Detection:
    c, ids = detect_charuco(gray, spec, fast)
    if ids is None:
        return Detection(False, reason=f"board not found (fewer than {MIN_CHARUCO_CORNERS} ChArUco corners)")
    return Detection(True, c, ids)


def orient_pair(spec: BoardSpec, left: Detection, right: Detection) -> Detection:
    """A symmetric checkerboard can be reported rotated by 180 degrees in one view; return the
    right detection flipped to match the left one's order when that happened."""
    if spec.kind != "checkerboard" or not (left.found and right.found):
        return right
    vl = left.corners[-1] - left.corners[0]
    vr = right.corners[-1] - right.corners[0]
    if float(np.dot(vl, vr)) < 0:
        return Detection(True, right.corners[::-1].copy(), right.ids, right.reason)
    return right
