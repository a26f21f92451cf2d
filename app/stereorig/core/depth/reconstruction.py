"""Disparity to 3D, point clouds and measurements.

Frames: the *rectified left* camera frame (what Q gives, x right, y down, z forward) and the
*raw left* camera frame (what a user means by "distance from the camera"): X_raw = R1^T X_rect.
Units: metres for clouds and measurements, millimetres inside calibrations.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.rectification import RectifyGeometry, rectify_points


@dataclass(frozen=True)
class PointCloud:
    """xyz (N, 3) float32 metres in the rectified left camera frame; rgb (N, 3) uint8."""

    xyz: np.ndarray
    rgb: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.xyz)


def depth_from_disparity(disp: np.ndarray, geom: RectifyGeometry) -> np.ndarray:
    """Z in mm of the rectified left frame; NaN where the disparity is invalid or <= 0."""
    Q = geom.Q
    # Z = f / (d*Q32 + Q33) for Q of OpenCV's stereoRectify
    with np.errstate(divide="ignore", invalid="ignore"):
        w = disp * np.float32(Q[3, 2]) + np.float32(Q[3, 3])
        z = np.float32(Q[2, 3]) / w
    z[~(z > 0)] = np.nan
    return z


_GRIDS: dict = {}


def _grid(shape, step):
    key = (shape, step)
    if key not in _GRIDS:
        h, w = shape
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        _GRIDS.clear()
        _GRIDS[key] = (xs * step, ys * step)
    return _GRIDS[key]


def make_cloud(
    disp: np.ndarray,
    geom: RectifyGeometry,
    colour: np.ndarray | None = None,
    max_depth_m: float = 5.0,
    min_depth_m: float = 0.05,
    step: int = 1,
    x_range_m: tuple[float, float] | None = None,
    y_range_m: tuple[float, float] | None = None,
) -> PointCloud:
    """Points from a disparity map: depth cut, optional x/y crop, decimation by *step*,
    colours from the rectified left view (BGR in, RGB out; a view smaller than the disparity,
    as the live loop makes when matching below scale 1, is sampled at the same places)."""
    d = disp[::step, ::step]
    xs, ys = _grid(d.shape, step)
    Q = geom.Q
    with np.errstate(divide="ignore", invalid="ignore"):
        W = d * np.float32(Q[3, 2] * 1e3) + np.float32(Q[3, 3] * 1e3)  # mm -> m
        Z = np.float32(Q[2, 3]) / W
        keep = (Z > min_depth_m) & (Z <= max_depth_m)
        Wk = W[keep]
        X = (xs[keep] + np.float32(Q[0, 3])) / Wk
        Y = (ys[keep] + np.float32(Q[1, 3])) / Wk
        Zk = Z[keep]
        if x_range_m is not None or y_range_m is not None:
            sel = np.ones(len(Zk), bool)
            if x_range_m is not None:
                sel &= (X >= x_range_m[0]) & (X <= x_range_m[1])
            if y_range_m is not None:
                sel &= (Y >= y_range_m[0]) & (Y <= y_range_m[1])
            X, Y, Zk = X[sel], Y[sel], Zk[sel]
            keep[keep] = sel
    xyz = np.stack([X, Y, Zk], -1).astype(np.float32, copy=False)
    rgb = None
    if colour is not None:
        H, W = disp.shape
        hc, wc = colour.shape[:2]
        k = H // hc if hc and H % hc == 0 and W == wc * (H // hc) else 0
        if (hc, wc) == (H, W):
            c = colour[::step, ::step]
        elif k and step % k == 0:  # an exact fraction: a slice (fancy indexing took 2.5x longer)
            c = colour[:: step // k, :: step // k]
        else:  # the matched pixel each kept pixel's disparity came from (INTER_NEAREST's floor)
            rows = np.minimum((np.arange(0, H, step) * (hc / H)).astype(np.intp), hc - 1)
            cols = np.minimum((np.arange(0, W, step) * (wc / W)).astype(np.intp), wc - 1)
            c = colour[rows[:, None], cols[None, :]]
        if c.ndim == 2:
            c = np.repeat(c[..., None], 3, axis=2)
        rgb = c[keep][:, ::-1].copy()
    return PointCloud(xyz, rgb)


# The smallest disparity σ a box is given: OpenCV's remap places samples on a 1/32-px grid in
# each view, a uniform error of √2·(1/32)/√12 = 0.013 px between the two, rounded up. It is
# the same in every frame of a still scene, so averaging frames does not shrink it.
SIGMA_FLOOR_PX = 0.015


def calibration_depth_sigma(calib) -> tuple[float, float]:
    """What the calibration's own uncertainty (its ``std``: focal lengths, baseline, the
    relative rotation) adds to every depth: a relative σ from focal length and baseline, and a
    disparity σ in px from the yaw (a yaw error δψ shifts every disparity by f·δψ, so its
    share of the depth error grows with distance). (0, 0) for a calibration without std."""
    std = getattr(calib, "std", None) or {}
    f = float(calib.left.fx)
    rel2 = (std.get("baseline_mm", 0.0) / max(1e-9, calib.baseline_mm)) ** 2
    rel2 += (0.5 * np.hypot(std.get("left.fx", 0.0), std.get("right.fx", 0.0)) / f) ** 2
    disp_px = f * np.radians(std.get("R.y_deg", 0.0))
    return float(np.sqrt(rel2)), float(disp_px)


def depth_uncertainty(z_m, focal_px: float, baseline_m: float, sigma_d_px: float = 0.25):
    """Expected depth error sigma_Z = Z^2 * sigma_d / (f * B) in metres."""
    z = np.asarray(z_m, float)
    return z * z * sigma_d_px / (focal_px * baseline_m)


@dataclass(frozen=True)
class RegionMeasurement:
    """A region's distance. ``point_rect_m`` is the region's centre in the rectified left
    frame, ``point_raw_m`` the same point in the raw left camera frame."""

    distance_m: float
    depth_m: float
    disparity_px: float
    median_disparity_px: float
    valid_fraction: float
    uncertainty_m: float
    point_rect_m: np.ndarray
    point_raw_m: np.ndarray
    refined: bool
    roi_rect: tuple[int, int, int, int]
    uncertainty_floor_m: float = 0.0  # the part of uncertainty_m that averaging frames keeps

    def as_dict(self) -> dict:
        return {
            "distance_m": self.distance_m,
            "depth_m": self.depth_m,
            "disparity_px": self.disparity_px,
            "median_disparity_px": self.median_disparity_px,
            "valid_fraction": self.valid_fraction,
            "uncertainty_m": self.uncertainty_m,
            "point_m": self.point_raw_m.tolist(),
            "refined": self.refined,
            "roi_rectified": list(self.roi_rect),
        }


def roi_to_rectified(
    calib, geom: RectifyGeometry, roi: tuple[int, int, int, int]
) -> tuple[int, int, int, int]:
    """Map a box in raw left-image pixels to the rectified left image (bounding box of its
    rectified outline), clipped to the image."""
    x, y, w, h = roi
    n = 8
    t = np.linspace(0, 1, n)
    outline = np.concatenate(
        [
            np.stack([x + t * w, np.full(n, y)], 1),
            np.stack([np.full(n, x + w), y + t * h], 1),
            np.stack([x + w - t * w, np.full(n, y + h)], 1),
            np.stack([np.full(n, x), y + h - t * h], 1),
        ]
    )
    r = rectify_points(calib, geom, outline, "left")
    W, H = geom.size
    x0, y0 = np.clip(np.floor(r.min(0)), 0, [W - 1, H - 1]).astype(int)
    x1, y1 = np.clip(np.ceil(r.max(0)), 0, [W, H]).astype(int)
    return int(x0), int(y0), int(max(1, x1 - x0)), int(max(1, y1 - y0))


def _point_from(geom: RectifyGeometry, x: float, y: float, d: float) -> np.ndarray:
    v = geom.Q @ np.array([x, y, d, 1.0])
    return v[:3] / v[3] * 1e-3


class RawViews:
    """The raw pair behind a rectified result, resampled precisely on demand: refine_plane asks
    for the window it needs (see RectifyMaps.resample_window)."""

    def __init__(self, maps, left: np.ndarray, right: np.ndarray):
        self.maps, self.left, self.right = maps, left, right

    def window(self, x0: int, y0: int, x1: int, y1: int):
        return self.maps.resample_window(self.left, self.right, x0, y0, x1, y1)

    def coarse_window(self, x0: int, y0: int, x1: int, y1: int):
        """The same window resampled bilinearly: for checks that correlate, not measure."""
        return self.maps.resample_window(self.left, self.right, x0, y0, x1, y1, cv2.INTER_LINEAR)


MIN_VALID_SHARE = 0.25  # of the box's pixels with a disparity, to give the box a distance
MAX_REFINE_PIXELS = 1600  # a bigger box is refined on a regular subgrid of about this many


def region_problem(
    geom: RectifyGeometry,
    disp: np.ndarray,
    roi_rect: tuple[int, int, int, int],
    search_range: tuple[float, float] | None = None,
) -> str:
    """Why a box of the rectified left view gets no distance, in one sentence ("" if it can
    be measured): off the part both cameras see, too small a valid share, or a disparity at
    the edge of the matcher's search range (min, max px)."""
    x, y, w, h = (int(v) for v in roi_rect)
    vx, vy, vw, vh = geom.valid_roi
    inside = max(0, min(x + w, vx + vw) - max(x, vx)) * max(0, min(y + h, vy + vh) - max(y, vy))
    if vw > 0 and vh > 0 and inside < 0.5 * max(1, w * h):
        return "the box is off the part of the image both cameras see: move it onto the target"
    sub = disp[y : y + h, x : x + w]
    valid = np.isfinite(sub) & (sub > 0)
    frac = float(valid.sum()) / max(1, sub.size)
    if valid.sum() < 8 or frac < MIN_VALID_SHARE:
        return (
            f"only {100 * frac:.0f} % of the box has a disparity (at least {100 * MIN_VALID_SHARE:.0f} % "
            "needed): too little texture there, or the box is off the target"
        )
    if search_range is not None:
        lo, hi = (float(v) for v in search_range)
        med = float(np.median(sub[valid]))
        if med >= hi - 1.5:
            return (
                f"the box's disparity ({med:.1f} px) is at the top of the search range "
                f"({lo:.0f}-{hi:.0f} px): the target is nearer than the matcher can see; "
                "raise the disparities searched (num_disparities)"
            )
        if lo > 0 and med <= lo + 0.5:
            return (
                f"the box's disparity ({med:.1f} px) is at the bottom of the search range ({lo:.0f}-{hi:.0f} "
                "px): the target is farther than the matcher can see; lower the min disparity (min_disparity)"
            )
    return ""


