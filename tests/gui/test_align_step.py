"""The Align step (issue 25 §1) in the window over the stepping rig: the cameras swapped are
said in words with a one-click swap; the board in view is what the gauges read; too few
consistent matches show no number."""

import os

import cv2
import numpy as np
import pytest
from PySide6 import QtCore
from tests.gui.conftest import pull

from stereorig.core.acquire.replay import ImageFolderSource
from stereorig.core.acquire.swap import SwappedSource
from stereorig.core.acquire.synthetic import SyntheticRig

SHOTS = os.environ.get("STEREORIG_SHOTS")  # a folder: the test also saves its screenshot there


def _align(w):
    w.steps.setCurrentRow(1)
    return w.page("align")


@pytest.mark.slow
def test_the_swapped_real_rig_is_said_at_align_and_swapped_with_one_click(stepped_window, shared, qtbot):
    w = stepped_window
    folder = shared / "rig-752x480-11x8"
    w.rig.set_source(ImageFolderSource(str(folder / "right*.jpg"), str(folder / "left*.jpg"), loop=True))
    page = _align(w)
    page.board.set_spec("checkerboard:11x8:3")
    page.mode.setCurrentText("Anaglyph (red-cyan)")
    pull(w, 3)
    banner = page.swap_banner
    assert banner.isVisible() and banner.message.startswith("The cameras look swapped: ")
    assert banner.button.text() == "Swap left and right"
    assert "median over 3 of the 3 still pair(s)" in page.gauges.basis.text()
    assert "3 read from the board's corners" in page.gauges.basis.text()
    w.resize(1366, 768)
    qtbot.wait(50)
    if SHOTS:
        w.grab().save(os.path.join(SHOTS, "align-swapped-1366.png"))
    qtbot.mouseClick(banner.button, QtCore.Qt.LeftButton)
    src = w.rig.source
    assert str(src.left).endswith("left*.jpg") and str(src.right).endswith("right*.jpg")
    pull(w, 3)
    assert not banner.isVisible()
    # the pairs the right way round: the right camera's view sits ~24 px higher (corners, 3 pairs)
    assert page.gauges.vertical.value == pytest.approx(-23.4, abs=1.5)
    assert "median over 3 of the 3" in page.gauges.basis.text()


@pytest.mark.slow
def test_the_swapped_synthetic_rig_is_said_and_swapped_back(stepped_window, qtbot):
    w = stepped_window
    rig = SyntheticRig(seed=0)
    w.rig.set_source(SwappedSource(rig))
    page = _align(w)
    pull(w)
    assert page.swap_banner.isVisible() and "look swapped" in page.swap_banner.message
    assert page.gauges.advice.text().startswith("The cameras look swapped (see above the views)")
    assert page.gauges.vertical.ok is None  # not judged: "the right camera" would be the left one
    qtbot.mouseClick(page.swap_banner.button, QtCore.Qt.LeftButton)
    assert w.rig.source is rig
    pull(w)
    assert not page.swap_banner.isVisible()
    assert "look swapped" not in page.gauges.advice.text()


def test_too_few_consistent_matches_show_no_number(stepped_window, tmp_path):
    """A faint, smooth texture (a blank wall): 14 consistent matches, which read +3.33 px before."""
    rng = np.random.default_rng(0)
    tex = cv2.resize(rng.uniform(-1, 1, (30, 40)), (640, 480), interpolation=cv2.INTER_CUBIC)
    left = np.clip(128 + 16 * tex, 0, 255).astype(np.uint8)
    right = cv2.warpAffine(
        left, np.float32([[1, 0, -15], [0, 1, 3]]), (640, 480), borderMode=cv2.BORDER_REFLECT
    )
    for side, img in (("left", left), ("right", right)):
        (tmp_path / side).mkdir()
        cv2.imwrite(str(tmp_path / side / "000.png"), img)
    w = stepped_window
    w.rig.set_source(ImageFolderSource(str(tmp_path / "left"), str(tmp_path / "right"), loop=True))
    page = _align(w)
    pull(w)
    g = page.gauges
    assert g.vertical.value_label.text() == "–" and g.roll.value_label.text() == "–"
    assert g.advice.text().startswith("Too few consistent matches (")
    assert "hold the board in view" in g.advice.text()
    assert "None of the 1 still pair(s)" in g.basis.text()


def test_a_reading_of_the_calibration_before_is_never_shown_green(stepped_window):
    """After a source change dropped the synthetic truth, the health line said "calibration still
    fits: 0.00 px" in green beside "no calibration" (the old calibration's last reading)."""
    from stereorig.core.calibrate.health import HealthReport

    w = stepped_window
    w.steps.setCurrentRow(1)
    page = w.page("align")
    old = w.rig.calibration
    reading = HealthReport(0.0, 336, 0.01, 0.0, "calibration still fits: 0.00 px", old)
    page.health.show_reading(reading)
    assert "still fits" in page.health.line.text()
    w.rig.set_calibration(None)
    page.health.show_reading(reading)  # the consumer's last reading, peeked again
    assert "still fits" not in page.health.line.text() and "#188038" not in page.health.line.styleSheet()
