"""Pages are views of the one rig model: a change made anywhere (a page, the menu, a loaded
file) shows on every page. Each test is a bug the pages once had while they owned the state."""

import numpy as np
import pytest
from PySide6 import QtWidgets

from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.session import Session
from stereorig.core.depth.rangecheck import RangeRow

SPEC = "checkerboard:9x6:30"


@pytest.fixture
def sessions(tmp_path, board_rig_frames):
    """Two sessions on disk: a (8 pairs) and b (6 pairs), from the synthetic rig's board poses."""
    _, frames = board_rig_frames
    out = []
    for name, chosen in (("a", frames[:8]), ("b", frames[10:16])):
        s = Session.create(tmp_path / name, parse_board_spec(SPEC))
        for f in chosen:
            assert s.add_pair(f.left, f.right, check_quality=False).accepted
        out.append(s.folder)
    return out


def _menu_open(window, monkeypatch, folder):
    """File > Open session… with the dialog answered by *folder*."""
    monkeypatch.setattr(QtWidgets.QFileDialog, "getExistingDirectory", lambda *a, **k: str(folder))
    (act,) = [a for a in window.menuBar().actions()[0].menu().actions() if a.text() == "Open session…"]
    act.trigger()


def _calibrate(window, qtbot):
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    assert cal.start() is not None
    qtbot.waitUntil(lambda: cal.worker is None, timeout=60000)
    assert cal.result is not None, cal.banner.message
    return cal


@pytest.mark.slow
def test_open_session_from_the_menu_shows_its_pairs_on_capture_and_calibrate(
    window, qtbot, monkeypatch, sessions
):
    a, _ = sessions
    _menu_open(window, monkeypatch, a)
    assert window.rig.session.folder == a
    cap = window.page("capture")
    assert cap.folder.text() == str(a) and "8 pairs" in cap.session_label.text()
    qtbot.waitUntil(lambda: cap.strip.indices() == list(range(1, 9)), timeout=10000)
    cal = _calibrate(window, qtbot)
    assert cal.result.calibration.pairs_used == tuple(range(1, 9))


def test_exclusions_belong_to_their_session(window, qtbot, monkeypatch, sessions):
    a, b = sessions
    _menu_open(window, monkeypatch, a)
    cal = _calibrate(window, qtbot)
    cal.chart.toggle(8)
    cal.exclude_selected()
    qtbot.waitUntil(lambda: cal.worker is None and 8 not in cal.result.calibration.pairs_used, timeout=60000)
    assert cal.restore_button.isEnabled()
    _menu_open(window, monkeypatch, b)  # another session: none of a's exclusions, nor a's result
    assert not cal.restore_button.isEnabled() and "6 pairs" in cal.status.text()
    # bug: the previous session's chart and "Verdict: usable" stayed beside b's pairs
    assert window.rig.outcome is None and cal.result is None and cal.verdict.text() == ""
    assert cal.chart.indices == [] and not cal.export_button.isEnabled()
    cal = _calibrate(window, qtbot)
    assert len(cal.result.calibration.pairs_used) == 6
    _menu_open(window, monkeypatch, a)  # back to a: its exclusion is still its own
    assert cal.restore_button.isEnabled() and window.rig.excluded == {8}
    cal = _calibrate(window, qtbot)
    assert cal.result.calibration.pairs_used == tuple(range(1, 8))
    cal.restore_excluded()
    qtbot.waitUntil(lambda: cal.worker is None and len(cal.result.calibration.pairs_used) == 8, timeout=60000)
    assert Session.open(a).excluded == set()


