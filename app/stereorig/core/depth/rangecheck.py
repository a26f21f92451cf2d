"""Range check (the thesis' Table 4.1): measured against true distance for a target at known
distances. ``synthetic_range_check`` runs the experiment on the synthetic rig by itself."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereorig.core.depth.matching import MatcherParams
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.reconstruction import measure_region, roi_to_rectified
from stereorig.core.jobs import Progress


@dataclass(frozen=True)
class RangeRow:
    real_m: float
    measured_m: float
    valid_fraction: float
    uncertainty_m: float
    frames: int

    @property
    def abs_error_m(self) -> float:
        return self.measured_m - self.real_m

    @property
    def rel_error(self) -> float:
        return self.abs_error_m / self.real_m

    def as_dict(self) -> dict:
        return {
            "real_m": self.real_m,
            "measured_m": self.measured_m,
            "abs_error_m": self.abs_error_m,
            "rel_error_pct": 100 * self.rel_error,
            "valid_fraction": self.valid_fraction,
            "uncertainty_m": self.uncertainty_m,
            "frames": self.frames,
        }


class RangeRecording:
    """Record one range-check row: the box's depth averaged over the next *frames* frames
    grabbed after *since* (time.monotonic()) and measured on the box as it is now. Moving the
    box restarts the count; 2 x frames (at least 10) frames without a valid disparity fail."""

    def __init__(self, real_m: float, frames: int, since: float, roi):
        self.real_m, self.want, self.since = float(real_m), max(1, int(frames)), float(since)
        self.roi = tuple(roi)
        self.collected: list = []
        self.misses = 0
        self.failed = ""

    def box_moved(self, roi):
        """The row is for where the box is now: start counting again."""
        self.roi = tuple(roi)
        self.collected, self.misses = [], 0

    @property
    def done(self) -> bool:
        return len(self.collected) >= self.want

    def offer(self, measurement, t_grab: float, roi) -> bool:
        """A frame's measurement of the box *roi*; True if it was counted."""
        if self.done or self.failed or t_grab < self.since or tuple(roi or ()) != self.roi:
            return False
        if measurement is None:
            self.misses += 1
            if self.misses >= max(10, 2 * self.want):
                self.failed = (
                    f"nothing recorded: no valid disparity in the box in {self.misses} frames; "
                    "put the box on the target (textured, within the matcher's range)"
                )
            return False
        self.collected.append(measurement)
        return True

    def row(self) -> RangeRow:
        """The averaged row: mean depth and valid share, and the σ of the mean."""
        ms, n = self.collected, len(self.collected)
        if not n:
            raise ValueError("no frames recorded")
        return RangeRow(
            self.real_m,
            float(np.mean([m.depth_m for m in ms])),
            float(np.mean([m.valid_fraction for m in ms])),
            mean_uncertainty(ms),
            n,
        )


def mean_uncertainty(measurements) -> float:
    """σ of the mean of several frames' measurements of one box: the noise part shrinks as
    1/√n, the floor (resampling grid, calibration) is the same in every frame and does not."""
    n = len(measurements)
    floor = float(np.mean([m.uncertainty_floor_m for m in measurements]))
    noise2 = np.mean([max(0.0, m.uncertainty_m**2 - m.uncertainty_floor_m**2) for m in measurements])
    return float(np.sqrt(noise2 / n + floor**2))


CSV_HEADER = "real_m,measured_m,abs_error_m,rel_error_pct,valid_fraction,uncertainty_m,frames\n"


def rows_to_csv(rows: list[RangeRow]) -> str:
    return CSV_HEADER + "".join(
        f"{r.real_m},{r.measured_m:.6f},{r.abs_error_m:.6f},{100 * r.rel_error:.4f},"
        f"{r.valid_fraction:.4f},{r.uncertainty_m:.6f},{r.frames}\n"
        for r in rows
    )


def summarise(rows: list[RangeRow]) -> dict:
    if not rows:
        return {"rows": 0}
    rel = np.abs([r.rel_error for r in rows]) * 100
    return {"rows": len(rows), "max_rel_error_pct": float(rel.max()), "mean_rel_error_pct": float(rel.mean())}


def measure_target(pipe: DepthPipeline, frames, roi_raw) -> RangeRow | None:
    """Average the refined region depth over several frames (each a StereoFrame)."""
    ms = []
    for f in frames:
        r = pipe.process(f.left, f.right)
        roi = roi_to_rectified(pipe.calib, pipe.geometry, roi_raw)
        m = measure_region(pipe.geometry, r.disparity, roi, r.rect_left, r.rect_right, views=r.views)
        if m is not None:
            ms.append(m)
    if not ms:
        return None
    return RangeRow(
        float("nan"),
        float(np.mean([m.depth_m for m in ms])),
        float(np.mean([m.valid_fraction for m in ms])),
        mean_uncertainty(ms),
        len(ms),
    )


def synthetic_range_check(
    rig, calib=None, params: MatcherParams | None = None, distances_m=None, frames_per_step: int = 3
):
    """Job: move the rig's target through *distances_m* (default 1.0-4.0 m in 0.2 m steps, as
    in the thesis), measure each with *calib* (default: the rig's true calibration). Returns a
    list of RangeRow; 'real' is the target's true depth (z in the left camera frame)."""
    from dataclasses import replace

    if distances_m is None:
        distances_m = np.round(np.arange(1.0, 4.0001, 0.2), 3)
    calib = calib or rig.true_calibration()
    pipe = DepthPipeline(calib, params, PipelineOptions(make_cloud=False))
    rig.open()
    rows = []
    try:
        for k, z in enumerate(distances_m):
            yield Progress("range", k / len(distances_m), f"target at {z:.2f} m", value=float(z))
            rig.set_target(z * 1000.0)
            roi = rig.target_roi()
            row = measure_target(pipe, [rig.read() for _ in range(frames_per_step)], roi)
            if row is not None:
                rows.append(replace(row, real_m=float(z)))
    finally:
        rig.set_target(None)
    yield Progress("range", 1.0, "done")
    return rows
