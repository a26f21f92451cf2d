"""Live streaming without Qt: a one-slot buffer (latest wins, stale items dropped), a reader
thread that keeps the latest pair from a source (and hands every pair to taps such as a
recorder), and processor threads that work on the latest pair and drop what they cannot keep up
with. The GUI is told when a result is ready."""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from stereorig.core.acquire.frames import EndOfStream, FrameSource
from stereorig.core.errors import StereorigError


class LatestSlot:
    """Holds one item; put() replaces it (counting the one dropped), get() takes the newest."""

    def __init__(self):
        self._lock = threading.Condition()
        self._item = None
        self._seq = 0
        self.dropped = 0

    def put(self, item):
        with self._lock:
            if self._item is not None:
                self.dropped += 1
            self._item = item
            self._seq += 1
            self._lock.notify_all()

    def peek(self):
        """(sequence number, item) without taking it."""
        with self._lock:
            return self._seq, self._item

    def take(self, timeout: float | None = None, after_seq: int = -1):
        """Wait for an item newer than *after_seq*; return (seq, item) or (seq, None)."""
        with self._lock:
            if not self._lock.wait_for(lambda: self._item is not None and self._seq > after_seq, timeout):
                return self._seq, None
            item, self._item = self._item, None
            return self._seq, item

    def clear(self):
        with self._lock:
            self._item = None


class RateMeter:
    """Events per second over the last *window* seconds (or since ``reset``, if that is less).
    Counting over the time that passed, not between the first and last event, keeps two events
    that come close together (two workers finishing one after the other at start) from reading
    as 160 fps, and lets the rate fall to 0 when the events stop."""

    def __init__(self, window: float = 2.0, now: float | None = None):
        self.window = window
        self._t: deque = deque()
        self._lock = threading.Lock()
        self.reset(now)

    def reset(self, now: float | None = None):
        with self._lock:
            self._t.clear()
            self._t0 = time.monotonic() if now is None else now

    def tick(self, now: float | None = None):
        now = time.monotonic() if now is None else now
        with self._lock:
            self._t.append(now)
            self._prune(now)

    def _prune(self, now: float):
        while self._t and now - self._t[0] > self.window:
            self._t.popleft()

    def rate(self, now: float | None = None) -> float:
        now = time.monotonic() if now is None else now
        with self._lock:
            self._prune(now)
            span = min(self.window, now - self._t0)
            return len(self._t) / span if span > 0 and self._t else 0.0


