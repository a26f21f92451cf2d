"""RigController: owns the frame source and its capture thread, the current calibration and the
processors pages start; reports errors and rates to the window on a timer (never per frame)."""

from __future__ import annotations

from PySide6 import QtCore
from superqt.utils import create_worker

from stereorig.core.errors import StereorigError
from stereorig.core.live import Processor, SourceReader
from stereorig.core.sources import FrameSource, StereoFrame


class RigController(QtCore.QObject):
    sourceChanged = QtCore.Signal(str)
    sourceFailed = QtCore.Signal(str)
    sourceRecovered = QtCore.Signal()
    calibrationChanged = QtCore.Signal()
    busyChanged = QtCore.Signal(bool)
    resultReady = QtCore.Signal(str)  # a processor (by key) has a new result; queued to the GUI

    POLL_MS = 100

    def __init__(self, parent=None):
        super().__init__(parent)
        self.source: FrameSource | None = None
        self.source_spec: dict = {}
        self.reader: SourceReader | None = None
        self.calibration = None  # StereoCalibration
        self.geometry = None  # RectifyGeometry
        self.processors: dict[str, tuple[Processor, object]] = {}
        self._reported_error = ""
        self._timer = QtCore.QTimer(self, interval=self.POLL_MS)
        self._timer.timeout.connect(self._poll)
        self._timer.start()

    # -- source --------------------------------------------------------------------------------
    def set_source(self, source: FrameSource, spec: dict | None = None):
        """Stop the current source (releasing its devices) and start streaming from *source*."""
        self.stop_source()
        self.source = source
        self.source_spec = dict(spec or {})
        self._reported_error = ""
        self.reader = SourceReader(source).start()
        for key, (proc, fn) in list(self.processors.items()):
            proc.stop()
            self.processors[key] = (self._new_processor(key, fn, proc.workers), fn)
        self.sourceChanged.emit(source.name)
        if source.name and hasattr(source, "true_calibration") and self.calibration is None:
            self.use_calibration(source.true_calibration(), None, announce=True)

    def stop_source(self, timeout: float = 2.0) -> bool:
        ok = True
        for proc, _ in self.processors.values():
            ok &= proc.stop(timeout)
        if self.reader is not None:
            ok &= self.reader.stop(timeout)
        self.reader = None
        return ok

    def reconnect(self):
        if self.source is not None:
            self.set_source(self.source, self.source_spec)

    def latest(self) -> StereoFrame | None:
        if self.reader is None:
            return None
        return self.reader.slot.peek()[1]

    def frame_since(self, seq: int):
        """(sequence, frame) of the newest frame if it is newer than *seq*, else (seq, None)."""
        if self.reader is None:
            return seq, None
        s, f = self.reader.slot.peek()
        return (s, f) if s != seq and f is not None else (seq, None)

    def latest_seq(self) -> int:
        return -1 if self.reader is None else self.reader.slot.peek()[0]

    @property
    def error(self) -> str:
        return self.reader.state.error if self.reader is not None else ""

    def capture_fps(self) -> float:
        return self.reader.fps.rate() if self.reader is not None else 0.0

    def skew_ms(self) -> float:
        return 1e3 * self.reader.state.last_skew_s if self.reader is not None else 0.0

    STALL_S = 0.8  # the message then shows within a second of the last frame

    def _poll(self):
        err = self.error
        if not err and self.reader is not None:
            fps = self.source.fps if self.source is not None else 0
            limit = max(self.STALL_S, 3.0 / fps) if fps else self.STALL_S * 3
            stalled = self.reader.stalled_for()
            if stalled > limit:
                err = f"no frame from {self.source.name} for {stalled:.1f} s: is the camera still connected?"
            elif self._reported_error.startswith("no frame from"):
                self._reported_error = ""
                self.sourceRecovered.emit()
        if err and err != self._reported_error:
            self._reported_error = err
            self.sourceFailed.emit(err)

    # -- processors ------------------------------------------------------------------------
    # Processors run below the GUI thread's priority: they have a frame of slack, the event loop
    # and the X server/software GL do not. Depth step with the 3D view, longest event-loop gap in
    # 3 s (tests/gui/test_window.py): 25-28 ms at equal priority with outliers of 66-77 ms in the
    # full suite, 20-26 ms with the workers at nice +5; frames shown and latency unchanged within
    # run-to-run noise (scripts/gui_bench.py --nice 0 / 5).
    NICE = 5

    def _new_processor(self, key: str, fn, workers: int = 1) -> Processor:
        inbox = self.reader.subscribe() if self.reader is not None else None
        # the page shows a result as soon as it is ready, not on the next timer tick (a 33 ms
        # timer beating against a 30 fps source skipped one frame in ten)
        proc = Processor(
            inbox, fn, on_result=lambda: self.resultReady.emit(key), workers=workers, nice=self.NICE
        )
        if inbox is not None:
            proc.start()
        return proc

    def start_processor(self, key: str, fn, workers: int = 1) -> Processor:
        """A processor fed with the newest frames (one per key); replaces any earlier one. With
        workers > 1, *fn* runs on consecutive frames in parallel and must be thread-safe."""
        self.stop_processor(key)
        proc = self._new_processor(key, fn, workers)
        self.processors[key] = (proc, fn)
        return proc

    def stop_processor(self, key: str):
        item = self.processors.pop(key, None)
        if item is not None:
            proc = item[0]
            proc.stop()
            if self.reader is not None and proc.inbox is not None:
                self.reader.unsubscribe(proc.inbox)

    def processor(self, key: str) -> Processor | None:
        item = self.processors.get(key)
        return item[0] if item else None

    def processing_fps(self) -> float:
        rates = [p.fps.rate() for p, _ in self.processors.values()]
        return max(rates) if rates else 0.0

    # -- calibration -----------------------------------------------------------------------
    def use_calibration(self, calib, geometry=None, announce: bool = True):
        from stereorig.core.rectification import stereo_rectify

        self.calibration = calib
        self.geometry = geometry or stereo_rectify(calib, float(calib.options.get("alpha", 0.0) or 0.0))
        if announce:
            self.calibrationChanged.emit()

    def run_in_background(self, fn, done=None, failed=None):
        """Run a blocking call in superqt's thread pool; callbacks arrive on the GUI thread.
        A StereorigError goes to *failed* with its message; other errors are re-raised there."""
        worker = create_worker(fn, _start_thread=False)
        self.busyChanged.emit(True)
        if done is not None:
            worker.returned.connect(done)

        def on_error(exc):
            if isinstance(exc, StereorigError) and failed is not None:
                failed(str(exc))
            elif failed is not None:
                failed(f"unexpected error: {exc}")

        worker.errored.connect(on_error)
        worker.finished.connect(lambda: self.busyChanged.emit(False))
        self._workers = [w for w in getattr(self, "_workers", []) if w.is_running] + [worker]
        worker.start()
        return worker

    def shutdown(self, timeout: float = 2.0) -> bool:
        self._timer.stop()
        ok = self.stop_source(timeout)
        self.processors.clear()
        return ok
