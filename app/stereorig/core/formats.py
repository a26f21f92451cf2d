"""File formats, each written atomically and read defensively.

- calibration: OpenCV FileStorage YAML with the keys of OpenCV's stereo_calib sample
  (M1 D1 M2 D2 R T E F R1 R2 P1 P2 Q), T and Q in mm, plus metadata;
- ROS camera_info left.yaml / right.yaml (plumb_bob or rational_polynomial);
- PFM (Middlebury: rows bottom-to-top, +inf = invalid), 16-bit depth PNG (mm), colour PNG;
- point clouds: PLY (binary or ASCII, via plyfile) and PCD;
- Middlebury calib.txt.
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import cv2
import numpy as np
import yaml

from stereorig.core.atomic import atomic_write_bytes, atomic_write_image, atomic_write_text
from stereorig.core.errors import FormatError
from stereorig.core.model import CameraIntrinsics, StereoCalibration
from stereorig.core.rectification import RectifyGeometry, stereo_rectify

FORMAT_VERSION = 1
MAX_TEXT_BYTES = 4 * 1024 * 1024  # calibration and camera_info files are a few kB


def _read_text(path: str | Path, what: str) -> str:
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_TEXT_BYTES:
            raise FormatError(f"{path} is {size / 1e6:.0f} MB: too large to be a {what}")
        data = path.read_bytes()
    except FileNotFoundError:
        raise FormatError(f"no {what} at {path}") from None
    except IsADirectoryError:
        raise FormatError(f"{path} is a folder, not a {what}") from None
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    if b"\x00" in data:
        raise FormatError(f"{path} is not a {what} (binary data)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise FormatError(f"{path} is not a {what} (not UTF-8 text)") from None


# -- calibration (OpenCV FileStorage) ---------------------------------------------------------
def save_calibration(path: str | Path, calib: StereoCalibration, geom: RectifyGeometry | None = None) -> Path:
    """Write the calibration as OpenCV YAML (.yaml/.yml) or XML (.xml), atomically."""
    path = Path(path)
    geom = geom or stereo_rectify(calib, float(calib.options.get("alpha", 0.0)))
    calib = calib.with_essential()
    ext = ".xml" if path.suffix.lower() == ".xml" else ".yaml"
    fs = cv2.FileStorage(ext, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("format_version", FORMAT_VERSION)
    fs.write("generator", "stereorig")
    fs.write("created", calib.created or "")
    w, h = calib.image_size
    fs.write("image_width", int(w))
    fs.write("image_height", int(h))
    for key, val in (
        ("M1", calib.left.K),
        ("D1", calib.left.D),
        ("M2", calib.right.K),
        ("D2", calib.right.D),
        ("R", calib.R),
        ("T", np.asarray(calib.T).reshape(3, 1)),
        ("E", calib.E),
        ("F", calib.F),
        ("R1", geom.R1),
        ("R2", geom.R2),
        ("P1", geom.P1),
        ("P2", geom.P2),
        ("Q", geom.Q),
    ):
        fs.write(key, np.asarray(val, np.float64))
    fs.write("rms", float(calib.rms) if math.isfinite(calib.rms) else -1.0)
    if calib.per_view_errors is not None and len(calib.per_view_errors):
        fs.write("per_view_errors", np.asarray(calib.per_view_errors, np.float64).reshape(-1, 2))
    if calib.pairs_used:
        fs.write("pairs_used", np.asarray(calib.pairs_used, np.int32).reshape(-1, 1))
    fs.write("square_size", float(calib.square_size_mm) if math.isfinite(calib.square_size_mm) else -1.0)
    fs.write("units", "mm")
    fs.write("board", calib.board or "")
    fs.write("alpha", float(geom.alpha))
    fs.write("roi1", np.asarray(geom.roi_left, np.int32).reshape(1, 4))
    fs.write("roi2", np.asarray(geom.roi_right, np.int32).reshape(1, 4))
    fs.startWriteStruct("options", cv2.FileNode_MAP)
    for k, v in sorted(calib.options.items()):
        fs.write(k, str(v))
    fs.endWriteStruct()
    if calib.std:
        fs.startWriteStruct("std", cv2.FileNode_MAP)
        for k, v in sorted(calib.std.items()):
            fs.write(k.replace(".", "_"), float(v))
        fs.endWriteStruct()
    text = fs.releaseAndGetString()
    return atomic_write_text(path, text)


def export_calibration(path: str | Path, calib: StereoCalibration, geom: RectifyGeometry) -> list[Path]:
    """The calibration YAML at *path* and ROS left.yaml / right.yaml beside it."""
    out = [save_calibration(path, calib, geom)]
    out += list(save_ros(Path(path).parent, calib, geom))
    return out


def _mat(fs, key: str, shape: tuple | None, path, required=True):
    node = fs.getNode(key)
    if node.empty():
        if required:
            raise FormatError(f"{path}: the calibration has no '{key}' entry")
        return None
    m = node.mat()
    if m is None:
        raise FormatError(f"{path}: '{key}' is not a matrix")
    m = np.asarray(m, np.float64)
    vector = shape is not None and 1 in shape
    if shape is not None and (
        m.shape != shape and not (vector and m.size == int(np.prod(shape)) and 1 in m.shape)
    ):
        raise FormatError(
            f"{path}: '{key}' should be {shape[0]}x{shape[1]}, "
            f"found {m.shape[0]}x{m.shape[1] if m.ndim > 1 else 1}"
        )
    if not np.all(np.isfinite(m)):
        raise FormatError(f"{path}: '{key}' holds NaN or infinite values")
    return m.reshape(shape) if shape is not None else m


def _check_camera(K: np.ndarray, name: str, path):
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise FormatError(f"{path}: {name} has a zero or negative focal length")
    if abs(K[2, 2] - 1) > 1e-9 or abs(K[1, 0]) > 1e-9 or abs(K[2, 0]) > 1e-9 or abs(K[2, 1]) > 1e-9:
        raise FormatError(f"{path}: {name} is not a camera matrix")


def _check_rotation(R: np.ndarray, path):
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-4 or abs(np.linalg.det(R) - 1) > 1e-4:
        raise FormatError(f"{path}: R is not a rotation matrix")


def _dist(fs, key, path) -> np.ndarray:
    d = _mat(fs, key, None, path)
    if d.size not in (4, 5, 8, 12, 14):
        raise FormatError(
            f"{path}: '{key}' has {d.size} distortion coefficients (4, 5, 8, 12 or 14 expected)"
        )
    return d.reshape(1, -1)


class _Matrix:
    def __init__(self, array):
        self.array = array


class _Node:
    """The subset of cv2.FileNode that load_calibration uses, over parsed Python values."""

    def __init__(self, v):
        self.v = v

    def empty(self):
        return self.v is None

    def isMap(self):
        return isinstance(self.v, (dict, _Matrix))

    def mat(self):
        return self.v.array if isinstance(self.v, _Matrix) else None

    def isInt(self):
        return isinstance(self.v, int) and not isinstance(self.v, bool)

    def isReal(self):
        return isinstance(self.v, float)

    def real(self):
        return float(self.v) if self.isInt() or self.isReal() else 0.0

    def isString(self):
        return self.v is not None and not isinstance(self.v, (dict, _Matrix, list))

    def string(self):
        return str(self.v) if self.isString() else ""

    def keys(self):
        return list(self.v) if isinstance(self.v, dict) else []

    def getNode(self, key):
        return _Node(self.v.get(key)) if isinstance(self.v, dict) else _Node(None)


def _matrix(rows, cols, data, where) -> _Matrix:
    try:
        r, c = int(rows), int(cols)
        values = [float(x) for x in data]
    except (TypeError, ValueError):
        raise FormatError(f"{where}: a matrix holds values that are not numbers (NaN or text)") from None
    if not (0 < r <= 100000 and 0 < c <= 100000) or r * c != len(values):
        raise FormatError(f"{where}: a matrix says {rows}x{cols} but holds {len(values)} values")
    return _Matrix(np.array(values, np.float64).reshape(r, c))


def _parse_opencv_text(text: str, path) -> _Node:
    """Parse OpenCV FileStorage YAML or XML with Python's own parsers (safe loader, no aliases,
    no entity expansion): untrusted files never reach OpenCV's C++ parser, which can abort the
    process on some malformed input."""
    head = text.lstrip()[:200]
    if head.startswith("<"):
        import xml.etree.ElementTree as ET

        try:
            root = ET.fromstring(text)
        except ET.ParseError as e:
            raise FormatError(f"{path} is not a readable OpenCV XML calibration file ({e})") from None

        def conv(el):
            if el.get("type_id") == "opencv-matrix":

                def child(name):
                    c = el.find(name)
                    return (c.text or "").strip() if c is not None else ""

                return _matrix(child("rows"), child("cols"), child("data").split(), path)
            kids = list(el)
            if kids:
                return {k.tag: conv(k) for k in kids}
            return _scalar((el.text or "").strip().strip('"'))

        return _Node({k.tag: conv(k) for k in root})
    lines = text.splitlines()
    if lines and lines[0].startswith("%YAML"):
        lines = lines[1:]
    try:
        data = yaml.load("\n".join(lines), Loader=_CalibYamlLoader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as e:
        raise FormatError(
            f"{path} is not a readable OpenCV YAML calibration file ({str(e).splitlines()[0]})"
        ) from None
    except RecursionError:
        raise FormatError(f"{path} is nested too deeply to be a calibration file") from None
    except FormatError as e:  # raised inside the loader, which does not know the file name
        msg = str(e)
        raise FormatError(
            msg.replace("calibration file", str(path), 1) if "calibration file" in msg else f"{path}: {msg}"
        ) from None
    if not isinstance(data, dict):
        raise FormatError(f"{path} is not a readable OpenCV YAML/XML calibration file")
    return _Node(data)


def _scalar(s: str):
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    return s


def load_calibration(path: str | Path) -> tuple[StereoCalibration, RectifyGeometry]:
    """Read a stereorig calibration (OpenCV YAML or XML). The rectification is recomputed from
    the calibration so that the two always agree."""
    text = _read_text(path, "calibration file")
    fs = _parse_opencv_text(text, path)
    try:
        M1, M2 = _mat(fs, "M1", (3, 3), path), _mat(fs, "M2", (3, 3), path)
        _check_camera(M1, "M1", path)
        _check_camera(M2, "M2", path)
        D1, D2 = _dist(fs, "D1", path), _dist(fs, "D2", path)
        R = _mat(fs, "R", (3, 3), path)
        _check_rotation(R, path)
        T = _mat(fs, "T", (3, 1), path)
        if np.linalg.norm(T) <= 0:
            raise FormatError(f"{path}: the baseline T is zero")
        wn, hn = fs.getNode("image_width"), fs.getNode("image_height")
        if wn.empty() or hn.empty():
            raise FormatError(f"{path}: the calibration has no image_width / image_height")
        w, h = int(wn.real()), int(hn.real())
        if not (16 <= w <= 20000 and 16 <= h <= 20000):
            raise FormatError(f"{path}: implausible image size {w}x{h}")
        for name, K in (("M1", M1), ("M2", M2)):
            if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
                raise FormatError(f"{path}: the principal point of {name} lies outside the {w}x{h} image")

        def real(key, default=float("nan")):
            n = fs.getNode(key)
            return float(n.real()) if not n.empty() and n.isReal() or n.isInt() else default

        def string(key):
            n = fs.getNode(key)
            return n.string() if not n.empty() and n.isString() else ""

        pve = _mat(fs, "per_view_errors", None, path, required=False)
        pu = _mat(fs, "pairs_used", None, path, required=False)
        options = {}
        on = fs.getNode("options")
        if not on.empty() and on.isMap():
            for k in on.keys():
                options[k] = _parse_option(on.getNode(k).string())
        std = {}
        sn = fs.getNode("std")
        if not sn.empty() and sn.isMap():
            for k in sn.keys():
                std[k.replace("_", ".", 1)] = float(sn.getNode(k).real())
        sq = real("square_size")
        calib = StereoCalibration(
            CameraIntrinsics(M1, D1, (w, h)),
            CameraIntrinsics(M2, D2, (w, h)),
            R,
            T,
            rms=real("rms"),
            per_view_errors=None if pve is None else pve.reshape(-1, 2),
            pairs_used=() if pu is None else tuple(int(v) for v in pu.ravel()),
            square_size_mm=sq if sq > 0 else float("nan"),
            board=string("board"),
            options=options,
            std=std,
            created=string("created"),
        ).with_essential()
        alpha = real("alpha", float(options.get("alpha", 0.0) or 0.0))
    except (cv2.error, SystemError, TypeError, ValueError) as e:
        raise FormatError(f"{path} is damaged ({str(e).strip().splitlines()[-1][:120]})") from None
    # The rectification is recomputed from the calibration so that it always matches it.
    try:
        geom = stereo_rectify(calib, alpha if -1 <= alpha <= 1 else 0.0)
    except cv2.error as e:
        raise FormatError(
            f"{path}: the calibration cannot be rectified ({str(e).strip().splitlines()[-1][:120]})"
        ) from None
    # absurd but finite numbers (a distortion coefficient of -1e18, say) rectify to inf/NaN
    if not all(np.all(np.isfinite(m)) for m in (geom.R1, geom.R2, geom.P1, geom.P2, geom.Q)):
        raise FormatError(
            f"{path}: the calibration rectifies to non-finite matrices (implausible distortion "
            "coefficients or camera matrices?)"
        )
    return calib, geom


def _parse_option(s: str):
    if s in ("True", "False"):
        return s == "True"
    try:
        return float(s) if any(c in s for c in ".e") else int(s)
    except ValueError:
        return s


# -- ROS camera_info ----------------------------------------------------------------------------
def _ros_model(D: np.ndarray) -> str:
    return "rational_polynomial" if D.size >= 8 else "plumb_bob"


def ros_camera_info(calib: StereoCalibration, geom: RectifyGeometry, side: str, name: str = "") -> dict:
    cam = calib.left if side == "left" else calib.right
    R = geom.R1 if side == "left" else geom.R2
    P = geom.P1 if side == "left" else geom.P2
    D = cam.D.ravel()
    if D.size not in (5, 8):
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
        "distortion_model": _ros_model(D),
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


class _NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that refuses anchors and aliases (no billion-laughs expansion)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            raise FormatError("YAML aliases are not allowed (&name / *name)")
        return super().compose_node(parent, index)


class _CalibYamlLoader(_NoAliasLoader):
    """Safe YAML with OpenCV's !!opencv-matrix tag and no aliases."""


