"""Colour-weighted median of a disparity map near its depth edges (the quality preset's
post-filter): each pixel where the disparity jumps by more than a few pixels within a small
window takes the weighted median of its neighbours' disparities, each neighbour weighted by how
alike its colour is in the left image. A foreground that SGBM fattened over the background (or a
hole filled with the wrong side) then follows the colour edge. Vectorised numpy, no loops over
pixels: the neighbours of a block of target pixels vote into per-pixel weighted median is found by
bisection over the disparity bins (7 passes for 128 bins, 3x faster than histograms)."""

from __future__ import annotations

import cv2
import numpy as np

RADIUS = 8  # neighbours within +-8 pixels ...
STEP = 2  # ... every second one: 9x9 = 81 votes per pixel
COLOUR_SIGMA = 20.0  # weight = exp(-(|dB| + |dG| + |dR|) / 20)
EDGE_WINDOW = 5  # a pixel is filtered if its 5x5 neighbourhood spans more than ...
EDGE_JUMP = 2.0  # ... 2 pixels of disparity
BLOCK = 16384  # target pixels per vectorised block (bounds the memory to ~40 MB)


def edge_targets(disp: np.ndarray, window: int = EDGE_WINDOW, jump: float = EDGE_JUMP) -> np.ndarray:
    """Pixels whose *window* x *window* neighbourhood spans more than *jump* of disparity
    (invalid pixels count as the farthest value, so the border of a hole is included)."""
    d = np.where(np.isfinite(disp), disp, np.float32(-1e4)).astype(np.float32)
    kernel = np.ones((window, window), np.uint8)
    return (cv2.dilate(d, kernel) - cv2.erode(d, kernel)) > jump


def weighted_median(
    disp: np.ndarray,
    guide: np.ndarray,
    targets: np.ndarray,
    min_disparity: int,
    num_disparities: int,
    radius: int = RADIUS,
    step: int = STEP,
    sigma: float = COLOUR_SIGMA,
) -> np.ndarray:
    """New map where each *targets* pixel with a finite disparity holds the colour-weighted
    median of the finite disparities around it (1-pixel bins, then the weighted mean of the
    votes in the median bin, so the result stays sub-pixel). Invalid pixels stay invalid; *guide*
    is the left image (grey or BGR, uint8) at the size of *disp*."""
    h, w = disp.shape
    if guide.shape[:2] != (h, w):
        raise ValueError("the guide image and the disparity differ in size")
    r = radius
    W = w + 2 * r
    ok = np.isfinite(disp)
    g = cv2.copyMakeBorder(guide, r, r, r, r, cv2.BORDER_REPLICATE)
    g = g.reshape(-1, 1 if g.ndim == 2 else g.shape[2])
    chans = [g[:, c].astype(np.int16) for c in range(g.shape[1])]  # contiguous: fast gathers
    vals = cv2.copyMakeBorder(
        np.where(ok, disp, 0).astype(np.float32), r, r, r, r, cv2.BORDER_CONSTANT, value=0
    ).ravel()
    votes = cv2.copyMakeBorder(ok.astype(np.float32), r, r, r, r, cv2.BORDER_CONSTANT, value=0).ravel()
    nbins = num_disparities + 1
    bins = np.clip(np.rint(vals - min_disparity), 0, nbins - 1).astype(np.int16)
    lut = np.exp(-np.arange(256 * len(chans), dtype=np.float32) / np.float32(sigma)).astype(np.float32)
    offsets = np.array(
        [dy * W + dx for dy in range(-r, r + 1, step) for dx in range(-r, r + 1, step)], np.int64
    )
    ty, tx = np.nonzero(targets & ok)
    flat = (ty + r).astype(np.int64) * W + (tx + r)
    out = disp.copy()
    for s in range(0, flat.size, BLOCK):
        t = flat[s : s + BLOCK]
        n = t.size
        nb = t[:, None] + offsets[None, :]
        dc = np.abs(chans[0][nb] - chans[0][t][:, None])
        for c in chans[1:]:
            x = c[nb]
            x -= c[t][:, None]
            dc += np.abs(x, out=x)
        wt = lut[dc]
        wt *= votes[nb]
        b = bins[nb]
        med = _median_bin(b, wt, nbins)
        wt *= b == med[:, None]
        num = (wt * vals[nb]).sum(axis=1)
        den = wt.sum(axis=1)
        yy, xx = ty[s : s + n], tx[s : s + n]
        out[yy, xx] = np.where(den > 0, num / np.maximum(den, 1e-12), disp[yy, xx])
    return out


def _median_bin(bins: np.ndarray, weights: np.ndarray, nbins: int) -> np.ndarray:
    """Per row, the smallest bin m such that the weights of the votes with bin <= m reach half
    of the row's total (the weighted median bin)."""
    half = 0.5 * weights.sum(axis=1)
    lo = np.zeros(bins.shape[0], np.int16)
    hi = np.full(bins.shape[0], nbins - 1, np.int16)
    while (lo < hi).any():
        mid = (lo + hi) // 2
        below = np.einsum("ij,ij->i", weights, (bins <= mid[:, None]).astype(np.float32))
        ok = below >= half
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid + 1)
    return lo
