"""The Depth step under a technician's hands (issue 25 §4): popups over the 3D view, Tune on a
box that is no wall, one number per measurement, the calibration's verdict beside the numbers,
and a status bar whose texts do not run into each other at 1366 px."""

import numpy as np
import pytest
from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtTest import QTest
from tests.gui.conftest import pull

from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.tune import not_flat_sentence


def _depth(window, qtbot):
    window.steps.setCurrentRow(4)
    page = window.page("depth")
    qtbot.waitUntil(lambda: page.last is not None, timeout=15000)
    return page


def _rgb(img: QtGui.QImage) -> np.ndarray:
    img = img.convertToFormat(QtGui.QImage.Format_RGB888)
    a = np.frombuffer(img.constBits(), np.uint8).reshape(img.height(), img.bytesPerLine())
    return a[:, : img.width() * 3].reshape(img.height(), img.width(), 3)


def _black_share(popup: QtWidgets.QWidget) -> float:
    """The share of (almost) black pixels the screen shows where *popup* is (what a person
    sees: the X server's pixels, not the widget rendered again)."""
    g = popup.frameGeometry()
    shot = popup.screen().grabWindow(0, g.x(), g.y(), g.width(), g.height()).toImage()
    return float((_rgb(shot).max(axis=-1) < 24).mean())


def test_popups_draw_over_the_depth_step(window, qtbot):
    """The File menu, the Measure combo and the matcher's Preset combo were seen as solid black
    boxes on the Depth step (Xvfb, Mesa), with the 3D view's GL window drawing the cloud."""
    window.resize(1366, 768)
    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.points > 1000, timeout=10000)  # the GL window draws
    menu = window.menuBar().actions()[0].menu()
    menu.popup(window.mapToGlobal(QtCore.QPoint(8, 24)))
    qtbot.waitUntil(lambda: menu.isVisible(), timeout=3000)
    qtbot.wait(500)  # several cloud frames drawn under the open menu
    # measured here: 0.9-1.7 % of the menu's pixels are black (frame, separator); the black
    # boxes were 100 %
    assert _black_share(menu) < 0.2
    menu.hide()
    preset = page.matcher.findChildren(QtWidgets.QComboBox)[0]
    for combo in (page.mode, preset):
        combo.showPopup()
        popup = combo.view().window()
        qtbot.waitUntil(lambda p=popup: p.isVisible(), timeout=3000)
        qtbot.wait(500)
        assert _black_share(popup) < 0.2, combo  # measured: 0.9-1.6 %
        combo.hidePopup()


def test_the_freeze_list_holds_the_number_the_frozen_readout_shows(stepped_window, qtbot):
    """Freeze added the read-out of a measurement carried from an earlier frame, then measured the
    frozen frame itself: "5.992 ± 0.039 m" on screen, "5.976 ± 0.036 m" in the list."""
    w = stepped_window
    src = w.rig.source
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    page.job.set_measure_rate(0.01)  # one measurement, then frames carry it (a 10 Hz rate, slowed)
    src.set_target(2000.0)
    pull(w)
    pull(w)
    first = page.last
    assert first.box is not None
    src.set_target(2600.0)  # the card moves back: the next frame still carries the 2 m reading
    pull(w)
    assert page.last.measured_index != page.last.result.index
    carried = page.readout.text()
    page.freeze_button.toggle()
    qtbot.waitUntil(lambda: page.last.measured_index == page.last.result.index, timeout=10000)
    shown = page.readout.text()
    assert shown != carried  # measured: 2.000 m carried, 2.601 m for the frozen frame
    b = page.last.box
    assert b.depth_m == pytest.approx(2.6, rel=0.01)
    # one measurement, one number: the read-out, the box label and the list entry
    assert page.measurements.lines() == [page.readouts.line()]
    label = page.disparity.box_label.textItem.toPlainText()
    assert label.split(" m ±")[0] == f"{b.distance_m:.3f}" and f"distance {b.distance_m:.3f} ±" in shown


def test_live_the_box_label_and_the_readout_are_one_measurement(stepped_window, qtbot):
    w = stepped_window
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    for z in (1800.0, 2400.0, 3000.0):
        w.rig.source.set_target(z)
        pull(w, 2)
        b = page.readouts.shown.box
        assert page.readouts.shown is page.last
        label = page.disparity.box_label.textItem.toPlainText()
        assert label.startswith(f"{b.distance_m:.3f} m ±")
        assert f"distance {b.distance_m:.3f} ±" in page.readout.text()


