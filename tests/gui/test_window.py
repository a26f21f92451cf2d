"""The real window on the synthetic rig, under Xvfb."""

import json
import time

import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets

from stereorig.core.acquire.frames import FrameSource, StereoFrame
from stereorig.core.errors import SourceError
from stereorig.gui.pages.rig_page import KINDS
from stereorig.gui.steps import STEPS


class FakeSource(FrameSource):
    """A camera pair that can be told to fail: on open, after N frames, or with mismatched sizes."""

    kind = "fake"

    def __init__(self, fail_on_open=False, fail_after=None, right_size=(64, 48), hang_after=None):
        import threading

        self.fail_on_open, self.fail_after, self.right_size = fail_on_open, fail_after, right_size
        self.hang_after = hang_after
        self.released = threading.Event()
        self.n = 0
        self._open = False
        self.opens = 0

    def open(self):
        self.opens += 1
        if self.fail_on_open:
            raise SourceError(
                "camera 7 could not be opened (v4l2); is it plugged in and not used by another program?"
            )
        self._open = True
        self.n = 0
        return self

    def read(self):
        time.sleep(0.01)
        if self.hang_after is not None and self.n >= self.hang_after:
            self.last_frame_t = getattr(self, "last_frame_t", time.monotonic())
            self.released.wait(30)  # a driver that never returns a frame, until released
            raise SourceError("the camera was released")
        self.n += 1
        self.last_frame_t = time.monotonic()
        if self.fail_after is not None and self.n > self.fail_after:
            raise SourceError("the right camera (device 3) stopped delivering frames; was it unplugged?")
        w, h = self.right_size
        if (w, h) != (64, 48):
            raise SourceError(
                "cameras: the left image is 64x48 but the right one is "
                f"{w}x{h}; both cameras must use the same resolution"
            )
        img = np.full((48, 64, 3), 100, np.uint8)
        t = time.monotonic()
        return StereoFrame(img, img.copy(), t, t, self.n)

    def close(self):
        self._open = False
        self.released.set()

    @property
    def is_open(self):
        return self._open

    @property
    def fps(self):
        return 30.0

    @property
    def size(self):
        return (64, 48)

    @property
    def name(self):
        return "fake cameras"


def test_steps_and_status(window, qtbot):
    assert [window.steps.item(i).text().split("  ")[1] for i in range(window.steps.count())] == [
        s.title for s in STEPS
    ]
    qtbot.waitUntil(
        lambda: "fps" in window.status_capture.text() and window.rig.capture_fps() > 5, timeout=5000
    )
    for i, step in enumerate(STEPS):
        window.steps.setCurrentRow(i)
        qtbot.wait(50)
        assert window.stack.currentWidget() is window.page(step.key)
    assert "synthetic rig" in window.status_source.text()
    qtbot.waitUntil(lambda: window.status_size.text() == "640x480", timeout=3000)
    assert "baseline 80.0 mm" in window.status_calib.text()


@pytest.mark.slow
@pytest.mark.parametrize("roll", [2.0, -1.0])
def test_roll_gauge_follows_the_misalignment(window, qtbot, roll):
    window.steps.setCurrentRow(1)
    page = window.page("align")
    assert page.misalignment.isVisible()
    page.misalignment.set_values({"roll_deg": roll})
    qtbot.waitUntil(lambda: window.rig.source.config.roll_deg == roll, timeout=5000)
    # the gauge reads within 0.3 degrees (measured: 1.99 for 2, -1.00 for -1)
    qtbot.waitUntil(lambda: abs(page.gauges.roll.value - roll) < 0.3, timeout=10000)
    assert page.gauges.roll.ok is False
    assert "Roll the right camera" in page.gauges.advice.text()


