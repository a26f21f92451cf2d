"""Stereo calibration as a pure function of stored corner observations and options.

``detect_pairs`` finds the board in image pairs (the slow part, done once); ``calibrate`` turns
the observations into a calibration (per camera, then stereo). Both are job generators (see
``stereorig.core.jobs``): they yield progress and can be cancelled between steps.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from stereorig.core import lens
from stereorig.core.calibrate.boards import BoardSpec

# the observations and the verdict have their own modules; their names are read from here too
from stereorig.core.calibrate.observations import (  # noqa: E402, F401
    MIN_COMMON_CORNERS,
    Observations,
    PairObservation,
    Rejected,
    detect_pairs,
    observe_pair,
)
from stereorig.core.calibrate.verdict import COVERAGE_TIPS, Verdict, verdict  # noqa: E402, F401
from stereorig.core.errors import CalibrationError, RigLayoutError
from stereorig.core.io.images import SAME_IMAGES
from stereorig.core.jobs import Progress
from stereorig.core.model import CameraIntrinsics, StereoCalibration
from stereorig.core.rectification import RectifyGeometry, carry_rectification, epipolar_errors, stereo_rectify

MIN_PAIRS = 3
MODELS = ("radial2", "radial3", "rational", "fisheye")
_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-9)
# an estimate while capturing ("enough samples?"): a few iterations, the solution to ~1e-6
QUICK_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 30, 1e-6)


@dataclass(frozen=True)
class CalibOptions:
    model: str = "radial3"  # radial2 | radial3 | rational | fisheye (Kannala–Brandt, cv2.fisheye)
    tangential: bool = True
    fix_principal_point: bool = False
    fix_aspect_ratio: bool = False
    alpha: float = 0.0  # rectification: 0 = valid pixels only, 1 = all pixels
    joint: bool = True  # refine the intrinsics in the stereo step (else keep per-camera ones)
    board_warp: bool = True  # solve the board's bow (kx, ky) with the rig (board_warp.py)
    exclude: frozenset = frozenset()

    def __post_init__(self):
        if self.model not in MODELS:
            raise CalibrationError(f"unknown lens model '{self.model}' (use {', '.join(MODELS)})")
        if self.model == "fisheye" and self.fix_principal_point and self.joint:
            # cv2.fisheye.stereoCalibrate ignores CALIB_FIX_PRINCIPAL_POINT: keep the per-camera
            # intrinsics (whose principal points were fixed) instead of letting it move them
            object.__setattr__(self, "joint", False)
        if self.model == "fisheye" and self.fix_aspect_ratio:
            raise CalibrationError(
                "the fisheye model cannot fix the aspect ratio (fx and fy are both estimated)"
            )
        if not -1.0 <= self.alpha <= 1.0:
            raise CalibrationError("the rectification alpha must be between 0 and 1 (or -1)")

    @property
    def fisheye(self) -> bool:
        return self.model == "fisheye"

    def flags(self) -> int:
        if self.fisheye:  # cv2.fisheye's own flags; it has no tangential terms or aspect ratio
            f = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
            if self.fix_principal_point:
                f |= cv2.fisheye.CALIB_FIX_PRINCIPAL_POINT
            return f
        f = 0
        if self.model == "radial2":
            f |= cv2.CALIB_FIX_K3
        elif self.model == "rational":
            f |= cv2.CALIB_RATIONAL_MODEL
        if not self.tangential:
            f |= cv2.CALIB_ZERO_TANGENT_DIST
        if self.fix_principal_point:
            f |= cv2.CALIB_FIX_PRINCIPAL_POINT
        if self.fix_aspect_ratio:
            f |= cv2.CALIB_FIX_ASPECT_RATIO
        return f

    @classmethod
    def of(cls, calib) -> CalibOptions:
        """The options *calib* was solved with (its ``options``), to solve again alike: the
        defaults for its lens when it has none (a synthetic truth, an import) or when they are not
        this version's; the defaults without a calibration."""
        if calib is None:
            return cls()
        o = calib.options or {}
        model = "fisheye" if calib.fisheye else "radial3"
        kw = {
            k: o[k]
            for k in ("tangential", "fix_principal_point", "fix_aspect_ratio", "alpha", "joint", "board_warp")
            if k in o
        }
        try:
            return cls(model=str(o.get("model", model)), **kw)
        except (CalibrationError, TypeError, ValueError):
            return cls(model=model)

    def as_dict(self) -> dict:
        return {
            "model": self.model,
            "tangential": self.tangential,
            "fix_principal_point": self.fix_principal_point,
            "fix_aspect_ratio": self.fix_aspect_ratio,
            "alpha": self.alpha,
            "joint": self.joint,
            "board_warp": self.board_warp,
        }


