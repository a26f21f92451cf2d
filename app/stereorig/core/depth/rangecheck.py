"""Range check (the thesis' Table 4.1): measured against true distance for a target at known
distances. ``synthetic_range_check`` runs the experiment on the synthetic rig by itself."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core.colour import to_gray
from stereorig.core.depth.matching import MatcherParams
from stereorig.core.depth.measure import calibration_depth_sigma, measure_region, roi_to_rectified
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.quality import wall_metrics_or_none, z_accuracy_pct
from stereorig.core.jobs import Progress


@dataclass(frozen=True)
class RangeRow:
    real_m: float
    measured_m: float
    valid_fraction: float
    uncertainty_m: float
    frames: int
    bound_m: float | None = None  # the noise-limited (Cramér–Rao) σ, where it is known
    # the Depth Quality Tool's metrics of the box, averaged over the frames (None: not measured)
    fill_rate_pct: float | None = None
    plane_fit_rms_mm: float | None = None
    subpixel_rms_px: float | None = None
    wall_median_depth_m: float | None = None

    @property
    def z_accuracy_pct(self) -> float | None:
        """Median signed depth error of the box's pixels, % of the real distance."""
        if self.wall_median_depth_m is None:
            return None
        return z_accuracy_pct(self.wall_median_depth_m, self.real_m)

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
            **({} if self.bound_m is None else {"bound_m": self.bound_m}),
            **(
                {}
                if self.fill_rate_pct is None
                else {
                    "fill_rate_pct": self.fill_rate_pct,
                    "z_accuracy_pct": self.z_accuracy_pct,
                    "plane_fit_rms_mm": self.plane_fit_rms_mm,
                    "subpixel_rms_px": self.subpixel_rms_px,
                }
            ),
        }


class RangeRecording:
    """Record one range-check row: the box's depth averaged over the next *frames* frames
    grabbed after *since* (time.monotonic()) and measured on the box as it is now. Moving the
    box restarts the count; 2 x frames (at least 10) frames without a valid disparity fail."""

    def __init__(self, real_m: float, frames: int, since: float, roi):
        self.real_m, self.want, self.since = float(real_m), max(1, int(frames)), float(since)
        self.roi = tuple(roi)
        self.collected: list = []
        self.walls: list = []
        self.misses = 0
        self.failed = ""

    def box_moved(self, roi):
        """The row is for where the box is now: start counting again."""
        self.roi = tuple(roi)
        self.collected, self.walls, self.misses = [], [], 0

    @property
    def done(self) -> bool:
        return len(self.collected) >= self.want

    def offer(self, measurement, t_grab: float, roi, problem: str = "", wall=None) -> bool:
        """A frame's measurement of the box *roi* (None, with the *problem* that stopped it)
        and its flat-wall metrics; True if it was counted."""
        if self.done or self.failed or t_grab < self.since or tuple(roi or ()) != self.roi:
            return False
        if measurement is None:
            self.misses += 1
            if self.misses >= max(10, 2 * self.want):
                why = problem or "no valid disparity in the box; put the box on the target"
                self.failed = f"nothing recorded in {self.misses} frames: {why}"
            return False
        self.collected.append(measurement)
        if wall is not None:
            self.walls.append(wall)
        return True

    def row(self) -> RangeRow:
        """The averaged row: mean depth and valid share, and the σ of the mean."""
        ms, n = self.collected, len(self.collected)
        if not n:
            raise ValueError("no frames recorded")
        return averaged_row(self.real_m, ms, self.walls)


def averaged_row(real_m: float, measurements, walls=()) -> RangeRow:
    """One row from several frames' box measurements (and their flat-wall metrics): the mean
    depth and valid share, and the σ of the mean."""
    ms = list(measurements)
    return RangeRow(
        float(real_m),
        float(np.mean([m.depth_m for m in ms])),
        float(np.mean([m.valid_fraction for m in ms])),
        mean_uncertainty(ms),
        len(ms),
        **wall_fields(walls),
    )


def wall_fields(walls) -> dict:
    """RangeRow's flat-wall fields: the mean of several frames' FlatWallMetrics."""
    if not walls:
        return {}
    return {
        "fill_rate_pct": float(np.mean([w.fill_rate_pct for w in walls])),
        "plane_fit_rms_mm": float(np.mean([w.plane_fit_rms_mm for w in walls])),
        "subpixel_rms_px": float(np.mean([w.subpixel_rms_px for w in walls])),
        "wall_median_depth_m": float(np.mean([w.median_depth_m for w in walls])),
    }