def measure_box(
    geom: RectifyGeometry,
    disp: np.ndarray,
    roi_rect: tuple[int, int, int, int],
    rect_left: np.ndarray | None = None,
    rect_right: np.ndarray | None = None,
    refine: bool = True,
    sigma_floor_px: float = SIGMA_FLOOR_PX,
    views: RawViews | None = None,
    calib_sigma: tuple[float, float] = (0.0, 0.0),
    search_range: tuple[float, float] | None = None,
) -> tuple[RegionMeasurement | None, str]:
    """Distance to a region of the rectified left view: the median disparity of the region's
    valid pixels, then (given the rectified images, or better *views* of the raw pair) a
    sub-pixel refinement that fits a plane d = a + b*dx + c*dy with photometric gain and offset
    to the image intensities of the inlier pixels. The σ combines the fit's (a sandwich
    estimate), the resampling floor and *calib_sigma* (see calibration_depth_sigma). Returns
    (measurement, "") or (None, why the box cannot be measured, in one sentence)."""
    problem = region_problem(geom, disp, roi_rect, search_range)
    if problem:
        return None, problem
    x, y, w, h = (int(v) for v in roi_rect)
    sub = disp[y : y + h, x : x + w]
    valid = np.isfinite(sub) & (sub > 0)
    n = int(valid.sum())
    frac = n / max(1, sub.size)
    vals = sub[valid]
    med = float(np.median(vals))
    mad = float(np.median(np.abs(vals - med))) * 1.4826
    tol = max(1.0, 3 * mad, 0.05 * med)
    inl = valid & (np.abs(sub - med) <= tol)
    ys, xs = np.nonzero(inl)
    xc, yc = x + (w - 1) / 2.0, y + (h - 1) / 2.0
    d_centre, refined, sigma_fit = med, False, None
    have_images = views is not None or (rect_left is not None and rect_right is not None)
    if len(xs) > MAX_REFINE_PIXELS:
        # a big box: refine on a regular subgrid (its σ stays far below the floor; the live
        # Depth step measured 11 ms a frame for an 80 x 60 box without this, 2x its matching)
        k = int(np.ceil(np.sqrt(len(xs) / MAX_REFINE_PIXELS)))
        on_grid = (xs % k == 0) & (ys % k == 0)
        xs, ys = xs[on_grid], ys[on_grid]
    if refine and have_images and len(xs) >= 30:
        crop = views.window if views is not None else None
        out = refine_plane(rect_left, rect_right, xs + x, ys + y, med, (xc, yc), crop=crop, size=geom.size)
        if out is not None:
            d_centre, sigma_fit = out
            refined = True
    if sigma_fit is None:
        sigma_fit = mad / np.sqrt(max(1, len(xs)))
    if search_range is not None and (views is not None or (rect_left is not None and rect_right is not None)):
        win = views.coarse_window if views is not None else None
        problem = box_match_problem(rect_left, rect_right, (x, y, w, h), med, search_range, window=win)
        if problem:
            return None, problem
    p_rect = _point_from(geom, xc, yc, d_centre)
    p_raw = geom.R1.T @ p_rect
    f, b = geom.focal_px, geom.baseline_mm * 1e-3
    z = float(p_raw[2])
    noise_m = float(depth_uncertainty(p_rect[2], f, b, sigma_fit))
    rel, cal_px = calib_sigma
    floor_m = float(np.hypot(depth_uncertainty(p_rect[2], f, b, np.hypot(sigma_floor_px, cal_px)), rel * z))
    m = RegionMeasurement(
        float(np.linalg.norm(p_raw)),
        z,
        float(d_centre),
        med,
        float(frac),
        float(np.hypot(noise_m, floor_m)),
        p_rect,
        p_raw,
        refined,
        (x, y, w, h),
        floor_m,
    )
    return m, ""


