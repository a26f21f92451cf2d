"""The live depth consumer: what the Depth and Range check steps run on each frame in the
rig's live loop (rectify, match, reconstruct, then measure the box and the picked points as
they are set now), and the advice shown when the matcher cannot keep up. Qt-free and
thread-safe: the GUI changes the settings while frame-parallel workers call it."""

from __future__ import annotations

import itertools
import math
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from stereorig.core.depth.matching import MatcherParams
from stereorig.core.depth.measure import (
    calibration_depth_sigma,
    measure_box,
    point_3d,
)
from stereorig.core.depth.pipeline import DepthPipeline, DepthResult, PipelineOptions
from stereorig.core.depth.quality import wall_metrics_or_none
from stereorig.core.depth.search_range import (
    AUTO_MAX_DISPARITIES,
    PROBE_EVERY,
    LiveRange,
    count_beyond,
    high_disparity,
    live_probe,
)
from stereorig.core.errors import StereorigError

# the most of one core the periodic work may take (its rate falls when it costs more): the box's
# refresh at the measure rate (a 213x120 box at 1280x720 costs ~22 ms, so ~3.6 a second rather
# than 10; an 80x60 one at 640x360 ~5 ms, 10 a second) and the range's coarse probe (19-29 ms
# at 1280x720: ~2 a second rather than every PROBE_EVERY-th frame, 7.5; ~9 ms at 640x360)
MEASURE_SHARE = 0.08
PROBE_SHARE = 0.05
# when the workers are behind (a frame waits and no worker is waiting for one, as a frame is
# published), the periodic work made after it gives way to that frame unless it last began so
# many seconds ago: under load the box is refreshed about every 0.4 s and the routine probe
# about once a second (a little later, by up to a frame, and never more often than its share
# allows); a probe for a frame at the top of the range never gives way, but keeps to its share
GIVE_WAY_S = {"measure": 0.4, "probe": 1.0}

NO_CALIBRATION = "no calibration: calibrate on the Calibrate step or load one (File menu)"


@dataclass
class DepthFrame:
    """One processed frame with its measurements: the box (RegionMeasurement or None), the 3D
    points of the picked pixels (metres, rectified left frame), their distance apart (m) and the
    grab time (time.monotonic(); latency = shown - grabbed)."""

    result: DepthResult
    box: object
    points: list
    size_m: float | None
    t_capture: float = 0.0
    roi: tuple[int, int, int, int] | None = None  # the box the measurement was made on
    box_problem: str = ""  # why the box has no distance (measure_box's reason), when it has none
    wall: object = None  # FlatWallMetrics of the box (the Depth Quality Tool's), or None
    measured_index: int = -1  # the frame the box and points were measured on (see set_measure_rate)
    drawn: object = None  # what the window draws of it, made in the worker (display.FrameDrawing)
    # (settings key, the job's call number) of a measurement due on this frame and made after it
    # is out (after_publish)
    measure_after: tuple | None = None
    probe_after: tuple | None = None  # the range's coarse probe, made after the frame is out


