"""Plain data describing cameras and a calibrated stereo rig (units: pixels and millimetres)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

MIN_BASELINE_MM = 1.0  # a solve with a shorter baseline had the same images on both sides


@dataclass(frozen=True)
class CameraIntrinsics:
    """A camera: K is 3x3 (pixels). ``model`` "pinhole": OpenCV's distortion, D is 1xN (N = 4, 5,
    8, 12, 14); "fisheye": Kannala–Brandt (cv2.fisheye, ROS "equidistant"), D is 1x4 (k1..k4).
    ``core.lens`` projects and undistorts through either."""

    K: np.ndarray
    D: np.ndarray
    size: tuple[int, int]  # (width, height) in pixels
    model: str = "pinhole"  # "pinhole" | "fisheye"

    @property
    def fisheye(self) -> bool:
        return self.model == "fisheye"

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view in degrees, from f and the image size."""
        w, h = self.size
        if self.fisheye:  # the ray angles of the edges' midpoints, through k1..k4

            def angle(r):
                k = np.asarray(self.D, float).ravel()[:4]
                t = r
                for _ in range(30):  # Newton on θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸) = r
                    t2 = t * t
                    f = t * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])))) - r
                    df = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])))
                    t -= f / df
                return t

            return (
                math.degrees(angle(self.cx / self.fx) + angle((w - self.cx) / self.fx)),
                math.degrees(angle(self.cy / self.fy) + angle((h - self.cy) / self.fy)),
            )
        return (
            math.degrees(2 * math.atan(w / (2 * self.fx))),
            math.degrees(2 * math.atan(h / (2 * self.fy))),
        )


@dataclass(frozen=True)
class StereoCalibration:
    """A calibrated stereo rig. R, T map left-camera coordinates to right-camera coordinates
    (X_r = R X_l + T, T in millimetres), as cv2.stereoCalibrate returns them."""

    left: CameraIntrinsics
    right: CameraIntrinsics
    R: np.ndarray
    T: np.ndarray  # 3x1, mm
    E: np.ndarray | None = None
    F: np.ndarray | None = None
    rms: float = float("nan")
    per_view_errors: np.ndarray | None = None  # N x 2 (left, right) RMS in pixels
    pairs_used: tuple[int, ...] = ()
    square_size_mm: float = float("nan")
    board: str = ""
    options: dict = field(default_factory=dict)
    std: dict = field(default_factory=dict)  # parameter standard deviations by name
    created: str = ""
    camera_settings: dict | None = None  # {"left": {...}, "right": {...}} at capture (camera_settings.py)
    # the board's bow (kx, ky) in board units (mm) when it was solved with it (core/calibrate/board_warp.py)
    board_warp_mm: tuple[float, float] | None = None

    @property
    def image_size(self) -> tuple[int, int]:
        return self.left.size

    @property
    def baseline_mm(self) -> float:
        return float(np.linalg.norm(self.T))

    @property
    def fisheye(self) -> bool:
        return self.left.fisheye

    def layout_problem(self) -> str:
        """Why this rig cannot be measured with, or "" if it can: a baseline under 1 mm (the
        same images on both sides), the cameras swapped (the right one to the left of the left
        one: T_x > 0), or a vertical rig (|T_y| > |T_x|)."""
        t = np.asarray(self.T, float).reshape(3)
        tx, ty = float(t[0]), float(t[1])
        if self.baseline_mm < MIN_BASELINE_MM:
            return (
                f"the baseline came out {self.baseline_mm:.3f} mm: left and right are the same images — "
                "choose the other camera's"
            )
        if abs(ty) > abs(tx):
            return (
                f"a vertical rig is not supported (the cameras are {abs(ty):.1f} mm apart vertically, "
                f"{abs(tx):.1f} mm horizontally): mount them side by side"
            )
        if tx > 0:
            return (
                f"left and right are swapped: the right camera sits {tx:.1f} mm to the left of the left "
                "one; exchange them (stereorig calibrate --swap; in the window, Swap left and right "
                "and recalibrate)"
            )
        return ""

    def with_essential(self) -> StereoCalibration:
        """Fill E and F from R, T and the intrinsics if they are missing."""
        if self.E is not None and self.F is not None:
            return self
        t = np.asarray(self.T, float).reshape(3)
        tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
        E = tx @ self.R
        F = np.linalg.inv(self.right.K).T @ E @ np.linalg.inv(self.left.K)
        if abs(F[2, 2]) > 1e-12:
            F = F / F[2, 2]
        return replace(self, E=E, F=F)

    def rotation_angles_deg(self) -> tuple[float, float, float]:
        """R as rotation-vector components in degrees (about x, y, z of the left camera)."""
        import cv2

        rvec, _ = cv2.Rodrigues(np.asarray(self.R, float))
        return tuple(float(math.degrees(v)) for v in rvec.ravel())


def same_calibration(a, b) -> bool:
    """The same cameras and pose: the same object, or one read back from its file (a version
    with other notes in its options is the same rig)."""
    if a is b:
        return True
    if a is None or b is None or tuple(a.image_size) != tuple(b.image_size):
        return False
    if a.left.model != b.left.model or a.right.model != b.right.model or _alpha(a) != _alpha(b):
        return False  # another lens model, or rectified at another alpha
    pairs = ((a.left.K, b.left.K), (a.right.K, b.right.K), (a.left.D, b.left.D), (a.right.D, b.right.D))
    pairs += ((a.R, b.R), (a.T, b.T))
    for x, y in pairs:
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.size != y.size or not np.allclose(x.ravel(), y.ravel(), rtol=1e-9, atol=1e-12):
            return False
    return True


def _alpha(calib) -> float:
    """The alpha a calibration is rectified at: its carried rectification's, else its options'."""
    g = calib.__dict__.get("_rectification")
    if g is not None:
        return float(g.alpha)
    return float((calib.options or {}).get("alpha", 0.0) or 0.0)
