"""Issue 26 §3: what changed between two calibrations (stereorig diff, core/calibrate/diff.py)."""

import json
import re
from dataclasses import replace

import cv2
import numpy as np
import pytest
from tests.projected_observations import projected_observations

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.calibrate.diff import diff_calibrations, rotation_change_deg, summary_lines
from stereorig.core.errors import StereorigError
from stereorig.core.jobs import run_job


@pytest.fixture(scope="module")
def solved():
    """A calibration with standard deviations in it (20 projected pairs, 0.15 px noise)."""
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3)
    return run_job(calibrate(projected_observations(rig, seed=3))).calibration


def _turned(calib, pitch=0.0, yaw=0.0, roll=0.0):
    """*calib* with the right camera turned about its own axes (the calibration's rotation C)."""
    C, _ = cv2.Rodrigues(np.radians([[pitch], [yaw], [roll]]))
    return replace(calib, R=C @ calib.R, T=C @ calib.T, E=None, F=None).with_essential()


def test_a_calibration_against_itself_is_zero(solved):
    d = diff_calibrations(solved, solved, working_distance_m=1.5)
    assert d.identical and d.verdict == "the same calibration: no parameter differs"
    assert all(c.value == 0 for c in (*d.rotation, d.baseline, *d.intrinsics))
    assert [x.distance_m for x in d.depth] == [1.0, 1.5, 2.0, 3.0, 4.0]
    for x in d.depth:
        assert x.max_pct < 1e-8  # measured 1e-9: triangulating the same pixels again
        assert x.sigma_pct > 0  # the files' R and T σ, propagated
    j = json.loads(json.dumps(d.as_dict()))
    assert j["rotation_change_deg"]["yaw"]["change"] == 0
    # the working distance's grid is in the JSON, the others' figures only
    assert [("pct" in x) for x in j["depth_difference"]] == [False, True, False, False, False]


@pytest.mark.parametrize("yaw", [0.05, 0.2, -0.2])
def test_a_known_yaw_gives_the_depth_change_it_predicts(solved, yaw):
    d = diff_calibrations(solved, _turned(solved, yaw=yaw))
    p, y, r = (c.value for c in d.rotation)
    assert y == pytest.approx(yaw, abs=1e-9) and abs(p) < 1e-9 and abs(r) < 1e-9
    assert abs(d.baseline.value) < 1e-9
    B, f, psi = solved.baseline_mm, solved.left.fx, np.radians(yaw)
    for x in d.depth:
        Z = 1000.0 * x.distance_m
        disparity = f * B / Z
        # first order: Δdepth/depth ≈ −Δyaw·f/d (a turn about the right camera's +y axis moves
        # its rays to the left: every disparity grows by f·Δyaw); exactly, for a point on the
        # axis, Z' = B / (B/Z + Δyaw)
        first, exact = -100 * psi * f / disparity, -100 * psi * Z / (B + psi * Z)
        assert np.sign(x.median_pct) == np.sign(first)
        # measured: the median over the view is 4.8-8.9 % above the on-axis exact value (off
        # the axis a turn moves a ray by Δyaw·(1 + x²), x the normalised coordinate)
        assert x.median_pct / exact == pytest.approx(1.065, abs=0.035)
        if abs(yaw) <= 0.05:  # small: first order holds (measured 1.024-1.046 times it)
            assert x.median_pct / first == pytest.approx(1.035, abs=0.025)


def test_the_verdict_weighs_the_change_against_the_files_sigma(solved):
    sigma = np.sqrt(2) * solved.std["R.y_deg"]  # both files' σ of R about y (measured 0.021°)
    small = diff_calibrations(solved, _turned(solved, yaw=0.05))
    assert small.rotation[1].ratio == pytest.approx(0.05 / sigma, rel=1e-6)  # 2.3 σ
    assert small.verdict == f"the same rig within noise (the largest change, yaw, is {0.05 / sigma:.1f} σ)"
    big = diff_calibrations(solved, _turned(solved, yaw=0.2), working_distance_m=1.5)
    assert big.verdict.startswith(f"the right camera turned 0.2° in yaw, {0.2 / sigma:.0f} σ since 20")
    x = big.depth_at(1.5)
    said = f"depth differs by {x.typical_pct:.2g} % at 1.5 m (median over the view, σ {x.sigma_pct:.2g} %)"
    assert said in big.verdict
    both = diff_calibrations(solved, _turned(solved, pitch=-0.3, yaw=0.2))
    assert "0.3° in pitch" in both.verdict and "0.2° in yaw" in both.verdict
    # the sign the health check and reestimate use: a calibration turned by −0.3° about x is
    # a rig whose right camera pitched +0.3°
    assert rotation_change_deg(solved, _turned(solved, pitch=-0.3))[0] == pytest.approx(0.3, abs=1e-9)
    # without σ in the files (the synthetic truth has none): changes are named as such
    bare = replace(solved, std={})
    d = diff_calibrations(bare, _turned(bare, yaw=0.05))
    assert "0.05° in yaw (no σ to compare with)" in d.verdict
    assert np.isnan(d.depth[0].sigma_pct)


