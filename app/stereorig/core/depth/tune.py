"""Tuning the matcher with a number (issue 13.5).

SGBM tuners give sliders and no figure. Here the figure is the Depth Quality Tool's, over a box
on a flat, textured target: the fill rate and the subpixel RMS (quality.py). "Tune" searches the
matcher's parameters — block size, the smoothness penalties P1/P2, uniqueness, the speckle filter,
the prefilter cap, the matching scale — by coordinate descent from the current parameters: each
parameter in turn takes each of its values with the others held, and the best stays; twice over.
A candidate counts only if matching one frame fits the live view's time budget (measured here,
on this machine, as the median of two runs).

The score to lower is subpixel RMS × (1 + missing fill / 10 %): 10 % of the box without a
disparity costs as much as doubling the noise. The current parameters are the first candidate,
so the result is never worse than them on this box.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from stereorig.core.depth.matching import Matcher, MatcherParams
from stereorig.core.depth.quality import NOT_FLAT_SUBPIXEL_RMS_PX, QualityError, flat_wall_metrics
from stereorig.core.errors import StereorigError
from stereorig.core.jobs import Progress

DEFAULT_BUDGET_MS = 50.0  # CPU for one frame's match: 2 workers at 30 fps leave ~66 ms, less the rest

# the values each parameter may take (P as multipliers of block size², OpenCV's convention)
GRID = {
    "block_size": (3, 5, 7, 9),
    "penalties": ((8, 32), (4, 32), (8, 64), (16, 96), (2, 16)),
    "uniqueness_ratio": (5, 10, 15),
    "speckle": ((100, 2), (60, 1), (200, 2), (0, 0)),
    "pre_filter_cap": (15, 31, 63),
    "scale": (1.0, 0.5),
}


class TuneError(StereorigError):
    """Tuning cannot start: no texture in the box, or nothing fits the time budget."""


@dataclass(frozen=True)
class TuneCandidate:
    params: MatcherParams
    fill_rate_pct: float
    subpixel_rms_px: float
    ms: float

    @property
    def score(self) -> float:
        return self.subpixel_rms_px * (1.0 + (100.0 - self.fill_rate_pct) / 10.0)

    def as_dict(self) -> dict:
        return {
            "fill_rate_pct": self.fill_rate_pct,
            "subpixel_rms_px": self.subpixel_rms_px,
            "match_ms": self.ms,
            "score": self.score,
        }


@dataclass(frozen=True)
class TuneResult:
    before: TuneCandidate
    after: TuneCandidate
    tried: int
    budget_ms: float

    def as_dict(self) -> dict:
        changed = {
            k: v for k, v in self.after.params.to_dict().items() if self.before.params.to_dict().get(k) != v
        }
        return {
            "before": self.before.as_dict(),
            "after": self.after.as_dict(),
            "changed": changed,
            "matcher": self.after.params.to_dict(),
            "candidates_tried": self.tried,
            "budget_ms": self.budget_ms,
        }


def not_flat_sentence(subpixel_rms_px: float) -> str:
    """What the Depth step's read-out says of a box that is no flat wall (quality.py's judgement:
    subpixel RMS above NOT_FLAT_SUBPIXEL_RMS_PX)."""
    return f"not one flat surface (subpixel RMS {subpixel_rms_px:.2f} px): an edge or two objects in the box?"


def flatness_problem(subpixel_rms_px: float | None) -> str | None:
    """Why Tune refuses a box whose figures describe an edge, not a wall (None: it may tune).
    Tuning there ran ~30 s on the Depth step and applied a "better" matcher for the edge
    (subpixel RMS 5.80 -> 5.42 px): the score means nothing off a flat target."""
    if subpixel_rms_px is None or subpixel_rms_px <= NOT_FLAT_SUBPIXEL_RMS_PX:
        return None
    return f"the box is {not_flat_sentence(subpixel_rms_px)} Tune needs one flat, textured target filling it."


def _variants(p: MatcherParams, key: str):
    for v in GRID[key]:
        try:
            if key == "penalties":
                bs = p.block_size
                yield replace(p, p1=v[0] * bs * bs, p2=v[1] * bs * bs)
            elif key == "speckle":
                yield replace(p, speckle_window_size=v[0], speckle_range=v[1])
            elif key == "block_size":
                # keep the penalties' multipliers when the block changes
                k1 = (p.p1 or 8 * p.block_size**2) / p.block_size**2
                k2 = (p.p2 or 32 * p.block_size**2) / p.block_size**2
                yield replace(p, block_size=v, p1=int(round(k1 * v * v)), p2=int(round(k2 * v * v)))
            else:
                yield replace(p, **{key: v})
        except StereorigError:  # a combination the matcher refuses (e.g. a block size for bm)
            continue


def evaluate(
    params: MatcherParams, rect_left, rect_right, geom, roi_rect, repeats: int = 2
) -> TuneCandidate | None:
    """Match the rectified pair with *params* and score the box; None when the box gets too few
    valid pixels for a plane."""
    m = Matcher(params)
    times = []
    disp = None
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        disp = m.compute(rect_left, rect_right)
        times.append((time.perf_counter() - t) * 1e3)
    try:
        q = flat_wall_metrics(geom, disp, roi_rect)
    except QualityError:
        return None
    return TuneCandidate(params, float(q.fill_rate_pct), float(q.subpixel_rms_px), float(np.median(times)))


def tune_matcher(
    params: MatcherParams, rect_left, rect_right, geom, roi_rect, budget_ms=DEFAULT_BUDGET_MS, sweeps=2
):
    """Job: coordinate descent over GRID from *params* on a flat-wall box (rectified left
    coordinates). Returns a TuneResult. TuneError when the box has no texture to measure with."""
    if params.algorithm != "sgbm":
        params = replace(params, algorithm="sgbm")  # the penalties and the modes are SGBM's
    start = evaluate(params, rect_left, rect_right, geom, roi_rect)
    if start is None:
        raise TuneError(
            "the box has too few valid disparities to tune on: put it on a flat, textured target "
            "(a wall with a printed pattern, a board) that fills it"
        )
    problem = flatness_problem(start.subpixel_rms_px)
    if problem:
        raise TuneError(problem)
    best, tried, seen = start, 1, {start.params}
    keys = list(GRID)
    total = sweeps * len(keys)
    for s in range(sweeps):
        moved = False
        for k, key in enumerate(keys):
            yield Progress("tune", (s * len(keys) + k) / total, f"tuning {key.replace('_', ' ')}")
            for cand in _variants(best.params, key):
                if cand in seen:
                    continue
                seen.add(cand)
                c = evaluate(cand, rect_left, rect_right, geom, roi_rect)
                tried += 1
                if c is not None and c.ms <= budget_ms and c.score < best.score * 0.995:
                    best, moved = c, True
        if not moved:
            break
    yield Progress("tune", 1.0, f"subpixel RMS {start.subpixel_rms_px:.3f} → {best.subpixel_rms_px:.3f} px")
    return TuneResult(start, best, tried, float(budget_ms))
