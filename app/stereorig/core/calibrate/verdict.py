"""The verdict on a calibration: good, usable or redo, with the reasons a technician can act
on (stereo RMS, epipolar error, pairs used, coverage, the solve's notes, a ruler baseline, the
cross-validation)."""

from __future__ import annotations

from dataclasses import dataclass

# what to do about the least covered range (the verdict's and "Enough samples?"'s advice)
COVERAGE_TIPS = {
    "x": "move the board to the left and right edges",
    "y": "move the board to the top and bottom edges",
    "size": "take pairs with the board near (filling most of the view) and farther away",
    "skew": "tilt the board",
}


@dataclass(frozen=True)
class Verdict:
    grade: str  # "good" | "usable" | "redo"
    reasons: tuple[str, ...]
    levels: tuple[int, ...] = ()  # per reason: 0 good, 1 usable, 2 redo

    @property
    def deciding(self) -> tuple[str, ...]:
        """The reasons that decided the grade (the worst ones); none when it is good."""
        if not self.levels or max(self.levels) == 0:
            return ()
        return tuple(r for r, lvl in zip(self.reasons, self.levels) if lvl == max(self.levels))


def verdict(
    result,
    coverage: dict | None = None,
    measured_baseline_mm: float | None = None,
    cross_validation=None,
) -> Verdict:
    """Good / usable / redo of *result* (a CalibrationResult), with the reasons a technician can
    act on. *cross_validation* (a crossval.CrossValidation): halves that disagree make it "redo"
    (the window showed "Verdict: usable" beside a red "the halves disagree… capture again")."""
    c = result.calibration
    levels, reasons = [], []

    def judge(name, value, good, usable, fmt, advice):
        lvl = 0 if value <= good else 1 if value <= usable else 2
        levels.append(lvl)
        word = ("good", "usable", "too high")[lvl]
        limit = f"good up to {fmt.format(good)}"
        reasons.append(
            f"{name} {fmt.format(value)} (good)"
            if lvl == 0
            else f"{name} {fmt.format(value)} ({word}; {limit}): {advice}"
        )

    judge("stereo RMS", c.rms, 0.5, 1.0, "{:.3f} px", "exclude the pairs with the largest errors")
    judge(
        "epipolar error", result.epipolar_rms_px, 0.3, 1.0, "{:.3f} px", "check the board is flat and rigid"
    )
    n = len(c.pairs_used)
    lvl = 0 if n >= 15 else 1 if n >= 8 else 2
    levels.append(lvl)
    reasons.append(f"{n} pairs used ({('good', 'usable; good from 15', 'too few; good from 15')[lvl]})")
    if coverage:
        worst = min(coverage, key=coverage.get)
        v = coverage[worst]
        lvl = 0 if v >= 0.6 else 1 if v >= 0.3 else 2
        if lvl == 2 and cross_validation is not None and cross_validation.consistent:
            # halves that agree at the working distance say what the calibration will do there:
            # the poses not taken are advice on what to add, not a reason to start again (24 pairs
            # at 0.12 px whose halves agreed were called "redo" for a size coverage of 30 %)
            lvl = 1
        levels.append(lvl)
        reasons.append(
            f"coverage: least covered is {worst} at {100 * v:.0f} %"
            + ("" if lvl == 0 else f" ({COVERAGE_TIPS.get(worst, 'vary the poses')})")
        )
    for note in result.notes:
        # what the solve noticed (a lens model that folds inside the image, a pairing problem):
        # usable at best, and said where the verdict is read (the window, the report)
        levels.append(1)
        reasons.append(note)
    if measured_baseline_mm:
        d = abs(c.baseline_mm - measured_baseline_mm) / measured_baseline_mm
        lvl = 0 if d <= 0.02 else 1 if d <= 0.05 else 2
        levels.append(lvl)
        reasons.append(
            f"baseline {c.baseline_mm:.1f} mm vs {measured_baseline_mm:.1f} mm measured "
            f"({100 * d:.1f} % apart" + (")" if lvl == 0 else "; check the square size)")
        )
    if cross_validation is not None:
        levels.append(0 if cross_validation.consistent else 2)
        reasons.append(f"cross-validation: {cross_validation.verdict}")
    return Verdict(("good", "usable", "redo")[max(levels)], tuple(reasons), tuple(levels))
