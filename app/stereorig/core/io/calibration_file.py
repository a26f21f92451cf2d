"""Stereo calibration files: OpenCV FileStorage YAML/XML with the keys of OpenCV's stereo_calib
sample (M1 D1 M2 D2 R T E F R1 R2 P1 P2 Q), T and Q in mm, plus metadata. ``lens_model`` says
how D1/D2 are read: "pinhole" (OpenCV's distortion; the default when the key is missing) or
"fisheye" (Kannala–Brandt k1..k4, for cv2.fisheye)."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import yaml

from stereorig.core.atomic import atomic_write_text
from stereorig.core.errors import FormatError
from stereorig.core.model import CameraIntrinsics, StereoCalibration
from stereorig.core.rectification import (
    RectifyGeometry,
    carry_rectification,
    rectification_of,
    stereo_rectify,
)

FORMAT_VERSION = 1
# a fisheye calibration's D1/D2 hold k1..k4, which a reader that knows only version 1 would take
# for OpenCV's k1 k2 p1 p2: such files say version 2
FISHEYE_FORMAT_VERSION = 2
MAX_TEXT_BYTES = 4 * 1024 * 1024  # calibration and camera_info files are a few kB


def read_text(path: str | Path, what: str) -> str:
    """A small text file (a calibration, a camera_info, a CSV), or FormatError with a sentence."""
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
    geom = geom or rectification_of(calib)
    calib = calib.with_essential()
    ext = ".xml" if path.suffix.lower() == ".xml" else ".yaml"
    fs = cv2.FileStorage(ext, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("format_version", FISHEYE_FORMAT_VERSION if calib.fisheye else FORMAT_VERSION)
    fs.write("generator", "stereorig")
    fs.write("created", calib.created or "")
    w, h = calib.image_size
    fs.write("image_width", int(w))
    fs.write("image_height", int(h))
    fs.write("lens_model", calib.left.model)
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
    if calib.board_warp_mm is not None:  # the board's bow (kx, ky), board units; absent: flat
        fs.write("board_warp", np.asarray(calib.board_warp_mm, np.float64).reshape(1, 2))
    fs.startWriteStruct("options", cv2.FileNode_MAP)
    for k, v in sorted(calib.options.items()):
        fs.write(k, str(v))
    fs.endWriteStruct()
    if calib.camera_settings:
        # extra keys OpenCV's readers ignore: what the cameras reported at capture
        fs.startWriteStruct("camera_settings", cv2.FileNode_MAP)
        for side in ("left", "right"):
            s = calib.camera_settings.get(side) or {}
            fs.startWriteStruct(side, cv2.FileNode_MAP)
            for k, v in s.items():
                if v is None:
                    continue  # not reported by the driver: no key, never a made-up number
                if k == "resolution":
                    fs.write(k, np.asarray(v, np.int32).reshape(1, 2))
                elif isinstance(v, bool):
                    fs.write(k, int(v))
                elif isinstance(v, str):
                    fs.write(k, v)
                else:
                    fs.write(k, float(v))
            fs.endWriteStruct()
        fs.endWriteStruct()
    if calib.std:
        fs.startWriteStruct("std", cv2.FileNode_MAP)
        for k, v in sorted(calib.std.items()):
            fs.write(k.replace(".", "_"), float(v))
        fs.endWriteStruct()
    text = fs.releaseAndGetString()
    return atomic_write_text(path, text)


STD_GROUPS = ("left", "right", "R", "T", "board")  # the prefixes of the std names ("left.fx")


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
    text = read_text(path, "calibration file")
    fs = _parse_opencv_text(text, path)
    vn = fs.getNode("format_version")
    if not vn.empty() and (vn.isInt() or vn.isReal()) and vn.real() > FISHEYE_FORMAT_VERSION:
        raise FormatError(
            f"{path} was written by a newer stereorig (format {vn.real():g}); this one reads up to "
            f"format {FISHEYE_FORMAT_VERSION}"
        )
    # files that are calibrations of another kind: say which, and what to do (they read "the
    # calibration has no 'M1' entry" even for the ROS files stereorig itself exports)
    if fs.getNode("M1").empty() and not fs.getNode("camera_matrix").empty():
        raise FormatError(
            f"{path} is a ROS camera_info file (one camera); a stereo calibration needs both: "
            "stereorig import-ros LEFT.yaml RIGHT.yaml -o calib.yaml converts the pair"
        )
    if not fs.getNode("M1").empty() and fs.getNode("R").empty() and fs.getNode("T").empty():
        raise FormatError(
            f"{path} holds the two cameras' intrinsics only (as OpenCV's intrinsics.yml); their "
            "relative pose (R, T) is missing: it is in the matching extrinsics file"
        )
    try:
        M1, M2 = _mat(fs, "M1", (3, 3), path), _mat(fs, "M2", (3, 3), path)
        _check_camera(M1, "M1", path)
        _check_camera(M2, "M2", path)
        D1, D2 = _dist(fs, "D1", path), _dist(fs, "D2", path)
        model = _lens_model(fs, path)
        if model == "fisheye" and (D1.size != 4 or D2.size != 4):
            raise FormatError(
                f"{path}: a fisheye calibration has 4 distortion coefficients per camera (k1..k4)"
            )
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
                # written with "." as "_" (left.fx -> left_fx); a name of no group keeps its own
                # "_" (baseline_mm read back as "baseline.mm", and lost its σ)
                group = k.split("_", 1)[0]
                std[k.replace("_", ".", 1) if group in STD_GROUPS else k] = float(sn.getNode(k).real())
        sq = real("square_size")
        bw = _mat(fs, "board_warp", None, path, required=False)  # files before it: none
        if bw is not None and (bw.size != 2 or not np.all(np.isfinite(bw))):
            raise FormatError(f"{path}: board_warp must be two finite numbers (kx, ky)")
        camera_settings = _read_camera_settings(fs.getNode("camera_settings"))
        calib = StereoCalibration(
            CameraIntrinsics(M1, D1, (w, h), model),
            CameraIntrinsics(M2, D2, (w, h), model),
            R,
            T,
            rms=real("rms") if real("rms") >= 0 else float("nan"),  # -1: not known (an import)
            per_view_errors=None if pve is None else pve.reshape(-1, 2),
            pairs_used=() if pu is None else tuple(int(v) for v in pu.ravel()),
            square_size_mm=sq if sq > 0 else float("nan"),
            board=string("board"),
            options=options,
            std=std,
            created=string("created"),
            camera_settings=camera_settings,
            board_warp_mm=None if bw is None else (float(bw.ravel()[0]), float(bw.ravel()[1])),
        ).with_essential()
        alpha = real("alpha", float(options.get("alpha", 0.0) or 0.0))
    except (cv2.error, SystemError, TypeError, ValueError) as e:
        raise FormatError(f"{path} is damaged ({str(e).strip().splitlines()[-1][:120]})") from None
    # The rectification is recomputed from the calibration so that it always matches it.
    try:
        geom = stereo_rectify(calib, alpha if -1 <= alpha <= 1 else 0.0)
        carry_rectification(calib, geom)  # the file's alpha: what every later user rectifies at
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


def next_version_path(path) -> Path:
    """Where a new version of the calibration at *path* goes, keeping the old one:
    calib.yaml -> calib.v2.yaml -> calib.v3.yaml ..."""
    p = Path(path)
    m = re.match(r"^(.*)\.v(\d+)$", p.stem)
    stem, n = (m.group(1), int(m.group(2)) + 1) if m else (p.stem, 2)
    while (cand := p.with_name(f"{stem}.v{n}{p.suffix}")).exists():
        n += 1
    return cand


VERSIONED_SUFFIXES = (".yaml", ".yml", ".xml")  # files a new version is saved beside


def save_next_version(old_path, calib: StereoCalibration) -> tuple[Path | None, StereoCalibration]:
    """Save *calib* — a new version of the calibration in the file *old_path* — beside it as
    its next version (the old file is kept); its options name the file it came from. Returns
    the path and the calibration as saved; (None, calib) when there is no OpenCV file to put
    it beside (no file yet, or a MATLAB .mat): it is then only in memory."""
    if old_path is None or Path(old_path).suffix.lower() not in VERSIONED_SUFFIXES:
        return None, calib
    old = Path(old_path)
    calib = replace(calib, options={**(calib.options or {}), "derived_from": old.name})
    out = next_version_path(old)
    save_calibration(out, calib)
    return out, calib


def _lens_model(fs, path) -> str:
    n = fs.getNode("lens_model")
    if n.empty():
        o = fs.getNode("options").getNode("model")  # files written before the key existed
        return "fisheye" if not o.empty() and o.string() == "fisheye" else "pinhole"
    model = n.string() if n.isString() else ""
    if model not in ("pinhole", "fisheye"):
        raise FormatError(f"{path}: unknown lens_model '{model}' (pinhole or fisheye)")
    return model


def _read_camera_settings(node):
    """The camera_settings map (see save_calibration), or None."""
    from stereorig.core.camera_settings import clean

    if node.empty() or not node.isMap():
        return None
    out = {}
    for side in ("left", "right"):
        n = node.getNode(side)
        d = {}
        if not n.empty() and n.isMap():
            for k in n.keys():
                v = n.getNode(k)
                if k == "resolution":
                    m = v.mat()
                    d[k] = [int(x) for x in np.asarray(m).ravel()[:2]] if m is not None else None
                elif v.isInt() or v.isReal():
                    d[k] = v.real()
                elif v.isString():
                    d[k] = v.string()
        for k in ("autofocus", "auto_white_balance"):
            if isinstance(d.get(k), float):
                d[k] = bool(d[k])
        out[side] = clean(d)
    return out


def _parse_option(s: str):
    if s in ("True", "False"):
        return s == "True"
    try:
        return float(s) if any(c in s for c in ".e") else int(s)
    except ValueError:
        return s
