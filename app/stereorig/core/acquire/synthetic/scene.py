"""What the synthetic rig's cameras see: the fixed scene (walls, floor, cards at known
distances), the range-check target card, and the calibration board with its varied poses."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core import lens as _lens
from stereorig.core.acquire.synthetic.config import RigConfig, rot_x, rot_y, rot_z
from stereorig.core.acquire.synthetic.raytrace import Plane, noise_texture
from stereorig.core.calibrate.boards import BoardSpec
from stereorig.core.model import CameraIntrinsics


def static_planes(seed: int, lens: str) -> list[Plane]:
    """The fixed scene (back wall, floor, a box, a card, a slanted panel), textured from *seed*;
    *lens* "fisheye" doubles the wall and floor."""
    rng = np.random.default_rng([seed, 7])
    ex, ey, ez = np.eye(3)
    # a wide-angle lens sees past the pinhole rig's wall and floor: twice their size for it
    g = 2.0 if lens == "fisheye" else 1.0
    planes = [
        Plane(
            "back wall",
            (-6000 * g, -4000 * g, 6000),
            ex,
            ey,
            noise_texture(rng, 1500, 650, (1, 0.95, 0.9)),
            8.0 * g,
        ),
        Plane(
            "floor",
            (-6000 * g, 1200, 400),
            ex,
            ez,
            noise_texture(rng, 1500, 700, (0.9, 1.0, 1.05)),
            8.0 * g,
        ),
        Plane("box", (-950, -250, 1500), ex, ey, noise_texture(rng, 300, 500, (1.1, 0.9, 0.8)), 1.6),
        Plane("card 400 mm", (250, -300, 2500), ex, ey, noise_texture(rng, 200, 300, (0.8, 1.0, 1.2)), 2.0),
        Plane(
            "slanted panel",
            (-300, -900, 3300),
            rot_y(35) @ ex,
            ey,
            noise_texture(rng, 320, 240, (1.0, 1.1, 0.9)),
            3.0,
        ),
    ]
    return planes


def target_plane(seed: int, distance_mm: float) -> Plane:
    """The range-check target: a 600 x 450 mm textured card, fronto-parallel to the left
    camera, centred on its optical axis at *distance_mm*."""
    rng = np.random.default_rng([seed, 23])
    tex = noise_texture(rng, 400, 300, (1.0, 1.0, 1.0))
    z = distance_mm
    return Plane("target", (-300 + 20, -225, z), (1, 0, 0), (0, 1, 0), tex, 1.5)


def nth_board_pose(
    cfg: RigConfig, spec: BoardSpec, left_intr: CameraIntrinsics, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """The k-th board pose: rotation and translation (board mm -> left camera mm)."""
    rng = np.random.default_rng([cfg.seed, 1000 + k])
    bw, bh = spec.size_mm
    frac = rng.uniform(0.3, 0.6)  # of the image width the board spans
    fx = left_intr.fx
    z = fx * bw / (frac * cfg.width)
    r = rot_z(rng.uniform(-20, 20)) @ rot_y(rng.uniform(-38, 38)) @ rot_x(rng.uniform(-38, 38))
    # a wide-angle lens shrinks a board off-axis: it can be taken farther out (towards the
    # corners, where its distortion is largest) and still be seen whole
    reach = 0.4 if left_intr.fisheye else 0.5
    half = 0.5 - frac * reach - 0.04
    u = cfg.width * (0.5 + rng.uniform(-half, half))
    hfrac = frac * bh / bw * cfg.width / cfg.height
    vhalf = max(0.0, 0.5 - hfrac * reach - 0.04)
    v = cfg.height * (0.5 + rng.uniform(-vhalf, vhalf))
    if left_intr.fisheye:  # the ray through (u, v) itself: its pinhole ray is far off
        ray = np.append(_lens.normalize(left_intr, [(u, v)]).reshape(2), 1.0)
    else:
        ray = np.linalg.inv(left_intr.K) @ np.array([u, v, 1.0])
    centre = ray * z + np.array([cfg.baseline_mm / 2 * 0.5, 0, 0])
    t = centre - r @ np.array([bw / 2, bh / 2, 0.0])
    return r, t


def board_plane(spec: BoardSpec, r: np.ndarray, t: np.ndarray, bow_mm=(0.0, 0.0)) -> Plane:
    """The board printed on paper (white margin of half a square) at pose (r, t); *bow_mm*
    (kx, ky): bowed as ``calibrate.board_warp`` models it (the middle towards the cameras)."""
    px = 24
    margin = 0.5
    img = spec.image(px, margin)
    texel = spec.square_mm / px
    m = int(round(margin * px)) * texel
    origin = t + r @ np.array([-m, -m, 0.0])
    tex = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    tex = cv2.convertScaleAbs(tex, alpha=0.8, beta=25)  # paper white and toner black
    inner = np.asarray(spec.object_points(), float)[:, :2]
    lo, hi = inner.min(axis=0) + m, inner.max(axis=0) + m  # texture mm
    box = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    bow = (float(bow_mm[0]), float(bow_mm[1]))
    return Plane("board", origin, r[:, 0], r[:, 1], tex, texel, bow_mm=bow, bow_box=box)
