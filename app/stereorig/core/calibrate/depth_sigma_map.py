"""Where the calibration is weak: the depth σ the covariance predicts, cell by cell over the view.

mrcal draws a camera's projection uncertainty over its image at a chosen distance: lowest where,
and at the range where, the boards were seen. :func:`depth_sigma_map` does the same for the
rig's depth: a grid of pixels of the left image, each seen at the working distance, its depth
triangulated through calibrations whose parameters move as the covariance says
(covariance.depth_sensitivity), and the linearised relative σ of that depth per cell
(covariance.depth_sigma_per_point). The RMS of the cells is what ``depth_sigma_pct`` reports.

Opposite thirds of the view (left and right, top and bottom) are compared; when one's median σ is
well above the other's (:data:`WEAK_RATIO`), :meth:`DepthSigmaMap.advice` says where to add pairs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereorig.core import lens
from stereorig.core.calibrate.covariance import (
    calibration_covariance,
    depth_sensitivity,
    depth_sigma_per_point,
    project_both,
    sensitivity_steps,
)

NX, NY = 16, 10  # cells across and down the view
MARGIN = 0.03  # of the width and height left out at the edges (the corners fold in some lenses)
# a third's median σ over the opposite third's beyond which the advice names it: on the synthetic
# rig (4 seeds, 20 pairs, at the boards' distance, 1 m and 2 m) boards over the whole view give
# 0.73-1.81, boards only in its left half 2.79-7.12 for the right third
WEAK_RATIO = 2.2
BANDS = {
    "x": ("left third", "middle third (left to right)", "right third"),
    "y": ("top third", "middle third (top to bottom)", "bottom third"),
}
TIPS = {
    "left third": "the board in the left third of the view",
    "right third": "the board in the right third of the view",
    "top third": "the board in the top third of the view",
    "bottom third": "the board in the bottom third of the view",
}


FOLD_PCT = 100.0  # a σ beyond it: the depth there means nothing, its digits neither


@dataclass(frozen=True)
class DepthSigmaMap:
    """σ (%) of the depth at *distance_m* per cell: ``sigma_pct[row, col]`` at pixel
    (``us[col]``, ``vs[row]``) of the left image; NaN where a point there is not in both views."""

    distance_m: float
    us: np.ndarray  # (NX,) px
    vs: np.ndarray  # (NY,) px
    sigma_pct: np.ndarray  # (NY, NX)
    image_size: tuple

    @property
    def rms_pct(self) -> float:
        v = self.sigma_pct[np.isfinite(self.sigma_pct)]
        return float(np.sqrt(np.mean(v**2))) if len(v) else float("nan")

    @property
    def median_pct(self) -> float:
        """The typical cell's σ: the RMS is carried by the corners where a lens model folds (the
        real 752x480 set: a median of 0.05 %, corners of 10³ %, an RMS of 640 %)."""
        v = self.sigma_pct[np.isfinite(self.sigma_pct)]
        return float(np.median(v)) if len(v) else float("nan")

    @property
    def max_pct(self) -> float:
        v = self.sigma_pct[np.isfinite(self.sigma_pct)]
        return float(np.max(v)) if len(v) else float("nan")

    def describe(self) -> str:
        """One line: "predicted depth σ at 2 m: 0.29 % median over the view, up to 7.7 %"."""
        if not np.isfinite(self.median_pct):
            return (
                f"predicted depth σ at {self.distance_m:.2g} m: not known (the pairs do not determine "
                "every parameter the calibration estimated)"
            )
        return (
            f"predicted depth σ at {self.distance_m:.2g} m: {self.median_pct:.2g} % median over the view, "
            + self._worst()
        )

    def _worst(self) -> str:
        """The largest σ: "up to 7.7 %", or where σ passes 100 % (a depth not to trust) in words ("up to
        6.2e+03 %" said nothing a technician could use)."""
        if self.max_pct < FOLD_PCT:
            return f"up to {self.max_pct:.2g} %"
        over = np.nan_to_num(self.sigma_pct, nan=0.0) >= FOLD_PCT
        inner = over[1:-1, 1:-1]
        if not inner.any():  # the outer ring only: where the lens model folds
            corners = not over[1:-1, :].any() and not over[:, 1:-1].any()
            where = "at the corners" if corners else "at the edges"
            return f"above {FOLD_PCT:.0f} % {where} of the view (the lens model folds there)"
        n = f"{int(over.sum())} of {over.size}"
        return f"above {FOLD_PCT:.0f} % in {n} cells (depth there is not to trust)"

    def bands(self) -> dict:
        """The median σ (%) of each third of the view, by name ("left third", …, "bottom third"),
        over the cells inside the map's outer ring: the view's edges are less certain on every
        capture (the left edge's right-camera pixels are near that camera's own edge, the
        corners are where the distortion is largest), and a median is not carried by them."""
        s = self.sigma_pct[1:-1, 1:-1]
        us, vs = self.us[1:-1], self.vs[1:-1]
        w, h = self.image_size
        out = {}
        for axis, names, pos, size in (("x", BANDS["x"], us, w), ("y", BANDS["y"], vs, h)):
            which = np.minimum((3 * pos / size).astype(int), 2)
            for k, name in enumerate(names):
                cells = s[:, which == k] if axis == "x" else s[which == k, :]
                v = cells[np.isfinite(cells)]
                out[name] = float(np.median(v)) if len(v) else float("nan")
        return out

    def weakest(self) -> tuple[str, float, float] | None:
        """(the worse of two opposite thirds, its σ %, the opposite third's σ %) on the axis where
        they differ most; None without finite cells. Opposite thirds, not the worst against the
        middle: the view's corners are always less certain (farther from the boards' middle,
        where the distortion is largest), on both sides alike."""
        b = self.bands()
        best = None
        for names in BANDS.values():
            a, c = b[names[0]], b[names[2]]
            if not (np.isfinite(a) and np.isfinite(c)) or min(a, c) <= 0:
                continue
            (lo, _), (hi, name) = sorted([(a, names[0]), (c, names[2])])
            if best is None or hi / lo > best[1] / best[2]:
                best = (name, hi, lo)
        return best

    def advice(self) -> str:
        """One sentence for the Capture advice, or "" when no third of the view stands out."""
        w = self.weakest()
        if w is None or w[1] < WEAK_RATIO * w[2]:
            return ""
        name, hi, lo = w
        tip = TIPS.get(name, "the board in the middle of the view")
        return (
            f"depth is least certain in the {name} of the view (σ {hi:.2g} % vs {lo:.2g} % at "
            f"{self.distance_m:.2g} m): add pairs with {tip}"
        )

    def as_dict(self) -> dict:
        """For ``calibrate --json``: the grid (rows top to bottom, null where not seen by both)."""
        return {
            "distance_m": self.distance_m,
            "u_px": [float(u) for u in self.us],
            "v_px": [float(v) for v in self.vs],
            "sigma_pct": [[None if not np.isfinite(x) else float(x) for x in row] for row in self.sigma_pct],
            "rms_pct": None if not np.isfinite(self.rms_pct) else self.rms_pct,
            "median_pct": None if not np.isfinite(self.median_pct) else self.median_pct,
            "max_pct": None if not np.isfinite(self.max_pct) else self.max_pct,
            "thirds_pct": {k: (None if not np.isfinite(v) else v) for k, v in self.bands().items()},
            "advice": self.advice(),
        }


def grid_pixels(image_size, nx: int = NX, ny: int = NY, margin: float = MARGIN):
    w, h = image_size
    us = np.linspace(margin * w, (1 - margin) * w, nx)
    vs = np.linspace(margin * h, (1 - margin) * h, ny)
    return us, vs, np.array([(u, v) for v in vs for u in us], np.float64)


def sigma_map_from(cov, calib, z_m: float, nx: int = NX, ny: int = NY) -> DepthSigmaMap:
    """The map of a covariance (covariance.CalibrationCovariance) of *calib* at *z_m* metres."""
    us, vs, px = grid_pixels(calib.image_size, nx, ny)
    xy = lens.normalize(calib.left, px)
    rays = np.column_stack([xy, np.ones(len(xy))])
    _, _, inside = project_both(calib, rays * (1000.0 * z_m))
    out = np.full(len(px), np.nan)
    if inside.any() and np.all(np.isfinite(cov.cov)):
        G = depth_sensitivity(calib, z_m, rays[inside], sensitivity_steps(cov))
        out[inside] = depth_sigma_per_point(cov, G)
    return DepthSigmaMap(float(z_m), us, vs, out.reshape(ny, nx), tuple(calib.image_size))


def depth_sigma_map(result, z_m: float, nx: int = NX, ny: int = NY) -> DepthSigmaMap:
    """The map of a CalibrationResult at *z_m* metres (its covariance, κ included)."""
    return sigma_map_from(calibration_covariance(result), result.calibration, z_m, nx, ny)


def outcome_sigma_map(outcome) -> DepthSigmaMap:
    """The map of a workflow.CalibrationOutcome at its working distance."""
    from stereorig.core.calibrate.crossval import board_distance_m

    z = float(outcome.working_distance_m or board_distance_m(outcome.result))
    held = getattr(outcome, "sigma_map", None)  # made once with the verdict (its advice)
    if held is not None and abs(held.distance_m - z) < 1e-9:
        return held
    return depth_sigma_map(outcome.result, z)


def sigma_map_image(smap: DepthSigmaMap, width: int = 640, vmax: float | None = None) -> np.ndarray:
    """The map as a BGR image of the view's aspect (cv2's viridis: dark where σ is low, yellow
    where it is high, from 0 to *vmax*: the largest σ, or 10 times the median when the corners
    run far beyond it; grey where a point is not in both views), each cell's σ written in it."""
    s = smap.sigma_pct
    top = vmax or (min(smap.max_pct, 10 * smap.median_pct) if np.isfinite(smap.max_pct) else 1.0)
    return grid_image(s, smap.image_size, width, 0.0, top)


def label_scale(shape, image_size, width: int, label_every: int = 1) -> float:
    """cv2's font scale of the values grid_image writes: as large as a label's room allows (one
    cell, or *label_every* cells across), at most 0.6 a cell."""
    import cv2

    ny, nx = shape
    w, h = image_size
    cw, ch = width / nx, width * h / w / ny
    (w4, h4), _ = cv2.getTextSize("-0.00", cv2.FONT_HERSHEY_SIMPLEX, 1.0, 1)
    k = max(1, int(label_every))
    return max(0.25, min(0.85 * k * cw / w4, 0.45 * k * ch / h4, 0.6 * k))


def grid_image(
    values, image_size, width: int, lo: float, hi: float, diverging: bool = False, label_every: int = 1
) -> np.ndarray:
    """A (rows, cols) grid of values over the view as a BGR image *width* px wide, each cell's
    value written in it (or, *label_every* k > 1, each k x k block's mean, k times larger:
    the Compare tab's map shown small had tiny overlapping numbers): viridis from *lo* to *hi*, or
    (*diverging*) blue below 0, red above, white at 0 with ±*hi* the ends; grey where NaN."""
    import cv2

    s = np.asarray(values, float)
    w, h = image_size
    height = int(round(width * h / w))
    if diverging:
        t = np.clip(np.nan_to_num(s) / max(hi, 1e-12), -1, 1)
        a = np.abs(t)[..., None]
        red, blue, white = np.array([40, 40, 215.0]), np.array([200, 90, 30.0]), np.full(3, 255.0)
        col = np.where(t[..., None] >= 0, white + a * (red - white), white + a * (blue - white))
        col = col.astype(np.uint8)
        dark = a[..., 0] > 0.6
    else:
        u8 = np.clip(255 * (np.nan_to_num(s, nan=lo) - lo) / max(hi - lo, 1e-12), 0, 255).astype(np.uint8)
        col = cv2.applyColorMap(u8, cv2.COLORMAP_VIRIDIS)
        dark = u8 <= 150
    col[~np.isfinite(s)] = (90, 90, 90)
    img = cv2.resize(col, (width, height), interpolation=cv2.INTER_NEAREST)
    ny, nx = s.shape
    cw, ch = width / nx, height / ny
    k = max(1, int(label_every))
    scale = label_scale(s.shape, image_size, width, k)
    thick = 1 if scale < 1.0 else 2
    for r0 in range(0, ny, k):
        for c0 in range(0, nx, k):
            block = s[r0 : r0 + k, c0 : c0 + k]
            if not np.isfinite(block).any():
                continue
            v = float(np.nanmean(block)) if k > 1 else float(block[0, 0])  # the block's mean
            text = short_value(v)
            (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
            bw, bh = block.shape[1] * cw, block.shape[0] * ch
            org = (int(c0 * cw + (bw - tw) / 2), int(r0 * ch + (bh + th) / 2))
            ink = (255, 255, 255) if dark[r0 : r0 + k, c0 : c0 + k].mean() > 0.5 else (0, 0, 0)
            cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, ink, thick, cv2.LINE_AA)
    return img


def short_value(v: float) -> str:
    """A cell's value in at most 5 characters: 0.05, 1.2, 23, >99 (a corner where the lens model
    folds reaches 10³ %: its digits say nothing more)."""
    a = abs(v)
    if a >= 99.5:
        return ">99" if v > 0 else "<-99"
    return f"{v:.0f}" if a >= 9.95 else f"{v:.1f}" if a >= 0.995 else f"{v:.2f}"
