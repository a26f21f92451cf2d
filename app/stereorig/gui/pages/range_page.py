"""Range check step (the thesis' Table 4.1 and Fig. 4.23, as a tool): enter the tape-measured
distance, keep a box on the target, Record averages the measured distance over frames and adds a
row; plots, summary, CSV export; on the synthetic rig an automatic run from 1.0 to 4.0 m."""

from __future__ import annotations

import time
from dataclasses import replace

from PySide6 import QtWidgets

from stereorig.core.depth.live import DepthJob
from stereorig.core.depth.pipeline import PipelineOptions
from stereorig.core.depth.rangecheck import RangeRecording, rows_to_csv, summarise, synthetic_range_check
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.disparity_view import DisparityView
from stereorig.gui.widgets.range_dialogs import CorrectionDialog, ReplaceOrAddDialog
from stereorig.gui.widgets.range_plot import RangePlot
from stereorig.gui.widgets.range_table import RangeTable
from stereorig.gui.widgets.side_panel import SidePanel


class RangePage(Page):
    title = "Range check"
    KEY = "range"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        # the live loop's consumer: the depth at the box, with the rig's matcher
        # its rows' flat-wall figures over every pixel of the box, as `stereorig rangecheck`'s
        self.job = DepthJob(
            rig.matcher, PipelineOptions(make_cloud=False), roi=(280, 200, 80, 60), wall_every_pixel=True
        )
        self.job.set_calibration(rig.calibration)
        self.recording: RangeRecording | None = None
        self.worker = None
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        side = self.side.column
        outer.addWidget(self.side, 0)
        box = QtWidgets.QGroupBox("Record a row")
        form = QtWidgets.QFormLayout(box)
        self.real = QtWidgets.QDoubleSpinBox(minimum=0.05, maximum=100, value=1.0, decimals=3, suffix=" m")
        self.frames = QtWidgets.QSpinBox(minimum=1, maximum=300, value=10)
        self.record_button = QtWidgets.QPushButton("Record")
        self.record_button.clicked.connect(self.record)
        form.addRow("Tape-measured distance", self.real)
        form.addRow("Frames averaged", self.frames)
        form.addRow(self.record_button)
        side.addWidget(box)
        self.auto_button = QtWidgets.QPushButton("Auto: synthetic target 1.0–4.0 m")
        self.auto_button.clicked.connect(lambda: self.auto())
        self.progress = QtWidgets.QProgressBar()
        self.progress.setFormat("no automatic run yet")  # not an empty box before the first run
        side.addWidget(self.auto_button)
        side.addWidget(self.progress)
        row = QtWidgets.QHBoxLayout()
        delete, export = QtWidgets.QPushButton("Delete rows"), QtWidgets.QPushButton("Export CSV…")
        delete.clicked.connect(self.delete_selected)
        export.clicked.connect(lambda: self.export_csv())
        row.addWidget(delete)
        row.addWidget(export)
        side.addLayout(row)
        self.correct_button = QtWidgets.QPushButton("Correct the calibration from the rows…")
        self.correct_button.setToolTip(
            "Fit what a tape can constrain — a baseline scale and a yaw — to three or more rows, "
            "check it on rows held back, and save the corrected calibration as a new version"
        )
        self.correct_button.clicked.connect(lambda: self.correct())
        side.addWidget(self.correct_button)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        self.summary.setStyleSheet("font-size:14px;")
        side.addWidget(self.summary)
        side.addStretch(1)
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        main.addWidget(self.banner)
        top = QtWidgets.QHBoxLayout()
        self.view = DisparityView()
        self.view.roiChanged.connect(self._roi_changed)
        top.addWidget(self.view, 1)
        self.plot = RangePlot()
        top.addWidget(self.plot, 1)
        main.addLayout(top, 3)
        self.table = RangeTable()
        main.addWidget(self.table, 2)
        self.live = QtWidgets.QLabel("")
        main.addWidget(self.live)
        bridge.connect("calibrationChanged", self.job.set_calibration, owner=self)
        bridge.connect("matcherChanged", self.job.set_params, owner=self)
        bridge.connect("rangeRowsChanged", lambda rows: self._refresh_rows(), owner=self)
        self._shown = None
        self._refresh_rows()

    @property
    def rows(self):
        """The range-check table: the rig's (the command line and scripts share it)."""
        return self.rig.range_rows

    # -- live -------------------------------------------------------------------------------
    def _roi_changed(self, roi):
        self.job.set_roi(roi)
        if self.recording is not None:  # the box moved while recording: the row is for where it is now
            self.recording.box_moved(roi)

    def activate(self):
        self.rig.start_consumer(self.KEY, self.job)

    def deactivate(self):
        self.rig.stop_consumer(self.KEY)

    def refresh_view(self):
        proc = self.rig.consumer(self.KEY)
        if proc is None:
            return
        if proc.error:
            self.banner.show_message(proc.error, "warning")
            return
        _, item = proc.outbox.peek()
        if item is None or item is self._shown:
            return
        self._shown = item
        r, m = item.result, item.box
        # the range the loop coloured over: the one searched (it follows the scene), not the one set
        self.view.set_disparity(r.disparity, r.colour, self.job.geometry, r.colour_range)
        why = item.box_problem or "no valid disparity in the box"
        self.live.setText(
            f"live: depth {m.depth_m:.4f} ± {m.uncertainty_m:.4f} m, {100 * m.valid_fraction:.0f} % valid"
            if m
            else f"live: no distance — {why}"
        )
        self.live.setToolTip("" if m else why)
        self.view.show_measurements(f"{m.depth_m:.3f} m" if m else "no distance", None)
        rec = self.recording
        if rec is None:
            return
        # only frames grabbed after Record was pressed, measured on the box as it is now
        if rec.offer(m, item.t_capture, item.roi, item.box_problem, item.wall):
            self.record_button.setText(f"Recording… {len(rec.collected)}/{rec.want}")
        if rec.done:
            self._stop_record()
            self.add_rows([rec.row()])
        elif rec.failed:
            self._stop_record()
            self.banner.show_message(rec.failed, "warning")

    def record(self):
        """Average the box's depth over the next N frames (grabbed after this call) and add a row."""
        self.recording = RangeRecording(
            self.real.value(), self.frames.value(), time.monotonic(), self.view.roi_rect()
        )
        self.banner.hide()
        self.record_button.setEnabled(False)
        self.record_button.setText("Recording…")

    def _stop_record(self):
        self.recording = None
        self.record_button.setEnabled(True)
        self.record_button.setText("Record")

    # -- rows -------------------------------------------------------------------------------
    def add_rows(self, rows):
        """Add rows to the rig's table; a distance measured again replaces its row (said so)."""
        added, replaced = self.rig.add_range_rows(rows)
        if replaced:
            self.banner.show_message(
                f"{replaced} row(s) at distances already in the table were replaced, {added} added", "info"
            )

    def _refresh_rows(self):
        self.table.set_rows(self.rows)
        self.plot.set_rows(self.rows)
        s = summarise(self.rows)
        self.summary.setText(
            f"{s['rows']} rows; max relative error {s['max_rel_error_pct']:.3f} %, median "
            f"{s['median_rel_error_pct']:.3f} %; {s['within_2_sigma_pct']:.0f} % of the errors within 2 σ, "
            f"{s['within_3_sigma_pct']:.0f} % within 3 σ"
            if self.rows
            else ""
        )

    def delete_selected(self):
        self.rig.delete_range_rows(self.table.selected_rows())

    def export_csv(self, path: str | None = None) -> bool:
        from stereorig.core.atomic import atomic_write_text

        if not path:
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Export range check", "range-check.csv", "CSV (*.csv)"
            )
        if not path:
            return False
        try:
            atomic_write_text(path, rows_to_csv(self.rows))
        except OSError as e:  # a folder that is not there, no permission: said, nothing lost
            self.banner.show_message(f"Could not write {path}: {e.strerror or e}", "error")
            return False
        n = len(self.rows)
        self.banner.show_message(f"{n} row{'' if n == 1 else 's'} written to {path}", "info")
        return True

    # -- auto -------------------------------------------------------------------------------
    def auto(self):
        """On the synthetic rig: move a target through 1.0-4.0 m in 0.2 m steps and fill the table."""
        src = self.rig.synthetic
        if src is None:
            self.banner.show_message(
                "The automatic range check needs the synthetic rig (Rig step).", "warning"
            )
            return None
        if self.worker is not None:
            return None
        if self.rig.calibration is None:
            self.banner.show_message(
                "The automatic range check needs a calibration: calibrate on the Calibrate step or "
                "load one (File menu).",
                "warning",
            )
            return None
        if self.rows:
            # a second run: "replace" the table, "add" to it (rows at distances measured again
            # are replaced, the others kept), or None (cancelled)
            answer = ReplaceOrAddDialog(rows=len(self.rows), parent=self).ask()
            if answer is None:
                return None
            if answer == "replace":
                self.rig.clear_range_rows()
        rig = type(src)(replace(src.config, board=None, paced=False))
        calib, params, frames = self.rig.calibration, self.rig.matcher, self.frames.value()

        def job():
            return (yield from synthetic_range_check(rig, calib, params, frames_per_step=frames))

        def finished():
            self.worker = None
            self.auto_button.setEnabled(True)
            if self.rig.synthetic is not None:
                self.rig.synthetic.set_target(None)

        self.auto_button.setEnabled(False)
        self.progress.setFormat("%p%")
        self.progress.setValue(0)
        self.worker = start_job(
            job,
            owner=self,
            done=lambda rows: (self.add_rows(rows), self.progress.setValue(100)),
            failed=lambda m: self.banner.show_message(m, "error"),
            progress=self._auto_progress,
            finished=finished,
        )
        return self.worker

    def correct(self):
        """Fit a baseline scale and a yaw to the table's rows; show the errors before, after and
        on rows held back; offer to save the corrected calibration as the next version.
        Returns the RangeCorrection (or None when there is none to offer)."""
        from stereorig.core.depth.correction import CorrectionError, corrected_calibration, fit_correction
        from stereorig.core.io.calibration_file import save_next_version

        calib, geom = self.rig.calibration, self.rig.geometry
        if calib is None or geom is None:
            self.banner.show_message(
                "A correction needs a calibration: calibrate or load one first.", "error"
            )
            return None
        if self.rows and self.rig.range_rows_calibration is not calib:
            self.banner.show_message(
                "The table's rows were measured with another calibration (a correction would be applied "
                "twice): measure the distances again (Record or Auto) with this one first.",
                "error",
            )
            return None
        try:
            corr = fit_correction(self.rows, geom.focal_px, geom.baseline_mm)
        except CorrectionError as e:
            self.banner.show_message(str(e), "error")
            return None
        if not CorrectionDialog(corr=corr, parent=self).ask():
            return corr
        rig, new, old_path = self.rig, corrected_calibration(calib, corr), self.rig.calibration_path

        def job():  # the file only: the rig is changed on the GUI thread, in saved()
            return save_next_version(old_path, new)

        def saved(out):
            path, version = out
            if rig.calibration is not calib:
                self.banner.show_message(
                    "The calibration changed meanwhile; the correction was not applied.", "error"
                )
                return
            rig.adopt_version(version, "range-check correction", path, old_path)
            where = f"saved as {path.name} (the old file is kept)" if path else "not saved yet: export it"
            self.banner.show_message(
                f"Corrected calibration {where}. The table's rows were measured with the old one: "
                "measure again to confirm.",
                "info",
            )

        start_job(job, owner=self, done=saved, failed=lambda m: self.banner.show_message(m, "error"))
        return corr

    def _auto_progress(self, p):
        """Per target: the bar, and the live view shows the target where the run has put it."""
        self.progress.setValue(int(100 * p.fraction))
        if p.value is not None and self.rig.synthetic is not None:
            self.rig.synthetic.set_target(1000.0 * p.value)

    def settings(self) -> dict:
        return {"frames": self.frames.value()}

    def restore(self, s: dict):
        if isinstance(s, dict) and isinstance(s.get("frames"), int):
            self.frames.setValue(s["frames"])
