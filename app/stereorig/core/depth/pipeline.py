"""The live depth loop on one pair: rectify -> match -> filter -> reconstruct -> colourise,
with per-stage timings in milliseconds. Used by the GUI worker, ``stereorig bench`` and the
range check."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from stereorig.core.colour import RANGE_MODES, colour_range, colourise
from stereorig.core.depth.matching import Matcher, MatcherParams
from stereorig.core.depth.measure import RawViews
from stereorig.core.depth.pointcloud import PointCloud, depth_from_disparity, make_cloud
from stereorig.core.model import StereoCalibration
from stereorig.core.rectification import RectifyMaps

STAGES = ("grab", "rectify", "match", "filter", "reconstruct", "colourise")


@dataclass
class DepthResult:
    """One processed pair. ``view`` is the rectified left view in colour as the live loop made
    it: at the matching resolution when matching below scale 1 (then smaller than
    ``disparity``), else at full size. ``rect_left`` (colour) and ``rect_right`` (grey) are the
    full-size rectified views; when matching below scale 1 they are made from the raw pair
    the first time they are asked for (a saved scene, Tune), not for every frame."""

    index: int
    view: np.ndarray
    disparity: np.ndarray  # float32 px, NaN invalid, full size
    depth_mm: np.ndarray | None
    colour: np.ndarray | None  # BGR colours of the disparity, at the matched size (as ``view``)
    cloud: PointCloud | None
    stages_ms: dict = field(default_factory=dict)
    colour_map: str = "turbo"  # the map *colour* was made with
    views: RawViews | None = None  # the raw pair, for precise measurement of a region
    full_views: tuple | None = field(default=None, repr=False)  # (rect_left, rect_right) once made
    matched: tuple | None = field(default=None, repr=False)  # the grey pair as matched (bench)
    search_range: tuple[int, int] | None = None  # (min, max) disparity searched, px
    # pixels (full size) whose disparity lies beyond the range searched, from the live loop's
    # latest coarse probe (live.py; None: no probe yet, or the range is fixed and not probed)
    beyond_range_px: int | None = None
    colour_range: tuple[float, float] | None = None  # the disparities (px) *colour* spans
    colour_mode: str = "matcher"  # how that range was chosen (colour.RANGE_MODES, or "given")

    def _full(self) -> tuple:
        if self.full_views is None:  # two threads may both make it: the same images either way
            v = self.views
            rl, _, rr = v.maps.rectify_live(v.left, v.right)
            self.full_views = (rl, rr)
        return self.full_views

    @property
    def matched_step(self) -> int:
        """k when the disparity was matched at exactly 1/k of its size (``disparity[::k, ::k]``
        are then the matched pixels, each once, and the rest their copies), else 1."""
        (h, w), (hc, wc) = self.disparity.shape, self.colour.shape[:2]
        k = w // wc if wc and w % wc == 0 else 1
        return k if h == hc * k else 1

    @property
    def rect_left(self) -> np.ndarray:
        return self._full()[0]

    @property
    def rect_right(self) -> np.ndarray:
        return self._full()[1]


@dataclass
class PipelineOptions:
    max_depth_m: float = 5.0
    cloud_step: int = 2
    make_cloud: bool = True
    make_depth: bool = False  # depth can be derived from the disparity on demand
    disparity_range: tuple[float, float] | None = None  # colour map range; None: colour_range_mode
    colour_map: str = "turbo"  # a name from formats.COLOUR_MAPS
    # the colours' range when disparity_range is None (colour.RANGE_MODES): the range the frame is
    # matched over, the map's 1st-99th percentile, or 0-64 px (the Depth step's choice: colouring
    # for it on the GUI thread cost ~2 ms a 1280x720 frame)
    colour_range_mode: str = "matcher"
    x_range_m: tuple[float, float] | None = None  # cloud crop, rectified frame
    y_range_m: tuple[float, float] | None = None
    # a coarser grid than cloud_step when it would give more points (the live 3D view draws at
    # most so many: at 1280x720 a 69k-point cloud cost a worker 5.8 ms, the 17k drawn 1.5 ms)
    cloud_max_points: int | None = None


def cloud_step_for(
    disp: np.ndarray, geom, step: int, max_points: int | None, multiple: int = 1, **cut
) -> int:
    """The grid step, at least *step*, whose cloud (make_cloud with the depth cut and crops
    *cut*) has about *max_points* points at most: counted on a grid twice as coarse. A coarser
    step than *step* is a multiple of *multiple* (the matched step: a disparity matched at half
    the size is on a grid of 2, and a step of 3 would take some of its pixels twice)."""
    step = max(1, int(step))
    if not max_points:
        return step
    n = 4 * len(make_cloud(disp, geom, None, step=2 * step, **cut))
    if n <= max_points:
        return step
    k = max(1, int(multiple))
    coarse = int(np.ceil(step * np.sqrt(n / float(max_points))))
    return int(np.ceil(coarse / k)) * k


class DepthPipeline:
    def __init__(
        self,
        calib: StereoCalibration,
        params: MatcherParams | None = None,
        options: PipelineOptions | None = None,
        alpha: float | None = None,  # None: the calibration's own rectification
        maps: RectifyMaps | None = None,
    ):
        self.calib = calib
        self.maps = maps or RectifyMaps.from_calibration(calib, alpha)
        self.options = options or PipelineOptions()
        self.set_params(params or MatcherParams())

    @property
    def geometry(self):
        return self.maps.geometry

    def set_params(self, params: MatcherParams):
        self.params = params
        self.matcher = Matcher(params)  # validates; used by the first thread that calls process()
        if not hasattr(self, "_local"):
            self._local = threading.local()

    def _matcher(self) -> Matcher:
        """This thread's matcher: OpenCV's matchers keep work buffers, and process() may run in
        several threads at once (the Depth step's two workers)."""
        loc, params = self._local, self.params
        m = getattr(loc, "matcher", None)
        if m is None or m.params is not params:
            m = loc.matcher = Matcher(params)
        return m

    def process(
        self,
        left: np.ndarray,
        right: np.ndarray,
        index: int = 0,
        grab_ms: float = 0.0,
        cloud: bool | None = None,
    ) -> DepthResult:
        """One pair through the loop. *cloud* overrides ``options.make_cloud`` for this
        frame (the live loop builds the cloud only for the frames the 3D view takes)."""
        t = time.perf_counter()
        st = {"grab": grab_ms}
        # The left view is rectified in colour (display, cloud colours), the right one in grey
        # (only matched): the cheapest order measured. Matching below scale 1, both are made
        # at the matched size straight from the raw pair (1280x720 at 0.5: ~1.5 ms, not ~13).
        matcher = self._matcher()
        size = tuple(self.geometry.size)
        work = matcher.work_size(size)
        if work != size:
            rl, rgl, rgr = self.maps.rectify_live_reduced(left, right, work)
            full_views, full_size = None, size
        else:
            rl, rgl, rgr = self.maps.rectify_live(left, right)
            full_views, full_size = (rl, rgr), None
        t1 = time.perf_counter()
        st["rectify"] = (t1 - t) * 1e3
        timing: dict = {}
        native: dict = {}
        disp = matcher.compute(rgl, rgr, timings=timing, native=native, full_size=full_size)
        st["match"] = timing.get("match", 0.0)
        st["filter"] = timing.get("filter", 0.0)
        t2 = time.perf_counter()
        o = self.options
        want_cloud = o.make_cloud if cloud is None else cloud
        depth = depth_from_disparity(disp, self.geometry) if o.make_depth else None
        cloud = (
            make_cloud(
                disp,
                self.geometry,
                rl,
                o.max_depth_m,
                step=cloud_step_for(
                    disp,
                    self.geometry,
                    o.cloud_step,
                    o.cloud_max_points,
                    multiple=size[1] // rgl.shape[0] if size[1] % rgl.shape[0] == 0 else 1,
                    max_depth_m=o.max_depth_m,
                    x_range_m=o.x_range_m,
                    y_range_m=o.y_range_m,
                ),
                x_range_m=o.x_range_m,
                y_range_m=o.y_range_m,
            )
            if want_cloud
            else None
        )
        t3 = time.perf_counter()
        st["reconstruct"] = (t3 - t2) * 1e3
        if o.disparity_range is not None:
            (lo, hi), mode = o.disparity_range, "given"
        else:
            mode = o.colour_range_mode if o.colour_range_mode in RANGE_MODES else "matcher"
            lo, hi = colour_range(mode, disp, self.params)
        # matched at a lower scale: the matched pixels are coloured, and the colours stay that
        # size (the view draws them over the full-size grid; enlarging them cost ~0.7 ms here
        # and the GUI thread's conversion 4x the pixels at 1280x720)
        colour = colourise(native["disparity"], lo, hi, o.colour_map)
        st["colourise"] = (time.perf_counter() - t3) * 1e3
        views = RawViews(self.maps, left, right)
        return DepthResult(
            index,
            rl,
            disp,
            depth,
            colour,
            cloud,
            st,
            o.colour_map,
            views,
            full_views,
            (rgl, rgr),
            (self.params.min_disparity, self.params.max_disparity),
            colour_range=(float(lo), float(hi)),
            colour_mode=mode,
        )
