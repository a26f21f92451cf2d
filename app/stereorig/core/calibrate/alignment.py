"""Alignment gauges for lining the cameras up (the thesis' Appendix A): vertical offset, roll
and relative scale from feature matches between the two views, sharpness from Sobel gradient
energy, a brightness comparison, and an edge view that shows where texture is missing."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core.calibrate.health import HealthMonitor, tukey_plane_fit
from stereorig.core.calibrate.quality import sharpness
from stereorig.core.colour import to_gray
from stereorig.core.rectification import RectifyMaps, draw_lines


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
    matches: int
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

    @property
    def aligned(self) -> bool:
        return self.ok_vertical and self.ok_roll and self.ok_scale

    @property
    def valid(self) -> bool:
        return self.matches >= 12


_orb = None


def _detector():
    global _orb
    if _orb is None:
        _orb = cv2.ORB_create(nfeatures=1500, fastThreshold=10)
    return _orb


def analyse(
    left: np.ndarray,
    right: np.ndarray,
    tol: AlignTolerance | None = None,
    max_width: int = 640,
    lens_offset_px: float = 0.0,
) -> AlignmentReport:
    """Compare the two raw views. Feature matches (ORB, cross-checked) and a robust fit of their
    vertical mismatch give roll, vertical scale and the vertical offset at the image centre.
    *lens_offset_px* is the offset the two lenses make by themselves (their principal points'
    row difference, from a calibration): the reported offset is the rest, what the mount can fix."""
    tol = tol or AlignTolerance()
    gl, gr = to_gray(left), to_gray(right)
    s = min(1.0, max_width / gl.shape[1])
    if s < 1.0:
        gl = cv2.resize(gl, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        gr = cv2.resize(gr, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    sh_l, sh_r = sharpness(gl), sharpness(gr)
    b_l, b_r = float(gl.mean()), float(gr.mean())
    orb = _detector()
    kl, dl = orb.detectAndCompute(gl, None)
    kr, dr = orb.detectAndCompute(gr, None)
    n, dy, roll, scale = 0, float("nan"), float("nan"), float("nan")
    if dl is not None and dr is not None and len(kl) >= 8 and len(kr) >= 8:
        bf = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
        m = bf.match(dl, dr)
        if len(m) >= 8:
            pl = np.float32([kl[x.queryIdx].pt for x in m])
            pr = np.float32([kr[x.trainIdx].pt for x in m])
            # a stereo pair: corresponding points lie right of each other, never far vertically
            keep = (pl[:, 0] - pr[:, 0] > -2) & (np.abs(pl[:, 1] - pr[:, 1]) < 0.15 * gl.shape[0])
            pl, pr = pl[keep], pr[keep]
            if len(pl) >= 8:
                h, w = gl.shape
                fit = _fit_vertical(pl, pr, w / 2, h / 2)
                if fit is not None:
                    n, t, sin_t, c = fit
                    roll = -math.degrees(math.asin(float(np.clip(sin_t, -1, 1))))
                    scale = (1 + c) / math.cos(math.radians(roll))
                    dy = t / s - lens_offset_px
    return judge(n, dy, roll, scale, sh_l, sh_r, b_l, b_r, tol, lens_offset_px)


def judge(n, dy, roll, scale, sh_l, sh_r, b_l, b_r, tol=None, lens_offset_px: float = 0.0) -> AlignmentReport:
    """The report for measured values: which gauges are within tolerance and the advice."""
    tol = tol or AlignTolerance()
    ok_v = bool(abs(dy) <= tol.vertical_px) if math.isfinite(dy) else False
    ok_r = bool(abs(roll) <= tol.roll_deg) if math.isfinite(roll) else False
    ok_s = bool(abs(scale - 1) <= tol.scale) if math.isfinite(scale) else False
    soft, sharp_ = min(sh_l, sh_r), max(sh_l, sh_r)
    ok_f = soft >= tol.min_sharpness and soft >= tol.sharpness_ratio * sharp_
    ok_b = min(b_l, b_r) >= tol.brightness_ratio * max(b_l, b_r)
    advice = _advice(n, dy, roll, scale, ok_v, ok_r, ok_s, sh_l, sh_r, b_l, b_r, ok_f, ok_b, tol)
    notes = ()
    if lens_offset_px and n >= 12:  # not advice: nothing to do about it (it read red beside green)
        notes = (
            f"The vertical offset leaves out the {lens_offset_px:+.1f} px the lenses make by themselves "
            "(their principal points, from the calibration): no mount can remove that part.",
        )
    return AlignmentReport(
        n, dy, roll, scale, sh_l, sh_r, b_l, b_r, ok_v, ok_r, ok_s, ok_f, ok_b, advice, lens_offset_px, notes
    )


def _fit_vertical(pl, pr, cx, cy, iters: int = 10):
    """Robust fit of the vertical mismatch dy = y_r - y_l = t + sin(a) (x - cx) + c (y - cy).
    Only the vertical component is used: the horizontal one carries the disparity, which
    depends on depth. Returns (inliers, t, sin a, c) or None."""
    x = pl[:, 0].astype(np.float64) - cx
    y = pl[:, 1].astype(np.float64) - cy
    dy = (pr[:, 1] - pl[:, 1]).astype(np.float64)
    fit = tukey_plane_fit(x, y, dy, 3.0, 1.0, iters)
    if fit is None:
        return None
    (t, a, c), _, k = fit
    inl = int(np.sum(np.abs(dy - (t + a * x + c * y)) < k))
    return inl, t, a, c


def _advice(n, dy, roll, scale, ok_v, ok_r, ok_s, sh_l, sh_r, b_l, b_r, ok_f, ok_b, tol) -> tuple[str, ...]:
    out = []
    if n < 12:
        return ("Too few features match between the views: point the rig at a textured scene.",)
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
        if min(sh_l, sh_r) < tol.min_sharpness:
            which = "left" if sh_l < sh_r else "right"
            out.append(f"The {which} camera looks out of focus (or the scene lacks texture).")
        else:
            which = "left" if sh_l < sh_r else "right"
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


def anaglyph(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Red-cyan anaglyph (left in red, right in cyan), BGR."""
    gl, gr = to_gray(left), to_gray(right)
    return cv2.merge([gr, gr, gl])


