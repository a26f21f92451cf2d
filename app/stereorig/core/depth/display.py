"""What the Depth step draws, Qt-free: the disparity range its colours span, a frame's colours
for another range or colour map than the live loop made them with, and the ± of the box's
distance along its ray."""

from __future__ import annotations

import numpy as np

from stereorig.core.colour import auto_range, colourise

# the colours' disparity range: the matcher's search range, the 1st-99th percentile of the map
# shown, or fixed 0-64 px (the thesis' display); in the order the Depth step offers them
RANGE_MODES = ("matcher", "auto", "fixed")
FIXED_RANGE_PX = (0.0, 64.0)


def colour_range(mode: str, disparity: np.ndarray, params) -> tuple[float, float]:
    """The disparity range (px) the colours span for *mode* (one of RANGE_MODES)."""
    if mode == "auto":
        return auto_range(disparity)
    if mode == "fixed":
        return FIXED_RANGE_PX
    return (float(params.min_disparity), float(params.max_disparity))


def shown_colours(result, mode: str, drange: tuple[float, float], cmap: str) -> np.ndarray:
    """The colours of *result* for the range *mode* (*drange*) and colour map *cmap*: the live
    loop's when it made them so (the matcher's range, the same map), else recoloured here, on
    the matched pixels when the loop matched at an exact fraction (every k-th pixel of the
    enlarged disparity is one; a quarter of the work at 0.5)."""
    if mode == "matcher" and result.colour_map == cmap:
        return result.colour
    k = result.matched_step
    return colourise(result.disparity[::k, ::k], *drange, cmap)


def distance_sigma_m(box) -> float:
    """The box's ± for its distance along the ray: its ± is for the depth, and distance and
    depth differ by a fixed factor along one ray (the read-out had put the depth's ± beside the
    distance)."""
    z = float(box.point_rect_m[2])  # the σ is the rectified frame's z's; the distance is the same there
    return box.uncertainty_m * (box.distance_m / z if z > 0 else 1.0)
