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


def test_print_board_fits_a_large_board_on_a4_and_takes_the_printed_size(qtbot, tmp_path):
    """The README's ChArUco board does not fit on A4 at 40 mm squares: the window prints it with
    the largest squares that fit (38 mm) and the editor takes that size (it said "does not fit")."""
    from stereorig.gui.widgets.banner import Banner
    from stereorig.gui.widgets.print_board_button import PrintBoardButton

    ed, banner = BoardEditor(), Banner()
    qtbot.addWidget(ed)
    qtbot.addWidget(banner)
    ed.set_spec("charuco:5x7:40:30:DICT_5X5_100")
    button = PrintBoardButton(board=ed, banner=banner)
    qtbot.addWidget(button)
    button.print_to(str(tmp_path / "board.pdf"))
    assert (tmp_path / "board.pdf").read_bytes().startswith(b"%PDF")
    assert ed.spec().to_spec().startswith("charuco:5x7:38:") and "38" in banner.text.text()
    ed.set_spec("checkerboard:9x6:25")  # one that fits: printed as it is
    button.print_to(str(tmp_path / "small.pdf"))
    assert ed.spec().to_spec() == "checkerboard:9x6:25" and "check the 100 mm bar" in banner.text.text()
