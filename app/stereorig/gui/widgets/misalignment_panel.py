"""MisalignmentPanel: the synthetic rig's right-camera roll, pitch, toe-in and vertical offset,
so the alignment step can be tried with no hardware."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

FIELDS = (
    ("roll_deg", "Roll", "°", -5.0, 5.0, 0.1),
    ("pitch_deg", "Pitch", "°", -3.0, 3.0, 0.1),
    ("toe_in_deg", "Toe-in", "°", -5.0, 5.0, 0.1),
    ("vertical_offset_mm", "Vertical offset", " mm", -20.0, 20.0, 0.5),
)


class MisalignmentPanel(QtWidgets.QGroupBox):
    """Emits ``changed(dict)`` a moment after the user stops editing."""

    changed = QtCore.Signal(dict)

    def __init__(self, parent=None):
        super().__init__("Synthetic rig: right camera misalignment", parent)
        form = QtWidgets.QFormLayout(self)
        self.boxes: dict[str, QtWidgets.QDoubleSpinBox] = {}
        for key, label, unit, lo, hi, step in FIELDS:
            b = QtWidgets.QDoubleSpinBox()
            b.setRange(lo, hi)
            b.setSingleStep(step)
            b.setDecimals(2)
            b.setSuffix(unit)
            b.setKeyboardTracking(False)
            b.valueChanged.connect(self._schedule)
            form.addRow(label, b)
            self.boxes[key] = b
        self._timer = QtCore.QTimer(self, singleShot=True, interval=250)
        self._timer.timeout.connect(lambda: self.changed.emit(self.values()))

    def _schedule(self, *_):
        self._timer.start()

    def values(self) -> dict:
        return {k: b.value() for k, b in self.boxes.items()}

    def set_values(self, values: dict, emit: bool = False):
        for k, v in values.items():
            if k in self.boxes:
                b = self.boxes[k]
                b.blockSignals(True)
                b.setValue(float(v))
                b.blockSignals(False)
        if emit:
            self.changed.emit(self.values())
