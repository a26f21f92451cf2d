"""The Rig and Capture steps guide a technician through sources and imports (issue 25 §3): a
replay of stills counts the pairs it shows, a paused one says so, a chosen type that is not
running says how to switch, the synthetic rig's truth is not another source's calibration, an
import of another image size offers a new session and shows its progress, and a new session
shows nothing of the previous one."""

from __future__ import annotations

import re

import cv2
import numpy as np
from PySide6 import QtWidgets

from stereorig.gui.pages.rig_page import KINDS

FOLDERS = [k for k, _ in KINDS].index("folders")


def _stills(folder, n: int, size=(320, 240)):
    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(width=size[0], height=size[1])
    for d in ("L", "R"):
        (folder / d).mkdir(parents=True)
    for i in range(n):
        f = rig.read()
        cv2.imwrite(str(folder / "L" / f"{i:02d}.png"), f.left)
        cv2.imwrite(str(folder / "R" / f"{i:02d}.png"), f.right)
    return folder / "L", folder / "R"


def _measured(text: str) -> float:
    m = re.search(r"([0-9.]+) pairs/s measured", text)
    assert m, text
    return float(m.group(1))


def test_a_replay_of_stills_counts_new_pairs_and_says_paused(window, qtbot, tmp_path):
    left, right = _stills(tmp_path, 12)
    page = window.page("rig")
    page.kind.setCurrentIndex(FOLDERS)
    assert not page.resolution.isEnabled()  # a recording's size is its own
    page.left_folder.setText(str(left))
    page.right_folder.setText(str(right))
    page.fps.setValue(2)
    page.apply()
    qtbot.waitUntil(lambda: "pairs/s measured" in page.stats.text(), timeout=5000)
    qtbot.wait(2500)  # the meter's 2 s window filled
    rate = _measured(page.stats.text())
    # it read "10.0 fps measured" for 2 pairs a second (the still handed again at 10 Hz);
    # measured 1.5-2.5 over the window, a core kept busy included
    assert 1.0 <= rate <= 3.0, page.stats.text()
    assert "320x240 (as recorded)" in page.stats.text()
    page.pause_button.click()
    qtbot.waitUntil(lambda: "paused" in page.stats.text().split("\n")[0], timeout=3000)
    assert "fps" not in page.stats.text()  # "29.5 fps measured" beside "(paused)" before
    # switched back to the synthetic rig: a new source starts unpaused, and the button says so
    page.kind.setCurrentIndex(0)
    page.apply()
    qtbot.waitUntil(lambda: page.pause_button.text() == "Pause", timeout=3000)


def test_a_type_chosen_but_not_started_says_how_to_switch(window, qtbot):
    page = window.page("rig")
    assert window.rig.source_spec.get("kind") == "synthetic"
    page.kind.setCurrentIndex(FOLDERS)
    msg = page.banner.message
    assert "press Start" in msg and "synthetic rig" in msg and page.banner.button.text() == "Start"
    page.kind.setCurrentIndex(0)  # back to what runs: nothing to say
    assert page.banner.message == ""


def test_the_synthetic_truth_is_not_a_replays_calibration(window, qtbot, tmp_path):
    from stereorig.core.rig import TRUE_CALIBRATION

    assert window.rig.calibration_origin == TRUE_CALIBRATION
    left, right = _stills(tmp_path, 2, size=(320, 256))
    page = window.page("rig")
    page.kind.setCurrentIndex(FOLDERS)
    page.left_folder.setText(str(left))
    page.right_folder.setText(str(right))
    page.apply()
    qtbot.waitUntil(
        lambda: window.rig.latest() is not None and window.rig.latest().pose is not None, timeout=5000
    )
    assert window.rig.calibration is None
    assert "synthetic rig" not in window.statusBar().currentMessage()
    for w in window.statusBar().findChildren(QtWidgets.QLabel):
        assert "true calibration" not in w.text()


def _pairs_of_size(shared, folder, n, size):
    # the board is what import keeps: OpenCV's 640x480 photos, resized to *size*
    src = shared / "opencv-stereo-calib"
    for d in ("left", "right"):
        (folder / d).mkdir(parents=True)
        for i in range(1, n + 1):
            img = cv2.imread(str(src / f"{d}{i:02d}.jpg"))
            cv2.imwrite(str(folder / d / f"{i:02d}.png"), cv2.resize(img, size, interpolation=cv2.INTER_AREA))
    return folder / "left", folder / "right"


