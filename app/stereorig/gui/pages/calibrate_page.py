"""Calibrate step (the review the thesis did in MATLAB's Stereo Camera Calibrator): options,
calibration in a worker with progress and Cancel, per-pair error chart with exclusion and
recalibration from the stored corners, residuals, extrinsics in 3D, parameters with standard
deviations and fields of view, rectification check, depth resolution, a verdict, export."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.calibration import CalibOptions, calibrate, verdict
from stereorig.core.errors import RigLayoutError, StereorigError
from stereorig.core.rectification import RectifyMaps, draw_lines
from stereorig.gui.export import export_with_dialog
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.crossval_plot import CrossValidationPlot
from stereorig.gui.widgets.depth_resolution_plot import DepthResolutionPlot
from stereorig.gui.widgets.error_chart import ErrorChart
from stereorig.gui.widgets.extrinsics_view import ExtrinsicsView
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.parameter_table import ParameterTable
from stereorig.gui.widgets.residual_view import ResidualView
from stereorig.gui.widgets.side_panel import SidePanel

MODELS = [
    ("radial2", "2 radial coefficients"),
    ("radial3", "3 radial coefficients"),
    ("rational", "rational model"),
    ("fisheye", "fisheye (wide angle, Kannala–Brandt)"),
]
VERDICT_COLOUR = {"good": "#188038", "usable": "#b06000", "redo": "#c5221f"}


class CalibratePage(Page):
    title = "Calibrate"
    calibrated = QtCore.Signal(object)  # CalibrationResult

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        self.result = None
        self.worker = None
        self._images: dict = {}  # pair index -> (left, right) images of the result's session
        self._rect: dict = {}  # pair index -> rectified pair with lines (drawn once computed)
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        side = self.side.column
        outer.addWidget(self.side, 0)
        box = QtWidgets.QGroupBox("Options")
        form = QtWidgets.QFormLayout(box)
        self.model = QtWidgets.QComboBox()
        for key, text in MODELS:
            self.model.addItem(text, key)
        self.model.setCurrentIndex(1)
        self.tangential = QtWidgets.QCheckBox("Tangential distortion", checked=True)
        self.fix_pp = QtWidgets.QCheckBox("Fix principal point at the centre")
        self.fix_aspect = QtWidgets.QCheckBox("Fix aspect ratio (square pixels)")
        self.alpha = QtWidgets.QDoubleSpinBox(minimum=0, maximum=1, value=0, singleStep=0.1, decimals=2)
        self.alpha.setToolTip("Rectification: 0 keeps valid pixels only, 1 keeps every source pixel")
        self.measured = QtWidgets.QDoubleSpinBox(minimum=0, maximum=5000, value=0, decimals=1, suffix=" mm")
        self.measured.setSpecialValueText("not measured")
        self.measured.setToolTip("The baseline you measured with a ruler, to check the calibration against")
        self.model.setToolTip(
            "Radial and rational: OpenCV's pinhole distortion, for lenses up to ~100°. Fisheye: "
            "the Kannala–Brandt model (cv2.fisheye, ROS 'equidistant') for 100-180° webcams"
        )
        self.model.currentIndexChanged.connect(self._model_changed)
        form.addRow("Lens model", self.model)
        form.addRow(self.tangential)
        form.addRow(self.fix_pp)
        form.addRow(self.fix_aspect)
        form.addRow("Rectification alpha", self.alpha)
        form.addRow("Ruler baseline", self.measured)
        self.working = QtWidgets.QDoubleSpinBox(
            minimum=0.1, maximum=50, value=rig.working_distance_m, decimals=2, singleStep=0.1, suffix=" m"
        )
        self.working.setKeyboardTracking(False)  # one change when the typing is done, not per key
        self.working.setToolTip(
            "The distance you will measure at: the cross-validation reports how well the "
            "calibration holds there"
        )
        self.working.valueChanged.connect(self._working_changed)
        form.addRow("Working distance", self.working)
        side.addWidget(box)
        row = QtWidgets.QHBoxLayout()
        self.calibrate_button = QtWidgets.QPushButton("Calibrate")
        self.calibrate_button.clicked.connect(lambda: self.start())
        self.cancel_button = QtWidgets.QPushButton("Cancel", enabled=False)
        self.cancel_button.clicked.connect(self.cancel)
        row.addWidget(self.calibrate_button)
        row.addWidget(self.cancel_button)
        side.addLayout(row)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 1000)
        side.addWidget(self.progress)
        self.status = QtWidgets.QLabel("Capture or import pairs, then press Calibrate.")
        self.status.setWordWrap(True)
        side.addWidget(self.status)
        row = QtWidgets.QHBoxLayout()
        self.exclude_button = QtWidgets.QPushButton("Exclude selected and recalibrate", enabled=False)
        self.exclude_button.clicked.connect(self.exclude_selected)
        self.restore_button = QtWidgets.QPushButton("Bring back excluded", enabled=False)
        self.restore_button.clicked.connect(self.restore_excluded)
        side.addWidget(self.exclude_button)
        side.addWidget(self.restore_button)
        self.verdict = QtWidgets.QLabel("")
        self.verdict.setWordWrap(True)
        self.verdict.setTextFormat(QtCore.Qt.RichText)
        side.addWidget(self.verdict)
        row = QtWidgets.QHBoxLayout()
        self.export_button = QtWidgets.QPushButton("Export…", enabled=False)
        self.export_button.clicked.connect(lambda: self.export())
        self.report_button = QtWidgets.QPushButton("Save report…", enabled=False)
        self.report_button.clicked.connect(lambda: self.save_report())
        row.addWidget(self.export_button)
        row.addWidget(self.report_button)
        side.addLayout(row)
        side.addStretch(1)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        self.banner.actionClicked.connect(self._banner_action)
        main.addWidget(self.banner)
        self.tabs = QtWidgets.QTabWidget()
        main.addWidget(self.tabs, 1)
        self.chart = ErrorChart()
        self.chart.pairClicked.connect(self.show_pair)
        self.chart.selectionChanged.connect(lambda sel: self.exclude_button.setEnabled(bool(sel)))
        self.residuals = ResidualView()
        errors_tab = QtWidgets.QWidget()
        el = QtWidgets.QVBoxLayout(errors_tab)
        el.addWidget(self.chart, 2)
        el.addWidget(self.residuals, 3)
        self.tabs.addTab(errors_tab, "Errors and residuals")
        self.extrinsics = ExtrinsicsView()
        self.tabs.addTab(self.extrinsics, "Extrinsics")
        self.params = ParameterTable()
        self.tabs.addTab(self.params, "Parameters")
        rect_tab = QtWidgets.QWidget()
        rl = QtWidgets.QVBoxLayout(rect_tab)
        self.rect_label = QtWidgets.QLabel("")
        self.rect_view = ImagePane("rectified pair")
        rl.addWidget(self.rect_label)
        rl.addWidget(self.rect_view, 1)
        self.tabs.addTab(rect_tab, "Rectification")
        self.depth_plot = DepthResolutionPlot()
        self.tabs.addTab(self.depth_plot, "Depth resolution")
        self.crossval = CrossValidationPlot()
        self.tabs.addTab(self.crossval, "Cross-validation")
        self.cv_worker = None
        self.cv_line = ""  # the cross-validation's verdict line (in the verdict list once known)
        self._halves, self._halves_for = None, None  # the halves' calibrations, per result
        self.result_options = None  # the options the shown result was solved with
        bridge.connect("workingDistanceChanged", self._working_distance_changed, owner=self)
        bridge.connect("sessionChanged", self._session_changed, owner=self)
        bridge.connect("pairsChanged", lambda s: self._update_exclusion_buttons(), owner=self)

    @property
    def excluded(self) -> frozenset:
        """The pairs left out: the current session's (each session keeps its own)."""
        return self.rig.excluded

    def _session_changed(self, s):
        self._update_exclusion_buttons()
        if s is not None and self.result is not None and self.worker is None:
            self.status.setText(
                f"Session {s.folder.name}: {len(s.pairs)} pairs"
                + (f", {len(s.excluded)} excluded" if s.excluded else "")
                + ". Press Calibrate to solve it (the result shown is the previous session's)."
            )

    def _update_exclusion_buttons(self):
        self.restore_button.setEnabled(bool(self.excluded) and self.worker is None)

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
            self.banner.show_message(str(e), "error")

    def _working_distance_changed(self, metres: float):
        if abs(self.working.value() - metres) > 1e-9:
            self.working.setValue(metres)
        if self.result is not None and self.worker is None:
            self.start_cross_validation()

    # -- calibration ------------------------------------------------------------------------
    def options(self) -> CalibOptions:
        return CalibOptions(
            model=self.model.currentData(),
            tangential=self.tangential.isChecked(),
            fix_principal_point=self.fix_pp.isChecked(),
            fix_aspect_ratio=self.fix_aspect.isEnabled() and self.fix_aspect.isChecked(),
            alpha=self.alpha.value(),
            exclude=frozenset(self.excluded),
        )

    def start(self, observations=None):
        """Calibrate in a worker thread; the window stays responsive. Returns the worker."""
        if self.worker is not None:
            return None
        self._stop_cross_validation()
        session = self.rig.session
        try:
            obs = observations or (session.observations() if session is not None else None)
            if obs is None:
                raise StereorigError("there are no pairs yet: capture or import some on the Capture step")
            opts = self.options()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        self._obs = obs

        def job():
            res = yield from calibrate(obs, opts)
            # what the result views need, prepared here so the GUI thread only draws it
            first = res.calibration.pairs_used[0] if res.calibration.pairs_used else None
            return res, res.residuals(), _pair_view(session, res, first), opts

        self.calibrate_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.restore_button.setEnabled(False)
        self.banner.hide()
        self.progress.setValue(0)
        self.worker = start_job(
            job,
            owner=self,
            done=self._done,
            failed=self._failed,
            exception=self._offer_swap,
            progress=self._progress,
            cancelled=lambda: self.status.setText("Calibration cancelled."),
            finished=self._finished,
        )
        return self.worker

    def cancel(self):
        if self.worker is not None:
            self.worker.quit()

    def _progress(self, p):
        self.progress.setValue(int(1000 * p.fraction))
        self.status.setText(p.message)

    def _finished(self):
        self.worker = None
        self.calibrate_button.setEnabled(True)
        self.cancel_button.setEnabled(False)
        self._update_exclusion_buttons()

    def _failed(self, msg: str):
        self.banner.show_message(msg, "error")
        self.status.setText("Calibration failed.")

    SWAP = "Swap left and right and recalibrate"

    def _offer_swap(self, exc):
        if isinstance(exc, RigLayoutError) and exc.swapped:
            self.banner.show_message(str(exc), "error", self.SWAP)

    def _banner_action(self):
        if self.banner.button.text() == self.SWAP:
            self.swap_and_recalibrate()

    def swap_and_recalibrate(self):
        """Calibrate again with every pair's left and right exchanged (cameras plugged the other
        way round). Live depth needs the cameras exchanged too (Rig step: Swap left/right)."""
        if getattr(self, "_obs", None) is None:
            return None
        w = self.start(self._obs.swapped())
        if w is not None:
            w.returned.connect(
                lambda _: self.banner.show_message(
                    "Calibrated with left and right exchanged. Exchange the cameras on the Rig step "
                    "too (Swap left/right), so that live depth sees them the same way.",
                    "warning",
                )
            )
        return w

    def _done(self, out):
        """Show a result in small steps, each its own event, so the window never freezes."""
        res, residuals, first_view, opts = out
        self.result, self.result_options = res, opts
        self._residuals = residuals
        self._images, self._rect = {}, {}
        self._store_view(first_view)
        c = res.calibration
        self.status.setText(
            f"Stereo RMS {c.rms:.4f} px from {len(c.pairs_used)} pairs "
            f"(left {res.left_rms:.3f}, right {res.right_rms:.3f} px alone); "
            f"epipolar error {res.epipolar_rms_px:.3f} px."
        )
        self.chart.selected = set()
        self.exclude_button.setEnabled(False)
        steps = [
            lambda: self.chart.set_errors(c.pairs_used, c.per_view_errors, c.rms),
            lambda: self.residuals.show_all(residuals),
            lambda: self.show_pair(c.pairs_used[0]) if c.pairs_used else None,
            lambda: self.extrinsics.set_result(c, res.board_corners_3d(), res.rvecs, res.tvecs),
            lambda: self.params.set_calibration(c),
            lambda: self.depth_plot.set_rig(res.rectification.focal_px, res.rectification.baseline_mm),
            self._show_verdict,
            lambda: self.rig.set_calibration(c, res.rectification),
            lambda: self.calibrated.emit(res),
            self.start_cross_validation,
        ]
        self._update_exclusion_buttons()
        for b in (self.export_button, self.report_button):
            b.setEnabled(True)
        self._run_steps(steps, res)

    def _run_steps(self, steps, res):
        if not steps or self.result is not res:
            return
        steps[0]()
        # a short pause between steps lets the event loop paint and handle input
        QtCore.QTimer.singleShot(15, self, lambda: self._run_steps(steps[1:], res))

    def _show_verdict(self):
        session = self.rig.session
        cov = session.coverage() if session is not None and session.pairs else None
        # the cross-validation of this result, once it is in, is one of the verdict's reasons
        cv = self.crossval.cross_validation if self.cv_line.startswith("cross-validation: ") else None
        v = verdict(self.result, cov, self.measured.value() or None, cv)
        # the reasons that decided the verdict in bold
        items = "".join(
            f"<li><b>{html.escape(r)}</b></li>" if r in v.deciding else f"<li>{html.escape(r)}</li>"
            for r in v.reasons
        )
        if self.cv_line and cv is None:  # it could not be run: why, as a plain line
            items += f"<li>{html.escape(self.cv_line)}</li>"
        self.verdict.setText(
            f"<b style='color:{VERDICT_COLOUR[v.grade]}; font-size:16px'>Verdict: {v.grade}</b>"
            f"<ul style='margin-left:-20px'>{items}</ul>"
        )
        self.current_verdict = v

    # -- cross-validation -------------------------------------------------------------------
    def _stop_cross_validation(self):
        if self.cv_worker is not None:
            self.cv_worker.quit()
            self.cv_worker = None

    def start_cross_validation(self):
        """Calibrate two halves of the result's pairs in a worker (once per result, with the
        result's own options) and show how far apart their depths are at the working distance
        (the Cross-validation tab and a verdict line). Returns the worker."""
        from stereorig.core.calibrate.crossval import calibrate_halves, compare_halves

        self._stop_cross_validation()
        res, opts, zw = self.result, self.result_options, self.rig.working_distance_m
        if res is None:
            return None
        self.cv_line = ""
        cached = self._halves if self._halves_for is res else None
        self.crossval.show_message(
            "Cross-validation: comparing the halves…"
            if cached
            else "Cross-validation: calibrating two halves of the pairs…"
        )

        def job():
            halves = cached if cached is not None else (yield from calibrate_halves(res, opts))
            return halves, compare_halves(res, halves, zw)

        def done(out):
            halves, cv = out
            if self.result is res:
                self._halves, self._halves_for = halves, res
                self.crossval.set_cross_validation(cv)
                self.cv_line = f"cross-validation: {cv.verdict}"
                self._show_verdict()

        def failed(msg):
            if self.result is res:
                self.crossval.show_message(msg)
                self.cv_line = msg
                self._show_verdict()

        def finished():
            if self.cv_worker is worker:
                self.cv_worker = None

        worker = start_job(
            job,
            owner=self,
            done=done,
            failed=failed,
            finished=finished,
        )
        self.cv_worker = worker
        return worker

    def exclude_selected(self):
        """Leave the selected pairs out (the session remembers it) and calibrate again."""
        sel = set(self.chart.selected)
        if not sel:
            return None
        try:
            self.rig.exclude_pairs(sel)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        return self.start(self._obs)

    def restore_excluded(self):
        try:
            self.rig.bring_back_excluded()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        return self.start(self._obs)

    # -- views ------------------------------------------------------------------------------
    def _store_view(self, view):
        if view is None:
            return
        index, images, rectified = view
        self._images[index] = images
        self._rect[index] = rectified

    def show_pair(self, index: int):
        """Residuals and the rectification check of a pair; its images are read and rectified
        in a worker the first time."""
        if self.result is None or index not in self.result.calibration.pairs_used:
            return
        if index not in self._images:
            res, session = self.result, self.rig.session

            def loaded(view):
                if self.result is res:
                    self._store_view(view)
                    self._draw_pair(index)

            start_job(lambda: _pair_view(session, res, index), done=loaded, owner=self)
            return
        self._draw_pair(index)

    def _draw_pair(self, index: int):
        res = self.result
        k = list(res.calibration.pairs_used).index(index)
        pair = res.used_pairs()[k]
        res_l, _ = self._residuals[k]
        imgs = self._images.get(index)
        if imgs is not None:
            self.residuals.show_pair(f"pair {index}, left", imgs[0], pair.left, res_l)
        self.rect_label.setText(
            f"Epipolar error over all used pairs: {res.epipolar_rms_px:.3f} px RMS, "
            f"{res.epipolar_max_px:.3f} px max; valid region {res.rectification.valid_roi}"
        )
        if self._rect.get(index) is not None:
            self.rect_view.set_title(f"pair {index} rectified (valid region in magenta)")
            self.rect_view.set_image(self._rect[index])

    # -- export -----------------------------------------------------------------------------
    def export(self, path: str | None = None) -> bool:
        if self.result is None:
            return False
        try:
            path = export_with_dialog(self, self.result.calibration, self.result.rectification, path)
        except (StereorigError, OSError) as e:
            self.banner.show_message(f"Cannot export: {e}", "error")
            return False
        if path:
            what = (
                "MATLAB stereoParameters"
                if str(path).lower().endswith(".mat")
                else "ROS left/right.yaml beside it"
            )
            self.banner.show_message(f"Written {path} ({what}).", "info")
        return bool(path)

    def save_report(self, path: str | None = None) -> bool:
        """One PDF a technician can file or send: the rig, the board, pairs used and left out,
        the verdict, the error chart, the residuals, the parameters with their standard
        deviations, the rectification check, the σZ curve and the range-check table."""
        if self.result is None:
            return False
        if not path:
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Save report", "calibration-report.pdf", "PDF (*.pdf)"
            )
        if not path:
            return False
        from stereorig.core.calibrate.report import write_report_pdf

        if Path(path).suffix.lower() != ".pdf":
            path = str(Path(path).with_suffix(".pdf"))
        session = self.rig.session
        cov = session.coverage() if session is not None and session.pairs else None
        src = self.rig.source
        try:
            write_report_pdf(
                path,
                self.result,
                self.current_verdict,
                # where the pairs came from (the session says: captured, or imported from a
                # folder), else the source running now
                source=(session.source if session is not None and session.source else "")
                or (src.name if src is not None else ""),
                excluded=tuple(self.excluded),
                range_rows=self.rig.range_rows,
                coverage=cov,
            )
        except OSError as e:
            self.banner.show_message(f"Could not write {path}: {e.strerror or e}", "error")
            return False
        self.banner.show_message(f"Written {path} (the calibration report, 2 pages).", "info")
        return True

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return {
            "model": self.model.currentData(),
            "tangential": self.tangential.isChecked(),
            "fix_principal_point": self.fix_pp.isChecked(),
            "fix_aspect_ratio": self.fix_aspect.isChecked(),
            "alpha": self.alpha.value(),
            "measured_baseline_mm": self.measured.value(),
            "working_distance_m": self.working.value(),
        }

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        i = self.model.findData(s.get("model"))
        if i >= 0:
            self.model.setCurrentIndex(i)
        for key, box in (
            ("tangential", self.tangential),
            ("fix_principal_point", self.fix_pp),
            ("fix_aspect_ratio", self.fix_aspect),
        ):
            if isinstance(s.get(key), bool):
                box.setChecked(s[key])
        if isinstance(s.get("alpha"), (int, float)):
            self.alpha.setValue(float(s["alpha"]))
        if isinstance(s.get("measured_baseline_mm"), (int, float)):
            self.measured.setValue(float(s["measured_baseline_mm"]))
        if isinstance(s.get("working_distance_m"), (int, float)):
            self.working.setValue(float(s["working_distance_m"]))


def _pair_view(session, res, index):
    """(index, (left, right) or None, rectified pair with lines and the valid region or None),
    read and computed off the GUI thread; images that cannot be read give None."""
    import cv2

    from stereorig.core.io.images import read_image

    if index is None:
        return None
    rec = next((p for p in session.pairs if p.index == index), None) if session is not None else None
    if rec is None:
        return index, None, None
    try:
        imgs = read_image(session.path(rec.left)), read_image(session.path(rec.right))
    except StereorigError:
        return index, None, None
    rl, rr = RectifyMaps(res.calibration, res.rectification).rectify(*imgs)
    x, y, w, h = res.rectification.valid_roi
    both = []
    for im in (rl, rr):
        im = draw_lines(im, 24)
        cv2.rectangle(im, (x, y), (x + w - 1, y + h - 1), (255, 0, 255), 1)
        both.append(im)
    return index, imgs, np.hstack(both)
