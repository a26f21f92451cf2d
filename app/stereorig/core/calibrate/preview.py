"""The Capture step's live preview: fast board detection in both views of a frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereorig.core.calibrate.boards import BoardSpec, detect, orient_pair


@dataclass
class Preview:
    index: int
    left: np.ndarray | None
    right: np.ndarray | None
    frame: object = None  # the StereoFrame the corners were found in (drawn together)


def preview_job(spec: BoardSpec):
    """Processor function: fast board detection in both views (downscaled, quick when absent)."""

    def run(frame) -> Preview:
        dl = detect(frame.left, spec, fast=True)
        dr = detect(frame.right, spec, fast=True)
        if dl.found and dr.found:
            dr = orient_pair(spec, dl, dr)
        return Preview(frame.index, dl.corners if dl.found else None, dr.corners if dr.found else None, frame)

    return run
