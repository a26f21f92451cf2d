"""Banner: a coloured message strip with an optional action button (errors, warnings)."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

STYLES = {
    "error": "background:#fce8e6; color:#a50e0e; border:1px solid #f28b82;",
    "warning": "background:#fef7e0; color:#7a4f01; border:1px solid #fdd663;",
    "info": "background:#e8f0fe; color:#174ea6; border:1px solid #aecbfa;",
}


class Banner(QtWidgets.QFrame):
    actionClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(8, 4, 8, 4)
        self.text = QtWidgets.QLabel()
        self.text.setWordWrap(True)
        self.text.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        self.button = QtWidgets.QPushButton()
        self.button.clicked.connect(self.actionClicked)
        self.close_button = QtWidgets.QToolButton(text="✕")
        self.close_button.clicked.connect(self.hide)
        lay.addWidget(self.text, 1)
        lay.addWidget(self.button)
        lay.addWidget(self.close_button)
        self.hide()

    def show_message(self, text: str, kind: str = "error", action: str = ""):
        self.setStyleSheet(f"QFrame{{{STYLES.get(kind, STYLES['info'])} border-radius:4px;}}")
        self.text.setText(text)
        self.button.setText(action)
        self.button.setVisible(bool(action))
        self.show()

    @property
    def message(self) -> str:
        return self.text.text() if self.isVisible() else ""
