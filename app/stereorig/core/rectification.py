"""Rectification: geometry from a calibration, fixed-point remap tables, the epipolar error."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core import lens
from stereorig.core.colour import to_gray
from stereorig.core.model import StereoCalibration


@dataclass(frozen=True)
class RectifyGeometry:
    """cv2.stereoRectify's result. P1/P2 are 3x4 projections of the rectified cameras, Q maps
    (x, y, disparity, 1) to homogeneous XYZ in mm (rectified left camera frame)."""

    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    roi_left: tuple[int, int, int, int]
    roi_right: tuple[int, int, int, int]
    alpha: float
    size: tuple[int, int]

    @property
    def focal_px(self) -> float:
        return float(self.P1[0, 0])

    @property
    def baseline_mm(self) -> float:
        return float(abs(self.P2[0, 3] / self.P2[0, 0]))

    @property
    def horizontal(self) -> bool:
        return abs(self.P2[0, 3]) >= abs(self.P2[1, 3])

    @property
    def valid_roi(self) -> tuple[int, int, int, int]:
        """Intersection of the two valid regions (x, y, w, h)."""
        ax, ay, aw, ah = self.roi_left
        bx, by, bw, bh = self.roi_right
        x0, y0 = max(ax, bx), max(ay, by)
        x1, y1 = min(ax + aw, bx + bw), min(ay + ah, by + bh)
        return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))


def rectification_of(calib: StereoCalibration) -> RectifyGeometry:
    """The calibration's own rectification, at its own alpha: computed once and carried with the
    calibration (the solve and the file reader hand theirs over with carry_rectification), so
    the rig, the live loop, the health check and the exports all rectify alike."""
    g = calib.__dict__.get("_rectification")
    if g is None:
        alpha = float((calib.options or {}).get("alpha", 0.0) or 0.0)
        g = stereo_rectify(calib, alpha if -1 <= alpha <= 1 else 0.0)
        object.__setattr__(calib, "_rectification", g)
    return g


def carry_rectification(calib: StereoCalibration, geom: RectifyGeometry) -> StereoCalibration:
    """Attach *geom* to *calib* as its own rectification (see rectification_of); returns calib."""
    object.__setattr__(calib, "_rectification", geom)
    return calib


def stereo_rectify(calib: StereoCalibration, alpha: float = 0.0) -> RectifyGeometry:
    """alpha = 0 crops to valid pixels only, 1 keeps every source pixel (black borders), -1 is
    OpenCV's default scaling. A fisheye rig is rectified by cv2.fisheye.stereoRectify: alpha 0
    keeps the lenses' resolution at the centre, 1 shows the whole view (-1 as 0)."""
    size = tuple(int(v) for v in calib.image_size)
    if calib.fisheye:
        return _fisheye_rectify(calib, alpha, size)
    R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
        calib.left.K,
        calib.left.D,
        calib.right.K,
        calib.right.D,
        size,
        np.asarray(calib.R, float),
        np.asarray(calib.T, float).reshape(3, 1),
        flags=cv2.CALIB_ZERO_DISPARITY,
        alpha=float(alpha),
    )
    return RectifyGeometry(R1, R2, P1, P2, Q, tuple(roi1), tuple(roi2), float(alpha), size)


