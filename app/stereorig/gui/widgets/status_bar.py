"""StatusBar: the window's status bar, whose texts never run into each other. At 1366 px the
temporary message ("Session opened: … board checkerb") was cut off by the permanent texts on its
right with no gap and no sign that it went on. Here the message is a label of its own that elides
("…") at its width, with the whole text in its tooltip; the permanent texts on the right are
ElidedLabels with a maximum width, so the message keeps at least the rest of the bar."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class ElidedLabel(QtWidgets.QLabel):
    """A one-line label that shows "…" where its text does not fit (then the whole text leads its
    tooltip). ``text()`` is the whole text."""

    def __init__(self, text: str = "", max_width: int | None = None, parent=None):
        super().__init__(parent)
        self._full = ""
        self._own_tip = ""
        if max_width:
            self.setMaximumWidth(max_width)
        self.setSizePolicy(QtWidgets.QSizePolicy.Preferred, QtWidgets.QSizePolicy.Preferred)
        self.setText(text)

    def setText(self, text: str):  # noqa: N802 (Qt's name)
        self._full = text or ""
        self._elide()
        self.updateGeometry()

    def text(self) -> str:
        return self._full

    def setToolTip(self, tip: str):  # noqa: N802
        self._own_tip = tip or ""
        self._elide()

    def sizeHint(self) -> QtCore.QSize:  # noqa: N802
        h = super().sizeHint()
        w = self.fontMetrics().horizontalAdvance(self._full) + 2 * self.margin() + 4
        return QtCore.QSize(min(w, self.maximumWidth()), h.height())

    def minimumSizeHint(self) -> QtCore.QSize:  # noqa: N802
        h = super().minimumSizeHint()
        return QtCore.QSize(
            min(self.fontMetrics().horizontalAdvance("MMMM…"), self.sizeHint().width()), h.height()
        )

    def resizeEvent(self, ev):  # noqa: N802
        super().resizeEvent(ev)
        self._elide()

    def elided(self) -> bool:
        return super().text() != self._full

    def _elide(self):
        width = max(0, self.contentsRect().width() - 2 * self.margin())
        shown = (
            self.fontMetrics().elidedText(self._full, QtCore.Qt.ElideRight, width) if width else self._full
        )
        super().setText(shown)
        super().setToolTip(
            "\n".join(t for t in (self._full if shown != self._full else "", self._own_tip) if t)
        )


class StatusBar(QtWidgets.QStatusBar):
    """showMessage/clearMessage/currentMessage as QStatusBar's, drawn in an ElidedLabel on the
    left (stretching) with a gap before the permanent widgets."""

    GAP_PX = 16

    def __init__(self, parent=None):
        super().__init__(parent)
        self.message = ElidedLabel("")
        self.message.setContentsMargins(0, 0, self.GAP_PX, 0)
        self.message.setSizePolicy(QtWidgets.QSizePolicy.Ignored, QtWidgets.QSizePolicy.Preferred)
        self.addWidget(self.message, 1)
        self._timer = QtCore.QTimer(self, singleShot=True)
        self._timer.timeout.connect(self.clearMessage)

    def showMessage(self, text: str, timeout: int = 0):  # noqa: N802
        self.message.setText(text)
        if timeout > 0:
            self._timer.start(timeout)
        else:
            self._timer.stop()
        self.messageChanged.emit(text)

    def clearMessage(self):  # noqa: N802
        self._timer.stop()
        if self.message.text():
            self.message.setText("")
            self.messageChanged.emit("")

    def currentMessage(self) -> str:  # noqa: N802
        return self.message.text()
