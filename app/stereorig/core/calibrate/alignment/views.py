"""What the Align step shows: the anaglyph, the blend, the edge view and the rectified pair
with lines, made in the live loop (off the GUI thread) in the mode chosen."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.alignment.gauges import edge_view
from stereorig.core.colour import to_gray
from stereorig.core.rectification import RectifyMaps, draw_lines


def anaglyph(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Red-cyan anaglyph (left in red, right in cyan), BGR."""
    gl, gr = to_gray(left), to_gray(right)
    return cv2.merge([gr, gr, gl])


def blend(left: np.ndarray, right: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    return cv2.addWeighted(left, alpha, right, 1 - alpha, 0)


# -- what the Align step shows ------------------------------------------------------------
ALIGN_MODES = ("Side by side", "Anaglyph (red-cyan)", "Blend", "Edges", "Rectified")
SINGLE_VIEW_MODES = ("Anaglyph (red-cyan)", "Blend")


@dataclass(frozen=True)
class AlignFrame:
    """The images the Align step draws for one frame (BGR); ``right`` is None in the modes that
    combine both views into one."""

    index: int
    mode: str
    left: np.ndarray
    right: np.ndarray | None
    titles: tuple[str, str]


def edge_rgb(mag: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The gradient magnitude in grey with the edge map in yellow."""
    out = cv2.cvtColor(mag, cv2.COLOR_GRAY2BGR)
    out[edges > 0] = (0, 220, 255)
    return out


class AlignDisplay:
    """Consumer for the live loop: turns a frame into what the Align step shows in the chosen
    mode (anaglyph, blend, edges, or the rectified pair with lines), off the GUI thread. The mode
    and the calibration are set from any thread; the rectify maps are built here when needed."""

    def __init__(self, mode: str = ALIGN_MODES[0]):
        self._lock = threading.Lock()
        self._mode = mode
        self._calib = self._geometry = self._maps = None

    def set_mode(self, mode: str):
        if mode not in ALIGN_MODES:
            raise ValueError(f"unknown Align view '{mode}'")
        with self._lock:
            self._mode = mode

    def set_calibration(self, calib, geometry):
        with self._lock:
            self._calib, self._geometry, self._maps = calib, geometry, None

    def _rectify_maps(self, size):
        with self._lock:
            calib, geom, maps = self._calib, self._geometry, self._maps
        if calib is None or tuple(geom.size) != tuple(size):
            return None
        if maps is None:
            maps = RectifyMaps(calib, geom)
            with self._lock:
                if self._calib is calib:
                    self._maps = maps
        return maps

    def __call__(self, frame) -> AlignFrame:
        with self._lock:
            mode = self._mode
        L, R = frame.left, frame.right
        titles = ("left", "right")
        if mode == "Rectified":
            maps = self._rectify_maps(L.shape[1::-1])
            if maps is not None:
                L, R = maps.rectify(L, R)
                L, R = draw_lines(L, 24), draw_lines(R, 24)
                titles = ("left, rectified", "right, rectified")
        elif mode == "Anaglyph (red-cyan)":
            L, R, titles = anaglyph(L, R), None, ("anaglyph: left red, right cyan", "")
        elif mode == "Blend":
            L, R, titles = blend(L, R), None, ("blend of left and right", "")
        elif mode == "Edges":
            ml, el, _ = edge_view(L)
            mr, er, _ = edge_view(R)
            L, R = edge_rgb(ml, el), edge_rgb(mr, er)
            titles = ("left: gradient (grey), edges (yellow)", "right")
        return AlignFrame(frame.index, mode, L, R, titles)
