"""MATLAB stereo calibrations written out field by field: the layout people save when the
``stereoParameters`` object will not load outside MATLAB, e.g.

    cameraMatrix1 = stereoParams.CameraParameters1.IntrinsicMatrix;  % (or its transpose)
    RadialDistortion1 = stereoParams.CameraParameters1.RadialDistortion; ... (and 2)
    R = stereoParams.RotationOfCamera2;  T = stereoParams.TranslationOfCamera2;
    E = stereoParams.EssentialMatrix;  F = stereoParams.FundamentalMatrix;
    save('stereoParams.mat', 'cameraMatrix1', ..., 'E', 'F')

as variables or as the fields of one struct, under the names such scripts use (cameraMatrix1,
K1, M1, IntrinsicMatrix1; RadialDistortion1 + TangentialDistortion1 or distCoeffs1 in OpenCV's
order; R / RotationOfCamera2 / Rof2; T / TranslationOfCamera2 / Tof2; E; F; ImageSize).

MATLAB's conventions are applied: a camera matrix whose last row holds the principal point is
MATLAB's IntrinsicMatrix (Kᵀ), and either way its principal point is 1-based. R written as
MATLAB's RotationOfCamera2 is OpenCV's Rᵀ (row vectors: p2 = p1·R + t); some scripts transpose
it on the way. Which one the file holds is decided by its E (then F), which do not depend on
that choice: the candidate whose [T]x R matches E wins; with neither, R follows the camera
matrices' convention (transposed with them). The decision is reported in ``notes``."""

from __future__ import annotations

import numpy as np

from stereorig.core.errors import FormatError
from stereorig.core.model import CameraIntrinsics, StereoCalibration

ALIASES = {
    "K1": ("cameraMatrix1", "K1", "M1", "IntrinsicMatrix1", "camMatrix1", "Intrinsic1"),
    "K2": ("cameraMatrix2", "K2", "M2", "IntrinsicMatrix2", "camMatrix2", "Intrinsic2"),
    "radial1": ("RadialDistortion1", "radDist1"),
    "radial2": ("RadialDistortion2", "radDist2"),
    "tangential1": ("TangentialDistortion1", "tanDist1"),
    "tangential2": ("TangentialDistortion2", "tanDist2"),
    "dist1": ("distCoeffs1", "dist1", "D1", "distortion1"),
    "dist2": ("distCoeffs2", "dist2", "D2", "distortion2"),
    "R": ("R", "RotationOfCamera2", "Rof2", "R12"),
    "T": ("T", "TranslationOfCamera2", "Tof2", "t", "T12"),
    "E": ("E", "EssentialMatrix"),
    "F": ("F", "FundamentalMatrix"),
    "size": ("ImageSize", "imageSize", "ImageSize1", "image_size"),
    "units": ("WorldUnits", "worldUnits", "units"),
}
_UNITS = {"mm": 1.0, "millimeters": 1.0, "cm": 10.0, "centimeters": 10.0, "m": 1000.0, "meters": 1000.0}
_ONE_BASED = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]])


def _lookup(d: dict) -> dict:
    """The fields of *d* under our names (first alias present, names matched without case)."""
    lower = {k.lower(): k for k in d}
    out = {}
    for ours, names in ALIASES.items():
        for n in names:
            if n.lower() in lower:
                out[ours] = d[lower[n.lower()]]
                break
    return out


def find_fields(data: dict) -> tuple[str, dict] | None:
    """Where the hand-written layout is in a loadmat() result: ('variables' or the struct's
    name, the fields found), or None. It needs both camera matrices, R and T."""
    candidates = [("variables", {k: v for k, v in data.items() if not k.startswith("__")})]
    candidates += [(k, v) for k, v in data.items() if not k.startswith("__") and isinstance(v, dict)]
    for where, d in candidates:
        f = _lookup(d)
        if all(k in f for k in ("K1", "K2", "R", "T")):
            return where, f
    return None


