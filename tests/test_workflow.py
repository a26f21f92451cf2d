"""The calibration workflow as one outcome (core/calibrate/workflow.py) and the rig that holds
it: one object the page, the report, the exports and the command line read, which travels
with its swap and never outlives its session or its rig."""

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import CalibOptions, calibrate
from stereorig.core.calibrate.health import HealthReport, check_health, read_history
from stereorig.core.calibrate.session import Session
from stereorig.core.calibrate.workflow import (
    at_working_distance,
    folder_reading,
    reading_of,
    run_calibration,
    session_reading,
)
from stereorig.core.errors import RigLayoutError
from stereorig.core.io import load_calibration, save_calibration
from stereorig.core.jobs import run_job
from stereorig.core.rig import WORKING_DISTANCE_RANGE_M, Rig

SPEC = "checkerboard:9x6:30"


@pytest.fixture(scope="module")
def outcome(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    # 12 of the 30 pairs: enough for two halves, a third of the solving time
    opts = CalibOptions(exclude=frozenset(range(12, 30)))
    return run_job(run_calibration(obs, opts, working_distance_m=2.0, source="synthetic rig"))


def test_one_run_solves_cross_validates_and_judges(outcome, synthetic_calibration):
    _, obs, _ = synthetic_calibration
    o = outcome
    plain = run_job(calibrate(obs, o.options))
    assert o.calibration.rms == pytest.approx(plain.calibration.rms, rel=1e-6)
    assert o.reading.excluded == tuple(range(12, 30))
    assert o.rectification is o.result.rectification  # computed once, carried with it
    assert o.rectification.alpha == pytest.approx(o.options.alpha)
    assert o.cross_validation is not None and o.cross_validation.consistent
    assert o.verdict.grade in ("good", "usable")
    assert any(r.startswith("cross-validation: the halves agree") for r in o.verdict.reasons)
    assert o.coverage and set(o.coverage) == {"x", "y", "size", "skew"}
    assert 2.0 in o.cross_validation.distances_m and o.working_distance_m == 2.0
    s = o.summary()
    assert s["verdict"]["grade"] == o.verdict.grade and s["reading"]["swapped"] is False
    assert s["cross_validation"]["working_distance_source"] == "the working distance set"


def test_judging_again_at_another_distance_solves_nothing(outcome, monkeypatch):
    import stereorig.core.calibrate.crossval as cv

    monkeypatch.setattr(cv, "calibrate_halves", lambda *a, **k: pytest.fail("solved the halves again"))
    o = at_working_distance(outcome, 3.5)
    assert o.result is outcome.result and 3.5 in o.cross_validation.distances_m
    assert o.working_distance_m == 3.5
    ruler = outcome.with_measured_baseline(outcome.calibration.baseline_mm * 1.10)
    assert ruler.verdict.grade == "redo" and any("measured" in r for r in ruler.verdict.deciding)


def test_too_few_pairs_for_halves_is_a_reason_not_a_failure(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    o = run_job(run_calibration(obs, CalibOptions(exclude=frozenset(range(6, 30)))))
    assert o.cross_validation is None and "at least 10 pairs" in o.cross_validation_problem
    assert o.cross_validation_problem in o.verdict.reasons
    assert o.working_distance_source == "median board distance of the pairs"


def test_a_swap_travels_into_the_file_and_what_info_says(tmp_path, board_rig_frames):
    """Bug: after 'Swap left and right and recalibrate' the file's options had no word of the swap
    and the residual view drew the corners on the other camera's image."""
    _, frames = board_rig_frames
    s = Session.create(tmp_path / "s", parse_board_spec(SPEC))
    for f in frames[:6]:
        assert s.add_pair(f.right, f.left, check_quality=False).accepted  # plugged the other way
    obs = s.observations()
    with pytest.raises(RigLayoutError):
        run_job(run_calibration(obs, cross_validate=False))
    reading = session_reading(s, swapped=True)
    o = run_job(run_calibration(obs.swapped(), reading=reading, cross_validate=False))
    assert float(np.ravel(o.calibration.T)[0]) < 0
    assert o.calibration.options["swapped"] is True
    # each pair's corners are drawn on the image they were found in: the session's right file
    rec = s.pairs[0]
    assert o.reading.image_paths(rec.index) == (s.path(rec.right), s.path(rec.left))
    path = save_calibration(tmp_path / "swapped.yaml", o.calibration, o.rectification)
    back, _ = load_calibration(path)
    assert back.options["swapped"] is True
    said = reading_of(back)
    assert said.startswith("left and right exchanged") and "left camera: session right images" in said
    from stereorig.core.describe import describe_file

    assert describe_file(path)["pairs_read"] == said


def test_a_folder_reading_names_each_camera_folder(tmp_path):
    pairs = [(tmp_path / "left" / f"{i}.png", tmp_path / "right" / f"{i}.png") for i in range(3)]
    r = folder_reading(pairs, swapped=True)
    assert r.left_from == str(tmp_path / "right") and r.right_from == str(tmp_path / "left")
    assert r.image_paths(1) == (pairs[1][1], pairs[1][0])
    said = folder_reading(pairs).describe()
    assert said == f"left camera: {tmp_path / 'left'}; right camera: {tmp_path / 'right'}"


def _session_with_pairs(folder, frames):
    s = Session.create(folder, parse_board_spec(SPEC))
    for f in frames:
        assert s.add_pair(f.left, f.right, check_quality=False).accepted
    return s


def test_the_rig_holds_one_outcome_which_never_outlives_its_session(tmp_path, board_rig_frames, outcome):
    """Bug: after opening another session the Calibrate page still showed the previous
    session's chart and 'Verdict: usable' beside '0 pairs'."""
    from dataclasses import replace

    _, frames = board_rig_frames
    a = _session_with_pairs(tmp_path / "a", frames[:4])
    b = _session_with_pairs(tmp_path / "b", frames[4:8])
    rig = Rig(sync=True)
    seen = []
    rig.events.outcomeChanged.connect(seen.append)
    rig.set_session(a)
    mine = replace(outcome, session_folder=str(a.folder))
    rig.set_outcome(mine)
    assert rig.outcome is mine and rig.calibration is mine.calibration
    assert rig.geometry is mine.rectification  # not derived again
    rig.set_session(Session.open(a.folder))  # the same session reopened: still its outcome
    assert rig.outcome is mine
    rig.set_session(b)
    assert rig.outcome is None and seen[-1] is None
    assert rig.calibration is mine.calibration  # the calibration in use stays in use
    # its own export read back is still its calibration; another file's is not
    rig.set_outcome(mine)
    path = save_calibration(tmp_path / "c.yaml", mine.calibration, mine.rectification)
    rig.load_calibration(path)
    assert rig.outcome is mine
    other = replace(mine.calibration, T=mine.calibration.T * 1.01)
    rig.load_calibration(save_calibration(tmp_path / "other.yaml", other))
    assert rig.outcome is None
    # a version derived from it (re-estimated rotation) keeps the outcome it came from
    rig.set_outcome(mine)
    rig.adopt_version(replace(mine.calibration, rms=0.5), "rotation re-estimated")
    assert rig.outcome is mine


def test_a_health_check_is_recorded_only_for_the_calibration_of_the_rig_running(tmp_path, outcome):
    """Bug: with a 640x512 calibration loaded on the 640x480 synthetic rig the history gained
    'calibration still fits: -0.02 px (334 matches)' (a reading of the previous calibration)."""
    from dataclasses import replace

    rig = Rig(sync=True)
    rig.open_source("synthetic:width=640,height=480")
    rig.step(1)
    truth = rig.calibration
    f = rig.latest()
    report = check_health(truth, f.left, f.right)
    assert report.calibration is truth
    own = save_calibration(tmp_path / "truth.yaml", truth)
    rig.load_calibration(own)  # the same calibration read back from its file: its history
    assert rig.record_health(report) is not None and len(read_history(own)) == 1
    # a reading made with the calibration before this one is not this one's history
    knocked = replace(truth, R=cv2.Rodrigues(np.radians([0.3, 0.0, 0.0]))[0] @ truth.R)
    path = save_calibration(tmp_path / "knocked.yaml", knocked)
    rig.load_calibration(path)
    assert rig.record_health(report) is None and read_history(path) == []
    # a calibration of another image size: one sentence, and never recorded as a health check
    other = replace(
        truth,
        left=replace(truth.left, size=(640, 512)),
        right=replace(truth.right, size=(640, 512)),
    )
    path = save_calibration(tmp_path / "other.yaml", other)
    rig.load_calibration(path)
    assert "640x512" in rig.calibration_problem() and "640x480" in rig.calibration_problem()
    made = HealthReport(-0.02, 334, 0.0, 0.0, "calibration still fits: -0.02 px", rig.calibration)
    assert rig.record_health(made) is None and read_history(path) == []
    rig.shutdown()


def test_the_rigs_own_settings_round_trip_with_their_ranges_declared_once():
    rig = Rig(sync=True)
    rig.set_working_distance(3.25)
    rig.set_accuracy_target(0.2)
    rig.set_matcher(type(rig.matcher).from_dict({**rig.matcher.to_dict(), "num_disparities": 128}))
    saved = rig.settings()
    other = Rig(sync=True)
    assert other.restore_settings(saved) == []
    assert other.settings() == saved
    lo, hi = WORKING_DISTANCE_RANGE_M
    problems = other.restore_settings({"working_distance_m": hi * 2, "accuracy_target_pct": "x"})
    assert len(problems) == 1 and f"{lo:g}-{hi:g} m" in problems[0]
    assert other.working_distance_m == 3.25


def test_the_rectification_is_the_calibrations_own_everywhere(tmp_path, synthetic_calibration):
    """The live loop rectified at alpha 0 whatever the calibration's alpha, and the
    rectification was derived again in the rig, the file reader, the exports and the health
    check."""
    from stereorig.core.depth.pipeline import DepthPipeline
    from stereorig.core.rectification import RectifyMaps, rectification_of

    _, obs, _ = synthetic_calibration
    o = run_job(
        run_calibration(obs, CalibOptions(alpha=0.5, exclude=frozenset(range(8, 30))), cross_validate=False)
    )
    c = o.calibration
    assert rectification_of(c) is o.rectification and o.rectification.alpha == 0.5
    assert DepthPipeline(c).geometry is o.rectification
    assert RectifyMaps.from_calibration(c).geometry is o.rectification
    rig = Rig(sync=True)
    rig.set_outcome(o)
    assert rig.geometry is o.rectification
    back, geom = load_calibration(save_calibration(tmp_path / "c.yaml", c))
    assert rectification_of(back) is geom and geom.alpha == 0.5
    assert np.allclose(geom.P1, o.rectification.P1) and DepthPipeline(back).geometry is geom


def test_judging_again_never_puts_the_solve_back_over_a_version_derived_since(tmp_path, outcome):
    """A working distance changed after 'Re-estimate rotation' made the old calibration current
    again (and dropped the new version's file and history)."""
    from dataclasses import replace

    rig = Rig(sync=True)
    rig.set_outcome(outcome)
    v2 = replace(outcome.calibration, R=cv2.Rodrigues(np.radians([0.2, 0.0, 0.0]))[0] @ outcome.calibration.R)
    rig.adopt_version(v2, "rotation re-estimated", tmp_path / "c.v2.yaml", tmp_path / "c.yaml")
    assert rig.calibration is v2 and rig.outcome is outcome
    rig.set_outcome(at_working_distance(outcome, 3.0))
    assert rig.calibration is v2 and rig.calibration_path == tmp_path / "c.v2.yaml"
    assert rig.outcome.working_distance_m == 3.0
    # a ruler baseline on an outcome without a cross-validation keeps why there is none
    few = run_job(run_calibration(outcome.observations, CalibOptions(exclude=frozenset(range(6, 30)))))
    ruler = few.with_measured_baseline(few.calibration.baseline_mm)
    assert few.cross_validation_problem in ruler.verdict.reasons


def test_the_same_numbers_at_another_alpha_are_another_calibration(outcome):
    from dataclasses import replace

    from stereorig.core.model import same_calibration

    c = outcome.calibration
    other = replace(c, options={**c.options, "alpha": 1.0})
    assert same_calibration(c, replace(c, options=dict(c.options))) and not same_calibration(c, other)


def test_a_damaged_saved_matcher_is_skipped_with_a_sentence():
    rig = Rig(sync=True)
    before = rig.matcher
    for bad in ({"foo": 1}, {"block_size": 13}):
        problems = rig.restore_settings({"matcher": bad, "working_distance_m": 3.0})
        assert len(problems) == 1 and "matcher" in problems[0]
        assert rig.matcher == before and rig.working_distance_m == 3.0


def test_poor_coverage_is_advice_when_the_halves_agree(outcome):
    """A capture whose only fault was the size coverage (30 %) was called "redo" although its
    halves agreed at the working distance."""
    from stereorig.core.calibrate.verdict import verdict

    res, cv = outcome.result, outcome.cross_validation
    assert cv is not None and cv.consistent
    poor = {"x": 0.8, "y": 0.8, "size": 0.2, "skew": 0.7}
    v = verdict(res, poor, None, cv)
    assert v.grade == "usable" and any(r.startswith("coverage: least covered is size") for r in v.deciding)
    assert "take pairs with the board near" in " ".join(v.reasons)  # what to add
    assert verdict(res, poor).grade == "redo"  # nothing else vouches for the poses not taken
