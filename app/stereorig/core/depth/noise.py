"""The least disparity σ a box's pixels allow: the images' own noise, measured where the box is,
and the Cramér–Rao bound it sets for the shift between the two views of the box's texture.

The noise level is the difference of the two views after matching: the right view's box,
shifted by the box's disparity with a Lanczos kernel and fitted to the left one with a gain and
an offset, differs from it by both views' noise (and by whatever else they disagree in, which
only makes the estimate larger). It measures what the pixels carry: signal-dependent sensor
noise at the box's brightness and MJPEG's loss, which grows with fine texture. A Laplacian-based
estimate (Immerkær's fast noise estimate, the MAD of a Laplacian) sees only the highest
frequencies, which JPEG removes: on the webcam-grade synthetic rig Immerkær's read 0.36-0.82 x
the noise the boxes carry (measured against the noise-free images, 24 boxes at 1-4 m), this
estimate 0.75-1.19 x (96 boxes; the bound from it 0.95-1.53 x the noise-free one).

The bound: no unbiased estimate of the shift between two images of one texture, each with white
noise of σ, beats σ_d = σ·√2 / √(Σ g_x²), g_x the horizontal gradient of the texture over the
box. The gradient energy is taken from both (noisy) views and the noise's own share removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# of the noisy gradient energy always kept as texture: a box whose gradients are all noise
# gets a bound √20 = 4.5 x the noise-free formula's instead of an infinite one
MIN_TEXTURE_SHARE = 0.05

# The σ of a box's noise part is at least this times the bound measured from its pixels. On
# scripts/sigma_bench.py (seeds 0-7, 96 boxes) the refinement's errors on the 12-26 px boxes,
# where the noise decides, were 1.02-1.06 x their bound (RMS), and the bound measured from the
# images read as low as 0.95 x the noise-free one (0.86 x on the white-noise pairs of
# tests/test_sigma_bound.py): 1.2 keeps every box's σ above its bound with both.
NOISE_OVER_BOUND = 1.2
SIGMA_TERMS = ("noise", "texture", "calibration")


@dataclass(frozen=True)
class BoxNoise:
    """A box's noise level (grey levels, per view), its texture's gradient energy (Σ g_x², grey
    levels² summed over the box's pixels) and the bound they set on its disparity (px)."""

    sigma: float
    gradient_energy: float
    pixels: int
    gain: float  # right / left brightness over the box

    @property
    def bound_px(self) -> float:
        return shift_bound_px(self.gradient_energy, self.sigma)


def shift_bound_px(gradient_energy: float, sigma: float) -> float:
    """σ·√2 / √(Σ g_x²): the Cramér–Rao bound on the shift between two views with noise σ."""
    return float(sigma * np.sqrt(2.0) / np.sqrt(gradient_energy)) if gradient_energy > 0 else float("inf")


def _gx(img: np.ndarray) -> np.ndarray:
    """Central horizontal differences, (I[x+1] - I[x-1]) / 2, on the inner columns."""
    return (img[:, 2:] - img[:, :-2]) * 0.5


def box_noise(
    left: np.ndarray, right: np.ndarray, d: float, mask: np.ndarray | None = None
) -> BoxNoise | None:
    """The noise and gradient energy of a box from the two rectified views' grey windows.

    *left* is the box with a one-pixel margin on every side (h + 2 x w + 2); *right* the same
    rows of the right view, its last column at the left window's last column, and at least
    ceil(d) + 4 columns wider than *left* so the shifted box fits; *d* the box's disparity;
    *mask* (h x w) the box pixels to count (e.g. the fit's inliers). None when too few pixels."""
    left = np.asarray(left, np.float32)
    right = np.asarray(right, np.float32)
    hh, ww = left.shape
    h, w = hh - 2, ww - 2
    off = right.shape[1] - ww  # left column c is right column c + off
    if h < 2 or w < 2 or off < np.ceil(d) + 3:
        return None
    # the right view at x - d on the left window's grid, Lanczos (keeps white noise's variance)
    xs = np.arange(ww, dtype=np.float32) + off - np.float32(d)
    mx = np.repeat(xs[None, :], hh, 0)
    my = np.repeat(np.arange(hh, dtype=np.float32)[:, None], ww, 1)
    rs = cv2.remap(right, mx, my, cv2.INTER_LANCZOS4, borderMode=cv2.BORDER_REPLICATE)
    lb, rb = left[1:-1, 1:-1], rs[1:-1, 1:-1]
    m = np.ones((h, w), bool) if mask is None else np.asarray(mask, bool)
    if m.sum() < 16:
        return None
    lv, rv = lb[m].astype(np.float64), rb[m].astype(np.float64)
    a = np.stack([rv, np.ones_like(rv)], 1)
    coef, *_ = np.linalg.lstsq(a, lv, rcond=None)
    gain = float(coef[0]) if np.isfinite(coef[0]) and coef[0] > 0.2 else 1.0
    res = lv - a @ coef
    n = int(m.sum())
    # the residual holds the left's noise and gain x the right's: the σ of one view
    sigma = float(np.sqrt(np.sum(res**2) / max(1, n - 2) / (1.0 + gain * gain)))
    gl = _gx(left[1:-1])[m].astype(np.float64)
    gr = _gx(rs[1:-1])[m].astype(np.float64) / gain
    noisy = 0.5 * (np.sum(gl**2) + np.sum(gr**2))
    # a central difference of white noise σ has variance σ²/2 (right: (σ/g)²/2 after the gain)
    noise_share = n * 0.25 * (sigma**2 + (sigma / gain) ** 2)
    energy = max(noisy - noise_share, MIN_TEXTURE_SHARE * noisy)
    return BoxNoise(sigma, float(energy), n, gain)


def box_windows(window, x: int, y: int, w: int, h: int, d: float, size) -> tuple | None:
    """(left, right) grey windows for box_noise from *window*(x0, y0, x1, y1) -> (left, right)
    (e.g. RawViews.window: both rectified views resampled with Lanczos), or None when the box
    and its shifted copy do not fit in the image of *size* (W, H)."""
    W, H = size
    span = int(np.ceil(d)) + 4
    x0, x1 = x - 1, x + w + 1
    y0, y1 = y - 1, y + h + 1
    if x0 - span < 0 or y0 < 0 or x1 > W or y1 > H:
        return None
    wl, wr = window(x0 - span, y0, x1, y1)
    return np.asarray(wl, np.float32)[:, span:], np.asarray(wr, np.float32)


def sigma_sentence(term: str, noise_sigma: float, bound_px: float, sigma_px: float) -> str:
    """What sets a box's ± in one sentence: *term* "noise" (the box's noise bound), "texture"
    (the views disagree more than their noise explains) or "calibration" (the calibration's
    uncertainty and the rectification's resampling grid, which averaging frames keeps)."""
    if term == "noise":
        return (
            f"± set by the image noise ({noise_sigma:.1f} grey levels) over this box's texture "
            f"(bound {bound_px:.3f} px): a bigger box, more texture or light, or averaging frames shrinks it"
        )
    if term == "texture":
        return (
            f"± set by the match ({sigma_px:.3f} px): the two views differ here more than their noise "
            "explains (a slanted or uneven surface, an edge or a reflection in the box)"
        )
    if term == "calibration":
        return (
            "± set by the calibration (its own uncertainty and the rectification's resampling), "
            "not by the image: averaging frames does not shrink it"
        )
    return ""


def box_noise_of(size, views, rect_left, rect_right, box, d: float, inliers) -> BoxNoise | None:
    """The box's noise and gradient energy (box_noise) from the views' Lanczos
    windows, or the rectified images; None where the box's shifted copy leaves the image."""
    x, y, w, h = box
    if views is not None:
        window = views.window
    else:

        def window(x0, y0, x1, y1):
            return tuple(
                (cv2.cvtColor(v, cv2.COLOR_BGR2GRAY) if v.ndim == 3 else v)[y0:y1, x0:x1].astype(np.float32)
                for v in (rect_left, rect_right)
            )

    wins = box_windows(window, x, y, w, h, d, size)
    return None if wins is None else box_noise(*wins, d, mask=inliers)


def noise_sigma_px(sigma_fit: float, noise: BoxNoise | None) -> tuple[float, str]:
    """The disparity σ of a box's noise part: the fit's (sandwich) σ, never below what the box's
    noise allows this fit (NOISE_OVER_BOUND x its Cramér–Rao bound); and which of the two
    decided it: "noise" (the bound) or "texture" (the views disagree beyond their noise)."""
    if noise is None or not np.isfinite(noise.bound_px):
        return float(sigma_fit), "texture"
    limit = NOISE_OVER_BOUND * noise.bound_px
    return (limit, "noise") if limit >= sigma_fit else (float(sigma_fit), "texture")
