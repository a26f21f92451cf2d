"""Export a calibration: the OpenCV YAML and ROS camera_info files beside it."""

from __future__ import annotations

from pathlib import Path

from stereorig.core.io.calibration_file import save_calibration
from stereorig.core.io.ros import save_ros
from stereorig.core.model import StereoCalibration
from stereorig.core.rectification import RectifyGeometry


def export_calibration(path: str | Path, calib: StereoCalibration, geom: RectifyGeometry) -> list[Path]:
    """The calibration YAML at *path* and ROS left.yaml / right.yaml beside it."""
    out = [save_calibration(path, calib, geom)]
    out += list(save_ros(Path(path).parent, calib, geom))
    return out
