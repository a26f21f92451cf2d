"""SettingsWarning: a line that says when the cameras run with other settings, or are other
cameras, than those the calibration was made with (autofocus changes the focal length); hidden
otherwise. It checks again when the calibration or the source changes."""

from __future__ import annotations

from PySide6 import QtWidgets


class SettingsWarning(QtWidgets.QLabel):
    def __init__(self, *, rig, bridge, parent=None):
        super().__init__("", parent)
        self.rig = rig
        self.setWordWrap(True)
        self.setStyleSheet("color:#b06000; font-weight:600;")
        self.hide()
        bridge.connect("calibrationChanged", lambda *_: self.check(), owner=self)
        bridge.connect("sourceChanged", lambda *_: self.check(), owner=self)

    def check(self) -> list[str]:
        """The differences found (and shown), [] when there are none."""
        msgs = self.rig.settings_mismatch()
        self.setText(
            "These cameras differ from the calibration's — depth may be off: " + "; ".join(msgs) + "."
            if msgs
            else ""
        )
        self.setVisible(bool(msgs))
        return msgs
