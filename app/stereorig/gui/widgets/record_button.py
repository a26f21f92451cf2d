"""RecordButton: "Record…" on the Depth step: records every captured pair (not only those
processed) into a folder, as two image folders a replay can open, until pressed again."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.depth.scene import Recorder


class RecordButton(QtWidgets.QPushButton):
    """*banner*: where the outcome is said. ``recorder`` is the Recorder while recording."""

    def __init__(self, *, rig, banner, parent=None):
        super().__init__("Record…", parent)
        self.rig, self.banner = rig, banner
        self.recorder: Recorder | None = None
        self._reader = self._tap = None
        self.setCheckable(True)
        self.toggled.connect(self._toggled)

    def _toggled(self, on: bool, folder: str | None = None):
        if on:
            folder = folder or QtWidgets.QFileDialog.getExistingDirectory(self, "Record into folder")
            if not folder:
                self.setChecked(False)
                return
            self.start(folder)
        else:
            self.stop()

    def _show(self, on: bool):
        self.blockSignals(True)
        self.setChecked(on)
        self.blockSignals(False)
        self.setText("Stop recording" if on else "Record…")

    def start(self, folder):
        reader = self.rig.reader
        if reader is None:
            self.setChecked(False)
            self.banner.show_message("Nothing to record: no source is streaming", "warning")
            return
        self.recorder = Recorder(folder)
        self._tap = lambda f, rec=self.recorder: rec.add(f.left, f.right)
        self._reader = reader
        reader.add_tap(self._tap)  # every captured pair, in order, not only processed ones
        self._show(True)

    def stop(self) -> int:
        """Stop recording (what is queued is written); returns the pairs written."""
        rec, self.recorder = self.recorder, None
        if self._reader is not None:
            self._reader.remove_tap(self._tap)
            self._reader = None
        self._show(False)
        if rec is None:
            return 0
        n = rec.close()
        self.banner.show_message(f"Recorded {n} pairs in {rec.folder} (replay: two image folders)", "info")
        return n
