"""Small copies of the kept pairs' left images, for the Capture step's strip."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core.errors import StereorigError

THUMB_WIDTH = 160


def thumbnail(img: np.ndarray, width: int = THUMB_WIDTH) -> np.ndarray:
    """*img* shrunk to *width* pixels across, its aspect kept."""
    h, w = img.shape[:2]
    return cv2.resize(img, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)


def session_thumbnails(session, pairs) -> list[tuple[int, np.ndarray]]:
    """(index, thumbnail) of each pair's left image (for a worker thread); unreadable images
    are skipped."""
    from stereorig.core.io.images import read_image

    out = []
    for p in pairs:
        try:
            out.append((p.index, thumbnail(read_image(session.path(p.left)))))
        except StereorigError:
            pass
    return out
