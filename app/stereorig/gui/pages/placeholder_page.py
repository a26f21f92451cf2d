"""A step whose page is not built yet: says so, and what it will do."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class PlaceholderPage(QtWidgets.QWidget):
    def __init__(self, *, controller, title: str, text: str, cli: str = "", parent=None):
        super().__init__(parent)
        self.title = title
        self.controller = controller
        lay = QtWidgets.QVBoxLayout(self)
        lay.addStretch(1)
        head = QtWidgets.QLabel(
            f"<h2>{title}</h2><p>This step is not built yet.</p><p>{text}</p>"
            + (f"<p>Meanwhile the command line does it: <code>{cli}</code></p>" if cli else "")
        )
        head.setWordWrap(True)
        head.setAlignment(QtCore.Qt.AlignCenter)
        head.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        lay.addWidget(head)
        lay.addStretch(2)