def _edge_roi(window):
    src = window.rig.source
    x, y, w, h = src.target_roi()
    return roi_to_rectified(window.rig.calibration, window.rig.geometry, (x - w // 2, y, w, h))


def test_tune_refuses_a_box_that_is_no_flat_wall(stepped_window, qtbot):
    """Tune ran ~30 s on a box the read-out called not flat (5.80 px) and applied what it found."""
    w = stepped_window
    w.rig.source.set_target(1500.0)
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    page.disparity.set_roi(_edge_roi(w))  # half the card, half the wall behind
    pull(w, 2)
    wall = page.last.wall
    assert wall is not None and not wall.flat  # measured: subpixel RMS 7.5 px across the edge
    before = w.rig.matcher
    assert page.tune() is None and page.tune_worker is None  # refused at once, nothing run
    assert not_flat_sentence(wall.subpixel_rms_px) in page.tune_status.text()
    assert not_flat_sentence(wall.subpixel_rms_px) in page.readout.text()  # the read-out's sentence
    assert w.rig.matcher == before


def test_tune_keeps_the_keyboard_focus_where_it_was(stepped_window, qtbot):
    """After Tune the focus had jumped into *Depth cut* (the disabled button handed it on)."""
    w = stepped_window
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    page.disparity.set_roi((2, 200, 12, 12))  # the left band without disparities: Tune fails fast
    pull(w, 2)
    w.activateWindow()
    qtbot.waitUntil(lambda: w.isActiveWindow(), timeout=3000)
    QTest.mouseClick(page.tune_button, QtCore.Qt.LeftButton)  # a click gives the button the focus
    assert page.tune_worker is not None
    qtbot.waitUntil(lambda: page.tune_worker is None, timeout=30000)
    assert QtWidgets.QApplication.focusWidget() is page.tune_button
    assert not page.max_depth.hasFocus()
    assert "too few valid disparities" in page.tune_status.text()


@pytest.mark.slow
def test_the_tuned_text_goes_when_the_preset_changes(window, qtbot):
    src = window.rig.source
    src.set_target(1500.0)
    page = _depth(window, qtbot)
    page.disparity.set_roi(roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi()))
    roi = page.disparity.roi_rect()
    qtbot.waitUntil(lambda: page.last.roi == roi and page.last.box is not None, timeout=10000)
    assert page.tune() is not None
    qtbot.waitUntil(lambda: page.tune_worker is None, timeout=120000)
    assert page.tune_status.text().startswith("Tuned (")
    qtbot.wait(300)  # the applied matcher's own change does not clear it
    assert page.tune_status.isVisible()
    preset = page.matcher.findChildren(QtWidgets.QComboBox)[0]
    preset.setCurrentIndex((preset.currentIndex() + 1) % preset.count())
    qtbot.waitUntil(lambda: not page.tune_status.isVisible(), timeout=3000)
    assert page.tune_status.text() == ""


def _redo_outcome(board_rig_frames):
    """A real run on 6 pairs: judged "redo" (6 pairs used, too few; good from 15)."""
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import detect_pairs
    from stereorig.core.calibrate.workflow import run_calibration
    from stereorig.core.jobs import run_job

    _, frames = board_rig_frames
    items = [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames[:6])]
    obs = run_job(detect_pairs(items, parse_board_spec("checkerboard:9x6:30")))
    return run_job(run_calibration(obs, cross_validate=False, source="synthetic rig"))


@pytest.mark.slow  # ~11 s: six board renders and a calibration
def test_the_depth_step_says_the_calibrations_verdict_beside_the_numbers(stepped_window, qtbot, tmp_path):
    w = stepped_window
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    pull(w)
    verdict = page.readouts.verdict
    assert not verdict.isVisible()  # the synthetic rig's true calibration: no run, no verdict
    from stereorig.core.acquire.synthetic import SyntheticRig

    boards = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3)
    outcome = _redo_outcome((boards, [boards.read() for _ in range(6)]))
    assert outcome.verdict.grade == "redo"
    w.rig.set_outcome(outcome)
    qtbot.waitUntil(lambda: verdict.isVisible(), timeout=3000)
    assert verdict.text().startswith("Calibration judged REDO — ")
    assert "6 pairs used" in verdict.text()
    pull(w)
    page.freeze_button.toggle()  # the kept line says it too (it is copied out without the window)
    assert page.measurements.lines()[-1].endswith("calibration judged redo")
    page.freeze_button.toggle()
    # a file read on its own carries no verdict: nothing is said
    from stereorig.core.io import save_calibration

    path = save_calibration(tmp_path / "other.yaml", w.rig.source.true_calibration())
    w.load_calibration(str(path))
    qtbot.waitUntil(lambda: not verdict.isVisible(), timeout=3000)


def test_the_status_bar_texts_do_not_run_into_each_other_at_1366(stepped_window, qtbot):
    w = stepped_window
    w.resize(1366, 768)
    sb = w.statusBar()
    long = (
        "Session opened: /home/technician/sessions/2026-12-19-lab-rig-b (25 pairs, board checkerboard:9x6:25)"
    )
    sb.showMessage(long, 0)
    qtbot.wait(100)
    assert sb.currentMessage() == long
    msg = sb.message
    right = min(x.geometry().left() for x in (w.status_source, w.status_size, w.status_calib))
    # the message ends before the right-hand texts start, with a gap, and says it goes on
    assert msg.geometry().right() < right
    assert msg.elided() and "…" in super(type(msg), msg).text() and long in msg.toolTip()
    drawn = msg.fontMetrics().horizontalAdvance(super(type(msg), msg).text())
    assert msg.geometry().left() + drawn + 8 < right
    assert msg.geometry().width() > 0.3 * sb.width()  # measured: 537 of 1366 px (Depth step)
    sb.clearMessage()
    assert sb.currentMessage() == ""


def test_the_readout_says_what_sets_the_plus_minus(stepped_window, qtbot):
    """Issue 26 §5: the ± of a box says which term decides it (image noise, match, calibration),
    the whole sentence in the tooltip."""
    w = stepped_window
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    w.rig.source.set_target(2000.0)
    pull(w)
    pull(w)
    b = page.last.box
    assert b is not None and b.sigma_decided_by in ("noise", "texture", "calibration")
    assert "; ± from " in page.readout.text()
    assert page.readout.toolTip() == b.sigma_reason and "±" in b.sigma_reason


def test_a_message_of_the_depth_step_stays_while_frames_are_shown(stepped_window):
    """The banner was hidden at every new frame: "Could not save the scene: cannot write in …"
    vanished at once. Only a processing error that is over goes."""
    w = stepped_window
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    pull(w)
    page.banner.show_message("Could not save the scene: cannot write in /x: the disk is full", "error")
    pull(w)
    pull(w)
    assert "Could not save the scene" in page.banner.message