def _fisheye_rectify(calib: StereoCalibration, alpha: float, size) -> RectifyGeometry:
    """cv2.fisheye.stereoRectify, scaled so that alpha 0 keeps the centre of the view at the
    lenses' own resolution (the rectified focal length is theirs) and alpha 1 shows the whole
    view (OpenCV's balance 1); in between, the focal length in proportion. OpenCV's balance 0
    alone makes the centre 15 % coarser on a 130° lens, and depth resolution with it."""
    alpha = float(min(1.0, max(0.0, alpha)))

    def rectify(balance, fov_scale=1.0):
        return cv2.fisheye.stereoRectify(
            calib.left.K,
            np.asarray(calib.left.D, float).reshape(4, 1),
            calib.right.K,
            np.asarray(calib.right.D, float).reshape(4, 1),
            size,
            np.asarray(calib.R, float),
            np.asarray(calib.T, float).reshape(3, 1),
            cv2.CALIB_ZERO_DISPARITY,
            newImageSize=size,
            balance=balance,
            fov_scale=fov_scale,
        )

    native = float(np.mean([calib.left.fx, calib.left.fy, calib.right.fx, calib.right.fy]))
    whole = float(rectify(1.0)[2][0, 0]) if alpha > 0 else native
    target = (1 - alpha) * native + alpha * whole
    f_b = float(rectify(alpha)[2][0, 0])
    R1, R2, P1, P2, Q = rectify(alpha, f_b / target)
    rois = [_inside_rectangle(cam, R, P, size) for cam, R, P in ((calib.left, R1, P1), (calib.right, R2, P2))]
    return RectifyGeometry(R1, R2, P1, P2, Q, rois[0], rois[1], alpha, size)


def _inside_rectangle(cam, R, P, size, step: int = 4) -> tuple[int, int, int, int]:
    """The valid rectangle (x, y, w, h) of a rectified view: where its pixels sample a raw pixel
    inside the image, found on a grid of every *step*-th pixel (a full-size map costs 10-30 ms)
    and shrunk by one grid step on every side that is not the image's edge, so that it stays
    inside."""
    w, h = size
    sw, sh = -(-w // step), -(-h // step)
    Ps = np.asarray(P, float).copy()
    Ps[:2] /= step
    mx, my = lens.rectify_map(cam, R, Ps, (sw, sh))
    inside = (mx >= 0) & (mx <= w - 1) & (my >= 0) & (my <= h - 1)
    x, y, rw, rh = valid_rectangle(inside)
    if rw <= 2 or rh <= 2:
        return (0, 0, 0, 0)
    x0 = 0 if x == 0 else (x + 1) * step
    y0 = 0 if y == 0 else (y + 1) * step
    x1 = w if x + rw == sw else min(w, (x + rw - 1) * step)
    y1 = h if y + rh == sh else min(h, (y + rh - 1) * step)
    return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))


