"""StepStack: the pages of the workflow steps, one shown at a time. Unlike a plain
QStackedWidget its minimum size is the shown page's, so one wide page (Depth) does not make
the window too wide for a laptop screen on every step."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class StepStack(QtWidgets.QStackedWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.layout().setSizeConstraint(QtWidgets.QLayout.SetNoConstraint)
        self.currentChanged.connect(lambda _: self.updateGeometry())

    def sizeHint(self) -> QtCore.QSize:
        w = self.currentWidget()
        return w.sizeHint() if w is not None else super().sizeHint()

    def minimumSizeHint(self) -> QtCore.QSize:
        w = self.currentWidget()
        return w.minimumSizeHint() if w is not None else super().minimumSizeHint()
