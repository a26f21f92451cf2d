"""MATLAB's stereo calibrations, both ways: a ``stereoParameters`` saved as a struct
(``s = toStruct(stereoParams); save('stereo.mat', 's')``), read and written with scipy.io (no
code is run when a .mat file is read; MATLAB's v7.3 HDF5 files are not read). The fields
written out by hand (cameraMatrix1/2, RadialDistortion1/2, ..., R, T, E, F) are read too: see
matlab_fields.

MATLAB writes points as row vectors, so its matrices are transposed relative to OpenCV's:
``IntrinsicMatrix`` = Kᵀ (newer releases also store ``K`` as is), ``RotationOfCamera2`` = Rᵀ,
``TranslationOfCamera2`` = Tᵀ (world units: the board's, millimetres here); the principal point
is 1-based (OpenCV's cx = MATLAB's cx − 1); ``ImageSize`` is [rows cols];
``RadialDistortion`` holds k1 k2 (k3), ``TangentialDistortion`` p1 p2."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereorig.core.atomic import atomic_write_with
from stereorig.core.errors import FormatError
from stereorig.core.model import CameraIntrinsics, StereoCalibration

MAX_MAT_BYTES = 64 * 1024 * 1024
_ONE_BASED = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]])  # x_opencv = A x_matlab


def _scipy_io():
    try:
        import scipy.io
    except ImportError:  # pragma: no cover - depends on the install
        raise FormatError(
            "MATLAB .mat files need scipy: pip install 'stereorig[matlab]' (or pip install scipy)"
        ) from None
    return scipy.io


def _num(d: dict, key: str, path, shape=None) -> np.ndarray:
    if key not in d:
        raise FormatError(f"{path}: the MATLAB struct has no '{key}'")
    try:
        a = np.asarray(d[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise FormatError(f"{path}: '{key}' is not numeric") from None
    if shape is not None and a.size != int(np.prod(shape)):
        raise FormatError(f"{path}: '{key}' should hold {int(np.prod(shape))} numbers, found {a.size}")
    if not np.all(np.isfinite(a)):
        raise FormatError(f"{path}: '{key}' holds NaN or infinite values")
    return a.reshape(shape) if shape is not None else a.ravel()


def _camera(cp, name: str, path) -> CameraIntrinsics:
    if not isinstance(cp, dict):
        raise FormatError(f"{path}: '{name}' is not a struct")
    if "K" in cp:
        K = _num(cp, "K", path, (3, 3)).copy()
    else:
        K = _num(cp, "IntrinsicMatrix", path, (3, 3)).T.copy()
    K[0, 2] -= 1.0  # MATLAB's pixel centres are 1-based
    K[1, 2] -= 1.0
    if K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-9:
        raise FormatError(f"{path}: {name} is not a camera matrix")
    radial = _num(cp, "RadialDistortion", path)
    tangential = _num(cp, "TangentialDistortion", path) if "TangentialDistortion" in cp else np.zeros(2)
    if radial.size not in (2, 3) or tangential.size != 2:
        raise FormatError(
            f"{path}: {name} has {radial.size} radial / {tangential.size} tangential coefficients"
        )
    k3 = radial[2] if radial.size == 3 else 0.0
    D = np.array([[radial[0], radial[1], tangential[0], tangential[1], k3]])
    rows, cols = (int(v) for v in _num(cp, "ImageSize", path, (2,)))
    if rows <= 0 or cols <= 0:
        raise FormatError(f"{path}: {name} has an image size of {rows}x{cols}")
    return CameraIntrinsics(K, D, (cols, rows))


def _loadmat(path: Path) -> dict:
    sio = _scipy_io()
    try:
        if path.stat().st_size > MAX_MAT_BYTES:
            raise FormatError(f"{path} is too large to be a stereo calibration")
        return sio.loadmat(str(path), simplify_cells=True)
    except FormatError:
        raise
    except FileNotFoundError:
        raise FormatError(f"no file at {path}") from None
    except NotImplementedError:
        raise FormatError(f"{path} is a MATLAB v7.3 (HDF5) file: save it with save(..., '-v7')") from None
    except Exception as e:
        raise FormatError(f"{path} is not a readable MATLAB .mat file ({e})") from None


def _struct(data: dict):
    structs = [(k, v) for k, v in data.items() if not k.startswith("__") and isinstance(v, dict)]
    return next(((k, v) for k, v in structs if "CameraParameters1" in v), None)


def load_matlab(path: str | Path, image_size: tuple[int, int] | None = None) -> StereoCalibration:
    """A stereo calibration from a MATLAB .mat file: a ``toStruct(stereoParameters)`` struct or
    the fields written out by hand (see matlab_fields)."""
    return read_matlab(path, image_size)[0]


def read_matlab(path: str | Path, image_size: tuple[int, int] | None = None):
    """(calibration, layout, notes) from a MATLAB .mat file; *image_size* (w, h) for a hand-
    written layout without ImageSize."""
    from stereorig.core.io import matlab_fields

    path = Path(path)
    data = _loadmat(path)
    found = _struct(data)
    if found is not None:
        return _from_struct(path, found[1]), f"stereoParameters struct '{found[0]}'", []
    fields = matlab_fields.find_fields(data)
    if fields is None:
        names = ", ".join(k for k in data if not k.startswith("__")) or "nothing"
        raise FormatError(
            f"{path} holds no stereo calibration: neither a stereoParameters struct (CameraParameters1/2) "
            f"nor cameraMatrix1/2, R and T (it holds {names})"
        )
    calib, notes = matlab_fields.load_fields(path, fields[1], fields[0], image_size)
    return calib, f"MATLAB fields written out ({fields[0]})", notes


def describe_mat(path: str | Path) -> dict:
    """What a .mat file holds: its variables and the calibration layout recognised, if any."""
    from stereorig.core.io import matlab_fields

    path = Path(path)
    data = _loadmat(path)
    out: dict = {"type": "MATLAB .mat", "variables": matlab_fields.describe_variables(data)}
    try:
        calib, layout, notes = read_matlab(path)
    except FormatError as e:
        out["layout"] = None
        out["not a calibration"] = str(e).replace(f"{path}", "the file", 1)
        return out
    out.update(
        layout=layout,
        size=list(calib.image_size),
        baseline_mm=calib.baseline_mm,
        fx_left=calib.left.fx,
        fx_right=calib.right.fx,
    )
    if notes:
        out["read as"] = notes
    return out


def _from_struct(path: Path, s: dict) -> StereoCalibration:
    left = _camera(s["CameraParameters1"], "CameraParameters1", path)
    right = _camera(s.get("CameraParameters2"), "CameraParameters2", path)
    if left.size != right.size:
        raise FormatError(f"{path}: the two cameras have different image sizes")
    R = _num(s, "RotationOfCamera2", path, (3, 3)).T.copy()
    if abs(np.linalg.det(R) - 1) > 1e-3 or not np.allclose(R @ R.T, np.eye(3), atol=1e-3):
        raise FormatError(f"{path}: RotationOfCamera2 is not a rotation")
    T = _num(s, "TranslationOfCamera2", path, (3,)).reshape(3, 1)
    units = str(s.get("WorldUnits", s["CameraParameters1"].get("WorldUnits", "mm")))
    scale = {"mm": 1.0, "millimeters": 1.0, "cm": 10.0, "centimeters": 10.0, "m": 1000.0, "meters": 1000.0}
    if units.lower() not in scale:
        raise FormatError(f"{path}: unknown world units '{units}' (mm, cm or m)")
    T = T * scale[units.lower()]
    return StereoCalibration(left, right, R, T, board="matlab", options={"source": "matlab"}).with_essential()


def _camera_struct(c: CameraIntrinsics) -> dict:
    if c.fisheye:
        raise FormatError(
            "MATLAB's stereoParameters has no Kannala–Brandt fisheye model (its fisheye is "
            "Scaramuzza's): export a fisheye calibration as OpenCV YAML or ROS camera_info"
        )
    K = np.asarray(c.K, float).copy()
    K[0, 2] += 1.0
    K[1, 2] += 1.0
    d = np.asarray(c.D, float).ravel()
    d = np.concatenate([d, np.zeros(max(0, 5 - d.size))])
    if np.any(np.abs(d[5:]) > 0):
        raise FormatError("MATLAB's camera model has no rational distortion terms: export a radial model")
    return {
        "K": K,
        "IntrinsicMatrix": K.T,
        "RadialDistortion": np.array([d[0], d[1], d[4]]),
        "TangentialDistortion": np.array([d[2], d[3]]),
        "ImageSize": np.array([c.size[1], c.size[0]], float),
        "WorldUnits": "mm",
        "NumRadialDistortionCoefficients": 3.0,
        "EstimateTangentialDistortion": True,
        "EstimateSkew": False,
    }


def save_matlab(path: str | Path, calib: StereoCalibration, name: str = "stereoParams") -> Path:
    """Write *calib* as MATLAB's ``toStruct(stereoParameters)`` layout (load it with
    ``s = load('file.mat'); stereoParams = stereoParameters(s.stereoParams)``)."""
    sio = _scipy_io()
    c = calib.with_essential()
    struct = {
        "CameraParameters1": _camera_struct(c.left),
        "CameraParameters2": _camera_struct(c.right),
        "RotationOfCamera2": np.asarray(c.R, float).T,
        "TranslationOfCamera2": np.asarray(c.T, float).reshape(1, 3),
        # MATLAB relates the points as [p2 1] * F * [p1 1]' = 0, OpenCV's relation, but in 1-based
        # pixels: F is moved by the half-pixel shift A (x_opencv = A x_matlab); E has no pixels
        "FundamentalMatrix": _ONE_BASED.T @ np.asarray(c.F, float) @ _ONE_BASED,
        "EssentialMatrix": np.asarray(c.E, float),
        "WorldUnits": "mm",
        "Version": "stereorig",
    }
    return atomic_write_with(path, lambda f: sio.savemat(f, {name: struct}, do_compression=True))
