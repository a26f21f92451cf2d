"""Disparity to 3D, point clouds and measurements.

Frames: the *rectified left* camera frame (what Q gives, x right, y down, z forward) and the
*raw left* camera frame (what a user means by "distance from the camera"): X_raw = R1^T X_rect.
Units: metres for clouds and measurements, millimetres inside calibrations.

The code lives in ``pointcloud`` (depth maps, point clouds), ``measure`` (box distances, their
σ, points and distances at pixels) and ``planefit`` (the sub-pixel plane fit); this module
re-exports their public names so ``from stereorig.core.depth.reconstruction import ...`` keeps
working. Patch a name in its own module, not here.
"""

from __future__ import annotations

from stereorig.core.depth.measure import (
    MAX_REFINE_PIXELS,
    MIN_VALID_SHARE,
    SIGMA_FLOOR_PX,
    RawViews,
    RegionMeasurement,
    box_match_problem,
    calibration_depth_sigma,
    depth_uncertainty,
    measure_box,
    measure_region,
    point_3d,
    point_distance,
    region_problem,
    roi_to_rectified,
)
from stereorig.core.depth.planefit import refine_plane
from stereorig.core.depth.pointcloud import PointCloud, depth_from_disparity, make_cloud

__all__ = [
    "MAX_REFINE_PIXELS",
    "MIN_VALID_SHARE",
    "SIGMA_FLOOR_PX",
    "PointCloud",
    "RawViews",
    "RegionMeasurement",
    "box_match_problem",
    "calibration_depth_sigma",
    "depth_from_disparity",
    "depth_uncertainty",
    "make_cloud",
    "measure_box",
    "measure_region",
    "point_3d",
    "point_distance",
    "refine_plane",
    "region_problem",
    "roi_to_rectified",
]
