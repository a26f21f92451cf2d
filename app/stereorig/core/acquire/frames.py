"""What every frame source shares: the :class:`StereoFrame` a source delivers, the
:class:`FrameSource` interface, :class:`EndOfStream`, and the helpers the cameras and replays
use (pair check, conversion to BGR, pacing a file at a camera's rate).

``read()`` returns a :class:`StereoFrame` (BGR uint8 images, timestamps in seconds on the
monotonic clock) or raises :class:`SourceError` with a sentence for the technician.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from stereorig.core.errors import SourceError


@dataclass
class StereoFrame:
    """One synchronised pair. ``skew_s`` is how far apart the two grabs were."""

    left: np.ndarray
    right: np.ndarray
    t_left: float
    t_right: float
    index: int
    truth_depth: tuple | None = field(default=None, repr=False)  # synthetic rig only
    pose: int | None = None  # a replay of stills: the pair shown (frames with one pose are one still)

    @property
    def skew_s(self) -> float:
        return abs(self.t_right - self.t_left)

    @property
    def timestamp(self) -> float:
        return 0.5 * (self.t_left + self.t_right)


class FrameSource(abc.ABC):
    """open() -> read() ... -> close(). Sources are context managers."""

    kind = "source"

    @abc.abstractmethod
    def open(self) -> FrameSource: ...

    @abc.abstractmethod
    def read(self) -> StereoFrame: ...

    @abc.abstractmethod
    def close(self) -> None: ...

    @property
    @abc.abstractmethod
    def size(self) -> tuple[int, int]: ...

    @property
    def fps(self) -> float:
        return 0.0

    @property
    def name(self) -> str:
        return self.kind

    @property
    def is_open(self) -> bool:
        return False

    def properties(self) -> dict:
        return {"kind": self.kind, "name": self.name, "size": list(self.size), "fps": self.fps}

    def camera_settings(self) -> dict:
        """What the cameras report of their settings ({"left": {...}, "right": {...}}, see
        camera_settings.py): a replay knows only its resolution."""
        from stereorig.core.camera_settings import empty

        return {"left": empty(self.size), "right": empty(self.size)}

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()

    def __iter__(self):
        while True:
            try:
                yield self.read()
            except EndOfStream:
                return


class EndOfStream(SourceError):
    """A replay source has no more frames."""


def _check_pair(left: np.ndarray, right: np.ndarray, what: str):
    if left.shape[:2] != right.shape[:2]:
        raise SourceError(
            f"{what}: the left image is {left.shape[1]}x{left.shape[0]} but the right one is "
            f"{right.shape[1]}x{right.shape[0]}; both cameras must use the same resolution"
        )


def _as_bgr(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


class _Pace:
    """Frames of a file at a camera's rate: ``wait()`` before each read sleeps until the next
    frame is due (a replay had read all 39 frames of a 5 fps video in 0.2 s and shown none)."""

    def __init__(self, fps: float):
        self.fps = max(0.0, float(fps))
        self._next = 0.0

    def wait(self):
        if self.fps <= 0:
            return
        now = time.monotonic()
        if self._next > now:
            time.sleep(self._next - now)
        self._next = max(now, self._next) + 1.0 / self.fps
