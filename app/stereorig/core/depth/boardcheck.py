"""Stereo distance against the board's own pose: a check of the whole chain on real images
without a tape measure. For each pair, the board's pose in the left camera (solvePnP from its
known squares) says how far the board is along the ray through a box in its middle; the stereo
measurement of that box (rectify, match, refine) says the same from the disparity. The two
agree when the calibration, the rectification and the matcher do, and their difference should
lie within the combined σ (the box's ± and the pose's own σ from its residuals)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import cv2
import numpy as np

from stereorig.core import lens
from stereorig.core.calibrate.boards import BoardSpec, detect
from stereorig.core.depth.matching import MatcherParams, preset
from stereorig.core.depth.measure import calibration_depth_sigma, measure_box, roi_to_rectified
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.jobs import Progress


@dataclass(frozen=True)
class BoardCheck:
    name: str
    stereo_mm: float  # distance along the box centre's ray, from the disparity
    pose_mm: float  # the same from the board's pose
    stereo_sigma_mm: float
    pose_sigma_mm: float
    problem: str = ""  # why this pair has no comparison

    @property
    def difference_pct(self) -> float:
        return 100.0 * (self.stereo_mm - self.pose_mm) / self.pose_mm

    @property
    def z_score(self) -> float:
        """The difference in units of the combined σ."""
        return (self.stereo_mm - self.pose_mm) / float(np.hypot(self.stereo_sigma_mm, self.pose_sigma_mm))

    def as_dict(self) -> dict:
        d = asdict(self)
        if not self.problem:
            d.update(difference_pct=self.difference_pct, z_score=self.z_score)
        return d


def _pose_distance(obj, img, cam, ray) -> tuple[float, float] | None:
    """Distance along *ray* (unit, left camera frame) to the board plane from solvePnP, and its
    σ from the pose covariance σ_reproj² (JᵀJ)⁻¹ propagated numerically."""
    pose = lens.solve_pose(cam, obj, img)
    if pose is None:
        return None
    rvec, tvec = pose

    def dist(p):
        R, _ = cv2.Rodrigues(p[:3].reshape(3, 1))
        n = R[:, 2]
        return float((n @ p[3:]) / (n @ ray))

    p0 = np.concatenate([rvec.ravel(), tvec.ravel()])
    proj, jac = lens.project(cam, obj, rvec, tvec, jacobian=True)
    res = (proj - img.reshape(-1, 2)).ravel()
    J = jac[:, :6]
    dof = max(1, len(res) - 6)
    cov = np.linalg.inv(J.T @ J) * float(res @ res / dof)
    g = np.zeros(6)
    for i in range(6):
        h = 1e-6 * max(1.0, abs(p0[i]))
        e = np.zeros(6)
        e[i] = h
        g[i] = (dist(p0 + e) - dist(p0 - e)) / (2 * h)
    return dist(p0), float(np.sqrt(max(0.0, g @ cov @ g)))


def search_around(d: float, base: MatcherParams | None = None) -> MatcherParams:
    """The matcher searching 0.7-1.3 x the disparity *d* the pose predicts (multiples of 16): a
    checkerboard repeats every two squares, which for a rig whose baseline is a few squares is
    0.5-0.6 x the disparity, so a wider search finds the pattern's aliases (SGBM returned 37 px
    for a board at 110 px on the real 752x480 rig)."""
    lo = int(max(0.0, 0.7 * d) // 16 * 16)
    num = max(16, int(-(-(1.3 * d - lo) // 16) * 16))
    return replace(base or preset("fast"), min_disparity=lo, num_disparities=num)


def board_distance_check(
    calib, pairs, spec: BoardSpec, params: MatcherParams | None = None, squares: float = 2.0
):
    """Job: for each (name, left, right) the stereo distance to a box of *squares* x *squares*
    board squares around the board's centre, against the pose's. The matcher searches around
    the disparity the pose predicts (search_around) unless *params* are given. Returns a list
    of BoardCheck (with a problem, not numbers, where the board or the box could not be used)."""
    pipe = DepthPipeline(calib, params, PipelineOptions(make_cloud=False))
    geom = pipe.geometry
    cal_sigma = calibration_depth_sigma(calib)
    obj_all = spec.object_points().astype(np.float64)
    out = []
    pairs = list(pairs)
    for k, (name, left, right) in enumerate(pairs):
        yield Progress("check", k / max(1, len(pairs)), f"pair {name}")
        det = detect(left, spec)
        if not det.found:
            out.append(
                BoardCheck(
                    name, np.nan, np.nan, np.nan, np.nan, f"board not found in the left view: {det.reason}"
                )
            )
            continue
        obj = obj_all[det.ids]
        img = det.corners.astype(np.float64).reshape(-1, 1, 2)
        centre = obj.mean(axis=0)
        half = squares * spec.square_mm / 2
        quad = centre + np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
        pose = lens.solve_pose(calib.left, obj, img)
        if pose is None:
            out.append(
                BoardCheck(name, np.nan, np.nan, np.nan, np.nan, "the board's pose could not be solved")
            )
            continue
        rvec, tvec = pose
        px = lens.project(calib.left, quad, rvec, tvec)
        x0, y0 = np.ceil(px.min(axis=0)).astype(int)
        x1, y1 = np.floor(px.max(axis=0)).astype(int)
        roi = (int(x0), int(y0), int(x1 - x0), int(y1 - y0))
        if params is None:
            z_centre = float((cv2.Rodrigues(rvec)[0] @ centre + tvec.ravel())[2])
            pipe.set_params(search_around(geom.focal_px * geom.baseline_mm / z_centre))
        search = (pipe.params.min_disparity, pipe.params.max_disparity)
        r = pipe.process(left, right)
        roi_r = roi_to_rectified(calib, geom, roi)
        m, why = measure_box(
            geom,
            r.disparity,
            roi_r,
            views=r.views,
            calib_sigma=cal_sigma,
            search_range=search,
        )
        if m is None:
            out.append(BoardCheck(name, np.nan, np.nan, np.nan, np.nan, why))
            continue
        p = np.asarray(m.point_raw_m, float) * 1e3
        stereo = float(np.linalg.norm(p))
        pose = _pose_distance(obj, img, calib.left, p / stereo)
        if pose is None:
            out.append(
                BoardCheck(name, np.nan, np.nan, np.nan, np.nan, "the board's pose could not be solved")
            )
            continue
        # the box's σ is for its depth z; along the ray the distance scales by |p| / z
        sigma = m.uncertainty_m * 1e3 * stereo / p[2]
        out.append(BoardCheck(name, stereo, pose[0], sigma, pose[1]))
    yield Progress("check", 1.0, "done")
    return out


def summarise_checks(checks: list[BoardCheck]) -> dict:
    ok = [c for c in checks if not c.problem]
    if not ok:
        return {"pairs": len(checks), "compared": 0}
    d = np.abs([c.difference_pct for c in ok])
    z = np.abs([c.z_score for c in ok])
    return {
        "pairs": len(checks),
        "compared": len(ok),
        "median_difference_pct": float(np.median(d)),
        "max_difference_pct": float(d.max()),
        "within_2_sigma_pct": float(100 * np.mean(z <= 2)),
        "within_3_sigma_pct": float(100 * np.mean(z <= 3)),
    }