@pytest.mark.slow
def test_the_align_step_says_when_the_rig_has_moved_since_its_calibration(window, qtbot):
    """The synthetic rig's true calibration fits until the right camera is pitched; then the
    health line turns red with the pitch it implies (checked every second)."""
    window.steps.setCurrentRow(1)
    page = window.page("align")
    assert window.rig.calibration is not None
    qtbot.waitUntil(lambda: "still fits" in page.gauges.health.text(), timeout=10000)
    window.rig.set_misalignment(pitch_deg=0.25)
    qtbot.waitUntil(lambda: "has moved" in page.gauges.health.text(), timeout=15000)
    assert "pitch +0.2" in page.gauges.health.text()  # measured +0.26° implied
    window.rig.set_misalignment(pitch_deg=0.0)
    qtbot.waitUntil(lambda: "still fits" in page.gauges.health.text(), timeout=15000)


@pytest.mark.slow
def test_re_estimate_the_rotation_from_the_align_step_and_keep_a_history(window, qtbot, tmp_path):
    """A knocked rig: the health line turns red; Re-estimate rotation finds the pitch from the
    scene, saves calib.v2.yaml beside the old file and the line turns green again. Each visit
    stores its first check beside the calibration, drawn as a history; Depth shows the line too."""
    from stereorig.core.io import save_calibration

    rig = window.rig
    path = save_calibration(tmp_path / "calib.yaml", rig.calibration)
    rig.load_calibration(path)
    window.steps.setCurrentRow(1)
    page = window.page("align")
    qtbot.waitUntil(lambda: "still fits" in page.gauges.health.text(), timeout=10000)
    qtbot.waitUntil(lambda: len(rig.health_history()) == 1, timeout=5000)  # the visit's first check
    rig.set_misalignment(pitch_deg=0.3)
    qtbot.waitUntil(lambda: "has moved" in page.gauges.health.text(), timeout=15000)
    qtbot.wait(300)  # a frame of the knocked rig is the newest
    assert page.health.reestimate() is not None
    qtbot.waitUntil(lambda: page.health.worker is None, timeout=30000)
    assert "saved as calib.v2.yaml" in page.health.status.text(), page.health.status.text()
    assert rig.calibration_path == tmp_path / "calib.v2.yaml" and path.exists()
    qtbot.waitUntil(lambda: "still fits" in page.gauges.health.text(), timeout=15000)
    # the new version's first check is stored beside it and drawn
    qtbot.waitUntil(lambda: len(rig.health_history()) == 1, timeout=5000)
    qtbot.waitUntil(lambda: "1 checks" in page.health.plot.plotItem.titleLabel.text, timeout=5000)
    window.steps.setCurrentRow(4)
    depth = window.page("depth")
    qtbot.waitUntil(lambda: "Rig health: calibration still fits" in depth.health.line.text(), timeout=15000)
    rig.set_misalignment(pitch_deg=0.0)  # knocked back: the Depth step says so within a check or two
    qtbot.waitUntil(lambda: "has moved" in depth.health.line.text(), timeout=15000)


@pytest.mark.slow
def test_align_modes_render(window, qtbot):
    window.steps.setCurrentRow(1)
    page = window.page("align")
    for i in range(page.mode.count()):
        page.mode.setCurrentIndex(i)
        qtbot.wait(150)
        img = page.left_view.image.image
        assert img is not None and img.shape[:2] == (480, 640)
    assert not page.right_view.isVisible() or page.mode.currentText() not in ("Blend",)


