"""Disparity to 3D: depth maps and point clouds from a disparity map and Q.

Frame: the *rectified left* camera frame (what Q gives, x right, y down, z forward). Units:
millimetres for depth maps, metres for clouds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereorig.core.rectification import RectifyGeometry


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
    grid = _GRIDS.get(key)
    if grid is None:
        h, w = shape
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        if len(_GRIDS) >= 4:  # a few sizes (the live loop samples, then builds, at two steps)
            _GRIDS.clear()
        grid = _GRIDS[key] = (xs * step, ys * step)
    return grid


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