def test_an_import_of_another_size_offers_a_new_session(window, qtbot, tmp_path, shared):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(tmp_path / "session"))
    page.board.set_spec("checkerboard:9x6:25")
    a = _pairs_of_size(shared, tmp_path / "a", 2, (640, 480))
    b = _pairs_of_size(shared, tmp_path / "b", 2, (640, 512))
    done = []
    page.import_pairs(*a, done=done.append)
    # its progress is on screen at once (30 s went by with the old banner and "0 pairs")
    assert "importing 2 pairs" in page.banner.message
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    first = window.rig.session
    assert len(first.pairs) == 2
    done.clear()
    page.import_pairs(*b, done=done.append)
    msg = page.banner.message
    assert "640x512" in msg and "640x480" in msg and page.banner.button.text() == "Import into a new session"
    assert len(first.pairs) == 2  # nothing read or mixed in
    page.banner.button.click()
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    assert window.rig.session is not first and len(window.rig.session.pairs) == 2
    assert window.rig.session.image_size == (640, 512)
    assert "imported 2 of 2 pairs" in page.banner.message
    assert "2 pairs in" in page.session_label.text()


def test_a_new_session_shows_nothing_of_the_previous_one(window, qtbot, tmp_path, shared):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(tmp_path / "session"))
    page.board.set_spec("checkerboard:9x6:25")
    done = []
    page.import_pairs(*_pairs_of_size(shared, tmp_path / "a", 2, (640, 480)), done=done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    assert page.heat_left.image.isVisible()
    page.last.setText("Kept pair 12 — done: 12 pairs kept")
    page.new_session()
    assert len(window.rig.session.pairs) == 0
    assert page.last.text() == "" and page.banner.message == ""
    assert not page.heat_left.image.isVisible() and not page.heat_right.image.isVisible()
    assert page.session_label.text().startswith("0 pairs")


def test_import_leads_with_one_folder_and_the_dialogs_name_their_folder(window, monkeypatch, tmp_path):
    box = window.page("capture").session_box
    first = box.import_menu.actions()[0].text()
    assert "one folder" in first and "both cameras" in first
    seen = []
    fd = QtWidgets.QFileDialog

    def answer(dlg):  # the dialog as shown (no modal loop): accept the first, cancel the second
        seen.append((dlg.labelText(fd.LookIn), dlg.labelText(fd.Accept)))
        if len(seen) == 1:
            dlg.selectFile(str(tmp_path))
            return QtWidgets.QDialog.Accepted
        return QtWidgets.QDialog.Rejected

    monkeypatch.setattr(fd, "exec", answer)
    box.import_two_folders_dialog()
    assert len(seen) == 2
    # the two dialogs told apart in their own body, not only the title a bare X server hides
    assert "LEFT" in seen[0][0] and "LEFT" in seen[0][1]
    assert "RIGHT" in seen[1][0] and "RIGHT" in seen[1][1]
    assert np.all([a != b for a, b in zip(*seen)])


def test_a_swap_made_at_align_stays_through_start(window, qtbot, tmp_path):
    from stereorig.core.acquire.swap import SwappedSource

    left, right = _stills(tmp_path, 3)
    page = window.page("rig")
    page.kind.setCurrentIndex(FOLDERS)
    page.left_folder.setText(str(left))
    page.right_folder.setText(str(right))
    page.apply()
    qtbot.waitUntil(lambda: getattr(window.rig.latest(), "pose", None) is not None, timeout=5000)
    window.rig.swap_cameras()  # Align's one-click swap
    # the form follows the source: Start (or a restart from the saved settings) keeps the swap
    qtbot.waitUntil(lambda: page.left_folder.text() == str(right), timeout=3000)
    assert page.right_folder.text() == str(left) and page.settings()["left_folder"] == str(right)
    page.apply()
    assert str(window.rig.source.left) == str(right)
    # one folder holding both (no field per side): the frames are exchanged, and stay so
    both = tmp_path / "both"
    both.mkdir()
    for i, p in enumerate(sorted(left.iterdir())):
        (both / f"left{i:02d}.png").symlink_to(p)
        (both / f"right{i:02d}.png").symlink_to(right / p.name)
    page.right_folder.setText("")
    page.left_folder.setText(str(both))
    page.apply()
    qtbot.waitUntil(lambda: getattr(window.rig.latest(), "pose", None) is not None, timeout=5000)
    window.rig.swap_cameras()
    assert isinstance(window.rig.source, SwappedSource)
    qtbot.waitUntil(lambda: page.settings()["swapped"], timeout=3000)
    page.apply()
    assert isinstance(window.rig.source, SwappedSource) and page._replay() is not None


def test_a_stall_message_goes_when_the_source_recovers(window, qtbot):
    window.rig.events.sourceFailed.emit("no frame from fake cameras for 0.9 s: is the camera connected?")
    qtbot.waitUntil(lambda: window.statusBar().currentMessage().startswith("Source stopped"), timeout=3000)
    window.rig.events.sourceRecovered.emit()  # it stayed beside "capture 30 fps" on every step
    qtbot.waitUntil(lambda: window.statusBar().currentMessage() == "", timeout=3000)
