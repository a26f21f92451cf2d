"""Chessboard corners to a few thousandths of a pixel: a model of the corner fitted to the image.

Near an inner corner a chessboard is two edges crossing: its image is

    I(x) = a0 + ax·dx + ay·dy + b · E(d1) · E(d2)

with dx, dy the offset from the corner (cx, cy), d1, d2 the signed distances to the two edges
(directions θ1, θ2, free: perspective skews them), E(d) = erf(d / (s√2)) an edge blurred by a
Gaussian of σ s (defocus, the pixel's area, compression), a0 + ax·dx + ay·dy the local mean
and its slope (vignetting, uneven light) and b the contrast. The nine parameters of every
corner of an image are fitted at once (Levenberg–Marquardt, numpy, batched over the corners)
to the pixels of a disk around it: 0.6 x its distance to the neighbouring grid lines, at most 14
px, so that no other edge enters it.

Why: cv2.cornerSubPix solves for the point the gradients in its window are orthogonal to,
resampling that window bilinearly around each estimate; that is a noisy use of the pixels
(differentiated noise) and it pixel-locks (0.018 px off on noise-free renders). Fitting the
intensities themselves is the maximum-likelihood estimate under Gaussian noise, with no
resampling. Both the model and a blurred corner are symmetric about the corner, so the
approximation of E(d1)·E(d2) for edges that do not cross at right angles moves no corner.
Measured against the true corners of the webcam-grade rig (24 pairs, seed 0): 0.020 → 0.008 px
per axis RMS after cornerSubPix; see docs/accuracy.md, *Corner refinement*."""

from __future__ import annotations

import numpy as np
from scipy.special import erf

FIT_FRACTION = 0.6  # of the distance from a corner to its neighbouring grid lines
FIT_MAX_RADIUS = 14.0  # px
FIT_MIN_RADIUS = 3.0
FIT_ITERATIONS = 12
CONVERGED_PX = 1e-4  # every corner's last step below this: done
# a fit is not used (the corner keeps its start) when it moves the corner further than this from
# cornerSubPix's (0.02-0.05 px is usual), when it still moves by more than UNCONVERGED_PX at the
# end, or when its contrast b is under MIN_CONTRAST_TO_NOISE x its residual σ (no edges to fit)
MAX_SHIFT_PX = 0.5
UNCONVERGED_PX = 0.01
MIN_CONTRAST_TO_NOISE = 2.0
_SQRT2 = np.sqrt(2.0)
_TWO_OVER_SQRTPI = 2.0 / np.sqrt(np.pi)


