"""Issue 26 on the Calibrate step: the depth σ map tab (where the calibration is weak) and
*Compare with…* (what changed against another calibration file)."""

import os
from dataclasses import replace

import cv2
import numpy as np
import pytest
from PySide6 import QtWidgets
from tests.projected_observations import left_half, projected_observations

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.workflow import run_calibration
from stereorig.core.jobs import run_job

SHOTS = os.environ.get("STEREORIG_SHOTS")  # a folder: the test also saves its screenshots there


@pytest.fixture(scope="module")
def left_only_outcome():
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3)
    obs = projected_observations(rig, left_half, seed=3)
    return run_job(run_calibration(obs, cross_validate=False, source="synthetic rig, boards on the left"))


def _turned(calib, yaw_deg):
    C, _ = cv2.Rodrigues(np.radians([[0.0], [yaw_deg], [0.0]]))
    return replace(calib, R=C @ calib.R, T=C @ calib.T, E=None, F=None).with_essential()


def _shot(window, name):
    if SHOTS:
        window.grab().save(os.path.join(SHOTS, name))


def test_the_sigma_map_and_compare_with(stepped_window, qtbot, monkeypatch, left_only_outcome, tmp_path):
    from stereorig.core.io import save_calibration

    w = stepped_window
    w.resize(1366, 768)
    w.steps.setCurrentRow(3)
    cal = w.page("calibrate")
    assert cal.sigma_map.map is None
    w.rig.set_outcome(left_only_outcome)
    # the page judges the outcome again at the rig's working distance: the map follows it
    zw = w.rig.working_distance_m
    qtbot.waitUntil(
        lambda: cal.sigma_map.map is not None and cal.sigma_map.map.distance_m == pytest.approx(zw),
        timeout=30000,
    )
    m = cal.sigma_map.map
    # the boards were only in the left half: the advice names the right third, on the tab too
    assert "right third" in m.advice() and "right third" in cal.sigma_map.summary.text()
    assert cal.sigma_map.pane.image.image is not None
    cal.tabs.setCurrentWidget(cal.sigma_map)
    qtbot.wait(50)
    _shot(w, "calibrate-sigma-map.png")
    # the same solve judged at the same distance again: not computed again
    assert cal.sigma_map.show_outcome(w.rig.outcome) is None

    # Compare with… a copy whose right camera turned 0.2° in yaw
    other = save_calibration(tmp_path / "older.yaml", _turned(left_only_outcome.calibration, -0.2))
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName", lambda *a, **k: (str(other), ""))
    cal.compare_button.click()
    qtbot.waitUntil(lambda: cal.compare.diff is not None, timeout=30000)
    d = cal.compare.diff
    assert cal.tabs.currentWidget() is cal.compare
    # older.yaml is A: the current calibration is turned +0.2° from it
    assert d.rotation[1].value == pytest.approx(0.2, abs=1e-6)
    assert "the right camera turned 0.2° in yaw" in cal.compare.verdict.text()
    assert cal.compare.table.rowCount() >= 4 + len(d.depth)
    assert cal.compare.table.item(1, 0).text() == "yaw (°)"
    qtbot.wait(50)
    _shot(w, "calibrate-compare.png")

    # a file that is not a calibration: one sentence, the comparison cleared
    bad = tmp_path / "notes.yaml"
    bad.write_text("hello: [1, 2\n")
    worker = cal.compare_with(str(bad))
    qtbot.waitUntil(lambda: cal.compare.worker is None, timeout=30000)
    assert worker is not None and cal.compare.diff is None
    assert cal.compare.verdict.text().startswith("Not compared: ")
    # a cancelled dialog does nothing
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName", lambda *a, **k: ("", ""))
    assert cal.compare_with() is None
    # another calibration loaded: no outcome, no map of the old one
    w.load_calibration(str(save_calibration(tmp_path / "true.yaml", w.rig.source.true_calibration())))
    qtbot.waitUntil(lambda: cal.sigma_map.map is None, timeout=3000)
    assert "after a calibration" in cal.sigma_map.summary.text()
