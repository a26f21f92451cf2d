"""Calibrate step (the review the thesis did in MATLAB's Stereo Camera Calibrator): options,
the calibration workflow (solve, cross-validation, verdict: core/calibrate/workflow.py) in a
worker with progress and Cancel, per-pair error chart with exclusion and recalibration from the
stored corners, residuals, extrinsics in 3D, parameters with standard deviations and fields of
view, rectification check, depth resolution, the verdict, export. Everything shown is the rig's
current outcome (``rig.outcome``): the page keeps no result of its own."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.workflow import at_working_distance, run_calibration, session_reading
from stereorig.core.errors import RigLayoutError, StereorigError
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.calib_options import CalibOptionsPanel
from stereorig.gui.widgets.calibration_diff import CalibrationDiffView
from stereorig.gui.widgets.calibration_results import CalibrationResults, pair_view
from stereorig.gui.widgets.depth_sigma_map import DepthSigmaMapView
from stereorig.gui.widgets.outcome_exports import OutcomeExports
from stereorig.gui.widgets.side_panel import SidePanel
from stereorig.gui.widgets.verdict_view import VerdictView

IDLE = "Capture or import pairs, then press Calibrate."


class CalibratePage(Page):
    title = "Calibrate"
    calibrated = QtCore.Signal(object)  # CalibrationOutcome, once shown

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        self.worker = self.cv_worker = None
        self._obs = None  # the observations of the last run (a swap or an exclusion reuses them)
        self._obs_for, self._swapped = None, False  # the session they are of; read exchanged
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        side = self.side.column
        outer.addWidget(self.side, 0)
        self.opts = CalibOptionsPanel(rig=rig, bridge=bridge)
        self.opts.failed.connect(lambda m: self.banner.show_message(m, "error"))
        self.opts.measuredChanged.connect(self._measured_changed)
        # the panel's controls, where tests and the screenshots reach them
        o = self.opts
        self.model, self.alpha, self.measured, self.working = o.model, o.alpha, o.measured, o.working
        self.tangential, self.fix_pp, self.fix_aspect = o.tangential, o.fix_pp, o.fix_aspect
        side.addWidget(self.opts)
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
        self.status = QtWidgets.QLabel(IDLE)
        self.status.setWordWrap(True)
        side.addWidget(self.status)
        self.exclude_button = QtWidgets.QPushButton("Exclude selected and recalibrate", enabled=False)
        self.exclude_button.clicked.connect(self.exclude_selected)
        self.restore_button = QtWidgets.QPushButton("Bring back excluded", enabled=False)
        self.restore_button.clicked.connect(self.restore_excluded)
        side.addWidget(self.exclude_button)
        side.addWidget(self.restore_button)
        self.verdict = VerdictView()
        side.addWidget(self.verdict)
        self.exports = OutcomeExports(rig=rig)
        self.exports.said.connect(lambda text, kind: self.banner.show_message(text, kind))
        self.export, self.save_report = self.exports.export, self.exports.save_report
        self.export_button, self.report_button = self.exports.export_button, self.exports.report_button
        side.addWidget(self.exports)
        self.compare_button = QtWidgets.QPushButton("Compare with…")
        self.compare_button.setToolTip("what changed against another calibration file of this rig")
        self.compare_button.clicked.connect(lambda: self.compare_with())
        side.addWidget(self.compare_button)
        side.addStretch(1)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        self.banner.actionClicked.connect(self._banner_action)
        main.addWidget(self.banner)
        self.tabs = CalibrationResults()
        self.tabs.chart.selectionChanged.connect(lambda sel: self.exclude_button.setEnabled(bool(sel)))
        self.tabs.shown.connect(self.calibrated.emit)
        main.addWidget(self.tabs, 1)
        self.sigma_map, self.compare = DepthSigmaMapView(), CalibrationDiffView()
        self.tabs.add_tab(self.sigma_map, "σ map", "depth σ map: where the calibration is weak")
        self.tabs.add_tab(self.compare, "Compare", "compare with another calibration file")
        t = self.tabs  # the tabs' parts, where tests and the screenshots reach them
        self.chart, self.residuals, self.extrinsics = t.chart, t.residuals, t.extrinsics
        self.crossval, self.params, self.rect_view, self.depth_plot = (
            t.crossval,
            t.params,
            t.rect_view,
            t.depth_plot,
        )
        bridge.connect("outcomeChanged", self._outcome_changed, owner=self)
        bridge.connect("workingDistanceChanged", self._working_distance_changed, owner=self)
        bridge.connect("sessionChanged", self._session_changed, owner=self)
        bridge.connect("pairsChanged", lambda s: self._update_buttons(), owner=self)

    # -- what the rig holds ------------------------------------------------------------------
    @property
    def outcome(self):
        """The rig's current calibration outcome (workflow.CalibrationOutcome) or None."""
        return self.rig.outcome

    @property
    def result(self):
        o = self.rig.outcome
        return o.result if o is not None else None

    @property
    def current_verdict(self):
        o = self.rig.outcome
        return o.verdict if o is not None else None

    @property
    def excluded(self) -> frozenset:
        """The pairs left out: the current session's (each session keeps its own)."""
        return self.rig.excluded

    def options(self):
        return self.opts.options(self.excluded)

    def _session_changed(self, s):
        self._update_buttons()
        if self.worker is None and self.outcome is None:
            self.status.setText(
                IDLE
                if s is None or not s.pairs
                else f"Session {s.folder.name}: {len(s.pairs)} pairs"
                + (f", {len(s.excluded)} excluded" if s.excluded else "")
                + ". Press Calibrate to solve it."
            )

    def _update_buttons(self):
        idle, have = self.worker is None, self.outcome is not None
        self.restore_button.setEnabled(bool(self.excluded) and idle)
        self.exports.set_enabled(have)
        if not have:
            self.exclude_button.setEnabled(False)

    # -- running the workflow ---------------------------------------------------------------
    def start(self, observations=None, swapped: bool = False):
        """Run the calibration workflow in a worker; the window stays responsive. Returns the
        worker. *observations*: the session's when not given; *swapped*: read them with left and
        right exchanged."""
        if self.worker is not None:
            return None
        self._stop_cross_validation()
        rig, session = self.rig, self.rig.session
        try:
            # the session's stored corners (pairs may have come since), or those given
            obs = observations or (session.observations() if session is not None else None)
            if obs is None:
                raise StereorigError("there are no pairs yet: capture or import some on the Capture step")
            opts = self.options()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        # kept for a swap or an exclusion of the same session (its stored corners, unswapped)
        own = session is not None and (observations is None or observations is self._reuse())
        self._obs, self._swapped = obs, swapped
        self._obs_for = session.folder if own else None
        reading = session_reading(session, swapped, opts.exclude) if own else None
        measured, zw = self.opts.measured_mm(), rig.working_distance_m  # read here, not in the worker
        src = (session.source if session is not None and session.source else "") or (
            rig.source.name if rig.source is not None else ""
        )

        def job():
            out = yield from run_calibration(
                obs.swapped() if swapped else obs, opts, reading=reading, source=src,
                session_folder=self._obs_for or "",
                working_distance_m=zw, measured_baseline_mm=measured,
            )  # fmt: skip
            # what the result views need, prepared here so the GUI thread only draws it
            first = out.calibration.pairs_used[0] if out.calibration.pairs_used else None
            return out, out.result.residuals(), pair_view(out, first)

        self.calibrate_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.restore_button.setEnabled(False)
        self.banner.hide()
        self.progress.setValue(0)
        self.worker = start_job(
            job, owner=self, done=self._done, failed=self._failed, exception=self._offer_swap,
            progress=self._progress, cancelled=self._cancelled, finished=self._finished,
        )  # fmt: skip
        return self.worker

    def cancel(self):
        if self.worker is not None:
            self.worker.quit()

    def _progress(self, p):
        self.progress.setValue(int(1000 * p.fraction))
        self.status.setText(p.message)

    def _cancelled(self):
        self.progress.setValue(0)
        self.status.setText("Calibration cancelled." + self._still_in_use())

    def _finished(self):
        self.worker = None
        self.calibrate_button.setEnabled(True)
        self.cancel_button.setEnabled(False)
        self._update_buttons()

    def _still_in_use(self) -> str:
        o = self.outcome
        if o is None:
            return ""
        return f" The calibration shown ({len(o.calibration.pairs_used)} pairs) is still the one in use."

    def _failed(self, msg: str):
        self.banner.show_message(msg, "error")
        self.progress.setValue(0)
        self.status.setText("Calibration failed." + self._still_in_use())

    SWAP = "Swap left and right and recalibrate"

    def _offer_swap(self, exc):
        if isinstance(exc, RigLayoutError) and exc.swapped:
            self.banner.show_message(str(exc), "error", self.SWAP)

    def _banner_action(self):
        if self.banner.button.text() == self.SWAP:
            self.swap_and_recalibrate()

    def swap_and_recalibrate(self):
        """Calibrate again with every pair's left and right exchanged (cameras plugged the other
        way round); the outcome, the file and the report say so. Live depth needs the cameras
        exchanged too (Rig step: Swap left/right)."""
        obs = self._reuse() if self._obs_for is not None else self._obs
        if obs is None:
            return None
        w = self.start(obs, swapped=not self._swapped)
        if w is not None:
            w.returned.connect(
                lambda _: self.banner.show_message(
                    "Calibrated with left and right exchanged (the file and the report say so). Exchange "
                    "the cameras on the Rig step too (Swap left/right), so that live depth sees them the "
                    "same way.",
                    "warning",
                )
            )
        return w

    def _done(self, out):
        outcome, residuals, first_view = out
        self._prepared = (outcome, residuals, first_view)
        self.rig.set_outcome(outcome)  # outcomeChanged draws it

    # -- drawing the outcome ------------------------------------------------------------------
    def _outcome_changed(self, outcome):
        self._update_buttons()
        if outcome is None:  # another session, a calibration loaded from a file: nothing stale stays
            self._stop_cross_validation()
            self.tabs.clear()
            self.sigma_map.show_message("The depth σ map is drawn after a calibration.")
            self.verdict.show_outcome(None)
            self.progress.setValue(0)
            self._session_changed(self.rig.session)
            return
        self.verdict.show_outcome(outcome)
        self.sigma_map.show_outcome(outcome)  # in a worker; not again for the same solve and distance
        if outcome.working_distance_m != self.rig.working_distance_m and self.worker is None:
            self.start_cross_validation()  # the distance was changed during the solve
        if outcome.measured_baseline_mm != self.opts.measured_mm():
            QtCore.QTimer.singleShot(0, self, lambda: self._measured_changed(self.opts.measured.value()))
        if self.tabs.outcome is not None and self.tabs.outcome.result is outcome.result:
            self.tabs.judge(outcome)  # the same solve, judged again
            return
        prepared, self._prepared = getattr(self, "_prepared", None), None
        residuals, first = prepared[1:] if prepared is not None and prepared[0] is outcome else (None, None)
        res, c = outcome.result, outcome.calibration
        self.status.setText(
            f"Stereo RMS {c.rms:.4f} px from {len(c.pairs_used)} pairs "
            f"(left {res.left_rms:.3f}, right {res.right_rms:.3f} px alone); "
            f"epipolar error {res.epipolar_rms_px:.3f} px."
        )
        self.exclude_button.setEnabled(False)
        self.tabs.show_outcome(outcome, residuals, first)

    # -- judging again -------------------------------------------------------------------------
    def _stop_cross_validation(self):
        if self.cv_worker is not None:
            self.cv_worker.quit()
            self.cv_worker = None

    def _working_distance_changed(self, metres: float):
        o = self.outcome
        if o is not None and self.worker is None:
            self.start_cross_validation(metres)

    def start_cross_validation(self, metres: float | None = None):
        """Judge the current outcome at the working distance again, from the halves it already
        solved, in a worker. Returns the worker."""
        self._stop_cross_validation()
        o, rig = self.outcome, self.rig
        if o is None:
            return None
        metres = rig.working_distance_m if metres is None else metres
        self.crossval.show_message("Cross-validation: comparing the halves…")

        def done(new):
            if rig.outcome is o:
                rig.set_outcome(new)

        def finished():
            if self.cv_worker is worker:
                self.cv_worker = None

        worker = start_job(
            lambda: at_working_distance(o, metres), owner=self, done=done, finished=finished,
            failed=lambda m: self.crossval.show_message(m),
        )  # fmt: skip
        self.cv_worker = worker
        return worker

    # -- what changed (issue 26) ---------------------------------------------------------
    def compare_with(self, path=None):
        """Compare the current calibration with another file (a dialog asks for it when *path*
        is None), in a worker; the Compare tab shows what changed. Returns the worker, or None."""
        current = self.outcome.calibration if self.outcome is not None else self.rig.calibration
        if current is None:
            self.banner.show_message("Calibrate or load a calibration first, then compare it.", "error")
            return None
        if path is None:
            path, _ = QtWidgets.QFileDialog.getOpenFileName(
                self, "Compare with a calibration", "", "Calibration (*.yaml *.yml *.xml)"
            )
            if not path:
                return None
        self.tabs.setCurrentWidget(self.compare)
        return self.compare.compare(current, path, self.rig.working_distance_m)

    def _measured_changed(self, mm: float):
        o = self.outcome
        if o is not None:
            self.rig.set_outcome(o.with_measured_baseline(mm))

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
        return self.start(self._reuse_or_last(), self._swapped)

    def restore_excluded(self):
        try:
            self.rig.bring_back_excluded()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        return self.start(self._reuse_or_last(), self._swapped)

    def _reuse(self):
        """The last run's observations if they are the current session's (no re-detection)."""
        s = self.rig.session
        if self._obs_for is None or s is None or s.folder != self._obs_for:
            return None
        return self._obs

    def _reuse_or_last(self):
        """For an exclusion: the session's stored corners, or the last observations given
        (pairs that came from no session)."""
        return self._obs if self._obs_for is None else self._reuse()

    def show_pair(self, index: int):
        self.tabs.show_pair(index)

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return self.opts.settings()  # the working distance is the rig's (saved with it)

    def restore(self, s: dict):
        if isinstance(s, dict):
            self.opts.restore(s)
