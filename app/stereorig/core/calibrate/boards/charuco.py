"""ChArUco detection: OpenCV's CharucoDetector, asked to look again for the markers its first
pass missed (``tryRefineMarkers``), then each chessboard corner refined by the corner model of
``cornerfit`` on the pixels near its two edges, clear of the markers — OpenCV's own corners are
0.14-0.17 px off on the synthetic rigs.

Image corners are pixels; ``ids`` index ``BoardSpec.object_points()``.
"""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core.calibrate.boards.spec import BoardSpec
from stereorig.core.calibrate.cornerfit import fit_corners

MIN_CHARUCO_CORNERS = 6
# the live view's detection runs at full size up to this width (markers of 3 px modules are lost
# when a 640 px frame is shrunk to 480); wider frames are shrunk to it
FAST_MAX_WIDTH = 800
MARKER_MARGIN_PX = 1.75  # kept between the refinement's pixels and a marker's edge
FIT_MAX_SHIFT_PX = 1.5
# a corner further than this (squares) from where its neighbours' homography puts it is dropped:
# true corners lie within 0.020 (webcam-grade rig), 0.009 (ideal) and 0.099 (130° fisheye); the
# one wrong corner that the fit kept on those rigs (24 pairs each, seed 0), 0.198
MAX_MISFIT_SQUARES = 0.15

_detectors: dict = {}


def charuco_detector(spec: BoardSpec):
    """One CharucoDetector per board (building it decodes the dictionary)."""
    key = spec.to_spec()
    det = _detectors.get(key)
    if det is None:
        cp = cv2.aruco.CharucoParameters()
        # refineDetectedMarkers with the board's layout: on the webcam-grade synthetic rig it
        # finds 37.7 of the 40 corners per view where the first pass alone finds 9.5 (24 views)
        cp.tryRefineMarkers = True
        det = cv2.aruco.CharucoDetector(spec.charuco_board(), cp, cv2.aruco.DetectorParameters())
        if len(_detectors) > 8:
            _detectors.clear()
        _detectors[key] = det
    return det


