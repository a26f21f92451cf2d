"""File formats, each written atomically and read defensively: OpenCV YAML/XML calibrations,
ROS camera_info, PFM and depth PNG, point clouds, Middlebury calib.txt."""

from stereorig.core.io.calibration_file import (
    FORMAT_VERSION,
    load_calibration,
    save_calibration,
)
from stereorig.core.io.clouds import read_pcd, read_ply, write_pcd, write_ply
from stereorig.core.io.export import export_calibration
from stereorig.core.io.images import parse_pfm, read_depth_png, read_pfm, write_depth_png, write_pfm
from stereorig.core.io.matlab import load_matlab, save_matlab
from stereorig.core.io.middlebury import read_middlebury_calib
from stereorig.core.io.ros import load_ros, read_ros_camera_info, ros_camera_info, save_ros

__all__ = [
    "FORMAT_VERSION",
    "export_calibration",
    "load_calibration",
    "load_matlab",
    "load_ros",
    "parse_pfm",
    "read_depth_png",
    "read_middlebury_calib",
    "read_pcd",
    "read_pfm",
    "read_ply",
    "read_ros_camera_info",
    "ros_camera_info",
    "save_calibration",
    "save_matlab",
    "save_ros",
    "write_depth_png",
    "write_pcd",
    "write_pfm",
    "write_ply",
]
