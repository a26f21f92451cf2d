"""The synthetic rig's ray tracer: textured :class:`Plane` s, the multi-scale noise texture
they carry, each camera's supersampled rays through the exact lens model (``_Camera``) and
the colour and depth buffers they are drawn into (``_Layer``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from stereorig.core import lens as _lens
from stereorig.core.model import CameraIntrinsics

_UNDISTORT_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 60, 1e-12)


@dataclass
class Plane:
    """A textured rectangle: ``origin`` is the texture's top-left corner, ``u``/``v`` unit axes
    along texture x/y, ``texel_mm`` the size of one texel."""

    name: str
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    texture: np.ndarray  # H x W x 3 uint8
    texel_mm: float
    size_mm: tuple[float, float] = field(init=False)
    # a bowed board: the surface stands out of the plane, towards -normal, by
    # kx (1 − x²) + ky (1 − y²) mm, x, y in [−1, 1] over ``bow_box`` (s0, q0, s1, q1: texture mm)
    bow_mm: tuple[float, float] = (0.0, 0.0)
    bow_box: tuple[float, float, float, float] | None = None

    def __post_init__(self):
        self.origin = np.asarray(self.origin, float)
        self.u = np.asarray(self.u, float) / np.linalg.norm(self.u)
        self.v = np.asarray(self.v, float) / np.linalg.norm(self.v)
        h, w = self.texture.shape[:2]
        self.size_mm = (w * self.texel_mm, h * self.texel_mm)

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    def bow_height(self, s, q):
        """How far the surface stands out of the plane at texture mm (s, q) (towards -normal)."""
        kx, ky = self.bow_mm
        s0, q0, s1, q1 = self.bow_box
        x = (2 * s - (s0 + s1)) / np.float32(s1 - s0)
        y = (2 * q - (q0 + q1)) / np.float32(q1 - q0)
        return np.float32(kx) * (1 - x * x) + np.float32(ky) * (1 - y * y)

    def corners(self) -> np.ndarray:
        w, h = self.size_mm
        o, u, v = self.origin, self.u, self.v
        return np.array([o, o + w * u, o + w * u + h * v, o + h * v])


def noise_texture(rng: np.random.Generator, w: int, h: int, tint=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Multi-scale colour noise: texture at every scale from 3 to 48 texels, so stereo matching
    finds detail near and far."""
    acc = np.zeros((h, w), np.float32)
    for scale, weight in ((3, 0.6), (6, 0.8), (12, 1.0), (24, 0.8), (48, 0.6)):
        small = rng.standard_normal((max(2, h // scale), max(2, w // scale))).astype(np.float32)
        acc += weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    acc = (acc - acc.mean()) / (acc.std() + 1e-6)
    grey = 128 + 38 * acc
    chroma = rng.standard_normal(3) * 10
    img = np.stack([grey * tint[i] + chroma[i] for i in range(3)], axis=-1)
    return np.clip(img, 10, 245).astype(np.uint8)


class _Camera:
    """Ray directions (world frame, z-component scaled so camera z = 1) for every supersample."""

    def __init__(self, intr: CameraIntrinsics, ss: int):
        w, h = intr.size
        xs = (np.arange(w * ss, dtype=np.float64) + 0.5) / ss - 0.5
        ys = (np.arange(h * ss, dtype=np.float64) + 0.5) / ss - 0.5
        gx, gy = np.meshgrid(xs, ys)
        pts = np.stack([gx, gy], -1).reshape(-1, 1, 2)
        und = _lens.normalize(intr, pts, criteria=_UNDISTORT_CRIT).reshape(h * ss, w * ss, 2)
        self.nx = und[..., 0].astype(np.float32)
        self.ny = und[..., 1].astype(np.float32)
        self.shape = (h * ss, w * ss)
        self.set_pose(np.eye(3), np.zeros(3))

    def set_pose(self, r_wc: np.ndarray, centre: np.ndarray):
        self.r_wc = np.asarray(r_wc, float)
        self.centre = np.asarray(centre, float)

    def _dirs_dot(self, vec: np.ndarray, ys: slice, xs: slice, step: int = 1):
        """(R_wc [nx, ny, 1]) . vec over a window, as float32."""
        a = self.r_wc.T @ vec  # dot(R d, vec) = dot(d, R^T vec)
        nx = self.nx[ys, xs][::step, ::step]
        ny = self.ny[ys, xs][::step, ::step]
        return nx * np.float32(a[0]) + ny * np.float32(a[1]) + np.float32(a[2])

    def trace(self, plane: Plane, ys: slice, xs: slice, step: int = 1):
        """Camera-frame depth t and texture coordinates of the plane over a window."""
        n = plane.normal
        denom = self._dirs_dot(n, ys, xs, step)
        num = float(np.dot(plane.origin - self.centre, n))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.float32(num) / denom
        cu = float(np.dot(self.centre - plane.origin, plane.u))
        cv_ = float(np.dot(self.centre - plane.origin, plane.v))
        du, dv = self._dirs_dot(plane.u, ys, xs, step), self._dirs_dot(plane.v, ys, xs, step)
        s = np.float32(cu) + t * du
        q = np.float32(cv_) + t * dv
        if plane.bow_box is not None and any(plane.bow_mm):
            # the ray meets the bowed surface: the plane shifted by the height where it met it,
            # again (the height's slope is ~0.01, so each pass gains two digits)
            with np.errstate(all="ignore"):  # rays along the plane: inf, then NaN, never a hit
                for _ in range(5):
                    t = (np.float32(num) - plane.bow_height(s, q)) / denom
                    s = np.float32(cu) + t * du
                    q = np.float32(cv_) + t * dv
        w, h = plane.size_mm
        hit = (t > 1.0) & (s >= 0) & (s < w) & (q >= 0) & (q < h)
        return t, s, q, hit

    def window(self, plane: Plane, step: int = 8):
        """The window of supersamples the plane can cover, from a coarse trace."""
        full = (slice(0, self.shape[0]), slice(0, self.shape[1]))
        _, _, _, hit = self.trace(plane, *full, step=step)
        if not hit.any():
            return None
        rows = np.flatnonzero(hit.any(axis=1))
        cols = np.flatnonzero(hit.any(axis=0))
        y0 = max(0, (rows[0] - 1) * step)
        y1 = min(self.shape[0], (rows[-1] + 2) * step)
        x0 = max(0, (cols[0] - 1) * step)
        x1 = min(self.shape[1], (cols[-1] + 2) * step)
        return slice(y0, y1), slice(x0, x1)


class _Layer:
    """Supersampled colour and depth for one camera."""

    def __init__(self, shape):
        self.colour = np.zeros(shape + (3,), np.uint8)
        self.depth = np.full(shape, np.inf, np.float32)

    def copy(self):
        out = _Layer.__new__(_Layer)
        out.colour = self.colour.copy()
        out.depth = self.depth.copy()
        return out

    def draw(self, cam: _Camera, plane: Plane, region=None):
        region = region or cam.window(plane)
        if region is None:
            return
        ys, xs = region
        t, s, q, hit = cam.trace(plane, ys, xs)
        zb = self.depth[ys, xs]
        m = hit & (t < zb)
        if not m.any():
            return
        mapx = (s / np.float32(plane.texel_mm) - 0.5).astype(np.float32)
        mapy = (q / np.float32(plane.texel_mm) - 0.5).astype(np.float32)
        col = cv2.remap(plane.texture, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        self.colour[ys, xs][m] = col[m]
        zb[m] = t[m]