@pytest.mark.slow
def test_misalignment_edited_on_either_page_shows_on_the_other_and_is_saved(window, qtbot):
    rig_page, align = window.page("rig"), window.page("align")
    assert all(b.toolTip().startswith("+ ") for b in align.misalignment.boxes.values())  # which sign
    rig_page.misalignment.set_values({"roll_deg": 1.5})
    assert align.misalignment.boxes["roll_deg"].value() == 1.5
    qtbot.waitUntil(lambda: window.rig.source.config.roll_deg == 1.5, timeout=5000)
    window.steps.setCurrentRow(1)
    align.misalignment.set_values({"roll_deg": 0.0, "pitch_deg": 0.3})
    assert rig_page.misalignment.boxes["roll_deg"].value() == 0.0
    assert rig_page.misalignment.boxes["pitch_deg"].value() == 0.3
    saved = window.collect_settings()["last_source"]["misalignment"]
    assert saved["roll_deg"] == 0.0 and saved["pitch_deg"] == 0.3
    rig_page.apply()  # Start on the Rig step: the new source keeps the one value, not an old 1.5
    cfg = window.rig.source.config
    assert (cfg.roll_deg, cfg.pitch_deg) == (0.0, 0.3)


@pytest.mark.slow
def test_choosing_or_typing_a_folder_switches_the_session_at_once(window, qtbot, sessions):
    a, b = sessions
    window.steps.setCurrentRow(2)
    cap = window.page("capture")
    assert cap.choose_folder(str(a))
    assert window.rig.session.folder == a and "8 pairs" in cap.session_label.text()
    qtbot.waitUntil(lambda: len(cap.strip.indices()) == 8, timeout=10000)
    cap.folder.setText(str(b))
    cap.folder.editingFinished.emit()  # Enter in the field
    assert window.rig.session.folder == b and "6 pairs" in cap.session_label.text()
    qtbot.waitUntil(lambda: cap.strip.indices() == list(range(1, 7)), timeout=10000)
    new = b.parent / "new"
    assert cap.choose_folder(str(new))
    assert (
        window.rig.session.pairs == [] and cap.strip.indices() == [] and "0 pairs" in cap.session_label.text()
    )


def test_a_second_run_replaces_its_rows_and_says_so(window, qtbot):
    window.steps.setCurrentRow(5)
    page = window.page("range")
    rows = [RangeRow(1.0 + 0.2 * i, 1.0 + 0.2 * i + 0.001, 1.0, 0.001, 3) for i in range(16)]
    page.add_rows(rows)  # what an Auto run hands over when it is done
    page.add_rows(rows)
    assert len(page.rows) == 16 and page.table.rowCount() == 16
    assert "16 row(s)" in page.banner.message and "replaced" in page.banner.message
    window.rig.clear_range_rows()  # from anywhere (a script, the command line): the table follows
    assert page.table.rowCount() == 0


def test_swapped_cameras_are_named_and_one_click_recalibrates_them(
    window, qtbot, monkeypatch, tmp_path, board_rig_frames
):
    _, frames = board_rig_frames
    s = Session.create(tmp_path / "swapped", parse_board_spec(SPEC))
    for f in frames[:8]:
        assert s.add_pair(f.right, f.left, check_quality=False).accepted  # plugged the other way
    _menu_open(window, monkeypatch, s.folder)
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    cal.start()
    qtbot.waitUntil(lambda: cal.worker is None, timeout=60000)
    assert cal.result is None and "swapped" in cal.banner.message
    assert cal.banner.button.isVisible() and cal.banner.button.text() == cal.SWAP
    cal.banner.button.click()
    qtbot.waitUntil(lambda: cal.worker is None and cal.result is not None, timeout=60000)
    c = cal.result.calibration
    assert float(c.T.ravel()[0]) < 0 and c.baseline_mm == pytest.approx(80, rel=5e-3)
    qtbot.waitUntil(lambda: "Exchange the cameras" in cal.banner.message, timeout=5000)
    # bug: the swap was forgotten: the file had no word of it and the residual view drew the
    # corners on the other camera's image, ~70 px off the board
    assert c.options["swapped"] is True and "exchanged" in cal.verdict.text()
    first = c.pairs_used[0]
    qtbot.waitUntil(lambda: first in cal.tabs._images, timeout=10000)
    rec = next(p for p in s.pairs if p.index == first)
    from stereorig.core.io.images import read_image

    assert np.array_equal(cal.tabs._images[first][0], read_image(s.path(rec.right)))


