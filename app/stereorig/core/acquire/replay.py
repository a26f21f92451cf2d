"""Replay of recordings: two folders (or one) of image pairs (:class:`ImageFolderSource`, paced
or read as fast as asked, with pause/step controls) and two video files
(:class:`VideoPairSource`). A folder the Depth step recorded (core.acquire.recording) carries a
manifest: the sources read its rate and capture times (``recorded_fps``, ``recorded_time``), and
:func:`open_recording` opens either format (image folders or FFV1 videos) at its recorded rate."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2

from stereorig.core.acquire.frames import EndOfStream, FrameSource, StereoFrame, _as_bgr, _check_pair, _Pace
from stereorig.core.acquire.recording import VIDEO_FOURCC, read_manifest
from stereorig.core.errors import SourceError
from stereorig.core.io.images import read_image, resolve_pairs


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
        self.manifest: dict | None = None  # a recording's (core.acquire.recording)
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
        self.manifest = read_manifest(self.left) if self.right in (None, "") else None
        if self.manifest is not None and self.manifest["format"] in VIDEO_FOURCC:
            m = self.manifest
            raise SourceError(
                f"{self.left} is a video recording ({m['format'].upper()}): open it as videos, "
                f"{Path(self.left) / m['left']} and {Path(self.left) / m['right']}"
            )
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

    @property
    def recorded_fps(self) -> float:
        """The rate the pairs were recorded at (the manifest's, measured), 0 when unknown."""
        return float((self.manifest or {}).get("measured_fps") or 0.0)

    def recorded_time(self, pos: int) -> float | None:
        """Pair *pos*'s capture time, s from the first pair (the manifest's), None when unknown."""
        t = (self.manifest or {}).get("t") or []
        return float(t[pos]) if 0 <= pos < len(t) else None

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
        self.manifest: dict | None = None  # a recording's, beside the videos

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
        m = read_manifest(self.paths[0].parent)
        self.manifest = m if m is not None and m.get("left") == self.paths[0].name else None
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
        if self.recorded_fps > 0:
            return self.recorded_fps
        return float(self._caps[0].get(cv2.CAP_PROP_FPS)) if self._caps else 0.0

    recorded_fps = ImageFolderSource.recorded_fps
    recorded_time = ImageFolderSource.recorded_time

    @property
    def name(self):
        return f"videos {self.paths[0].name} + {self.paths[1].name}"


def open_recording(folder: str | Path, fps: float | None = None, loop: bool = False) -> FrameSource:
    """The source that replays a recording folder (built, not opened): image folders or FFV1
    videos as its manifest says, paced at the recorded rate unless *fps* is given (0: as fast
    as read). SourceError when the folder holds no recording manifest."""
    folder = Path(folder)
    m = read_manifest(folder)
    if m is None:
        raise SourceError(f"{folder} holds no recording (no readable recording.json)")
    rate = float(m.get("measured_fps") or m.get("nominal_fps") or 0.0) if fps is None else float(fps)
    if m["format"] in VIDEO_FOURCC:
        return VideoPairSource(folder / m["left"], folder / m["right"], fps=rate, loop=loop)
    return ImageFolderSource(folder, None, loop=loop, fps=rate)
