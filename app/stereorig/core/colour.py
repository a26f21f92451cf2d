"""Disparity colour maps and the image helpers the views and the matcher use (no Qt)."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core.errors import FormatError

_LUTS: dict[str, np.ndarray] = {}

# Disparity colour maps by name (the GUI's and the command line's choice). "grey" runs from dark
# grey (near) ... to white; invalid pixels stay black in every map so they never read as a value.
COLOUR_MAPS = {
    "turbo": cv2.COLORMAP_TURBO,
    "jet": cv2.COLORMAP_JET,
    "viridis": cv2.COLORMAP_VIRIDIS,
    "inferno": cv2.COLORMAP_INFERNO,
    "magma": cv2.COLORMAP_MAGMA,
    "grey": None,
}


def colour_lut(cmap: str = "turbo") -> np.ndarray:
    """256-entry BGR table: entry 0 is black (invalid), 1..255 the colour map."""
    if cmap not in COLOUR_MAPS:
        raise FormatError(f"unknown colour map '{cmap}' (use {', '.join(COLOUR_MAPS)})")
    if cmap not in _LUTS:
        lut = np.zeros((256, 1, 3), np.uint8)
        if COLOUR_MAPS[cmap] is None:
            lut[1:] = np.linspace(48, 255, 255).astype(np.uint8).reshape(-1, 1, 1)
        else:
            ramp = np.linspace(0, 255, 255).astype(np.uint8).reshape(-1, 1)
            lut[1:] = cv2.applyColorMap(ramp, COLOUR_MAPS[cmap])
        _LUTS[cmap] = lut
    return _LUTS[cmap]


def auto_range(disp: np.ndarray) -> tuple[float, float]:
    """1st and 99th percentile of the valid disparities (a subsample, for speed)."""
    v = disp[::4, ::4]
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(v, [1, 99])
    return float(lo), float(max(hi, lo + 1e-3))


# the colours' disparity range: the matcher's search range, the 1st-99th percentile of the map
# shown, or fixed 0-64 px (the thesis' display); in the order the Depth step offers them
RANGE_MODES = ("matcher", "auto", "fixed")
FIXED_RANGE_PX = (0.0, 64.0)


def colour_range(
    mode: str, disparity: np.ndarray, params, searched: tuple | None = None
) -> tuple[float, float]:
    """The disparity range (px) the colours span for *mode* (one of RANGE_MODES). "matcher": the
    range the map was matched over (*searched*, when the range follows the scene), else the
    range *params* search."""
    if mode == "auto":
        return auto_range(disparity)
    if mode == "fixed":
        return FIXED_RANGE_PX
    if searched is not None:
        return (float(searched[0]), float(searched[1]))
    return (float(params.min_disparity), float(params.max_disparity))


def colourise(
    disp: np.ndarray, dmin: float | None = None, dmax: float | None = None, cmap: str = "turbo"
) -> np.ndarray:
    """BGR colour image of a disparity map; invalid (NaN) pixels black, values outside the range
    clamp to its ends. The range is automatic where not given."""
    if dmin is None or dmax is None:
        lo, hi = auto_range(disp)
        dmin = lo if dmin is None else dmin
        dmax = hi if dmax is None else dmax
    alpha = 254.0 / max(1e-6, dmax - dmin)
    work = np.clip(disp, dmin, dmax)  # NaN stays NaN
    cv2.patchNaNs(work, dmin - 1.0 / alpha)  # below the range: maps to entry 0 (black)
    u8 = cv2.convertScaleAbs(work, alpha=alpha, beta=1.0 - dmin * alpha)
    return cv2.applyColorMap(u8, colour_lut(cmap))


def to_gray(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return image if image.dtype == np.uint8 else _to_u8(image)
    if image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    g = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.shape[2] == 3 else image[..., 0]
    return g if g.dtype == np.uint8 else _to_u8(g)


def _to_u8(img: np.ndarray) -> np.ndarray:
    if img.dtype == np.uint16:
        return (img >> 8).astype(np.uint8)
    return np.clip(img, 0, 255).astype(np.uint8)
