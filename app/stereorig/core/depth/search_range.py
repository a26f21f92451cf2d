"""A disparity search range nobody has to set (issue 25 §2).

SGBM searches ``min_disparity .. min_disparity + num_disparities``; a target nearer than that
gets plausible but wrong disparities (OpenCV's own sample pairs: boards at 0.26-0.40 m match at
100-140 px, beyond the default 64, and measured 0.9-4.8 m with exit 0). Here the range follows
the scene:

- stills (``stereorig disparity/measure/quality/tune``): a coarse pass over the pair, matched at
  1/4 of the resolution over a wide range (at most AUTO_MAX_DISPARITIES, half the image width)
  with a left-right check; the range ends at the 99th percentile of its valid disparities plus
  10 % and 8 px, rounded up to the matcher's multiple of 16 (:func:`scene_range`);
- live (the Depth step's loop, live.py): :class:`LiveRange` from the disparities of the last
  frames and a coarse probe every PROBE_EVERY frames: the range grows at once when something
  comes closer and shrinks only after SHRINK_AFTER probes in a row (~1 s) that all fit a range
  at least 16 narrower.

The same coarse pass counts the pixels whose disparity lies beyond the range searched (the
matcher cannot have matched them right): ``ScenePass.beyond_px``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from stereorig.core.depth.matching import Matcher, MatcherParams, round_disparities

AUTO_MAX_DISPARITIES = 256  # the widest range picked (full-resolution pixels)
COARSE_SCALE = 0.25  # the coarse pass's fraction of the resolution
HIGH_PERCENTILE = 99.0  # of the coarse pass's valid disparities
MARGIN_REL, MARGIN_PX = 0.10, 8.0  # added to that percentile
MIN_NUM = 32  # the narrowest range picked (a far scene: its disparities are still noisy)
BEYOND_TOLERANCE_PX = 2.0  # a coarse disparity this far past the range counts as beyond it
PROBE_EVERY = 4  # live: a coarse probe on every so many frames (and on any frame at the top)
SHRINK_AFTER = 8  # live: probes in a row that fit a narrower range before it shrinks (~1 s at 30 fps)


def coarse_cap(width: int, params: MatcherParams, cap: int | None = None) -> int:
    """The range the coarse pass searches: *cap* or AUTO_MAX_DISPARITIES, at most half the
    image width, and at least the range asked for plus 64 (so that pixels beyond it are seen)."""
    top = AUTO_MAX_DISPARITIES if cap is None else int(cap)
    top = min(top, max(64, (width // 2) // 16 * 16))
    return round_disparities(max(top, params.num_disparities + 64))


def coarse_disparity(left: np.ndarray, right: np.ndarray, params: MatcherParams, num: int, factor: float):
    """The coarse pass: disparities (full-resolution pixels) at *factor* of the size of the
    views given, searched over min_disparity .. min_disparity + *num*, left-right checked,
    the leftmost columns matched too. Returns the coarse-size map (NaN = invalid)."""
    p = replace(
        params,
        algorithm="sgbm",
        mode="3way",
        num_disparities=round_disparities(num),
        block_size=3,
        p1=0,
        p2=0,
        uniqueness_ratio=max(10, params.uniqueness_ratio),
        speckle_window_size=50,
        speckle_range=2,
        lr_check=True,
        lr_tolerance=2.0,
        fill_holes=False,
        edge_median=False,
        pad_border=True,
        gaussian_prefilter=False,
        scale=float(min(1.0, max(0.1, factor))),
        auto_range=False,
    )
    native: dict = {}
    Matcher(p).compute(left, right, native=native)
    return native["disparity"]


def live_probe(left: np.ndarray, right: np.ndarray, params: MatcherParams, full_width: int) -> np.ndarray:
    """The live loop's coarse probe on the pair as it was matched (at ``params.scale`` of a
    *full_width* view): 1/4 of the full resolution, up to AUTO_MAX_DISPARITIES (at most half the
    width); disparities in full-resolution pixels."""
    s = left.shape[1] / float(full_width)
    searched = min(AUTO_MAX_DISPARITIES, max(64, (full_width // 2) // 16 * 16))
    coarse = coarse_disparity(left, right, params, searched * s, min(1.0, COARSE_SCALE / s))
    return coarse * np.float32(1.0 / s)


def needed_num(high_px: float, min_disparity: int, cap: int = AUTO_MAX_DISPARITIES) -> int:
    """The disparities to search for a scene whose high percentile is *high_px*: plus the
    margin, from *min_disparity*, rounded up to 16, within MIN_NUM .. *cap*."""
    top = high_px * (1.0 + MARGIN_REL) + MARGIN_PX
    return int(min(round_disparities(max(MIN_NUM, top - min_disparity)), max(16, cap // 16 * 16)))


def high_disparity(disp: np.ndarray, step: int = 1) -> float | None:
    """The HIGH_PERCENTILE of the valid disparities (every *step*-th row and column), or None
    when fewer than 1 % of them are valid."""
    d = disp[::step, ::step]
    v = d[np.isfinite(d)]
    if v.size < max(16, 0.01 * d.size):
        return None
    return float(np.percentile(v, HIGH_PERCENTILE))


@dataclass(frozen=True)
class ScenePass:
    """What the coarse pass saw: the range it searched, its high percentile, and the pixels
    (of the full-size map) it found beyond the range *params* search."""

    searched: int  # num disparities of the coarse pass (full-resolution px)
    high_px: float | None  # HIGH_PERCENTILE of its valid disparities
    beyond_px: int  # pixels (full size) with a disparity beyond the range searched
    beyond_fraction: float  # of the image's pixels
    max_disparity: int  # the top of the range the result was (or is to be) matched with
    coarse: np.ndarray | None = field(default=None, repr=False, compare=False)  # its map (full-res px)
    width: int = 0  # of the full-size view

    def box_disparity(self, roi_rect) -> float | None:
        """The coarse pass's median disparity in a box of the full-size view (None: < 25 % valid)."""
        if self.coarse is None:
            return None
        f = self.coarse.shape[1] / float(max(1, self.width))
        x, y, w, h = (int(v) for v in roi_rect)
        sub = self.coarse[int(y * f) : int(np.ceil((y + h) * f)), int(x * f) : int(np.ceil((x + w) * f))]
        v = sub[np.isfinite(sub)]
        return float(np.median(v)) if v.size and v.size >= 0.25 * sub.size else None

    def as_dict(self) -> dict:
        return {
            "coarse_range_px": self.searched,
            "scene_high_px": self.high_px,
            "beyond_range_pixels": self.beyond_px,
            "beyond_range_fraction": self.beyond_fraction,
        }

    def warning(self, min_disparity: int, auto: bool = False) -> str:
        """One sentence when pixels lie beyond the range searched, else ""."""
        if not self.beyond_px:
            return ""
        fix = (
            "a few outliers of the automatic range, or a scene nearer than it reaches: --num-disparities "
            "searches more"
            if auto
            else "the scene is nearer there: leave --num-disparities out to follow the scene, or raise it"
        )
        return (
            f"warning: about {self.beyond_px} pixels ({100 * self.beyond_fraction:.1f} %) have a "
            f"disparity beyond the range searched ({min_disparity}-{self.max_disparity} px), so theirs "
            f"are wrong ({fix})"
        )