def _construct_matrix(loader, node):
    m = loader.construct_mapping(node, deep=True)
    return _matrix(m.get("rows"), m.get("cols"), m.get("data") or [], "calibration file")


_CalibYamlLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _construct_matrix)


def read_ros_camera_info(path: str | Path) -> dict:
    text = _read_text(path, "ROS camera_info file")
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
    return {
        "size": (w, h),
        "K": K,
        "D": D,
        "R": R,
        "P": P,
        "model": data.get("distortion_model", ""),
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
    calib = StereoCalibration(
        CameraIntrinsics(a["K"], a["D"], a["size"]),
        CameraIntrinsics(b["K"], b["D"], b["size"]),
        R,
        T,
        created="imported from ROS camera_info",
    ).with_essential()
    return calib, notes


# -- PFM -----------------------------------------------------------------------------------
def write_pfm(path: str | Path, image: np.ndarray) -> Path:
    """Write a float32 image as PFM (little-endian, rows bottom-to-top); NaN is written as +inf
    (Middlebury's 'unknown')."""
    a = np.asarray(image, np.float32)
    if a.ndim == 3 and a.shape[2] == 3:
        header = "PF"
    elif a.ndim == 2:
        header = "Pf"
    else:
        raise FormatError("PFM holds one or three channels")
    a = np.where(np.isnan(a), np.float32(np.inf), a)
    h, w = a.shape[:2]
    body = np.flipud(a).astype("<f4").tobytes()
    return atomic_write_bytes(path, f"{header}\n{w} {h}\n-1\n".encode("ascii") + body)


def read_pfm(path: str | Path) -> np.ndarray:
    """Read PFM into top-to-bottom float32 rows (inf kept as inf)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    return parse_pfm(data, str(path))


_PFM_HEADER = re.compile(rb"\A(P[Ff])\s+(\d+)\s+(\d+)\s+([-+]?[0-9.eE+-]+)\s")


def parse_pfm(data: bytes, name: str = "PFM data") -> np.ndarray:
    m = _PFM_HEADER.match(data[:256])
    if not m:
        raise FormatError(f"{name} is not a PFM file (bad header)")
    channels = 3 if m[1] == b"PF" else 1
    w, h = int(m[2]), int(m[3])
    try:
        scale = float(m[4])
    except ValueError:
        raise FormatError(f"{name}: bad PFM scale") from None
    if w <= 0 or h <= 0 or w > 100000 or h > 100000 or scale == 0 or not math.isfinite(scale):
        raise FormatError(f"{name}: implausible PFM header ({w}x{h}, scale {scale})")
    need = w * h * channels * 4
    body = data[m.end() : m.end() + need]
    if len(body) < need:
        raise FormatError(f"{name}: PFM data is short ({len(body)} of {need} bytes)")
    a = np.frombuffer(body, dtype="<f4" if scale < 0 else ">f4").astype(np.float32)
    a = a.reshape((h, w, 3) if channels == 3 else (h, w))
    return np.ascontiguousarray(np.flipud(a))


# -- images ---------------------------------------------------------------------------------
def write_depth_png(path: str | Path, depth_mm: np.ndarray) -> Path:
    """16-bit PNG, millimetres, 0 = invalid (depths beyond 65.535 m are invalid too)."""
    d = np.asarray(depth_mm, np.float64)
    ok = np.isfinite(d) & (d > 0) & (d < 65535.5)
    out = np.zeros(d.shape, np.uint16)
    out[ok] = np.rint(d[ok]).astype(np.uint16)
    return atomic_write_image(path, out)


def read_depth_png(path: str | Path) -> np.ndarray:
    from stereorig.core.sources import read_image

    img = read_image(path, cv2.IMREAD_UNCHANGED)
    if img.dtype != np.uint16 or img.ndim != 2:
        raise FormatError(f"{path} is not a 16-bit depth PNG")
    d = img.astype(np.float32)
    d[img == 0] = np.nan
    return d


_LUTS: dict[str, np.ndarray] = {}

# Disparity colour maps by name (the GUI's and the command line's choice). "grey" runs from dark
# grey (near) ... to white; invalid pixels stay black in every map so they never read as a value.
COLOUR_MAPS = {
    "turbo": cv2.COLORMAP_TURBO,
    "jet": cv2.COLORMAP_JET,
    "viridis": cv2.COLORMAP_VIRIDIS,
    "inferno": cv2.COLORMAP_INFERNO,
    "magma": cv2.COLORMAP_MAGMA,
    "grey": None,
}


def colour_lut(cmap: str = "turbo") -> np.ndarray:
    """256-entry BGR table: entry 0 is black (invalid), 1..255 the colour map."""
    if cmap not in COLOUR_MAPS:
        raise FormatError(f"unknown colour map '{cmap}' (use {', '.join(COLOUR_MAPS)})")
    if cmap not in _LUTS:
        lut = np.zeros((256, 1, 3), np.uint8)
        if COLOUR_MAPS[cmap] is None:
            lut[1:] = np.linspace(48, 255, 255).astype(np.uint8).reshape(-1, 1, 1)
        else:
            ramp = np.linspace(0, 255, 255).astype(np.uint8).reshape(-1, 1)
            lut[1:] = cv2.applyColorMap(ramp, COLOUR_MAPS[cmap])
        _LUTS[cmap] = lut
    return _LUTS[cmap]


def auto_range(disp: np.ndarray) -> tuple[float, float]:
    """1st and 99th percentile of the valid disparities (a subsample, for speed)."""
    v = disp[::4, ::4]
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(v, [1, 99])
    return float(lo), float(max(hi, lo + 1e-3))


def colourise(
    disp: np.ndarray, dmin: float | None = None, dmax: float | None = None, cmap: str = "turbo"
) -> np.ndarray:
    """BGR colour image of a disparity map; invalid (NaN) pixels black, values outside the range
    clamp to its ends. The range is automatic where not given."""
    if dmin is None or dmax is None:
        lo, hi = auto_range(disp)
        dmin = lo if dmin is None else dmin
        dmax = hi if dmax is None else dmax
    alpha = 254.0 / max(1e-6, dmax - dmin)
    work = np.clip(disp, dmin, dmax)  # NaN stays NaN
    cv2.patchNaNs(work, dmin - 1.0 / alpha)  # below the range: maps to entry 0 (black)
    u8 = cv2.convertScaleAbs(work, alpha=alpha, beta=1.0 - dmin * alpha)
    return cv2.applyColorMap(u8, colour_lut(cmap))


# -- point clouds ----------------------------------------------------------------------------
def write_ply(path: str | Path, xyz: np.ndarray, rgb: np.ndarray | None = None, binary: bool = True) -> Path:
    """PLY with float32 x y z (metres) and uchar red green blue; binary little-endian or ASCII."""
    from plyfile import PlyData, PlyElement

    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    dt = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    if rgb is not None:
        dt += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    v = np.empty(len(xyz), dtype=dt)
    v["x"], v["y"], v["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        rgb = np.asarray(rgb, np.uint8).reshape(-1, 3)
        v["red"], v["green"], v["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    el = PlyElement.describe(v, "vertex")
    buf = io.BytesIO()
    PlyData([el], text=not binary, byte_order="<", comments=["stereorig point cloud, metres"]).write(buf)
    return atomic_write_bytes(path, buf.getvalue())


def read_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    from plyfile import PlyData

    try:
        with open(path, "rb") as f:
            ply = PlyData.read(f)
        v = ply["vertex"].data
        xyz = np.stack([v["x"], v["y"], v["z"]], -1).astype(np.float32)
        rgb = None
        if all(c in v.dtype.names for c in ("red", "green", "blue")):
            rgb = np.stack([v["red"], v["green"], v["blue"]], -1).astype(np.uint8)
    except FileNotFoundError:
        raise FormatError(f"no PLY file at {path}") from None
    except (KeyError, ValueError, TypeError, EOFError, OSError, IndexError) as e:
        raise FormatError(f"{path} is not a readable PLY point cloud ({e})") from None
    except Exception as e:  # plyfile raises its own PlyParseError/PlyHeaderParseError
        if type(e).__module__.startswith("plyfile"):
            raise FormatError(f"{path} is not a readable PLY point cloud ({e})") from None
        raise
    return xyz, rgb


def write_pcd(path: str | Path, xyz: np.ndarray, rgb: np.ndarray | None = None, binary: bool = True) -> Path:
    """PCL's PCD v0.7 with x y z (metres) and packed rgb."""
    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    n = len(xyz)
    fields = "x y z" + (" rgb" if rgb is not None else "")
    count = 4 if rgb is not None else 3
    header = (
        "# .PCD v0.7 - Point Cloud Data file format (stereorig, metres)\nVERSION 0.7\n"
        f"FIELDS {fields}\nSIZE {' '.join(['4'] * count)}\n"
        f"TYPE {' '.join(['F'] * 3 + (['U'] if rgb is not None else []))}\n"
        f"COUNT {' '.join(['1'] * count)}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        f"DATA {'binary' if binary else 'ascii'}\n"
    )
    if rgb is not None:
        c = np.asarray(rgb, np.uint32).reshape(-1, 3)
        packed = (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]
    if binary:
        if rgb is None:
            body = xyz.astype("<f4").tobytes()
        else:
            rec = np.empty(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
            rec["x"], rec["y"], rec["z"], rec["rgb"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], packed
            body = rec.tobytes()
        return atomic_write_bytes(path, header.encode("ascii") + body)
    lines = io.StringIO()
    for i in range(n):
        lines.write(f"{xyz[i, 0]:.6f} {xyz[i, 1]:.6f} {xyz[i, 2]:.6f}")
        lines.write(f" {int(packed[i])}\n" if rgb is not None else "\n")
    return atomic_write_text(path, header + lines.getvalue())


def read_pcd(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read the PCD files write_pcd produces (x y z [rgb], ascii or binary)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    end = data.find(b"\nDATA ")
    if end < 0:
        raise FormatError(f"{path} is not a PCD file (no DATA line)")
    nl = data.find(b"\n", end + 1)
    header = data[:nl].decode("ascii", "replace")
    kv = {
        ln.split(" ", 1)[0]: ln.split(" ", 1)[1]
        for ln in header.splitlines()
        if " " in ln and not ln.startswith("#")
    }
    fields = kv.get("FIELDS", "").split()
    try:
        n = int(kv["POINTS"])
    except (KeyError, ValueError):
        raise FormatError(f"{path}: PCD header without a valid POINTS") from None
    if n < 0 or n > 500_000_000 or fields[:3] != ["x", "y", "z"]:
        raise FormatError(f"{path}: unsupported PCD header (fields {fields}, {n} points)")
    has_rgb = "rgb" in fields
    body = data[nl + 1 :]
    if kv["DATA"].strip() == "binary":
        dt = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")] + ([("rgb", "<u4")] if has_rgb else [])
        if len(body) < n * np.dtype(dt).itemsize or n < 0:
            raise FormatError(f"{path}: PCD data is short")
        rec = np.frombuffer(body[: n * np.dtype(dt).itemsize], dtype=dt)
        xyz = np.stack([rec["x"], rec["y"], rec["z"]], -1)
        packed = rec["rgb"] if has_rgb else None
    else:
        try:
            arr = np.loadtxt(io.StringIO(body.decode("ascii")), ndmin=2)
        except (ValueError, UnicodeDecodeError) as e:
            raise FormatError(f"{path}: PCD data is damaged ({e})") from None
        if arr.shape[0] != n or arr.shape[1] < 3 + has_rgb:
            raise FormatError(f"{path}: PCD says {n} points but holds {arr.shape[0]}")
        xyz = arr[:, :3].astype(np.float32)
        packed = arr[:, 3].astype(np.uint32) if has_rgb else None
    rgb = None
    if packed is not None:
        rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], -1).astype(np.uint8)
    return xyz.astype(np.float32), rgb


# -- Middlebury calib.txt ---------------------------------------------------------------------
def read_middlebury_calib(path: str | Path) -> dict:
    """Parse Middlebury 2014 calib.txt (accepts 'key=value' and 'key = value'). Returns cam0 and
    cam1 (3x3), doffs, baseline (mm), width, height, ndisp, vmin, vmax where present."""
    text = _read_text(path, "Middlebury calib.txt")
    out: dict = {}
    for line in text.splitlines():
        if "=" not in line:
            continue
        key, _, val = (s.strip() for s in line.partition("="))
        if key in ("cam0", "cam1"):
            rows = [r.split() for r in val.strip("[] ").split(";")]
            try:
                m = np.array([[float(v) for v in r] for r in rows])
            except ValueError:
                raise FormatError(f"{path}: cannot read {key}") from None
            if m.shape != (3, 3):
                raise FormatError(f"{path}: {key} should be a 3x3 matrix")
            out[key] = m
        else:
            try:
                num = float(val)
            except ValueError:
                continue
            out[key] = int(num) if key in ("width", "height", "ndisp", "isint") else num
    for k in ("cam0", "cam1", "baseline", "doffs"):
        if k not in out:
            raise FormatError(f"{path}: calib.txt has no '{k}'")
    return out


# -- what is this file? ------------------------------------------------------------------------
def describe_file(path: str | Path) -> dict:
    """Read a file with the reader its type calls for and summarise it; FormatError (or
    SessionError / SourceError) with a clear sentence when it cannot be read."""
    from stereorig.core.session import MANIFEST, Session
    from stereorig.core.sources import IMAGE_EXTS, read_image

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
        text = _read_text(path, "calibration or camera_info file")
        if "camera_matrix" in text and "M1" not in text:
            d = read_ros_camera_info(path)
            return {
                "type": "ros camera_info",
                "size": list(d["size"]),
                "fx": float(d["K"][0, 0]),
                "distortion_model": d["model"],
                "tx": float(d["P"][0, 3]),
            }
        c, g = load_calibration(path)
        return {
            "type": "stereo calibration",
            "size": list(c.image_size),
            "rms": c.rms,
            "baseline_mm": c.baseline_mm,
            "fx_left": c.left.fx,
            "fx_right": c.right.fx,
            "epipolar_rectified_focal_px": g.focal_px,
        }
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
    if ext in IMAGE_EXTS:
        img = read_image(path, cv2.IMREAD_UNCHANGED)
        return {
            "type": "image",
            "size": [img.shape[1], img.shape[0]],
            "channels": 1 if img.ndim == 2 else img.shape[2],
            "dtype": str(img.dtype),
        }
    raise FormatError(
        f"{path}: unknown file type '{ext}' (calibration .yaml/.xml, ROS .yaml, .pfm, .ply, .pcd, images)"
    )
