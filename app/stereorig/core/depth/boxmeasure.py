"""A box measured on one still pair: the checks (the rig's layout, the image sizes, the same
picture twice, the box inside the image), rectification, matching and the refined distance with
its ±, as the Depth step measures a box (the same ``measure_box`` with the same arguments: the
raw pair's views, the calibration's depth σ and the matcher's search range). ``stereorig
measure``, ``quality`` and ``tune`` start from :func:`match_box`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereorig.core.depth.matching import Matcher, MatcherParams
from stereorig.core.depth.measure import (
    RawViews,
    RegionMeasurement,
    calibration_depth_sigma,
    measure_box,
    roi_to_rectified,
)
from stereorig.core.depth.search_range import ScenePass, box_range, scene_range
from stereorig.core.errors import FormatError, StereorigError
from stereorig.core.io.images import SAME_IMAGES
from stereorig.core.rectification import RectifyMaps


def check_size(calib, img: np.ndarray, name) -> None:
    """FormatError naming both sizes when *img* is not of the calibration's image size."""
    if (img.shape[1], img.shape[0]) != tuple(calib.image_size):
        w, h = calib.image_size
        raise FormatError(
            f"{name} is {img.shape[1]}x{img.shape[0]} but the calibration is for {w}x{h} images"
        )


@dataclass(frozen=True)
class BoxMatch:
    """A still pair rectified and matched, with a box of the raw left view."""

    calib: object
    geom: object
    maps: RectifyMaps
    raw: tuple  # (left, right) as read
    rect: tuple  # (left, right) rectified
    disparity: np.ndarray
    roi_rect: tuple  # the box in the rectified left view
    params: MatcherParams  # as matched: with auto_range, the range the scene needed
    scene: ScenePass | None = None  # the coarse pass (range picked, pixels beyond it)
    # the range the whole view needs (what the live loop would search; ``params`` is narrowed
    # around the box's own match): for tuning and for settings saved
    scene_params: MatcherParams | None = None

    def measure(self, refine: bool = True) -> tuple[RegionMeasurement | None, str]:
        """The box's distance as the Depth step measures it, or (None, why not)."""
        return measure_box(
            self.geom,
            self.disparity,
            self.roi_rect,
            self.rect[0],
            self.rect[1],
            refine=refine,
            views=RawViews(self.maps, self.raw[0], self.raw[1]),
            calib_sigma=calibration_depth_sigma(self.calib),
            search_range=(self.params.min_disparity, self.params.max_disparity),
        )

    def measured(self, refusal: str, refine: bool = True) -> RegionMeasurement:
        """measure(), or StereorigError "*refusal*: why" when the box cannot be measured."""
        m, why = self.measure(refine)
        if m is None:
            raise StereorigError(f"{refusal}: {why}")
        return m


def match_box(
    calib, geom, left: np.ndarray, right: np.ndarray, roi, params: MatcherParams, names=("left", "right")
):
    """Check the pair and the box (one sentence when they cannot be measured: a swapped or
    vertical rig, another image size, the same picture twice, a box outside the image), then
    rectify and match. With ``params.auto_range`` the range is the scene's (a coarse pass over
    the pair, search_range.scene_range) narrowed around the box's own match (box_range: no alias
    of a checkerboard inside it). Returns a BoxMatch."""
    problem = calib.layout_problem()
    if problem:  # swapped cameras measure 2-8 m for a board at 0.5 m
        raise StereorigError(problem)
    check_size(calib, left, names[0])
    if left.shape == right.shape and np.array_equal(left, right):
        raise StereorigError(f"{SAME_IMAGES}: {names[0]} and {names[1]} hold the same picture")
    x, y, w, h = roi
    W, H = calib.image_size
    if x < 0 or y < 0 or x + w > W or y + h > H:
        raise StereorigError(f"the region {x},{y},{w},{h} is not inside the {W}x{H} image")
    maps = RectifyMaps(calib, geom)
    rl, rr = maps.rectify(left, right)
    roi_rect = roi_to_rectified(calib, geom, roi)
    whole, scene = scene_range(rl, rr, params)  # auto_range: the range the scene needs
    params = whole
    if params.auto_range:  # and then the range around the box's own match
        params = box_range(rl, rr, roi_rect, whole, scene.searched, scene.box_disparity(roi_rect))
    disp = Matcher(params).compute(rl, rr)
    return BoxMatch(calib, geom, maps, (left, right), (rl, rr), disp, roi_rect, params, scene, whole)