def measure_region(*args, **kwargs) -> RegionMeasurement | None:
    """measure_box without the reason: the measurement, or None."""
    return measure_box(*args, **kwargs)[0]


def box_match_problem(rect_left, rect_right, roi_rect, d: float, search_range, window=None) -> str:
    """Check a box's disparity *d* against a direct match of the box along its row (ZNCC over
    twice the search range): "" when the views agree there, else why not — the best match lies
    beyond the matcher's search range (the target is too near: SGBM then returns plausible but
    wrong disparities, 1.06 m for a target at 0.5 m measured here), or elsewhere (a repeated
    pattern, an occlusion), or nowhere (the views do not show the same surface). *window*
    (x0, y0, x1, y1) -> (left, right), e.g. RawViews.window, gives the views' strip instead of
    the rectified images (only the strip is resampled)."""
    x, y, w, h = (int(v) for v in roi_rect)
    lo, hi = (float(v) for v in search_range)
    x0 = max(0, x - int(2 * hi + 8))

    def grey(img, x_from, x_to):
        part = img[y : y + h, x_from:x_to]
        return (cv2.cvtColor(part, cv2.COLOR_BGR2GRAY) if part.ndim == 3 else part).astype(np.float32)

    if window is not None:
        wl, wr = window(x0, y, x + w, y + h)
        tmpl, strip = np.ascontiguousarray(wl[:, x - x0 :], np.float32), wr.astype(np.float32, copy=False)
    else:
        tmpl, strip = grey(rect_left, x, x + w), grey(rect_right, x0, x + w)
    if tmpl.size < 16 or float(tmpl.std()) < 2.0:
        return ""  # no texture to judge by: the valid share decides
    if strip.shape[1] < w + 2:
        return ""
    res = cv2.matchTemplate(strip, tmpl, cv2.TM_CCOEFF_NORMED).ravel()
    shifts = x - (x0 + np.arange(len(res)))
    near = np.abs(shifts - d) <= 1.0
    c_d = float(res[near].max()) if near.any() else -1.0
    k = int(np.argmax(res))
    s_best, c_best = int(shifts[k]), float(res[k])
    # a repeated pattern (a checkerboard) matches almost as well at every period: there the
    # best match beyond the search range, even slightly better, means the box's is an alias
    beyond = s_best >= hi and c_best > c_d + 0.02
    if beyond or (c_best - c_d > 0.15 and c_d < 0.75):
        if s_best >= hi:
            return (
                f"the box's best match is at {s_best} px, beyond the matcher's search range "
                f"({lo:.0f}-{hi:.0f} px): the target is nearer than the matcher can see; "
                "raise the disparities searched (num_disparities)"
            )
        return (
            f"the matcher's disparity in the box ({d:.1f} px) is not where the two views match best "
            f"({s_best} px): a repeated pattern or an occlusion; move the box"
        )
    if c_best < 0.3:
        return "the two views do not show the same surface in the box (an occlusion or a reflection)"
    return ""


