"""MatcherPanel: SGBM/BM presets and every parameter as a labelled control with a tooltip;
changes apply live (debounced) to the rig's matcher, and the panel follows the rig's matcher
whoever changes it; parameter sets save to and load from a file. The controls' limits are the
core's (matching.PARAM_RANGES; the block size's per algorithm, BLOCK_SIZE_LIMITS)."""

from __future__ import annotations

from dataclasses import fields

from PySide6 import QtCore, QtWidgets

from stereorig.core.depth.matching import (
    BLOCK_SIZE_LIMITS,
    PARAM_HELP,
    PARAM_RANGES,
    SGBM_MODES,
    MatcherParams,
    preset,
    presets,
)
from stereorig.core.errors import StereorigError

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
    "auto_range": "Auto range",  # "(follows the scene)" in its tooltip: it widened the panel at 1366
}


class MatcherPanel(QtWidgets.QGroupBox):
    """Edits set ``rig.set_matcher``; the rig's ``matcherChanged`` (through *bridge*) sets the
    controls. ``paramsChanged`` follows each edit the panel applied."""

    paramsChanged = QtCore.Signal(object)  # MatcherParams

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__("Matcher", parent)
        self.rig = rig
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
                w.currentTextChanged.connect(self._block_size_limits)
                w.currentTextChanged.connect(self._changed)
            elif name == "mode":
                w = QtWidgets.QComboBox()
                w.addItems(list(SGBM_MODES))
                w.currentTextChanged.connect(self._changed)
            elif name in ("lr_tolerance", "scale"):
                lo, hi, step = PARAM_RANGES[name]
                w = QtWidgets.QDoubleSpinBox(minimum=lo, maximum=hi, singleStep=step, decimals=2)
                w.setKeyboardTracking(False)
                w.valueChanged.connect(self._changed)
            elif name in PARAM_RANGES:
                lo, hi, step = PARAM_RANGES[name]
                w = QtWidgets.QSpinBox(minimum=lo, maximum=hi, singleStep=step)
                if name in ("p1", "p2") and lo == 0:  # 0: OpenCV's usual 8 (32) x block size²
                    w.setSpecialValueText("auto")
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
        # a range typed by hand is searched as given (as --num-disparities on the command line)
        self.controls["num_disparities"].valueChanged.connect(self._range_set_by_hand)
        self._block_size_limits()
        self.set_params(rig.matcher)
        bridge.connect("matcherChanged", self._follow, owner=self)

    def _block_size_limits(self, *_):
        """The block size offers what the algorithm takes (SGBM at most 11, BM 5 and up)."""
        box, algorithm = self.controls.get("block_size"), self.controls.get("algorithm")
        if box is not None and algorithm is not None:  # (not while the controls are being made)
            box.setRange(*BLOCK_SIZE_LIMITS[algorithm.currentText()])

    def _follow(self, params: MatcherParams):
        """The rig's matcher changed (here, on another step, by Tune or a loaded file)."""
        try:
            same = self.params() == params
        except StereorigError:  # the controls hold a combination being edited, not valid yet
            same = False
        if not same:
            self.set_params(params)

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
        auto = self.controls["auto_range"].isChecked()
        self.set_params(preset(name, num_disparities=nd, auto_range=auto), emit=True)

    def _range_set_by_hand(self, *_):
        if not self._loading:
            self.controls["auto_range"].setChecked(False)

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
        self.rig.set_matcher(p)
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
