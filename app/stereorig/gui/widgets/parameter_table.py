"""ParameterTable: the calibrated parameters with their standard deviations and the field of
view of each camera."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.calibrate.report import parameter_rows

__all__ = ["ParameterTable", "parameter_rows"]


class ParameterTable(QtWidgets.QTableWidget):
    def __init__(self, parent=None):
        super().__init__(0, 3, parent)
        self.setHorizontalHeaderLabels(["parameter", "value", "std. dev."])
        self.horizontalHeader().setStretchLastSection(True)
        self.verticalHeader().setVisible(False)
        self.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)

    def set_calibration(self, calib):
        rows = parameter_rows(calib)
        self.setRowCount(len(rows))
        for r, row in enumerate(rows):
            for c, text in enumerate(row):
                self.setItem(r, c, QtWidgets.QTableWidgetItem(text))
        self.resizeColumnsToContents()

    def value(self, name: str) -> str:
        for r in range(self.rowCount()):
            if self.item(r, 0).text() == name:
                return self.item(r, 1).text()
        raise KeyError(name)
