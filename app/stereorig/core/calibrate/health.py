"""Rig health: does the calibration still fit the rig? Rigs get knocked and webcams sag on
their clips; a calibration that no longer fits shows as a vertical mismatch between the
rectified views. Natural features (ORB, cross-checked) are matched between the rectified
pair, each match refined to sub-pixel by a small ZNCC search, and a robust fit of their
vertical mismatch dy = t + a·(x − cx) + b·(y − cy) gives the signed median mismatch and the
rotation change it implies: pitch ≈ atan(t / f), roll ≈ −atan(a). A yaw change moves matches
along the rows, not across them: it changes depth, not dy, and needs a known distance (a
range-check row) to be seen."""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_text
from stereorig.core.colour import to_gray
from stereorig.core.errors import StereorigError
from stereorig.core.rectification import RectifyMaps
from stereorig.core.text import signed

MIN_MATCHES = 30  # fewer: the scene lacks texture, no verdict
FITS_PX = 0.5  # |vertical error| up to this: the calibration still fits
MOVED_PX = 1.0  # beyond this: the rig has moved


class HealthError(StereorigError):
    """The check cannot be made (too few feature matches)."""


@dataclass(frozen=True)
class HealthReport:
    vertical_error_px: float  # signed median of y_right - y_left after rectification
    matches: int
    roll_deg: float
    pitch_deg: float
    verdict: str
    # the calibration checked (not stored): a reading is only ever recorded as its history
    calibration: object = field(default=None, compare=False, repr=False)

    def as_dict(self) -> dict:
        return {
            "vertical_error_px": self.vertical_error_px,
            "matches": self.matches,
            "rotation_change_deg": {"roll": self.roll_deg, "pitch": self.pitch_deg, "yaw": None},
            "yaw_note": "a yaw change moves matches along the rows: it needs a known distance",
            "verdict": self.verdict,
        }


def _refine(gl, gr, pl, pr, half: int = 5, search: int = 2):
    """Sub-pixel position in the right view of each match: ZNCC of the left patch over a
    (2·search+1)² neighbourhood, then a parabola through the peak in x and in y."""
    h, w = gl.shape
    out, keep = [], []
    r = half + search
    for i, ((xl, yl), (xr, yr)) in enumerate(zip(np.rint(pl).astype(int), np.rint(pr).astype(int))):
        if not (r <= xl < w - r and r <= yl < h - r and r <= xr < w - r and r <= yr < h - r):
            continue
        tmpl = gl[yl - half : yl + half + 1, xl - half : xl + half + 1]
        if float(tmpl.std()) < 2.0:
            continue
        region = gr[yr - r : yr + r + 1, xr - r : xr + r + 1]
        res = cv2.matchTemplate(region, tmpl, cv2.TM_CCOEFF_NORMED)
        _, peak, _, (px, py) = cv2.minMaxLoc(res)
        if peak < 0.8 or not (0 < px < res.shape[1] - 1 and 0 < py < res.shape[0] - 1):
            continue

        def vertex(a, b, c):
            d = a - 2 * b + c
            return 0.0 if d >= 0 else 0.5 * (a - c) / d

        sx = vertex(res[py, px - 1], res[py, px], res[py, px + 1])
        sy = vertex(res[py - 1, px], res[py, px], res[py + 1, px])
        out.append((xr - search + px + sx, yr - search + py + sy))
        keep.append(i)
    return np.asarray(out, float).reshape(-1, 2), np.asarray(keep, int)


def tukey_plane_fit(x, y, dy, k0: float = 3.0, k_min: float = 1.0, iters: int = 10):
    """Tukey-biweight fit of dy = t + a x + b y, the cut-off k re-estimated from the residuals
    (3 MADs, at least *k_min*). Returns ((t, a, b), inlier mask, final k) or None."""
    A = np.stack([np.ones_like(x), x, y], 1)
    p = np.array([np.median(dy), 0.0, 0.0])
    k = k0
    inl = np.ones(len(dy), bool)
    for _ in range(iters):
        r = dy - A @ p
        wts = np.where(np.abs(r) < k, (1 - (r / k) ** 2) ** 2, 0.0)
        if wts.sum() < 8:
            return None
        Aw = A * wts[:, None]
        try:
            p = np.linalg.solve(Aw.T @ A, Aw.T @ dy)
        except np.linalg.LinAlgError:
            return None
        inl = wts > 0
        k = max(k_min, 3.0 * 1.4826 * float(np.median(np.abs(r[inl]))))
    return (float(p[0]), float(p[1]), float(p[2])), inl, k


