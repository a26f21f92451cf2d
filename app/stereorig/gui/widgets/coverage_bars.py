"""CoverageBars: how much of the x, y, size and skew ranges the kept poses cover (as ROS
camera_calibration shows them)."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class CoverageBars(QtWidgets.QGroupBox):
    NAMES = ("x", "y", "size", "skew")

    def __init__(self, parent=None):
        super().__init__("Coverage", parent)
        form = QtWidgets.QFormLayout(self)
        self.bars = {}
        for n in self.NAMES:
            b = QtWidgets.QProgressBar()
            b.setRange(0, 100)
            b.setAlignment(QtCore.Qt.AlignCenter)
            form.addRow(n.upper() if n in "xy" else n.capitalize(), b)
            self.bars[n] = b

    def set_coverage(self, cov: dict):
        for n, b in self.bars.items():
            v = int(round(100 * float(cov.get(n, 0.0))))
            b.setValue(v)
            colour = "#34a853" if v >= 60 else "#fbbc04" if v >= 30 else "#ea4335"
            # a style sheet on the chunk alone left the text drawn in the bar's top-left corner
            b.setStyleSheet(
                "QProgressBar{text-align:center; border:1px solid #b0b0b0; border-radius:3px; "
                f"background:#ffffff;}} QProgressBar::chunk{{background:{colour};}}"
            )

    def values(self) -> dict:
        return {n: b.value() / 100 for n, b in self.bars.items()}