def _grey_f(img: np.ndarray) -> np.ndarray:
    g = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
    return cv2.GaussianBlur(g.astype(np.float32), (0, 0), 1.0)


def refine_plane(left, right, xs, ys, d0: float, centre, iters: int = 15, crop=None, size=None):
    """Gauss-Newton fit of d(x, y) = a + b (x - xc) + c (y - yc) and R' = g R + o minimising
    sum (L(x, y) - g R(x - d, y) - o)^2 over the given pixels (Huber-weighted). The images are
    the rectified views, or *crop*(x0, y0, x1, y1) gives the window of both. Returns the
    disparity at the centre and its standard error, or None if the fit fails."""
    xs = np.asarray(xs, np.float32)
    ys = np.asarray(ys, np.float32)
    W, H = size or (left.shape[1], left.shape[0])
    x0 = int(max(0, xs.min() - d0 - 40))
    x1 = int(min(W, xs.max() + 3))
    y0 = int(max(0, ys.min() - 3))
    y1 = int(min(H, ys.max() + 3))
    if crop is not None:
        L, R = (_grey_f(v) for v in crop(x0, y0, x1, y1))
    else:
        L, R = _grey_f(left[y0:y1, x0:x1]), _grey_f(right[y0:y1, x0:x1])
    Rx = cv2.Sobel(R, cv2.CV_32F, 1, 0, ksize=3, scale=1 / 8.0)
    lx, ly = xs - x0, ys - y0
    lv = L[ly.astype(int), lx.astype(int)]
    dx = (xs - centre[0]).astype(np.float64)
    dy = (ys - centre[1]).astype(np.float64)
    p = np.array([d0, 0.0, 0.0, 1.0, 0.0])  # a, b, c, gain, offset
    for _ in range(iters):
        d = p[0] + p[1] * dx + p[2] * dy
        mx = (lx - d).astype(np.float32)
        rv = _sample(R, mx, ly)
        gx = _sample(Rx, mx, ly)
        ok = np.isfinite(rv) & np.isfinite(gx)
        if ok.sum() < 30:
            return None
        r = lv[ok] - (p[3] * rv[ok] + p[4])
        gxd = p[3] * gx[ok]  # d r / d a  (r = L - g R(x - d) - o)
        J = np.stack([gxd, gxd * dx[ok], gxd * dy[ok], -rv[ok], -np.ones(ok.sum())], 1)
        s = 1.4826 * np.median(np.abs(r)) + 1e-6
        k = 1.5 * s
        ar = np.maximum(np.abs(r), 1e-12)
        wts = np.where(ar <= k, 1.0, k / ar)
        JW = J * wts[:, None]
        A = JW.T @ J
        try:
            step = np.linalg.solve(A, -(JW.T @ r))
        except np.linalg.LinAlgError:
            return None
        p = p + step
        if abs(step[0]) < 1e-4:  # px: a twentieth of the smallest σ a box is given
            break
    if not np.isfinite(p).all() or abs(p[0] - d0) > max(2.0, 0.2 * d0):
        return None
    try:
        a_inv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return None
    n_ok = int(ok.sum())
    # var(a) = a0ᵀ B a0 with a0 the first row of A⁻¹: only the scores projected on it matter
    u = (J @ a_inv[0]) * (wts * r) * np.sqrt(n_ok / max(1, n_ok - 5))
    var = _correlated_scatter(u, lx[ok], ly[ok])
    return float(p[0]), float(np.sqrt(max(0.0, var)))


