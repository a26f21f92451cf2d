"""Gauge: a named value with its unit and a tolerance colour (green within, red outside)."""

from __future__ import annotations

import math

from PySide6 import QtWidgets


class Gauge(QtWidgets.QFrame):
    def __init__(self, name: str, unit: str = "", fmt: str = "{:+.2f}", parent=None):
        super().__init__(parent)
        self.setFrameShape(QtWidgets.QFrame.StyledPanel)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(8, 4, 8, 4)
        self.name = QtWidgets.QLabel(name)
        self.name.setStyleSheet("color:#5f6368; font-size:11px;")
        self.value_label = QtWidgets.QLabel("–")
        self.value_label.setStyleSheet("font-size:20px; font-weight:600;")
        lay.addWidget(self.name)
        lay.addWidget(self.value_label)
        self.unit, self.fmt = unit, fmt
        self.value = float("nan")
        self.ok: bool | None = None

    def set_value(self, value: float, ok: bool | None):
        self.value, self.ok = value, ok
        text = (
            "–"
            if value is None or not math.isfinite(value)
            else self.fmt.format(value) + (f" {self.unit}" if self.unit else "")
        )
        colour = {None: "#5f6368", True: "#188038", False: "#c5221f"}[ok]
        self.value_label.setText(text)
        self.value_label.setStyleSheet(f"font-size:20px; font-weight:600; color:{colour};")