def grid_of(spec: BoardSpec, ids: np.ndarray) -> np.ndarray:
    """(col, row) of each ChArUco corner id on the board's grid of inner corners."""
    per_row = spec.cols - 1
    ids = np.asarray(ids, int).reshape(-1)
    return np.stack([ids % per_row, ids // per_row], 1)


def corner_directions(spec: BoardSpec, corners: np.ndarray, ids: np.ndarray):
    """Per corner, the image vector to the next corner along the board's row and column: the
    central (or one-sided) difference of its found neighbours, else the local derivative of the
    homography fitted to all corners found."""
    c = np.asarray(corners, np.float64).reshape(-1, 2)
    g = grid_of(spec, ids)
    index = {(int(x), int(y)): k for k, (x, y) in enumerate(g)}
    h = None
    out = []
    for axis in (0, 1):
        d = np.full_like(c, np.nan)
        step = np.array([1, 0]) if axis == 0 else np.array([0, 1])
        for k, p in enumerate(g):
            a = index.get(tuple(p + step))
            b = index.get(tuple(p - step))
            if a is not None and b is not None:
                d[k] = (c[a] - c[b]) / 2
            elif a is not None:
                d[k] = c[a] - c[k]
            elif b is not None:
                d[k] = c[k] - c[b]
        missing = ~np.isfinite(d[:, 0])
        if missing.any():
            if h is None:
                h = _homography(g, c)
            d[missing] = _homography_step(h, g[missing], step)
        out.append(d)
    return out[0], out[1]


def _homography(g: np.ndarray, c: np.ndarray):
    if len(g) >= 4:
        h, _ = cv2.findHomography(g.astype(np.float64), c, 0)
        if h is not None:
            return h
    return None


def _homography_step(h, g: np.ndarray, step: np.ndarray) -> np.ndarray:
    if h is None:
        return np.tile(step * 10.0, (len(g), 1))
    p0 = cv2.perspectiveTransform(g.reshape(-1, 1, 2).astype(np.float64), h).reshape(-1, 2)
    p1 = cv2.perspectiveTransform((g + step).reshape(-1, 1, 2).astype(np.float64), h).reshape(-1, 2)
    return p1 - p0


def marker_gap(spec: BoardSpec, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per corner, in squares: how far from the two grid lines through it the refinement may
    look — the markers of the two white squares that meet there start (square - marker) / 2
    from both, less MARKER_MARGIN_PX for the blur of their edges."""
    gap = (spec.square_mm - spec.marker_mm) / 2 / spec.square_mm
    square_px = np.minimum(np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1))
    return np.maximum(gap - MARKER_MARGIN_PX / np.maximum(square_px, 1e-6), 0.02)


def refine_charuco(gray: np.ndarray, corners: np.ndarray, ids: np.ndarray, spec: BoardSpec):
    """ChArUco corners to a checkerboard's accuracy: the corner model of cornerfit fitted to the
    pixels of a checkerboard's disk that lie near the two edges crossing at the corner (a cross
    that keeps clear of the markers), started from OpenCV's corners, which may be 1 px off (the
    fit may move them by FIT_MAX_SHIFT_PX). Returns (corners, ids) of the corners whose fit held;
    the others are dropped (a marker found a few pixels off puts its four corners 3-6 px wrong,
    where no corner model fits; seen on the ideal synthetic rig).

    Measured against the true corners (24 pairs, both views, seed 0; per axis RMS / max):
    webcam-grade rig 0.167 / 0.99 px → 0.012 / 0.075 px (the checkerboard's, 0.011); 130°
    fisheye rig 0.142 / 1.31 → 0.020 / 0.24 px. Alternatives measured on the webcam-grade rig: a
    disk inside the markers' clearance, 0.021 px; cv2.cornerSubPix with windows inside it, 0.068
    px (its window drifts on blurred edges); the cross with a margin of 1.0 / 1.5 / 2.0 / 2.5
    px, 0.028 / 0.015 / 0.012 / 0.015 px (fisheye: 0.028 / 0.020 / 0.022 / 0.031)."""
    c = np.ascontiguousarray(corners, np.float32).reshape(-1, 2)
    ids = np.asarray(ids, np.int32).reshape(-1)
    if len(c) == 0:
        return c, ids
    u, v = corner_directions(spec, c, ids)
    fitted, ok = fit_corners(
        gray, c, directions=(u, v), max_shift=FIT_MAX_SHIFT_PX, cross=marker_gap(spec, u, v)
    )
    return fitted[ok].astype(np.float32), ids[ok]


def detect_charuco(gray: np.ndarray, spec: BoardSpec, fast: bool = False):
    """The ChArUco corners found in *gray*: (corners (N, 2) float32, ids (N,) int32), or
    (None, None) when fewer than MIN_CHARUCO_CORNERS were found. Refined corners that do not
    fit their neighbours (local_misfit) are dropped. ``fast`` (the live view) skips the
    refinement and shrinks frames wider than FAST_MAX_WIDTH."""
    scale = min(1.0, FAST_MAX_WIDTH / gray.shape[1]) if fast else 1.0
    img = gray if scale == 1.0 else cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    corners, ids, _, _ = charuco_detector(spec).detectBoard(img)
    if ids is None or len(ids) < MIN_CHARUCO_CORNERS:
        return None, None
    c = corners.reshape(-1, 2).astype(np.float32)
    ids = ids.reshape(-1).astype(np.int32)
    if scale != 1.0:
        c = ((c + 0.5) / scale - 0.5).astype(np.float32)
    if not fast:
        c, ids = refine_charuco(gray, c, ids, spec)
        keep = ~(local_misfit(spec, c, ids) > MAX_MISFIT_SQUARES)
        c, ids = c[keep], ids[keep]
        if len(ids) < MIN_CHARUCO_CORNERS:
            return None, None
    return c, ids


def local_misfit(spec: BoardSpec, corners: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Per corner, how far (in squares) it lies from where the homography of its neighbours
    (the found corners up to two squares away, robustly fitted) puts it; nan with fewer than
    five neighbours."""
    c = np.asarray(corners, np.float64).reshape(-1, 2)
    g = grid_of(spec, ids).astype(np.float64)
    out = np.full(len(c), np.nan)
    for k in range(len(c)):
        d = np.abs(g - g[k]).max(axis=1)
        near = (d > 0) & (d <= 2)
        if near.sum() < 5:
            continue
        h, _ = cv2.findHomography(g[near], c[near], cv2.LMEDS)
        if h is None:
            continue
        p = cv2.perspectiveTransform(g[k].reshape(1, 1, 2), h).reshape(2)
        hi = np.linalg.inv(h)
        q = cv2.perspectiveTransform(c[k].reshape(1, 1, 2), hi).reshape(2)  # in squares
        out[k] = float(np.linalg.norm(q - g[k])) if np.all(np.isfinite(p)) else np.nan
    return out