@pytest.mark.slow
@pytest.mark.parametrize("step", ["align", "depth"])
def test_event_loop_keeps_ticking_under_live_load(window, qtbot, step):
    # Align: live views plus the analysis processor; Depth: disparity, 3D cloud, two workers
    row = [s.key for s in STEPS].index(step)
    window.steps.setCurrentRow(row)
    page = window.page(step)
    qtbot.waitUntil(lambda: (page._last_result if step == "align" else page.last) is not None, timeout=10000)
    qtbot.wait(1000 if step == "depth" else 300)  # past the page switch: measure the steady live load
    first_shown = page._last_result.index if step == "align" else page.last.result.index
    gaps = []
    last = [time.perf_counter()]

    def tick():
        now = time.perf_counter()
        gaps.append(now - last[0])
        last[0] = now

    t = QtCore.QTimer(interval=5)
    t.timeout.connect(tick)
    t.start()
    qtbot.wait(3000)
    t.stop()
    gaps_ms = np.array(gaps[1:]) * 1e3
    print(f"event loop gaps: max {gaps_ms.max():.1f} ms, p99 {np.percentile(gaps_ms, 99):.1f} ms")
    # Behaviour, not speed (speed is scripts/gui_bench.py's event_loop_gap_ms_max, docs/performance.md): the
    # window never freezes, results keep coming, and frames are dropped, never queued: what is
    # shown is a recent frame, not one from a growing backlog. Measured on a quiet machine: longest
    # gap 11-17 ms on Align, 20-26 ms on Depth; with another program keeping a core busy 62 ms.
    assert gaps_ms.max() < 1000, gaps_ms.max()
    assert len(gaps_ms) > 100  # the 5 ms timer ran throughout (a frozen loop would tick a few times)
    shown = page._last_result.index if step == "align" else page.last.result.index
    latest = window.rig.latest().index
    assert shown > first_shown and 0 <= latest - shown <= 30, (first_shown, shown, latest)


@pytest.mark.slow
def test_close_while_streaming_releases_everything_quickly(qtbot):
    import threading

    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    make_app()
    w = MainWindow(settings={}, warnings=[])
    w.show()
    qtbot.waitUntil(lambda: w.rig.latest() is not None, timeout=10000)
    w.steps.setCurrentRow(1)
    qtbot.wait(300)
    reader = w.rig.reader
    src = w.rig.source
    t0 = time.perf_counter()
    w.close()
    elapsed = time.perf_counter() - t0
    print(f"closed in {elapsed:.2f} s")  # measured 0.1-0.3 s; each thread is given 2 s to end
    assert elapsed < 5.0  # a gross hang only: speed is not asserted here (a busy core slows joins)
    assert not reader.alive and not src.is_open
    assert not [t for t in threading.enumerate() if t.name.startswith("stereorig") and t.is_alive()]


def test_camera_disappearing_shows_a_message_and_reconnects(window, qtbot):
    page = window.page("rig")
    fake = FakeSource(fail_after=20)
    window.rig.set_source(fake, {})
    qtbot.waitUntil(lambda: fake.n >= 20, timeout=3000)
    # shown at the next 100 ms poll (tests/test_rig.py checks the poll itself without timing)
    qtbot.waitUntil(lambda: page.banner.isVisible(), timeout=3000)
    assert "stopped delivering frames" in page.banner.message
    assert not page.left_view.image.isVisible() and "not streaming" in page.stats.text()  # no stale frame
    fake.fail_after = None
    window.rig.reconnect()
    qtbot.waitUntil(lambda: not page.banner.isVisible() and window.rig.capture_fps() > 5, timeout=3000)
    assert fake.opens == 2
    qtbot.waitUntil(
        lambda: "fps measured" in page.stats.text() and page.left_view.image.isVisible(), timeout=3000
    )


@pytest.mark.slow
def test_camera_failing_on_open_and_mismatched_sizes(window, qtbot):
    page = window.page("rig")
    window.rig.set_source(FakeSource(fail_on_open=True), {})
    qtbot.waitUntil(lambda: page.banner.isVisible(), timeout=1000)
    assert "could not be opened" in page.banner.message
    window.rig.set_source(FakeSource(right_size=(32, 24)), {})
    qtbot.waitUntil(lambda: "same resolution" in page.banner.message, timeout=1000)
    # the technician picks the synthetic rig again without restarting
    page.kind.setCurrentIndex(0)
    page.apply()
    qtbot.waitUntil(lambda: window.rig.capture_fps() > 5 and not page.banner.isVisible(), timeout=5000)


