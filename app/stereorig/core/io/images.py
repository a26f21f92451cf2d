"""PFM (Middlebury: rows bottom-to-top, +inf = invalid) and 16-bit depth PNG (mm)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_bytes, atomic_write_image
from stereorig.core.errors import FormatError


# -- PFM -----------------------------------------------------------------------------------
def write_pfm(path: str | Path, image: np.ndarray) -> Path:
    """Write a float32 image as PFM (little-endian, rows bottom-to-top); NaN is written as +inf
    (Middlebury's 'unknown')."""
    a = np.asarray(image, np.float32)
    if a.ndim == 3 and a.shape[2] == 3:
        header = "PF"
    elif a.ndim == 2:
        header = "Pf"
    else:
        raise FormatError("PFM holds one or three channels")
    a = np.where(np.isnan(a), np.float32(np.inf), a)
    h, w = a.shape[:2]
    body = np.flipud(a).astype("<f4").tobytes()
    return atomic_write_bytes(path, f"{header}\n{w} {h}\n-1\n".encode("ascii") + body)


def read_pfm(path: str | Path) -> np.ndarray:
    """Read PFM into top-to-bottom float32 rows (inf kept as inf)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    return parse_pfm(data, str(path))


_PFM_HEADER = re.compile(rb"\A(P[Ff])\s+(\d+)\s+(\d+)\s+([-+]?[0-9.eE+-]+)\s")


def parse_pfm(data: bytes, name: str = "PFM data") -> np.ndarray:
    m = _PFM_HEADER.match(data[:256])
    if not m:
        raise FormatError(f"{name} is not a PFM file (bad header)")
    channels = 3 if m[1] == b"PF" else 1
    w, h = int(m[2]), int(m[3])
    try:
        scale = float(m[4])
    except ValueError:
        raise FormatError(f"{name}: bad PFM scale") from None
    if w <= 0 or h <= 0 or w > 100000 or h > 100000 or scale == 0 or not math.isfinite(scale):
        raise FormatError(f"{name}: implausible PFM header ({w}x{h}, scale {scale})")
    need = w * h * channels * 4
    body = data[m.end() : m.end() + need]
    if len(body) < need:
        raise FormatError(f"{name}: PFM data is short ({len(body)} of {need} bytes)")
    a = np.frombuffer(body, dtype="<f4" if scale < 0 else ">f4").astype(np.float32)
    a = a.reshape((h, w, 3) if channels == 3 else (h, w))
    return np.ascontiguousarray(np.flipud(a))


# -- images ---------------------------------------------------------------------------------
def write_depth_png(path: str | Path, depth_mm: np.ndarray) -> Path:
    """16-bit PNG, millimetres, 0 = invalid (depths beyond 65.535 m are invalid too)."""
    d = np.asarray(depth_mm, np.float64)
    ok = np.isfinite(d) & (d > 0) & (d < 65535.5)
    out = np.zeros(d.shape, np.uint16)
    out[ok] = np.rint(d[ok]).astype(np.uint16)
    return atomic_write_image(path, out)


def read_depth_png(path: str | Path) -> np.ndarray:
    from stereorig.core.acquire.sources import read_image

    img = read_image(path, cv2.IMREAD_UNCHANGED)
    if img.dtype != np.uint16 or img.ndim != 2:
        raise FormatError(f"{path} is not a 16-bit depth PNG")
    d = img.astype(np.float32)
    d[img == 0] = np.nan
    return d


_LUTS: dict[str, np.ndarray] = {}
