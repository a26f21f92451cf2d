"""AlignBoardField: the board the Align gauges look for (its corners are unambiguous where
feature matches on its repeated squares are not), as the spec text the command line takes;
empty: feature matches only."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.boards import BoardSpec, parse_board_spec
from stereorig.core.errors import BoardError

DEFAULT_BOARD = "checkerboard:9x6:25"  # the Capture step's default


class AlignBoardField(QtWidgets.QWidget):
    changed = QtCore.Signal(object)  # the BoardSpec, or None

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QFormLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.edit = QtWidgets.QLineEdit(DEFAULT_BOARD)
        self.edit.setPlaceholderText("none: feature matches only")
        self.edit.setToolTip(
            "The board you may hold in view, e.g. checkerboard:9x6:25 (inner corners) or "
            "charuco:9x6:25:18:DICT_5X5_100. When it is in both views, the gauges are read from its "
            "corners; feature matches on its repeated squares can be wrong by tens of pixels."
        )
        self.edit.editingFinished.connect(self._edited)
        lay.addRow("Board in view", self.edit)
        self.error = QtWidgets.QLabel("")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color:#c5221f;")
        self.error.hide()
        lay.addRow(self.error)
        self._spec: BoardSpec | None = parse_board_spec(DEFAULT_BOARD)

    def spec(self) -> BoardSpec | None:
        return self._spec

    def set_spec(self, spec: BoardSpec | str | None):
        """Show *spec* (a session's board, a restored setting) and use it."""
        text = spec.to_spec() if isinstance(spec, BoardSpec) else (spec or "")
        self.edit.setText(text)
        self._edited()

    def _edited(self):
        text = self.edit.text().strip()
        try:
            spec = parse_board_spec(text) if text else None
        except BoardError as e:
            self.error.setText(f"{e} (the gauges use feature matches meanwhile)")
            self.error.show()
            spec = None
        else:
            self.error.hide()
        if spec != self._spec:
            self._spec = spec
            self.changed.emit(spec)