def mean_uncertainty(measurements) -> float:
    """σ of the mean of several frames' measurements of one box: the noise part shrinks as
    1/√n, the floor (resampling grid, calibration) is the same in every frame and does not."""
    n = len(measurements)
    floor = float(np.mean([m.uncertainty_floor_m for m in measurements]))
    noise2 = np.mean([max(0.0, m.uncertainty_m**2 - m.uncertainty_floor_m**2) for m in measurements])
    return float(np.sqrt(noise2 / n + floor**2))


CSV_HEADER = (
    "real_m,measured_m,abs_error_m,rel_error_pct,valid_fraction,uncertainty_m,frames,"
    "fill_rate_pct,z_accuracy_pct,plane_fit_rms_mm,subpixel_rms_px\n"
)


def _opt(v, fmt: str) -> str:
    return "" if v is None else format(v, fmt)


def rows_to_csv(rows: list[RangeRow]) -> str:
    """The table as CSV; the flat-wall columns are empty where a row has none."""
    return CSV_HEADER + "".join(
        f"{r.real_m},{r.measured_m:.6f},{r.abs_error_m:.6f},{100 * r.rel_error:.4f},"
        f"{r.valid_fraction:.4f},{r.uncertainty_m:.6f},{r.frames},"
        f"{_opt(r.fill_rate_pct, '.2f')},{_opt(r.z_accuracy_pct, '.4f')},"
        f"{_opt(r.plane_fit_rms_mm, '.3f')},{_opt(r.subpixel_rms_px, '.4f')}\n"
        for r in rows
    )


def rows_from_csv(text: str) -> list[RangeRow]:
    """Rows from a range-check CSV (rows_to_csv's columns; only real_m, measured_m and
    uncertainty_m are needed). FormatError with the line when a row cannot be read."""
    import csv
    import io

    from stereorig.core.errors import FormatError

    reader = csv.DictReader(io.StringIO(text))
    need = {"real_m", "measured_m"}
    if not reader.fieldnames or not need <= set(reader.fieldnames):
        raise FormatError(
            "the range-check CSV needs the columns real_m and measured_m (as Range check writes)"
        )
    rows = []
    for n, rec in enumerate(reader, start=2):
        try:
            real, meas = float(rec["real_m"]), float(rec["measured_m"])
            sig = float(rec.get("uncertainty_m") or 0.0)
            valid = float(rec.get("valid_fraction") or 1.0)
            frames = int(float(rec.get("frames") or 1))
        except (TypeError, ValueError):
            raise FormatError(f"line {n} of the range-check CSV is not a row of numbers") from None
        if not (np.isfinite(real) and np.isfinite(meas) and real > 0 and meas > 0):
            raise FormatError(f"line {n} of the range-check CSV has a distance that is not positive")
        rows.append(RangeRow(real, meas, valid, sig, frames))
    return rows


def summarise(rows: list[RangeRow]) -> dict:
    """Max, mean and median relative error; how many errors lie within 2 and 3 of their σ; and,
    where the rows carry the noise bound, the RMS over rows of error / bound."""
    if not rows:
        return {"rows": 0}
    rel = np.abs([r.rel_error for r in rows]) * 100
    err = np.abs([r.abs_error_m for r in rows])
    sig = np.array([r.uncertainty_m for r in rows])
    out = {
        "rows": len(rows),
        "max_rel_error_pct": float(rel.max()),
        "mean_rel_error_pct": float(rel.mean()),
        "median_rel_error_pct": float(np.median(rel)),
        "within_2_sigma_pct": float(100 * np.mean(err <= 2 * sig)),
        "within_3_sigma_pct": float(100 * np.mean(err <= 3 * sig)),
    }
    bounds = [r.bound_m for r in rows]
    if all(b is not None and b > 0 for b in bounds):
        out["error_over_bound_rms"] = float(np.sqrt(np.mean((err / np.array(bounds)) ** 2)))
    return out


def small_box_px(z_m: float) -> int:
    """A box of 36 px at 1 m down to 12 px at 4 m: the boxes of the issue's range figures
    (a hand-drawn box on a target well inside its edges)."""
    return int(round(36 - 8 * (float(z_m) - 1.0)))


