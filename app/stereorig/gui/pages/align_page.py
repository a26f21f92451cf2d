"""Align step (the thesis' Appendix A): live left and right views with centre cross, horizontal
guide lines and grid; anaglyph and blend; edge view; rectified view once calibrated; live
gauges for vertical offset, roll, scale, focus and brightness, read from the board's corners
when it is in view; a warning with a one-click swap when the cameras look exchanged. Both the
views and the gauges are computed by consumers in the rig's live loop; the page only draws
them."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.calibrate.alignment import (
    ALIGN_MODES,
    SINGLE_VIEW_MODES,
    AlignAnalysis,
    AlignDisplay,
)
from stereorig.core.calibrate.health import HealthMonitor
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.align_board import AlignBoardField
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.gauge_panel import AlignmentGauges
from stereorig.gui.widgets.health_panel import HealthPanel
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.misalignment_panel import MisalignmentPanel
from stereorig.gui.widgets.side_panel import SidePanel

MODES = list(ALIGN_MODES)


class AlignPage(Page):
    title = "Align"
    KEY = "align-view"  # the views; the gauges come from the "align" consumer
    GAUGES = "align"
    HEALTH = "align-health"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        self.display = AlignDisplay()
        # the gauges, and the health check in a consumer of its own: a check (~90 ms, 350 ms
        # the first time) never holds back the gauges
        self.analysis = AlignAnalysis(health=False)
        self.health_monitor = HealthMonitor(period_s=AlignAnalysis.HEALTH_PERIOD_S)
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
        self.swap_banner = Banner()  # the cameras look exchanged: said where a swap costs least
        self.swap_banner.close_button.hide()  # it stays while the views say so
        self.swap_banner.actionClicked.connect(self.swap_cameras)
        main.addWidget(self.swap_banner)
        views = QtWidgets.QHBoxLayout()
        self.left_view, self.right_view = ImagePane("left"), ImagePane("right")
        views.addWidget(self.left_view)
        views.addWidget(self.right_view)
        main.addLayout(views, 1)
        self.side = SidePanel()  # scrolls on a short (1366x768) screen
        side = self.side.column
        outer.addWidget(self.side, 0)
        self.board = AlignBoardField()
        self.board.changed.connect(self.analysis.set_board)
        self.analysis.set_board(self.board.spec())
        side.addWidget(self.board)
        self.gauges = AlignmentGauges()
        self.gauges.setMinimumWidth(330)
        side.addWidget(self.gauges, 1)
        self.health = HealthPanel(rig=rig, bridge=bridge, show_reading=False, history=True)
        side.addWidget(self.health)
        self.misalignment = MisalignmentPanel(rig=rig, bridge=bridge)
        side.addWidget(self.misalignment)
        self.mode.currentIndexChanged.connect(self._mode_changed)
        bridge.connect("calibrationChanged", self._calibration_changed, owner=self)
        bridge.connect("sourceChanged", self._source_changed, owner=self)
        bridge.connect("sessionChanged", self._session_changed, owner=self)
        self._shown = None
        self._last_result = None
        self._calibration_changed(rig.calibration)
        self._source_changed()

    # -- lifecycle --------------------------------------------------------------------------
    def activate(self):
        """The page became visible: start the views and the gauges."""
        self.rig.start_consumer(self.KEY, self.display)
        self.rig.start_consumer(self.GAUGES, self.analysis)
        self.health_monitor.set_calibration(self.rig.calibration)
        self.rig.start_consumer(self.HEALTH, self.health_monitor)
        self.health.visit()
        self._source_changed()

    def deactivate(self):
        self.rig.stop_consumer(self.KEY)
        self.rig.stop_consumer(self.GAUGES)
        self.rig.stop_consumer(self.HEALTH)

    def _source_changed(self, *_):
        self.misalignment.setVisible(self.rig.synthetic is not None)
        self.analysis.reset()  # the stills seen were another source's
        self.swap_banner.hide()  # until this source's frames say so
        self._last_result = None
        syn = self.rig.synthetic
        if syn is not None and syn.config.board:
            self.board.set_spec(syn.config.board)

    def _session_changed(self, session):
        if session is not None and getattr(session, "board", None) is not None:
            self.board.set_spec(session.board)

    def swap_cameras(self):
        """Exchange the source's left and right camera (the banner's button)."""
        self.swap_banner.hide()
        self.rig.swap_cameras()

    def _calibration_changed(self, c):
        self.display.set_calibration(c, self.rig.geometry)
        self.analysis.set_calibration(c)
        self.health_monitor.set_calibration(c)
        item = self.mode.model().item(MODES.index("Rectified"))
        item.setEnabled(c is not None)
        if c is None and self.mode.currentText() == "Rectified":
            self.mode.setCurrentIndex(0)

    def _mode_changed(self, *_):
        mode = self.mode.currentText()
        self.display.set_mode(mode)
        self.right_view.setVisible(mode not in SINGLE_VIEW_MODES)

    # -- live -------------------------------------------------------------------------------
    def refresh_view(self):
        gauges = self.rig.consumer(self.GAUGES)
        if gauges is not None:
            _, res = gauges.outbox.peek()
            if res is not None and res is not self._last_result:
                self._last_result = res
                self.gauges.show_report(res.report, res.poor, res.stills, res.seen, res.on_board)
                self._show_swap(res.report)
        health = self.rig.consumer(self.HEALTH)
        if health is not None:
            _, reading = health.outbox.peek()
            if reading is not self.health.reading:
                self.gauges.show_health(reading)
                self.health.show_reading(reading)
        view = self.rig.consumer(self.KEY)
        if view is None:
            return
        _, f = view.outbox.peek()
        if f is None or f is self._shown or f.mode != self.mode.currentText():
            return
        self._shown = f
        self.left_view.set_title(f.titles[0])
        self.right_view.set_title(f.titles[1])
        over = (self.centre.isChecked(), self.lines.isChecked(), self.grid.isChecked())
        self.left_view.set_overlays(*over)
        self.right_view.set_overlays(*over)
        self.left_view.set_image(f.left)
        if f.right is not None and self.right_view.isVisible():
            self.right_view.set_image(f.right)

    def _show_swap(self, report):
        if report.valid and report.swapped:
            self.swap_banner.show_message(report.advice[0], "warning", "Swap left and right")
        else:
            self.swap_banner.hide()

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return {
            "board": self.board.edit.text().strip(),
            "mode": self.mode.currentText(),
            "centre": self.centre.isChecked(),
            "lines": self.lines.isChecked(),
            "grid": self.grid.isChecked(),
        }

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        if isinstance(s.get("board"), str):
            self.board.set_spec(s["board"])
        if s.get("mode") in MODES and s.get("mode") != "Rectified":
            self.mode.setCurrentText(s["mode"])
        for key, box in (("centre", self.centre), ("lines", self.lines), ("grid", self.grid)):
            if isinstance(s.get(key), bool):
                box.setChecked(s[key])
