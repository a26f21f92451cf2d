"""Board observations without rendering: the synthetic rig's board poses projected through its
true calibration, with Gaussian corner noise (a second per calibration instead of a rendered
capture's minutes). *where(left_px, width, height)* keeps only the poses it accepts."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core import lens
from stereorig.core.calibrate.observations import Observations, PairObservation


def projected_observations(
    rig, where=None, n: int = 20, noise_px: float = 0.15, seed: int = 0, object_points=None
):
    truth = rig.true_calibration()
    board = rig._board_spec
    # *object_points*: the board's corners in its own frame (a bowed board's, for one)
    obj = (board.object_points() if object_points is None else object_points).astype(np.float64)
    rng = np.random.default_rng(seed)
    w, h = rig.size
    rvR, _ = cv2.Rodrigues(np.asarray(truth.R, float))
    T = np.asarray(truth.T, float).reshape(3)
    pairs = []
    for k in range(5000):
        if len(pairs) == n:
            break
        r, t = rig.board_pose(k)
        rv, _ = cv2.Rodrigues(r)
        pl = lens.project(truth.left, obj, rv, t)
        pr = lens.project(truth.right, obj @ r.T + t, rvR, T)
        lim = (w - 2, h - 2)
        if not (np.all((pl > 2) & (pl < lim)) and np.all((pr > 2) & (pr < lim))):
            continue
        if where is not None and not where(pl, w, h):
            continue
        i = len(pairs)
        pairs.append(
            PairObservation(
                i,
                f"pair {i}",
                np.arange(len(obj), dtype=np.int32),
                pl + rng.normal(0, noise_px, pl.shape),
                pr + rng.normal(0, noise_px, pr.shape),
            )  # fmt: skip
        )
    return Observations(board, (w, h), tuple(pairs))


def left_half(pl, w, h) -> bool:
    return bool(pl[:, 0].max() < w / 2)
