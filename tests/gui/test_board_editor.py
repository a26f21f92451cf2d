"""The board editor's Detect… button (issue 26 §4): the inner-corner count from a folder of
pairs, found in a worker thread, set in the editor and said."""

import pytest

from stereorig.gui.widgets.board_editor import BoardEditor


@pytest.mark.slow
def test_detect_sets_the_count_from_a_folder(qtbot, shared, tmp_path):
    ed = BoardEditor()
    qtbot.addWidget(ed)
    ed.kind.setCurrentText("checkerboard")
    ed.cols.setValue(7)
    ed.rows.setValue(5)
    ed.square.setValue(24.0)
    got = []
    ed.detect_from_folder(shared / "opencv-stereo-calib", done=got.append)
    assert not ed.detect.isEnabled()  # one search at a time
    qtbot.waitUntil(lambda: bool(got), timeout=120_000)  # measured: 4-6 s
    assert got[0] is not None and (got[0].cols, got[0].rows) == (9, 6)
    assert (ed.cols.value(), ed.rows.value()) == (9, 6)
    assert ed.spec().to_spec() == "checkerboard:9x6:24"  # the square stays the user's
    assert "found a 9x6 board (inner corners) in 13 of 13 pairs" in ed.found.text()
    qtbot.waitUntil(lambda: ed.detect.isEnabled(), timeout=5000)
    ed.grab().save(str(tmp_path / "board_editor.png"))


def test_detect_on_a_folder_without_pairs_says_why(qtbot, tmp_path):
    ed = BoardEditor()
    qtbot.addWidget(ed)
    assert ed.detect_from_folder(tmp_path) is None
    assert ed.found.text()  # pair_folder's sentence
    assert (ed.cols.value(), ed.rows.value()) == (9, 6)  # nothing changed