@dataclass(frozen=True)
class CalibrationResult:
    calibration: StereoCalibration
    rectification: RectifyGeometry
    epipolar_rms_px: float
    epipolar_max_px: float
    per_pair_epipolar_px: np.ndarray  # RMS per used pair
    observations: Observations
    left_rms: float = float("nan")  # per-camera calibrations, before the stereo step
    right_rms: float = float("nan")
    notes: tuple[str, ...] = field(default_factory=tuple)
    rvecs: tuple = ()  # board pose in the left camera per used pair (Rodrigues, mm)
    tvecs: tuple = ()

    @property
    def board_warp(self) -> tuple[float, float] | None:
        """The board's bow (kx, ky, board units) solved with the rig, or None (flat)."""
        return self.calibration.board_warp_mm

    def object_points(self) -> np.ndarray:
        """The board's corners (N, 3, float64) as solved: on its bowed surface, or flat."""
        from stereorig.core.calibrate.board_warp import warped_points

        return warped_points(self.observations.board, self.board_warp)

    def used_pairs(self) -> list[PairObservation]:
        used = set(self.calibration.pairs_used)
        return [p for p in self.observations.pairs if p.index in used]

    def residuals(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per used pair: observed minus reprojected corners (N, 2) in the left and right view."""
        c = self.calibration
        obj = self.object_points()
        out = []
        for p, rv, tv in zip(self.used_pairs(), self.rvecs, self.tvecs):
            pl, pr = _reproject(c, obj[p.ids], rv, tv)
            out.append((p.left - pl, p.right - pr))
        return out

    def board_corners_3d(self) -> list[np.ndarray]:
        """The board's outline (4, 3) in the left camera frame (mm) for every used pair."""
        w, h = self.observations.board.size_mm
        quad = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], float)
        out = []
        for rv, tv in zip(self.rvecs, self.tvecs):
            R, _ = cv2.Rodrigues(rv)
            out.append(quad @ R.T + np.asarray(tv).reshape(1, 3))
        return out

    def summary(self) -> dict:
        c = self.calibration
        cams = {}
        for side, cam in (("left", c.left), ("right", c.right)):
            cams[side] = {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy}
        return {
            "rms": c.rms,
            "lens_model": c.left.model,
            "pairs_used": list(c.pairs_used),
            "pairs_rejected": [
                {"index": r.index, "name": r.name, "reason": r.reason} for r in self.observations.rejected
            ],
            "baseline_mm": c.baseline_mm,
            "epipolar_error_px": self.epipolar_rms_px,
            "epipolar_max_px": self.epipolar_max_px,
            "per_view_errors": np.asarray(c.per_view_errors).tolist(),
            "rotation_deg": list(c.rotation_angles_deg()),
            "T_mm": np.asarray(c.T).ravel().tolist(),
            **cams,
            # the board's bow (board units; null: solved flat) and its σ
            "board_warp_mm": None if c.board_warp_mm is None else [float(v) for v in c.board_warp_mm],
            "board_warp_std_mm": (
                None
                if c.board_warp_mm is None or "board.kx_mm" not in c.std
                else [float(c.std["board.kx_mm"]), float(c.std["board.ky_mm"])]
            ),
        }


def _reproject(c: StereoCalibration, pts, rv, tv):
    """The board points *pts* at pose (rv, tv) in the left camera, in both raw views."""
    pl = lens.project(c.left, pts, rv, tv)
    Rl, _ = cv2.Rodrigues(np.asarray(rv, float))
    rr, _ = cv2.Rodrigues(c.R @ Rl)
    tr = c.R @ np.asarray(tv, float).reshape(3) + np.asarray(c.T, float).reshape(3)
    return pl, lens.project(c.right, pts, rr, tr)


