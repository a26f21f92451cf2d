"""The synthetic rig's configuration: :class:`RigConfig` (size, baseline, misalignment, lens,
imaging profile, board and motion), the lenses it offers with their fisheye distortion, and
the rotations about the camera axes it is built from."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stereorig.core.acquire.imaging import PROFILES, WEBCAM_LOOKS, CameraLook, ideal_looks
from stereorig.core.model import CameraIntrinsics

LENSES = ("pinhole", "fisheye")
# Kannala–Brandt k1..k4 of the two wide-angle lenses (``lens="fisheye"``), of the size real
# 120-150 degree webcam lenses calibrate to
FISHEYE_DIST_LEFT = (0.032, -0.011, 0.0035, -0.0006)
FISHEYE_DIST_RIGHT = (0.026, -0.008, 0.0022, -0.0003)


def rot_x(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class RigConfig:
    """Everything that defines the virtual rig. Misalignment is of the right camera relative to
    the left: roll (about z), pitch (about x), toe-in (turned towards the left camera, about y),
    and a vertical offset of its centre in mm (positive = lower)."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    baseline_mm: float = 80.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    toe_in_deg: float = 0.0
    vertical_offset_mm: float = 0.0
    focal_scale: float = 0.97  # fx = focal_scale * width
    dist_left: tuple = (-0.11, 0.08, 0.0006, -0.0004, 0.0)
    dist_right: tuple = (-0.095, 0.06, -0.0003, 0.0005, 0.0)
    profile: str = "webcam"  # the imaging chain: "webcam" (two cheap webcams) or "ideal"
    noise_sigma: float = 1.0  # grey levels, the ideal profile's constant noise
    exposure_ratio: float = 1.0  # right brightness / left brightness (ideal profile)
    supersample: int = 2
    seed: int = 0
    board: str | None = None  # board spec; when set, a board moves through varied poses
    board_period: int = 30  # frames a board pose is held
    paced: bool = False  # sleep so frames arrive at fps, like a camera
    board_move_frames: int = 0  # frames at the start of each pose in which the board moves in
    exposure_ms: float = 20.0  # exposure time: a moving board is blurred over it
    capture_skew_ms: float = 0.0  # the right camera's frame is taken this much after the left
    lens: str = "pinhole"  # "pinhole" (dist_left/right) or "fisheye" (Kannala–Brandt, wide angle)
    fov_deg: float = 130.0  # the fisheye lens's diagonal field of view
    board_bow_mm: tuple = (0.0, 0.0)  # the board's bow (kx, ky), as calibrate.board_warp models it

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise ValueError(f"unknown synthetic rig profile '{self.profile}' (use {', '.join(PROFILES)})")
        if self.lens not in LENSES:
            raise ValueError(f"unknown synthetic rig lens '{self.lens}' (use {', '.join(LENSES)})")
        if not 60 <= self.fov_deg <= 170:
            raise ValueError("the fisheye field of view must be between 60 and 170 degrees")

    def looks(self) -> tuple[CameraLook, CameraLook]:
        """The two cameras' imaging chains."""
        if self.profile == "ideal":
            return ideal_looks(self.noise_sigma, self.exposure_ratio)
        return WEBCAM_LOOKS

    def intrinsics(self) -> tuple[CameraIntrinsics, CameraIntrinsics]:
        w, h = self.width, self.height
        f = self.focal_scale * w
        dl, dr = self.dist_left, self.dist_right
        if self.lens == "fisheye":
            # the image's corner sees the ray at half the diagonal field of view
            dl, dr = FISHEYE_DIST_LEFT, FISHEYE_DIST_RIGHT
            t = math.radians(self.fov_deg / 2)
            f = math.hypot(w, h) / 2 / (t * (1 + sum(k * t ** (2 * i + 2) for i, k in enumerate(dl))))
        s = w / 640.0
        kl = np.array([[f, 0, w / 2 + 3.2 * s], [0, f, h / 2 - 2.4 * s], [0, 0, 1]])
        kr = np.array([[f * 1.004, 0, w / 2 - 2.1 * s], [0, f * 1.004, h / 2 + 1.7 * s], [0, 0, 1]])
        dl = np.array(dl, float).reshape(1, -1)
        dr = np.array(dr, float).reshape(1, -1)
        return CameraIntrinsics(kl, dl, (w, h), self.lens), CameraIntrinsics(kr, dr, (w, h), self.lens)

    def right_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Right camera-to-world rotation and centre (mm)."""
        r_wc = rot_y(-self.toe_in_deg) @ rot_x(self.pitch_deg) @ rot_z(self.roll_deg)
        c = np.array([self.baseline_mm, self.vertical_offset_mm, 0.0])
        return r_wc, c
