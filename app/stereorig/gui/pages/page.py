"""Page: what every workflow step's page is to the window. A page lays out widgets and binds
them to the rig model; it owns none of the rig's state (source, calibration, session, matcher,
misalignment, range rows), so a change made anywhere shows on every page."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.rig import Rig
from stereorig.gui.bridge import RigBridge


class Page(QtWidgets.QWidget):
    """Base of the step pages. ``KEY`` names the page's consumer in the rig's live loop (""
    when it has none); ``refresh_view`` is called on the window's repaint timer and when that
    consumer has a new result; ``settings``/``restore`` carry the page's own view options (a
    dict of JSON values; unknown or bad values are ignored)."""

    title = ""
    KEY = ""

    def __init__(self, *, rig: Rig, bridge: RigBridge, parent=None):
        super().__init__(parent)
        self.rig = rig
        self.bridge = bridge

    def activate(self):
        """The page became visible."""

    def deactivate(self):
        """Another page became visible."""

    def refresh_view(self):
        """Draw the newest frame or result (GUI thread; drawing only)."""

    def settings(self) -> dict:
        return {}

    def restore(self, s: dict):
        """Apply saved view options."""

    def shutdown(self):
        """The window is closing."""
