"""Sub-pixel disparity of a box: :func:`refine_plane` fits a plane of disparity with
photometric gain and offset to the two views' intensities (Gauss-Newton, Huber-weighted) and
gives its σ from a sandwich estimate that counts correlated residuals."""

from __future__ import annotations

import cv2
import numpy as np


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
