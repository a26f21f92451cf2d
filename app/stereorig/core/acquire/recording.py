"""Recording the stream: every captured pair into a folder a replay opens, with a manifest
(``recording.json``, see docs/formats.md) holding what a replay needs: each pair's capture time
and the source's frame number, the rate, the source, the format and the calibration in use
(``calibration.yaml`` beside it). Three formats:

- ``png``: ``left/NNNNNN.png`` + ``right/NNNNNN.png``, lossless, ~30 MB/s at 640x480 30 fps;
- ``jpeg``: the same folders as ``.jpg`` at a stated quality (95 unless told);
- ``ffv1``: ``left.mkv`` + ``right.mkv``, FFV1 (lossless) through OpenCV's video writer.

Encoding and writing run on the recorder's own thread (never in the live loop); if the disk
cannot keep up, pairs are dropped and counted, never queued without bound. A pair is written
all or nothing; a full or read-only disk stops the recording with one sentence saying what was
kept. :meth:`Recorder.close` returns a :class:`RecordingSummary`."""

from __future__ import annotations

import json
import queue
import threading
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from stereorig.core.atomic import (
    atomic_write_files,
    atomic_write_text,
    encode_image,
    ensure_free_space,
    write_error,
)
from stereorig.core.errors import StereorigError, WriteError

MANIFEST = "recording.json"
FORMATS = ("png", "jpeg", "ffv1")
VIDEO_FOURCC = {"ffv1": ("FFV1", ".mkv")}
DEFAULT_JPEG_QUALITY = 95
MIN_FREE_BYTES = 64 * 2**20  # stop before the disk is full: OpenCV's video writer fails silently


@dataclass
class RecordingSummary:
    """What a recording wrote: said at Stop and kept in the manifest."""

    folder: str
    format: str
    written: int = 0
    dropped: int = 0  # pairs the recorder could not keep up with
    source_gaps: int = 0  # frames the source's numbering skipped before they reached the recorder
    seconds: float = 0.0  # first to last recorded pair's capture time
    bytes: int = 0
    nominal_fps: float = 0.0
    error: str = ""

    @property
    def fps(self) -> float:
        return (self.written - 1) / self.seconds if self.written > 1 and self.seconds > 0 else 0.0

    @property
    def mb_per_s(self) -> float:
        return self.bytes / 2**20 / self.seconds if self.seconds > 0 else 0.0

    def sentence(self) -> str:
        fmt = {"png": "PNG", "jpeg": "JPEG", "ffv1": "FFV1 video"}.get(self.format, self.format)
        s = f"Recorded {self.written} pairs"
        if self.written > 1:
            s += f" over {self.seconds:.1f} s ({self.fps:.1f} pairs/s"
            s += f" of the source's {self.nominal_fps:g} fps)" if self.nominal_fps else ")"
        mb = self.bytes / 2**20
        s += f" in {self.folder} as {fmt}, {mb:.{0 if mb >= 10 else 1}f} MB"
        if self.seconds > 0:
            s += f" ({self.mb_per_s:.1f} MB/s)"
        s += f"; {self.dropped} dropped by the recorder"
        if self.source_gaps:
            s += f", {self.source_gaps} missed before it (gaps in the source's frame numbers)"
        if self.error:
            s += f". Stopped early: {self.error}"
        return s + "."


@dataclass
class _Manifest:
    format: str
    source: str = ""
    nominal_fps: float = 0.0
    size: list = field(default_factory=list)
    started: str = ""
    jpeg_quality: int | None = None
    calibration: str | None = None
    left: str = "left"
    right: str = "right"
    complete: bool = False
    written: int = 0
    dropped: int = 0
    source_gaps: int = 0
    seconds: float = 0.0
    measured_fps: float = 0.0
    bytes: int = 0
    error: str = ""
    t: list = field(default_factory=list)  # capture time of each pair, s from the first
    source_index: list = field(default_factory=list)  # the source's frame number of each pair
    version: int = 1


def read_manifest(folder: str | Path) -> dict | None:
    """The recording manifest in *folder*, or None when there is none (FormatError-free: a
    damaged manifest reads as None, the frames are still there)."""
    p = Path(folder) / MANIFEST
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) and d.get("format") in FORMATS else None


