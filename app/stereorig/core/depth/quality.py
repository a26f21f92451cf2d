"""Depth quality over a box on a flat target, as Intel RealSense's Depth Quality Tool defines
it (librealsense tools/depth-quality): fill rate, Z accuracy, plane-fit RMS and subpixel RMS.

On the matcher's per-pixel disparity in the box (not the refined box distance):

- fill rate = valid pixels / pixels in the box × 100;
- a least-squares plane through the box's 3D points (SVD of the centred points); the signed
  distances of the points to it, the lowest and highest 0.5 % dropped, the plane refitted on
  the rest;
- plane-fit RMS = RMS of those distances (mm, and % of the distance to the plane);
- subpixel RMS = RMS of f·B/Z − f·B/Z_plane over the same pixels (px), Z_plane where each
  pixel's ray meets the plane;
- Z accuracy (given the true distance) = median of Z − Z_true over the box, % of Z_true,
  Z in the raw left camera frame (positive: the target is measured too far).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from stereorig.core.errors import StereorigError
from stereorig.core.rectification import RectifyGeometry

MIN_PLANE_POINTS = 30  # fewer valid pixels than this: no plane, no metrics
TRIM_FRACTION = 0.005  # dropped at each end of the residuals
# a subpixel RMS above this is no flat wall's: the synthetic rig's flat target measured
# 0.04-0.2 px from 1 to 4 m; a box across the edge of a card on the Depth step, 3.8 px
NOT_FLAT_SUBPIXEL_RMS_PX = 1.0


class QualityError(StereorigError):
    """The box cannot be judged (too few valid pixels for a plane)."""


@dataclass(frozen=True)
class FlatWallMetrics:
    fill_rate_pct: float
    plane_fit_rms_mm: float
    plane_fit_rms_pct: float
    subpixel_rms_px: float
    distance_m: float  # from the camera to the fitted plane along the box's centre ray
    points: int  # valid pixels used
    median_depth_m: float  # median Z of the box's valid pixels, raw left camera frame
    z_accuracy_pct: float | None = None  # only with the true distance

    @property
    def flat(self) -> bool:
        """Whether the box looks like one flat surface (else the figures describe an edge)."""
        return self.subpixel_rms_px <= NOT_FLAT_SUBPIXEL_RMS_PX

    def as_dict(self) -> dict:
        d = asdict(self)
        if d["z_accuracy_pct"] is None:
            del d["z_accuracy_pct"]
        d["flat"] = self.flat
        return d


def z_accuracy_pct(median_depth_m: float, true_distance_m: float) -> float:
    """The median signed depth error, % of the true distance (the median of Z - Z_true is the
    median of Z minus Z_true)."""
    return float(100.0 * (median_depth_m - true_distance_m) / true_distance_m)


def _plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane: the centroid and the eigenvector of the smallest eigenvalue of the
    3x3 scatter matrix (the same plane as the SVD of the centred points, at a fraction of the
    cost for thousands of points)."""
    c = points.mean(axis=0)
    d = points - c
    _, vecs = np.linalg.eigh(d.T @ d)
    n = vecs[:, 0]
    return c, n if n[2] < 0 else -n  # normal towards the camera


def flat_wall_metrics(
    geom: RectifyGeometry,
    disp: np.ndarray,
    roi_rect: tuple[int, int, int, int],
    true_distance_m: float | None = None,
    step: int = 1,
) -> FlatWallMetrics:
    """The Depth Quality Tool's metrics over a box of the rectified left view (see the module
    docstring). Raises QualityError when the box has fewer than MIN_PLANE_POINTS valid pixels.
    *step* > 1 takes every step-th pixel of each row and column: for a disparity matched at
    scale 1/step and enlarged (the live loop), those are the matched pixels, each once; the
    others repeat them (a 213x120 box at 1280x720 cost ~10 ms a time on the live workers)."""
    x, y, w, h = (int(v) for v in roi_rect)
    step = max(1, int(step))
    sub = disp[y : y + h : step, x : x + w : step]
    valid = np.isfinite(sub) & (sub > 0)
    n_box = max(1, sub.size)
    n = int(valid.sum())
    fill = 100.0 * n / n_box
    if n < MIN_PLANE_POINTS:
        raise QualityError(
            f"only {n} of {n_box} pixels in the box have a disparity ({fill:.0f} % fill); "
            f"a plane needs at least {MIN_PLANE_POINTS}: put the box on a textured flat target"
        )
    ys, xs = np.nonzero(valid)
    d = sub[valid].astype(np.float64)
    Q = geom.Q
    u, v = xs * step + x, ys * step + y
    hom = np.stack([u, v, d, np.ones_like(d)], 1) @ Q.T
    pts = hom[:, :3] / hom[:, 3:4]  # mm, rectified left frame
    c, nrm = _plane(pts)
    res = (pts - c) @ nrm
    lo, hi = np.quantile(res, [TRIM_FRACTION, 1 - TRIM_FRACTION])
    keep = (res >= lo) & (res <= hi)
    if keep.sum() >= MIN_PLANE_POINTS:
        c, nrm = _plane(pts[keep])
        res = (pts[keep] - c) @ nrm
    else:
        keep = np.ones(len(pts), bool)
    # the plane along each pixel's ray: ray r = K⁻¹ (u, v, 1) in the rectified frame
    f = geom.focal_px
    cx, cy = -Q[0, 3], -Q[1, 3]
    rays = np.stack([(u[keep] - cx) / f, (v[keep] - cy) / f, np.ones(int(keep.sum()))], 1)
    denom = rays @ nrm
    with np.errstate(divide="ignore", invalid="ignore"):
        z_plane = (c @ nrm) / denom
    fb = f * geom.baseline_mm
    d_plane = fb / z_plane
    sub_rms = float(np.sqrt(np.nanmean((d[keep] - d_plane) ** 2)))
    # distance to the plane along the box's centre ray
    centre_ray = np.array([(x + (w - 1) / 2 - cx) / f, (y + (h - 1) / 2 - cy) / f, 1.0])
    t = (c @ nrm) / (centre_ray @ nrm)
    dist_mm = float(np.linalg.norm(centre_ray * t))
    rms_mm = float(np.sqrt(np.mean(res**2)))
    z_med = float(np.median((pts @ geom.R1)[:, 2])) * 1e-3  # X_raw = R1ᵀ X_rect, row by row
    z_acc = None
    if true_distance_m is not None:
        z_acc = z_accuracy_pct(z_med, true_distance_m)
    return FlatWallMetrics(
        fill_rate_pct=float(fill),
        plane_fit_rms_mm=rms_mm,
        plane_fit_rms_pct=float(100.0 * rms_mm / dist_mm),
        subpixel_rms_px=sub_rms,
        distance_m=dist_mm * 1e-3,
        points=int(keep.sum()),
        median_depth_m=z_med,
        z_accuracy_pct=z_acc,
    )


def wall_metrics_or_none(geom, disp, roi_rect, true_distance_m=None, step: int = 1) -> FlatWallMetrics | None:
    """flat_wall_metrics, or None where the box has too few valid pixels for a plane (for the
    live read-out and the range rows, which show the metrics only when there are some)."""
    try:
        return flat_wall_metrics(geom, disp, roi_rect, true_distance_m, step=step)
    except QualityError:
        return None