@pytest.mark.slow
def test_replay_folders_source(window, qtbot, tmp_path):
    import cv2

    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(width=320, height=240)
    for d in ("L", "R"):
        (tmp_path / d).mkdir()
    for i in range(3):
        f = rig.read()
        cv2.imwrite(str(tmp_path / "L" / f"{i}.png"), f.left)
        cv2.imwrite(str(tmp_path / "R" / f"{i}.png"), f.right)
    page = window.page("rig")
    page.kind.setCurrentIndex([k for k, _ in KINDS].index("folders"))
    page.left_folder.setText(str(tmp_path / "L"))
    page.right_folder.setText(str(tmp_path / "R"))
    page.apply()
    qtbot.waitUntil(
        lambda: window.rig.latest() is not None and window.rig.latest().left.shape == (240, 320, 3),
        timeout=5000,
    )
    page.right_folder.setText(str(tmp_path / "missing"))
    page.apply()
    qtbot.waitUntil(lambda: "no images found" in page.banner.message, timeout=1000)


def test_settings_persist_and_a_damaged_file_is_ignored(qtbot, isolated_settings):
    from stereorig.core.settings import settings_path
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    make_app()
    settings_path().parent.mkdir(parents=True, exist_ok=True)
    settings_path().write_text("{ this is not json")
    w = MainWindow()
    qtbot.addWidget(w)
    assert "damaged" in w.statusBar().currentMessage()
    w.steps.setCurrentRow(1)
    w.page("rig").seed.setValue(7)
    w.page("align").grid.setChecked(True)
    w.close()
    data = json.loads(settings_path().read_text())
    assert data["version"] == 1 and data["window"]["step"] == 1 and data["last_source"]["seed"] == 7
    w2 = MainWindow()
    qtbot.addWidget(w2)
    assert (
        w2.steps.currentRow() == 1 and w2.page("rig").seed.value() == 7 and w2.page("align").grid.isChecked()
    )
    w2.close()


def test_load_and_export_calibration(window, qtbot, tmp_path):
    assert window.export_calibration(str(tmp_path / "c.yaml"))
    assert (tmp_path / "c.yaml").exists() and (tmp_path / "left.yaml").exists()
    assert window.load_calibration(str(tmp_path / "c.yaml"))
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\nM1: 3\n")
    QtCore.QTimer.singleShot(
        300,
        lambda: [
            b.close()
            for b in QtWidgets.QApplication.topLevelWidgets()
            if isinstance(b, QtWidgets.QMessageBox)
        ],
    )
    assert not window.load_calibration(str(tmp_path / "bad.yaml"))


@pytest.mark.slow
def test_screenshots_of_each_page(window, qtbot, tmp_path):
    from stereorig.gui.screenshots import save_page_screenshots

    files = save_page_screenshots(window, tmp_path, wait=lambda ms: qtbot.wait(ms))
    assert len(files) == len(STEPS) + 1
    import cv2

    for f in files:
        img = cv2.imread(str(f))
        assert img is not None and img.shape[0] > 500 and img.std() > 10


@pytest.mark.slow
def test_a_frame_that_never_comes_is_reported(window, qtbot):
    page = window.page("rig")
    fake = FakeSource(hang_after=10)
    window.rig.set_source(fake, {})
    qtbot.waitUntil(lambda: fake.n >= 10, timeout=3000)
    t_last = fake.last_frame_t
    qtbot.waitUntil(lambda: page.banner.isVisible(), timeout=5000)
    # measured ~0.9 s after the last frame (the rig's 0.8 s limit + the 100 ms poll); the limit
    # itself is tested in tests/test_rig.py without the clock, so only a gross delay fails here
    print(f"reported {time.monotonic() - t_last:.2f} s after the last frame")
    assert "no frame from fake cameras" in page.banner.message
    fake2 = FakeSource()
    window.rig.set_source(fake2, {})  # the technician picks again: no restart
    qtbot.waitUntil(lambda: window.rig.capture_fps() > 5 and not page.banner.isVisible(), timeout=3000)
    assert fake.released.is_set() and not fake.is_open


