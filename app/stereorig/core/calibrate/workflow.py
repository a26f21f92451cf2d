"""The calibration workflow as one core job: solve, cross-validate, judge.

:func:`run_calibration` is what the Calibrate step and ``stereorig calibrate`` both run. It
returns one frozen :class:`CalibrationOutcome`: the calibration with its rectification (computed
once, at the calibration's own alpha), the per-pair errors, the cross-validation (or why there
is none), the verdict with its reasons, how the pairs were read (swapped or not, which folder
holds which camera, the pairs left out) and the session they came from. The rig holds the
current outcome (``Rig.set_outcome``); the page, the report, the exports and the command line
all read that object, so no view keeps a result of its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from stereorig.core.calibrate.calibration import CalibOptions, CalibrationResult, _scaled, calibrate
from stereorig.core.calibrate.observations import Observations
from stereorig.core.calibrate.verdict import Verdict, verdict
from stereorig.core.errors import CalibrationError
from stereorig.core.jobs import Progress
from stereorig.core.rectification import carry_rectification

SOLVE_SHARE = 0.55  # of the job's progress bar: the solve, then the cross-validation


@dataclass(frozen=True)
class PairReading:
    """How the pairs were read: *swapped*: each pair's two images were exchanged (the cameras
    were plugged the other way round), so the left camera's images are in *left_from*, which is
    then the folder (or session side) the files called "right". *files*: pair index -> (the image
    the left corners were found in, the right one's), as read."""

    swapped: bool = False
    left_from: str = ""
    right_from: str = ""
    excluded: tuple[int, ...] = ()
    files: dict = field(default_factory=dict, compare=False)

    def describe(self) -> str:
        """In words, for the file, ``info`` and the report."""
        where = ""
        if self.left_from or self.right_from:
            where = f"left camera: {self.left_from or '?'}; right camera: {self.right_from or '?'}"
        if self.swapped:
            where = "left and right exchanged" + (f" ({where})" if where else "")
        return where

    def options(self) -> dict:
        """The keys the calibration file carries (OpenCV's readers ignore them)."""
        out = {"swapped": self.swapped}
        if self.left_from:
            out["left_images"] = self.left_from
        if self.right_from:
            out["right_images"] = self.right_from
        return out

    def image_paths(self, index: int):
        """(left, right) paths of pair *index* as read (after any swap), or None."""
        return self.files.get(index)


def reading_of(calib) -> str:
    """How the pairs of a calibration (read back from its file) were read, in words: which
    folder holds which camera and whether they were exchanged; "" when the file does not say."""
    o = (calib.options or {}) if calib is not None else {}
    r = PairReading(
        bool(o.get("swapped", False)),
        str(o.get("left_images", "") or ""),
        str(o.get("right_images", "") or ""),
    )
    return r.describe()


def session_reading(session, swapped: bool = False, excluded=()) -> PairReading:
    """How a capture session's pairs are read: its left/ and right/ images, exchanged if
    *swapped*."""
    files = {p.index: (session.path(p.left), session.path(p.right)) for p in session.pairs}
    left, right = "session left images", "session right images"
    if swapped:
        files = {i: (r, lp) for i, (lp, r) in files.items()}
        left, right = right, left
    where = session.source or str(session.folder)
    return PairReading(swapped, f"{left} ({where})", f"{right} ({where})", tuple(sorted(excluded)), files)


def folder_reading(pairs, swapped: bool = False, excluded=()) -> PairReading:
    """How pairs of files (left, right) *as given* are read; *swapped*: exchanged."""
    pairs = [(Path(a), Path(b)) for a, b in pairs]
    if swapped:
        pairs = [(b, a) for a, b in pairs]

    def folder(paths):
        parents = sorted({str(p.parent) for p in paths})
        return parents[0] if len(parents) == 1 else f"{len(parents)} folders"

    return PairReading(
        swapped,
        folder([a for a, _ in pairs]) if pairs else "",
        folder([b for _, b in pairs]) if pairs else "",
        tuple(sorted(excluded)),
        dict(enumerate(pairs)),
    )


@dataclass(frozen=True)
class CalibrationOutcome:
    """One calibration run's whole result; see the module docstring."""

    result: CalibrationResult
    options: CalibOptions
    verdict: Verdict
    reading: PairReading = PairReading()
    source: str = ""  # where the pairs came from (the session says: captured, or imported)
    session_folder: str = ""
    coverage: dict | None = None  # of the pairs used, from their corners
    cross_validation: object = None  # crossval.CrossValidation, or None
    cross_validation_problem: str = ""  # why there is none ("" when not asked for)
    working_distance_m: float | None = None
    working_distance_source: str = ""
    measured_baseline_mm: float | None = None
    halves: tuple = field(default=(), compare=False, repr=False)  # the halves' results (reused)
    # the depth σ over the view at the working distance (depth_sigma_map.DepthSigmaMap), made
    # once for the verdict's advice and read by the page, the report and the command line
    sigma_map: object = field(default=None, compare=False, repr=False)

    @property
    def calibration(self):
        return self.result.calibration

    @property
    def rectification(self):
        return self.result.rectification

    @property
    def observations(self) -> Observations:
        return self.result.observations

    def summary(self) -> dict:
        """The JSON ``calibrate --json`` prints (and the report's figures)."""
        s = self.result.summary()
        s["reading"] = {
            "swapped": self.reading.swapped,
            "left_images": self.reading.left_from,
            "right_images": self.reading.right_from,
            "excluded": list(self.reading.excluded),
        }
        if self.reading.files:
            s["files"] = {str(i): (str(a), str(b)) for i, (a, b) in self.reading.files.items()}
        if self.cross_validation is not None:
            cv = self.cross_validation.as_dict()
            cv["working_distance_source"] = self.working_distance_source
            s["cross_validation"] = cv
        elif self.cross_validation_problem:
            s["cross_validation"] = {"problem": self.cross_validation_problem}
        s["verdict"] = {"grade": self.verdict.grade, "reasons": list(self.verdict.reasons)}
        return s

    def with_measured_baseline(self, mm: float | None) -> CalibrationOutcome:
        """The same outcome judged against a ruler baseline (a fraction of a millisecond)."""
        mm = mm or None
        return replace(
            self,
            measured_baseline_mm=mm,
            verdict=_judge(
                self.result,
                self.coverage,
                mm,
                self.cross_validation,
                self.cross_validation_problem,
                self.sigma_map,
            ),
        )


def _judge(
    result, coverage, measured_baseline_mm, cross_validation, problem: str = "", sigma_map=None
) -> Verdict:
    """The verdict, with why there is no cross-validation as one of its reasons (not deciding),
    and where in the view depth is least certain (*sigma_map*'s advice) as advice on what to add."""
    v = verdict(result, coverage, measured_baseline_mm, cross_validation)
    if problem and cross_validation is None:
        v = replace(v, reasons=v.reasons + (problem,), levels=v.levels + (0,))
    weak = sigma_map.advice() if sigma_map is not None else ""
    if weak:  # advice, not a redo: the technician sees which part of the view to cover
        v = replace(v, reasons=v.reasons + (weak,), levels=v.levels + (0,))
    return v


def _sigma_map(result, distance_m: float):
    """The depth σ map at *distance_m*, or None (no covariance to map)."""
    from stereorig.core.calibrate.depth_sigma_map import depth_sigma_map

    try:
        return depth_sigma_map(result, float(distance_m))
    except (np.linalg.LinAlgError, ValueError, CalibrationError):
        return None


def used_coverage(result: CalibrationResult) -> dict | None:
    """X/Y/size/skew coverage of the pairs a result used, from their corners."""
    from stereorig.core.calibrate.quality import coverage, sample_params

    obs = result.observations
    used = result.used_pairs()
    if not used:
        return None
    return coverage([sample_params(p.left, obs.board, obs.image_size, p.ids) for p in used])


def run_calibration(
    obs: Observations,
    options: CalibOptions | None = None,
    *,
    reading: PairReading | None = None,
    source: str = "",
    session_folder: str | Path = "",
    working_distance_m: float | None = None,
    measured_baseline_mm: float | None = None,
    cross_validate: bool = True,
):
    """Job: solve *obs* (already exchanged when the reading is swapped), cross-validate the
    halves at the working distance (the boards' median distance when None) and judge. Returns a
    CalibrationOutcome. A solve that fails raises as ``calibrate`` does (a RigLayoutError names
    a swap); a cross-validation that cannot run is one of the outcome's reasons, never a
    failure."""
    from stereorig.core.calibrate.crossval import board_distance_m, calibrate_halves, compare_halves

    options = options or CalibOptions()
    reading = reading or PairReading(excluded=tuple(sorted(options.exclude)))
    if not reading.excluded and options.exclude:
        reading = replace(reading, excluded=tuple(sorted(options.exclude)))
    share = SOLVE_SHARE if cross_validate else 1.0
    res = yield from _scaled(calibrate(obs, options), 0.0, share)
    # the reading travels with the calibration: its file says which folder is which camera
    calib = replace(res.calibration, options={**res.calibration.options, **reading.options()})
    res = replace(res, calibration=carry_rectification(calib, res.rectification))
    cov = used_coverage(res)
    zw, zw_source = working_distance_m, "the working distance set"
    if not zw:
        zw, zw_source = board_distance_m(res), "median board distance of the pairs"
    cv, problem, halves = None, "", ()
    if cross_validate:
        try:
            halves = yield from _scaled(calibrate_halves(res, options), share, 0.98)
            cv = compare_halves(res, halves, zw)
        except CalibrationError as e:  # too few pairs, a half that fails: a reason, not a failure
            problem = str(e)
    smap = _sigma_map(res, zw)
    v = _judge(res, cov, measured_baseline_mm or None, cv, problem, smap)
    yield Progress("done", 1.0, f"verdict: {v.grade}")
    return CalibrationOutcome(
        result=res,
        options=options,
        verdict=v,
        reading=reading,
        source=source,
        session_folder=str(session_folder) if session_folder else "",
        coverage=cov,
        cross_validation=cv,
        cross_validation_problem=problem,
        working_distance_m=float(zw),
        working_distance_source=zw_source,
        measured_baseline_mm=measured_baseline_mm or None,
        halves=tuple(halves),
        sigma_map=smap,
    )


def at_working_distance(outcome: CalibrationOutcome, metres: float) -> CalibrationOutcome:
    """The outcome cross-validated at another working distance, from the halves it already
    solved (a fraction of a second; none are solved again)."""
    from stereorig.core.calibrate.crossval import compare_halves

    if not outcome.halves:
        return replace(outcome, working_distance_m=float(metres))
    cv = compare_halves(outcome.result, outcome.halves, metres)
    smap = _sigma_map(outcome.result, metres)
    v = _judge(outcome.result, outcome.coverage, outcome.measured_baseline_mm, cv, sigma_map=smap)
    return replace(
        outcome,
        cross_validation=cv,
        verdict=v,
        sigma_map=smap,
        working_distance_m=float(metres),
        working_distance_source="the working distance set",
    )