class Recorder:
    """Writes every pair given to :meth:`add` into *folder* (see the module docstring)."""

    MANIFEST_EVERY_S = 5.0

    def __init__(
        self,
        folder,
        format: str = "png",
        *,
        source_name: str = "",
        nominal_fps: float = 0.0,
        calibration=None,
        jpeg_quality: int = DEFAULT_JPEG_QUALITY,
        max_queue: int = 32,
    ):
        if format not in FORMATS:
            raise StereorigError(f"unknown recording format '{format}' (use {', '.join(FORMATS)})")
        self.folder = Path(folder)
        self.format = format
        self._lock = threading.Lock()  # the manifest's lists, between the writer and close()
        self.jpeg_quality = int(jpeg_quality)
        if read_manifest(self.folder) is not None or any(
            (self.folder / n).exists() and any((self.folder / n).iterdir())
            for n in ("left", "right")
            if (self.folder / n).is_dir()
        ):
            raise StereorigError(f"{self.folder} already holds a recording: choose an empty folder")
        self._m = _Manifest(
            format,
            source=source_name,
            nominal_fps=float(nominal_fps),
            started=datetime.now(timezone.utc).isoformat(timespec="seconds"),
            jpeg_quality=self.jpeg_quality if format == "jpeg" else None,
        )
        self.written = 0
        self.dropped = 0
        self.error = ""
        if format in VIDEO_FOURCC:
            ext = VIDEO_FOURCC[format][1]
            self._m.left, self._m.right = f"left{ext}", f"right{ext}"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            if format not in VIDEO_FOURCC:
                (self.folder / "left").mkdir(exist_ok=True)
                (self.folder / "right").mkdir(exist_ok=True)
            if calibration is not None:
                from stereorig.core.io.calibration_file import save_calibration

                save_calibration(self.folder / "calibration.yaml", calibration)
                self._m.calibration = "calibration.yaml"
            self._save_manifest()
        except OSError as e:
            raise write_error(e, self.folder) or e from None
        self._q: queue.Queue = queue.Queue(maxsize=max_queue)
        self._videos = None
        self._t0 = None
        self._last_offered = None
        self._last_pose = None
        self._last_manifest = time.monotonic()
        self._manifest_every = self.MANIFEST_EVERY_S
        self._abandoned = False
        self._thread = threading.Thread(target=self._run, name="stereorig-recorder", daemon=True)
        self._thread.start()

    # -- the live side (the reader thread: never blocks) ---------------------------------------
    def add(self, left, right, t: float | None = None, index: int | None = None) -> bool:
        """Queue one pair (False: dropped, the writer is behind or stopped)."""
        if self.error:
            return False
        if index is not None:  # frames the source's numbering skipped before they came here
            if self._last_offered is not None and index > self._last_offered + 1:
                self._m.source_gaps += index - self._last_offered - 1
            self._last_offered = index
        try:
            self._q.put_nowait((left, right, time.monotonic() if t is None else float(t), index))
            return True
        except queue.Full:
            self.dropped += 1
            return False

    def add_frame(self, frame) -> bool:
        """Queue a StereoFrame (a replay of stills hands one pose again and again: kept once)."""
        if frame.pose is not None and frame.pose == self._last_pose:
            return False
        self._last_pose = frame.pose
        return self.add(frame.left, frame.right, frame.timestamp, frame.index)

    # -- the writer thread ---------------------------------------------------------------------
    def _run(self):
        try:
            while True:
                item = self._q.get()
                if item is None:
                    return
                if self._abandoned:  # close() gave up waiting: count the rest as dropped
                    self.dropped += 1
                    continue
                try:
                    self._write(*item)
                except Exception as e:  # a full disk, a read-only folder, a damaged frame: say it, stop
                    we = write_error(e, self.folder)
                    kept = f"{self.written} pairs kept"  # the recording's folder named, not left/
                    self.error = str(WriteError(self.folder, we.errno_name, kept, we.errno) if we else e)
                    self._drain()
                    return
        finally:
            # the videos belong to this thread: released here, never while a frame is being
            # encoded (released from close() while the thread was still writing, FFmpeg's FFV1
            # encoder aborted the whole process: "Assertion bytes < pkt->size / f->slice_count")
            for w in self._videos or ():
                w.release()
            self._videos = None
            if self._abandoned:
                try:
                    self._save_manifest()
                except (StereorigError, OSError):  # the folder gone or full: the frames stay
                    pass

    def _drain(self):
        """After a failure: what is still queued is dropped (and counted), nothing blocks."""
        while True:
            try:
                item = self._q.get_nowait()
            except queue.Empty:
                return
            if item is None:
                return
            self.dropped += 1

    def _write(self, left, right, t, index):
        n = self.written + 1
        if n % 30 == 1:
            ensure_free_space(self.folder, MIN_FREE_BYTES)
        if self.format in VIDEO_FOURCC:
            self._write_video(left, right)
        else:
            ext, params = (".png", []) if self.format == "png" else (".jpg", [1, self.jpeg_quality])
            data = {
                self.folder / "left" / f"{n:06d}{ext}": encode_image("x" + ext, left, params),
                self.folder / "right" / f"{n:06d}{ext}": encode_image("x" + ext, right, params),
            }
            atomic_write_files(data)  # both or neither
            self._m.bytes += sum(len(b) for b in data.values())
        if self._t0 is None:
            self._t0 = t
            self._m.size = [int(left.shape[1]), int(left.shape[0])]
        with self._lock:
            self._m.t.append(round(t - self._t0, 6))
            self._m.source_index.append(index)
            self.written = n
        if time.monotonic() - self._last_manifest > self._manifest_every:
            t0 = time.monotonic()
            self._save_manifest()
            # a long recording's manifest takes longer to write: never more than 2 % of the time
            self._manifest_every = max(self.MANIFEST_EVERY_S, 50 * (time.monotonic() - t0))

    def _write_video(self, left, right):
        import cv2

        if self._videos is None:
            fourcc, _ = VIDEO_FOURCC[self.format]
            size = (left.shape[1], left.shape[0])
            fps = self._m.nominal_fps or 30.0
            self._videos = []
            for name in (self._m.left, self._m.right):
                w = cv2.VideoWriter(str(self.folder / name), cv2.VideoWriter_fourcc(*fourcc), fps, size)
                if not w.isOpened():
                    for o in self._videos:
                        o.release()
                    self._videos = None
                    raise StereorigError(f"this OpenCV cannot write {fourcc} video into {self.folder}")
                self._videos.append(w)
        self._videos[0].write(left)
        self._videos[1].write(right)

    # -- the manifest --------------------------------------------------------------------------
    def _save_manifest(self):
        with self._lock:
            text = self._manifest_text()
        atomic_write_text(self.folder / MANIFEST, text)
        self._last_manifest = time.monotonic()

    def _manifest_text(self) -> str:
        m = self._m
        m.written, m.dropped, m.error = self.written, self.dropped, self.error
        m.seconds = m.t[-1] if m.t else 0.0
        m.measured_fps = round((len(m.t) - 1) / m.seconds, 3) if m.seconds > 0 else 0.0
        if self.format in VIDEO_FOURCC:
            m.bytes = sum(
                (self.folder / n).stat().st_size for n in (m.left, m.right) if (self.folder / n).exists()
            )
        d = asdict(m)
        lists = {k: d.pop(k) for k in ("t", "source_index")}
        # one line a key, the two per-pair lists on one line each (an hour at 30 fps is 108,000
        # entries: one number a line took 0.85 s to write, this 0.3 s, and 2.4 -> 1.9 MB)
        text = json.dumps(d, indent=1)[:-2]
        for k, v in lists.items():
            text += f',\n "{k}": ' + json.dumps(v, separators=(",", ":"))
        return text + "\n}\n"

    def close(self, timeout: float = 10.0) -> RecordingSummary:
        """Finish writing what is queued, close the videos and write the final manifest."""
        if self._thread.is_alive():
            self._q.put(None)
            self._thread.join(timeout)
        if self._thread.is_alive():  # still encoding: it drops the rest and closes the files itself
            self._abandoned = True
        self._m.complete = not self._thread.is_alive()
        try:
            self._save_manifest()
        except WriteError as e:
            self.error = self.error or str(
                e.with_kept(f"{self.written} pairs kept, the manifest not updated")
            )
        return self.summary()

    def summary(self) -> RecordingSummary:
        m = self._m
        return RecordingSummary(
            str(self.folder),
            self.format,
            self.written,
            self.dropped,
            m.source_gaps,
            m.t[-1] if m.t else 0.0,
            m.bytes,
            m.nominal_fps,
            self.error,
        )
