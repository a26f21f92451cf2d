"""MisalignmentPanel: the synthetic rig's right-camera roll, pitch, toe-in and vertical offset,
bound to the rig model (every panel shows the rig's one value; an edit on any of them sets it),
so the alignment step can be tried with no hardware."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

# which sign is which, measured on the synthetic rig (image rows grow downwards): pitch +1° moved
# the right view's scene 11 px down, vertical offset +10 mm moved it 1.5 px up, toe-in +2° moved
# it 23 px right, roll +1° read +1.0° on the roll gauge
FIELDS = (
    (
        "roll_deg",
        "Roll (+ clockwise)",
        "°",
        -5.0,
        5.0,
        0.1,
        "+ turns the right camera clockwise, seen from behind the rig",
    ),
    ("pitch_deg", "Pitch (+ up)", "°", -3.0, 3.0, 0.1, "+ tilts the right camera up (its scene sits lower)"),
    (
        "toe_in_deg",
        "Toe-in (+ inwards)",
        "°",
        -5.0,
        5.0,
        0.1,
        "+ turns the right camera towards the left one",
    ),
    (
        "vertical_offset_mm",
        "Vertical offset (+ down)",
        " mm",
        -20.0,
        20.0,
        0.5,
        "+ moves the right camera down",
    ),
)


class MisalignmentPanel(QtWidgets.QGroupBox):
    """Sets ``rig.set_misalignment`` a moment after the user stops editing; shows the rig's
    value whenever it changes (from this panel, another one, a restored setting or a source)."""

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__("Synthetic rig: right camera misalignment", parent)
        self.rig = rig
        form = QtWidgets.QFormLayout(self)
        self.boxes: dict[str, QtWidgets.QDoubleSpinBox] = {}
        for key, label, unit, lo, hi, step, sign in FIELDS:
            b = QtWidgets.QDoubleSpinBox()
            b.setToolTip(sign)
            b.setRange(lo, hi)
            b.setSingleStep(step)
            b.setDecimals(2)
            b.setSuffix(unit)
            b.setKeyboardTracking(False)
            b.valueChanged.connect(self._schedule)
            form.addRow(label, b)
            self.boxes[key] = b
        self._timer = QtCore.QTimer(self, singleShot=True, interval=250)
        self._timer.timeout.connect(self.apply)
        bridge.connect("syntheticChanged", self.show_values, owner=self)
        self.show_values(rig.misalignment)

    def _schedule(self, *_):
        self._timer.start()

    def apply(self):
        """Send the edited values to the rig now."""
        self._timer.stop()
        self.rig.set_misalignment(**self.values())

    def values(self) -> dict:
        return {k: b.value() for k, b in self.boxes.items()}

    def set_values(self, values: dict):
        """Edit the values as the user would (the rig follows)."""
        self.show_values(values)
        self.apply()

    def show_values(self, values: dict):
        for k, v in values.items():
            if k in self.boxes:
                b = self.boxes[k]
                b.blockSignals(True)
                b.setValue(float(v))
                b.blockSignals(False)
