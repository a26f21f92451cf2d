"""What is this file? Read it with the reader its type calls for and summarise it."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.errors import FormatError
from stereorig.core.io.calibration_file import load_calibration, read_text
from stereorig.core.io.clouds import read_pcd, read_ply
from stereorig.core.io.images import IMAGE_EXTS, read_image, read_pfm
from stereorig.core.io.ros import read_ros_camera_info


def _pairs_read(c, said: str) -> str:
    """Which folder held which camera; one folder holding both said once, not as the left's and
    the right's ("left camera: X; right camera: X")."""
    o = c.options or {}
    left, right = o.get("left_images"), o.get("right_images")
    if left and left == right:
        one = f"one folder: {left} (both cameras)"
        return f"left and right exchanged ({one})" if o.get("swapped") else one
    return said


# -- what is this file? ------------------------------------------------------------------------
def describe_file(path: str | Path) -> dict:
    """Read a file with the reader its type calls for and summarise it; FormatError (or
    SessionError / SourceError) with a clear sentence when it cannot be read."""
    from stereorig.core.calibrate.session import MANIFEST, Session

    path = Path(path)
    if path.is_dir() or path.name == MANIFEST:
        s = Session.open(path if path.is_dir() else path.parent)
        return {
            "type": "session",
            "board": s.board.to_spec(),
            "pairs": len(s.pairs),
            "image_size": list(s.image_size) if s.image_size else None,
        }
    if not path.exists():
        raise FormatError(f"no file at {path}")
    ext = path.suffix.lower()
    if ext in (".yaml", ".yml", ".xml"):
        text = read_text(path, "calibration or camera_info file")
        if "camera_matrix" in text and "M1" not in text:
            d = read_ros_camera_info(path)
            return {
                "type": "ros camera_info",
                "size": list(d["size"]),
                "fx": float(d["K"][0, 0]),
                "distortion_model": d["model"],
                "tx": float(d["P"][0, 3]),
            }
        from stereorig.core.calibrate.report import bow_line
        from stereorig.core.calibrate.workflow import reading_of

        c, g = load_calibration(path)
        out = {
            "type": "stereo calibration",
            # what identifies it: the board, how many pairs, when (a bare list of numbers did not)
            **({"board": c.board} if c.board else {}),
            **({"pairs": len(c.pairs_used)} if c.pairs_used else {}),
            **({"created": c.created} if c.created else {}),
            "size": list(c.image_size),
            "rms": c.rms if math.isfinite(c.rms) else None,  # an imported calibration has none
            "lens_model": c.left.model,
            "baseline_mm": c.baseline_mm,
            "fx_left": c.left.fx,
            "fx_right": c.right.fx,
            "epipolar_rectified_focal_px": g.focal_px,
        }
        if reading_of(c):  # which folder holds which camera, and a swap
            out["pairs_read"] = _pairs_read(c, reading_of(c))
        if math.isfinite(c.rms):  # the bow is solved by a calibration, not in an imported file
            out["board_bow"] = bow_line(c).removeprefix("board bow ")
        return out
    if ext == ".pfm":
        a = read_pfm(path)
        fin = np.isfinite(a)
        return {
            "type": "pfm",
            "size": [a.shape[1], a.shape[0]],
            "channels": 1 if a.ndim == 2 else a.shape[2],
            "valid_fraction": float(fin.mean()),
            "range": [float(a[fin].min()), float(a[fin].max())] if fin.any() else None,
        }
    if ext == ".ply":
        xyz, rgb = read_ply(path)
        return {"type": "ply point cloud", "points": len(xyz), "colour": rgb is not None}
    if ext == ".pcd":
        try:
            xyz, rgb = read_pcd(path)
        except (ValueError, KeyError, UnicodeDecodeError) as e:
            raise FormatError(f"{path} is not a readable PCD point cloud ({e})") from None
        return {"type": "pcd point cloud", "points": len(xyz), "colour": rgb is not None}
    if ext == ".mat":
        from stereorig.core.io.matlab import describe_mat

        return describe_mat(path)
    if ext in IMAGE_EXTS:
        img = read_image(path, cv2.IMREAD_UNCHANGED)
        return {
            "type": "image",
            "size": [img.shape[1], img.shape[0]],
            "channels": 1 if img.ndim == 2 else img.shape[2],
            "dtype": str(img.dtype),
        }
    raise FormatError(
        f"{path}: unknown file type '{ext}' (calibration .yaml/.xml, ROS .yaml, MATLAB .mat, .pfm, .ply, "
        ".pcd, images)"
    )
