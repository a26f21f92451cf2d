"""Tuning the matcher with a number: fill rate and subpixel RMS on a flat-wall box (issue 13.5)."""

import json

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.tune import GRID, TuneError, evaluate, tune_matcher
from stereorig.core.jobs import run_job
from stereorig.core.rectification import RectifyMaps


@pytest.fixture(scope="module")
def wall():
    """The webcam-profile rig with its textured target at 1.5 m, rectified, and the box on it."""
    rig = SyntheticRig(seed=1)
    rig.set_target(1500.0)
    f = rig.read()
    calib = rig.true_calibration()
    maps = RectifyMaps.from_calibration(calib)
    rl, rr = maps.rectify(f.left, f.right)
    return rig, calib, maps.geometry, rl, rr, roi_to_rectified(calib, maps.geometry, rig.target_roi()), f


@pytest.mark.slow
def test_tuning_lowers_the_subpixel_rms_without_losing_fill(wall):
    _, _, geom, rl, rr, roi, _ = wall
    start = preset("fast")
    res = run_job(tune_matcher(start, rl, rr, geom, roi, budget_ms=1e6))  # time is not judged here
    # measured: subpixel RMS 0.041 → 0.018 px at 100 % fill (block 7, prefilter 15)
    assert res.before.params == start
    assert res.after.fill_rate_pct >= res.before.fill_rate_pct - 0.5
    assert res.after.subpixel_rms_px < 0.8 * res.before.subpixel_rms_px
    assert res.after.score <= res.before.score
    # the tuned settings really score that way when matched again
    again = evaluate(res.after.params, rl, rr, geom, roi, repeats=1)
    assert again.subpixel_rms_px == pytest.approx(res.after.subpixel_rms_px, rel=1e-6)
    assert res.tried >= len(GRID)


def test_a_budget_no_candidate_meets_keeps_the_settings(wall):
    _, _, geom, rl, rr, roi, _ = wall
    start = preset("fast")
    res = run_job(tune_matcher(start, rl, rr, geom, roi, budget_ms=1e-6))
    assert res.after.params == start  # nothing else fits a budget of a nanosecond


def test_a_box_without_texture_gets_a_sentence(wall):
    _, _, geom, rl, _, roi, _ = wall
    blank = np.full(rl.shape[:2], 128, np.uint8)  # a white wall: nothing to match
    with pytest.raises(TuneError, match="flat, textured target"):
        run_job(tune_matcher(preset("fast"), blank, blank, geom, roi))


@pytest.mark.slow
def test_tune_command(wall, tmp_path, capsys):
    from stereorig.cli import main
    from stereorig.core.depth.matching import MatcherParams
    from stereorig.core.io import save_calibration

    rig, calib, _, _, _, _, f = wall
    cal = save_calibration(tmp_path / "calib.yaml", calib)
    cv2.imwrite(str(tmp_path / "l.png"), f.left)
    cv2.imwrite(str(tmp_path / "r.png"), f.right)
    x, y, w, h = rig.target_roi()
    argv = [
        "tune",
        "--calib",
        str(cal),
        str(tmp_path / "l.png"),
        str(tmp_path / "r.png"),
        "--roi",
        f"{x},{y},{w},{h}",
    ]
    assert main(argv + ["--json", "-q", "--budget-ms", "1000000", "-o", str(tmp_path / "m.json")]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["after"]["subpixel_rms_px"] <= j["before"]["subpixel_rms_px"]
    assert MatcherParams.load(tmp_path / "m.json").to_dict() == j["matcher"]  # saved like any preset
    rc = main(argv + ["--budget-ms", "0"])
    assert rc == 2 and "positive number" in capsys.readouterr().err
