"""MatcherPanel: SGBM/BM presets and every parameter as a labelled control with a tooltip;
changes apply live (debounced); parameter sets save to and load from a file."""

from __future__ import annotations

from dataclasses import fields

from PySide6 import QtCore, QtWidgets

from stereorig.core.depth.matching import PARAM_HELP, SGBM_MODES, MatcherParams, preset, presets
from stereorig.core.errors import StereorigError

RANGES = {  # minimum, maximum, step of each integer parameter's control
    "min_disparity": (-128, 256, 1),
    "num_disparities": (16, 512, 16),
    "block_size": (1, 255, 2),
    "p1": (0, 100000, 10),
    "p2": (0, 400000, 10),
    "disp12_max_diff": (-1, 64, 1),
    "pre_filter_cap": (1, 63, 1),
    "uniqueness_ratio": (0, 100, 1),
    "speckle_window_size": (0, 1000, 10),
    "speckle_range": (0, 64, 1),
}


# the names a technician reads (the settings files and the command line keep OpenCV's)
LABELS = {
    "mode": "SGBM mode",
    "num_disparities": "Disparities searched",
    "min_disparity": "Min disparity",
    "p1": "Smoothness P1",
    "p2": "Smoothness P2",
    "disp12_max_diff": "Left-right max diff (OpenCV)",
    "pre_filter_cap": "Prefilter cap",
    "speckle_window_size": "Speckle window",
    "speckle_range": "Speckle range",
    "gaussian_prefilter": "Gaussian prefilter",
    "lr_check": "Left-right check",
    "lr_tolerance": "Left-right tolerance",
    "fill_holes": "Fill holes",
    "scale": "Matching scale",
    "pad_border": "Pad left border",
    "edge_median": "Edge-aware median",
}


class MatcherPanel(QtWidgets.QGroupBox):
    paramsChanged = QtCore.Signal(object)  # MatcherParams

    def __init__(self, parent=None):
        super().__init__("Matcher", parent)
        form = QtWidgets.QFormLayout(self)
        self.preset = QtWidgets.QComboBox()
        self.preset.addItems(list(presets()))
        self.preset.setCurrentText("fast")
        self.preset.currentTextChanged.connect(self._preset_changed)
        form.addRow("Preset", self.preset)
        self.controls: dict[str, QtWidgets.QWidget] = {}
        for f in fields(MatcherParams):
            name = f.name
            if name == "algorithm":
                w = QtWidgets.QComboBox()
                w.addItems(["sgbm", "bm"])
                w.currentTextChanged.connect(self._changed)
            elif name == "mode":
                w = QtWidgets.QComboBox()
                w.addItems(list(SGBM_MODES))
                w.currentTextChanged.connect(self._changed)
            elif name in RANGES:
                lo, hi, step = RANGES[name]
                w = QtWidgets.QSpinBox(minimum=lo, maximum=hi, singleStep=step)
                if name in ("p1", "p2") and lo == 0:  # 0: OpenCV's usual 8 (32) x block size²
                    w.setSpecialValueText("auto")
                w.setKeyboardTracking(False)
                w.valueChanged.connect(self._changed)
            elif name in ("lr_tolerance", "scale"):
                w = QtWidgets.QDoubleSpinBox(
                    minimum=0.1 if name == "scale" else 0.0,
                    maximum=1.0 if name == "scale" else 16,
                    singleStep=0.1,
                    decimals=2,
                )
                w.setKeyboardTracking(False)
                w.valueChanged.connect(self._changed)
            else:
                w = QtWidgets.QCheckBox()
                w.toggled.connect(self._changed)
            w.setToolTip(PARAM_HELP.get(name, ""))
            label = QtWidgets.QLabel(LABELS.get(name, name.replace("_", " ").capitalize()))
            label.setToolTip(PARAM_HELP.get(name, ""))
            form.addRow(label, w)
            self.controls[name] = w
        self.error = QtWidgets.QLabel("")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color:#c5221f;")
        form.addRow(self.error)
        row = QtWidgets.QHBoxLayout()
        save, load = QtWidgets.QPushButton("Save…"), QtWidgets.QPushButton("Load…")
        save.clicked.connect(self._save)
        load.clicked.connect(self._load)
        row.addWidget(save)
        row.addWidget(load)
        form.addRow(row)
        self._timer = QtCore.QTimer(self, singleShot=True, interval=150)
        self._timer.timeout.connect(self._emit)
        self._loading = False
        self.set_params(preset("fast"))

    def set_params(self, p: MatcherParams, emit: bool = False):
        self._loading = True
        for name, w in self.controls.items():
            v = getattr(p, name)
            if isinstance(w, QtWidgets.QComboBox):
                w.setCurrentText(str(v))
            elif isinstance(w, QtWidgets.QCheckBox):
                w.setChecked(bool(v))
            else:
                w.setValue(v)
        self._loading = False
        self.error.setText("")
        if emit:
            self._emit()

    def params(self) -> MatcherParams:
        data = {}
        for name, w in self.controls.items():
            if isinstance(w, QtWidgets.QComboBox):
                data[name] = w.currentText()
            elif isinstance(w, QtWidgets.QCheckBox):
                data[name] = w.isChecked()
            else:
                data[name] = w.value()
        return MatcherParams.from_dict(data)

    def _preset_changed(self, name):
        nd = self.controls["num_disparities"].value()
        self.set_params(preset(name, num_disparities=nd), emit=True)

    def _changed(self, *_):
        if not self._loading:
            self._timer.start()

    def _emit(self):
        try:
            p = self.params()
        except StereorigError as e:
            self.error.setText(str(e))
            return
        self.error.setText("")
        self.paramsChanged.emit(p)

    def _save(self):
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save matcher settings", "matcher.json", "JSON (*.json)"
        )
        if path:
            try:
                self.params().save(path)
            except (StereorigError, OSError) as e:
                self.error.setText(str(e))

    def _load(self):
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Load matcher settings", "", "JSON (*.json)")
        if path:
            try:
                self.set_params(MatcherParams.load(path), emit=True)
            except StereorigError as e:
                self.error.setText(str(e))
