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

    def add(self, line: str) -> int | None:
        """Add *line*; returns its row (None for an empty line)."""
        if not line:
            return None
        self.list.addItem(line)
        return self.list.count() - 1

    def replace(self, row: int, line: str):
        """The entry of *row* says *line* now (the frozen frame measured again)."""
        item = self.list.item(row)
        if item is not None and line:
            item.setText(line)

    def lines(self) -> list[str]:
        return [self.list.item(i).text() for i in range(self.list.count())]