@pytest.mark.slow
def test_new_session_starts_an_empty_one_at_once(window, sessions):
    a, _ = sessions
    cap = window.page("capture")
    cap.choose_folder(str(a))
    assert cap.new_session()
    s = window.rig.session
    assert s.folder != a and s.pairs == [] and cap.folder.text() == str(s.folder)
    assert not s.folder.exists()  # written when its first pair is kept


def test_the_rigs_own_settings_are_saved_from_the_rig_not_from_pages(stepped_window, qtbot):
    """The matcher was saved in the Depth page's settings, the working distance in Calibrate's
    and the accuracy target nowhere."""
    from stereorig.core.rig import Rig
    from stereorig.gui.window import MainWindow

    w = stepped_window
    w.rig.set_working_distance(3.5)
    w.rig.set_accuracy_target(0.25)
    w.rig.set_matcher(type(w.rig.matcher).from_dict({**w.rig.matcher.to_dict(), "num_disparities": 96}))
    s = w.collect_settings()
    assert s["rig"] == w.rig.settings()
    assert "matcher" not in s["pages"]["depth"] and "working_distance_m" not in s["pages"]["calibrate"]
    w2 = MainWindow(settings=s, warnings=[], autostart=False, rig=Rig(sync=True))
    qtbot.addWidget(w2)
    r = w2.rig
    assert (r.working_distance_m, r.accuracy_target_pct, r.matcher.num_disparities) == (3.5, 0.25, 96)
    qtbot.waitUntil(lambda: w2.page("calibrate").working.value() == 3.5, timeout=5000)
    assert w2.page("capture").samples.target.value() == pytest.approx(0.25)
    w2.close()


def test_the_matcher_panel_edits_the_rigs_matcher_within_the_cores_limits(stepped_window, qtbot):
    """The panel let the block size go to 255 where SGBM takes at most 11, and the Depth page
    relayed its values to the rig."""
    from stereorig.core.depth.matching import BLOCK_SIZE_LIMITS

    panel = stepped_window.page("depth").matcher
    algorithm, block = panel.controls["algorithm"], panel.controls["block_size"]
    algorithm.setCurrentText("sgbm")
    assert (block.minimum(), block.maximum()) == BLOCK_SIZE_LIMITS["sgbm"] == (1, 11)
    algorithm.setCurrentText("bm")
    assert (block.minimum(), block.maximum()) == BLOCK_SIZE_LIMITS["bm"]
    block.setValue(21)
    qtbot.waitUntil(lambda: stepped_window.rig.matcher.block_size == 21, timeout=3000)
    assert stepped_window.rig.matcher.algorithm == "bm"
    algorithm.setCurrentText("sgbm")  # the block shrinks to what SGBM takes, not an error
    qtbot.waitUntil(lambda: stepped_window.rig.matcher.algorithm == "sgbm", timeout=3000)
    assert stepped_window.rig.matcher.block_size == 11


@pytest.mark.slow
def test_calibrate_pages_export_writes_the_calibration_in_use(window, qtbot, monkeypatch, sessions, tmp_path):
    """After a version derived from the outcome (a re-estimated rotation) the page exported the
    old solve while the rig took the file for the new version's."""
    from dataclasses import replace

    import cv2
    import numpy as np

    from stereorig.core.io import load_calibration

    a, _ = sessions
    _menu_open(window, monkeypatch, a)
    cal = _calibrate(window, qtbot)
    c = cal.result.calibration
    v2 = replace(c, R=cv2.Rodrigues(np.radians([0.2, 0.0, 0.0]))[0] @ c.R)
    window.rig.adopt_version(v2, "rotation re-estimated")
    assert cal.export(str(tmp_path / "v2.yaml"))
    back, _ = load_calibration(tmp_path / "v2.yaml")
    assert np.allclose(back.R, v2.R) and window.rig.calibration_path == tmp_path / "v2.yaml"
    cal.working.setValue(3.0)  # judged again: the version stays the calibration in use
    qtbot.waitUntil(lambda: window.rig.outcome.working_distance_m == 3.0, timeout=20000)
    assert window.rig.calibration is v2