def disparity_bound_px(clean_left_rect: np.ndarray, roi_rect, noise_sigma: float) -> float:
    """The Cramér–Rao bound on a box's disparity: no estimator of the shift between two images
    of one texture, each with white noise of *noise_sigma*, beats σ_d = σ·√2 / √(Σ g_x²),
    g_x the horizontal gradient of the noise-free rectified left view over the box."""
    x, y, w, h = (int(v) for v in roi_rect)
    g = clean_left_rect.astype(np.float32)
    gx = (g[y : y + h, x + 1 : x + w + 1] - g[y : y + h, x - 1 : x + w - 1]) * 0.5
    s = float(np.sum(gx.astype(np.float64) ** 2))
    return float(noise_sigma * np.sqrt(2.0) / np.sqrt(s)) if s > 0 else float("inf")


def measure_target(pipe: DepthPipeline, frames, roi_raw, calib_sigma=(0.0, 0.0)) -> RangeRow | None:
    """Average the refined region depth over several frames (each a StereoFrame)."""
    roi = roi_to_rectified(pipe.calib, pipe.geometry, roi_raw)
    search = (pipe.params.min_disparity, pipe.params.max_disparity)
    ms, walls = [], []
    for f in frames:
        r = pipe.process(f.left, f.right)
        m = measure_region(
            pipe.geometry,
            r.disparity,
            roi,
            views=r.views,
            calib_sigma=calib_sigma,
            search_range=search,
        )
        if m is not None:
            ms.append(m)
            wall = wall_metrics_or_none(pipe.geometry, r.disparity, roi)
            if wall is not None:
                walls.append(wall)
    return averaged_row(float("nan"), ms, walls) if ms else None


def _noise_bound_m(rig, pipe: DepthPipeline, frames, roi_raw, z_m: float) -> float | None:
    """The bound for the mean of these frames, from the rig's noise-free images: the noise σ is
    what the frames differ from them by over the box (sensor noise and compression)."""
    clean = getattr(rig, "clean_images", None)
    if clean is None:
        return None
    x, y, w, h = roi_raw
    cl = to_gray(clean(frames[0].index)[0])
    diffs = [
        to_gray(f.left).astype(np.float32)[y : y + h, x : x + w] - cl[y : y + h, x : x + w] for f in frames
    ]
    sigma = float(np.std(diffs))
    rect = cv2.remap(cl, *pipe.maps.float_maps()[0], cv2.INTER_LANCZOS4)
    bound_px = disparity_bound_px(rect, roi_to_rectified(pipe.calib, pipe.geometry, roi_raw), sigma)
    g = pipe.geometry
    return float(z_m * z_m * 1e3 * bound_px / (g.focal_px * g.baseline_mm) / np.sqrt(len(frames)))


def synthetic_range_check(
    rig,
    calib=None,
    params: MatcherParams | None = None,
    distances_m=None,
    frames_per_step: int = 3,
    box_px=None,
    with_bound: bool = False,
):
    """Job: move the rig's target through *distances_m* (default 1.0-4.0 m in 0.2 m steps, as
    in the thesis), measure each with *calib* (default: the rig's true calibration). The box is
    the target's inner half, or a square of box_px(z) pixels (e.g. small_box_px). Returns a
    list of RangeRow; 'real' is the target's true depth (z in the left camera frame); with
    *with_bound*, each row carries the noise-limited σ (see disparity_bound_px)."""
    if distances_m is None:
        distances_m = np.round(np.arange(1.0, 4.0001, 0.2), 3)
    calib = calib or rig.true_calibration()
    pipe = DepthPipeline(calib, params, PipelineOptions(make_cloud=False))
    rel = calibration_depth_sigma(calib)
    rig.open()
    rows = []
    try:
        for k, z in enumerate(distances_m):
            yield Progress("range", k / len(distances_m), f"target at {z:.2f} m", value=float(z))
            rig.set_target(z * 1000.0)
            roi = rig.target_roi(box_px=box_px(z)) if box_px else rig.target_roi()
            frames = [rig.read() for _ in range(frames_per_step)]
            row = measure_target(pipe, frames, roi, rel)
            if row is not None:
                bound = _noise_bound_m(rig, pipe, frames, roi, float(z)) if with_bound else None
                rows.append(replace(row, real_m=float(z), bound_m=bound))
    finally:
        rig.set_target(None)
    yield Progress("range", 1.0, "done")
    return rows