# -- calibration ---------------------------------------------------------------------------
def _check_finite(name: str, *arrays):
    for a in arrays:
        if a is None or not np.all(np.isfinite(np.asarray(a, float))):
            raise CalibrationError(f"the {name} solution did not converge (non-finite values)")


def _intrinsic_std(std: np.ndarray, n_dist: int) -> dict:
    s = np.asarray(std, float).ravel()
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
    return {n: float(s[i]) for i, n in enumerate(names[: 4 + n_dist]) if i < len(s)}


def _pinhole_names(std: dict, fisheye: bool) -> dict:
    """covariance.intrinsic_std names the distortion terms k1, k2, … in order (the fisheye's);
    a pinhole camera's are k1, k2, p1, p2, k3, … as OpenCV orders them."""
    if fisheye:
        return dict(std)
    names = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
    out = {}
    for key, v in std.items():
        side, name = key.split(".", 1)
        if name.startswith("k") and name[1:].isdigit() and int(name[1:]) <= len(names):
            name = names[int(name[1:]) - 1]
        out[f"{side}.{name}"] = v
    return out


def calibrate(obs: Observations, options: CalibOptions | None = None, criteria=_CRIT, advise: bool = True):
    """Job: calibrate each camera, then the pair. Returns a CalibrationResult. *criteria*:
    OpenCV's termination criteria (QUICK_CRIT for an estimate while capturing). *advise*: when a
    pinhole model folds inside the image, also try the fisheye model to say which advice fits
    (one more solve; off for the estimates no one reads the notes of)."""
    options = options or CalibOptions()
    used = [p for p in obs.pairs if p.index not in options.exclude]
    if len(used) < MIN_PAIRS:
        why = "; ".join(f"{r.name}: {r.reason}" for r in obs.rejected[:5])
        raise CalibrationError(
            f"too few pairs: {len(used)} usable pair(s), at least {MIN_PAIRS} needed"
            + (f" (rejected: {why})" if why else "")
        )
    if all(p.left.shape == p.right.shape and np.allclose(p.left, p.right, atol=1e-3) for p in used):
        raise RigLayoutError(f"{SAME_IMAGES}: the board is at the same pixels in both views of every pair")
    size = tuple(int(v) for v in obs.image_size)
    allobj = obs.board.object_points()
    objp = [allobj[p.ids].astype(np.float32).reshape(-1, 1, 3) for p in used]
    ipl = [p.left.astype(np.float32).reshape(-1, 1, 2) for p in used]
    ipr = [p.right.astype(np.float32).reshape(-1, 1, 2) for p in used]
    solve = _solve_fisheye if options.fisheye else _solve_pinhole
    s = yield from solve(objp, ipl, ipr, size, options, criteria)
    model = lens.FISHEYE if options.fisheye else lens.PINHOLE
    rvecs = tuple(np.asarray(v, float).reshape(3) for v in s.rvecs)
    tvecs = tuple(np.asarray(v, float).reshape(3) for v in s.tvecs)
    calib = StereoCalibration(
        CameraIntrinsics(s.K1, s.D1, size, model),
        CameraIntrinsics(s.K2, s.D2, size, model),
        s.R,
        s.T.reshape(3, 1),
        s.E,
        s.F,
        float(s.rms),
        None,
        tuple(p.index for p in used),
        obs.board.square_mm,
        obs.board.to_spec(),
        options.as_dict(),
        s.std,
        _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        obs.camera_settings,
    ).with_essential()
    pve = s.per_view
    if options.board_warp:
        # OpenCV's solve holds the board flat: the bundle adjustment solves its bow with the rig
        from stereorig.core.calibrate.board_warp import refine

        yield Progress("calibrate", 0.8, "solving the board's bow with the rig")
        tol = 1e-10 if criteria[2] < 1e-6 else 1e-6  # an estimate while capturing: to ~1e-6
        calib, rvecs, tvecs, warp, pve, rms = refine(calib, obs.board, used, rvecs, tvecs, tol=tol)
        calib = replace(calib, rms=rms, board_warp_mm=warp)
        s = replace(s, rms=rms)
    if pve is None:  # cv2.fisheye reports no per-view errors
        errs = [_reproject(calib, allobj[p.ids], rv, tv) for p, rv, tv in zip(used, rvecs, tvecs)]
        pve = [
            [
                float(np.sqrt(np.mean(np.sum((p.left - a) ** 2, 1)))),
                float(np.sqrt(np.mean(np.sum((p.right - b) ** 2, 1)))),
            ]
            for p, (a, b) in zip(used, errs)
        ]
    calib = replace(calib, per_view_errors=np.asarray(pve, float).reshape(-1, 2))
    problem = calib.layout_problem()
    if problem:
        raise RigLayoutError(problem, swapped="swapped" in problem)
    yield Progress("rectify", 0.9, "computing the rectification")
    geom = stereo_rectify(calib, options.alpha)
    errs = epipolar_errors(calib, geom, [(p.left, p.right) for p in used])
    allerr = np.concatenate(errs)
    per_pair = np.array([float(np.sqrt(np.mean(e**2))) for e in errs])
    notes = []
    fold = min(lens.reach(cam) for cam in (calib.left, calib.right))
    if fold < 1.0:
        note = (
            f"the {options.model} lens model folds back inside the image, {100 * fold:.0f} % of the way to "
            "its corners: beyond where the boards reached it maps two directions to one pixel, so "
            "positions there are wrong"
        )
        wide = None
        if advise and not options.fisheye:
            wide = yield from _scaled(_fisheye_instead(objp, ipl, ipr, size, options, criteria), 0.9, 0.98)
        if wide is not None and wide[1] >= 1.0 and wide[0] <= 1.05 * s.rms:
            note += (
                f"; the fisheye model fits the same corners (RMS {wide[0]:.3f} px) and does not fold: "
                "a wide-angle lens, calibrate with the fisheye model"
            )
        else:
            note += "; take pairs with the board nearer the image's corners"
        notes.append(note)
    if calib.board_warp_mm is not None:
        from stereorig.core.calibrate.board_warp import LARGE_MM, advice

        if max(abs(v) for v in calib.board_warp_mm) > LARGE_MM:
            notes.append(advice(calib.board_warp_mm))
    if options.joint and s.rms > max(s.rms_left, s.rms_right) * 1.5:
        notes.append("the stereo RMS is much larger than the per-camera ones: check the pairing")
    yield Progress("done", 1.0, f"RMS {s.rms:.3f} px from {len(used)} pairs")
    result = CalibrationResult(
        calib,
        geom,
        float(np.sqrt(np.mean(allerr**2))),
        float(np.max(np.abs(allerr))),
        per_pair,
        obs,
        float(s.rms_left),
        float(s.rms_right),
        tuple(notes),
        rvecs,
        tvecs,
    )
    from stereorig.core.calibrate.covariance import intrinsic_std, rig_information

    if options.board_warp:
        # the bundle adjustment's solution: the covariance of the same problem gives the
        # intrinsics' σ (κ included) and the bow's; R, T's come from the pairs' spread as before
        from stereorig.core.calibrate.board_warp import warp_std

        rt = {n: v for n, v in s.std.items() if not n.startswith(("left.", "right."))}
        std = {**_pinhole_names(intrinsic_std(result), options.fisheye), **rt}
        ws = warp_std(result)
        if ws is not None:
            std.update({"board.kx_mm": ws[0], "board.ky_mm": ws[1]})
        result = replace(result, calibration=replace(calib, std=std))
    elif options.fisheye:
        # cv2.fisheye reports no standard deviations: the covariance of the same problem gives them
        # (κ included)
        result = replace(result, calibration=replace(calib, std={**intrinsic_std(result), **s.std}))
    else:
        # OpenCV's intrinsic standard deviations assume independent corner errors; residuals that
        # repeat within a board (κ, covariance.board_inflation: 5.9 and 21 on the real sets, 1.0-1.3
        # on the synthetic rig) widen them by √κ. The relative pose's come from the spread of the
        # pairs' own poses, which already shows them.
        kappa = rig_information(result).inflation
        if kappa > 1.0:
            k = float(np.sqrt(kappa))
            std = {n: v * k if n.startswith(("left.", "right.")) else v for n, v in calib.std.items()}
            result = replace(result, calibration=replace(calib, std=std))
    carry_rectification(result.calibration, result.rectification)  # computed once, carried with it
    return result


