"""What changed between two calibrations of one rig (``stereorig diff``, the Calibrate step's
*Compare with…*): mrcal-show-projection-diff for a stereo pair.

The depth difference: points at a distance in front of the left camera, seen through
calibration A (their raw pixels in both views), triangulated through B; the relative change of
their depth (%, signed: B's depth over A's, minus one) over a grid across the view, at 1-4 m and
the working distance. The rotation change: C = R_B·R_Aᵀ, the turn of B's right camera relative to
A's in the right camera's own frame, as pitch, yaw and roll in the signs the health check, the
Align gauges, ``reestimate`` and ``correct`` use (pitch = −C's x, yaw = +C's y, roll = −C's z;
the synthetic rig's pitch, toe-in and roll). The baseline change: |T_B| − |T_A|.

Each is held against the two calibrations' own σ, from the standard deviations in their files
(``std``: R about x/y/z, the baseline, the intrinsics): σ = √(σ_A² + σ_B²), a side without one
counting 0. The depth difference's σ propagates the files' rotation and translation σ through the
triangulation (their correlations are not in the files), its median over the view. A change
beyond :data:`SIGNIFICANT` σ is one the verdict names; without any σ, changes above the
:data:`FLOOR` are named as such. The verdict quotes the depth difference as its median |·| over
the view: where a lens model folds (the corners), the RMS is carried by a few cells."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from stereorig.core import lens
from stereorig.core.calibrate.covariance import (
    CalibrationCovariance,
    depth_sensitivity,
    depth_sigma_per_point,
    project_both,
    rig_theta,
    triangulate_depth,
)
from stereorig.core.calibrate.depth_sigma_map import grid_pixels
from stereorig.core.errors import StereorigError

DISTANCES_M = (1.0, 2.0, 3.0, 4.0)
NX, NY = 12, 8  # the depth-difference grid
SIGNIFICANT = 3.0  # σ: a change beyond this is not noise
# without a σ: below these a change is rounding (a file written and read again: 1e-9)
FLOOR = {"deg": 1e-4, "mm": 1e-4, "px": 1e-4}
INTRINSICS = ("fx", "fy", "cx", "cy")


@dataclass(frozen=True)
class Change:
    name: str  # "yaw", "baseline", "left fx", …
    value: float  # B − A
    sigma: float  # √(σ_A² + σ_B²), NaN when neither file has one
    unit: str  # "deg", "mm", "px"

    @property
    def ratio(self) -> float:
        return abs(self.value) / self.sigma if np.isfinite(self.sigma) and self.sigma > 0 else float("nan")

    @property
    def significant(self) -> bool:
        if np.isfinite(self.ratio):
            return self.ratio > SIGNIFICANT
        return abs(self.value) > FLOOR[self.unit]

    def as_dict(self) -> dict:
        def num(v):
            return None if not np.isfinite(v) else float(v)

        return {
            "change": float(self.value),
            "sigma": num(self.sigma),
            "sigmas": num(self.ratio),
            "unit": self.unit,
            "significant": self.significant,
        }


@dataclass(frozen=True)
class DepthDifference:
    distance_m: float
    us: np.ndarray  # (NX,) px of the left image
    vs: np.ndarray  # (NY,) px
    pct: np.ndarray  # (NY, NX) signed %, NaN where a point is not in both views of A
    sigma_pct: float  # median σ of the difference the files' R, T σ predict; NaN without them

    @property
    def rms_pct(self) -> float:
        v = self.pct[np.isfinite(self.pct)]
        return float(np.sqrt(np.mean(v**2))) if len(v) else float("nan")

    @property
    def max_pct(self) -> float:
        v = self.pct[np.isfinite(self.pct)]
        return float(np.max(np.abs(v))) if len(v) else float("nan")

    @property
    def median_pct(self) -> float:
        v = self.pct[np.isfinite(self.pct)]
        return float(np.median(v)) if len(v) else float("nan")

    @property
    def typical_pct(self) -> float:
        """The median |difference| over the view: the RMS and the max are carried by the corners
        where a lens model folds (the real 752x480 set turned by 0.05°: a median of 0.49 %, an
        RMS of 360 %)."""
        v = self.pct[np.isfinite(self.pct)]
        return float(np.median(np.abs(v))) if len(v) else float("nan")

    def as_dict(self, grid: bool = False) -> dict:
        def num(v):
            return None if not np.isfinite(v) else float(v)

        out = {
            "distance_m": self.distance_m,
            "rms_pct": num(self.rms_pct),
            "max_pct": num(self.max_pct),
            "median_pct": num(self.median_pct),
            "typical_pct": num(self.typical_pct),
            "sigma_pct": num(self.sigma_pct),
        }
        if grid:
            out["u_px"] = [float(u) for u in self.us]
            out["v_px"] = [float(v) for v in self.vs]
            out["pct"] = [[num(x) for x in row] for row in self.pct]
        return out


@dataclass(frozen=True)
class CalibrationDiff:
    a_name: str
    b_name: str
    a_created: str
    b_created: str
    rotation: tuple  # Change pitch, yaw, roll (deg)
    baseline: Change  # mm
    baseline_pct: float
    intrinsics: tuple  # Change per camera and parameter (px)
    depth: tuple  # DepthDifference per distance
    working_distance_m: float | None = None
    notes: tuple = field(default=())
    same_parameters: bool = False

    def depth_at(self, z_m: float) -> DepthDifference | None:
        return next((d for d in self.depth if abs(d.distance_m - z_m) < 1e-9), None)

    @property
    def identical(self) -> bool:
        """Every parameter the same (a calibration against itself, or a copy of its file)."""
        return self.same_parameters

    @property
    def verdict(self) -> str:
        """The difference in words: "the same rig within noise (…)" or what moved, since when."""
        if self.identical:
            return "the same calibration: no parameter differs"
        since = f" since {_when(self.a_created) or self.a_name}"
        turned = [c for c in self.rotation if c.significant]
        others = [c for c in (self.baseline, *self.intrinsics) if c.significant]
        if not turned and not others:
            allc = [c for c in (*self.rotation, self.baseline, *self.intrinsics) if np.isfinite(c.ratio)]
            if not allc:
                return "the same rig within rounding (neither file has standard deviations to compare with)"
            big = max(allc, key=lambda c: c.ratio)
            return f"the same rig within noise (the largest change, {big.name}, is {big.ratio:.1f} σ)"
        parts = []
        if turned:
            parts.append(
                "the right camera turned "
                + " and ".join(f"{abs(c.value):.3g}° in {c.name}{_sig(c)}" for c in turned)
            )
        for c in others:
            if c.name == "baseline":
                parts.append(
                    f"the baseline {'grew' if c.value > 0 else 'shrank'} {abs(c.value):.3g} mm "
                    f"({self.baseline_pct:+.2g} %){_sig(c)}"
                )
        lens_changes = [c for c in others if c.name != "baseline"]
        if lens_changes:
            top = max(lens_changes, key=lambda c: c.ratio if np.isfinite(c.ratio) else abs(c.value))
            n = len(lens_changes)
            parts.append(f"{n} lens parameter(s) changed (most: {top.name} {top.value:+.3g} px{_sig(top)})")
        text = "; ".join(parts) + since
        zw = self.working_distance_m or 2.0
        d = self.depth_at(zw) or (self.depth[0] if self.depth else None)
        if d is not None and np.isfinite(d.typical_pct):
            text += f": depth differs by {d.typical_pct:.2g} % at {d.distance_m:g} m (median over the view"
            text += f", σ {d.sigma_pct:.2g} %)" if np.isfinite(d.sigma_pct) else ")"
        return text

    def as_dict(self) -> dict:
        zw = self.working_distance_m
        return {
            "a": {"file": self.a_name, "created": self.a_created},
            "b": {"file": self.b_name, "created": self.b_created},
            "rotation_change_deg": {c.name: c.as_dict() for c in self.rotation},
            "baseline_change_mm": {**self.baseline.as_dict(), "pct": float(self.baseline_pct)},
            "intrinsics_change_px": {c.name.replace(" ", "."): c.as_dict() for c in self.intrinsics},
            "depth_difference": [
                d.as_dict(grid=zw is not None and abs(d.distance_m - zw) < 1e-9) for d in self.depth
            ],
            "working_distance_m": zw,
            "notes": list(self.notes),
            "verdict": self.verdict,
        }


def _when(created: str) -> str:
    return (created or "")[:16].replace("T", " ") if created and created[:1].isdigit() else ""


def _sig(c: Change) -> str:
    return f", {c.ratio:.0f} σ" if np.isfinite(c.ratio) else " (no σ to compare with)"


def _std(calib, key: str) -> float:
    std = calib.std or {}
    # calibration_file reads "baseline_mm" back as "baseline.mm" (its first "_" turned to ".")
    v = std.get(key, std.get(key.replace("_", ".", 1)))
    return float(v) if v is not None and np.isfinite(v) and v > 0 else float("nan")


def _combined(a: float, b: float) -> float:
    if not (np.isfinite(a) or np.isfinite(b)):
        return float("nan")
    return float(np.hypot(np.nan_to_num(a), np.nan_to_num(b)))


def rotation_change_deg(a, b) -> tuple[float, float, float]:
    """(pitch, yaw, roll) of B's right camera relative to A's, in degrees (the module's signs)."""
    C = np.asarray(b.R, float) @ np.asarray(a.R, float).T
    w = np.degrees(cv2.Rodrigues(C)[0].ravel())
    return float(-w[0]), float(w[1]), float(-w[2])


def extrinsic_covariance(calib) -> CalibrationCovariance | None:
    """A diagonal covariance over the rig parameters with only the file's rotation and
    translation σ in it (None when the file has none)."""
    theta = rig_theta(calib)
    var = np.zeros(len(theta))
    r = [_std(calib, f"R.{a}_deg") for a in "xyz"]
    t = [_std(calib, f"T.{a}_mm") for a in "xyz"]
    if not any(np.isfinite(r + t)):
        return None
    var[-6:-3] = np.radians(np.nan_to_num(r)) ** 2
    var[-3:] = np.nan_to_num(t) ** 2
    return CalibrationCovariance(theta, np.diag(var), np.asarray(calib.left.D).size, float("nan"), 0)


def _depth_sigma(calib, cov, rays, z_m) -> float:
    if cov is None:
        return float("nan")
    step = np.where(np.diag(cov.cov) > 0, np.maximum(1e-6, 0.5 * np.sqrt(np.diag(cov.cov))), 0.0)
    G = depth_sensitivity(calib, z_m, rays, step)
    s = depth_sigma_per_point(cov, G)
    return float(np.median(s)) if len(s) else float("nan")


def depth_difference(a, b, z_m: float, nx: int = NX, ny: int = NY, cov_a=None, cov_b=None) -> DepthDifference:
    us, vs, px = grid_pixels(a.image_size, nx, ny)
    xy = lens.normalize(a.left, px)
    rays = np.column_stack([xy, np.ones(len(xy))])
    pl, pr, inside = project_both(a, rays * (1000.0 * z_m))
    pct = np.full(len(px), np.nan)
    if inside.any():
        pct[inside] = 100.0 * (triangulate_depth(b, pl[inside], pr[inside]) / (1000.0 * z_m) - 1.0)
    sa = _depth_sigma(a, cov_a, rays[inside], z_m) if inside.any() else float("nan")
    sb = _depth_sigma(b, cov_b, rays[inside], z_m) if inside.any() else float("nan")
    return DepthDifference(float(z_m), us, vs, pct.reshape(ny, nx), _combined(sa, sb))


def diff_calibrations(
    a, b, *, a_name: str = "A", b_name: str = "B", working_distance_m: float | None = None,
    distances_m=DISTANCES_M,
) -> CalibrationDiff:  # fmt: skip
    """What changed from calibration *a* to *b* (StereoCalibration, in that order)."""
    if tuple(a.image_size) != tuple(b.image_size):
        raise StereorigError(
            f"{a_name} is of {a.image_size[0]}x{a.image_size[1]} images and {b_name} of "
            f"{b.image_size[0]}x{b.image_size[1]}: not two calibrations of the same cameras' mode"
        )
    notes = []
    if (a.std or {}) and not any(k.startswith("R.") for k in (b.std or {})):
        notes.append(f"{b_name} has no rotation σ (a range correction drops it): {a_name}'s alone is used")
    pitch, yaw, roll = rotation_change_deg(a, b)
    rotation = tuple(
        Change(n, v, _combined(_std(a, k), _std(b, k)), "deg")
        for n, v, k in (("pitch", pitch, "R.x_deg"), ("yaw", yaw, "R.y_deg"), ("roll", roll, "R.z_deg"))
    )
    db = float(b.baseline_mm - a.baseline_mm)
    baseline = Change("baseline", db, _combined(_std(a, "baseline_mm"), _std(b, "baseline_mm")), "mm")
    intr = []
    for side in ("left", "right"):
        ca, cb = getattr(a, side), getattr(b, side)
        for p in INTRINSICS:
            key = f"{side}.{p}"
            v = float(getattr(cb, p) - getattr(ca, p))
            intr.append(Change(f"{side} {p}", v, _combined(_std(a, key), _std(b, key)), "px"))
    zs = list(distances_m)
    if working_distance_m and all(abs(z - working_distance_m) > 1e-9 for z in zs):
        zs.append(float(working_distance_m))
    cov_a, cov_b = extrinsic_covariance(a), extrinsic_covariance(b)
    depth = tuple(depth_difference(a, b, z, cov_a=cov_a, cov_b=cov_b) for z in sorted(zs))
    return CalibrationDiff(
        a_name, b_name, a.created or "", b.created or "", rotation, baseline,
        100.0 * db / a.baseline_mm if a.baseline_mm else float("nan"), tuple(intr), depth,
        float(working_distance_m) if working_distance_m else None, tuple(notes), _same(a, b),
    )  # fmt: skip


def _same(a, b) -> bool:
    arrays = [(getattr(a, s).K, getattr(b, s).K) for s in ("left", "right")]
    arrays += [(getattr(a, s).D, getattr(b, s).D) for s in ("left", "right")]
    arrays += [(a.R, b.R), (a.T, b.T)]
    return all(np.array_equal(np.asarray(x, float), np.asarray(y, float)) for x, y in arrays)


def diff_files(path_a, path_b, working_distance_m: float | None = None) -> CalibrationDiff:
    """diff_calibrations of two calibration files (named by their file names)."""
    from pathlib import Path

    from stereorig.core.io import load_calibration

    a, _ = load_calibration(path_a)
    b, _ = load_calibration(path_b)
    return diff_calibrations(
        a, b, a_name=Path(path_a).name, b_name=Path(path_b).name, working_distance_m=working_distance_m
    )


PCT_FLOOR = 5e-4  # % of depth: below it a difference is float noise, printed as 0


def summary_lines(d: CalibrationDiff) -> list[str]:
    """The diff for a person to read (``stereorig diff``, and after ``reestimate``/``correct``)."""

    def ch(c: Change, fmt: str):
        s = fmt.format(c.value if abs(c.value) > 1e-12 else 0.0)  # not "-0.0000°"
        return s + (f" (σ {c.sigma:.2g}, {c.ratio:.1f} σ)" if np.isfinite(c.ratio) else " (no σ)")

    when = _when(d.a_created)
    head = f"{d.b_name} against {d.a_name}" + (f" (created {when})" if when else "")
    if d.identical:  # not four lines of "3.71e-11 %" (float noise) before saying so
        return [head, f"verdict: {d.verdict}"]

    def pct(v: float, signed: str = "") -> str:
        """A depth difference to 3 digits, 0 below what the file's digits carry (5e-4 %)."""
        return f"{0.0 if abs(v) < PCT_FLOOR else v:{signed}.3g}"

    lines = [
        head,
        "rotation of the right camera: " + ", ".join(f"{c.name} " + ch(c, "{:+.4f}°") for c in d.rotation),
        f"baseline: {ch(d.baseline, '{:+.3f} mm')}, {d.baseline_pct:+.3f} %",
    ]
    moved = [c for c in d.intrinsics if c.value != 0]
    if moved:
        lines.append("lenses: " + ", ".join(f"{c.name} " + ch(c, "{:+.3f} px") for c in moved))
    for x in d.depth:
        tag = (
            " (working distance)"
            if d.working_distance_m and abs(x.distance_m - d.working_distance_m) < 1e-9
            else ""
        )
        sig = f", σ {x.sigma_pct:.2g} %" if np.isfinite(x.sigma_pct) else ""
        lines.append(
            f"  depth at {x.distance_m:g} m{tag}: {pct(x.typical_pct)} % median |difference| "
            f"({pct(x.median_pct, '+')} % signed), {pct(x.rms_pct)} % RMS, {pct(x.max_pct)} % max{sig}"
            if np.isfinite(x.rms_pct)
            else f"  depth at {x.distance_m:g} m{tag}: not seen by both cameras"
        )
    lines += [f"note: {n}" for n in d.notes]
    lines.append(f"verdict: {d.verdict}")
    return lines
