"""Cross-validation in depth terms (mrcal's idea: two independent calibrations should differ by
about their combined uncertainty). The used pairs are split into two interleaved halves (pairs
0, 2, 4, … and 1, 3, 5, …), each half is calibrated with the same options, and the two
calibrations are compared where it matters: the same raw pixel pair, triangulated through each,
gives depths this far apart (% of the distance, RMS over a grid across the shared view) at
1–4 m and at the working distance.

The prediction comes from the calibrations' covariances (:mod:`covariance`): two independent
calibrations differ by σ = √(σa² + σb²) of their depth σs. A difference far larger than that
(over 3 × and 0.05 %) is a board that flexed, a camera that moved, or a lens the model does not
fit: errors the residuals of one capture cannot show.

Interleaved halves see the same mix of the capture, so a camera knocked half-way through shows
in both alike; the chronological split (first half against second half) is computed too, and
it is the one that catches a rig that moved during capture."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from stereorig.core.calibrate.calibration import CalibOptions, CalibrationResult, _scaled, calibrate
from stereorig.core.calibrate.covariance import (
    calibration_covariance,
    covariance_from,
    depth_sigma_pct,
    project_both,
    rig_information,
    triangulate_depth,
    view_rays,
)
from stereorig.core.errors import CalibrationError
from stereorig.core.jobs import Progress

DISTANCES_M = (1.0, 2.0, 3.0, 4.0)
MIN_PAIRS = 10  # fewer: two halves of under 5 pairs each say nothing
FAR_RATIO = 3.0  # a difference this many predicted σ is "far larger than predicted"
FAR_FLOOR_PCT = 0.05  # ... and at least this large (in % of the distance) to be worth a word
MIN_DISPARITY_PX = 2.0  # a distance with less disparity than this is beyond the rig's range
MAX_SIGMA_PCT = 10.0  # ... or with a depth σ this large


@dataclass(frozen=True)
class CrossValidation:
    halves: tuple[int, int]
    distances_m: tuple[float, ...]
    depth_difference_pct: tuple[float, ...]  # interleaved halves, RMS over the view
    predicted_sigma_pct: tuple[float, ...]  # of that difference, from the full calibration's std
    chronological_pct: tuple[float, ...]  # first half against second half
    full_sigma_pct: tuple[float, ...]  # the full calibration's own depth σ, from its covariance
    # (predicted_sigma_pct comes from the two halves' own covariances: √(σa² + σb²))
    working_distance_m: float | None = None
    verdict: str = ""
    consistent: bool = True
    chronological_sigma_pct: tuple[float, ...] = ()  # of the first/second difference, alike

    def ratio(self) -> float:
        """The largest measured/predicted ratio over the distances in range (either split)."""
        chrono_sigma = self.chronological_sigma_pct or self.predicted_sigma_pct
        r = [
            m / p
            for meas, pred in (
                (self.depth_difference_pct, self.predicted_sigma_pct),
                (self.chronological_pct, chrono_sigma),
            )
            for m, p in zip(meas, pred)
            if np.isfinite(p) and p > 0 and np.isfinite(m)
        ]
        return float(max(r))

    def as_dict(self) -> dict:
        key = [f"{z:.1f}" if abs(z - round(z, 1)) < 1e-9 else f"{z:.4g}" for z in self.distances_m]
        out = {
            "halves": list(self.halves),
            # null: beyond the rig's range (see cross_validate)
            "depth_difference_pct": dict(zip(key, _nulls(self.depth_difference_pct))),
            "predicted_sigma_pct": dict(zip(key, _nulls(self.predicted_sigma_pct))),
            "chronological_difference_pct": dict(zip(key, _nulls(self.chronological_pct))),
            "chronological_sigma_pct": dict(zip(key, _nulls(self.chronological_sigma_pct))),
            "full_calibration_sigma_pct": dict(zip(key, _nulls(self.full_sigma_pct))),
            "consistent": self.consistent,
            "verdict": self.verdict,
        }
        if self.working_distance_m is not None:
            out["working_distance_m"] = self.working_distance_m
        return out


def depth_difference_pct(a, b, z_m: float) -> float:
    """RMS relative difference (%) of the depths that calibrations *a* and *b* give to the same
    raw pixel pairs: points at depth *z_m* seen through *a*, triangulated through *b*, and the
    other way round."""
    diffs = []
    for src, dst in ((a, b), (b, a)):
        pts = view_rays(src) * (1000.0 * z_m)
        pl, pr, inside = project_both(src, pts)
        if inside.sum() < 4:
            continue
        z = triangulate_depth(dst, pl[inside], pr[inside])
        diffs.append(z / (1000.0 * z_m) - 1.0)
    if not diffs:
        return float("nan")
    d = np.concatenate(diffs)
    return float(100.0 * np.sqrt(np.mean(d**2)))


def board_distance_m(result: CalibrationResult) -> float:
    """The median distance of the board over the used pairs (m, in the board's units / 1000)."""
    return float(np.median([np.linalg.norm(t) for t in result.tvecs])) / 1000.0 if result.tvecs else 1.0


def _nulls(vals):
    return [None if not np.isfinite(v) else float(v) for v in vals]


def _halves(indices):
    inter = (indices[0::2], indices[1::2])
    k = len(indices) // 2
    chrono = (indices[:k], indices[k:])
    return inter, chrono


def calibrate_halves(result: CalibrationResult, options: CalibOptions | None = None):
    """Job: calibrate the interleaved halves and the first and second half of *result*'s
    pairs with *options* (by default the result's own: halves solved with another lens model
    would disagree for that reason alone). Returns the four CalibrationResults. Raises
    CalibrationError, with what to do, when there are too few pairs or a half fails."""
    options = options or CalibOptions.of(result.calibration)
    used = list(result.calibration.pairs_used)
    if len(used) < MIN_PAIRS:
        raise CalibrationError(
            f"cross-validation needs at least {MIN_PAIRS} pairs for two halves; this calibration used "
            f"{len(used)}: capture {MIN_PAIRS - len(used)} more"
        )
    obs = result.observations
    (ia, ib), (ca, cb) = _halves(used)
    results = []
    for k, keep in enumerate((ia, ib, ca, cb)):
        name = ("the even pairs", "the odd pairs", "the first half", "the second half")[k]
        yield Progress("cross-validation", 0.05 + 0.22 * k, f"cross-validation: calibrating {name}")
        drop = frozenset(set(p.index for p in obs.pairs) - set(keep))
        try:
            job = calibrate(obs, replace(options, exclude=drop), advise=False)
            res = yield from _scaled(job, 0.05 + 0.22 * k, 0.27 + 0.22 * k)
        except CalibrationError as e:
            raise CalibrationError(f"cross-validation: {name} could not be calibrated ({e})") from None
        results.append(res)
    return tuple(results)


def cross_validate(result: CalibrationResult, options: CalibOptions | None = None, working_distance_m=None):
    """Job: calibrate_halves, then compare_halves. Returns a CrossValidation."""
    halves = yield from calibrate_halves(result, options)
    out = compare_halves(result, halves, working_distance_m)
    yield Progress("cross-validation", 1.0, "cross-validation done")
    return out


def compare_halves(result: CalibrationResult, results, working_distance_m=None) -> CrossValidation:
    """How far apart the halves' depths are (calibrate_halves' four results) against the σ
    their covariances predict, at 1-4 m and the working distance (a fraction of a second)."""
    zs = tuple(DISTANCES_M)
    if working_distance_m and all(abs(working_distance_m - z) > 1e-6 for z in zs):
        zs = tuple(sorted(zs + (float(working_distance_m),)))
    full = result.calibration
    calibs = [r.calibration for r in results]
    inter = tuple(depth_difference_pct(calibs[0], calibs[1], z) for z in zs)
    chrono = tuple(depth_difference_pct(calibs[2], calibs[3], z) for z in zs)
    # the σ of the difference of two independent calibrations: √(σa² + σb²), from their
    # covariances. A covariance takes in what its boards' residuals share (κ,
    # covariance.board_inflation: a lens the model misfits, a board not quite flat), but within a
    # split both halves are taken at the smaller κ of the two: a half whose boards disagree with
    # each other more than the other's do is what the comparison looks for (a camera that moved
    # during capture inflates the half it moved in), so its inflation cannot also excuse it
    infos = [rig_information(r) for r in results]

    def split_sigma(i, j):
        k = min(infos[i].inflation, infos[j].inflation)
        ca, cb = (covariance_from(results[n], replace(infos[n], inflation=k)) for n in (i, j))
        return tuple(
            float(np.hypot(depth_sigma_pct(ca, calibs[i], z), depth_sigma_pct(cb, calibs[j], z))) for z in zs
        )

    pred, pred_chrono = split_sigma(0, 1), split_sigma(2, 3)
    cov = calibration_covariance(result)
    full_sigma = tuple(depth_sigma_pct(cov, full, z) for z in zs)
    # beyond the rig's range (a disparity of a pixel or two, or a σ of 10 % and more) the
    # linearised comparison means nothing: those distances get no figure
    f_b = float(full.left.fx) * full.baseline_mm / 1000.0
    in_range = [f_b / z >= MIN_DISPARITY_PX and s <= MAX_SIGMA_PCT for z, s in zip(zs, full_sigma)]

    def only(vals):
        return tuple(v if ok else float("nan") for v, ok in zip(vals, in_range))

    in_range = [ok and p <= 2 * MAX_SIGMA_PCT for ok, p in zip(in_range, pred)]
    inter, chrono, pred, full_sigma = only(inter), only(chrono), only(pred), only(full_sigma)
    pred_chrono = only(pred_chrono)
    # the chronological halves' own σ can be far larger than the interleaved ones' (a half that
    # saw few board distances): beyond 2 x MAX_SIGMA_PCT that comparison says nothing either
    # (the command line printed "σ 9184 %" at 4 m on OpenCV's pairs)
    chrono_ok = [np.isfinite(q) and q <= 2 * MAX_SIGMA_PCT for q in pred_chrono]
    pred_chrono = tuple(q if ok else float("nan") for q, ok in zip(pred_chrono, chrono_ok))
    chrono = tuple(h if ok else float("nan") for h, ok in zip(chrono, chrono_ok))
    if not any(in_range):
        if any(f_b / z >= MIN_DISPARITY_PX for z in zs):
            # the disparity is there, the σ is not: parameters the poses do not pin down
            raise CalibrationError(
                "cross-validation: the calibration's predicted depth σ is unknown or over "
                f"{MAX_SIGMA_PCT:g} % at every distance compared: these poses do not determine its "
                f"{full.options.get('model', 'lens')} model's parameters (a simpler lens model, or "
                "pairs with the board nearer the image's corners)"
            )
        raise CalibrationError(
            "cross-validation: every distance compared is beyond this rig's range (disparity under "
            f"{MIN_DISPARITY_PX:g} px); check the board's square size, which sets the scale"
        )
    far = [
        (z, m, p, split)
        for split, meas, sigma in (("interleaved", inter, pred), ("first/second half", chrono, pred_chrono))
        for z, m, p, ok in zip(zs, meas, sigma, in_range)
        if ok and m > FAR_RATIO * p and m > FAR_FLOOR_PCT
    ]
    if far:
        z, m, p, split = max(far, key=lambda t: t[1] / t[2])
        if any("fisheye model" in n for n in result.notes):
            # a lens model that cannot describe the lens makes halves disagree too (seen on the
            # 130° rig calibrated with the radial model): that is the first thing to fix
            cause = "the lens model does not fit this lens: calibrate with the fisheye model (see the note)"
        else:
            cause = (
                "the board may have flexed or a camera moved during capture; check the board is rigid "
                "and the cameras are fixed, then capture again"
            )
        verdict = (
            f"the halves disagree ({split}): their depths are {m:.2f} % apart at {z:.3g} m, "
            f"{m / p:.0f} × the {p:.2f} % predicted — {cause}"
        )
    else:
        zw = working_distance_m or 2.0
        shown = [j for j in range(len(zs)) if in_range[j] and np.isfinite(inter[j])] or [
            j for j in range(len(zs)) if in_range[j]
        ]
        i = min(shown, key=lambda j: abs(zs[j] - zw))
        verdict = f"the halves agree: {inter[i]:.2f} % apart at {zs[i]:.3g} m (predicted σ {pred[i]:.2f} %)"
    return CrossValidation(
        (len(results[0].calibration.pairs_used), len(results[1].calibration.pairs_used)),
        zs,
        inter,
        pred,
        chrono,
        full_sigma,
        working_distance_m,
        verdict,
        not far,
        pred_chrono,
    )