class ShownStats:
    """What the technician needs to judge "keeps up": of the source frames in the last *window*
    seconds, the share never shown (matched too late or dropped) and the grab-to-screen latency;
    and how often the box's read-out was new (frames carry the latest measurement: under load
    it is refreshed less often than the picture)."""

    def __init__(self, window: float = 2.0):
        self.window = window
        self._log: deque = deque()  # (t_shown, source index, latency s, index measured on)

    def reset(self):
        """Forget the log (after a pause, so that the pause is not counted as skipping)."""
        self._log.clear()

    def shown(self, index: int, t_capture: float, now: float | None = None, measured: int | None = None):
        """A frame shown; *measured*: the frame its measurement was made on."""
        now = time.monotonic() if now is None else now
        self._log.append((now, int(index), max(0.0, now - t_capture), measured))
        while self._log and now - self._log[0][0] > self.window:
            self._log.popleft()

    def summary(self) -> dict:
        """frames (shown in the window), skipped_pct, latency_ms_median, latency_ms_p95,
        measured_per_s (new measurements shown a second) (None with fewer than 2 frames)."""
        if len(self._log) < 2:
            return {
                "frames": len(self._log),
                "skipped_pct": None,
                "latency_ms_median": None,
                "latency_ms_p95": None,
                "measured_per_s": None,
            }
        idx = [e[1] for e in self._log]
        shown = len(set(idx))
        lat = sorted(1e3 * e[2] for e in self._log)
        span = self._log[-1][0] - self._log[0][0]
        measured = [e[3] for e in self._log if e[3] is not None]
        new = sum(1 for a, b in zip(measured, measured[1:]) if b != a)
        return {
            "measured_per_s": new / span if measured and span > 0 else None,
            "frames": shown,
            "skipped_pct": 100.0 * (1.0 - shown / (max(idx) - min(idx) + 1)),
            "latency_ms_median": lat[len(lat) // 2],
            "latency_ms_p95": lat[min(len(lat) - 1, int(round(0.95 * (len(lat) - 1))))],
        }


@dataclass
class ReaderState:
    running: bool = False
    error: str = ""
    frames: int = 0
    last_skew_s: float = 0.0
    last_frame_t: float = 0.0  # monotonic time of the last frame (or of the start)
    ended: bool = False  # a replay reached its end


class SourceReader:
    """A thread that reads frames from *source* into ``slot`` as fast as the source delivers.
    A SourceError stops it with ``state.error`` set; ``restart()`` reconnects."""

    def __init__(self, source: FrameSource, slot: LatestSlot | None = None, name: str = "stereorig-capture"):
        self.source = source
        self.slot = slot or LatestSlot()
        self.state = ReaderState()
        self.fps = RateMeter()  # new frames per second (a still shown again is not new)
        self._last_pose = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._name = name
        self._subscribers: list[LatestSlot] = []
        self._taps: list[Callable] = []
        self._sub_lock = threading.Lock()

    def subscribe(self) -> LatestSlot:
        """A one-slot inbox of its own for a processor (each consumer drops independently)."""
        s = LatestSlot()
        with self._sub_lock:
            self._subscribers.append(s)
        return s

    def unsubscribe(self, slot: LatestSlot):
        with self._sub_lock:
            if slot in self._subscribers:
                self._subscribers.remove(slot)

    def add_tap(self, fn: Callable):
        """Call fn(frame) for every frame, in order, in the reader thread (fn must not block:
        a recorder that queues the frame or drops it)."""
        with self._sub_lock:
            self._taps.append(fn)

    def remove_tap(self, fn: Callable):
        with self._sub_lock:
            if fn in self._taps:
                self._taps.remove(fn)

    def start(self):
        if self._thread and self._thread.is_alive():
            return self
        self._stop.clear()
        self.fps.reset()
        self._last_pose = None
        self.state = ReaderState(running=True, last_frame_t=time.monotonic())
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()
        return self

    def _deliver(self, frame):
        """Hand one frame to the slot, the taps and every subscriber's inbox."""
        self.state.frames += 1
        self.state.last_skew_s = frame.skew_s
        self.state.last_frame_t = time.monotonic()
        # a replay of stills hands the pair shown again and again (to keep the views fresh): the
        # rate is of new pairs ("10.0 fps measured" for stills at 2 a second; 29.5 while paused)
        if frame.pose is None or frame.pose != self._last_pose:
            self.fps.tick()
        self._last_pose = frame.pose
        self.slot.put(frame)
        with self._sub_lock:
            subs, taps = list(self._subscribers), list(self._taps)
        for tap in taps:
            tap(frame)
        for sub in subs:
            sub.put(frame)

    def _fail(self, e: BaseException):
        if isinstance(e, EndOfStream):
            self.state.error = str(e)
            self.state.ended = True
        elif isinstance(e, StereorigError):
            self.state.error = str(e)
        else:  # a driver can fail in unexpected ways: report, never kill the app
            self.state.error = f"the source failed: {e}"

    def _run(self):
        try:
            if not self.source.is_open:
                self.source.open()
            while not self._stop.is_set():
                self._deliver(self.source.read())
                if not self.source.fps:
                    time.sleep(1.0 / 30)  # a source that sets no pace (a replay): about 30 fps
        except Exception as e:
            self._fail(e)
        finally:
            self.state.running = False
            try:
                self.source.close()
            except Exception:
                pass

    def step(self) -> bool:
        """Synchronous mode (no thread): read one frame now and deliver it. False (with
        ``state.error`` set) when the source failed or ended."""
        if self.state.error:
            return False
        try:
            if not self.source.is_open:
                self.source.open()
                self.state = ReaderState(running=True, last_frame_t=time.monotonic())
            self._deliver(self.source.read())
            return True
        except Exception as e:
            self._fail(e)
            self.state.running = False
            return False

    def stop(self, timeout: float = 2.0) -> bool:
        """Stop reading and release the source; True if the thread ended within *timeout*."""
        self._stop.set()
        t = self._thread
        if t is not None:
            t.join(min(0.5, timeout))
            if t.is_alive():  # blocked inside read(): releasing the device makes it return
                try:
                    self.source.close()
                except Exception:
                    pass
                t.join(max(0.0, timeout - 0.5))
            return not t.is_alive()
        return True

    def stalled_for(self) -> float:
        """Seconds since the last frame while the reader is running (0 when stopped)."""
        if not self.alive or not self.state.running:
            return 0.0
        return time.monotonic() - self.state.last_frame_t

    def restart(self):
        self.stop()
        return self.start()

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()


def default_workers() -> int:
    """Frame-parallel workers for the live depth loop: one per core, at least 2, at most 4."""
    return max(2, min(4, os.cpu_count() or 2))


def lower_thread_priority(nice: int) -> bool:
    """Raise the calling thread's nice value by *nice* (Linux: per thread, no privilege needed to
    lower a priority). Elsewhere nothing happens and False is returned."""
    if nice <= 0 or not hasattr(os, "setpriority") or not sys.platform.startswith("linux"):
        return False
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)
        return True
    except OSError:
        return False


