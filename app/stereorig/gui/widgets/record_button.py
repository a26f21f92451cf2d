"""RecordButton: "Record…" on the Depth step: records every captured pair (not only those
processed) into a folder a replay opens, with its manifest (times, rate, source, calibration;
core.acquire.recording), in the format its box names, until pressed again. At Stop it says what
was written and dropped, and keeps saying it beside the button (the banner gives way to the next
frame)."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.acquire.recording import Recorder, RecordingSummary
from stereorig.core.errors import StereorigError

FORMAT_CHOICES = (  # (box text, format, what it costs: measured, docs/formats.md)
    ("PNG", "png", "lossless, ~30 MB/s at 640x480 30 fps"),
    ("FFV1 video", "ffv1", "lossless video (.mkv), about half of PNG's size"),
    ("JPEG 95", "jpeg", "JPEG at quality 95: smallest, not lossless"),
)


class RecordButton(QtWidgets.QWidget):
    """*banner*: where the outcome is said at once. ``recorder`` is the Recorder while recording;
    ``summary`` the last recording's RecordingSummary (also shown in ``summary_label``)."""

    def __init__(self, *, rig, banner, parent=None):
        super().__init__(parent)
        self.rig, self.banner = rig, banner
        self.recorder: Recorder | None = None
        self.summary: RecordingSummary | None = None
        self._reader = self._tap = None
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.button = QtWidgets.QPushButton("Record…")
        self.button.setCheckable(True)
        self.button.toggled.connect(self._toggled)
        self.format_box = QtWidgets.QComboBox()
        for text, fmt, cost in FORMAT_CHOICES:
            self.format_box.addItem(text, fmt)
            self.format_box.setItemData(self.format_box.count() - 1, cost, 3)  # ToolTipRole
        self.format_box.setToolTip(
            "What the recording is written as (docs/formats.md: its size and its depth error)"
        )
        self.summary_label = QtWidgets.QLabel("")
        self.summary_label.setVisible(False)
        for w in (self.button, self.format_box, self.summary_label):
            lay.addWidget(w)
        # a recording the disk stopped (full, read-only) is stopped here and said at once
        self._watch = QtCore.QTimer(self, interval=500)
        self._watch.timeout.connect(self._check)

    def _check(self):
        if self.recorder is not None and self.recorder.error:
            self.stop()

    # the QPushButton's face, for callers that treated this widget as the button
    def isChecked(self) -> bool:
        return self.button.isChecked()

    def setChecked(self, on: bool):
        self.button.setChecked(on)

    def text(self) -> str:
        return self.button.text()

    @property
    def format(self) -> str:
        return self.format_box.currentData()

    def set_format(self, fmt: str):
        i = self.format_box.findData(fmt)
        if i < 0:
            raise ValueError(f"unknown recording format {fmt}")
        self.format_box.setCurrentIndex(i)

    def _toggled(self, on: bool, folder: str | None = None):
        if on:
            folder = folder or QtWidgets.QFileDialog.getExistingDirectory(self, "Record into folder")
            if not folder:
                self._show(False)
                return
            self.start(folder)
        else:
            self.stop()

    def _show(self, on: bool):
        self.button.blockSignals(True)
        self.button.setChecked(on)
        self.button.blockSignals(False)
        self.button.setText("Stop recording" if on else "Record…")
        self.format_box.setEnabled(not on)

    def start(self, folder):
        reader = self.rig.reader
        if reader is None:
            self._show(False)
            self.banner.show_message("Nothing to record: no source is streaming", "warning")
            return
        src = reader.source
        try:
            self.recorder = Recorder(
                folder,
                self.format,
                source_name=getattr(src, "name", ""),
                nominal_fps=float(getattr(src, "fps", 0.0) or 0.0),
                calibration=getattr(self.rig, "calibration", None),
            )
        except StereorigError as e:  # an old recording there, a read-only folder...
            self._show(False)
            self.banner.show_message(f"Not recording: {e}", "error")
            return
        self._tap = self.recorder.add_frame
        self._reader = reader
        reader.add_tap(self._tap)  # every captured pair, in order, not only processed ones
        self.summary_label.setText("recording…")
        self.summary_label.setVisible(True)
        self._watch.start()
        self._show(True)

    def stop(self) -> int:
        """Stop recording (what is queued is written); returns the pairs written and says, in
        the banner and beside the button, what was written and dropped."""
        rec, self.recorder = self.recorder, None
        self._watch.stop()
        if self._reader is not None:
            self._reader.remove_tap(self._tap)
            self._reader = None
        self._show(False)
        if rec is None:
            return 0
        s = self.summary = rec.close()
        self.banner.show_message(s.sentence(), "error" if s.error else "info")
        short = f"last: {s.written} pairs, {s.dropped} dropped, {s.seconds:.1f} s, {s.bytes / 2**20:.0f} MB"
        self.summary_label.setText(short + (" (stopped early)" if s.error else ""))
        self.summary_label.setToolTip(s.sentence())
        return s.written