@dataclass
class _Solved:
    rms_left: float
    rms_right: float
    rms: float
    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    rvecs: list
    tvecs: list
    std: dict
    per_view: np.ndarray | None = None
    E: np.ndarray | None = None
    F: np.ndarray | None = None


def _check_stereo_rms(rms: float):
    if rms > 20:
        raise CalibrationError(
            f"the stereo solution did not converge (RMS {rms:.1f} px); are left and right swapped "
            "or the board spec wrong?"
        )


def _fisheye_instead(objp, ipl, ipr, size, options: CalibOptions, criteria):
    """(stereo RMS, reach) of the fisheye model on the same corners, or None if it fails: does a
    pinhole model that folds inside the image face a wide-angle lens?"""
    try:
        opts = replace(options, model="fisheye", tangential=True, fix_aspect_ratio=False)
        s = yield from _solve_fisheye(objp, ipl, ipr, size, opts, criteria)
    except CalibrationError:
        return None
    size = tuple(size)
    cams = [CameraIntrinsics(K, D, size, lens.FISHEYE) for K, D in ((s.K1, s.D1), (s.K2, s.D2))]
    return float(s.rms), min(lens.reach(c) for c in cams)


def _solve_pinhole(objp, ipl, ipr, size, options: CalibOptions, criteria):
    """OpenCV's pinhole models: cv2.calibrateCameraExtended per camera, then stereoCalibrateExtended."""
    flags = options.flags()
    per_cam = []
    for k, (side, ip) in enumerate((("left", ipl), ("right", ipr))):
        yield Progress("calibrate", 0.05 + 0.3 * k, f"calibrating the {side} camera")
        K0 = np.eye(3)
        try:
            rms, K, D, rv, tv, std_i, _, _ = cv2.calibrateCameraExtended(
                objp, ip, size, K0, None, flags=flags, criteria=criteria
            )
        except cv2.error as e:
            raise CalibrationError(f"the {side} camera could not be calibrated: {e.err}") from None
        _check_finite(f"{side} camera", K, D, rms)
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise CalibrationError(f"the {side} camera solution did not converge (negative focal length)")
        per_cam.append((rms, K, D, rv, tv, std_i))

    yield Progress("calibrate", 0.7, "calibrating the stereo pair")
    (rms_l, K1, D1, rv1, tv1, std1), (rms_r, K2, D2, rv2, tv2, std2) = per_cam
    sflags = flags | (cv2.CALIB_USE_INTRINSIC_GUESS if options.joint else cv2.CALIB_FIX_INTRINSIC)
    try:
        rms, K1, D1, K2, D2, R, T, E, F, srv, stv, pve = cv2.stereoCalibrateExtended(
            objp, ipl, ipr, K1, D1, K2, D2, size, None, None, flags=sflags, criteria=criteria
        )
    except cv2.error as e:
        raise CalibrationError(f"the stereo calibration failed: {e.err}") from None
    _check_finite("stereo", K1, D1, K2, D2, R, T, rms, pve)
    _check_stereo_rms(rms)
    std = {f"left.{k}": v for k, v in _intrinsic_std(std1, D1.size).items()}
    std.update({f"right.{k}": v for k, v in _intrinsic_std(std2, D2.size).items()})
    std.update(_relative_pose_std(rv1, tv1, rv2, tv2))
    n_dist = 8 if options.model == "rational" else 5  # OpenCV may return 14, the rest fixed at 0
    D1, D2 = D1.ravel()[:n_dist].reshape(1, -1), D2.ravel()[:n_dist].reshape(1, -1)
    return _Solved(rms_l, rms_r, rms, K1, D1, K2, D2, R, T, srv, stv, std, pve, E, F)


