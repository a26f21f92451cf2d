"""Re-estimate the relative rotation without a board (issue 14.4).

A knocked rig keeps its lenses and, nearly, its baseline; what moves is the right camera's
orientation. Natural feature matches between the views (found in the rectified pair of the old
calibration, as the health check does, then mapped back to raw pixels) constrain it: for a
calibration that fits, every match lies on the same rectified row. The right camera is turned
about its own centre by a small rotation C — pitch (about its x axis) and roll (about its z
axis) — so that R' = C·R and T' = C·T (the camera centre and the baseline stay), and C is found
by robust least squares (scipy's soft-L1 loss) on the matches' vertical mismatch after
rectifying with the new calibration. Yaw (about the vertical axis) moves matches along the
rows, so matches cannot see it: it is kept, and a range-check row corrects it (14.6).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.optimize import least_squares

from stereorig.core import lens
from stereorig.core.calibrate.health import HealthError, HealthReport, check_health, rectified_matches
from stereorig.core.jobs import Progress
from stereorig.core.rectification import RectifyMaps, rectification_of, stereo_rectify

MAX_CHANGE_DEG = 5.0  # a larger change is not a knock: recalibrate


@dataclass(frozen=True)
class RotationEstimate:
    calibration: object  # the new StereoCalibration
    pitch_deg: float  # the change found (right camera, about its x axis)
    roll_deg: float  # about its z axis
    matches: int
    before_px: float  # median |vertical mismatch| of the inlier matches, old calibration
    after_px: float  # the same, new calibration
    before: HealthReport | None = None  # the health check with the old calibration (first pair)
    after: HealthReport | None = None

    def as_dict(self) -> dict:
        return {
            "rotation_change_deg": {"pitch": self.pitch_deg, "roll": self.roll_deg, "yaw": None},
            "matches": self.matches,
            "vertical_error_before_px": self.before_px,
            "vertical_error_after_px": self.after_px,
            "health_before": self.before.as_dict() if self.before else None,
            "health_after": self.after.as_dict() if self.after else None,
        }


def _to_raw(pts, cam, R, P):
    """Rectified pixels back to raw pixels of the camera (inverse of lens.normalize(R, P))."""
    x = (pts[:, 0] - P[0, 2]) / P[0, 0]
    y = (pts[:, 1] - P[1, 2]) / P[1, 1]
    rays = np.column_stack([x, y, np.ones(len(x))]) @ np.asarray(R, float)  # Rᵀ·ray, row-wise
    return lens.project(cam, rays)


def _turned(calib, omega):
    """*calib* with the right camera turned by the rotation vector *omega* (its own frame)."""
    C, _ = cv2.Rodrigues(np.asarray(omega, float).reshape(3, 1))
    return replace(
        calib,
        R=C @ np.asarray(calib.R, float),
        T=C @ np.asarray(calib.T, float).reshape(3, 1),
        E=None,
        F=None,
    ).with_essential()


def _vertical(calib, raw_l, raw_r, alpha):
    g = rectification_of(calib) if alpha is None else stereo_rectify(calib, alpha)
    yl = lens.normalize(calib.left, raw_l, R=g.R1, P=g.P1)
    yr = lens.normalize(calib.right, raw_r, R=g.R2, P=g.P2)
    return yr[:, 1] - yl[:, 1]


def reestimate_rotation(calib, pairs, alpha: float | None = None):
    """Job: re-estimate the right camera's pitch and roll from natural features in raw *pairs*
    [(left, right), ...] of a textured scene. Returns a RotationEstimate with the new
    calibration (same intrinsics and baseline). Raises HealthError when the scene has too few
    matches or the change is too large for a knock. *alpha*: the rectification the vertical
    mismatch is measured in; None: the calibration's own (as the health check's)."""
    pairs = list(pairs)
    if not pairs:
        raise HealthError("no image pair to re-estimate the rotation from")
    maps = RectifyMaps.from_calibration(calib, alpha)
    g = maps.geometry
    raw_l, raw_r, problems = [], [], []
    for i, (left, right) in enumerate(pairs):
        yield Progress("matches", 0.7 * i / len(pairs), f"feature matches in pair {i + 1} of {len(pairs)}")
        try:
            pl, pr = rectified_matches(calib, left, right, maps)
        except HealthError as e:
            problems.append(str(e))
            continue
        raw_l.append(_to_raw(pl, calib.left, g.R1, g.P1))
        raw_r.append(_to_raw(pr, calib.right, g.R2, g.P2))
    if not raw_l:
        raise HealthError(problems[0])
    raw_l, raw_r = np.concatenate(raw_l), np.concatenate(raw_r)
    yield Progress("solve", 0.75, f"solving for the rotation from {len(raw_l)} matches")

    def residuals(p):
        return _vertical(_turned(calib, (p[0], 0.0, p[1])), raw_l, raw_r, alpha)

    dy0 = residuals(np.zeros(2))

    # matches far off the common row are mismatches, not the rig's change: a robust start
    def jacobian(p, h=1e-4):
        # central differences with steps of 1e-4 rad (0.06 px at f = 600 px): the rectification
        # runs in float32, so finer steps (scipy's default) are noise
        cols = []
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            cols.append((residuals(p + e) - residuals(p - e)) / (2 * h))
        return np.column_stack(cols)

    sol = least_squares(residuals, np.zeros(2), jac=jacobian, loss="soft_l1", f_scale=0.5, method="trf")
    # reported as the change the rig made (the health check's and the Align gauges' signs)
    pitch, roll = -np.degrees(sol.x)
    if max(abs(pitch), abs(roll)) > MAX_CHANGE_DEG:
        raise HealthError(
            f"the rotation changed by {max(abs(pitch), abs(roll)):.1f}° (more than {MAX_CHANGE_DEG:g}°): "
            "that is not a knock — recalibrate with the board"
        )
    new = _turned(calib, (sol.x[0], 0.0, sol.x[1]))
    dy1 = residuals(sol.x)
    inl = np.abs(dy1) < max(1.0, 3 * 1.4826 * float(np.median(np.abs(dy1))))
    new = replace(
        new,
        created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        options={
            **(calib.options or {}),
            "rotation_reestimated": f"pitch {pitch:+.4f}, roll {roll:+.4f} deg",
        },
    )
    yield Progress("check", 0.9, "checking the new calibration")
    before = after = None
    try:
        before = check_health(calib, *pairs[0], maps)
        after = check_health(new, *pairs[0])
    except HealthError:
        pass
    yield Progress("done", 1.0, f"pitch {pitch:+.3f}°, roll {roll:+.3f}°")
    return RotationEstimate(
        new,
        float(pitch),
        float(roll),
        int(inl.sum()),
        float(np.median(np.abs(dy0[inl]))),
        float(np.median(np.abs(dy1[inl]))),
        before,
        after,
    )
