"""Depth step (the thesis' Appendix C, done better): live rectified left view, colour disparity
with a colour bar in px and m, value under the cursor, matcher panel with live changes, box
distance and two-point size, 3D cloud whose viewpoint stays put, freeze (Space), save scene,
record, and a performance read-out."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.acquire.live import ShownStats, default_workers
from stereorig.core.calibrate.health import HealthMonitor
from stereorig.core.depth.display import DRAW_POINTS, FrameDrawing
from stereorig.core.depth.live import DepthFrame, DepthJob
from stereorig.core.depth.pipeline import PipelineOptions
from stereorig.core.depth.scene import save_scene
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.cloud_options import CloudOptions
from stereorig.gui.widgets.cloud_view import CloudView
from stereorig.gui.widgets.colour_options import ColourOptions
from stereorig.gui.widgets.depth_readout import DepthReadout
from stereorig.gui.widgets.disparity_view import DisparityView, screen_factor
from stereorig.gui.widgets.health_panel import HealthPanel
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.matcher_panel import MatcherPanel
from stereorig.gui.widgets.measurement_list import MeasurementList
from stereorig.gui.widgets.record_button import RecordButton
from stereorig.gui.widgets.settings_warning import SettingsWarning
from stereorig.gui.widgets.tune_panel import TunePanel

__all__ = ["DepthFrame", "DepthPage"]


class DepthPage(Page):
    title = "Depth"
    KEY = "depth"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        # the consumer the live loop runs (a core object: the page only sets it and draws)
        self.job = DepthJob(rig.matcher, PipelineOptions(make_cloud=True, cloud_max_points=DRAW_POINTS))
        # what the window draws of each frame (images at their on-screen size, the 3D view's
        # points within its budget), made in the same workers, not on the GUI thread
        self.drawing = FrameDrawing(self.job)
        self.frozen = False
        self.last: DepthFrame | None = None
        outer = QtWidgets.QHBoxLayout(self)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        self._proc_error = ""  # the processing error the banner shows, if it shows one
        main.addWidget(self.banner)
        bar = QtWidgets.QHBoxLayout()
        self.mode = QtWidgets.QComboBox()
        self.mode.addItems(["Box distance", "Two-point size"])
        self.mode.currentIndexChanged.connect(self._mode_changed)
        self.freeze_button = QtWidgets.QPushButton("Freeze (Space)")
        self.freeze_button.setCheckable(True)
        self.freeze_button.toggled.connect(self.set_frozen)
        self.save_button = QtWidgets.QPushButton("Save scene…")
        self.save_button.clicked.connect(lambda: self.save_scene_dialog())
        self.record_button = RecordButton(rig=rig, banner=self.banner)
        self.cloud_format = QtWidgets.QComboBox()
        self.cloud_format.addItems(["PLY binary", "PLY ASCII", "PCD"])
        for w in (
            QtWidgets.QLabel("Measure"),
            self.mode,
            self.freeze_button,
            self.save_button,
            self.cloud_format,
            self.record_button,
        ):
            bar.addWidget(w)
        bar.addStretch(1)
        main.addLayout(bar)
        # a second row: the window fits a 1366 px laptop screen
        self.colours = ColourOptions(job=self.job)
        self.colour_map, self.range_mode = self.colours.colour_map, self.colours.range_mode
        # live frames come coloured as chosen; a frozen one is recoloured here (the choice did
        # nothing until Resume)
        self.colour_map.currentTextChanged.connect(self._recolour_frozen)
        self.range_mode.currentIndexChanged.connect(self._recolour_frozen)
        main.addWidget(self.colours)
        split = QtWidgets.QSplitter(QtCore.Qt.Vertical)
        top = QtWidgets.QSplitter(QtCore.Qt.Horizontal)
        self.left_view = ImagePane("rectified left")
        self.disparity = DisparityView()
        self.disparity.roiChanged.connect(self._roi_changed)
        self.disparity.pointsChanged.connect(self._points_changed)
        top.addWidget(self.left_view)
        top.addWidget(self.disparity)
        split.addWidget(top)
        bottom = QtWidgets.QSplitter(QtCore.Qt.Horizontal)
        self.cloud = CloudView()
        bottom.addWidget(self.cloud)
        self.measurements = MeasurementList()
        self.results = self.measurements.list
        bottom.addWidget(self.measurements)
        split.addWidget(bottom)
        split.setSizes([500, 350])
        bottom.setSizes([700, 300])
        main.addWidget(split, 1)
        self.readouts = r = DepthReadout()
        self.readout, self.hud, self.keep_up_hint = r.readout, r.hud, r.keep_up_hint
        main.addWidget(r)
        # the rig health check, every 4 s in its own consumer (60-90 ms of CPU a check with the
        # monitor's cap of 400 matches; every 2 s and uncapped it took 11-13 % of a core)
        self.health_monitor = HealthMonitor(period_s=self.HEALTH_PERIOD_S)
        self.health = HealthPanel(rig=rig, bridge=bridge, show_reading=True, history=False)
        main.addWidget(self.health)
        # other cameras or settings than the calibration's (autofocus, resolution, ...)
        self.settings_warning = SettingsWarning(rig=rig, bridge=bridge)
        main.addWidget(self.settings_warning)
        side = QtWidgets.QVBoxLayout()
        outer.addLayout(side, 0)
        scroll = QtWidgets.QScrollArea()
        scroll.setWidgetResizable(True)
        self.matcher = MatcherPanel(rig=rig, bridge=bridge)  # it sets and follows the rig's matcher
        scroll.setWidget(self.matcher)
        scroll.setMinimumWidth(300)
        side.addWidget(scroll, 1)
        self.tuner = TunePanel(rig=rig, job=self.job, latest=lambda: self.last, workers=self.WORKERS)
        self.tune_button, self.tune_status = self.tuner.button, self.tuner.status
        side.addWidget(self.tuner)
        self.cloud_options = o = CloudOptions(job=self.job, cloud=self.cloud)
        self.max_depth, self.step, self.point_size = o.max_depth, o.step, o.point_size
        self.x_crop, self.y_crop = o.x_crop, o.y_crop
        self.cloud_rate, self.show_cloud = o.cloud_rate, o.show_cloud
        side.addWidget(o)
        copy = QtWidgets.QPushButton("Copy measurements")
        copy.clicked.connect(self.copy_measurements)
        side.addWidget(copy)
        QtGui.QShortcut(
            QtGui.QKeySequence(QtCore.Qt.Key_Space),
            self,
            lambda: self.freeze_button.toggle(),
            context=QtCore.Qt.ApplicationShortcut,  # also with the focus in the 3D view (native window)
        )
        bridge.connect("calibrationChanged", self.job.set_calibration, owner=self)
        bridge.connect("calibrationChanged", self.health_monitor.set_calibration, owner=self)
        bridge.connect("matcherChanged", self.job.set_params, owner=self)
        bridge.connect("matcherChanged", self.tuner.matcher_changed, owner=self)
        # the verdict of the calibration measured with, beside the numbers
        bridge.connect("outcomeChanged", lambda *_: self._show_verdict(), owner=self)
        bridge.connect("calibrationChanged", lambda *_: self._show_verdict(), owner=self)
        bridge.connect("sourceChanged", lambda *_: self.stop_recording(), owner=self)
        self.job.set_calibration(rig.calibration)
        self._shown = None
        self.on_shown = None  # optional callback(DepthFrame) after a frame is shown (benchmark)
        self._remeasure_gen = 0  # newest measurement request on a frozen scene
        self.shown_stats = ShownStats(window=2.0)  # HUD: source frames never shown, latency
        self._hud_timer = QtCore.QTimer(self, interval=500)
        self._hud_timer.timeout.connect(self._update_hud)
        self.cloud.setVisible(True)
        # the box and the points are read 10 times a second (less where a measurement costs more
        # than 8 % of a core: DepthJob.shares), the cloud built only for the frames the 3D view
        # takes: ~7 ms of the ~45 ms a 640x360 frame costs on the workers (docs/performance.md)
        self.job.set_measure_rate(self.MEASURE_HZ)

    MEASURE_HZ = 10.0
    # Frames processed in parallel, each with single-threaded OpenCV (make_app): on 2 cores this
    # keeps a 30 fps source at 640x360 with 0-15 % of the frames dropped over 15 runs (0-3 % in 11
    # of them; the host's speed varies), where SGBM's own 2-thread stripes beside the GUI dropped
    # 1-15 % (scripts/gui_bench.py, docs/performance.md).
    WORKERS = default_workers()
    HEALTH = "depth-health"
    HEALTH_PERIOD_S = 4.0

    @property
    def params(self):
        """The matcher parameters: the rig's (one value, shared with the Range check)."""
        return self.rig.matcher

    @property
    def recorder(self):
        return self.record_button.recorder

    @property
    def tune_worker(self):
        return self.tuner.worker

    def tune(self):
        """Tune the matcher on the box of the newest frame (TunePanel.tune)."""
        return self.tuner.tune()

    # -- measuring --------------------------------------------------------------------------
    def _mode_changed(self, i: int):
        self.disparity.set_mode("box" if i == 0 else "points")
        self.job.set_box_mode(i == 0)
        self._remeasure_frozen()

    def _roi_changed(self, roi):
        self.job.set_roi(roi)
        self._remeasure_frozen()

    def _points_changed(self, pts):
        self.job.set_points(pts)
        self._remeasure_frozen()

    def _remeasure_frozen(self, list_row: int | None = None):
        """A frozen scene is for inspection: moving the box or picking points measures it again
        (in a worker; the newest request wins). *list_row*: the measurements list's entry of
        this freeze, made to say what the read-out then shows (one measurement, one number)."""
        geom = self.job.geometry
        if not self.frozen or self.last is None or geom is None:
            return
        self._remeasure_gen += 1
        gen, r, t = self._remeasure_gen, self.last.result, self.last.t_capture

        def done(item):
            if self.frozen and gen == self._remeasure_gen:
                self.last = item
                self._show(item)
                if list_row is not None:
                    self.measurements.replace(list_row, self.readouts.line())

        job = self.job
        start_job(
            lambda: job.measure(r, geom, t),
            owner=self,
            done=done,
            failed=lambda msg: self.banner.show_message(msg, "warning"),
        )

    def activate(self):
        self.job.set_calibration(self.rig.calibration)
        self.rig.start_consumer(self.KEY, self.drawing, workers=self.WORKERS)
        self.health_monitor.set_calibration(self.rig.calibration)
        self.health.visit()
        self.rig.start_consumer(self.HEALTH, self.health_monitor)
        self.settings_warning.check()
        self._show_verdict()
        self.shown_stats.reset()
        self._hud_timer.start()

    def deactivate(self):
        self.rig.stop_consumer(self.KEY)
        self.rig.stop_consumer(self.HEALTH)
        self._hud_timer.stop()

    def shutdown(self):
        """The window is closing: finish the recording (what is queued is written)."""
        self.stop_recording()

    # -- live -------------------------------------------------------------------------------
    def refresh_view(self):
        health = self.rig.consumer(self.HEALTH)
        if health is not None:
            _, reading = health.outbox.peek()
            if reading is not self.health.reading:
                self.health.show_reading(reading)
        proc = self.rig.consumer(self.KEY)
        if proc is None:
            return
        if proc.error:
            self.banner.show_message(proc.error, "warning")
        _, item = proc.outbox.peek()
        if item is None or item is self._shown or self.frozen:
            return
        if proc.error == "" and self.banner.message and self.banner.message == self._proc_error:
            self.banner.hide()  # the processing error is over; other messages (a save) stay
        self._proc_error = proc.error
        self._shown = item
        self.last = item
        self._show(item)
        self.shown_stats.shown(item.result.index, item.t_capture, measured=item.measured_index)
        if self.on_shown is not None:
            self.on_shown(item)

    def _show(self, item: DepthFrame, full: bool = False):
        """Draw a frame: what the workers made for drawing (item.drawn), or with *full* (a
        frozen frame, which may be zoomed into) the full-size images."""
        r, d = item.result, None if full else item.drawn
        size = r.disparity.shape[::-1]
        if d is not None:
            self.left_view.set_image(d.left, size=size, rgb=True)
        else:
            self.left_view.set_image(r.view, size=size)
        colour, drange = self.colours.colours(r, self.params)
        # the loop's own colours are drawn as the worker made them (it colours with the range
        # and map chosen); a frame made before they changed is recoloured here (shown_colours)
        rgb = d.colour if d is not None and colour is r.colour else None
        self.disparity.set_disparity(
            r.disparity, colour, self.job.geometry, drange, self.colours.cmap, rgb=rgb
        )
        if self.cloud.isVisible():  # the job builds clouds at the 3D rate
            if d is not None and d.cloud_pos is not None:
                self.cloud.set_points(d.cloud_pos, d.cloud_rgba, d.cloud_points)
            elif r.cloud is not None:
                self.cloud.set_cloud(r.cloud.xyz, r.cloud.rgb)
        self.disparity.show_measurements(*self.readouts.show_frame(item, self.mode.currentIndex() == 0))
        self._tell_view_sizes()

    def _tell_view_sizes(self):
        """How much smaller than full size the views are on screen now, for the next frames."""
        self.drawing.set_factor("left", screen_factor(self.left_view, self.left_view.view))
        self.drawing.set_factor("colour", screen_factor(self.disparity, self.disparity.view))

    def record_measurement(self) -> int | None:
        """Add the current read-out to the list (copyable); returns its row."""
        return self.measurements.add(self.readouts.line())

    def _show_verdict(self):
        """The rig's outcome is its current calibration's (the rig clears it for another one)."""
        self.readouts.show_verdict(self.rig.outcome if self.rig.calibration is not None else None)

    def copy_measurements(self):
        lines = self.measurements.lines() + ([self.readouts.line()] if self.readouts.line() else [])
        QtWidgets.QApplication.clipboard().setText("\n".join(lines))

    def _recolour_frozen(self, *_):
        if self.frozen and self.last is not None:
            self._show(self.last, full=True)

    def set_frozen(self, on: bool):
        self.frozen = on
        self.shown_stats.reset()
        self.freeze_button.setText("Resume (Space)" if on else "Freeze (Space)")
        if on:
            if self.last is not None:  # a frozen frame is inspected, zoomed in: every pixel
                self._show(self.last, full=True)
            row = self.record_measurement()
            if self.last is not None and self.last.measured_index != self.last.result.index:
                # it carried an earlier frame's measurement: the frame's own replaces it, in the
                # read-out, the box label and this entry alike (they showed 5.992 and 5.976 m)
                self._remeasure_frozen(list_row=row)

    def _update_hud(self):
        proc = self.rig.consumer(self.KEY)
        sh = self.shown_stats.summary()
        self._update_keep_up_hint(sh)
        self.readouts.show_hud(
            self.rig.capture_fps(),
            proc.fps.rate() if proc else 0,
            None if self.frozen else sh,
            self.last.result.stages_ms if self.last is not None else {},
            self.recorder,
        )

    def _update_keep_up_hint(self, sh: dict):
        """Say so when the matcher cannot keep up with the source, and what to change."""
        self.readouts.update_keep_up_hint(
            None if self.frozen else sh["skipped_pct"], self.params, self.job.searched_params.num_disparities
        )

    # -- files ------------------------------------------------------------------------------
    def save_scene_dialog(self, folder: str | None = None):
        if self.last is None or self.job.geometry is None:
            return None
        if not folder:
            folder = QtWidgets.QFileDialog.getExistingDirectory(self, "Save scene into folder")
        if not folder:
            return None
        fmt = self.cloud_format.currentIndex()
        item, geom = self.last, self.job.geometry
        # widgets are read here, on the GUI thread
        drange, cmap = self.colours.disparity_range(item.result, self.params), self.colours.cmap
        max_depth = self.max_depth.value()

        def job():
            return save_scene(
                folder,
                item.result,
                geom,
                "pcd" if fmt == 2 else "ply",
                ascii=fmt == 1,
                disparity_range=drange,
                max_depth_m=max_depth,
                colour_map=cmap,
            )

        return start_job(
            job,
            owner=self,
            done=lambda files: self.banner.show_message(f"Saved {len(files)} files in {folder}", "info"),
            failed=lambda m: self.banner.show_message(f"Could not save the scene: {m}", "error"),
        )

    def start_recording(self, folder):
        self.record_button.start(folder)

    def stop_recording(self) -> int:
        """Stop the recording, if there is one; returns the pairs written."""
        return self.record_button.stop() if self.recorder is not None else 0

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        # the matcher is the rig's: the window saves it with the rig's own settings
        return {**self.cloud_options.settings(), **self.colours.settings()}

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        self.cloud_options.restore(s)
        self.colours.restore(s)
