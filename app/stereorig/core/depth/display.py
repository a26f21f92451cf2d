"""What the Depth step draws, Qt-free: the disparity range its colours span, a frame's colours
for another range or colour map than the live loop made them with, the ± of the box's
distance along its ray, and what the window draws of a frame, made in the live loop's workers
(FrameDrawing: the images at their on-screen size, the 3D view's points within a budget)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core.colour import colour_range, colourise


def _own_colours(result, mode: str, cmap: str) -> bool:
    """Whether the live loop coloured *result* with the range *mode* and colour map *cmap*."""
    return result.colour_range is not None and (result.colour_mode, result.colour_map) == (mode, cmap)


def shown_range(result, mode: str, cmap: str, params) -> tuple[float, float]:
    """The disparity range (px) the colours of *result* span for the range *mode*: the one the
    loop coloured it with when it did so, else (colour.colour_range) the range the frame was
    matched over ("matcher": it follows the scene), its percentiles, or 0-64 px."""
    if _own_colours(result, mode, cmap):
        return result.colour_range
    return colour_range(mode, result.disparity, params, result.search_range)


def shown_colours(result, mode: str, cmap: str, params) -> tuple[np.ndarray, tuple[float, float]]:
    """(colours, shown_range) of *result* for the range *mode* and colour map *cmap*: the live
    loop's own when it made them so (it colours with the Depth step's choice:
    PipelineOptions.colour_range_mode and colour_map), else recoloured here (a frame made
    before the choice changed, a frozen one), on the matched pixels when the loop matched at an
    exact fraction (every k-th pixel of the enlarged disparity is one; a quarter of the work)."""
    if _own_colours(result, mode, cmap):
        return result.colour, result.colour_range
    drange = colour_range(mode, result.disparity, params, result.search_range)
    k = result.matched_step
    return colourise(result.disparity[::k, ::k], *drange, cmap), drange


def distance_sigma_m(box) -> float:
    """The box's ± for its distance along the ray: its ± is for the depth, and distance and
    depth differ by a fixed factor along one ray (the read-out had put the depth's ± beside the
    distance)."""
    z = float(box.point_rect_m[2])  # the σ is the rectified frame's z's; the distance is the same there
    return box.uncertainty_m * (box.distance_m / z if z > 0 else 1.0)


# -- what the window draws, made in the live loop's workers -----------------------------------
# The most points the 3D view draws. A 1280x720 frame's cloud (decimation 2) has ~73k points;
# software OpenGL (Mesa llvmpipe, 2 cores) took 21 ms of CPU to redraw them in a 636x254 view
# (10 on the GUI thread, 11 in Mesa's threads), 8.5 ms for 18k, the points of a 640x360 frame
# (docs/performance-720p.md). The cloud itself (a saved scene's) keeps every point.
DRAW_POINTS = 20000


@dataclass(frozen=True)
class DrawnFrame:
    """What the Depth step draws of a frame, made beside the matcher (not on the GUI thread):
    the left view and the disparity colours as RGB at the size they are drawn (at most the
    views' on-screen pixels), and the 3D view's points in its y-up scene with RGBA colours
    (None: no cloud for this frame)."""

    left: np.ndarray | None
    colour: np.ndarray | None
    cloud_pos: np.ndarray | None = None
    cloud_rgba: np.ndarray | None = None
    cloud_points: int = 0  # points in the frame's whole cloud (cloud_pos has at most the budget)
    ms: float = 0.0  # the worker's time making it
    factors: tuple = (1.0, 1.0)  # (left, colour): full-size pixels per screen pixel it was made for


def drawn_size(shape_hw, factor: float) -> tuple[int, int]:
    """(width, height) of an image of *shape_hw* drawn *factor* times smaller (at least 1 px)."""
    h, w = shape_hw[:2]
    f = max(1.0, float(factor))
    return max(1, round(w / f)), max(1, round(h / f))


def drawn_image(bgr: np.ndarray, factor: float, nearest: bool = False) -> np.ndarray:
    """*bgr* (or grey) as RGB, *factor* (>= 1) times smaller. A camera image is halved by area
    averaging while it is still twice the size or more (each halving ~0.3 ms at 1280x720; one
    area resize by a factor like 2.9 took 3.4 ms), then resampled linearly to the size; with
    *nearest* (colour-mapped disparities) every drawn pixel is one of the map's colours, as Qt's
    own unsmoothed scaling drew them. factor <= 1: the image's own size."""
    size = drawn_size(bgr.shape, factor)
    if nearest:
        if size != (bgr.shape[1], bgr.shape[0]):
            bgr = cv2.resize(bgr, size, interpolation=cv2.INTER_NEAREST)
    else:
        while bgr.shape[1] >= 2 * size[0] and bgr.shape[0] >= 2 * size[1]:
            bgr = cv2.resize(bgr, (bgr.shape[1] // 2, bgr.shape[0] // 2), interpolation=cv2.INTER_AREA)
        if size != (bgr.shape[1], bgr.shape[0]):
            bgr = cv2.resize(bgr, size, interpolation=cv2.INTER_LINEAR)
    if bgr.ndim == 2:
        return cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def to_gl(xyz: np.ndarray) -> np.ndarray:
    """OpenCV camera axes (x right, y down, z forward) to a y-up scene: (x, z, -y)."""
    return np.stack([xyz[:, 0], xyz[:, 2], -xyz[:, 1]], -1).astype(np.float32, copy=False)


def budget_points(n: int, budget: int) -> slice:
    """Every k-th of *n* points, k the smallest step that keeps at most *budget* (a cloud's
    points are in image order: a regular subgrid of the pixels)."""
    k = max(1, -(-int(n) // max(1, int(budget))))
    return slice(0, None, k)


def drawn_cloud(cloud, budget: int = DRAW_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The 3D view's points of *cloud* (core.depth.pointcloud.PointCloud): at most *budget* of
    its own points, unmoved, in the y-up scene (float32), and their colours as RGBA 0-1
    (float32; white without colours)."""
    sel = budget_points(len(cloud.xyz), budget)
    xyz = cloud.xyz[sel]
    rgba = np.ones((len(xyz), 4), np.float32)
    if cloud.rgb is not None:
        rgba[:, :3] = cloud.rgb[sel] * np.float32(1 / 255)
    return to_gl(xyz), rgba


class FrameDrawing:
    """Consumer for the live loop: ``job(frame)``, then what the window draws of the result
    (a DrawnFrame in ``DepthFrame.drawn``), in the same worker thread. The GUI sets how much
    smaller than full size each view is on screen (``set_factor``) and the 3D view's point
    budget; any thread may set them."""

    def __init__(self, job, budget: int = DRAW_POINTS):
        self.job = job
        self._lock = threading.Lock()
        self._factors = {"left": 1.0, "colour": 1.0}
        self.budget = int(budget)

    def set_factor(self, view: str, factor: float):
        """*view* ("left" or "colour") is drawn *factor* full-size pixels to a screen pixel."""
        with self._lock:
            self._factors[view] = max(1.0, float(factor))

    def factor(self, view: str) -> float:
        with self._lock:
            return self._factors[view]

    def __call__(self, frame):
        out = self.job(frame)
        return replace(out, drawn=self.draw(out.result))

    def after_publish(self, out, behind: bool = False):
        """The job's work left for after the frame is out (DepthJob.after_publish)."""
        self.job.after_publish(out, behind)

    def draw(self, r) -> DrawnFrame:
        """What the window draws of the DepthResult *r* (its colours as the loop made them)."""
        t = time.perf_counter()
        with self._lock:
            f_left, f_colour, budget = self._factors["left"], self._factors["colour"], self.budget
        full_w = r.disparity.shape[1]
        # the factors are per full-size pixel; the view and the colours may be matched smaller
        left = drawn_image(r.view, f_left * r.view.shape[1] / full_w)
        colour = None
        if r.colour is not None:
            colour = drawn_image(r.colour, f_colour * r.colour.shape[1] / full_w, nearest=True)
        pos = rgba = None
        if r.cloud is not None:
            pos, rgba = drawn_cloud(r.cloud, budget)
        n = len(r.cloud) if r.cloud is not None else 0
        return DrawnFrame(left, colour, pos, rgba, n, (time.perf_counter() - t) * 1e3, (f_left, f_colour))