def _correlated_scatter(scores: np.ndarray, xs, ys, lag: int = 4) -> float:
    """Σ_i Σ_j k(i - j) u_i u_j over pixel pairs up to *lag* apart (Bartlett weights), for the
    scalar scores u_i of one parameter: the middle of a sandwich variance that counts
    residuals that are not independent (the refinement's smoothing, the cameras' defocus and
    JPEG's 8x8 blocks correlate neighbours; counting them as independent understated the
    fit's σ by about 1.8 x on the webcam-grade synthetic rig)."""
    xi = np.asarray(xs, np.int64)
    yi = np.asarray(ys, np.int64)
    xi, yi = xi - xi.min(), yi - yi.min()
    step = int(np.gcd.reduce(np.concatenate([xi, yi]))) or 1  # a subgrid: lags in its steps
    xi, yi = xi // step, yi // step
    grid = np.zeros((int(yi.max()) + 1, int(xi.max()) + 1))
    grid[yi, xi] = scores
    h, w = grid.shape
    out = float(np.sum(grid * grid))
    for dy in range(0, lag + 1):
        for dx in range(-lag, lag + 1):
            if (dy == 0 and dx <= 0) or dy >= h or abs(dx) >= w:
                continue
            k = (1 - abs(dx) / (lag + 1)) * (1 - dy / (lag + 1))
            a = grid[: h - dy, max(0, -dx) : w - max(0, dx)]
            b = grid[dy:, max(0, dx) : w - max(0, -dx)]
            out += 2.0 * k * float(np.sum(a * b))
    return out


