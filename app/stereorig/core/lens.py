"""Projection through a camera's lens model, whichever it is.

Every place that maps between 3D points, raw pixels and rectified pixels goes through here, so a
camera's ``model`` (``CameraIntrinsics.model``) decides once whether OpenCV's pinhole distortion
(cv2.projectPoints, cv2.undistortPoints, …) or the fisheye / Kannala–Brandt model (cv2.fisheye)
is used: r_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸), θ the angle of the ray to the optical axis.
"""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core.model import CameraIntrinsics

PINHOLE = "pinhole"
FISHEYE = "fisheye"
LENS_MODELS = (PINHOLE, FISHEYE)
UNDISTORT_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 40, 1e-10)

# cv2.fisheye.projectPoints' Jacobian columns: f(2) c(2) k(4) rvec(3) tvec(3) skew(1); reordered
# to cv2.projectPoints' rvec(3) tvec(3) f(2) c(2) dist(n)
_FISHEYE_JAC = np.r_[8:11, 11:14, 0:2, 2:4, 4:8]


def _dist(cam: CameraIntrinsics) -> np.ndarray:
    d = np.asarray(cam.D, np.float64).ravel()
    if cam.fisheye:
        if d.size != 4:
            raise ValueError(f"a fisheye camera has 4 distortion coefficients, not {d.size}")
        return d.reshape(4, 1)
    return d.reshape(1, -1)


def project(cam: CameraIntrinsics, pts, rvec=None, tvec=None, jacobian: bool = False):
    """Raw pixels (N, 2) of 3D points (N, 3) seen by *cam* after the pose (rvec, tvec); with
    *jacobian*, also d(pixels)/d(rvec, tvec, fx, fy, cx, cy, dist…) as cv2.projectPoints orders
    it, (2N, 10 + n_dist) with rows u0, v0, u1, v1…"""
    pts = np.asarray(pts, np.float64).reshape(-1, 3)
    rv = np.zeros(3) if rvec is None else np.asarray(rvec, np.float64).reshape(3)
    tv = np.zeros(3) if tvec is None else np.asarray(tvec, np.float64).reshape(3)
    if len(pts) == 0:
        n = 10 + np.asarray(cam.D).size
        return (np.zeros((0, 2)), np.zeros((0, n))) if jacobian else np.zeros((0, 2))
    if cam.fisheye:
        p, j = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), rv, tv, cam.K, _dist(cam))
        j = j[:, _FISHEYE_JAC] if jacobian else None
    else:
        p, j = cv2.projectPoints(pts, rv, tv, cam.K, _dist(cam))
    p = p.reshape(-1, 2)
    return (p, j) if jacobian else p


def normalize(cam: CameraIntrinsics, px, R=None, P=None, criteria=UNDISTORT_CRIT) -> np.ndarray:
    """Raw pixels (N, 2) to ideal coordinates (x/z, y/z), or, with R and P, to the pixels of the
    camera rotated by R and projected by P (a rectified view)."""
    px = np.asarray(px, np.float64).reshape(-1, 1, 2)
    if len(px) == 0:
        return np.zeros((0, 2))
    if cam.fisheye:
        out = cv2.fisheye.undistortPoints(px, cam.K, _dist(cam), R=R, P=P, criteria=criteria)
    else:
        out = cv2.undistortPoints(px, cam.K, _dist(cam), R=R, P=P, criteria=criteria)
    return out.reshape(-1, 2)


def rectify_map(cam: CameraIntrinsics, R, P, size, m1type=cv2.CV_32FC1):
    """cv2.initUndistortRectifyMap for either model: for every pixel of the view rotated by R and
    projected by P, the raw pixel it samples."""
    size = (int(size[0]), int(size[1]))
    if cam.fisheye:
        return cv2.fisheye.initUndistortRectifyMap(cam.K, _dist(cam), R, P, size, m1type)
    return cv2.initUndistortRectifyMap(cam.K, _dist(cam), R, P, size, m1type)


def solve_pose(cam: CameraIntrinsics, obj, px):
    """The pose (rvec, tvec) of points *obj* (N, 3) seen at raw pixels *px* (N, 2), refined by
    Levenberg–Marquardt; None if it fails. Fisheye views are solved on their undistorted
    coordinates and refined on the raw pixels."""
    obj = np.asarray(obj, np.float64).reshape(-1, 3)
    px = np.asarray(px, np.float64).reshape(-1, 2)
    if cam.fisheye:
        xy = normalize(cam, px)
        ok, rv, tv = cv2.solvePnP(obj, xy, np.eye(3), None, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok or not np.all(np.isfinite(rv)) or not np.all(np.isfinite(tv)):
            return None
        rv, tv = rv.reshape(3), tv.reshape(3)
        for _ in range(10):  # Gauss–Newton on the raw pixels
            p, j = project(cam, obj, rv, tv, jacobian=True)
            r = (px - p).reshape(-1)
            step = np.linalg.lstsq(j[:, :6], r, rcond=None)[0]
            rv, tv = rv + step[:3], tv + step[3:]
            if not np.all(np.isfinite(step)) or np.max(np.abs(step)) < 1e-10:
                break
        if not (np.all(np.isfinite(rv)) and np.all(np.isfinite(tv))):
            return None
        return rv.reshape(3, 1), tv.reshape(3, 1)
    ok, rv, tv = cv2.solvePnP(obj, px, cam.K, _dist(cam), flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    return cv2.solvePnPRefineLM(obj, px, cam.K, _dist(cam), rv, tv)


def reach(cam: CameraIntrinsics) -> float:
    """How far towards the image's corners the model maps rays one-to-one: the smallest, over the
    four corners, of the radius at which the projected image radius stops growing with the ray's
    angle, as a fraction of the corner's distance from the principal point (capped at 2). Under 1,
    the model folds back inside the image — a lens wider than the model can describe (a 130°
    lens fitted by OpenCV's radial or rational model folds at 0.80-0.90)."""
    w, h = cam.size
    c0 = np.array([cam.cx, cam.cy])
    t = np.tan(np.radians(np.linspace(0.0, 89.5, 3000)))  # tan of the ray's angle
    out = 2.0
    for corner in ((0, 0), (w, 0), (0, h), (w, h)):
        d = np.asarray(corner, float) - c0
        r_corner = float(np.hypot(*d))
        u = np.array([d[0] / cam.fx, d[1] / cam.fy])  # the corner's direction in ideal coordinates
        u /= np.hypot(*u)
        p = project(cam, np.column_stack([u[0] * t, u[1] * t, np.ones_like(t)]))
        r = np.hypot(*(p - c0).T)
        bad = np.flatnonzero(np.diff(r) <= 0)
        r_max = r[bad[0]] if len(bad) else r[-1]
        out = min(out, float(r_max / r_corner))
    return out
