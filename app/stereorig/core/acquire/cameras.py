"""Live cameras through cv2.VideoCapture: two USB cameras (:class:`UsbStereoSource`), one
side-by-side device or video (:class:`SideBySideSource`), how to open and configure one camera,
and the cameras the OS lists."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.acquire.frames import EndOfStream, FrameSource, StereoFrame, _as_bgr, _check_pair, _Pace
from stereorig.core.errors import SourceError

RESOLUTION_PRESETS: dict[str, tuple[int, int]] = {
    "640x360": (640, 360),
    "640x480": (640, 480),
    "800x600": (800, 600),
    "1280x720": (1280, 720),
    "1280x960": (1280, 960),
    "1920x1080": (1920, 1080),
}

BACKENDS = {
    "any": cv2.CAP_ANY,
    "v4l2": cv2.CAP_V4L2,
    "dshow": cv2.CAP_DSHOW,
    "msmf": cv2.CAP_MSMF,
    "ffmpeg": cv2.CAP_FFMPEG,
}


# -- cameras ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CameraSettings:
    """How to open one USB camera."""

    index: int
    backend: str = "any"
    size: tuple[int, int] = (640, 480)
    fps: float = 30.0
    fourcc: str = "MJPG"
    autofocus: bool = False
    exposure: float | None = None
    gain: float | None = None


def default_backend() -> str:
    if sys.platform.startswith("linux"):
        return "v4l2"
    if sys.platform == "win32":
        return "dshow"
    return "any"


def open_capture(settings: CameraSettings, capture_factory=cv2.VideoCapture):
    """Open and configure one camera; raise SourceError if it cannot deliver a frame."""
    if settings.backend not in BACKENDS:
        raise SourceError(f"unknown camera backend '{settings.backend}' (use {', '.join(BACKENDS)})")
    cap = capture_factory(settings.index, BACKENDS[settings.backend])
    if cap is None or not cap.isOpened():
        raise SourceError(
            f"camera {settings.index} could not be opened ({settings.backend}); is it plugged in "
            "and not used by another program?"
        )
    w, h = settings.size
    if settings.fourcc:
        cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*settings.fourcc[:4].ljust(4)))
    cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
    cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
    cap.set(cv2.CAP_PROP_FPS, settings.fps)
    cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
    if not settings.autofocus:
        cap.set(cv2.CAP_PROP_AUTOFOCUS, 0)  # ignored where the driver has no autofocus
    if settings.exposure is not None:
        cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)
        cap.set(cv2.CAP_PROP_EXPOSURE, settings.exposure)
    if settings.gain is not None:
        cap.set(cv2.CAP_PROP_GAIN, settings.gain)
    return cap


class UsbStereoSource(FrameSource):
    """Two USB cameras through cv2.VideoCapture. Both are grabbed, then both retrieved, so the
    pair is as close in time as the hardware allows; the skew between the grabs is reported."""

    kind = "usb"

    def __init__(self, left: CameraSettings, right: CameraSettings, capture_factory=cv2.VideoCapture):
        if left.index == right.index:
            raise SourceError("the left and right camera are the same device; pick two cameras")
        self.settings = (left, right)
        self._factory = capture_factory
        self._caps = None
        self._index = 0
        self._size = left.size

    def open(self):
        self.close()
        caps = []
        try:
            for s in self.settings:
                caps.append(open_capture(s, self._factory))
        except SourceError:
            for c in caps:
                c.release()
            raise
        self._caps = caps
        self._snapshot_settings()
        w = int(caps[0].get(cv2.CAP_PROP_FRAME_WIDTH)) or self.settings[0].size[0]
        h = int(caps[0].get(cv2.CAP_PROP_FRAME_HEIGHT)) or self.settings[0].size[1]
        self._size = (w, h)
        self._index = 0
        return self

    def read(self) -> StereoFrame:
        if self._caps is None:
            raise SourceError("the cameras are not open")
        lcap, rcap = self._caps
        ok_l = lcap.grab()
        t_l = time.monotonic()
        ok_r = rcap.grab()
        t_r = time.monotonic()
        if not (ok_l and ok_r):
            which = "left" if not ok_l else "right"
            idx = self.settings[0 if not ok_l else 1].index
            raise SourceError(
                f"the {which} camera (device {idx}) stopped delivering frames; was it unplugged?"
            )
        ok_l, left = lcap.retrieve()
        ok_r, right = rcap.retrieve()
        if not ok_l or left is None or not ok_r or right is None:
            raise SourceError("a camera delivered an empty frame; check the cable and the USB bandwidth")
        _check_pair(left, right, "cameras")
        i = self._index
        self._index += 1
        return StereoFrame(_as_bgr(left), _as_bgr(right), t_l, t_r, i)

    def close(self):
        if self._caps:
            for c in self._caps:
                c.release()
        self._caps = None

    @property
    def is_open(self) -> bool:
        return self._caps is not None

    @property
    def size(self):
        return self._size

    @property
    def fps(self):
        if self._caps:
            return float(self._caps[0].get(cv2.CAP_PROP_FPS) or self.settings[0].fps)
        return self.settings[0].fps

    @property
    def name(self):
        return f"USB cameras {self.settings[0].index} (left) and {self.settings[1].index} (right)"

    def camera_settings(self) -> dict:
        """What the cameras reported when they were opened (read once there: the OS listing is
        slow and the captures belong to the reader thread afterwards)."""
        from stereorig.core.camera_settings import empty

        snap = getattr(self, "_settings_snapshot", None)
        if snap is not None:
            return {side: dict(v) for side, v in snap.items()}
        return {side: empty(s.size) for side, s in zip(("left", "right"), self.settings)}

    def _snapshot_settings(self):
        from stereorig.core.camera_settings import from_capture

        try:
            names = {c.index: c.name for c in list_cameras(self.settings[0].backend)}
        except Exception:  # the OS listing failing must not stop the cameras
            names = {}
        self._settings_snapshot = {
            side: from_capture(cap, names.get(s.index))
            for side, s, cap in zip(("left", "right"), self.settings, self._caps)
        }


class SideBySideSource(FrameSource):
    """One device or video whose frames hold the left view in the left half and the right view
    in the right half."""

    kind = "sbs"

    def __init__(
        self,
        device: int | str,
        settings: CameraSettings | None = None,
        capture_factory=cv2.VideoCapture,
        fps: float = 0.0,
        loop: bool = False,
    ):
        self.device = device
        self.settings = settings
        self._factory = capture_factory
        self._cap = None
        self._index = 0
        self._size = (0, 0)
        self._pace = _Pace(fps)  # a video file: its frames at this rate (0: as fast as read)
        self.loop = loop  # a video file: start again at its end

    def open(self):
        self.close()
        if isinstance(self.device, int):
            s = self.settings or CameraSettings(self.device, size=(1280, 480))
            self._cap = open_capture(s, self._factory)
        else:
            if not Path(self.device).is_file():
                raise SourceError(f"no video file at {self.device}")
            self._cap = self._factory(str(self.device))
            if not self._cap.isOpened():
                raise SourceError(f"cannot read the video {self.device} (unknown or damaged format)")
        self._index = 0
        self._settings_snapshot = None
        if isinstance(self.device, int):  # read once here: the reader thread owns the capture after
            from stereorig.core.camera_settings import from_capture

            try:
                name = next((c.name for c in list_cameras() if c.index == self.device), self.name)
            except Exception:
                name = self.name
            self._settings_snapshot = from_capture(self._cap, name)
        return self

    def read(self):
        if self._cap is None:
            raise SourceError("the side-by-side source is not open")
        video = isinstance(self.device, str)
        if video:
            self._pace.wait()
        ok, frame = self._cap.read()
        if video and (not ok or frame is None) and self.loop:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, frame = self._cap.read()
        t = time.monotonic()
        if not ok or frame is None:
            if video:
                raise EndOfStream("end of the side-by-side video")
            raise SourceError("the side-by-side camera stopped delivering frames; was it unplugged?")
        if frame.shape[1] % 2:
            raise SourceError("a side-by-side frame must have an even width")
        half = frame.shape[1] // 2
        left, right = frame[:, :half], frame[:, half:]
        self._size = (half, frame.shape[0])
        i = self._index
        self._index += 1
        return StereoFrame(_as_bgr(np.ascontiguousarray(left)), _as_bgr(np.ascontiguousarray(right)), t, t, i)

    def close(self):
        if self._cap is not None:
            self._cap.release()
        self._cap = None

    @property
    def is_open(self):
        return self._cap is not None

    @property
    def size(self):
        return self._size

    @property
    def fps(self):
        if isinstance(self.device, str):
            return self._pace.fps
        return self.settings.fps if self.settings is not None else 0.0

    @property
    def name(self):
        return f"side-by-side {self.device}"

    def camera_settings(self) -> dict:
        """One device for both views: its settings (read when it was opened) for each, at half
        its width; a side-by-side video knows only its resolution."""
        from stereorig.core.camera_settings import empty

        snap = getattr(self, "_settings_snapshot", None)
        if snap is None:
            return {"left": empty(self.size), "right": empty(self.size)}
        s = dict(snap)
        s["resolution"] = list(self.size)
        return {"left": dict(s), "right": dict(s)}


# -- listing and specs ----------------------------------------------------------------------
@dataclass(frozen=True)
class CameraInfo:
    index: int
    name: str
    backend: str
    path: str = ""


def list_cameras(backend: str = "any") -> list[CameraInfo]:
    """Cameras the OS reports, with names where it gives them (cv2-enumerate-cameras)."""
    try:
        from cv2_enumerate_cameras import enumerate_cameras
    except ImportError:  # pragma: no cover - dependency missing
        return []
    try:
        found = enumerate_cameras(BACKENDS.get(backend, cv2.CAP_ANY))
    except Exception:  # the OS layer can fail on exotic systems; no cameras is the answer
        return []
    out, seen = [], set()
    for c in found:
        if c.index in seen:
            continue
        seen.add(c.index)
        out.append(CameraInfo(int(c.index), str(c.name or f"camera {c.index}"), backend, str(c.path or "")))
    return out
