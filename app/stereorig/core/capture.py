"""Timed checkerboard capture (the thesis' Appendix B: N pairs, T seconds apart), as a job
generator over any frame source. Each shot is kept only if the board is found in both views
and passes the quality checks; kept pairs are in the session folder before they are reported."""

from __future__ import annotations

import time
from dataclasses import dataclass

from stereorig.core.boards import detect
from stereorig.core.errors import SourceError
from stereorig.core.live import SourceReader
from stereorig.core.session import AddResult, Session
from stereorig.core.sources import FrameSource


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


def timed_capture(
    source: FrameSource,
    session: Session,
    count: int = 50,
    interval_s: float = 2.0,
    max_shots: int | None = None,
    clock=time.monotonic,
    check_quality: bool = True,
    read_timeout_s: float = 5.0,
):
    """Job: read frames continuously and take a shot every *interval_s* until *count* pairs are
    kept (or *max_shots* shots were taken, default 4 x count). Frames come from one reader thread
    (as in the GUI), so a driver that blocks cannot hang the job: after *read_timeout_s* without a
    frame it raises SourceError. Yields CaptureEvents; returns the number of pairs kept."""
    if count < 1:
        raise ValueError("count must be at least 1")
    max_shots = max_shots or 4 * count
    kept = shots = 0
    next_shot = clock() + interval_s
    last_tick = -1.0
    prev_corners = None
    reader = SourceReader(source)
    inbox = reader.subscribe()
    reader.start()
    seq = -1
    try:
        while kept < count and shots < max_shots:
            seq, frame = inbox.take(timeout=read_timeout_s, after_seq=seq)
            if frame is None:
                if reader.state.ended:
                    break
                if reader.state.error:
                    raise SourceError(reader.state.error)
                raise SourceError(
                    f"no frame from {source.name} for {read_timeout_s:.0f} s: is the camera connected?"
                )
            now = clock()
            if now < next_shot:
                if now - last_tick >= 0.1:
                    last_tick = now
                    yield CaptureEvent("countdown", kept, count, next_shot - now, shot=shots)
                if check_quality:
                    # track the board between frames (fast mode) so that motion can be judged
                    d = detect(frame.left, session.board, fast=True)
                    prev_corners = d.corners if d.found else None
                continue
            shots += 1
            res = session.add_pair(
                frame.left, frame.right, check_quality=check_quality, prev_left_corners=prev_corners
            )
            prev_corners = None
            if res.accepted:
                kept += 1
            next_shot = clock() + interval_s
            yield CaptureEvent("kept" if res.accepted else "rejected", kept, count, interval_s, res, shots)
    finally:
        reader.stop()
    return kept
