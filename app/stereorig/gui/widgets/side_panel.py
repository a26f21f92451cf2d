"""SidePanel: a page's column of controls that scrolls vertically when the screen is too short
for it (a 1366x768 laptop), instead of making the whole window taller than the screen."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class SidePanel(QtWidgets.QScrollArea):
    """Add controls to ``panel.column`` (a QVBoxLayout); the panel keeps their width."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setWidgetResizable(True)
        self.setFrameShape(QtWidgets.QFrame.NoFrame)
        self.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarAlwaysOff)
        inner = QtWidgets.QWidget()
        self.column = QtWidgets.QVBoxLayout(inner)
        self.column.setContentsMargins(0, 0, 4, 0)
        self.setWidget(inner)
        self.setSizePolicy(QtWidgets.QSizePolicy.Preferred, QtWidgets.QSizePolicy.Expanding)

    def sizeHint(self) -> QtCore.QSize:
        inner = self.widget().sizeHint()
        return QtCore.QSize(inner.width() + self.verticalScrollBar().sizeHint().width(), inner.height())

    def minimumSizeHint(self) -> QtCore.QSize:
        # as wide as the controls (plus a scroll bar), as short as a few rows
        inner = self.widget().minimumSizeHint()
        return QtCore.QSize(inner.width() + self.verticalScrollBar().sizeHint().width(), 120)