class DepthJob:
    """Consumer: ``job(frame) -> DepthFrame``. Settings (calibration, matcher, options, the box,
    the points, box or points mode) may change from any thread; each call uses one consistent
    snapshot of them. The rectify maps are kept while the calibration stays the same.

    By default every frame gets its cloud (as ``options.make_cloud`` says) and its own box and
    point measurements. ``set_cloud_rate`` and ``set_measure_rate`` make them at most so many
    times a second instead (the Depth step: the 3D view takes 10 clouds a second and a person
    reads the box 10 times a second; building them for every frame cost ~7 ms of the ~45 ms a
    640x360 frame takes). A frame not measured carries the latest measurement made with the same
    box, points, matcher and calibration (``measured_index`` says which frame it was made on); a
    change of any of them is measured on the next frame. The box is measured in box mode
    (``set_box_mode(True)``, the default) and the points only in points mode, when
    *measure_points* allows them.

    At a measure rate, the periodic measurement of an unchanged box is made *after* its frame
    is out: the frame carries the latest measurement, and ``after_publish(frame)`` (which the
    live loop's Processor calls in the same worker once the frame is published) measures it for
    the frames that follow; so is the range's coarse probe (``_follow_scene``). Made in the
    frame's path, they made a 1280x720 frame 15-30 ms longer every 3rd-4th frame, so with two
    workers those frames finished after the next one and were thrown away as stale (3-5 a
    second). Each also keeps within its share of one core (``shares``: MEASURE_SHARE,
    PROBE_SHARE), so that it runs less often where it costs more. A box, points, matcher or
    calibration that changed is still measured on the frame itself. Outside the live loop
    ``run(frame)`` does a frame and its after-work one after the other."""

    def __init__(
        self,
        params: MatcherParams,
        options: PipelineOptions | None = None,
        roi: tuple[int, int, int, int] = (100, 100, 80, 60),
        measure_box: bool = True,
        measure_points: bool = True,
        clock=time.monotonic,
        wall_every_pixel: bool = False,
    ):
        self._lock = threading.Lock()
        self._clock = clock
        self._cloud_hz: float | None = None  # None: options.make_cloud on every frame
        self._next_cloud = -math.inf
        self._measure_hz: float | None = None  # None: every frame measured
        self._next_measure = -math.inf
        # (settings key, DepthFrame, the job's call number) of the latest measurement: ordered by
        # the call, not the frame's index (a source opened again counts from 0)
        self._carried: tuple | None = None
        self._params = params
        self._range: LiveRange | None = None  # params.auto_range: the range that follows the scene
        self._effective = params  # params with the range searched now
        self._since_probe = PROBE_EVERY  # frames since the last coarse probe (the first is probed)
        self._next_probe = -math.inf  # no probe before then (PROBE_SHARE)
        self._cost_ms = {"measure": 0.0, "probe": 0.0}  # the latest CPU ms of each (a worker's)
        self._last_run = {"measure": -math.inf, "probe": -math.inf}  # when each last began
        self.given_way = {"measure": 0, "probe": 0}  # times each gave way to a waiting frame
        self.runs = {"measure": 0, "probe": 0}  # times each ran within its share (benchmarks)
        self.shares = {"measure": MEASURE_SHARE, "probe": PROBE_SHARE}
        self._probe = None  # (coarse disparity of the last probe, full-size pixels)
        self._follow(params)
        self._options = options or PipelineOptions()
        self._calib = None
        self._refusal = ""
        self._calib_sigma = (0.0, 0.0)
        self._pipeline: DepthPipeline | None = None
        self._roi = tuple(roi)
        self._points: tuple = ()
        self._box = measure_box
        self._measure_points = measure_points
        self._calls = itertools.count(1)  # next() is atomic: two workers take frames at once
        self.calls = 0
        self.wall_every_pixel = wall_every_pixel

    # -- settings (any thread) ---------------------------------------------------------------
    def set_calibration(self, calib):
        with self._lock:
            if calib is not self._calib:
                self._calib, self._pipeline, self._carried = calib, None, None
                # swapped cameras measure 2-8 m for a board at 0.5 m: refuse instead (once per
                # calibration, not per frame)
                problem = calib.layout_problem() if calib is not None else ""
                self._refusal = f"this calibration cannot measure: {problem}" if problem else ""
                self._calib_sigma = calibration_depth_sigma(calib) if calib is not None else (0.0, 0.0)

    def set_params(self, params: MatcherParams):
        with self._lock:
            self._params = params
            self._follow(params)
            if self._pipeline is not None:
                self._pipeline = self._rebuilt(self._pipeline.maps)

    def set_options(self, **changes):
        with self._lock:
            self._options = replace(self._options, **changes)
            if self._pipeline is not None:
                self._pipeline = self._rebuilt(self._pipeline.maps)

    def set_roi(self, roi):
        with self._lock:
            self._roi = tuple(int(v) for v in roi)

    def set_points(self, points):
        with self._lock:
            self._points = tuple(tuple(float(v) for v in p) for p in points)

    def set_box_mode(self, on: bool):
        with self._lock:
            self._box = bool(on)

    def set_cloud_rate(self, hz: float | None):
        """Build the point cloud for at most *hz* frames a second (0: none; None: every frame,
        as ``options.make_cloud`` says)."""
        with self._lock:
            self._cloud_hz = None if hz is None else max(0.0, float(hz))
            self._next_cloud = -math.inf

    def set_measure_rate(self, hz: float | None):
        """Measure the box and the points on at most *hz* frames a second (None: every frame);
        the frames in between carry the latest measurement."""
        with self._lock:
            self._measure_hz = None if hz is None or hz <= 0 else float(hz)
            self._next_measure = -math.inf
            self._carried = None

    def _claim(self, hz: float | None, next_t: float) -> tuple[bool, float]:
        """Whether this frame is due (with the lock held) and the next due time."""
        now = self._clock()
        if now < next_t:
            return False, next_t
        # 0.95: frames arrive with jitter; a period a little short keeps the rate at hz
        return True, now + 0.95 / hz

    def _budget_period(self, what: str) -> float:
        """(With the lock held.) The shortest period at which *what* ("measure" or "probe")
        stays within its share of one core (``shares``: MEASURE_SHARE, PROBE_SHARE), from its
        latest cost."""
        share = self.shares[what]
        return self._cost_ms[what] * 1e-3 / share

    def _spent(self, what: str, cpu_s: float, started: float):
        """*what*, begun at *started* (the job's clock), took *cpu_s* of a worker's CPU: not
        again before its share allows."""
        with self._lock:
            self._cost_ms[what] = cpu_s * 1e3
            self._last_run[what] = max(self._last_run[what], started)
            self.runs[what] += 1
            not_before = started + self._budget_period(what)
            if what == "measure":
                self._next_measure = max(self._next_measure, not_before)
            else:
                self._next_probe = max(self._next_probe, not_before)

    @property
    def costs_ms(self) -> dict:
        """The latest CPU milliseconds of a box measurement and of a range probe (benchmarks)."""
        with self._lock:
            return dict(self._cost_ms)

    def _follow(self, params: MatcherParams):
        """(With the lock held.) The range for new *params*: with auto_range, a LiveRange from
        min_disparity, started at num_disparities (kept when only other settings change)."""
        if not params.auto_range:
            self._range, self._effective, self._probe = None, params, None
            return
        rng = self._range
        if rng is None or rng.min_disparity != params.min_disparity:
            rng = self._range = LiveRange(params.min_disparity, params.num_disparities, AUTO_MAX_DISPARITIES)
            self._since_probe = PROBE_EVERY
        self._effective = replace(params, num_disparities=rng.num)

    @property
    def params(self) -> MatcherParams:
        return self._params

    @property
    def searched_params(self) -> MatcherParams:
        """The settings the frames are matched with now: ``params`` with the range that follows
        the scene when ``params.auto_range``."""
        return self._effective

    @property
    def options(self) -> PipelineOptions:
        return self._options

    @property
    def roi(self):
        return self._roi

    @property
    def geometry(self):
        """The rectified geometry the results are in (None before the first frame)."""
        p = self._pipeline
        return p.geometry if p is not None else None

    def _rebuilt(self, maps=None) -> DepthPipeline:
        return DepthPipeline(self._calib, self._effective, self._options, maps=maps)

    def pipeline(self) -> DepthPipeline:
        """The pipeline for the current settings (built on first use, in the caller's thread,
        outside the lock: building the rectify maps takes ~100 ms)."""
        with self._lock:
            if self._calib is None:
                raise StereorigError(NO_CALIBRATION)
            if self._pipeline is not None:
                return self._pipeline
            calib, params, options = self._calib, self._effective, self._options
        built = DepthPipeline(calib, params, options)
        with self._lock:
            current = self._calib is calib and self._effective is params and self._options is options
            if self._pipeline is None and current:
                self._pipeline = built
        return built

    # -- work (worker threads) ---------------------------------------------------------------
    def __call__(self, frame) -> DepthFrame:
        n = self.calls = next(self._calls)  # frames taken (benchmarks: with two workers some finish late)
        if self._refusal:
            raise StereorigError(self._refusal)
        pipe = self.pipeline()
        if (frame.left.shape[1], frame.left.shape[0]) != tuple(pipe.geometry.size):
            w, h = pipe.geometry.size
            raise StereorigError(
                f"the calibration is for {w}x{h} images and the source delivers "
                f"{frame.left.shape[1]}x{frame.left.shape[0]}: load the calibration of these cameras "
                "at this resolution, or set the source to it"
            )
        with self._lock:
            cloud = None
            if self._cloud_hz is not None:
                cloud = self._cloud_hz > 0
                if cloud:
                    cloud, self._next_cloud = self._claim(self._cloud_hz, self._next_cloud)
        r = pipe.process(frame.left, frame.right, frame.index, cloud=cloud)
        probe = self._follow_scene(r, pipe) if self._range is not None else None
        out = self._measured(r, pipe, max(frame.t_left, frame.t_right), n)
        return out if probe is None else replace(out, probe_after=probe)

    def run(self, frame) -> DepthFrame:
        """A frame and the work left for after it (``after_publish``), one after the other:
        outside the live loop (scripts, tests), where nobody waits for the frame meanwhile."""
        out = self(frame)
        self.after_publish(out)
        return out

    def _measured(self, r: DepthResult, pipe: DepthPipeline, t_capture: float, n: int) -> DepthFrame:
        """*r* with its box and points: measured now, carried, or (``measure_after``) later."""
        with self._lock:
            key = self._measure_key()
            carried = self._carried
            due = self._measure_hz is None or carried is None or carried[0] != key
            if self._measure_hz is not None:
                fresh, nxt = self._claim(self._measure_hz, -math.inf if due else self._next_measure)
                due, self._next_measure = due or fresh, nxt
        if not due:
            return replace(carried[1], result=r, t_capture=t_capture)
        if self._measure_hz is not None and carried is not None and carried[0] == key:
            # the periodic refresh of an unchanged box: made once the frame is out
            return replace(carried[1], result=r, t_capture=t_capture, measure_after=(key, n))
        t, started = time.thread_time(), self._clock()
        out = self.measure(r, pipe.geometry, t_capture)
        if self._measure_hz is not None:
            self._spent("measure", time.thread_time() - t, started)
            self._keep(key, out, n)
        return out

    def after_publish(self, out: DepthFrame, behind: bool = False):
        """The work left for after *out* is published, for the frames that follow: the
        measurement it went out without (``measure_after``), made on its frame for the next
        frames to carry, then the coarse probe of the range (``probe_after``). The live loop
        calls it in the worker, once the frame is out (``Processor(after=...)``). *behind*: a
        frame is waiting and no worker is waiting for one: then each gives way to it (is due
        again on the next frame) unless it last began GIVE_WAY_S ago or more. A probe for a
        frame at the top of its range never gives way: the range must grow at once."""
        if out.measure_after is not None and not self._gives_way("measure", behind):
            self._measure_later(out)
        if out.probe_after is not None:
            at_top = out.probe_after[3]
            if at_top or not self._gives_way("probe", behind):
                self._probe_scene(out.result, out.probe_after)

    def _gives_way(self, what: str, behind: bool) -> bool:
        """Whether *what* gives way to the frames now; if so it is due on the next one."""
        if not behind:
            return False
        with self._lock:
            now = self._clock()
            if now - self._last_run[what] >= GIVE_WAY_S[what]:
                return False
            self.given_way[what] += 1
            if what == "measure":
                self._next_measure = min(self._next_measure, now)
            else:
                self._next_probe = min(self._next_probe, now)
                self._since_probe = max(self._since_probe, PROBE_EVERY)
        return True

    def _measure_later(self, out: DepthFrame):
        key, n = out.measure_after
        with self._lock:
            pipe = self._pipeline
            if self._measure_key() != key or pipe is None:  # the settings changed meanwhile
                return
        t, started = time.thread_time(), self._clock()
        m = self.measure(out.result, pipe.geometry, out.t_capture)
        self._spent("measure", time.thread_time() - t, started)
        self._keep(key, m, n)

    def _keep(self, key: tuple, m: DepthFrame, n: int):
        """Carry *m* (measured on the job's *n*-th call) for the frames that follow, unless the
        settings changed or a later call's measurement is already carried (two workers)."""
        with self._lock:
            c = self._carried
            newer = c is None or c[0] != key or c[2] <= n
            if newer and self._measure_key() == key:
                self._carried = (key, m, n)

    def _follow_scene(self, r: DepthResult, pipe: DepthPipeline) -> tuple | None:
        """The range for the next frames from this one (search_range.LiveRange): its own high
        disparity may only grow the range, now. Every PROBE_EVERY frames, and when this frame
        has pixels at the top of its range, a coarse probe (1/4 of the resolution, up to
        AUTO_MAX_DISPARITIES) sees what is beyond it, may shrink it, and counts the pixels
        beyond (``DepthResult.beyond_range_px``, of the latest probe): returned as work for
        after the frame is out (``after_publish``). At 1280x720 the probe costs a worker 19-29
        ms; made in every 4th frame's path it made that frame finish after the next one."""
        p = pipe.params
        k = max(1, r.matched_step)
        own = high_disparity(r.disparity, 2 * k)
        with self._lock:
            rng = self._range
            if rng is None:
                return None
            self._since_probe += 1
            top = rng.at_top(r.disparity, 2 * k)
            probe = (self._since_probe >= PROBE_EVERY or top) and self._clock() >= self._next_probe
            if probe:  # (the other worker waits for this probe's period too)
                self._since_probe = 0
                self._next_probe = self._clock() + self._budget_period("probe")
            self._set_range(rng, own, may_shrink=False)
            if self._probe is not None:  # the latest probe against this frame's range
                r.beyond_range_px = count_beyond(self._probe[0], p.max_disparity, self._probe[1])[0]
        return (rng, p, own, top) if probe and r.matched is not None else None

    def _probe_scene(self, r: DepthResult, pending: tuple):
        """The coarse probe ``_follow_scene`` left for after the frame *r* is out."""
        rng, p, own, _top = pending
        h, w = r.disparity.shape  # the frame's full size
        t, started = time.thread_time(), self._clock()
        coarse = live_probe(r.matched[0], r.matched[1], p, w)
        self._spent("probe", time.thread_time() - t, started)
        seen = high_disparity(coarse)
        high = seen if own is None else max(own, seen or own)
        with self._lock:
            if rng is self._range:  # else the settings changed meanwhile
                self._probe = (coarse, w * h)
                self._set_range(rng, high, may_shrink=True)

    def _set_range(self, rng: LiveRange, high: float | None, may_shrink: bool):
        """(With the lock held.) Update *rng* with *high*, unless the settings changed meanwhile."""
        if rng is not self._range:
            return
        before = rng.num
        num = rng.update(high, may_shrink=may_shrink)
        if num != before:
            self._effective = replace(self._params, num_disparities=num)
            if self._pipeline is not None:
                self._pipeline = self._rebuilt(self._pipeline.maps)

    def _measure_key(self) -> tuple:
        """What a measurement depends on besides the frame (with the lock held): the matcher's
        settings, not the range that follows the scene (each frame is measured over the range
        it was matched with, ``DepthResult.search_range``; keyed on it, every change of the
        range measured the next frame in its own path)."""
        return (self._roi, self._points, self._box, self._measure_points, self._params, id(self._calib))

    def measure(self, r: DepthResult, geometry, t_capture: float) -> DepthFrame:
        """The box and the points on a result, as they are set now (a frozen scene too)."""
        with self._lock:
            roi, pts, box_mode, want_pts = self._roi, self._points, self._box, self._measure_points
            cal, searched = self._calib_sigma, self._effective
        v = r.views
        box, problem, wall = None, "", None
        if box_mode:
            box, problem = measure_box(
                geometry,
                r.disparity,
                roi,
                views=v,  # the raw pair: the box's windows are resampled from it
                calib_sigma=cal,
                # as matched (the range follows the scene)
                search_range=r.search_range or (searched.min_disparity, searched.max_disparity),
            )
            if box is not None:
                step = 1 if self.wall_every_pixel else live_wall_step(roi, r.matched_step)
                wall = wall_metrics_or_none(geometry, r.disparity, roi, step=step)
        # the two points are measured in their own mode only (they stayed in the box's read-out)
        p3 = [point_3d(geometry, r.disparity, p, views=v) for p in pts] if want_pts and not box_mode else []
        size = (
            float(np.linalg.norm(p3[0] - p3[1])) if len(p3) == 2 and all(p is not None for p in p3) else None
        )
        return DepthFrame(r, box, p3, size, t_capture, roi if box_mode else None, problem, wall, r.index)


