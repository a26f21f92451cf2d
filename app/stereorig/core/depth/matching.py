"""Stereo matching: StereoSGBM (its modes) and StereoBM behind one validated parameter object,
with an optional 3x3 Gaussian prefilter, a left-right consistency check, speckle removal and
hole filling, padding so that the leftmost columns are matched too, and a colour-weighted
median near depth edges (edgemedian.py). Output: float32 disparity in pixels of the rectified
left view, NaN = invalid."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_text
from stereorig.core.depth.edgemedian import edge_targets, weighted_median
from stereorig.core.errors import FormatError, MatcherError
from stereorig.core.resources import load_json_resource

SGBM_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}

# What each parameter does, in the technician's words (used by --help and tooltips).
PARAM_HELP = {
    "algorithm": "sgbm (semi-global, smooth and dense) or bm (block matching, fastest, sparser)",
    "mode": "SGBM variant: sgbm (5 paths), hh (8 paths, best, slowest), 3way (fast), hh4",
    "min_disparity": "smallest disparity searched, in pixels (0 for parallel cameras)",
    "num_disparities": "how many disparities are searched (multiple of 16); sets the nearest "
    "distance that can be measured: Z_min = f*B/(min+num)",
    "block_size": "side of the matched window in pixels (odd); larger is smoother, smaller keeps detail",
    "p1": "penalty for a disparity change of 1 between neighbours (0 = 8*block_size^2)",
    "p2": "penalty for larger disparity jumps (0 = 32*block_size^2); larger is smoother",
    "disp12_max_diff": "OpenCV's internal left-right check tolerance in pixels (-1 = off)",
    "pre_filter_cap": "clips the image gradient used for matching (1..63)",
    "uniqueness_ratio": "percent by which the best match must beat the second best (0..100)",
    "speckle_window_size": "regions smaller than this many pixels are removed as speckles (0 = off)",
    "speckle_range": "disparity variation allowed inside one region, in pixels",
    "gaussian_prefilter": "smooth both images with a 3x3 Gaussian before matching",
    "lr_check": "match right-to-left too and drop pixels where both disagree (occlusions)",
    "lr_tolerance": "allowed left-right disagreement in pixels",
    "fill_holes": "fill invalid pixels from the farther neighbour on the same row (dense map)",
    "pad_border": "also match the leftmost columns (the images are padded; without it the first "
    "min+num disparities columns stay invalid)",
    "edge_median": "near depth edges, replace each disparity by the median of its neighbours' disparities, "
    "weighted by colour likeness in the left image (edges follow the image; slower, for stills)",
    "scale": "match at this fraction of the resolution (0.5 doubles the speed at 1280x720)",
    "auto_range": "pick the disparities searched from the scene (a coarse pass over a still pair; live, "
    "the last frames: grows at once when something comes closer, shrinks slowly); min_disparity stays "
    "the bottom, num_disparities is only where the live range starts",
}

# The limits of each parameter a control offers: minimum, maximum, step (the GUI's matcher panel
# reads them here, so that they are declared once). The block size's depend on the algorithm.
BLOCK_SIZE_LIMITS = {"sgbm": (1, 11), "bm": (5, 255)}  # odd sizes only
PARAM_RANGES = {
    "min_disparity": (-128, 256, 1),
    "num_disparities": (16, 512, 16),
    "block_size": (1, 255, 2),  # the union of BLOCK_SIZE_LIMITS
    "p1": (0, 100000, 10),
    "p2": (0, 400000, 10),
    "disp12_max_diff": (-1, 64, 1),
    "pre_filter_cap": (1, 63, 1),
    "uniqueness_ratio": (0, 100, 1),
    "speckle_window_size": (0, 1000, 10),
    "speckle_range": (0, 64, 1),
    "lr_tolerance": (0.0, 16.0, 0.1),
    "scale": (0.1, 1.0, 0.1),
}


@dataclass(frozen=True)
class MatcherParams:
    algorithm: str = "sgbm"
    mode: str = "3way"
    min_disparity: int = 0
    num_disparities: int = 64
    block_size: int = 5
    p1: int = 0
    p2: int = 0
    disp12_max_diff: int = 1
    pre_filter_cap: int = 31
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    gaussian_prefilter: bool = False
    lr_check: bool = False
    lr_tolerance: float = 1.0
    fill_holes: bool = False
    scale: float = 1.0
    pad_border: bool = False
    edge_median: bool = False
    auto_range: bool = True  # search_range.py: the range follows the scene

    def __post_init__(self):
        self.validate()

    def validate(self):
        def bad(msg):
            raise MatcherError(msg)

        if self.algorithm not in ("sgbm", "bm"):
            bad(f"unknown matcher '{self.algorithm}' (use sgbm or bm)")
        if self.mode not in SGBM_MODES:
            bad(f"unknown SGBM mode '{self.mode}' (use {', '.join(SGBM_MODES)})")
        if self.num_disparities < 16 or self.num_disparities % 16:
            bad(f"the number of disparities must be a positive multiple of 16, not {self.num_disparities}")
        if self.block_size % 2 == 0 or self.block_size < 1:
            bad(f"the block size must be odd, not {self.block_size}")
        lo, hi = BLOCK_SIZE_LIMITS.get(self.algorithm, (1, 255))
        if not lo <= self.block_size <= hi:
            who = "block matching" if self.algorithm == "bm" else "SGBM"
            bad(f"{who} needs a block size between {lo} and {hi}")
        if self.p1 < 0 or self.p2 < 0 or (self.p2 and self.p2 <= self.p1):
            bad("the smoothness penalties must satisfy 0 <= P1 < P2")
        if not 1 <= self.pre_filter_cap <= 63:
            bad("the prefilter cap must be between 1 and 63")
        if not 0 <= self.uniqueness_ratio <= 100:
            bad("the uniqueness ratio is a percentage between 0 and 100")
        if self.speckle_window_size < 0 or self.speckle_range < 0:
            bad("speckle settings cannot be negative")
        if not 0.1 <= self.scale <= 1.0:
            bad("the matching scale must be between 0.1 and 1")
        if self.lr_tolerance < 0:
            bad("the left-right tolerance cannot be negative")

    @property
    def max_disparity(self) -> int:
        return self.min_disparity + self.num_disparities

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> MatcherParams:
        known = {f.name: f.type for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise MatcherError(f"unknown matcher parameter(s): {', '.join(unknown)}")
        defaults = cls()
        kw = {}
        for k, v in data.items():
            ref = getattr(defaults, k)
            try:
                kw[k] = type(ref)(v) if not isinstance(ref, bool) else _as_bool(v)
            except (TypeError, ValueError):
                raise MatcherError(f"matcher parameter {k} has a bad value {v!r}") from None
        return cls(**kw)

    def save(self, path: str | Path):
        atomic_write_text(path, json.dumps({"version": 1, "matcher": self.to_dict()}, indent=2))

    @classmethod
    def load(cls, path: str | Path) -> MatcherParams:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise FormatError(f"cannot read matcher settings from {path}: {e}") from None
        if not isinstance(data, dict) or not isinstance(data.get("matcher"), dict):
            raise FormatError(f"{path} is not a stereorig matcher settings file")
        return cls.from_dict(data["matcher"])


def _as_bool(v) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, str) and v.lower() in ("true", "false", "1", "0", "yes", "no"):
        return v.lower() in ("true", "1", "yes")
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    raise ValueError(v)


def presets() -> dict[str, dict]:
    return load_json_resource("presets", "matcher.json")["presets"]


def preset(name: str, **overrides) -> MatcherParams:
    """fast / balanced / quality, with any parameter overridden."""
    table = presets()
    if name not in table:
        raise MatcherError(f"unknown preset '{name}' (use {', '.join(table)})")
    return MatcherParams.from_dict({**table[name], **overrides})


def round_disparities(n: float) -> int:
    return max(16, int(np.ceil(n / 16.0)) * 16)


class Matcher:
    """Builds the OpenCV matchers once; ``compute`` takes a rectified pair (grey or BGR)."""

    def __init__(self, params: MatcherParams | None = None):
        self.params = params or MatcherParams()
        p = self.params
        self._work = (
            p
            if p.scale == 1.0
            else replace(
                p,
                min_disparity=int(round(p.min_disparity * p.scale)),
                num_disparities=round_disparities(p.num_disparities * p.scale),
                block_size=max(3 if p.algorithm == "sgbm" else 5, p.block_size | 1),
            )
        )
        self._left = self._make(self._work)
        self._right = self._make(self._work) if p.lr_check else None

    @staticmethod
    def _make(p: MatcherParams):
        if p.algorithm == "bm":
            m = cv2.StereoBM_create(p.num_disparities, p.block_size)
            m.setMinDisparity(p.min_disparity)
            m.setPreFilterCap(p.pre_filter_cap)
            m.setUniquenessRatio(p.uniqueness_ratio)
            m.setSpeckleWindowSize(p.speckle_window_size)
            m.setSpeckleRange(p.speckle_range * 16)
            m.setDisp12MaxDiff(p.disp12_max_diff)
            m.setTextureThreshold(10)
            return m
        bs = p.block_size
        return cv2.StereoSGBM_create(
            minDisparity=p.min_disparity,
            numDisparities=p.num_disparities,
            blockSize=bs,
            P1=p.p1 or 8 * bs * bs,
            P2=p.p2 or 32 * bs * bs,
            disp12MaxDiff=p.disp12_max_diff,
            preFilterCap=p.pre_filter_cap,
            uniquenessRatio=p.uniqueness_ratio,
            speckleWindowSize=p.speckle_window_size,
            speckleRange=p.speckle_range,
            mode=SGBM_MODES[p.mode],
        )

    def work_size(self, size: tuple[int, int]) -> tuple[int, int]:
        """The (width, height) matched for views of *size*: *size* times the scale."""
        s = self.params.scale
        if s == 1.0:
            return tuple(size)
        return (max(16, int(round(size[0] * s))), max(16, int(round(size[1] * s))))

    def compute(
        self,
        left: np.ndarray,
        right: np.ndarray,
        timings: dict | None = None,
        native: dict | None = None,
        full_size: tuple[int, int] | None = None,
    ) -> np.ndarray:
        """Float32 disparity (pixels, rectified left view, full input size); NaN where invalid.
        If *timings* is given, 'match' and 'filter' milliseconds are stored in it. If *native* is
        given, native['disparity'] is the disparity at the matched resolution (in full-size
        pixels): the result is its nearest-neighbour enlargement, so whatever is done pixel by
        pixel (colouring) can be done on it, at a quarter of the cost for scale 0.5.
        *full_size* (width, height): the views are already at ``work_size(full_size)`` (the
        live loop rectifies straight to it) and the result is for views of *full_size*."""
        t0 = time.perf_counter()
        p, w = self.params, self._work
        gl, gr = _grey(left), _grey(right)
        if gl.shape != gr.shape:
            raise MatcherError("the left and right images differ in size")
        full = gl.shape if full_size is None else (full_size[1], full_size[0])
        guide = left if p.edge_median else None  # colour, unfiltered
        if full_size is not None:
            if (gl.shape[1], gl.shape[0]) != self.work_size(full_size):
                raise MatcherError(
                    f"the views are {gl.shape[1]}x{gl.shape[0]}, not the matched size "
                    f"{self.work_size(full_size)} of {full_size}"
                )
        elif p.scale != 1.0:
            size = self.work_size((full[1], full[0]))
            gl = cv2.resize(gl, size, interpolation=cv2.INTER_AREA)
            gr = cv2.resize(gr, size, interpolation=cv2.INTER_AREA)
            if guide is not None:
                guide = cv2.resize(guide, size, interpolation=cv2.INTER_AREA)
        if p.gaussian_prefilter:
            gl = cv2.GaussianBlur(gl, (3, 3), 0)
            gr = cv2.GaussianBlur(gr, (3, 3), 0)
        # OpenCV leaves the first max_disparity columns invalid (their whole search range is not in
        # the image): padding both images on the left by that much lets them be matched.
        pad = max(0, w.max_disparity) if p.pad_border else 0
        check_matcher_memory(gl.shape[1] + pad, gl.shape[0], w.num_disparities, p)
        raw = _padded(self._left, gl, gr, pad)
        if self._right is not None:
            rraw = _padded(self._right, cv2.flip(gr, 1), cv2.flip(gl, 1), pad)
        else:
            rraw = None
        t1 = time.perf_counter()
        disp = _to_float(raw, w.min_disparity)
        if rraw is not None:
            dr = cv2.flip(_to_float(rraw, w.min_disparity), 1)
            disp = lr_check(disp, dr, p.lr_tolerance * (w.num_disparities / p.num_disparities))
        if p.fill_holes:
            disp = fill_holes(disp)
        if guide is not None:
            disp = weighted_median(
                disp, guide, edge_targets(disp), w.min_disparity, w.num_disparities
            ).astype(np.float32)
        if gl.shape != full:
            disp *= np.float32(full[1] / gl.shape[1])  # before enlarging: a quarter of the pixels
            if native is not None:
                native["disparity"] = disp
            disp = cv2.resize(disp, (full[1], full[0]), interpolation=cv2.INTER_NEAREST)
        elif native is not None:
            native["disparity"] = disp
        if timings is not None:
            timings["match"] = (t1 - t0) * 1e3
            timings["filter"] = (time.perf_counter() - t1) * 1e3
        return disp


def _padded(matcher, a: np.ndarray, b: np.ndarray, pad: int) -> np.ndarray:
    if not pad:
        return matcher.compute(a, b)
    a = cv2.copyMakeBorder(a, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
    b = cv2.copyMakeBorder(b, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
    return matcher.compute(a, b)[:, pad:]


def _grey(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return img


def _to_float(raw: np.ndarray, min_disp: int) -> np.ndarray:
    d = raw.astype(np.float32)
    d *= np.float32(1.0 / 16.0)
    d[raw < min_disp * 16] = np.nan
    return d


def lr_check(dl: np.ndarray, dr: np.ndarray, tol: float = 1.0) -> np.ndarray:
    """Invalidate left disparities whose right-view counterpart disagrees by more than tol."""
    h, w = dl.shape
    xs = np.arange(w, dtype=np.float32)[None, :]
    valid = np.isfinite(dl)
    xr = np.rint(xs - np.where(valid, dl, 0)).astype(np.int32)
    inside = valid & (xr >= 0) & (xr < w)
    xr = np.clip(xr, 0, w - 1)
    back = np.take_along_axis(dr, xr, axis=1)
    ok = inside & np.isfinite(back) & (np.abs(back - dl) <= tol)
    out = dl.copy()
    out[~ok] = np.nan
    return out


def fill_holes(d: np.ndarray) -> np.ndarray:
    """Fill each invalid pixel with the smaller (farther) of the nearest valid disparities to its
    left and right on the same row; rows with no valid pixel stay invalid."""
    valid = np.isfinite(d)
    h, w = d.shape
    cols = np.arange(w)[None, :]
    left_idx = np.where(valid, cols, -1)
    np.maximum.accumulate(left_idx, axis=1, out=left_idx)
    right_idx = np.where(valid, cols, w)
    right_idx = np.minimum.accumulate(right_idx[:, ::-1], axis=1)[:, ::-1]
    lv = np.take_along_axis(d, np.clip(left_idx, 0, w - 1), axis=1)
    lv[left_idx < 0] = np.nan
    rv = np.take_along_axis(d, np.clip(right_idx, 0, w - 1), axis=1)
    rv[right_idx >= w] = np.nan
    filled = np.fmin(lv, rv)
    return np.where(valid, d, filled).astype(np.float32)


def bad_pixel_rate(disp: np.ndarray, gt: np.ndarray, mask: np.ndarray, threshold: float = 2.0) -> float:
    """Percent of masked pixels whose disparity is off by more than *threshold* (invalid counts
    as bad, as in Middlebury's evaluation of dense results)."""
    m = mask & np.isfinite(gt)
    err = np.abs(np.where(np.isfinite(disp), disp, np.inf) - gt)
    return float(100.0 * np.count_nonzero(err[m] > threshold) / max(1, np.count_nonzero(m)))


def matcher_bytes(width: int, height: int, num_disparities: int, params) -> int:
    """About how much memory SGBM needs: its cost volume holds a 16-bit cost per pixel and
    disparity (the full modes, sgbm and hh, a second one for the aggregation); block matching and
    3way keep a few rows only."""
    if params.algorithm != "sgbm" or params.mode in ("3way", "hh4"):
        return 64 * width * num_disparities + 32 * width * height
    return 2 * 2 * width * height * num_disparities


SMALL_MATCHER_BYTES = 256 * 2**20  # a 1280x720 frame with 256 disparities in a full mode: 0.9 GB


def check_matcher_memory(width: int, height: int, num_disparities: int, params, available: int | None = None):
    """MatcherError, before OpenCV tries, when the matcher would need more memory than there is
    (a 30000x30000 image made SGBM ask for 18 EB and end in a traceback). Below
    SMALL_MATCHER_BYTES the system is not asked (the live loop matches 30 frames a second, and
    reading the free memory took a worker ~0.25 ms each time)."""
    need = matcher_bytes(width, height, num_disparities, params)
    if available is None and need < SMALL_MATCHER_BYTES:
        return
    if available is None:
        try:
            import psutil

            available = int(psutil.virtual_memory().available)
        except Exception:  # no way to tell: let OpenCV try
            return
    if need > 0.8 * available:
        raise MatcherError(
            f"matching {width}x{height} with {num_disparities} disparities ({params.mode}) would need "
            f"{need / 2**30:.1f} GB of memory and {available / 2**30:.1f} GB are free: use the 3way mode, "
            "scale 0.5 or fewer disparities"
        )
