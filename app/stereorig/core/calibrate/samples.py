"""'Enough samples' from the depth error that matters (issue 14.2).

After each kept pair the calibration is solved again and its covariance (covariance.py) says
how uncertain a depth at the working distance would be (σ, % of the distance). Capture has
enough when that σ is under the technician's target and the coverage bars are met. Until then
the advice is the kind of pose that would help most, found as mrcal does: add one hypothetical
board pose of each kind — closer, tilted, towards a corner — to the Jacobian of the present
solution and see which lowers the predicted σ the most.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.calibration import (
    MIN_PAIRS,
    QUICK_CRIT,
    CalibOptions,
    CalibrationResult,
    _scaled,
    calibrate,
)
from stereorig.core.calibrate.covariance import (
    covariance_from,
    depth_sensitivity,
    depth_sigma_pct,
    rig_information,
    sensitivity_steps,
    view_rays,
    with_poses,
)
from stereorig.core.calibrate.verdict import COVERAGE_TIPS
from stereorig.core.errors import CalibrationError
from stereorig.core.jobs import Progress

COVERAGE_GOOD = 0.6  # each coverage bar at least this (the verdict's "good")


@dataclass(frozen=True)
class SampleAssessment:
    pairs: int
    working_distance_m: float
    sigma_pct: float  # the depth σ the calibration so far predicts there (% of the distance)
    target_pct: float
    coverage_ok: bool
    enough: bool
    advice: str
    gains: tuple[tuple[str, float], ...] = ()  # (pose kind, σ % after one more such pose)

    def as_dict(self) -> dict:
        return {
            "pairs": self.pairs,
            "working_distance_m": self.working_distance_m,
            "predicted_sigma_pct": self.sigma_pct,
            "target_pct": self.target_pct,
            "coverage_ok": self.coverage_ok,
            "enough": self.enough,
            "advice": self.advice,
            "one_more_pose_sigma_pct": dict(self.gains),
        }


def _rot(ax: float, ay: float) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.array([np.radians(ax), 0.0, 0.0]))
    S, _ = cv2.Rodrigues(np.array([0.0, np.radians(ay), 0.0]))
    return S @ R


def candidate_poses(result: CalibrationResult) -> dict[str, list]:
    """Hypothetical board poses of each kind, around the poses taken: {kind: [(rvec, tvec)]}."""
    c = result.calibration
    board = result.observations.board
    w_mm, h_mm = board.size_mm
    centre = np.array([w_mm / 2, h_mm / 2, 0.0])
    z = float(np.median([np.asarray(t).reshape(3)[2] for t in result.tvecs]))
    f = float(c.left.fx)
    w, h = c.image_size
    cx = 0.5 * float(c.baseline_mm)  # between the cameras (T = (−B, 0, 0): the right one at +B)

    def pose(R, x, y, zz):
        t = np.array([x, y, zz]) - R @ centre
        return cv2.Rodrigues(R)[0].ravel(), t

    out = {"closer": [pose(np.eye(3), cx, 0.0, 0.65 * z)]}
    out["tilted"] = [pose(_rot(a, b), cx, 0.0, z) for a, b in ((35, 0), (-35, 0), (0, 35), (0, -35))]
    corners = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            x = sx * 0.3 * z * w / f + cx
            y = sy * 0.3 * z * h / f
            corners.append(pose(_rot(-sy * 15, sx * 15), x, y, z))
    out["towards a corner"] = corners
    return out


def advise(result, working_distance_m: float, target_pct: float, coverage: dict | None = None):
    """Assess a calibration result: its predicted depth σ at the working distance against the
    target, the coverage, and which kind of pose would help most."""
    c = result.calibration
    info = rig_information(result)
    cov = covariance_from(result, info)
    # the depth's sensitivity to the parameters, once: only the covariance changes below
    G = depth_sensitivity(c, working_distance_m, view_rays(c), sensitivity_steps(cov))
    sigma = depth_sigma_pct(cov, c, working_distance_m, G)
    if not np.isfinite(sigma):
        raise CalibrationError(
            f"the depth error at {working_distance_m:g} m cannot be predicted: no point of the view is seen "
            "by both cameras there, or the pairs so far leave a parameter undetermined; check the "
            "working distance and take more varied poses"
        )
    cov_ok = coverage is None or all(v >= COVERAGE_GOOD for v in coverage.values())
    gains = []
    for kind, poses in candidate_poses(result).items():
        best = min(
            (
                depth_sigma_pct(
                    covariance_from(result, with_poses(result, info, [p])), c, working_distance_m, G
                )
                for p in poses
            ),
            default=float("nan"),
        )
        if np.isfinite(best):
            gains.append((kind, float(best)))
    gains.sort(key=lambda g: g[1])
    n = len(c.pairs_used)
    enough = bool(sigma <= target_pct and cov_ok)
    at = f"{working_distance_m:g} m"
    if enough:
        advice = f"enough: depth σ {sigma:.2f} % at {at} (target {target_pct:g} %) and the coverage is met"
    else:
        need = []
        if sigma > target_pct:
            tip = ""
            if gains:
                kind, s = gains[0]
                tip = f" — a board {kind} would help most (one such pose: σ {s:.2f} %)"
            need.append(f"depth σ {sigma:.2f} % at {at} is above the target {target_pct:g} %{tip}")
        if not cov_ok:
            worst = min(coverage, key=coverage.get)
            need.append(
                f"the coverage of {worst} is {100 * coverage[worst]:.0f} % "
                f"(good from {100 * COVERAGE_GOOD:.0f} %): {COVERAGE_TIPS.get(worst, 'vary the poses')}"
            )
        advice = "not yet: " + "; ".join(need)
    return SampleAssessment(
        n, float(working_distance_m), float(sigma), float(target_pct), cov_ok, enough, advice, tuple(gains)
    )


def assess_samples(obs, working_distance_m: float, target_pct: float, coverage=None, options=None):
    """Job: solve the calibration of the pairs so far and assess it (SampleAssessment).
    CalibrationError when there are too few pairs to solve yet."""
    if len(obs.pairs) < MIN_PAIRS:
        raise CalibrationError(f"{len(obs.pairs)} pair(s) so far: the first estimate comes at {MIN_PAIRS}")
    result = yield from _scaled(calibrate(obs, options or CalibOptions(), QUICK_CRIT, advise=False), 0.0, 0.7)
    yield Progress("samples", 0.75, "predicting the depth error")
    out = advise(result, working_distance_m, target_pct, coverage)
    yield Progress("samples", 1.0, out.advice)
    return out