def _grid_directions(c: np.ndarray, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """Per corner, the vector to the next corner along its row and along its column (central
    differences inside the grid, one-sided at its edges)."""
    g = c.reshape(-1, cols, 2)
    along_row, along_col = np.empty_like(g), np.empty_like(g)
    if g.shape[1] > 1:
        along_row[:, 1:-1] = (g[:, 2:] - g[:, :-2]) / 2
        along_row[:, 0], along_row[:, -1] = g[:, 1] - g[:, 0], g[:, -1] - g[:, -2]
    else:
        along_row[:] = (1.0, 0.0)
    if g.shape[0] > 1:
        along_col[1:-1] = (g[2:] - g[:-2]) / 2
        along_col[0], along_col[-1] = g[1] - g[0], g[-1] - g[-2]
    else:
        along_col[:] = (0.0, 1.0)
    return along_row.reshape(-1, 2), along_col.reshape(-1, 2)


def fit_radii(corners: np.ndarray, cols: int) -> np.ndarray:
    """The radius of each corner's disk: FIT_FRACTION x its distance to the neighbouring grid
    lines (the parallelogram's heights), within FIT_MIN_RADIUS..FIT_MAX_RADIUS."""
    return _radii(*_grid_directions(np.asarray(corners, np.float64).reshape(-1, 2), cols))


def _radii(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    lu, lv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    heights = np.minimum(area / np.maximum(lu, 1e-9), area / np.maximum(lv, 1e-9))
    return np.clip(FIT_FRACTION * heights, FIT_MIN_RADIUS, FIT_MAX_RADIUS)


def fit_corner_model(
    gray: np.ndarray,
    corners: np.ndarray,
    cols: int = 0,
    directions: tuple[np.ndarray, np.ndarray] | None = None,
    max_radius: np.ndarray | float | None = None,
    max_shift: float = MAX_SHIFT_PX,
) -> np.ndarray:
    """The corners (N x 2, from cv2.cornerSubPix or as close) moved to the fitted model's
    centre; a corner whose fit fails (see MAX_SHIFT_PX) keeps its start.

    The corners are a full grid of *cols* per row, or any set with *directions*: per corner the
    vectors to its next corner along the board's rows and columns (N x 2 each; a ChArUco board's
    corners, of which some are missing). *max_radius* caps each corner's disk (px; a ChArUco
    square's marker must stay outside it); *max_shift* is how far a fit may move a corner."""
    return fit_corners(gray, corners, cols, directions, max_radius, max_shift)[0]


def fit_corners(
    gray: np.ndarray,
    corners: np.ndarray,
    cols: int = 0,
    directions: tuple[np.ndarray, np.ndarray] | None = None,
    max_radius: np.ndarray | float | None = None,
    max_shift: float = MAX_SHIFT_PX,
    cross: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """fit_corner_model, and per corner whether its fit held (False: it kept its start).
    *cross* (per corner, in squares): fit only the pixels within that distance of one of the two
    grid lines through the corner (along *directions*) — a ChArUco square's marker lies further
    from both."""
    img = np.asarray(gray, np.float64)
    start = np.asarray(corners, np.float64).reshape(-1, 2)
    n = len(start)
    if n == 0:
        return start.copy(), np.zeros(0, bool)
    if directions is None:
        u, v = _grid_directions(start, cols)
    else:
        u, v = (np.asarray(d, np.float64).reshape(-1, 2) for d in directions)
    radius = _radii(u, v)
    if max_radius is not None:
        radius = np.maximum(np.minimum(radius, max_radius), FIT_MIN_RADIUS)
    R = int(np.ceil(radius.max()))
    oy, ox = np.mgrid[-R : R + 1, -R : R + 1]
    base = np.round(start).astype(int)
    px = (base[:, 0:1] + ox.ravel()[None]).astype(np.float64)
    py = (base[:, 1:2] + oy.ravel()[None]).astype(np.float64)
    H, W = img.shape
    inside = (px >= 0) & (px < W) & (py >= 0) & (py < H)
    vals = img[np.clip(py, 0, H - 1).astype(int), np.clip(px, 0, W - 1).astype(int)]
    disk = inside & (np.hypot(px - start[:, 0:1], py - start[:, 1:2]) <= radius[:, None])
    if cross is not None:
        # the pixel's offset in the board's squares: [u v]^-1 (dx, dy)
        det = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        det = np.where(np.abs(det) < 1e-9, 1e-9, det)[:, None]
        dx, dy = px - start[:, 0:1], py - start[:, 1:2]
        a = (v[:, 1:2] * dx - v[:, 0:1] * dy) / det
        b = (-u[:, 1:2] * dx + u[:, 0:1] * dy) / det
        half = np.asarray(cross, np.float64).reshape(-1, 1)
        disk &= (np.abs(a) < half) | (np.abs(b) < half)
    w = disk.astype(np.float64)

    # p: cx cy θ1 θ2 s | a0 ax ay b
    p = np.zeros((n, 9))
    p[:, 0:2] = start
    p[:, 2] = np.arctan2(u[:, 1], u[:, 0])
    p[:, 3] = np.arctan2(v[:, 1], v[:, 0])
    p[:, 4] = 1.0

    def parts(p):
        dx, dy = px - p[:, 0:1], py - p[:, 1:2]
        s1, c1, s2, c2 = (f(p[:, k : k + 1]) for k in (2, 3) for f in (np.sin, np.cos))
        d1, d2 = c1 * dy - s1 * dx, c2 * dy - s2 * dx
        k = 1.0 / (p[:, 4:5] * _SQRT2)
        return dx, dy, s1, c1, s2, c2, d1, d2, k, erf(d1 * k), erf(d2 * k)

    def residual(p, dx, dy, e1, e2):
        return vals - (p[:, 5:6] + p[:, 6:7] * dx + p[:, 7:8] * dy + p[:, 8:9] * e1 * e2)

    def cost(p):
        dx, dy, *_, e1, e2 = parts(p)
        return np.sum(w * residual(p, dx, dy, e1, e2) ** 2, axis=1)

    # the linear parameters for the start's geometry: a least-squares fit
    dx, dy, *_, e1, e2 = parts(p)
    A = np.stack([np.ones_like(dx), dx, dy, e1 * e2], -1) * w[..., None]
    AtA = A.transpose(0, 2, 1) @ A + 1e-9 * np.eye(4)
    p[:, 5:9] = np.linalg.solve(AtA, (A.transpose(0, 2, 1) @ (vals * w)[..., None]))[..., 0]
    current = cost(p)
    lam = np.full(n, 1e-3)
    eye = np.eye(9)
    moving = np.full(n, np.inf)  # each corner's last proposed move, px
    for _ in range(FIT_ITERATIONS):
        dx, dy, s1, c1, s2, c2, d1, d2, k, e1, e2 = parts(p)
        ax, ay, b, s = p[:, 6:7], p[:, 7:8], p[:, 8:9], p[:, 4:5]
        res = residual(p, dx, dy, e1, e2)
        g1 = _TWO_OVER_SQRTPI * k * np.exp(-((d1 * k) ** 2))
        g2 = _TWO_OVER_SQRTPI * k * np.exp(-((d2 * k) ** 2))
        J = np.stack(
            [
                -ax + b * (g1 * s1 * e2 + e1 * g2 * s2),  # ∂/∂cx
                -ay - b * (g1 * c1 * e2 + e1 * g2 * c2),  # ∂/∂cy
                -b * g1 * (c1 * dx + s1 * dy) * e2,  # ∂/∂θ1
                -b * e1 * g2 * (c2 * dx + s2 * dy),  # ∂/∂θ2
                -b * (g1 * d1 * e2 + e1 * g2 * d2) / s,  # ∂/∂s
                np.ones_like(dx),
                dx,
                dy,
                e1 * e2,
            ],
            -1,
        )
        Jw = J * w[..., None]
        JtJ = Jw.transpose(0, 2, 1) @ J
        Jtr = (Jw.transpose(0, 2, 1) @ res[..., None])[..., 0]
        diag = np.einsum("nii->ni", JtJ)
        # Marquardt's scaling, with a floor: a corner without contrast has no curvature along
        # its position and would otherwise take undamped steps into the noise
        diag = np.maximum(diag, 1e-6 * diag.max(axis=1, keepdims=True))
        damped = JtJ + lam[:, None, None] * eye * diag[:, None, :] + 1e-12 * eye
        try:
            step = np.linalg.solve(damped, Jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        trial = p + step
        trial[:, 4] = np.clip(trial[:, 4], 0.3, 5.0)
        new = cost(trial)
        ok = np.isfinite(new) & (new < current)
        p = np.where(ok[:, None], trial, p)
        current = np.where(ok, new, current)
        lam = np.where(ok, lam * 0.3, lam * 10.0)
        moving = np.hypot(step[:, 0], step[:, 1])
        if moving.max() < CONVERGED_PX:  # accepted or not, no corner would move further
            break
    out = p[:, 0:2].copy()
    noise = np.sqrt(current / np.maximum(w.sum(axis=1), 1.0))
    floor = 1e-3 * (np.abs(p[:, 5]) + 1.0)  # a noise-free image still has rounding
    failed = (
        ~np.all(np.isfinite(p), axis=1)
        | (np.hypot(*(out - start).T) > max_shift)
        | ~(moving < UNCONVERGED_PX)
        | (np.abs(p[:, 8]) < MIN_CONTRAST_TO_NOISE * np.maximum(noise, floor))
    )
    out[failed] = start[failed]
    return out, ~failed
