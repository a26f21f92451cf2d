"""Align step (the thesis' Appendix A): live left and right views with centre cross, horizontal
guide lines and grid; anaglyph and blend; edge view; rectified view once calibrated; live
gauges for vertical offset, roll, scale, focus and brightness."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from PySide6 import QtWidgets

from stereorig.core.alignment import AlignmentReport, anaglyph, analyse, blend, edge_view
from stereorig.core.rectification import RectifyMaps, draw_lines
from stereorig.gui.widgets.gauge_panel import AlignmentGauges
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.misalignment_panel import MisalignmentPanel

MODES = ["Side by side", "Anaglyph (red-cyan)", "Blend", "Edges", "Rectified"]


@dataclass
class AlignResult:
    index: int
    report: AlignmentReport
    edges: tuple | None
    poor: tuple[float, float]


def align_job(frame) -> AlignResult:
    """Processor function (off the GUI thread)."""
    r = analyse(frame.left, frame.right)
    el, er = edge_view(frame.left), edge_view(frame.right)
    return AlignResult(frame.index, r, (el[0], el[1], er[0], er[1]), (el[2], er[2]))


class AlignPage(QtWidgets.QWidget):
    title = "Align"
    KEY = "align"

    def __init__(self, *, controller, parent=None):
        super().__init__(parent)
        self.controller = controller
        outer = QtWidgets.QHBoxLayout(self)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        bar = QtWidgets.QHBoxLayout()
        self.mode = QtWidgets.QComboBox()
        self.mode.addItems(MODES)
        self.centre = QtWidgets.QCheckBox("Centre lines", checked=True)
        self.lines = QtWidgets.QCheckBox("Horizontal lines", checked=True)
        self.grid = QtWidgets.QCheckBox("Grid")
        for w in (QtWidgets.QLabel("View"), self.mode, self.centre, self.lines, self.grid):
            bar.addWidget(w)
        bar.addStretch(1)
        main.addLayout(bar)
        views = QtWidgets.QHBoxLayout()
        self.left_view, self.right_view = ImagePane("left"), ImagePane("right")
        views.addWidget(self.left_view)
        views.addWidget(self.right_view)
        main.addLayout(views, 1)
        side = QtWidgets.QVBoxLayout()
        outer.addLayout(side, 0)
        self.gauges = AlignmentGauges()
        self.gauges.setMinimumWidth(330)
        side.addWidget(self.gauges, 1)
        self.misalignment = MisalignmentPanel()
        self.misalignment.changed.connect(self._misalign)
        side.addWidget(self.misalignment)
        self.mode.currentIndexChanged.connect(self._mode_changed)
        controller.calibrationChanged.connect(self._calibration_changed)
        controller.sourceChanged.connect(self._source_changed)
        self._maps = None
        self._shown_seq = -1
        self._last_result = None
        self._calibration_changed()

    # -- lifecycle --------------------------------------------------------------------------
    def activate(self):
        """The page became visible: start analysing."""
        self.controller.start_processor(self.KEY, align_job)
        self._source_changed()

    def deactivate(self):
        self.controller.stop_processor(self.KEY)

    def _source_changed(self, *_):
        src = self.controller.source
        synthetic = src is not None and getattr(src, "kind", "") == "synthetic"
        self.misalignment.setVisible(synthetic)
        if synthetic:
            cfg = src.config
            self.misalignment.set_values(
                {
                    "roll_deg": cfg.roll_deg,
                    "pitch_deg": cfg.pitch_deg,
                    "toe_in_deg": cfg.toe_in_deg,
                    "vertical_offset_mm": cfg.vertical_offset_mm,
                }
            )

    def _misalign(self, values):
        src = self.controller.source
        if src is not None and getattr(src, "kind", "") == "synthetic":
            src.request(**values)
            self.controller.source_spec["misalignment"] = values

    def _calibration_changed(self):
        c = self.controller.calibration
        self._maps = None  # built when the rectified view is first shown
        item = self.mode.model().item(MODES.index("Rectified"))
        item.setEnabled(c is not None)
        if c is None and self.mode.currentText() == "Rectified":
            self.mode.setCurrentIndex(0)

    def _rectify_maps(self):
        c = self.controller.calibration
        if c is None:
            return None
        if self._maps is None or self._maps.calib is not c:
            self._maps = RectifyMaps(c, self.controller.geometry)
        return self._maps

    def _mode_changed(self, *_):
        single = self.mode.currentText() in ("Anaglyph (red-cyan)", "Blend")
        self.right_view.setVisible(not single)
        self._shown_seq = -1

    # -- live -------------------------------------------------------------------------------
    def refresh_view(self):
        proc = self.controller.processor(self.KEY)
        if proc is not None:
            _, res = proc.outbox.peek()
            if res is not None and res is not self._last_result:
                self._last_result = res
                self.gauges.show_report(res.report, res.poor)
        self._shown_seq, f = self.controller.frame_since(self._shown_seq)
        if f is None:
            return
        mode = self.mode.currentText()
        L, R = f.left, f.right
        titles = ("left", "right")
        maps = self._rectify_maps() if mode == "Rectified" else None
        if maps is not None and L.shape[1::-1] == tuple(maps.geometry.size):
            L, R = maps.rectify(L, R)
            L, R = draw_lines(L, 24), draw_lines(R, 24)
            titles = ("left, rectified", "right, rectified")
        elif mode == "Anaglyph (red-cyan)":
            L, titles = anaglyph(L, R), ("anaglyph: left red, right cyan", "")
        elif mode == "Blend":
            L, titles = blend(L, R), ("blend of left and right", "")
        elif mode == "Edges" and self._last_result is not None and self._last_result.edges is not None:
            ml, el, mr, er = self._last_result.edges
            L = _edge_rgb(ml, el)
            R = _edge_rgb(mr, er)
            titles = ("left: gradient (grey), edges (yellow)", "right")
        self.left_view.set_title(titles[0])
        self.right_view.set_title(titles[1])
        over = (self.centre.isChecked(), self.lines.isChecked(), self.grid.isChecked())
        self.left_view.set_overlays(*over)
        self.right_view.set_overlays(*over)
        self.left_view.set_image(L)
        if self.right_view.isVisible():
            self.right_view.set_image(R)

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return {
            "mode": self.mode.currentText(),
            "centre": self.centre.isChecked(),
            "lines": self.lines.isChecked(),
            "grid": self.grid.isChecked(),
        }

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        if s.get("mode") in MODES and s.get("mode") != "Rectified":
            self.mode.setCurrentText(s["mode"])
        for key, box in (("centre", self.centre), ("lines", self.lines), ("grid", self.grid)):
            if isinstance(s.get(key), bool):
                box.setChecked(s[key])


def _edge_rgb(mag: np.ndarray, edges: np.ndarray) -> np.ndarray:
    out = cv2.cvtColor(mag, cv2.COLOR_GRAY2BGR)
    out[edges > 0] = (0, 220, 255)
    return out