def _solve_fisheye(objp, ipl, ipr, size, options: CalibOptions, criteria):
    """The Kannala–Brandt model: cv2.fisheye.calibrate per camera, then cv2.fisheye.stereoCalibrate
    (which wants float64 points as 1xN rows)."""
    flags = options.flags()
    obj = [o.reshape(1, -1, 3).astype(np.float64) for o in objp]
    views = [[p.reshape(1, -1, 2).astype(np.float64) for p in ip] for ip in (ipl, ipr)]
    per_cam = []
    for k, side in enumerate(("left", "right")):
        yield Progress("calibrate", 0.05 + 0.3 * k, f"calibrating the {side} camera (fisheye)")
        try:
            rms, K, D, rv, tv = cv2.fisheye.calibrate(
                obj, views[k], size, np.eye(3), np.zeros((4, 1)), flags=flags, criteria=criteria
            )
        except cv2.error as e:
            raise CalibrationError(
                f"the {side} camera could not be calibrated with the fisheye model: {e.err} "
                "(a board seen almost edge-on, or a lens that is not wide-angle?)"
            ) from None
        _check_finite(f"{side} camera", K, D, rms)
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise CalibrationError(f"the {side} camera solution did not converge (negative focal length)")
        per_cam.append((rms, K, D, rv, tv))
    yield Progress("calibrate", 0.7, "calibrating the stereo pair (fisheye)")
    (rms_l, K1, D1, rv1, tv1), (rms_r, K2, D2, rv2, tv2) = per_cam
    sflags = flags | (
        cv2.fisheye.CALIB_USE_INTRINSIC_GUESS if options.joint else cv2.fisheye.CALIB_FIX_INTRINSIC
    )
    try:
        rms, K1, D1, K2, D2, R, T, srv, stv = cv2.fisheye.stereoCalibrate(
            obj, views[0], views[1], K1, D1, K2, D2, size, flags=sflags, criteria=criteria
        )
    except cv2.error as e:
        raise CalibrationError(f"the fisheye stereo calibration failed: {e.err}") from None
    _check_finite("stereo", K1, D1, K2, D2, R, T, rms)
    _check_stereo_rms(rms)
    std = _relative_pose_std(rv1, tv1, rv2, tv2)
    D1, D2 = np.asarray(D1, float).reshape(1, 4), np.asarray(D2, float).reshape(1, 4)
    return _Solved(rms_l, rms_r, rms, K1, D1, K2, D2, R, np.asarray(T, float), srv, stv, std)


