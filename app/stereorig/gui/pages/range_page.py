"""Range check step (the thesis' Table 4.1 and Fig. 4.23, as a tool): enter the tape-measured
distance, keep a box on the target, Record averages the measured distance over frames and adds a
row; plots, summary, CSV export; on the synthetic rig an automatic run from 1.0 to 4.0 m."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np
from PySide6 import QtWidgets
from superqt.utils import create_worker

from stereorig.core.errors import StereorigError
from stereorig.core.matching import preset
from stereorig.core.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.rangecheck import RangeRow, rows_to_csv, summarise, synthetic_range_check
from stereorig.core.reconstruction import measure_region
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.disparity_view import DisparityView
from stereorig.gui.widgets.range_plot import RangePlot

COLUMNS = ["real m", "measured m", "abs error mm", "rel error %", "valid", "predicted σ mm", "frames"]


class RangePage(QtWidgets.QWidget):
    title = "Range check"
    KEY = "range"

    def __init__(self, *, controller, parent=None):
        super().__init__(parent)
        self.controller = controller
        self.rows: list[RangeRow] = []
        self.pipeline = None
        self.params = preset("balanced")
        self._roi = (280, 200, 80, 60)
        self._lock = threading.Lock()
        self._collect: list = []
        self._want = 0
        self._since = 0.0  # Record counts frames grabbed after this time.monotonic()
        self._misses = 0
        self.worker = None
        outer = QtWidgets.QHBoxLayout(self)
        side = QtWidgets.QVBoxLayout()
        outer.addLayout(side, 0)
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
        side.addWidget(self.auto_button)
        side.addWidget(self.progress)
        row = QtWidgets.QHBoxLayout()
        delete, export = QtWidgets.QPushButton("Delete rows"), QtWidgets.QPushButton("Export CSV…")
        delete.clicked.connect(self.delete_selected)
        export.clicked.connect(lambda: self.export_csv())
        row.addWidget(delete)
        row.addWidget(export)
        side.addLayout(row)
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
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        main.addWidget(self.table, 2)
        self.live = QtWidgets.QLabel("")
        main.addWidget(self.live)
        controller.calibrationChanged.connect(lambda: setattr(self, "pipeline", None))
        self._shown = None

    # -- live -------------------------------------------------------------------------------
    def _roi_changed(self, roi):
        with self._lock:
            self._roi = roi
        if self._want > 0:  # the box moved while recording: the row is for where it is now
            self._collect, self._misses = [], 0

    def _pipe(self):
        c = self.controller.calibration
        if c is None:
            raise StereorigError("no calibration: calibrate on the Calibrate step or load one (File menu)")
        if self.pipeline is None or self.pipeline.calib is not c:
            self.pipeline = DepthPipeline(c, self.params, PipelineOptions(make_cloud=False))
        return self.pipeline

    def process(self, frame):
        pipe = self._pipe()
        r = pipe.process(frame.left, frame.right, frame.index)
        with self._lock:
            roi = self._roi
        m = measure_region(pipe.geometry, r.disparity, roi, r.rect_left, r.rect_right)
        return r, m, pipe.geometry, min(frame.t_left, frame.t_right)

    def activate(self):
        self.controller.start_processor(self.KEY, self.process)

    def deactivate(self):
        self.controller.stop_processor(self.KEY)

    def refresh_view(self):
        proc = self.controller.processor(self.KEY)
        if proc is None:
            return
        if proc.error:
            self.banner.show_message(proc.error, "warning")
            return
        _, item = proc.outbox.peek()
        if item is None or item is self._shown:
            return
        self._shown = item
        r, m, geom, t_grab = item
        lo, hi = float(self.params.min_disparity), float(self.params.max_disparity)
        self.view.set_disparity(r.disparity, r.colour, geom, (lo, hi))
        self.live.setText(
            f"live: depth {m.depth_m:.4f} m, {100 * m.valid_fraction:.0f} % valid"
            if m
            else "live: no valid disparity in the box"
        )
        self.view.show_measurements(f"{m.depth_m:.3f} m" if m else "no valid disparity", None)
        if self._want > 0 and t_grab >= self._since:
            # only frames grabbed after Record was pressed, measured on the box as it is now
            if m is not None and m.roi_rect == tuple(self.view.roi_rect()):
                self._collect.append(m)
                self.record_button.setText(f"Recording… {len(self._collect)}/{self._want}")
                if len(self._collect) >= self._want:
                    self._finish_record()
            elif m is None:
                self._misses += 1
                if self._misses >= max(10, 2 * self._want):
                    self._stop_record()
                    self.banner.show_message(
                        f"nothing recorded: no valid disparity in the box in {self._misses} frames; "
                        "put the box on the target (textured, within the matcher's range)",
                        "warning",
                    )

    def record(self):
        """Average the box's depth over the next N frames (grabbed after this call) and add a row."""
        self._collect, self._want, self._misses = [], self.frames.value(), 0
        self._since = time.monotonic()
        self.banner.hide()
        self.record_button.setEnabled(False)
        self.record_button.setText("Recording…")

    def _stop_record(self):
        self._want = 0
        self.record_button.setEnabled(True)
        self.record_button.setText("Record")

    def _finish_record(self):
        ms = self._collect
        self._stop_record()
        n = len(ms)
        row = RangeRow(
            self.real.value(),
            float(np.mean([m.depth_m for m in ms])),
            float(np.mean([m.valid_fraction for m in ms])),
            float(np.mean([m.uncertainty_m for m in ms]) / np.sqrt(n)),
            n,
        )
        self.add_rows([row])

    # -- rows -------------------------------------------------------------------------------
    def add_rows(self, rows):
        self.rows.extend(rows)
        self.rows.sort(key=lambda r: r.real_m)
        self._refresh_rows()

    def _refresh_rows(self):
        self.table.setRowCount(len(self.rows))
        for i, r in enumerate(self.rows):
            vals = [
                f"{r.real_m:.3f}",
                f"{r.measured_m:.4f}",
                f"{1000 * r.abs_error_m:+.1f}",
                f"{100 * r.rel_error:+.3f}",
                f"{r.valid_fraction:.2f}",
                f"{1000 * r.uncertainty_m:.2f}",
                str(r.frames),
            ]
            for j, v in enumerate(vals):
                self.table.setItem(i, j, QtWidgets.QTableWidgetItem(v))
        self.plot.set_rows(self.rows)
        s = summarise(self.rows)
        self.summary.setText(
            f"{s['rows']} rows; max relative error {s['max_rel_error_pct']:.3f} %, mean "
            f"{s['mean_rel_error_pct']:.3f} %"
            if self.rows
            else ""
        )

    def delete_selected(self):
        keep = sorted({i.row() for i in self.table.selectedIndexes()}, reverse=True)
        for i in keep:
            del self.rows[i]
        self._refresh_rows()

    def export_csv(self, path: str | None = None) -> bool:
        from stereorig.core.atomic import atomic_write_text

        if not path:
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Export range check", "range-check.csv", "CSV (*.csv)"
            )
        if not path:
            return False
        atomic_write_text(path, rows_to_csv(self.rows))
        return True

    # -- auto -------------------------------------------------------------------------------
    def auto(self):
        """On the synthetic rig: move a target through 1.0-4.0 m in 0.2 m steps and fill the table."""
        from stereorig.core.synthetic import SyntheticRig

        src = self.controller.source
        if src is None or getattr(src, "kind", "") != "synthetic":
            self.banner.show_message(
                "The automatic range check needs the synthetic rig (Rig step).", "warning"
            )
            return None
        if self.worker is not None:
            return None
        if self.controller.calibration is None:
            self.banner.show_message(
                "The automatic range check needs a calibration: calibrate on the Calibrate step or "
                "load one (File menu).",
                "warning",
            )
            return None
        rig = SyntheticRig(replace(src.config, board=None, paced=False))
        calib, params = self.controller.calibration, self.params

        def job():
            return (yield from synthetic_range_check(rig, calib, params, frames_per_step=3))

        w = create_worker(job, _start_thread=False)
        w.yielded.connect(lambda p: self.progress.setValue(int(100 * p.fraction)))
        w.returned.connect(lambda rows: (self.add_rows(rows), self.progress.setValue(100)))
        w.errored.connect(lambda e: self.banner.show_message(str(e), "error"))
        w.finished.connect(lambda: (setattr(self, "worker", None), self.auto_button.setEnabled(True)))
        self.worker = w
        self.auto_button.setEnabled(False)
        w.start()
        return w

    def settings(self) -> dict:
        return {"frames": self.frames.value()}

    def restore(self, s: dict):
        if isinstance(s, dict) and isinstance(s.get("frames"), int):
            self.frames.setValue(s["frames"])