def valid_rectangle(mask: np.ndarray) -> tuple[int, int, int, int]:
    """An axis-aligned rectangle (x, y, w, h) of valid pixels in *mask*: its bounding box, shrunk
    one line at a time on the side with the largest invalid share (the ROI cv2.stereoRectify
    gives for pinhole rigs; cv2.fisheye.stereoRectify gives none)."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return (0, 0, 0, 0)
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
    bad = ~mask
    while x1 > x0 and y1 > y0:
        edges = {
            "top": bad[y0, x0:x1].mean(),
            "bottom": bad[y1 - 1, x0:x1].mean(),
            "left": bad[y0:y1, x0].mean(),
            "right": bad[y0:y1, x1 - 1].mean(),
        }
        side = max(edges, key=edges.get)
        if edges[side] == 0:
            break
        if side == "top":
            y0 += 1
        elif side == "bottom":
            y1 -= 1
        elif side == "left":
            x0 += 1
        else:
            x1 -= 1
    return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))


class RectifyMaps:
    """Fixed-point remap tables (CV_16SC2 + CV_16UC1) for both cameras: fast to apply."""

    def __init__(self, calib: StereoCalibration, geometry: RectifyGeometry):
        self.calib = calib
        self.geometry = geometry
        size = geometry.size
        self.left = lens.rectify_map(calib.left, geometry.R1, geometry.P1, size, cv2.CV_16SC2)
        self.right = lens.rectify_map(calib.right, geometry.R2, geometry.P2, size, cv2.CV_16SC2)

    @classmethod
    def from_calibration(cls, calib: StereoCalibration, alpha: float | None = None) -> RectifyMaps:
        """Maps of the calibration's own rectification (rectification_of), or at *alpha*."""
        return cls(calib, rectification_of(calib) if alpha is None else stereo_rectify(calib, alpha))

    def float_maps(self):
        """Float (CV_32FC1) maps for both cameras, made on first use (for precise resampling)."""
        maps = getattr(self, "_float", None)
        if maps is None:
            c, g, size = self.calib, self.geometry, self.geometry.size
            maps = self._float = (
                lens.rectify_map(c.left, g.R1, g.P1, size, cv2.CV_32FC1),
                lens.rectify_map(c.right, g.R2, g.P2, size, cv2.CV_32FC1),
            )
        return maps

    def resample_window(
        self, left, right, x0: int, y0: int, x1: int, y1: int, interpolation=cv2.INTER_LANCZOS4
    ):
        """A window [x0, x1) x [y0, y1) of both rectified views, in grey float32, resampled from
        the raw images with an 8x8 Lanczos kernel. For sub-pixel measurement: bilinear
        resampling's phase error biases a box's disparity (measured on the webcam-grade synthetic
        rig, 1-4 m: median error 0.084 % with bilinear, 0.040 % with Lanczos). A coarse check
        may ask for INTER_LINEAR (a quarter of the cost)."""
        (lx, ly), (rx, ry) = self.float_maps()
        win = (slice(y0, y1), slice(x0, x1))
        out = []
        for img, mx, my in ((left, lx, ly), (right, rx, ry)):
            mx, my = mx[win], my[win]
            # only the raw pixels the window reads (plus the kernel's reach) are made grey
            h, w = img.shape[:2]
            ax = int(max(0, np.floor(mx.min()) - 4))
            ay = int(max(0, np.floor(my.min()) - 4))
            bx = int(min(w, np.ceil(mx.max()) + 5))
            by = int(min(h, np.ceil(my.max()) + 5))
            part = img[ay:by, ax:bx] if bx > ax and by > ay else img
            if part is img:
                ax = ay = 0
            g = cv2.cvtColor(part, cv2.COLOR_BGR2GRAY) if part.ndim == 3 else part
            out.append(cv2.remap(g, mx - ax, my - ay, interpolation).astype(np.float32))
        return out[0], out[1]

    def rectify_live(self, left: np.ndarray, right: np.ndarray):
        """The live loop's rectification: the left view in colour (BGR) and grey, the right one
        in grey only, (rect_left, rect_left_grey, rect_right_grey). It resamples with the float
        maps, the colour view as BGRA: this OpenCV's SIMD paths make that 25 % faster than the
        fixed-point maps on 3 channels (CPU per 640x360 pair 2.7 vs 3.6 ms, 1280x720 10.6 vs
        13.0 ms) and the result is nearer the exact bilinear interpolation (largest difference
        0.5 grey levels against 1.3); it differs from ``rectify`` by at most 2 grey levels
        (mean 0.09, measured on the synthetic rig)."""
        return _remap_live(left, right, *self.float_maps())

    def reduced_float_maps(self, size: tuple[int, int]):
        """Float maps that make the rectified views at *size* (smaller than the geometry's) from
        the raw images reduced to that size by INTER_AREA (raw and rectified views have the
        calibration's size): the live loop's rectification when it matches at a scale below 1.
        Made on first use; only the newest size is kept (each scale tried would keep ~15 MB x
        scale^2 at 1280x720)."""
        cached = getattr(self, "_reduced", None)
        if cached is not None and cached[0] == tuple(size):
            return cached[1]
        (W, H), (w, h) = self.geometry.size, size
        sx, sy = np.float32(w / W), np.float32(h / H)
        made = []
        for mx, my in self.float_maps():
            # INTER_LINEAR downsizing samples the full map at each reduced pixel's centre
            # ((u + 0.5) W / w - 0.5); the raw coordinates then move to the reduced raw image
            ax = cv2.resize(mx, (w, h), interpolation=cv2.INTER_LINEAR)
            ay = cv2.resize(my, (w, h), interpolation=cv2.INTER_LINEAR)
            made.append(((ax + 0.5) * sx - 0.5, (ay + 0.5) * sy - 0.5))
        self._reduced = (tuple(size), made)  # one assignment: a thread reads the old maps or the new
        return made

    def rectify_live_reduced(self, left: np.ndarray, right: np.ndarray, size: tuple[int, int]):
        """``rectify_live`` at *size* (w, h), smaller than the geometry's: the raw images are
        reduced by INTER_AREA first, then remapped at the small size, (left BGR, left grey,
        right grey). At 1280x720 -> 640x360 this takes ~1.5 ms of CPU where rectifying at full
        size and then reducing took ~13 ms."""
        small_l = cv2.resize(left, tuple(size), interpolation=cv2.INTER_AREA)
        small_r = cv2.resize(to_gray(right), tuple(size), interpolation=cv2.INTER_AREA)
        return _remap_live(small_l, small_r, *self.reduced_float_maps(size))

    def rectify(self, left: np.ndarray, right: np.ndarray, out=None):
        ol = or_ = None
        if out is not None:
            ol, or_ = out
        rl = cv2.remap(left, self.left[0], self.left[1], cv2.INTER_LINEAR, dst=ol)
        rr = cv2.remap(right, self.right[0], self.right[1], cv2.INTER_LINEAR, dst=or_)
        return rl, rr


