"""CalibOptionsPanel: the Calibrate step's options (lens model, distortion terms, rectification
alpha, a ruler baseline and the rig's working distance), read as one CalibOptions."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.calibration import CalibOptions
from stereorig.core.rig import WORKING_DISTANCE_RANGE_M

MODELS = [
    ("radial2", "2 radial coefficients"),
    ("radial3", "3 radial coefficients"),
    ("rational", "rational model"),
    ("fisheye", "fisheye (wide angle, Kannala–Brandt)"),
]


class CalibOptionsPanel(QtWidgets.QGroupBox):
    """The options box. The working distance is the rig's (``rig.set_working_distance``; a
    change made elsewhere shows here); *measuredChanged* carries the ruler baseline (mm, 0: not
    measured); *failed* a sentence when the rig refuses a value."""

    measuredChanged = QtCore.Signal(float)
    failed = QtCore.Signal(str)

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__("Options", parent)
        self.rig = rig
        form = QtWidgets.QFormLayout(self)
        self.model = QtWidgets.QComboBox()
        for key, text in MODELS:
            self.model.addItem(text, key)
        self.model.setCurrentIndex(1)
        self.model.setToolTip(
            "Radial and rational: OpenCV's pinhole distortion, for lenses up to ~100°. Fisheye: "
            "the Kannala–Brandt model (cv2.fisheye, ROS 'equidistant') for 100-180° webcams"
        )
        self.tangential = QtWidgets.QCheckBox("Tangential distortion", checked=True)
        self.fix_pp = QtWidgets.QCheckBox("Fix principal point at the centre")
        self.fix_aspect = QtWidgets.QCheckBox("Fix aspect ratio (square pixels)")
        self.board_warp = QtWidgets.QCheckBox("Solve the board's bow", checked=True)
        self.board_warp.setToolTip(
            "A printed board is not flat: solve how far its middle stands out (two numbers) with "
            "the cameras. A bow of 0.8 mm left out puts the focal lengths ~0.9 % off"
        )
        self.alpha = QtWidgets.QDoubleSpinBox(minimum=0, maximum=1, value=0, singleStep=0.1, decimals=2)
        self.alpha.setToolTip("Rectification: 0 keeps valid pixels only, 1 keeps every source pixel")
        self.measured = QtWidgets.QDoubleSpinBox(minimum=0, maximum=5000, value=0, decimals=1, suffix=" mm")
        self.measured.setSpecialValueText("not measured")
        self.measured.setToolTip("The baseline you measured with a ruler, to check the calibration against")
        self.measured.setKeyboardTracking(False)
        self.measured.valueChanged.connect(self.measuredChanged.emit)
        lo, hi = WORKING_DISTANCE_RANGE_M
        self.working = QtWidgets.QDoubleSpinBox(
            minimum=lo, maximum=hi, value=rig.working_distance_m, decimals=2, singleStep=0.1, suffix=" m"
        )
        self.working.setKeyboardTracking(False)  # one change when the typing is done, not per key
        self.working.setToolTip(
            "The distance you will measure at: the cross-validation reports how well the "
            "calibration holds there"
        )
        self.working.valueChanged.connect(self._working_changed)
        self.model.currentIndexChanged.connect(self._model_changed)
        form.addRow("Lens model", self.model)
        form.addRow(self.tangential)
        form.addRow(self.fix_pp)
        form.addRow(self.fix_aspect)
        form.addRow(self.board_warp)
        form.addRow("Rectification alpha", self.alpha)
        form.addRow("Ruler baseline", self.measured)
        form.addRow("Working distance", self.working)
        bridge.connect("workingDistanceChanged", self._working_distance_changed, owner=self)

    def _model_changed(self, *_):
        """The fisheye model has no tangential terms and estimates fx and fy apart."""
        fisheye = self.model.currentData() == "fisheye"
        for box in (self.tangential, self.fix_aspect):
            box.setEnabled(not fisheye)
            box.setToolTip("not part of the fisheye model" if fisheye else "")

    def _working_changed(self, value: float):
        try:
            self.rig.set_working_distance(value)
        except ValueError as e:
            self.failed.emit(str(e))

    def _working_distance_changed(self, metres: float):
        if abs(self.working.value() - metres) > 1e-9:
            self.working.setValue(metres)

    def options(self, exclude=frozenset()) -> CalibOptions:
        return CalibOptions(
            model=self.model.currentData(),
            tangential=self.tangential.isChecked(),
            fix_principal_point=self.fix_pp.isChecked(),
            fix_aspect_ratio=self.fix_aspect.isEnabled() and self.fix_aspect.isChecked(),
            alpha=self.alpha.value(),
            board_warp=self.board_warp.isChecked(),
            exclude=frozenset(exclude),
        )

    def measured_mm(self) -> float | None:
        return self.measured.value() or None

    def settings(self) -> dict:
        return {
            "model": self.model.currentData(),
            "tangential": self.tangential.isChecked(),
            "fix_principal_point": self.fix_pp.isChecked(),
            "fix_aspect_ratio": self.fix_aspect.isChecked(),
            "alpha": self.alpha.value(),
            "board_warp": self.board_warp.isChecked(),
            "measured_baseline_mm": self.measured.value(),
        }

    def restore(self, s: dict):
        i = self.model.findData(s.get("model"))
        if i >= 0:
            self.model.setCurrentIndex(i)
        for key, box in (
            ("tangential", self.tangential),
            ("fix_principal_point", self.fix_pp),
            ("fix_aspect_ratio", self.fix_aspect),
            ("board_warp", self.board_warp),
        ):
            if isinstance(s.get(key), bool):
                box.setChecked(s[key])
        if isinstance(s.get("alpha"), (int, float)):
            self.alpha.setValue(float(s["alpha"]))
        if isinstance(s.get("measured_baseline_mm"), (int, float)):
            self.measured.setValue(float(s["measured_baseline_mm"]))
