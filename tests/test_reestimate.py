"""Re-estimating the relative rotation from natural features, without a board (issue 14.4)."""

import json

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.health import HealthError, check_health
from stereorig.core.calibrate.reestimate import reestimate_rotation
from stereorig.core.io.calibration_file import next_version_path
from stereorig.core.jobs import run_job


def _knocked(seed, **misalignment):
    rig = SyntheticRig(seed=seed)  # the webcam profile
    old = rig.true_calibration()
    rig.set_misalignment(**misalignment)
    f = rig.read()
    return old, rig.true_calibration(), (f.left, f.right)


def _rotation_error_deg(a, b):
    return np.degrees(cv2.Rodrigues(np.asarray(a.R) @ np.asarray(b.R).T)[0].ravel())


@pytest.mark.slow
@pytest.mark.parametrize("seed,pitch,roll", [(0, 0.25, 0.0), (1, 0.3, 0.2), (2, -0.2, -0.3)])
def test_a_knocked_camera_is_found_again(seed, pitch, roll):
    old, truth, pair = _knocked(seed, pitch_deg=pitch, roll_deg=roll)
    est = run_job(reestimate_rotation(old, [pair]))
    # measured: pitch and roll within 0.003° of the knock, the rotation within 0.006° of the truth;
    # the health check reads 2.2-3.2 px before and under 0.03 px after
    assert est.pitch_deg == pytest.approx(pitch, abs=0.02)
    assert est.roll_deg == pytest.approx(roll, abs=0.02)
    assert np.all(np.abs(_rotation_error_deg(est.calibration, truth)) < 0.02)
    assert abs(est.before.vertical_error_px) > 1.5 and abs(est.after.vertical_error_px) < 0.15
    assert est.after_px < est.before_px / 5
    # the intrinsics and the baseline are kept
    c = est.calibration
    assert np.array_equal(c.left.K, old.left.K) and np.array_equal(c.right.D, old.right.D)
    assert c.baseline_mm == pytest.approx(old.baseline_mm, rel=1e-9)


@pytest.mark.slow
def test_yaw_is_kept_not_guessed():
    old, truth, pair = _knocked(3, toe_in_deg=0.1)
    est = run_job(reestimate_rotation(old, [pair]))
    # a yaw change moves matches along the rows: the estimate must not invent pitch or roll for it
    assert abs(est.pitch_deg) < 0.02 and abs(est.roll_deg) < 0.02
    # and it keeps the yaw: the change it applies has no component about the vertical axis
    change = _rotation_error_deg(est.calibration, old)
    assert abs(change[1]) < 1e-6 and np.all(np.abs(change) < 0.03)
    assert est.as_dict()["rotation_change_deg"]["yaw"] is None  # said as unknown, not as 0


def test_a_blank_scene_gets_a_sentence():
    old, _, _ = _knocked(0)
    grey = np.full((480, 640, 3), 128, np.uint8)
    with pytest.raises(HealthError, match="feature matches"):
        run_job(reestimate_rotation(old, [(grey, grey)]))


def test_versions_keep_the_old_file(tmp_path):
    a = tmp_path / "calib.yaml"
    assert next_version_path(a).name == "calib.v2.yaml"
    (tmp_path / "calib.v2.yaml").write_text("x")
    assert next_version_path(a).name == "calib.v3.yaml"
    assert next_version_path(tmp_path / "calib.v2.yaml").name == "calib.v3.yaml"


def test_the_rig_adopts_the_new_version_and_keeps_the_old(tmp_path):
    from stereorig.core.io import load_calibration, save_calibration
    from stereorig.core.rig import Rig

    old, truth, pair = _knocked(1, pitch_deg=0.3)
    path = save_calibration(tmp_path / "calib.yaml", old)
    rig = Rig(sync=True)
    rig.load_calibration(path)
    seen = []
    rig.events.calibrationChanged.connect(seen.append)
    est = run_job(reestimate_rotation(rig.calibration, [pair]))
    out = rig.save_version(est.calibration, "rotation re-estimated")
    assert out == tmp_path / "calib.v2.yaml" and rig.calibration_path == out and seen
    assert "re-estimated" in rig.calibration_origin
    saved, _ = load_calibration(out)
    assert saved.options["derived_from"] == "calib.yaml"
    assert abs(check_health(saved, *pair).vertical_error_px) < 0.15
    kept, _ = load_calibration(path)
    assert np.allclose(kept.R, old.R)  # the old version is untouched
    # health checks go beside the current file
    h = rig.record_health(check_health(saved, *pair))
    assert len(h) == 1 and (tmp_path / "calib.v2.health.json").exists()
    assert rig.health_history() == h


@pytest.mark.slow
def test_reestimate_command(tmp_path, capsys):
    from stereorig.cli import main
    from stereorig.core.io import save_calibration

    old, _, (left, right) = _knocked(2, pitch_deg=0.3, roll_deg=-0.2)
    cal = save_calibration(tmp_path / "calib.yaml", old)
    cv2.imwrite(str(tmp_path / "l.png"), left)
    cv2.imwrite(str(tmp_path / "r.png"), right)
    argv = ["reestimate", "--calib", str(cal), str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-q"]
    assert main(argv + ["--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["output"].endswith("calib.v2.yaml")
    assert j["rotation_change_deg"]["pitch"] == pytest.approx(0.3, abs=0.02)
    assert j["vertical_error_after_px"] < 0.3 < 1.5 < j["vertical_error_before_px"]
    rc = main(argv + ["-o", str(cal)])
    err = capsys.readouterr().err
    assert rc == 2 and "the old one is kept" in err and len(err.strip().splitlines()) == 1
