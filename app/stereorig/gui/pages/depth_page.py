"""Depth step (the thesis' Appendix C, done better): live rectified left view, colour disparity
with a colour bar in px and m, value under the cursor, matcher panel with live changes, box
distance and two-point size, 3D cloud whose viewpoint stays put, freeze (Space), save scene,
record, and a performance read-out."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.acquire.live import ShownStats, default_workers
from stereorig.core.calibrate.health import HealthMonitor
from stereorig.core.colour import COLOUR_MAPS, auto_range, colourise
from stereorig.core.depth.live import DepthFrame, DepthJob, keep_up_message
from stereorig.core.depth.pipeline import PipelineOptions
from stereorig.core.depth.scene import Recorder, process_stats, save_scene
from stereorig.core.errors import StereorigError
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.cloud_view import CloudView
from stereorig.gui.widgets.disparity_view import DisparityView
from stereorig.gui.widgets.health_panel import HealthPanel
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.matcher_panel import MatcherPanel

__all__ = ["DepthFrame", "DepthPage"]


class DepthPage(Page):
    title = "Depth"
    KEY = "depth"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        # the consumer the live loop runs (a core object: the page only sets it and draws)
        self.job = DepthJob(rig.matcher, PipelineOptions(make_cloud=True))
        self.frozen = False
        self.last: DepthFrame | None = None
        self.recorder: Recorder | None = None
        outer = QtWidgets.QHBoxLayout(self)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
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
        self.record_button = QtWidgets.QPushButton("Record…")
        self.record_button.setCheckable(True)
        self.record_button.toggled.connect(self._record_toggled)
        self.cloud_format = QtWidgets.QComboBox()
        self.cloud_format.addItems(["PLY binary", "PLY ASCII", "PCD"])
        self.range_mode = QtWidgets.QComboBox()
        self.range_mode.addItems(["Range: matcher's", "Range: automatic", "Range: 0-64 px"])
        self.range_mode.setToolTip(
            "Disparity range of the colours: the matcher's search range, the 1st-99th percentile of "
            "the current map, or fixed 0-64 px (the thesis' display)"
        )
        self.colour_map = QtWidgets.QComboBox()
        self.colour_map.addItems(list(COLOUR_MAPS))
        self.colour_map.setToolTip("Colour map of the disparity (grey: near is bright); invalid is black")
        self.colour_map.currentTextChanged.connect(lambda *_: self._rebuild())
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
        bar2 = QtWidgets.QHBoxLayout()  # a second row: the window fits a 1366 px laptop screen
        for w in (QtWidgets.QLabel("Colours"), self.colour_map, self.range_mode):
            bar2.addWidget(w)
        bar2.addStretch(1)
        main.addLayout(bar2)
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
        self.results = QtWidgets.QListWidget()
        self.results.setSelectionMode(QtWidgets.QAbstractItemView.ExtendedSelection)
        self.results.setToolTip("Freeze (Space) adds the current read-out; Copy measurements copies them")
        results_box = QtWidgets.QGroupBox("Measurements (Freeze adds one)")
        QtWidgets.QVBoxLayout(results_box).addWidget(self.results)
        results_box.layout().setContentsMargins(4, 4, 4, 4)
        bottom.addWidget(results_box)
        split.addWidget(bottom)
        split.setSizes([500, 350])
        bottom.setSizes([700, 300])
        main.addWidget(split, 1)
        self.readout = QtWidgets.QLabel("")
        self.readout.setStyleSheet("font-size:15px; font-weight:600;")
        self.readout.setWordWrap(True)
        # two lines kept for it (and for the HUD below), so that the images above do not jump
        # each time a read-out takes another line
        self.readout.setMinimumHeight(2 * _line_px(15, bold=True))
        self.readout.setToolTip(
            "distance: straight from the left camera's centre to the box's 3D point; depth: the same "
            "point along the left camera's optical axis (z, rectified frame); ±: one standard deviation"
        )
        main.addWidget(self.readout)
        self.hud = QtWidgets.QLabel("")
        self.hud.setStyleSheet("font-family:monospace; color:#5f6368;")
        self.hud.setWordWrap(True)  # a long read-out wraps on a narrow screen instead of widening it
        self.hud.setMinimumHeight(2 * _line_px(None, monospace=True))
        self.hud.setToolTip(
            "skipped: source frames of the last 2 s that were never shown (the matcher was busy; "
            "frames are dropped, never queued). latency: median time from the grab to the screen."
        )
        main.addWidget(self.hud)
        self.keep_up_hint = QtWidgets.QLabel("")
        self.keep_up_hint.setWordWrap(True)
        self.keep_up_hint.setStyleSheet("color:#b06000;")
        self.keep_up_hint.hide()
        main.addWidget(self.keep_up_hint)
        # the rig health check, every 4 s in its own consumer (60-90 ms of CPU a check with the
        # monitor's cap of 400 matches; every 2 s and uncapped it took 11-13 % of a core)
        self.health_monitor = HealthMonitor(period_s=self.HEALTH_PERIOD_S)
        self.health = HealthPanel(rig=rig, bridge=bridge, show_reading=True, history=False)
        main.addWidget(self.health)
        # other cameras or settings than the calibration's (autofocus, resolution, ...)
        self.settings_warning = QtWidgets.QLabel("")
        self.settings_warning.setWordWrap(True)
        self.settings_warning.setStyleSheet("color:#b06000; font-weight:600;")
        self.settings_warning.hide()
        main.addWidget(self.settings_warning)
        side = QtWidgets.QVBoxLayout()
        outer.addLayout(side, 0)
        scroll = QtWidgets.QScrollArea()
        scroll.setWidgetResizable(True)
        self.matcher = MatcherPanel()
        self.matcher.set_params(rig.matcher)
        self.matcher.paramsChanged.connect(self.set_params)
        scroll.setWidget(self.matcher)
        scroll.setMinimumWidth(300)
        side.addWidget(scroll, 1)
        self.tune_button = QtWidgets.QPushButton("Tune on the box")
        self.tune_button.setToolTip(
            "Put the box on a flat, textured target: searches block size, P1/P2, uniqueness, speckle "
            "filter, prefilter and scale for the best fill rate and subpixel RMS that still keep up "
            "with the source, shows before and after, and applies the result (Save in the matcher "
            "panel keeps it)"
        )
        self.tune_button.clicked.connect(lambda: self.tune())
        side.addWidget(self.tune_button)
        self.tune_status = QtWidgets.QLabel("")
        self.tune_status.setWordWrap(True)
        self.tune_status.hide()
        side.addWidget(self.tune_status)
        self.tune_worker = None
        cbox = QtWidgets.QGroupBox("Cloud")
        cf = QtWidgets.QFormLayout(cbox)
        self.max_depth = QtWidgets.QDoubleSpinBox(minimum=0.2, maximum=50, value=5.0, suffix=" m")
        self.step = QtWidgets.QSpinBox(minimum=1, maximum=16, value=2)
        self.point_size = QtWidgets.QDoubleSpinBox(minimum=0.5, maximum=10, value=2, singleStep=0.5)
        self.x_crop = QtWidgets.QDoubleSpinBox(minimum=0, maximum=50, value=0, suffix=" m")
        self.x_crop.setSpecialValueText("no x crop")
        self.y_crop = QtWidgets.QDoubleSpinBox(minimum=0, maximum=50, value=0, suffix=" m")
        self.y_crop.setSpecialValueText("no y crop")
        self.cloud_rate = QtWidgets.QSpinBox(minimum=1, maximum=30, value=10, suffix=" Hz")
        self.cloud_rate.setToolTip(
            "How often the 3D view takes a new cloud. Under software OpenGL each redraw costs CPU the "
            "matcher needs. Measured on 2 cores, 30 fps source at 640x360: at 10 Hz 0-15 % of the "
            "frames went unmatched over 15 runs (0-3 % in 11); redrawing every frame, 11 % in one run."
        )
        self.show_cloud = QtWidgets.QCheckBox("Show the 3D view", checked=True)
        self.show_cloud.toggled.connect(self.cloud.setVisible)
        self.show_cloud.toggled.connect(lambda *_: self._cloud_rate_changed())
        self.cloud_rate.valueChanged.connect(lambda *_: self._cloud_rate_changed())
        cf.addRow("Depth cut", self.max_depth)
        cf.addRow("Decimation", self.step)
        cf.addRow("Point size", self.point_size)
        cf.addRow("x crop (±)", self.x_crop)
        cf.addRow("y crop (±)", self.y_crop)
        cf.addRow("3D refresh", self.cloud_rate)
        cf.addRow(self.show_cloud)
        for w in (self.max_depth, self.step, self.x_crop, self.y_crop):
            w.valueChanged.connect(lambda *_: self._rebuild())
        self.point_size.valueChanged.connect(lambda v: setattr(self.cloud, "point_size", v))
        side.addWidget(cbox)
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
        bridge.connect("calibrationChanged", lambda *_: self.check_camera_settings(), owner=self)
        bridge.connect("matcherChanged", self._matcher_changed, owner=self)
        bridge.connect("sourceChanged", self._source_changed, owner=self)
        self.job.set_calibration(rig.calibration)
        self._rebuild()
        self._shown = None
        self.on_shown = None  # optional callback(DepthFrame) after a frame is shown (benchmark)
        self._remeasure_gen = 0  # newest measurement request on a frozen scene
        self.shown_stats = ShownStats(window=2.0)  # HUD: source frames never shown, latency
        self._hud_timer = QtCore.QTimer(self, interval=500)
        self._hud_timer.timeout.connect(self._update_hud)
        self.cloud.setVisible(True)
        # the box and the points are read 10 times a second, the cloud built only for the frames
        # the 3D view takes: ~7 ms of the ~45 ms a 640x360 frame costs on the workers (README)
        self.job.set_measure_rate(self.MEASURE_HZ)
        self._cloud_rate_changed()

    MEASURE_HZ = 10.0

    def _cloud_rate_changed(self):
        self.job.set_cloud_rate(self.cloud_rate.value() if self.show_cloud.isChecked() else 0)

    # -- pipeline ---------------------------------------------------------------------------
    @property
    def params(self):
        """The matcher parameters: the rig's (one value, shared with the Range check)."""
        return self.rig.matcher

    def _rebuild(self, *_):
        xr = (-self.x_crop.value(), self.x_crop.value()) if self.x_crop.value() else None
        yr = (-self.y_crop.value(), self.y_crop.value()) if self.y_crop.value() else None
        self.job.set_options(
            max_depth_m=self.max_depth.value(),
            cloud_step=self.step.value(),
            make_cloud=True,
            colour_map=self.colour_map.currentText(),
            x_range_m=xr,
            y_range_m=yr,
        )

    def _source_changed(self, *_):
        if self.recorder is not None:
            self.stop_recording()
        self.check_camera_settings()

    def tune(self):
        """Tune the matcher on the box of the newest frame, in a worker; the result is applied
        (the rig's matcher) and before/after shown. Returns the worker."""
        from stereorig.core.colour import to_gray
        from stereorig.core.depth.tune import tune_matcher

        item, geom = self.last, self.job.geometry
        if self.tune_worker is not None:
            return None
        if item is None or geom is None or item.roi is None:
            self._tune_say("Tune needs a calibration, a live view and a box on a flat target.")
            return None
        src = self.rig.source
        fps = self.rig.capture_fps() or (src.fps if src is not None else 0.0) or 30.0
        # the match of one frame may take what the workers have per frame, less the other stages
        budget = 0.8 * self.WORKERS * 1000.0 / max(1.0, fps or 30.0)
        result, roi, params = item.result, item.roi, self.rig.matcher
        self.tune_button.setEnabled(False)
        self._tune_say("Tuning the matcher on the box…")

        def job():
            # the full-size views: made here, in the worker, when the live loop matched smaller
            rl, rr = to_gray(result.rect_left), result.rect_right
            return (yield from tune_matcher(params, rl, rr, geom, roi, budget))

        def done(res):
            b, a = res.before, res.after
            self.rig.set_matcher(a.params)
            changed = ", ".join(f"{k} {v}" for k, v in res.as_dict()["changed"].items()) or "nothing changed"
            self._tune_say(
                f"Tuned ({res.tried} settings tried, match budget {budget:.0f} ms): fill "
                f"{b.fill_rate_pct:.1f} → {a.fill_rate_pct:.1f} %, subpixel RMS {b.subpixel_rms_px:.3f} → "
                f"{a.subpixel_rms_px:.3f} px, match {b.ms:.0f} → {a.ms:.0f} ms; {changed}. "
                "Save in the matcher panel keeps it."
            )

        def finished():
            self.tune_worker = None
            self.tune_button.setEnabled(True)

        self.tune_worker = start_job(
            job,
            owner=self,
            done=done,
            failed=self._tune_say,
            finished=finished,
        )
        return self.tune_worker

    def _tune_say(self, text: str):
        self.tune_status.setText(text)
        self.tune_status.setVisible(bool(text))

    def check_camera_settings(self) -> list[str]:
        """Say when the cameras run with other settings, or are other cameras, than those the
        calibration was made with (autofocus changes the focal length)."""
        msgs = self.rig.settings_mismatch()
        self.settings_warning.setText(
            "These cameras differ from the calibration's — depth may be off: " + "; ".join(msgs) + "."
            if msgs
            else ""
        )
        self.settings_warning.setVisible(bool(msgs))
        return msgs

    def set_params(self, params):
        """The matcher panel was edited: the rig takes the parameters (every view follows)."""
        self.rig.set_matcher(params)

    def _matcher_changed(self, params):
        self.job.set_params(params)
        if self.matcher.params() != params:
            self.matcher.set_params(params)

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

    def _remeasure_frozen(self):
        """A frozen scene is for inspection: moving the box or picking points measures it again
        (in a worker; the newest request wins)."""
        geom = self.job.geometry
        if not self.frozen or self.last is None or geom is None:
            return
        self._remeasure_gen += 1
        gen, r, t = self._remeasure_gen, self.last.result, self.last.t_capture

        def done(item):
            if self.frozen and gen == self._remeasure_gen:
                self.last = item
                self._show(item)

        job = self.job
        start_job(
            lambda: job.measure(r, geom, t),
            owner=self,
            done=done,
            failed=lambda msg: self.banner.show_message(msg, "warning"),
        )

    # Frames processed in parallel, each with single-threaded OpenCV (make_app): on 2 cores this
    # keeps a 30 fps source at 640x360 with 0-15 % of the frames dropped over 15 runs (0-3 % in 11
    # of them; the host's speed varies), where SGBM's own 2-thread stripes beside the GUI dropped
    # 1-15 % (scripts/gui_bench.py, README).
    WORKERS = default_workers()

    HEALTH = "depth-health"
    HEALTH_PERIOD_S = 4.0

    def activate(self):
        self.job.set_calibration(self.rig.calibration)
        self.rig.start_consumer(self.KEY, self.job, workers=self.WORKERS)
        self.health_monitor.set_calibration(self.rig.calibration)
        self.health.visit()
        self.rig.start_consumer(self.HEALTH, self.health_monitor)
        self.check_camera_settings()
        self.shown_stats.reset()
        self._hud_timer.start()

    def deactivate(self):
        self.rig.stop_consumer(self.KEY)
        self.rig.stop_consumer(self.HEALTH)
        self._hud_timer.stop()

    def shutdown(self):
        """The window is closing: finish the recording (what is queued is written)."""
        if self.recorder is not None:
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
        self.banner.hide()
        self._shown = item
        self.last = item
        self._show(item)
        self.shown_stats.shown(item.result.index, item.t_capture)
        if self.on_shown is not None:
            self.on_shown(item)

    def _drange(self, r):
        m = self.range_mode.currentIndex()
        if m == 1:
            return auto_range(r.disparity)
        if m == 2:
            return (0.0, 64.0)
        return (float(self.params.min_disparity), float(self.params.max_disparity))

    def _show(self, item: DepthFrame):
        r = item.result
        self.left_view.set_image(r.view, size=r.disparity.shape[::-1])
        drange = self._drange(r)
        colour, cmap = r.colour, self.colour_map.currentText()
        if self.range_mode.currentIndex() != 0 or r.colour_map != cmap:
            # recoloured here: on the matched pixels when the loop matched at an exact fraction
            # (every k-th pixel of the enlarged disparity is one; a quarter of the work at 0.5)
            k = r.matched_step
            colour = colourise(r.disparity[::k, ::k], *drange, cmap)
        self.disparity.set_disparity(r.disparity, colour, self.job.geometry, drange, cmap)
        if r.cloud is not None and self.cloud.isVisible():  # the job builds clouds at the 3D rate
            self.cloud.set_cloud(r.cloud.xyz, r.cloud.rgb)
        text = []
        if item.box is not None:
            b = item.box
            text.append(
                f"box: distance {b.distance_m:.3f} ± {_along_ray(b):.3f} m from the left camera "
                f"(depth {b.depth_m:.3f} m), {100 * b.valid_fraction:.0f} % valid"
            )
            wall = item.wall
            if wall is not None and wall.flat:
                text.append(
                    f"flat wall: fill {wall.fill_rate_pct:.0f} %, "
                    f"plane-fit RMS {wall.plane_fit_rms_mm:.1f} mm ({wall.plane_fit_rms_pct:.2f} %), "
                    f"subpixel RMS {wall.subpixel_rms_px:.3f} px"
                )
            elif wall is not None:  # a plane's figures would describe the edge, not a wall
                text.append(
                    f"flat wall: none here (subpixel RMS {wall.subpixel_rms_px:.2f} px): "
                    "an edge or two objects in the box?"
                )
        elif self.mode.currentIndex() == 0:
            text.append(f"box: no distance — {item.box_problem or 'no valid disparity in the box'}")
        if item.size_m is not None:
            text.append(f"two points: {item.size_m * 1000:.1f} mm apart")
        self.readout.setText("\n".join(text))  # one line each: the box, the wall, the points
        b = item.box
        self.disparity.show_measurements(
            f"{b.distance_m:.3f} m ± {_along_ray(b) * 1000:.0f} mm" if b is not None else None,
            f"{item.size_m * 1000:.1f} mm" if item.size_m is not None else None,
        )

    def record_measurement(self):
        """Add the current read-out to the list (copyable)."""
        if self.readout.text():
            self.results.addItem(self.readout.text().replace("\n", "   |   "))

    def copy_measurements(self):
        lines = [self.results.item(i).text() for i in range(self.results.count())]
        if self.readout.text():
            lines.append(self.readout.text().replace("\n", "   |   "))
        QtWidgets.QApplication.clipboard().setText("\n".join(lines))

    def set_frozen(self, on: bool):
        self.frozen = on
        self.shown_stats.reset()
        self.freeze_button.setText("Resume (Space)" if on else "Freeze (Space)")
        if on:
            self.record_measurement()
            if self.last is not None and self.last.measured_index != self.last.result.index:
                self._remeasure_frozen()  # it carried an earlier frame's measurement

    def _update_hud(self):
        st = process_stats()
        proc = self.rig.consumer(self.KEY)
        stages = ""
        if self.last is not None:
            stages = "  ".join(f"{k} {v:.1f}" for k, v in self.last.result.stages_ms.items() if k != "grab")
        rec = (
            f"  recording: {self.recorder.written} written, {self.recorder.dropped} dropped"
            if self.recorder
            else ""
        )
        sh = self.shown_stats.summary()
        self._update_keep_up_hint(sh)
        fields = [
            f"capture {self.rig.capture_fps():5.1f} fps",
            f"processing {proc.fps.rate() if proc else 0:5.1f} fps",
        ]
        if sh["skipped_pct"] is not None and not self.frozen:
            fields += [f"skipped {sh['skipped_pct']:4.1f} %", f"latency {sh['latency_ms_median']:3.0f} ms"]
        fields += [f"[ms] {stages}", f"CPU {st['cpu_percent']:.0f} %", f"memory {st['rss_mb']:.0f} MB"]
        if rec:
            fields.append(rec.strip())
        # a field never breaks inside ("CPU" and its value were wrapped onto two lines at 1366)
        self.hud.setText("  ".join(f.replace(" ", "\u00a0") for f in fields))

    SKIP_HINT_ON, SKIP_HINT_OFF = 10.0, 3.0  # % of source frames skipped (hysteresis)

    def _update_keep_up_hint(self, sh: dict):
        """Say so when the matcher cannot keep up with the source, and what to change."""
        skipped = sh["skipped_pct"]
        if self.frozen or skipped is None:
            self.keep_up_hint.hide()
            return
        if skipped >= self.SKIP_HINT_ON or (self.keep_up_hint.isVisible() and skipped > self.SKIP_HINT_OFF):
            self.keep_up_hint.setText(keep_up_message(self.params, skipped))
            self.keep_up_hint.show()
        else:
            self.keep_up_hint.hide()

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
        drange = self._drange(item.result)
        cmap = self.colour_map.currentText()
        max_depth = self.max_depth.value()  # widgets are read here, on the GUI thread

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

    def _record_toggled(self, on: bool, folder: str | None = None):
        if on:
            folder = folder or QtWidgets.QFileDialog.getExistingDirectory(self, "Record into folder")
            if not folder:
                self.record_button.setChecked(False)
                return
            self.start_recording(folder)
        else:
            self.stop_recording()

    def start_recording(self, folder):
        reader = self.rig.reader
        if reader is None:
            self.record_button.setChecked(False)
            self.banner.show_message("Nothing to record: no source is streaming", "warning")
            return
        self.recorder = Recorder(folder)
        self._record_tap = lambda f, rec=self.recorder: rec.add(f.left, f.right)
        self._record_reader = reader
        reader.add_tap(self._record_tap)  # every captured pair, in order, not only processed ones
        self.record_button.blockSignals(True)
        self.record_button.setChecked(True)
        self.record_button.blockSignals(False)
        self.record_button.setText("Stop recording")

    def stop_recording(self) -> int:
        rec, self.recorder = self.recorder, None
        if getattr(self, "_record_reader", None) is not None:
            self._record_reader.remove_tap(self._record_tap)
            self._record_reader = None
        self.record_button.blockSignals(True)
        self.record_button.setChecked(False)
        self.record_button.blockSignals(False)
        self.record_button.setText("Record…")
        if rec is None:
            return 0
        n = rec.close()
        self.banner.show_message(f"Recorded {n} pairs in {rec.folder} (replay: two image folders)", "info")
        return n

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return {
            "matcher": self.params.to_dict(),
            "max_depth": self.max_depth.value(),
            "step": self.step.value(),
            "point_size": self.point_size.value(),
            "cloud_rate": self.cloud_rate.value(),
            "show_cloud": self.show_cloud.isChecked(),
            "colour_map": self.colour_map.currentText(),
            "range_mode": self.range_mode.currentIndex(),
        }

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        from stereorig.core.depth.matching import MatcherParams

        try:
            if isinstance(s.get("matcher"), dict):
                self.rig.set_matcher(MatcherParams.from_dict(s["matcher"]))
        except StereorigError:
            pass
        for key, w in (("max_depth", self.max_depth), ("point_size", self.point_size)):
            if isinstance(s.get(key), (int, float)):
                w.setValue(float(s[key]))
        for key, w in (("step", self.step), ("cloud_rate", self.cloud_rate)):
            if isinstance(s.get(key), int):
                w.setValue(s[key])
        if isinstance(s.get("show_cloud"), bool):
            self.show_cloud.setChecked(s["show_cloud"])
        if s.get("colour_map") in COLOUR_MAPS:
            self.colour_map.setCurrentText(s["colour_map"])
        if isinstance(s.get("range_mode"), int) and 0 <= s["range_mode"] < self.range_mode.count():
            self.range_mode.setCurrentIndex(s["range_mode"])


def _along_ray(b) -> float:
    """The box's ± for its distance along the ray: its ± is for the depth, and distance and
    depth differ by a fixed factor along one ray (the read-out had put the depth's ± beside the
    distance)."""
    z = float(b.point_rect_m[2])  # the σ is the rectified frame's z's; the distance is the same there
    return b.uncertainty_m * (b.distance_m / z if z > 0 else 1.0)


def _line_px(pixel_size: int | None, bold: bool = False, monospace: bool = False) -> int:
    """The height of one line of a label's text in pixels (for the space kept for it)."""
    f = QtGui.QFontDatabase.systemFont(QtGui.QFontDatabase.FixedFont) if monospace else QtGui.QFont()
    if pixel_size:
        f.setPixelSize(pixel_size)
    f.setBold(bold)
    return QtGui.QFontMetrics(f).lineSpacing()
