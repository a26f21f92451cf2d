"""The rig's source and its one live loop: the reader thread, the consumers with one-slot
inboxes, the stepping mode, the source's health (part of :class:`stereorig.core.rig.Rig`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from stereorig.core.acquire.frames import FrameSource, StereoFrame
from stereorig.core.acquire.live import Processor, SourceReader
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.rig.events import MISALIGNMENT_KEYS, TRUE_CALIBRATION


class SourceLoop:
    """The source and live-loop half of the Rig (a mixin: the Rig's own state)."""

    STALL_S = 0.8  # a stalled source is reported within a second of its last frame
    RENDER_STALL_S = 5.0  # the synthetic rig: a render that a busy machine slows (3.5 fps seen)

    # -- source ----------------------------------------------------------------------------
    @property
    def synthetic(self) -> SyntheticRig | None:
        """The current source if it is the synthetic rig, else None."""
        return self.source if isinstance(self.source, SyntheticRig) else None

    def open_source(self, spec: str | dict) -> FrameSource:
        """Build a source from a spec string or settings dict (the one factory) and start it."""
        from stereorig.core.acquire.factory import open_source

        src = open_source(spec)
        self.set_source(src, spec if isinstance(spec, dict) else {"spec": spec})
        return src

    def set_source(self, source: FrameSource, spec: dict | None = None):
        """Stop the current source (releasing its devices) and stream from *source*. The
        synthetic rig takes the rig's misalignment; with no calibration yet, its true one."""
        self.stop_source()
        self.source = source
        self.source_spec = dict(spec or {})
        self._reported_error = ""
        if isinstance(source, SyntheticRig):
            # the spec's misalignment if it gives one (the Rig step's), else the rig's own (a spec
            # string such as synthetic:roll=1.5)
            cfg = source.config
            current = {k: float(getattr(cfg, k)) for k in MISALIGNMENT_KEYS}
            want = dict(current)
            given = self.source_spec.get("misalignment")
            if isinstance(given, dict):
                want.update({k: float(v) for k, v in given.items() if k in MISALIGNMENT_KEYS})
            if want != current:
                source.request(**want)
            if self._store_misalignment(want):
                self.events.syntheticChanged.emit(dict(self.misalignment))
            self.source_spec["misalignment"] = dict(self.misalignment)
        if self.sync and isinstance(source, SyntheticRig) and source.config.paced:
            source.config = replace(source.config, paced=False)  # frames are pulled, not paced
        if isinstance(source, SyntheticRig) and self._truth_is_stale(source):
            # before the consumers start, so that no frame runs through the old rig's truth
            self.set_calibration(source.true_calibration(), origin=TRUE_CALIBRATION)
        elif not isinstance(source, SyntheticRig) and self.calibration_origin == TRUE_CALIBRATION:
            # the synthetic rig's truth is no other source's calibration (the status bar named
            # "the true calibration of the synthetic rig" for a real rig's images)
            self.set_calibration(None)
        self.reader = SourceReader(source)
        if not self.sync:
            self.reader.start()
        for key, proc in list(self._consumers.items()):
            proc.stop()
            self._consumers[key] = self._new_consumer(key, proc.fn, proc.workers)
        self.events.sourceChanged.emit(source.name)

    def swap_cameras(self) -> FrameSource | None:
        """Exchange the source's left and right camera (plugged the other way round) and stream
        from the result: the settings' two cameras exchanged where they name one per side (USB,
        two folders, two videos), else each frame's images. None when there is no source."""
        from stereorig.core.acquire.swap import swap_source

        if self.source is None:
            return None
        source, spec = swap_source(self.source, self.source_spec)
        self.set_source(source, spec)
        return source

    def _truth_is_stale(self, source) -> bool:
        """No calibration yet, or the previous synthetic rig's true one for other cameras (lenses,
        image size or baseline). A truth for the same cameras is kept, so that a misalignment set
        since (a knocked camera, simulated) still shows against it."""
        c = self.calibration
        if c is None:
            return True
        if self.calibration_origin != TRUE_CALIBRATION:
            return False  # solved, loaded or derived: the technician's, never replaced
        t = source.true_calibration()
        same = (
            c.image_size == t.image_size
            and c.left.model == t.left.model
            and all(
                np.allclose(a.K, b.K)
                and np.asarray(a.D).shape == np.asarray(b.D).shape
                and np.allclose(a.D, b.D)
                for a, b in ((c.left, t.left), (c.right, t.right))
            )
            # the baseline along x: a misalignment (vertical offset, roll) moves T off it only
            and abs(abs(float(np.ravel(c.T)[0])) - abs(float(np.ravel(t.T)[0]))) < 0.5
        )
        return not same

    def stop_source(self, timeout: float = 2.0) -> bool:
        """Stop reading (consumers stay registered and resume with the next source)."""
        ok = True
        for proc in self._consumers.values():
            ok &= proc.stop(timeout)
        if self.reader is not None:
            ok &= self.reader.stop(timeout)
            if self.sync:
                try:
                    self.reader.source.close()
                except Exception:
                    pass
        self.reader = None
        return ok

    def reconnect(self):
        if self.source is not None:
            self.set_source(self.source, self.source_spec)

    def step(self, n: int = 1) -> int:
        """Synchronous mode: read *n* frames, each delivered to every consumer and processed
        in this thread before the next is read. Returns the frames read."""
        if not self.sync:
            raise RuntimeError("step() is for a Rig made with sync=True")
        done = 0
        for _ in range(n):
            if self.reader is None or not self.reader.step():
                break
            done += 1
            for proc in list(self._consumers.values()):
                proc.run_once()
        self.poll()
        return done

    def latest(self) -> StereoFrame | None:
        return None if self.reader is None else self.reader.slot.peek()[1]

    def frame_since(self, seq: int):
        """(sequence, frame) of the newest frame if it is newer than *seq*, else (seq, None)."""
        if self.reader is None:
            return seq, None
        s, f = self.reader.slot.peek()
        return (s, f) if s != seq and f is not None else (seq, None)

    @property
    def error(self) -> str:
        return self.reader.state.error if self.reader is not None else ""

    def capture_fps(self) -> float:
        return self.reader.fps.rate() if self.reader is not None else 0.0

    def skew_ms(self) -> float:
        return 1e3 * self.reader.state.last_skew_s if self.reader is not None else 0.0

    def poll(self):
        """Check the source's health; emits sourceFailed once per new problem (an error, or no
        frame for longer than STALL_S or three frame periods) and sourceRecovered after a stall.
        The GUI calls it on a timer; a script may call it whenever it likes."""
        err = self.error
        if not err and self.reader is not None and not self.sync:
            fps = self.source.fps if self.source is not None else 0
            limit = max(self.STALL_S, 3.0 / fps) if fps else self.STALL_S * 3
            rendered = isinstance(self.source, SyntheticRig)
            if rendered:  # a render slowed by a busy machine (a board in view), no cable to check
                limit = max(limit, self.RENDER_STALL_S)
            stalled = self.reader.stalled_for()
            if stalled > limit:
                if self._reported_error.startswith("no frame from"):
                    err = self._reported_error  # one stall, one message (it came once per 0.1 s)
                else:
                    why = "is the camera still connected?"
                    if rendered:
                        why = "the computer is too busy to render it"
                    err = f"no frame from {self.source.name} for {stalled:.1f} s: {why}"
            elif self._reported_error.startswith("no frame from"):
                self._reported_error = ""
                self.events.sourceRecovered.emit()
        if err and err != self._reported_error:
            self._reported_error = err
            self.events.sourceFailed.emit(err)

    # -- the live loop ---------------------------------------------------------------------
    def _new_consumer(self, key: str, fn, workers: int = 1) -> Processor:
        inbox = self.reader.subscribe() if self.reader is not None else None
        proc = Processor(
            inbox, fn, name=f"stereorig-{key}", on_result=lambda: self.events.resultReady.emit(key),
            workers=workers, nice=self.nice, after=getattr(fn, "after_publish", None),
        )  # fmt: skip
        if inbox is not None and not self.sync:
            proc.start()
        return proc

    def start_consumer(self, key: str, fn, workers: int = 1) -> Processor:
        """Run fn(frame) on the newest frames (one consumer per key; replaces an earlier one).
        Frames arriving while every worker is busy are dropped, never queued. With workers > 1,
        *fn* runs on consecutive frames in parallel and must be thread-safe."""
        self.stop_consumer(key)
        proc = self._new_consumer(key, fn, workers)
        self._consumers[key] = proc
        return proc

    def stop_consumer(self, key: str):
        proc = self._consumers.pop(key, None)
        if proc is not None:
            proc.stop()
            if self.reader is not None and proc.inbox is not None:
                self.reader.unsubscribe(proc.inbox)

    def consumer(self, key: str) -> Processor | None:
        return self._consumers.get(key)

    def processing_fps(self, key: str | None = None) -> float:
        """Results per second of the consumer *key* (0 when it is not running), or of the
        fastest consumer. The Depth step's health check answers most frames at once (it
        measures every few seconds), so the Depth step's own rate needs its key."""
        if key is not None:
            p = self._consumers.get(key)
            return p.fps.rate() if p is not None else 0.0
        rates = [p.fps.rate() for p in self._consumers.values()]
        return max(rates) if rates else 0.0
