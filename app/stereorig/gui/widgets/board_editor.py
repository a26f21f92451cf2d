"""BoardEditor: checkerboard or ChArUco with its dimensions; builds a BoardSpec."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.boards import ARUCO_DICTS, BoardSpec, parse_board_spec
from stereorig.core.errors import BoardError


class BoardEditor(QtWidgets.QGroupBox):
    changed = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__("Board", parent)
        form = QtWidgets.QFormLayout(self)
        self.kind = QtWidgets.QComboBox()
        self.kind.addItems(["checkerboard", "charuco"])
        self.cols = QtWidgets.QSpinBox(minimum=2, maximum=40, value=9)
        self.rows = QtWidgets.QSpinBox(minimum=2, maximum=40, value=6)
        self.square = QtWidgets.QDoubleSpinBox(minimum=1, maximum=500, value=25, decimals=2, suffix=" mm")
        self.marker = QtWidgets.QDoubleSpinBox(minimum=1, maximum=500, value=18, decimals=2, suffix=" mm")
        self.dictionary = QtWidgets.QComboBox()
        self.dictionary.addItems(sorted(ARUCO_DICTS))
        self.dictionary.setCurrentText("DICT_5X5_100")
        self.counts_label = QtWidgets.QLabel("Inner corners")
        form.addRow("Type", self.kind)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.cols)
        row.addWidget(QtWidgets.QLabel("x"))
        row.addWidget(self.rows)
        form.addRow(self.counts_label, row)
        form.addRow("Square", self.square)
        form.addRow("Marker", self.marker)
        form.addRow("Dictionary", self.dictionary)
        self.error = QtWidgets.QLabel("")
        self.error.setStyleSheet("color:#c5221f;")
        self.error.setWordWrap(True)
        form.addRow(self.error)
        for w in (self.cols, self.rows, self.square, self.marker):
            w.valueChanged.connect(self._changed)
        self.kind.currentIndexChanged.connect(self._changed)
        self.dictionary.currentIndexChanged.connect(self._changed)
        self._changed()

    def _changed(self, *_):
        charuco = self.kind.currentText() == "charuco"
        self.counts_label.setText("Squares" if charuco else "Inner corners")
        self.marker.setEnabled(charuco)
        self.dictionary.setEnabled(charuco)
        try:
            self.spec()
            self.error.setText("")
        except BoardError as e:
            self.error.setText(str(e))
        self.changed.emit()

    def spec(self) -> BoardSpec:
        if self.kind.currentText() == "charuco":
            return BoardSpec(
                "charuco",
                self.cols.value(),
                self.rows.value(),
                self.square.value(),
                self.marker.value(),
                self.dictionary.currentText(),
            )
        return BoardSpec("checkerboard", self.cols.value(), self.rows.value(), self.square.value())

    def set_spec(self, spec: BoardSpec | str):
        if isinstance(spec, str):
            spec = parse_board_spec(spec)
        self.kind.setCurrentText(spec.kind)
        self.cols.setValue(spec.cols)
        self.rows.setValue(spec.rows)
        self.square.setValue(spec.square_mm)
        if spec.kind == "charuco":
            self.marker.setValue(spec.marker_mm)
            self.dictionary.setCurrentText(spec.dictionary)
