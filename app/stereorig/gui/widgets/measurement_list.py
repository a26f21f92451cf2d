"""MeasurementList: the Depth step's list of kept read-outs (Freeze adds one), copyable."""

from __future__ import annotations

from PySide6 import QtWidgets


class MeasurementList(QtWidgets.QGroupBox):
    def __init__(self, parent=None):
        super().__init__("Measurements (Freeze adds one)", parent)
        self.list = QtWidgets.QListWidget()
        self.list.setSelectionMode(QtWidgets.QAbstractItemView.ExtendedSelection)
        self.list.setToolTip("Freeze (Space) adds the current read-out; Copy measurements copies them")
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.list)
        lay.setContentsMargins(4, 4, 4, 4)

    def add(self, line: str):
        if line:
            self.list.addItem(line)

    def lines(self) -> list[str]:
        return [self.list.item(i).text() for i in range(self.list.count())]