def _relative_pose_std(rv1, tv1, rv2, tv2) -> dict:
    """Standard errors of R (rotation vector, degrees) and T (mm) from the spread of the
    per-view relative poses of the two separately calibrated cameras."""
    rs, ts = [], []
    for a, b, c, d in zip(rv1, tv1, rv2, tv2):
        Rl, _ = cv2.Rodrigues(a)
        Rr, _ = cv2.Rodrigues(c)
        Rrel = Rr @ Rl.T
        ts.append(d.reshape(3) - Rrel @ b.reshape(3))
        rs.append(np.degrees(cv2.Rodrigues(Rrel)[0].ravel()))
    n = len(rs)
    if n < 2:
        return {}
    rsd = np.std(rs, axis=0, ddof=1) / np.sqrt(n)
    tsd = np.std(ts, axis=0, ddof=1) / np.sqrt(n)
    base = np.linalg.norm(ts, axis=1)
    out = {f"R.{a}_deg": float(v) for a, v in zip("xyz", rsd)}
    out.update({f"T.{a}_mm": float(v) for a, v in zip("xyz", tsd)})
    out["baseline_mm"] = float(np.std(base, ddof=1) / np.sqrt(n))
    return out


def calibrate_images(pairs, spec: BoardSpec, options: CalibOptions | None = None):
    """Job: detection then calibration, for a list of (left_path, right_path)."""
    items = [
        (i, f"pair {i + 1} ({lp.name if hasattr(lp, 'name') else i})", lp, rp)
        for i, (lp, rp) in enumerate(pairs)
    ]
    obs = yield from _scaled(detect_pairs(items, spec), 0.0, 0.7)
    result = yield from _scaled(calibrate(obs, options), 0.7, 1.0)
    return result


def _scaled(job, a: float, b: float):
    try:
        while True:
            p = next(job)
            yield Progress(p.stage, a + (b - a) * p.fraction, p.message)
    except StopIteration as stop:
        return stop.value