@pytest.mark.slow
def test_opening_and_closing_the_window_20_times_leaves_nothing_behind(qtbot):
    import gc
    import threading

    from PySide6 import QtWidgets

    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    app = make_app()
    app.sendPostedEvents(None, QtCore.QEvent.DeferredDelete)  # the earlier tests' windows first
    gc.collect()
    before_threads = {t.ident for t in threading.enumerate()}
    before_windows = {id(x) for x in QtWidgets.QApplication.topLevelWidgets()}
    sources = []
    for _ in range(20):
        w = MainWindow(settings={}, warnings=[], autostart=False)
        fake = FakeSource()
        w.rig.set_source(fake, {})
        sources.append(fake)
        w.show()
        qtbot.waitUntil(lambda w=w: w.rig.latest() is not None, timeout=5000)
        w.steps.setCurrentRow(1)
        qtbot.wait(20)
        w.close()
        w.deleteLater()
    app.sendPostedEvents(None, QtCore.QEvent.DeferredDelete)
    gc.collect()
    qtbot.wait(100)
    alive = [t for t in threading.enumerate() if t.ident not in before_threads and t.is_alive()]
    assert not [t for t in alive if t.name.startswith("stereorig")], alive
    assert not any(s.is_open for s in sources)  # every camera handle released
    left = [x for x in QtWidgets.QApplication.topLevelWidgets() if id(x) not in before_windows]
    assert not [x for x in left if isinstance(x, MainWindow)], left


