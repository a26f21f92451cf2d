"""Frame sources behind one interface: two USB cameras, one side-by-side camera, replay of
folders or videos, and the synthetic rig (``stereorig.core.acquire.synthetic``).

``read()`` returns a :class:`StereoFrame` (BGR uint8 images, timestamps in seconds on the
monotonic clock) or raises :class:`SourceError` with a sentence for the technician.
"""

from __future__ import annotations

import abc
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.errors import SourceError
from stereorig.core.io.images import read_image, resolve_pairs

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


# -- replay ------------------------------------------------------------------------------------
class ImageFolderSource(FrameSource):
    """Replay two folders (or globs) of images, paired in sorted order, or one folder holding
    both cameras' images (*right* None or empty; see io.images.pair_folder).

    With *fps* 0 each read() returns the next pair (scripts, the command line). With *fps* > 0
    the pairs advance at that rate and each is delivered again every 1/DISPLAY_HZ s while it is
    shown, so the views stay live; ``pause()``, ``resume()``, ``step(+1 / -1)`` and ``loop``
    control it from any thread. Frames carry ``pose`` = the pair's position."""

    kind = "folders"
    DISPLAY_HZ = 10.0

    def __init__(self, left: str | Path, right: str | Path | None, loop: bool = False, fps: float = 0.0):
        self.left, self.right = left, right
        self.loop = loop
        self._fps = float(fps)
        self._pairs: list = []
        self._pos = 0
        self._index = 0
        self._size = (0, 0)
        self._open = False
        self._lock = threading.Lock()
        self._paused = False
        self._shown = -1  # position of the pair on screen (paced mode)
        self._until = 0.0  # when it gives way to the next one
        self._next_read = 0.0
        self._cache: tuple | None = None  # (position, left, right) decoded

    def open(self):
        self._pairs = resolve_pairs(self.left, self.right)
        first = read_image(self._pairs[0][0])
        self._size = (first.shape[1], first.shape[0])
        self._pos = 0
        self._index = 0
        self._shown, self._until, self._next_read, self._cache = -1, 0.0, 0.0, None
        self._open = True
        return self

    def __len__(self):
        return len(self._pairs)

    # -- replay controls (any thread) ------------------------------------------------------
    @property
    def paused(self) -> bool:
        return self._paused

    def pause(self):
        self._paused = True

    def resume(self):
        with self._lock:
            self._paused = False
            self._until = time.monotonic() + self._period()

    def step(self, delta: int = 1):
        """Show the next (+1) or previous (-1) pair now (wrapping round)."""
        with self._lock:
            n = max(1, len(self._pairs))
            self._shown = (max(self._shown, 0) + delta) % n
            self._until = time.monotonic() + self._period()

    @property
    def position(self) -> int:
        """The pair shown (paced mode) or read last."""
        return self._shown if self._fps > 0 else self._pos - 1

    def _period(self) -> float:
        return 1.0 / self._fps if self._fps > 0 else 0.0

    def _load(self, pos: int):
        if self._cache is None or self._cache[0] != pos:
            lp, rp = self._pairs[pos]
            left, right = _as_bgr(read_image(lp)), _as_bgr(read_image(rp))
            _check_pair(left, right, f"pair {lp.name} / {rp.name}")
            self._cache = (pos, left, right)
        return self._cache[1].copy(), self._cache[2].copy()

    def read(self):
        if not self._open:
            raise SourceError("the replay source is not open")
        if self._fps <= 0:
            if self._pos >= len(self._pairs):
                if not self.loop:
                    raise EndOfStream("end of the recorded pairs")
                self._pos = 0
            pos = self._pos
            self._pos += 1
        else:
            delay = self._next_read - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            now = time.monotonic()
            self._next_read = now + min(self._period(), 1.0 / self.DISPLAY_HZ)
            with self._lock:
                if self._shown < 0 or (not self._paused and now >= self._until):
                    nxt = self._shown + 1
                    if nxt >= len(self._pairs):
                        if not self.loop:
                            raise EndOfStream("end of the recorded pairs")
                        nxt = 0
                    self._shown, self._until = nxt, now + self._period()
                pos = self._shown
        left, right = self._load(pos)
        t = time.monotonic()
        i = self._index
        self._index += 1
        return StereoFrame(left, right, t, t, i, pose=pos)

    def close(self):
        self._open = False

    @property
    def is_open(self):
        return self._open

    @property
    def size(self):
        return self._size

    @property
    def fps(self):
        """Frames delivered per second (0: as fast as they are read)."""
        return max(self._fps, self.DISPLAY_HZ) if self._fps > 0 else 0.0

    @property
    def name(self):
        return f"images {self.left}" + (f" + {self.right}" if self.right else " (both cameras)")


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


class VideoPairSource(FrameSource):
    """Replay two video files frame by frame."""

    kind = "videos"

    def __init__(
        self,
        left: str | Path,
        right: str | Path,
        capture_factory=cv2.VideoCapture,
        fps: float = 0.0,
        loop: bool = False,
    ):
        self.paths = (Path(left), Path(right))
        self._factory = capture_factory
        self._caps = None
        self._index = 0
        self._size = (0, 0)
        self._pace = _Pace(fps)  # the pairs at this rate (0: as fast as they are read)
        self.loop = loop  # start again at the end of the shorter video

    def open(self):
        self.close()
        caps = []
        for p in self.paths:
            if not p.is_file():
                raise SourceError(f"no video file at {p}")
            c = self._factory(str(p))
            if not c.isOpened():
                for o in caps:
                    o.release()
                raise SourceError(f"cannot read the video {p} (unknown or damaged format)")
            caps.append(c)
        self._caps = caps
        self._size = (int(caps[0].get(cv2.CAP_PROP_FRAME_WIDTH)), int(caps[0].get(cv2.CAP_PROP_FRAME_HEIGHT)))
        self._index = 0
        return self

    def read(self):
        if self._caps is None:
            raise SourceError("the videos are not open")
        self._pace.wait()
        ok_l, left = self._caps[0].read()
        ok_r, right = self._caps[1].read()
        if not (ok_l and ok_r) and self.loop:
            for c in self._caps:
                c.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok_l, left = self._caps[0].read()
            ok_r, right = self._caps[1].read()
        if not (ok_l and ok_r):
            raise EndOfStream("end of the videos")
        _check_pair(left, right, "videos")
        t = time.monotonic()
        i = self._index
        self._index += 1
        return StereoFrame(_as_bgr(left), _as_bgr(right), t, t, i)

    def close(self):
        if self._caps:
            for c in self._caps:
                c.release()
        self._caps = None

    @property
    def is_open(self):
        return self._caps is not None

    @property
    def size(self):
        return self._size

    @property
    def fps(self):
        if self._pace.fps > 0:
            return self._pace.fps
        return float(self._caps[0].get(cv2.CAP_PROP_FPS)) if self._caps else 0.0

    @property
    def name(self):
        return f"videos {self.paths[0].name} + {self.paths[1].name}"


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