LIVE_WALL_PIXELS = 16000  # the live flat-wall read-out's most pixels per box


def live_wall_step(roi, matched_step: int = 1) -> int:
    """The pixel step of the live flat-wall read-out: matched at 1/k of the size
    (DepthResult.matched_step), every k-th pixel (the matched ones, not their copies); and a
    regular subgrid of at most LIVE_WALL_PIXELS pixels for a big box (a 640x360 box at
    1280x720 cost the workers ~85 ms a time, a subgrid of 16000 ~6 ms; the RMS of 16000
    residuals is within ~1 % of the whole box's). ``stereorig quality``, ``stereorig
    rangecheck`` and the Range check step's rows (``DepthJob(wall_every_pixel=True)``) take
    every pixel."""
    _, _, w, h = roi
    return max(int(matched_step), int(np.ceil(np.sqrt(max(1, w * h) / LIVE_WALL_PIXELS))))


def speed_advice(params: MatcherParams, searched: int | None = None) -> list[str]:
    """The matcher changes that would make it faster, most effective first. *searched*: the
    disparities searched now, when the range follows the scene (else num_disparities)."""
    tips = []
    if params.scale > 0.5:
        tips.append("set scale to 0.5 (match at half resolution)")
    n = params.num_disparities if searched is None or not params.auto_range else int(searched)
    if params.auto_range and n > params.num_disparities:  # the range grew for something near
        tips.append(f"move what is nearest farther away ({n} disparities searched now for it)")
    elif n > 64:
        tips.append(f"fewer disparities ({n} searched now)")
    if params.algorithm == "sgbm" and params.mode in ("hh", "sgbm", "hh4"):
        tips.append("the 3way mode")
    if params.lr_check:
        tips.append("no lr check (it matches twice)")
    if params.algorithm == "sgbm":
        tips.append("the bm algorithm (fastest, sparser)")
    return tips


def keep_up_message(params: MatcherParams, skipped_pct: float, searched: int | None = None) -> str:
    """The sentence the Depth step shows when the matcher skips too many source frames
    (*searched*: as speed_advice)."""
    tips = speed_advice(params, searched)
    head = f"The matcher cannot keep up with the source: {skipped_pct:.0f} % of the frames"
    if tips:
        return f"{head} of the last 2 s were skipped (never queued). Faster: " + "; ".join(tips[:3]) + "."
    return f"{head} skipped."