def _sample(img: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    """Bilinear samples of *img* at float coordinates (NaN outside); remap wants 2D maps
    smaller than 32767 a side, so the points are laid out in rows of 1024."""
    n = len(mx)
    cols = 1024
    rows = -(-n // cols)
    bx = np.full(rows * cols, -10, np.float32)
    by = np.full(rows * cols, -10, np.float32)
    bx[:n], by[:n] = mx, my
    out = cv2.remap(
        img,
        bx.reshape(rows, cols),
        by.reshape(rows, cols),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=np.nan,
    )
    return out.ravel()[:n]


def point_3d(
    geom: RectifyGeometry, disp: np.ndarray, xy, rect_left=None, rect_right=None, radius: int = 7, views=None
):
    """3D point (metres, rectified left frame) at a pixel of the rectified left view, from a
    small refined region around it; None where there is no valid disparity."""
    x, y = float(xy[0]), float(xy[1])
    H, W = disp.shape
    x0, y0 = int(max(0, round(x) - radius)), int(max(0, round(y) - radius))
    x1, y1 = int(min(W, round(x) + radius + 1)), int(min(H, round(y) + radius + 1))
    m = measure_region(geom, disp, (x0, y0, x1 - x0, y1 - y0), rect_left, rect_right, views=views)
    if m is None:
        return None
    # evaluate at the exact pixel (the region's centre is within half a pixel of it)
    return _point_from(geom, x, y, m.disparity_px)


def point_distance(geom, disp, p1, p2, rect_left=None, rect_right=None, views=None) -> float | None:
    """3D distance in metres between two pixels of the rectified left view (object size)."""
    a = point_3d(geom, disp, p1, rect_left, rect_right, views=views)
    b = point_3d(geom, disp, p2, rect_left, rect_right, views=views)
    if a is None or b is None:
        return None
    return float(np.linalg.norm(a - b))