def rectified_matches(
    calib,
    left: np.ndarray,
    right: np.ndarray,
    maps: RectifyMaps | None = None,
    max_matches: int | None = None,
):
    """Natural feature matches between the rectified views of a raw pair: (left, right) points
    (N, 2) in rectified pixels, the right ones refined to sub-pixel. *max_matches*: refine only
    that many, drawn evenly from all (the refinement is the check's main cost). Raises
    HealthError when the scene has too few."""
    size = (left.shape[1], left.shape[0])
    if tuple(calib.image_size) != size:
        raise HealthError(
            f"the images are {size[0]}x{size[1]} but the calibration is for "
            f"{calib.image_size[0]}x{calib.image_size[1]}: use the cameras' calibrated resolution"
        )
    maps = maps or RectifyMaps.from_calibration(calib)
    rl, rr = maps.rectify(to_gray(left), to_gray(right))
    # ~half the features end as refined matches; the live cap needs fewer (ORB and the matching
    # of 3000 features cost as much as the refinement)
    nfeatures = 3000 if max_matches is None else int(min(3000, max(500, 2.5 * max_matches)))
    orb = cv2.ORB_create(nfeatures=nfeatures, fastThreshold=10)
    kl, dl = orb.detectAndCompute(rl, None)
    kr, dr = orb.detectAndCompute(rr, None)
    n = 0
    if dl is not None and dr is not None and len(kl) >= 8 and len(kr) >= 8:
        m = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(dl, dr)
        pl = np.float32([kl[x.queryIdx].pt for x in m]).reshape(-1, 2)
        pr = np.float32([kr[x.trainIdx].pt for x in m]).reshape(-1, 2)
        # rectified stereo: matches lie on (nearly) the same row, right of nothing
        ok = (pl[:, 0] - pr[:, 0] > -2) & (np.abs(pl[:, 1] - pr[:, 1]) < 0.05 * size[1] + 3)
        pl, pr = pl[ok], pr[ok]
        if max_matches is not None and len(pl) > max_matches:
            pick = np.random.default_rng(0).choice(len(pl), max_matches, replace=False)
            pick.sort()
            pl, pr = pl[pick], pr[pick]
        pr_ref, keep = _refine(rl.astype(np.float32), rr.astype(np.float32), pl, pr)
        pl = pl[keep]
        n = len(pl)
    if n < MIN_MATCHES:
        raise HealthError(
            f"only {n} feature matches between the rectified views (at least {MIN_MATCHES} needed): "
            "point the rig at a scene with texture (not a blank wall) and check again"
        )
    return pl, pr_ref


def check_health(
    calib,
    left: np.ndarray,
    right: np.ndarray,
    maps: RectifyMaps | None = None,
    max_matches: int | None = None,
) -> HealthReport:
    """Check that *calib* still fits the rig that took the raw pair (left, right). Raises
    HealthError when the scene has too few feature matches to judge. *max_matches*: see
    rectified_matches (the live monitors' cap)."""
    maps = maps or RectifyMaps.from_calibration(calib)
    pl, pr_ref = rectified_matches(calib, left, right, maps, max_matches)
    g = maps.geometry
    f = g.focal_px
    cx, cy = -g.Q[0, 3], -g.Q[1, 3]
    dy = pr_ref[:, 1] - pl[:, 1]
    fit = tukey_plane_fit(pl[:, 0] - cx, pl[:, 1] - cy, dy, k0=2.0, k_min=0.3)
    if fit is None:
        raise HealthError(
            "the feature matches do not agree on a vertical mismatch: check again on a still scene"
        )
    (t, a, _), inl, _ = fit
    v = float(np.median(dy[inl]))
    pitch = math.degrees(math.atan2(t, f))
    roll = -math.degrees(math.atan(a))  # + = the right camera turned clockwise (as the Align gauge)
    if abs(v) <= FITS_PX:
        verdict = f"calibration still fits: {signed(v, 2)} px"
    elif abs(v) <= MOVED_PX:
        verdict = f"the calibration fits loosely: {signed(v, 2)} px (good up to {FITS_PX} px); watch it"
    else:
        verdict = f"the rig has moved: {signed(v, 2)} px — recalibrate or re-estimate the rotation"
    return HealthReport(v, int(inl.sum()), roll, pitch, verdict, calib)


