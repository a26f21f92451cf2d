"""The Align gauges in the live loop: :class:`AlignAnalysis` reads each frame (off the GUI
thread) with the board in view when one is given, and over a replay of stills gives the median
over every pair seen, each counted once."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from stereorig.core.calibrate.alignment.gauges import analyse, edge_view, judge
from stereorig.core.calibrate.alignment.matches import BOARD, FEATURES
from stereorig.core.calibrate.boards import BoardSpec, parse_board_spec
from stereorig.core.calibrate.health import HealthMonitor


@dataclass(frozen=True)
class AlignResult:
    """The gauges' reading of one frame: the report and the share of low-texture area. For a
    replay of stills, the report's offset, roll and scale are the median over the ``stills``
    pairs measured of the ``seen`` distinct pairs shown so far (each counted once), not the
    one pair's; ``on_board`` of the measured ones were read from the board's corners."""

    index: int
    report: object  # AlignmentReport
    poor: tuple[float, float]
    stills: int = 0
    health: object = None  # the latest HealthReport, or the sentence why there is none
    seen: int = 0
    on_board: int = 0


class AlignAnalysis:
    """Consumer for the live loop: the alignment gauges of a frame. With a calibration of the
    same image size, the lenses' own vertical offset (cy right - cy left) is left out of the
    gauge (an ideal mount then reads 0 px, not the +4 px of the synthetic rig's lenses). With a
    board (``set_board``) in view in both images, its corners are what the gauges measure."""

    HEALTH_PERIOD_S = 1.0  # the health check (~80 ms at 640x480) runs at most this often
    # a live source with no board in view looks for it at most this often: on a textured scene the
    # search costs as much as the feature matching (synthetic rig, 640x480, a loaded machine:
    # 200-570 ms against ORB's 275-390 ms; OpenCV's fast check does not return early there), and
    # looking on every frame halved the gauges' rate
    BOARD_RETRY_S = 0.5

    def __init__(self, clock=time.monotonic, health: bool = True, board: BoardSpec | str | None = None):
        """*health*: carry the health check in the results (False: a separate HealthMonitor
        consumer runs it, so that a check never delays the gauges)."""
        self._with_health = health
        self._lens_dy = 0.0
        self._size = None
        self._lock = threading.Lock()
        self._stills: dict = {}  # pose -> (report, poor) of a replay of stills
        self._board: BoardSpec | None = None
        self._health = HealthMonitor(self.HEALTH_PERIOD_S, clock)
        self._clock = clock
        self._next_board_look = 0.0  # live: when to look for the board again (none in view)
        self.set_board(board)

    @property
    def board(self) -> BoardSpec | None:
        return self._board

    def set_board(self, board: BoardSpec | str | None):
        """The board that may be in view (a BoardSpec, its spec text, or None: features only).
        Raises BoardError for a spec that cannot be read."""
        spec = parse_board_spec(board) if isinstance(board, str) and board else board or None
        with self._lock:
            if spec != self._board:
                self._board = spec
                self._stills.clear()  # the pairs are read differently now
                self._next_board_look = 0.0

    def set_calibration(self, calib):
        with self._lock:
            if calib is None:
                self._lens_dy, self._size = 0.0, None
            else:
                self._lens_dy, self._size = float(calib.right.cy - calib.left.cy), tuple(calib.image_size)
            self._stills.clear()
        self._health.set_calibration(calib)

    def _check_health(self, frame):
        """The rig health check on this frame, at most every HEALTH_PERIOD_S."""
        if not self._with_health:
            return None
        self._health.period_s = self.HEALTH_PERIOD_S
        return self._health(frame)

    def reset(self):
        """Forget the stills seen (another source)."""
        with self._lock:
            self._stills.clear()

    def __call__(self, frame) -> AlignResult:
        size = (frame.left.shape[1], frame.left.shape[0])
        pose = getattr(frame, "pose", None)
        with self._lock:
            lens = self._lens_dy if self._size == size else 0.0
            other = self._size if self._size is not None and self._size != size else None
            seen = self._stills.get(pose) if pose is not None else None
            board = self._board
        look = board if pose is not None or self._clock() >= self._next_board_look else None
        if seen is None:
            seen = (
                analyse(frame.left, frame.right, lens_offset_px=lens, board=look),
                (edge_view(frame.left)[2], edge_view(frame.right)[2]),
            )
            if pose is None and look is not None and seen[0].basis != BOARD:
                self._next_board_look = self._clock() + self.BOARD_RETRY_S
        r, poor = seen
        extra = ()
        if other is not None:  # it read "lower the right camera 4.0 px" as if the lenses' part were known
            extra = (
                f"The calibration is for {other[0]}x{other[1]} images, these cameras deliver "
                f"{size[0]}x{size[1]}: the offset includes the lenses' own part, and the calibration "
                "does not fit these cameras.",
            )
            r = replace(r, notes=r.notes + extra)
        if pose is None:
            return AlignResult(frame.index, r, poor, 0, self._check_health(frame))
        with self._lock:
            if self._board is board:  # not read with a board since replaced
                self._stills[pose] = seen
            readings = [rep for rep, _ in self._stills.values()]
        n_seen = len(readings)
        valid = [rep for rep in readings if rep.valid]
        if not valid:
            return AlignResult(frame.index, r, poor, 0, self._check_health(frame), n_seen)
        return self._median(frame, r, poor, valid, n_seen, lens, extra)

    def _median(self, frame, r, poor, valid, n_seen, lens, extra) -> AlignResult:
        """The median over the pairs measured (the cameras read as swapped when most of them do)."""
        med = {
            k: float(np.median([getattr(v, k) for v in valid]))
            for k in ("vertical_offset_px", "roll_deg", "scale", "disparity_px")
        }
        swapped = sum(v.swapped for v in valid) > len(valid) / 2
        on_board = sum(v.basis == BOARD for v in valid)
        combined = judge(
            int(np.median([v.matches for v in valid])),
            med["vertical_offset_px"],
            med["roll_deg"],
            med["scale"],
            r.sharpness_left,
            r.sharpness_right,
            r.brightness_left,
            r.brightness_right,
            lens_offset_px=lens,
            basis=BOARD if on_board * 2 > len(valid) else FEATURES,
            swapped=swapped,
            disparity_px=med["disparity_px"],
        )
        combined = replace(combined, notes=combined.notes + extra)
        return AlignResult(
            frame.index, combined, poor, len(valid), self._check_health(frame), n_seen, on_board
        )
