"""Correction from the range check (issue 14.6): fit only what a tape measure can constrain.

A stereo distance comes from a disparity d = f·B / Z. Two calibration errors survive a good
board calibration and show on a tape: the baseline's scale (B' = s·B: every distance off by
the same %) and the yaw between the cameras (every disparity off by the same δ px, so the error
grows with distance). Then

    1 / Z_true = a / Z_measured + b,      s = 1 / a,   δ = −b · f·B / a

which is linear in (a, b): weighted least squares over the rows, each weighted by its σ. The
corrected calibration scales T by s and turns the right camera about its vertical axis by
−δ / f (about its own centre, as a yaw knock does).

Tape-based corrections are known to hold only near the distances they were made at; this one is
checked on rows held back: each row predicted from a fit on the others (leave-one-out), and,
with six rows or more, the farther half predicted from a fit on the nearer half. Rows hold
distances from the camera centre; the model is for depth along the axis — for a box near the
image centre the two differ by a constant factor that the fit absorbs (under 1 % of δ inside
the central third of the view).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core.errors import StereorigError

MIN_ROWS = 3
MAX_SCALE_CHANGE = 0.2  # a baseline 20 % off is a wrong square size, not a correction
MAX_YAW_DEG = 2.0


class CorrectionError(StereorigError):
    """The rows cannot support a correction (too few, one distance only, absurd result)."""


@dataclass(frozen=True)
class RangeCorrection:
    baseline_scale: float
    disparity_offset_px: float  # δ: what the yaw added to every disparity, px
    yaw_deg: float  # the right camera's turn that removes it
    real_m: tuple[float, ...]
    before_pct: tuple[float, ...]  # each row's error with the old calibration (% of distance)
    after_pct: tuple[float, ...]  # with the correction fitted on all rows
    held_out_pct: tuple[float, ...]  # each row predicted by a fit on the other rows
    far_held_out_pct: tuple[float, ...] = ()  # the farther half predicted from the nearer half
    verdict: str = ""
    generalises: bool = True
    needed: bool = True  # False: every row is already within 2 σ of the tape

    @property
    def worth_saving(self) -> bool:
        return self.needed and self.generalises

    def as_dict(self) -> dict:
        def mx(v):
            return float(np.max(np.abs(v))) if len(v) else None

        return {
            "baseline_scale": self.baseline_scale,
            "disparity_offset_px": self.disparity_offset_px,
            "yaw_deg": self.yaw_deg,
            "rows": [
                {"real_m": z, "before_pct": b, "after_pct": a, "held_out_pct": h}
                for z, b, a, h in zip(self.real_m, self.before_pct, self.after_pct, self.held_out_pct)
            ],
            "max_error_before_pct": mx(self.before_pct),
            "max_error_after_pct": mx(self.after_pct),
            "max_error_held_out_pct": mx(self.held_out_pct),
            "max_error_far_half_from_near_half_pct": mx(self.far_held_out_pct),
            "generalises": self.generalises,
            "needed": self.needed,
            "verdict": self.verdict,
        }


def _fit(inv_meas, inv_true, w):
    A = np.column_stack([inv_meas, np.ones_like(inv_meas)]) * w[:, None]
    sol, *_ = np.linalg.lstsq(A, inv_true * w, rcond=None)
    return float(sol[0]), float(sol[1])


def _predict(a, b, measured):
    return 1.0 / (a / measured + b)


def fit_correction(rows, focal_px: float, baseline_mm: float) -> RangeCorrection:
    """Fit a baseline scale and a yaw to range-check *rows* (RangeRow: real_m, measured_m,
    uncertainty_m) of a calibration with this rectified focal length and baseline."""
    rows = [r for r in rows if r.real_m > 0 and r.measured_m > 0 and np.isfinite(r.measured_m)]
    if len(rows) < MIN_ROWS:
        raise CorrectionError(
            f"a correction needs at least {MIN_ROWS} measured rows at different distances; the table has "
            f"{len(rows)}: measure more distances on the Range check step"
        )
    z = np.array([r.real_m for r in rows], float)
    m = np.array([r.measured_m for r in rows], float)
    if np.ptp(z) < 0.2 * z.mean():
        raise CorrectionError(
            "the rows are all at about the same distance: a scale and a yaw cannot be told apart; "
            "measure over a wider span (e.g. 1 m to 3 m)"
        )
    sig = np.array([max(r.uncertainty_m, 1e-4 * r.real_m) for r in rows], float)
    w = z**2 / sig  # σ of 1/Z is σ_Z / Z²
    a, b = _fit(1 / m, 1 / z, w)
    f_b = focal_px * baseline_mm / 1000.0  # px·m
    # the yaw added δ to every disparity: d_measured = (d_true·s) − δ ⇔ 1/Z_true = a/Z_m + b with
    # s = 1/a and δ = −b·f·B/a; the correction turns the right camera by −δ/f
    scale, delta = 1.0 / a, -b * f_b / a
    yaw = float(np.degrees(-delta / focal_px))
    if abs(scale - 1) > MAX_SCALE_CHANGE or abs(yaw) > MAX_YAW_DEG:
        raise CorrectionError(
            f"the rows call for a baseline {100 * (scale - 1):+.1f} % off and a yaw of {yaw:+.2f}°: "
            "that is not a small correction — check the square size and the tape distances, or recalibrate"
        )
    before = 100 * (m / z - 1)
    after = 100 * (_predict(a, b, m) / z - 1)
    held = []
    for i in range(len(z)):
        k = np.arange(len(z)) != i
        if np.ptp(z[k]) <= 0:
            held.append(float("nan"))
            continue
        ai, bi = _fit(1 / m[k], 1 / z[k], w[k])
        held.append(100 * (_predict(ai, bi, m[i]) / z[i] - 1))
    held = np.asarray(held)
    far = np.array([])
    if len(z) >= 6:
        order = np.argsort(z)
        near, far_i = order[: len(z) // 2], order[len(z) // 2 :]
        an, bn = _fit(1 / m[near], 1 / z[near], w[near])
        far = 100 * (_predict(an, bn, m[far_i]) / z[far_i] - 1)
    worst_before = float(np.max(np.abs(before)))
    worst_held = float(np.nanmax(np.abs(held)))
    worst_far = float(np.max(np.abs(far))) if len(far) else None
    generalises = worst_held < worst_before and (worst_far is None or worst_far < worst_before)
    tail = f"; the farther half from the nearer half: max {worst_far:.2f} %" if worst_far is not None else ""
    needed = bool(np.any(np.abs(m - z) > 2 * sig))
    if not needed:
        verdict = (
            f"no correction needed: every row is within 2 σ of its tape distance (max error "
            f"{worst_before:.2f} %)"
        )
    elif generalises:
        verdict = (
            f"the correction holds on rows held back: max error {worst_before:.2f} % before, "
            f"{worst_held:.2f} % on each row predicted from the others{tail}"
        )
    else:
        verdict = (
            f"the correction does not generalise: rows held back get {worst_held:.2f} % (before "
            f"{worst_before:.2f} %){tail} — keep the calibration, or recalibrate with the board"
        )
    return RangeCorrection(
        float(scale),
        float(delta),
        yaw,
        tuple(float(v) for v in z),
        tuple(float(v) for v in before),
        tuple(float(v) for v in after),
        tuple(float(v) for v in held),
        tuple(float(v) for v in far),
        verdict,
        bool(generalises),
        needed,
    )


def corrected_calibration(calib, corr: RangeCorrection):
    """*calib* with its baseline scaled and its right camera turned by the correction's yaw
    (about its own vertical axis and centre); intrinsics unchanged."""
    psi = np.radians(corr.yaw_deg)
    # + about the right camera's y axis adds to every disparity's correction (checked in the tests)
    C, _ = cv2.Rodrigues(np.array([[0.0], [psi], [0.0]]))
    R = C @ np.asarray(calib.R, float)
    T = C @ (corr.baseline_scale * np.asarray(calib.T, float).reshape(3, 1))
    note = f"baseline x{corr.baseline_scale:.5f}, yaw {corr.yaw_deg:+.4f} deg"
    return replace(
        calib,
        R=R,
        T=T,
        E=None,
        F=None,
        # the board's standard deviations of the baseline and the rotation no longer describe
        # the corrected ones (the tape's rows set them): those are dropped, the lenses' kept
        std={k: v for k, v in (calib.std or {}).items() if not k.startswith(("R.", "T.", "baseline"))},
        options={**(calib.options or {}), "range_corrected": note},
        created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    ).with_essential()
