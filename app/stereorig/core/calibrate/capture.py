"""Timed checkerboard capture (the thesis' Appendix B: N pairs, T seconds apart), as a job
generator over any frame source. Each shot is kept only if the board is found in both views
and passes the quality checks; kept pairs are in the session folder before they are reported."""

from __future__ import annotations

import time
from dataclasses import dataclass

from stereorig.core.calibrate.boards import detect
from stereorig.core.calibrate.session import AddResult, Session
from stereorig.core.errors import SourceError


@dataclass(frozen=True)
class CaptureEvent:
    kind: str  # "countdown" | "kept" | "rejected"
    kept: int
    wanted: int
    seconds_to_shot: float
    result: AddResult | None = None
    shot: int = 0

    @property
    def fraction(self) -> float:
        return self.kept / max(1, self.wanted)


class CaptureSchedule:
    """The timing of a timed capture, shared by the command line and the Capture step: a shot
    every *interval_s* until *count* pairs are kept or *max_shots* shots were taken; pause and
    resume restart the interval. Times come from *clock* (monotonic seconds)."""

    def __init__(self, count: int, interval_s: float, max_shots: int | None = None, clock=time.monotonic):
        if count < 1:
            raise ValueError("count must be at least 1")
        self.count, self.interval_s, self.clock = int(count), float(interval_s), clock
        self.max_shots = max_shots or 4 * self.count
        self.kept = self.shots = 0
        self.running = self.paused = False
        self.next_shot = 0.0

    def start(self):
        self.kept = self.shots = 0
        self.running, self.paused = True, False
        self.next_shot = self.clock() + self.interval_s

    def pause(self):
        self.paused = self.running

    def resume(self):
        if self.running and self.paused:
            self.paused = False
            self.next_shot = self.clock() + self.interval_s

    def stop(self):
        self.running = self.paused = False

    @property
    def done(self) -> bool:
        return self.kept >= self.count or self.shots >= self.max_shots

    def seconds_to_shot(self) -> float:
        return max(0.0, self.next_shot - self.clock())

    def due(self) -> bool:
        """True when a shot should be taken now."""
        return self.running and not self.paused and not self.done and self.clock() >= self.next_shot

    def shot_taken(self, kept: bool):
        """Count a shot; the next is due an interval from now; stops when done."""
        self.shots += 1
        self.kept += bool(kept)
        self.next_shot = self.clock() + self.interval_s
        if self.done:
            self.running = False


def timed_capture(
    rig,
    session: Session,
    count: int = 50,
    interval_s: float = 2.0,
    max_shots: int | None = None,
    clock=time.monotonic,
    check_quality: bool = True,
    read_timeout_s: float = 5.0,
):
    """Job: read frames continuously and take a shot every *interval_s* until *count* pairs are
    kept (or *max_shots* shots were taken, default 4 x count). Frames come from the live loop of
    *rig* (a stereorig.core.rig.Rig with a source started), whose reader thread means a driver
    that blocks cannot hang the job: after *read_timeout_s* without a frame it raises
    SourceError. Yields CaptureEvents; returns the number of pairs kept."""
    plan = CaptureSchedule(count, interval_s, max_shots, clock)
    plan.start()
    last_tick = -1.0
    prev_corners = None
    if rig.reader is None:
        raise SourceError("no source is streaming: start one first")
    reader = rig.reader
    inbox = reader.subscribe()
    seq, waited = -1, 0.0
    try:
        while not plan.done:
            seq, frame = inbox.take(timeout=min(0.25, read_timeout_s), after_seq=seq)
            if frame is None:
                if reader.state.ended:
                    break
                if reader.state.error:
                    raise SourceError(reader.state.error)
                waited += min(0.25, read_timeout_s)
                if waited < read_timeout_s:
                    continue
                raise SourceError(
                    f"no frame from {rig.source.name} for {read_timeout_s:.0f} s: is the camera connected?"
                )
            waited = 0.0
            if not plan.due():
                now = clock()
                if now - last_tick >= 0.1:
                    last_tick = now
                    yield CaptureEvent("countdown", plan.kept, count, plan.seconds_to_shot(), shot=plan.shots)
                if check_quality and frame.pose is None:  # stills (a replay) do not move
                    # track the board between frames (fast mode) so that motion can be judged
                    d = detect(frame.left, session.board, fast=True)
                    # corners are compared by position in the list: a ChArUco view only when it
                    # is whole (two partial views of the same length may hold other corners)
                    whole = d.found and (
                        session.board.kind == "checkerboard" or len(d) == session.board.corner_count
                    )
                    prev_corners = d.corners if whole else None
                continue
            res = session.add_pair(
                frame.left, frame.right, check_quality=check_quality, prev_left_corners=prev_corners
            )
            prev_corners = None
            plan.shot_taken(res.accepted)
            yield CaptureEvent(
                "kept" if res.accepted else "rejected", plan.kept, count, interval_s, res, plan.shots
            )
    finally:
        reader.unsubscribe(inbox)
    return plan.kept