class HealthMonitor:
    """Consumer for the live loop: the health check of a frame at most every *period_s*
    (between checks it returns the last reading). A reading is a HealthReport or the sentence
    why there is none; None without a calibration for the frame's image size. Thread-safe."""

    # the live line refines this many matches (from 2.5x as many ORB features): the median
    # mismatch of ~330 is within 0.02 px of that of all ~1400 on the synthetic rig, for a half to
    # a third of the CPU (a check of all took 160-300 ms of CPU at 640x360 and 1280x720: 11-13 %
    # of a core every 2 s on the Depth step, beside the depth workers)
    MAX_MATCHES = 400

    def __init__(self, period_s: float = 1.0, clock=time.monotonic):
        self.period_s = period_s
        self._clock = clock
        self._lock = threading.Lock()
        self._calib = self._maps = self._reading = None
        self._t = -1e9

    def set_calibration(self, calib):
        with self._lock:
            self._calib, self._maps, self._reading, self._t = calib, None, None, -1e9

    @property
    def reading(self):
        return self._reading

    def __call__(self, frame):
        with self._lock:
            calib, maps = self._calib, self._maps
            if calib is None or tuple(calib.image_size) != (frame.left.shape[1], frame.left.shape[0]):
                return None
            if self._clock() - self._t < self.period_s:
                return self._reading
        if maps is None:
            maps = RectifyMaps.from_calibration(calib)
        try:
            reading = check_health(calib, frame.left, frame.right, maps, self.MAX_MATCHES)
        except HealthError as e:
            reading = str(e)
        with self._lock:
            if self._calib is calib:
                self._maps, self._reading, self._t = maps, reading, self._clock()
        return reading


HISTORY_SUFFIX = ".health.json"


def history_path(calib_path) -> Path:
    p = Path(calib_path)
    return p.with_name(p.stem + HISTORY_SUFFIX)


def _entries(calib_path) -> list[dict]:
    """Every entry of the history beside *calib_path* (checks and versions); [] when damaged."""
    path = history_path(calib_path)
    try:
        history = json.loads(path.read_text(encoding="utf-8")) if path.exists() else []
    except (OSError, ValueError):
        return []
    if not isinstance(history, list):
        return []
    return [
        h
        for h in history
        if isinstance(h, dict)
        and (isinstance(h.get("vertical_error_px"), (int, float)) or isinstance(h.get("version"), dict))
    ]


def read_history(calib_path) -> list[dict]:
    """The stored checks of the calibration at *calib_path* (oldest first); [] when there are
    none or the history is damaged."""
    return [h for h in _entries(calib_path) if isinstance(h.get("vertical_error_px"), (int, float))]


def read_versions(calib_path) -> list[dict]:
    """The versions recorded in the history (append_version), oldest first."""
    return [h for h in _entries(calib_path) if isinstance(h.get("version"), dict)]


def append_version(calib_path, diff, when: float | None = None) -> list[dict]:
    """Record in the history of the calibration at *calib_path* (a version derived from another:
    re-estimated, range-corrected) what changed against the one it came from (*diff*: a
    core.calibrate.diff.CalibrationDiff, the original as its A): the history then starts with
    why this version exists. Returns the whole history, checks and versions."""
    path = history_path(calib_path)
    history = _entries(calib_path)
    d = diff.as_dict()
    entry = {
        "time": float(time.time() if when is None else when),
        "version": {
            "from": diff.a_name,
            "rotation_change_deg": {k: v["change"] for k, v in d["rotation_change_deg"].items()},
            "baseline_change_mm": d["baseline_change_mm"]["change"],
            "verdict": diff.verdict,
        },
    }
    history.append(entry)
    atomic_write_text(path, json.dumps(history, indent=1) + "\n")
    return history


def append_history(calib_path, report: HealthReport, when: float | None = None) -> list[dict]:
    """Store a check beside the calibration (CALIB.health.json: a list of time and values,
    written atomically); returns the whole history. A damaged history is started again."""

    path = history_path(calib_path)
    history = _entries(calib_path)  # the versions recorded stay too
    entry = {"time": float(time.time() if when is None else when), **report.as_dict()}
    entry.pop("yaw_note", None)
    history.append(entry)
    atomic_write_text(path, json.dumps(history, indent=1) + "\n")
    return [h for h in history if isinstance(h.get("vertical_error_px"), (int, float))]
