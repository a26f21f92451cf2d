"""The Depth step's Record button (issue 25 §6, §7): it records in the format its box names, says at
Stop what was written and dropped and keeps saying it beside the button (the banner gives way to
the next frame), and a full disk stops it with the sentence while the window keeps running."""

import errno
import json
import os

import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.rig import Rig
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.record_button import RecordButton


@pytest.fixture
def button(qtbot):
    rig = Rig()
    rig.set_source(SyntheticRig(width=320, height=240, fps=30, paced=True))
    banner = Banner()
    b = RecordButton(rig=rig, banner=banner)
    qtbot.addWidget(b)
    qtbot.addWidget(banner)
    b.show()
    yield b
    b.stop()
    rig.shutdown()


def test_stop_says_what_was_written_and_keeps_saying_it(button, qtbot, tmp_path):
    button.set_format("jpeg")
    button.start(str(tmp_path / "rec"))
    assert button.text() == "Stop recording" and not button.format_box.isEnabled()
    qtbot.waitUntil(lambda: button.recorder is not None and button.recorder.written >= 5, timeout=20000)
    n = button.stop()
    s = button.summary
    assert n == s.written >= 5 and button.text() == "Record…" and button.format_box.isEnabled()
    assert button.banner.message == s.sentence() and f"Recorded {n} pairs" in s.sentence()
    assert "dropped by the recorder" in s.sentence() and "as JPEG" in s.sentence()
    button.banner.hide()  # the Depth step hides its banner at the next frame shown
    label = button.summary_label
    assert label.isVisible() and label.text().startswith(f"last: {n} pairs, {s.dropped} dropped")
    assert label.toolTip() == s.sentence()
    m = json.loads((tmp_path / "rec" / "recording.json").read_text())
    assert m["complete"] and m["written"] == n and m["format"] == "jpeg" and m["jpeg_quality"] == 95
    assert m["source"].startswith("synthetic") and m["nominal_fps"] == 30
    assert len(list((tmp_path / "rec" / "left").glob("*.jpg"))) == n


def test_a_folder_holding_a_recording_is_refused(button, qtbot, tmp_path):
    button.start(str(tmp_path / "rec"))
    qtbot.waitUntil(lambda: button.recorder.written >= 1, timeout=20000)
    button.stop()
    button.start(str(tmp_path / "rec"))
    assert button.recorder is None and button.text() == "Record…"
    assert (
        button.banner.message.startswith("Not recording:")
        and "already holds a recording" in button.banner.message
    )


def test_a_full_disk_stops_the_recording_and_says_so(button, qtbot, tmp_path, monkeypatch):
    button.start(str(tmp_path / "rec"))
    qtbot.waitUntil(lambda: button.recorder.written >= 2, timeout=20000)
    real = os.write

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    qtbot.waitUntil(lambda: button.recorder is None, timeout=10000)  # stopped by itself
    monkeypatch.setattr(os, "write", real)
    s = button.summary
    assert s.error.startswith(f"cannot write in {tmp_path / 'rec'}: the disk is full; {s.written} pairs kept")
    assert button.banner.message == s.sentence() and "Stopped early" in s.sentence()
    assert "stopped early" in button.summary_label.text() and button.text() == "Record…"
    left = sorted(p.name for p in (tmp_path / "rec" / "left").iterdir())
    right = sorted(p.name for p in (tmp_path / "rec" / "right").iterdir())
    assert left == right and len(left) == s.written  # whole pairs only