def _arr(f: dict, key: str, path, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(f[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise FormatError(f"{path}: '{ALIASES[key][0]}' is not numeric") from None
    if n is not None and a.size != n:
        raise FormatError(f"{path}: '{ALIASES[key][0]}' should hold {n} numbers, found {a.size}")
    if not np.all(np.isfinite(a)):
        raise FormatError(f"{path}: '{ALIASES[key][0]}' holds NaN or infinite values")
    return a


def _camera_matrix(a: np.ndarray, name: str, path) -> tuple[np.ndarray, bool]:
    """OpenCV's K (0-based) from MATLAB's, and whether the file held it transposed."""
    a = a.reshape(3, 3)
    if abs(a[0, 1]) < 1e-12 and abs(a[0, 2]) < 1e-12 and abs(a[1, 2]) < 1e-12 and abs(a[2, 2] - 1) < 1e-9:
        K, transposed = a.T.copy(), True  # [fx 0 0; s fy 0; cx cy 1]: IntrinsicMatrix
    elif abs(a[1, 0]) < 1e-12 and abs(a[2, 0]) < 1e-12 and abs(a[2, 1]) < 1e-12 and abs(a[2, 2] - 1) < 1e-9:
        K, transposed = a.copy(), False
    else:
        raise FormatError(f"{path}: '{name}' is not a camera matrix (neither K nor MATLAB's Kᵀ)")
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise FormatError(f"{path}: '{name}' has a focal length of 0 or less")
    K[0, 2] -= 1.0  # MATLAB's pixel centres are 1-based
    K[1, 2] -= 1.0
    return K, transposed


def _distortion(f: dict, i: int, path) -> np.ndarray:
    if f"radial{i}" in f:
        radial = _arr(f, f"radial{i}", path).ravel()
        tang = _arr(f, f"tangential{i}", path).ravel() if f"tangential{i}" in f else np.zeros(2)
        if radial.size not in (2, 3) or tang.size != 2:
            raise FormatError(
                f"{path}: camera {i} has {radial.size} radial / {tang.size} tangential coefficients"
            )
        return np.array([[radial[0], radial[1], tang[0], tang[1], radial[2] if radial.size == 3 else 0.0]])
    if f"dist{i}" in f:
        d = _arr(f, f"dist{i}", path).ravel()
        if d.size not in (4, 5):
            raise FormatError(
                f"{path}: '{ALIASES[f'dist{i}'][0]}' should hold 4 or 5 coefficients, found {d.size}"
            )
        return np.concatenate([d, np.zeros(5 - d.size)]).reshape(1, 5)
    return np.zeros((1, 5))


def _skew(t: np.ndarray) -> np.ndarray:
    return np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])


def _mismatch(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two homogeneous matrices are (scale and sign are arbitrary): 0 to √2."""
    a, b = a / (np.linalg.norm(a) or 1.0), b / (np.linalg.norm(b) or 1.0)
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def load_fields(path, f: dict, where: str, image_size: tuple[int, int] | None = None):
    """A StereoCalibration from the fields *f* (see find_fields); (calibration, notes)."""
    notes = []
    K1, tr1 = _camera_matrix(_arr(f, "K1", path, 9), ALIASES["K1"][0], path)
    K2, tr2 = _camera_matrix(_arr(f, "K2", path, 9), ALIASES["K2"][0], path)
    if tr1 != tr2:
        raise FormatError(f"{path}: one camera matrix is transposed and the other is not")
    notes.append(
        "camera matrices read as MATLAB's IntrinsicMatrix (Kᵀ)"
        if tr1
        else "camera matrices read as K (not transposed)"
    )
    Rf = _arr(f, "R", path, 9).reshape(3, 3)
    if abs(np.linalg.det(Rf) - 1) > 1e-3 or not np.allclose(Rf @ Rf.T, np.eye(3), atol=1e-3):
        raise FormatError(f"{path}: R is not a rotation")
    T = _arr(f, "T", path, 3).reshape(3, 1)
    units = str(f.get("units", "mm")).strip().lower()
    if units not in _UNITS:
        raise FormatError(f"{path}: unknown world units '{units}' (mm, cm or m)")
    T = T * _UNITS[units]
    # which way round R is: E (then F) decide; they are the same either way it was saved
    cands = {"MATLAB's RotationOfCamera2 (Rᵀ)": Rf.T, "OpenCV's R": Rf}
    tx = _skew(T.ravel())
    ref = None
    if "E" in f:
        E = _arr(f, "E", path, 9).reshape(3, 3)
        ref = ("E", {k: _mismatch(tx @ R, E) for k, R in cands.items()})
    elif "F" in f:
        F = _arr(f, "F", path, 9).reshape(3, 3)

        def f_of(R):  # MATLAB's F is in its 1-based pixels: A^T F_opencv A (x_opencv = A x_matlab)
            return _ONE_BASED.T @ np.linalg.inv(K2).T @ tx @ R @ np.linalg.inv(K1) @ _ONE_BASED

        ref = ("F", {k: _mismatch(f_of(R), F) for k, R in cands.items()})
    if ref is not None:
        which, err = ref
        best = min(err, key=err.get)
        other = max(err, key=err.get)
        if err[best] > 0.05:
            raise FormatError(
                f"{path}: R and T do not agree with {which} either way round (mismatch {err[best]:.3f}); "
                "the file mixes conventions"
            )
        if err[other] - err[best] < 1e-6:
            notes.append(f"R read as {best} ({which} cannot tell: the rotation is its own transpose)")
        else:
            notes.append(
                f"R read as {best}: {which} agrees with it ({err[best]:.1e} against {err[other]:.2f})"
            )
    else:
        best = "MATLAB's RotationOfCamera2 (Rᵀ)" if tr1 else "OpenCV's R"
        notes.append(f"R read as {best}, as the camera matrices are (no E or F in the file to check it)")
    R = cands[best].copy()
    if "size" in f:
        rows, cols = (int(v) for v in _arr(f, "size", path).ravel()[:2])
        size = (cols, rows)  # MATLAB: [rows cols]
    elif image_size is not None:
        size = tuple(int(v) for v in image_size)
    else:
        raise FormatError(
            f"{path} holds no ImageSize: give the image size (stereorig import-matlab --size WIDTHxHEIGHT)"
        )
    if size[0] <= 0 or size[1] <= 0:
        raise FormatError(f"{path}: an image size of {size[0]}x{size[1]}")
    left = CameraIntrinsics(K1, _distortion(f, 1, path), size)
    right = CameraIntrinsics(K2, _distortion(f, 2, path), size)
    calib = StereoCalibration(
        left, right, R, T, board="matlab", options={"source": f"matlab fields ({where})"}
    )
    return calib.with_essential(), notes


def describe_variables(data: dict) -> dict:
    """Each variable of a loadmat(simplify_cells=True) result: its shape and type, or a struct's
    fields."""
    out = {}
    for k, v in data.items():
        if k.startswith("__"):
            continue
        if isinstance(v, dict):
            out[k] = "struct (" + ", ".join(list(v)[:12]) + (", …" if len(v) > 12 else "") + ")"
        elif isinstance(v, str):
            out[k] = f"text '{v[:40]}'"
        else:
            a = np.asarray(v)
            out[k] = f"{'x'.join(str(n) for n in a.shape) or '1x1'} {a.dtype}"
    return out