def _remap_live(left, right, left_maps, right_maps):
    """(left BGR, left grey, right grey) resampled with float maps; a colour left view as BGRA
    (see RectifyMaps.rectify_live), the right one in grey only."""
    (lx, ly), (rx, ry) = left_maps, right_maps
    if left.ndim == 3 and left.shape[2] == 3:
        quad = cv2.remap(cv2.cvtColor(left, cv2.COLOR_BGR2BGRA), lx, ly, cv2.INTER_LINEAR)
        rl, gl = cv2.cvtColor(quad, cv2.COLOR_BGRA2BGR), cv2.cvtColor(quad, cv2.COLOR_BGRA2GRAY)
    else:
        rl = cv2.remap(left, lx, ly, cv2.INTER_LINEAR)
        gl = to_gray(rl)
    return rl, gl, cv2.remap(to_gray(right), rx, ry, cv2.INTER_LINEAR)


def rectify_points(calib: StereoCalibration, geom: RectifyGeometry, pts: np.ndarray, side: str) -> np.ndarray:
    cam, R, P = (calib.left, geom.R1, geom.P1) if side == "left" else (calib.right, geom.R2, geom.P2)
    return lens.normalize(cam, pts, R=R, P=P)


def epipolar_errors(calib: StereoCalibration, geom: RectifyGeometry, pairs) -> list[np.ndarray]:
    """For each (left_pts, right_pts) of corresponding points: their vertical mismatch in pixels
    after rectification (for a vertical rig: the horizontal mismatch)."""
    out = []
    axis = 1 if geom.horizontal else 0
    for lp, rp in pairs:
        a = rectify_points(calib, geom, lp, "left")
        b = rectify_points(calib, geom, rp, "right")
        out.append(a[:, axis] - b[:, axis])
    return out


def draw_lines(image: np.ndarray, spacing: int = 32, colour=(0, 255, 0)) -> np.ndarray:
    """Horizontal guide lines every *spacing* pixels (to check rectification by eye)."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    for y in range(spacing // 2, out.shape[0], spacing):
        cv2.line(out, (0, y), (out.shape[1] - 1, y), colour, 1)
    return out


def rectification_check(calib, geom, left: np.ndarray, right: np.ndarray, spacing: int = 24) -> np.ndarray:
    """The pair rectified side by side with guide lines and each valid region in magenta: what
    the Calibrate step and the report show to check the rectification by eye."""
    rl, rr = RectifyMaps(calib, geom).rectify(left, right)
    x, y, w, h = geom.valid_roi
    both = []
    for im in (rl, rr):
        im = draw_lines(im, spacing)
        cv2.rectangle(im, (x, y), (x + w - 1, y + h - 1), (255, 0, 255), 1)
        both.append(im)
    return np.hstack(both)