def count_beyond(coarse: np.ndarray, max_disparity: float, full_pixels: int) -> tuple[int, float]:
    """Pixels (full size, from the coarse map's share) beyond *max_disparity*."""
    beyond = np.isfinite(coarse) & (coarse > max_disparity + BEYOND_TOLERANCE_PX)
    frac = float(np.count_nonzero(beyond)) / max(1, coarse.size)
    return int(round(frac * full_pixels)), frac


def scene_range(left: np.ndarray, right: np.ndarray, params: MatcherParams, cap: int | None = None):
    """(params, ScenePass): *params* with the range the scene needs when ``params.auto_range``
    (min_disparity kept; at most *cap*, e.g. a Middlebury calib.txt's ndisp), else *params* as
    given; the ScenePass counts the pixels beyond the range of the params returned. *left* and
    *right* are the rectified views at full size."""
    h, w = left.shape[:2]
    searched = coarse_cap(w, params, cap if params.auto_range else None)
    coarse = coarse_disparity(left, right, params, searched, COARSE_SCALE)
    high = high_disparity(coarse)
    out = params
    if params.auto_range and high is not None:
        limit = min(searched, int(cap)) if cap else searched
        out = replace(params, num_disparities=needed_num(high, params.min_disparity, limit))
    n, frac = count_beyond(coarse, out.max_disparity, w * h)
    return out, ScenePass(searched, high, n, frac, out.max_disparity, coarse, w)


