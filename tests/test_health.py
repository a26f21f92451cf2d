"""The rig health check: the vertical mismatch of natural features between the rectified views."""

import json
import math

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.health import HealthError, append_history, check_health, history_path


@pytest.fixture(scope="module")
def rig():
    return SyntheticRig(seed=0)  # the webcam profile


@pytest.mark.slow
def test_the_true_calibration_fits(rig):
    calib = rig.true_calibration()
    f = rig.read()
    r = check_health(calib, f.left, f.right)
    # measured: -0.018 px over 1412 matches
    assert abs(r.vertical_error_px) < 0.3 and r.matches > 300
    assert "still fits" in r.verdict


@pytest.mark.slow
@pytest.mark.parametrize("pitch", [0.25, -0.25])
def test_a_pitched_camera_reads_f_tan_pitch(pitch):
    rig = SyntheticRig(seed=0)
    calib = rig.true_calibration()
    rig.set_misalignment(pitch_deg=pitch)
    f = rig.read()
    r = check_health(calib, f.left, f.right)
    expected = calib.left.fx * math.tan(math.radians(pitch))  # 2.71 px at f = 621 px
    # measured: +2.76 and -2.78 px; implied pitch 0.256°
    assert r.vertical_error_px == pytest.approx(expected, rel=0.3)
    assert r.pitch_deg == pytest.approx(pitch, rel=0.3)
    assert "has moved" in r.verdict
    rig.set_misalignment(pitch_deg=0.0, roll_deg=0.3)
    f = rig.read()
    assert check_health(calib, f.left, f.right).roll_deg == pytest.approx(0.3, abs=0.05)


def test_a_blank_scene_or_another_resolution_gets_a_sentence(rig):
    calib = rig.true_calibration()
    grey = np.full((480, 640, 3), 128, np.uint8)
    with pytest.raises(HealthError, match="feature matches"):
        check_health(calib, grey, grey)
    with pytest.raises(HealthError, match="calibrated resolution"):
        check_health(calib, grey[:240, :320], grey[:240, :320])


def test_history_is_kept_beside_the_calibration(rig, tmp_path):
    calib = rig.true_calibration()
    f = rig.read()
    r = check_health(calib, f.left, f.right)
    cal = tmp_path / "calib.yaml"
    append_history(cal, r, when=1.0)
    h = append_history(cal, r, when=2.0)
    assert history_path(cal).name == "calib.health.json" and [e["time"] for e in h] == [1.0, 2.0]
    history_path(cal).write_text("{not json")  # a damaged history starts again
    assert len(append_history(cal, r)) == 1


@pytest.mark.slow
def test_health_command(capsys, tmp_path):
    from stereorig.cli import main
    from stereorig.core.io import save_calibration

    rig = SyntheticRig(seed=0)
    cal = save_calibration(tmp_path / "calib.yaml", rig.true_calibration())
    rig.set_misalignment(pitch_deg=0.25)
    f = rig.read()
    cv2.imwrite(str(tmp_path / "l.png"), f.left)
    cv2.imwrite(str(tmp_path / "r.png"), f.right)
    assert (
        main(["health", "--calib", str(cal), str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--json"]) == 0
    )
    j = json.loads(capsys.readouterr().out)
    assert set(j) >= {"vertical_error_px", "matches", "rotation_change_deg", "verdict"}
    assert (
        set(j["rotation_change_deg"]) == {"roll", "pitch", "yaw"} and j["rotation_change_deg"]["yaw"] is None
    )
    assert 1.9 < j["vertical_error_px"] < 3.5 and j["history"] == 1
    assert history_path(cal).exists()
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((480, 640, 3), 90, np.uint8))
    rc = main(["health", "--calib", str(cal), str(tmp_path / "blank.png"), str(tmp_path / "r.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "feature matches" in err and len(err.strip().splitlines()) == 1
    rc = main(["health", "--calib", str(cal), str(tmp_path / "l.png"), str(tmp_path / "l.png")])
    assert rc == 2 and "same images" in capsys.readouterr().err


@pytest.mark.slow
def test_the_align_gauges_carry_the_health_check_once_a_period():
    from stereorig.core.calibrate.alignment import AlignAnalysis

    now = [0.0]
    rig = SyntheticRig(seed=0)
    job = AlignAnalysis(clock=lambda: now[0])
    assert job(rig.read()).health is None  # no calibration: no check
    job.set_calibration(rig.true_calibration())
    first = job(rig.read()).health
    assert abs(first.vertical_error_px) < 0.3
    rig.set_misalignment(pitch_deg=0.25)
    assert job(rig.read()).health is first  # within the period: the same reading
    now[0] = 1.5
    moved = job(rig.read()).health
    assert moved is not first and moved.vertical_error_px > 1.9
    job.set_calibration(rig.true_calibration())  # recalibrated: checked again at once
    assert abs(job(rig.read()).health.vertical_error_px) < 0.3


@pytest.mark.slow
@pytest.mark.parametrize("pitch", [0.0, 0.25])
def test_the_live_monitors_capped_check_reads_as_the_full_one(pitch):
    """The Align and Depth monitors refine at most HealthMonitor.MAX_MATCHES matches (their CPU
    is the live loop's): the reading stays that of all matches."""
    from stereorig.core.calibrate.health import HealthMonitor

    rig = SyntheticRig(seed=0)
    calib = rig.true_calibration()
    rig.set_misalignment(pitch_deg=pitch)
    f = rig.read()
    full = check_health(calib, f.left, f.right)
    capped = check_health(calib, f.left, f.right, max_matches=HealthMonitor.MAX_MATCHES)
    assert capped.matches <= HealthMonitor.MAX_MATCHES < full.matches
    # measured: 0.019 px apart at pitch 0 (336 of 1412 matches), 0.013 px at 0.25° (2.75 px)
    assert capped.vertical_error_px == pytest.approx(full.vertical_error_px, abs=0.05)
    reading = HealthMonitor(period_s=0.0)
    reading.set_calibration(calib)
    assert reading(f).matches <= HealthMonitor.MAX_MATCHES


def test_a_figure_that_rounds_to_zero_has_no_minus_sign():
    from stereorig.core.text import signed

    # "calibration still fits: -0.00 px (roll +0.01°, pitch -0.00°)" on a rig that had not moved
    assert signed(-0.004, 2) == "0.00" and signed(-0.0, 1) == "0.0" and signed(0.004, 2) == "0.00"
    assert signed(-0.006, 2) == "-0.01" and signed(0.3, 2) == "+0.30"