def test_a_baseline_change_and_another_mode_are_said(solved):
    # 1 % (0.80 mm) is 2.6 σ of the files' baseline (0.22 mm each, 0.31 mm both): within noise; 3 % is not
    assert diff_calibrations(solved, replace(solved, T=solved.T * 1.01)).verdict.startswith("the same rig")
    longer = replace(solved, T=solved.T * 1.03, E=None, F=None).with_essential()
    d = diff_calibrations(solved, longer)
    assert d.baseline_pct == pytest.approx(3.0, abs=1e-9)
    assert "the baseline grew" in d.verdict and "(+3 %)" in d.verdict
    # a longer baseline through the same pixels: depth 3 % farther everywhere
    assert d.depth_at(2.0).median_pct == pytest.approx(3.0, abs=0.05)
    small = replace(solved, left=replace(solved.left, size=(320, 240)))
    with pytest.raises(StereorigError, match="not two calibrations of the same cameras"):
        diff_calibrations(solved, small)


def test_the_diff_command(solved, tmp_path, capsys):
    from stereorig.cli import main
    from stereorig.core.io import save_calibration

    a = save_calibration(tmp_path / "a.yaml", solved)
    b = save_calibration(tmp_path / "b.yaml", _turned(solved, yaw=0.2))
    assert main(["diff", str(a), str(b), "--working-distance", "2.5", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["rotation_change_deg"]["yaw"]["change"] == pytest.approx(0.2, abs=1e-6)
    assert j["rotation_change_deg"]["yaw"]["significant"]
    assert [x["distance_m"] for x in j["depth_difference"]] == [1.0, 2.0, 2.5, 3.0, 4.0]
    assert j["verdict"].startswith("the right camera turned 0.2° in yaw")
    # the σ come from the files: the baseline's too (read back as "baseline.mm")
    assert j["baseline_change_mm"]["sigma"] == pytest.approx(np.sqrt(2) * solved.std["baseline_mm"], rel=1e-6)
    # read back from the file: the same figures as in memory (the file keeps 16 digits)
    assert main(["diff", str(a), str(a)]) == 0
    text = capsys.readouterr().out
    assert "verdict: the same rig within noise" in text or "verdict: the same calibration" in text
    assert main(["diff", str(a), str(tmp_path / "missing.yaml")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_the_text_names_each_distance(solved):
    lines = summary_lines(diff_calibrations(solved, _turned(solved, yaw=0.2), working_distance_m=1.5))
    assert any("depth at 1.5 m (working distance)" in line for line in lines)
    assert lines[-1].startswith("verdict: the right camera turned")


def test_a_range_correction_is_shown_against_the_original(solved, tmp_path, capsys):
    """correct -o prints what changed and starts the new version's health history with it."""
    from stereorig.cli import main
    from stereorig.core.calibrate.covariance import project_both, triangulate_depth
    from stereorig.core.calibrate.health import read_history, read_versions
    from stereorig.core.depth.rangecheck import RangeRow, rows_to_csv
    from stereorig.core.io import save_calibration

    true = SyntheticRig(seed=0).true_calibration()
    wrong = replace(_turned(true, yaw=-0.04), T=_turned(true, yaw=-0.04).T * 0.995, E=None, F=None)
    wrong = wrong.with_essential()
    rows = []
    for z in (1.0, 1.5, 2.0, 2.5, 3.0):
        pl, pr, _ = project_both(true, np.array([[0.0, 0.0, 1000.0 * z]]))
        rows.append(RangeRow(z, float(triangulate_depth(wrong, pl, pr)[0]) / 1000, 1.0, 0.001 * z * z, 3))
    cal = save_calibration(tmp_path / "calib.yaml", wrong)
    (tmp_path / "rows.csv").write_text(rows_to_csv(rows))
    out = tmp_path / "calib.v2.yaml"
    assert main(["correct", "--calib", str(cal), "--rows", str(tmp_path / "rows.csv"), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "what changed against the original:" in text and "verdict: the right camera turned" in text
    v = read_versions(out)
    assert len(v) == 1 and v[0]["version"]["from"] == "calib.yaml"
    # the correction turned it back by +0.04° and lengthened the baseline by 0.5 %
    assert v[0]["version"]["rotation_change_deg"]["yaw"] == pytest.approx(0.04, abs=0.002)
    assert v[0]["version"]["baseline_change_mm"] == pytest.approx(0.005 / 0.995 * wrong.baseline_mm, rel=0.05)
    assert read_history(out) == []  # no health check yet: the version is not one


@pytest.mark.slow
def test_a_reestimated_version_against_its_original():
    """reestimate finds a knocked right camera again; the diff reads the same turn back."""
    from stereorig.core.calibrate.reestimate import reestimate_rotation

    rig = SyntheticRig(seed=1)  # the webcam profile
    old = replace(rig.true_calibration(), std={"R.x_deg": 0.02, "R.y_deg": 0.02, "R.z_deg": 0.01})
    rig.set_misalignment(pitch_deg=0.3, roll_deg=0.2)
    f = rig.read()
    est = run_job(reestimate_rotation(old, [(f.left, f.right)]))
    d = diff_calibrations(old, est.calibration, a_name="calib.yaml", b_name="calib.v2.yaml")
    pitch, yaw, roll = (c.value for c in d.rotation)
    # the diff's pitch and roll are reestimate's own (the same signs), its yaw kept at zero
    assert pitch == pytest.approx(est.pitch_deg, abs=1e-6) and roll == pytest.approx(est.roll_deg, abs=1e-6)
    assert pitch == pytest.approx(0.3, abs=0.02) and roll == pytest.approx(0.2, abs=0.02)
    assert abs(yaw) < 1e-6 and abs(d.baseline.value) < 1e-9
    assert d.verdict.startswith("the right camera turned 0.298° in pitch, 11 σ and 0.201° in roll, 14 σ")
    assert "yaw" not in d.verdict and "since calib.yaml" in d.verdict  # the truth has no date
    # a roll ω moves a ray by ω·y sideways (y its normalised height): the depth through the same
    # pixels changes by about ∓ω·y·Z/B, opposite above and below the middle row, so it is large
    # over the view (measured 2.3 % RMS at 2 m; +1.6 % above, −1.5 % below) and its median small (0.04 %)
    x = d.depth_at(2.0)
    top, bottom = np.nanmedian(x.pct[: len(x.vs) // 2]), np.nanmedian(x.pct[len(x.vs) // 2 :])
    assert np.sign(top) != np.sign(bottom) and abs(x.median_pct) < 0.2 * x.rms_pct


@pytest.mark.slow
def test_reestimate_prints_what_changed_against_the_original(tmp_path, capsys):
    from stereorig.cli import main
    from stereorig.core.calibrate.health import read_versions
    from stereorig.core.io import save_calibration

    rig = SyntheticRig(seed=2)
    cal = save_calibration(tmp_path / "calib.yaml", rig.true_calibration())
    rig.set_misalignment(pitch_deg=0.3, roll_deg=-0.2)
    f = rig.read()
    cv2.imwrite(str(tmp_path / "l.png"), f.left)
    cv2.imwrite(str(tmp_path / "r.png"), f.right)
    assert (
        main(["reestimate", "--calib", str(cal), str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-q"]) == 0
    )
    text = capsys.readouterr().out
    assert "what changed against the original:" in text
    # the truth has no σ: the turn is named as such
    # (measured: "turned 0.299° in pitch (no σ to compare with) and 0.201° in roll (…) since calib.yaml")
    assert re.search(
        r"verdict: the right camera turned 0\.(29\d|30\d)° in pitch \(no σ to compare with\) and 0\.", text
    )
    assert "in roll (no σ to compare with) since calib.yaml" in text
    (v,) = read_versions(tmp_path / "calib.v2.yaml")
    assert v["version"]["from"] == "calib.yaml"
    assert v["version"]["rotation_change_deg"]["pitch"] == pytest.approx(0.3, abs=0.02)
    assert v["version"]["rotation_change_deg"]["roll"] == pytest.approx(-0.2, abs=0.02)
