"""ROS camera_info left.yaml / right.yaml (plumb_bob, rational_polynomial, or equidistant for a
fisheye calibration: ROS's name for the Kannala–Brandt model with k1..k4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from stereorig.core.atomic import atomic_write_text
from stereorig.core.errors import FormatError
from stereorig.core.io.calibration_file import (
    _check_camera,
    _check_rotation,
    _NoAliasLoader,
    read_text,
)
from stereorig.core.model import CameraIntrinsics, StereoCalibration
from stereorig.core.rectification import RectifyGeometry

# -- ROS camera_info ----------------------------------------------------------------------------
FISHEYE_MODELS = ("equidistant", "fisheye")  # what ROS tools write for Kannala–Brandt


def _ros_model(cam: CameraIntrinsics, D: np.ndarray) -> str:
    if cam.fisheye:
        return "equidistant"
    return "rational_polynomial" if D.size >= 8 else "plumb_bob"


def ros_camera_info(calib: StereoCalibration, geom: RectifyGeometry, side: str, name: str = "") -> dict:
    cam = calib.left if side == "left" else calib.right
    R = geom.R1 if side == "left" else geom.R2
    P = geom.P1 if side == "left" else geom.P2
    D = cam.D.ravel()
    if not cam.fisheye and D.size not in (5, 8):
        D = np.concatenate([D, np.zeros(max(0, 5 - D.size))])[: 8 if D.size > 5 else 5]
    P = np.array(P, float)
    P[:, 3] = P[:, 3] / 1000.0  # ROS uses metres in P: Tx = -fx' * B[m]
    w, h = cam.size

    def m(rows, cols, a):
        return {"rows": rows, "cols": cols, "data": [float(v) for v in np.asarray(a).ravel()]}

    return {
        "image_width": int(w),
        "image_height": int(h),
        "camera_name": name or f"stereorig_{side}",
        "camera_matrix": m(3, 3, cam.K),
        "distortion_model": _ros_model(cam, D),
        "distortion_coefficients": m(1, D.size, D),
        "rectification_matrix": m(3, 3, R),
        "projection_matrix": m(3, 4, P),
    }


def save_ros(folder: str | Path, calib: StereoCalibration, geom: RectifyGeometry) -> tuple[Path, Path]:
    """Write ROS camera_info left.yaml and right.yaml into *folder*."""
    folder = Path(folder)
    out = []
    for side in ("left", "right"):
        text = yaml.safe_dump(ros_camera_info(calib, geom, side), sort_keys=False, default_flow_style=None)
        out.append(atomic_write_text(folder / f"{side}.yaml", text))
    return out[0], out[1]


def _ros_matrix(d: dict, key: str, shape, path) -> np.ndarray:
    node = d.get(key)
    if not isinstance(node, dict) or "data" not in node:
        raise FormatError(f"{path}: camera_info has no '{key}'")
    try:
        a = np.array(node["data"], dtype=np.float64)
    except (TypeError, ValueError):
        raise FormatError(f"{path}: '{key}' holds values that are not numbers") from None
    if shape is not None and a.size != int(np.prod(shape)):
        raise FormatError(f"{path}: '{key}' should hold {int(np.prod(shape))} numbers, found {a.size}")
    if not np.all(np.isfinite(a)):
        raise FormatError(f"{path}: '{key}' holds NaN or infinite values")
    return a.reshape(shape) if shape is not None else a.reshape(1, -1)


def read_ros_camera_info(path: str | Path) -> dict:
    text = read_text(path, "ROS camera_info file")
    try:
        data = yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except FormatError as e:
        raise FormatError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        raise FormatError(f"{path} is not valid YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise FormatError(f"{path} is not a ROS camera_info file")
    try:
        w, h = int(data["image_width"]), int(data["image_height"])
    except (KeyError, TypeError, ValueError):
        raise FormatError(f"{path}: camera_info needs image_width and image_height") from None
    K = _ros_matrix(data, "camera_matrix", (3, 3), path)
    _check_camera(K, "camera_matrix", path)
    D = _ros_matrix(data, "distortion_coefficients", None, path)
    R = _ros_matrix(data, "rectification_matrix", (3, 3), path)
    P = _ros_matrix(data, "projection_matrix", (3, 4), path)
    model = str(data.get("distortion_model", "") or "")
    if model in FISHEYE_MODELS and D.size != 4:
        raise FormatError(f"{path}: the {model} model has 4 distortion coefficients, found {D.size}")
    return {
        "size": (w, h),
        "K": K,
        "D": D,
        "R": R,
        "P": P,
        "model": model,
        "name": data.get("camera_name", ""),
    }


def load_ros(left_path: str | Path, right_path: str | Path) -> tuple[StereoCalibration, list[str]]:
    """Rebuild a stereo calibration from ROS left/right camera_info. Returns the calibration and
    notes on what was assumed (for example a positive right-camera Tx)."""
    a, b = read_ros_camera_info(left_path), read_ros_camera_info(right_path)
    notes = []
    if a["size"] != b["size"]:
        raise FormatError(
            f"the left camera_info is {a['size'][0]}x{a['size'][1]} but the right is "
            f"{b['size'][0]}x{b['size'][1]}; both must describe the same image size"
        )
    for d, side in ((a, "left"), (b, "right")):
        _check_rotation(d["R"], f"{side} rectification_matrix")
    fx2 = b["P"][0, 0]
    tx = b["P"][0, 3] / fx2 * 1000.0  # mm, = -B for the usual right camera
    ty = b["P"][1, 3] / fx2 * 1000.0
    if abs(tx) < 1e-9 and abs(ty) < 1e-9:
        raise FormatError("the right camera_info has no baseline (P[0,3] = 0): is it a mono camera?")
    if tx > 0:
        notes.append(
            f"the right camera's projection has a positive Tx ({b['P'][0, 3]:g}): read as a rig "
            f"whose 'right' camera sits to the left of the 'left' one (baseline {abs(tx):.2f} mm)"
        )
    # In the rectified frame the right camera is at (-tx, -ty, 0) relative to the left one.
    t_rect = np.array([tx, ty, 0.0])
    R = b["R"].T @ a["R"]
    T = (b["R"].T @ t_rect).reshape(3, 1)
    lens = ["fisheye" if d["model"] in FISHEYE_MODELS else "pinhole" for d in (a, b)]
    if lens[0] != lens[1]:
        raise FormatError(
            f"the left camera_info is {a['model'] or 'pinhole'} but the right is {b['model'] or 'pinhole'}: "
            "both cameras must use the same lens model"
        )
    calib = StereoCalibration(
        CameraIntrinsics(a["K"], a["D"], a["size"], lens[0]),
        CameraIntrinsics(b["K"], b["D"], b["size"], lens[1]),
        R,
        T,
        created="imported from ROS camera_info",
    ).with_essential()
    return calib, notes