class Processor:
    """Threads applying *fn* to the newest item of *inbox*; results go to ``outbox``. Items
    arriving while every worker is busy replace each other (never queued). With workers > 1,
    consecutive frames are processed in parallel and a result older than one already published
    is dropped, so the outbox only moves forward. *after*, if given, is called with each
    result in its worker once the result is out (or dropped as stale), outside the publishing
    lock: work the result's consumers do not wait for (the Depth step's periodic measurement
    and range probe, for the frames that follow). It is called ``after(out, behind)``:
    *behind* is True when a frame is waiting and no other worker is waiting for one (each was
    busy when it came), so that work that can wait gives way to it."""

    def __init__(
        self,
        inbox: LatestSlot,
        fn: Callable,
        name: str = "stereorig-process",
        on_result: Callable[[], None] | None = None,
        workers: int = 1,
        nice: int = 0,
        after: Callable | None = None,
    ):
        self.inbox = inbox
        self.after = after
        self.nice = nice  # > 0: the workers yield the CPU to the GUI and the display (Linux)
        self.fn = fn  # with workers > 1 it is called from several threads at once
        self.on_result = on_result  # called (in a worker thread) after each new result
        self.workers = max(1, int(workers))
        self.outbox = LatestSlot()
        self.fps = RateMeter()
        self.error = ""
        self.busy_ms = 0.0
        self.stale = 0  # results dropped because a newer frame's result was already out
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._name = name
        self._pub_lock = threading.Lock()
        self._published = -1
        self._idle = 0  # workers waiting in take()
        self._idle_lock = threading.Lock()

    def start(self):
        if any(t.is_alive() for t in self._threads):
            return self
        self._stop.clear()
        self.fps.reset()
        self._threads = [
            threading.Thread(
                target=self._run, name=self._name if i == 0 else f"{self._name}-{i + 1}", daemon=True
            )
            for i in range(self.workers)
        ]
        for t in self._threads:
            t.start()
        return self

    def _run(self):
        lower_thread_priority(self.nice)
        # take() empties the inbox, so each frame goes to one worker; a frame that arrives while
        # every worker is busy replaces the waiting one (dropped, never queued)
        while not self._stop.is_set():
            with self._idle_lock:
                self._idle += 1
            try:
                seq, item = self.inbox.take(timeout=0.1)
            finally:
                with self._idle_lock:
                    self._idle -= 1
            if item is not None:
                self._handle(seq, item)

    def _handle(self, seq: int, item) -> bool:
        t = time.perf_counter()
        try:
            out = self.fn(item)
            self.error = ""
        except StereorigError as e:
            self.error = str(e)
            return False
        except Exception as e:  # keep the live view alive; the GUI shows the message
            self.error = f"processing failed: {e}"
            return False
        with self._pub_lock:
            fresh = seq > self._published  # else a later frame finished first (workers > 1)
            if fresh:
                self._published = seq
                self.busy_ms = (time.perf_counter() - t) * 1e3
                self.fps.tick()
                self.outbox.put(out)
            else:
                self.stale += 1
        if fresh and self.on_result is not None:
            self.on_result()
        if self.after is not None:
            try:
                self.after(out, self._behind())
            except StereorigError as e:
                self.error = str(e)
            except Exception as e:
                self.error = f"processing failed: {e}"
        return fresh

    def _behind(self) -> bool:
        """A frame waits and no worker is waiting for one (an idle one takes it at once)."""
        with self._idle_lock:
            idle = self._idle
        return idle == 0 and self.inbox.peek()[1] is not None

    def run_once(self) -> bool:
        """Synchronous mode: process the item waiting in the inbox, if any, in this thread.
        True if a result was published."""
        seq, item = self.inbox.take(timeout=0)
        return item is not None and self._handle(seq, item)

    def stop(self, timeout: float = 2.0) -> bool:
        self._stop.set()
        end = time.monotonic() + timeout
        for t in self._threads:
            t.join(max(0.0, end - time.monotonic()))
        return not any(t.is_alive() for t in self._threads)