class LiveRange:
    """The live loop's range: ``update(high_px, may_shrink)`` with each frame's high disparity
    (None: not known) returns the disparities to search. Grows at once to what a frame needs;
    shrinks only after *shrink_after* observations in a row that may shrink it (the live loop's
    coarse probes, every PROBE_EVERY frames) all need at least 16 fewer, and then to the most
    any of them needed (hysteresis: a scene at the edge of two ranges does not make it flip)."""

    def __init__(
        self,
        min_disparity: int,
        start: int,
        cap: int = AUTO_MAX_DISPARITIES,
        shrink_after: int = SHRINK_AFTER,
    ):
        self.min_disparity = int(min_disparity)
        self.cap = max(16, int(cap) // 16 * 16)
        self.num = int(min(round_disparities(start), self.cap))
        self.shrink_after = int(shrink_after)
        self._fits_smaller = 0
        self._streak_need = 0  # the most the observations of the current streak needed

    @property
    def max_disparity(self) -> int:
        return self.min_disparity + self.num

    def update(self, high_px: float | None, may_shrink: bool = True) -> int:
        if high_px is None:
            return self.num
        need = needed_num(high_px, self.min_disparity, self.cap)
        if need > self.num:
            self.num, self._fits_smaller = need, 0
        elif not may_shrink:
            pass
        elif need <= self.num - 16:
            self._streak_need = need if self._fits_smaller == 0 else max(self._streak_need, need)
            self._fits_smaller += 1
            if self._fits_smaller >= self.shrink_after:
                self.num, self._fits_smaller = self._streak_need, 0
        else:
            self._fits_smaller = 0
        return self.num

    def at_top(self, disp: np.ndarray, step: int = 2) -> bool:
        """Whether a frame matched with this range has 0.5 % of its valid pixels within 2 px of
        its top (something nearer may be there: probe now)."""
        d = disp[::step, ::step]
        v = d[np.isfinite(d)]
        return v.size > 0 and np.count_nonzero(v >= self.max_disparity - 2) > 0.005 * v.size


BOX_MARGIN_REL, BOX_MARGIN_PX = 0.2, 16.0  # the box's range: its direct match ± this
BOX_MIN_CORRELATION = 0.5  # a direct match weaker than this does not narrow the range


def box_range(
    left: np.ndarray,
    right: np.ndarray,
    roi_rect,
    params: MatcherParams,
    searched: int,
    near: float | None = None,
):
    """For a box to measure (``stereorig measure/quality/tune``): *params* with the range
    narrowed around the box's direct match (ZNCC of the box along its row over
    min_disparity .. *searched*; with *near*, the coarse pass's disparity in the box, the peak
    within the margin of it), ± 20 % and 16 px, when that match is clear; else *params*.
    A repeated pattern (a checkerboard near the cameras) then has no alias inside the range:
    OpenCV's pair 01 gave a plane 17 % too far over 0-160 px, within 0.3 % over 86-150 px."""
    import cv2

    x, y, w, h = (int(v) for v in roi_rect)
    lo = int(params.min_disparity)
    x0 = max(0, x - int(searched) - lo)

    def grey(img, a, b):
        part = img[y : y + h, a:b]
        return (cv2.cvtColor(part, cv2.COLOR_BGR2GRAY) if part.ndim == 3 else part).astype(np.float32)

    tmpl, strip = grey(left, x, x + w), grey(right, x0, max(x0, x + w - lo))
    if tmpl.size < 64 or float(tmpl.std()) < 2.0 or strip.shape[1] < w + 2 or strip.shape[0] != h:
        return params
    res = cv2.matchTemplate(strip, tmpl, cv2.TM_CCOEFF_NORMED).ravel()
    if near is not None:  # the coarse pass's disparity in the box: the peak near it
        shifts = x - (x0 + np.arange(len(res)))
        res = np.where(np.abs(shifts - near) <= max(BOX_MARGIN_PX, BOX_MARGIN_REL * near), res, -1.0)
    k = int(np.argmax(res))
    if float(res[k]) < BOX_MIN_CORRELATION:
        return params
    d = x - (x0 + k)
    margin = max(BOX_MARGIN_PX, BOX_MARGIN_REL * d)
    bottom = max(lo, int(np.floor(d - margin)))
    return replace(params, min_disparity=bottom, num_disparities=round_disparities(d + margin - bottom))