def blend(left: np.ndarray, right: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    return cv2.addWeighted(left, alpha, right, 1 - alpha, 0)


# -- what the Align step shows ------------------------------------------------------------
ALIGN_MODES = ("Side by side", "Anaglyph (red-cyan)", "Blend", "Edges", "Rectified")
SINGLE_VIEW_MODES = ("Anaglyph (red-cyan)", "Blend")


@dataclass(frozen=True)
class AlignFrame:
    """The images the Align step draws for one frame (BGR); ``right`` is None in the modes that
    combine both views into one."""

    index: int
    mode: str
    left: np.ndarray
    right: np.ndarray | None
    titles: tuple[str, str]


def edge_rgb(mag: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The gradient magnitude in grey with the edge map in yellow."""
    out = cv2.cvtColor(mag, cv2.COLOR_GRAY2BGR)
    out[edges > 0] = (0, 220, 255)
    return out


class AlignDisplay:
    """Consumer for the live loop: turns a frame into what the Align step shows in the chosen
    mode (anaglyph, blend, edges, or the rectified pair with lines), off the GUI thread. The mode
    and the calibration are set from any thread; the rectify maps are built here when needed."""

    def __init__(self, mode: str = ALIGN_MODES[0]):
        self._lock = threading.Lock()
        self._mode = mode
        self._calib = self._geometry = self._maps = None

    def set_mode(self, mode: str):
        if mode not in ALIGN_MODES:
            raise ValueError(f"unknown Align view '{mode}'")
        with self._lock:
            self._mode = mode

    def set_calibration(self, calib, geometry):
        with self._lock:
            self._calib, self._geometry, self._maps = calib, geometry, None

    def _rectify_maps(self, size):
        with self._lock:
            calib, geom, maps = self._calib, self._geometry, self._maps
        if calib is None or tuple(geom.size) != tuple(size):
            return None
        if maps is None:
            maps = RectifyMaps(calib, geom)
            with self._lock:
                if self._calib is calib:
                    self._maps = maps
        return maps

    def __call__(self, frame) -> AlignFrame:
        with self._lock:
            mode = self._mode
        L, R = frame.left, frame.right
        titles = ("left", "right")
        if mode == "Rectified":
            maps = self._rectify_maps(L.shape[1::-1])
            if maps is not None:
                L, R = maps.rectify(L, R)
                L, R = draw_lines(L, 24), draw_lines(R, 24)
                titles = ("left, rectified", "right, rectified")
        elif mode == "Anaglyph (red-cyan)":
            L, R, titles = anaglyph(L, R), None, ("anaglyph: left red, right cyan", "")
        elif mode == "Blend":
            L, R, titles = blend(L, R), None, ("blend of left and right", "")
        elif mode == "Edges":
            ml, el, _ = edge_view(L)
            mr, er, _ = edge_view(R)
            L, R = edge_rgb(ml, el), edge_rgb(mr, er)
            titles = ("left: gradient (grey), edges (yellow)", "right")
        return AlignFrame(frame.index, mode, L, R, titles)


@dataclass(frozen=True)
class AlignResult:
    """The gauges' reading of one frame: the report and the share of low-texture area. For a
    replay of stills, the report's offset, roll and scale are the median over the ``stills``
    pairs seen so far (each pair counted once), not the one pair's."""

    index: int
    report: AlignmentReport
    poor: tuple[float, float]
    stills: int = 0
    health: object = None  # the latest HealthReport, or the sentence why there is none


class AlignAnalysis:
    """Consumer for the live loop: the alignment gauges of a frame. With a calibration of the
    same image size, the lenses' own vertical offset (cy right - cy left) is left out of the
    gauge (an ideal mount then reads 0 px, not the +4 px of the synthetic rig's lenses)."""

    HEALTH_PERIOD_S = 1.0  # the health check (~80 ms at 640x480) runs at most this often

    def __init__(self, clock=time.monotonic, health: bool = True):
        """*health*: carry the health check in the results (False: a separate HealthMonitor
        consumer runs it, so that a check never delays the gauges)."""
        self._with_health = health
        self._lens_dy = 0.0
        self._size = None
        self._lock = threading.Lock()
        self._stills: dict = {}  # pose -> (report, poor) of a replay of stills
        self._health = HealthMonitor(self.HEALTH_PERIOD_S, clock)

    def set_calibration(self, calib):
        with self._lock:
            if calib is None:
                self._lens_dy, self._size = 0.0, None
            else:
                self._lens_dy, self._size = float(calib.right.cy - calib.left.cy), tuple(calib.image_size)
            self._stills.clear()
        self._health.set_calibration(calib)

    def _check_health(self, frame):
        """The rig health check on this frame, at most every HEALTH_PERIOD_S."""
        if not self._with_health:
            return None
        self._health.period_s = self.HEALTH_PERIOD_S
        return self._health(frame)

    def reset(self):
        """Forget the stills seen (another source)."""
        with self._lock:
            self._stills.clear()

    def __call__(self, frame) -> AlignResult:
        size = (frame.left.shape[1], frame.left.shape[0])
        pose = getattr(frame, "pose", None)
        with self._lock:
            lens = self._lens_dy if self._size == size else 0.0
            other = self._size if self._size is not None and self._size != size else None
            seen = self._stills.get(pose) if pose is not None else None
        if seen is None:
            seen = (
                analyse(frame.left, frame.right, lens_offset_px=lens),
                (edge_view(frame.left)[2], edge_view(frame.right)[2]),
            )
        r, poor = seen
        extra = ()
        if other is not None:  # it read "lower the right camera 4.0 px" as if the lenses' part were known
            extra = (
                f"The calibration is for {other[0]}x{other[1]} images, these cameras deliver "
                f"{size[0]}x{size[1]}: the offset includes the lenses' own part, and the calibration "
                "does not fit these cameras.",
            )
            r = replace(r, notes=r.notes + extra)
        if pose is None:
            return AlignResult(frame.index, r, poor, 0, self._check_health(frame))
        with self._lock:
            self._stills[pose] = seen
            valid = [rep for rep, _ in self._stills.values() if rep.valid]
        if not valid:
            return AlignResult(frame.index, r, poor, 0)
        med = {
            k: float(np.median([getattr(v, k) for v in valid]))
            for k in ("vertical_offset_px", "roll_deg", "scale")
        }
        n = int(np.median([v.matches for v in valid]))
        combined = judge(
            n,
            med["vertical_offset_px"],
            med["roll_deg"],
            med["scale"],
            r.sharpness_left,
            r.sharpness_right,
            r.brightness_left,
            r.brightness_right,
            lens_offset_px=lens,
        )
        combined = replace(combined, notes=combined.notes + extra)
        return AlignResult(frame.index, combined, poor, len(valid), self._check_health(frame))
