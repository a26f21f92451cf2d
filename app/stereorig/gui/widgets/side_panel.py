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

    def _width(self) -> int:
        """The panel's width, fixed the first time it is laid out: a longer text later (a
        session path, a rejection reason) wraps instead of widening the panel and squeezing
        the views beside it."""
        w = getattr(self, "_fixed_width", None)
        if w is None:
            w = self.widget().sizeHint().width() + self.verticalScrollBar().sizeHint().width()
            if self.isVisible():
                self._fixed_width = w
        return w

    def showEvent(self, event):
        super().showEvent(event)
        self._width()

    def sizeHint(self) -> QtCore.QSize:
        return QtCore.QSize(self._width(), self.widget().sizeHint().height())

    def minimumSizeHint(self) -> QtCore.QSize:
        # as wide as the controls (plus a scroll bar), as short as a few rows
        return QtCore.QSize(self._width(), 120)