def test_broken_calibration_files_give_a_dialog_not_a_crash(window, monkeypatch):
    from pathlib import Path

    from PySide6 import QtWidgets

    shown = []
    monkeypatch.setattr(
        QtWidgets.QMessageBox, "warning", lambda parent, title, text: shown.append((title, text))
    )
    corpus = Path(__file__).parent.parent / "corpus" / "files" / "calib"
    bad = sorted(p for p in corpus.iterdir() if p.name != "good.yaml")
    before = window.rig.calibration
    for p in bad:
        assert window.load_calibration(str(p)) is False
    assert len(shown) == len(bad) >= 14
    assert all(title == "Cannot load the calibration" and str(corpus) in text for title, text in shown)
    assert window.rig.calibration is before  # the current calibration is untouched
    assert window.load_calibration(str(corpus / "good.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signal_to_quit_closes_the_window_as_quit_does(tmp_path, sig):
    """SIGTERM and SIGINT save the settings, release the source and exit 0 (as File > Quit)."""
    import json
    import os
    import signal
    import subprocess
    import sys

    cfg = tmp_path / "cfg"
    env = dict(os.environ, STEREORIG_CONFIG_DIR=str(cfg), STEREORIG_ANNOUNCE="1")
    p = subprocess.Popen(
        [sys.executable, "-m", "stereorig", "gui"], stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        line = p.stderr.readline()  # blocks until the window is up (or the process died)
        assert "window open" in line, line + p.stderr.read()
        t0 = time.monotonic()
        p.send_signal(getattr(signal, sig))
        rc = p.wait(timeout=30)
        print(
            f"{sig}: exit {rc} after {time.monotonic() - t0:.2f} s"
        )  # measured 1.1-1.3 s (the window closes as Quit)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 0
    saved = json.loads((cfg / "settings.json").read_text())
    assert saved["last_source"]["kind"] == "synthetic" and "window" in saved


@pytest.mark.slow
def test_the_last_calibration_comes_back_at_start_and_labels_say_what_they_are(
    qtbot, isolated_settings, tmp_path
):
    from stereorig.core.io import save_calibration
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    make_app()
    w = MainWindow()
    qtbot.addWidget(w)
    w.show()
    qtbot.waitUntil(lambda: w.rig.calibration is not None, timeout=10000)
    assert "true calibration of the synthetic rig" in w.status_calib.text()
    w._update_status()
    assert w.status_process.text() == "processing —"  # the Rig step processes nothing
    save_calibration(tmp_path / "mine.yaml", w.rig.calibration, w.rig.geometry)
    assert w.load_calibration(str(tmp_path / "mine.yaml"))
    w.close()
    w2 = MainWindow()
    qtbot.addWidget(w2)
    assert w2.rig.calibration_path == tmp_path / "mine.yaml"
    assert "calibration: mine.yaml" in w2.status_calib.text()
    w2.close()
    (tmp_path / "mine.yaml").unlink()  # gone by the next start: a warning, not a failure
    w3 = MainWindow()
    qtbot.addWidget(w3)
    assert w3.rig.calibration is None and "last calibration was not loaded" in w3.statusBar().currentMessage()
    w3.close()


def test_replay_of_one_folder_of_stills_pauses_and_steps(window, qtbot, shared):
    page = window.page("rig")
    page.kind.setCurrentIndex([k for k, _ in KINDS].index("folders"))
    page.left_folder.setText(str(shared / "opencv-stereo-calib"))
    page.right_folder.setText("")  # the folder holds both cameras
    page.fps.setValue(2)
    page.apply()
    qtbot.waitUntil(
        lambda: window.rig.latest() is not None and window.rig.latest().pose is not None, timeout=5000
    )
    page.pause_button.click()
    assert page.pause_button.text() == "Resume"
    pose = window.rig.source.position
    page.next_button.click()
    qtbot.waitUntil(lambda: window.rig.latest().pose == pose + 1, timeout=3000)
    qtbot.waitUntil(lambda: f"pair {pose + 2} of 13 (paused)" in page.stats.text(), timeout=3000)
    qtbot.wait(700)  # paused: longer than a pair lasts at 2 pairs/s, the still stays
    assert window.rig.latest().pose == pose + 1


@pytest.mark.slow
def test_the_user_guide_opens_at_the_step_shown(window, qtbot):
    from stereorig.gui.steps import STEPS

    window.steps.setCurrentRow(3)
    g = window.show_guide()
    text = g.browser.toPlainText()
    for i, s in enumerate(STEPS):
        assert f"{i + 1}. {s.title}" in text
    assert text.count("What good looks like.") == 6 and "Stereo RMS under 0.5 px" in text
    assert g.browser.verticalScrollBar().value() > 0  # scrolled to Calibrate, not at the top
    qtbot.waitUntil(lambda: g.top_line().startswith("4. Calibrate"), timeout=3000)  # its heading first
    g.close()
    # the button under the steps opens it on every step, at that step
    window.steps.setCurrentRow(0)
    window.guide_button.click()
    top = g.browser.verticalScrollBar().value()
    assert g.isVisible() and top < 20  # at Rig, the first step
    window.steps.setCurrentRow(4)
    window.guide_button.click()
    assert g.browser.verticalScrollBar().value() > top + 50
    qtbot.waitUntil(lambda: g.top_line().startswith("5. Depth"), timeout=3000)
    g.close()


@pytest.mark.slow
def test_load_and_export_a_matlab_calibration(window, tmp_path):
    pytest.importorskip("scipy")
    c = window.rig.calibration
    assert window.export_calibration(str(tmp_path / "stereo.mat"))
    window.rig.set_calibration(None)
    assert window.load_calibration(str(tmp_path / "stereo.mat"))
    back = window.rig.calibration
    assert np.allclose(back.left.K, c.left.K) and np.allclose(back.T, c.T)
    assert "calibration: stereo.mat" in window.status_calib.text()


@pytest.mark.slow
def test_the_shortcut_list_names_every_shortcut_there_is(window):
    """Help > Keyboard shortcuts had left out Ctrl+O, Space and Ctrl+F1: it is read from the
    menus now, and the pages' Space is in it."""
    from PySide6 import QtGui

    listed = {k for k, _ in window.shortcuts()}
    for menu_action in window.menuBar().actions():
        for act in menu_action.menu().actions():
            keys = act.shortcut().toString(QtGui.QKeySequence.NativeText)
            assert not keys or keys in listed, act.text()
    assert {"Ctrl+O", "Ctrl+F1", "Space", "F1", "Ctrl+1", "Ctrl+6"} <= listed, listed
