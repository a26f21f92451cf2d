"""Correction from the range check: a baseline scale and a yaw from tape-measured rows (14.6)."""

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.crossval import depth_difference_pct
from stereorig.core.depth.correction import CorrectionError, corrected_calibration, fit_correction
from stereorig.core.depth.rangecheck import RangeRow, rows_from_csv, rows_to_csv, synthetic_range_check
from stereorig.core.jobs import run_job
from stereorig.core.rectification import stereo_rectify


def _off(calib, yaw_deg, scale):
    """*calib* with its baseline scaled and its right camera turned about its vertical axis."""
    C, _ = cv2.Rodrigues(np.array([[0.0], [np.radians(yaw_deg)], [0.0]]))
    return replace(calib, R=C @ calib.R, T=C @ (scale * calib.T), E=None, F=None).with_essential()


@pytest.fixture(scope="module")
def rig():
    return SyntheticRig(seed=4)  # the webcam profile


@pytest.mark.slow
def test_a_wrong_baseline_and_yaw_are_corrected_on_rendered_targets(rig):
    true = rig.true_calibration()
    wrong = _off(true, 0.05, 1.01)  # 1 % on the baseline, 0.05° of yaw (0.54 px of disparity)
    zs = np.arange(1.0, 4.01, 0.5)
    before = run_job(synthetic_range_check(rig, wrong, distances_m=zs, frames_per_step=2))
    g = stereo_rectify(wrong)
    corr = fit_correction(before, g.focal_px, g.baseline_mm)
    # measured: scale 0.9903, yaw -0.0494°; errors -0.09..-3.15 % before, 0.08 % at most on the rows
    # held back (0.07 % on the farther half from the nearer half), 0.075 % at most measured again
    assert corr.baseline_scale == pytest.approx(1 / 1.01, abs=0.002)
    assert corr.yaw_deg == pytest.approx(-0.05, abs=0.005)
    # what the yaw added to every disparity: f·tan(0.05°) = +0.54 px at f = 621 px
    assert corr.disparity_offset_px == pytest.approx(g.focal_px * np.tan(np.radians(0.05)), rel=0.05)
    assert max(abs(v) for v in corr.before_pct) > 2.5
    assert max(abs(v) for v in corr.held_out_pct) < 0.3 and corr.worth_saving
    assert "holds on rows held back" in corr.verdict
    fixed = corrected_calibration(wrong, corr)
    assert depth_difference_pct(true, fixed, 3.0) < 0.1  # against the true rig, not only the rows
    after = run_job(synthetic_range_check(rig, fixed, distances_m=zs, frames_per_step=2))
    assert max(abs(100 * r.rel_error) for r in after) < 0.3


def _rows(zs, err_pct):
    return [RangeRow(float(z), float(z) * (1 + e / 100), 1.0, 0.001 * z * z, 3) for z, e in zip(zs, err_pct)]


def test_a_correction_that_does_not_generalise_says_so():
    # errors no baseline/yaw explains (a target that moved between rows): held-back rows get worse
    rows = _rows([1.0, 1.5, 2.0, 2.5, 3.0, 3.5], [0.0, 1.5, -1.5, 1.5, -1.5, 0.0])
    corr = fit_correction(rows, 620.0, 80.0)
    assert not corr.generalises
    assert "does not generalise" in corr.verdict


def test_rows_within_their_sigma_need_no_correction():
    rows = _rows([1.0, 2.0, 3.0, 4.0], [0.02, -0.03, 0.05, -0.04])
    corr = fit_correction(rows, 620.0, 80.0)
    assert not corr.needed and not corr.worth_saving and "no correction needed" in corr.verdict


def test_too_few_or_too_alike_rows_get_a_sentence():
    with pytest.raises(CorrectionError, match="at least 3"):
        fit_correction(_rows([1.0, 2.0], [1, 1]), 620.0, 80.0)
    with pytest.raises(CorrectionError, match="same distance"):
        fit_correction(_rows([2.0, 2.05, 2.1], [1, 1, 1]), 620.0, 80.0)
    with pytest.raises(CorrectionError, match="not a small correction"):
        fit_correction(_rows([1.0, 2.0, 3.0], [40, 40, 40]), 620.0, 80.0)


def test_correct_command(tmp_path, capsys):
    from stereorig.cli import main
    from stereorig.core.io import load_calibration, save_calibration

    rig = SyntheticRig(seed=0)
    true = rig.true_calibration()
    wrong = _off(true, -0.04, 0.995)
    from stereorig.core.calibrate.covariance import project_both, triangulate_depth

    rows = []
    for z in (1.0, 1.5, 2.0, 2.5, 3.0):  # what the wrong calibration measures of targets at z
        pl, pr, _ = project_both(true, np.array([[0.0, 0.0, 1000.0 * z]]))
        rows.append(RangeRow(z, float(triangulate_depth(wrong, pl, pr)[0]) / 1000, 1.0, 0.001 * z * z, 3))
    cal = save_calibration(tmp_path / "calib.yaml", wrong)
    (tmp_path / "rows.csv").write_text(rows_to_csv(rows))
    assert [r.real_m for r in rows_from_csv(rows_to_csv(rows))] == [r.real_m for r in rows]
    argv = ["correct", "--calib", str(cal), "--rows", str(tmp_path / "rows.csv")]
    assert main(argv + ["--json", "-o", str(tmp_path / "calib.v2.yaml")]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["generalises"] and j["max_error_held_out_pct"] < 0.05 < j["max_error_before_pct"]
    new, _ = load_calibration(tmp_path / "calib.v2.yaml")
    assert new.options["derived_from"] == "calib.yaml" and "range_corrected" in new.options
    assert depth_difference_pct(true, new, 2.0) < 0.02
    # rows a correction cannot help (all within their σ): nothing is written without --force
    (tmp_path / "good.csv").write_text(rows_to_csv(_rows([1.0, 2.0, 3.0], [0.01, -0.02, 0.03])))
    out = tmp_path / "calib.v3.yaml"
    rc = main(["correct", "--calib", str(cal), "--rows", str(tmp_path / "good.csv"), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "no correction needed" in err and "--force" in err and not out.exists()
    assert (
        main(
            [
                "correct",
                "--calib",
                str(cal),
                "--rows",
                str(tmp_path / "good.csv"),
                "-o",
                str(out),
                "--force",
                "-q",
            ]
        )
        == 0
    )
    assert out.exists()
    capsys.readouterr()
    (tmp_path / "bad.csv").write_text("real_m,measured_m\n1.0,abc\n")
    rc = main(["correct", "--calib", str(cal), "--rows", str(tmp_path / "bad.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "line 2" in err and len(err.strip().splitlines()) == 1
